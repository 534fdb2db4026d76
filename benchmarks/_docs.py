"""Writing a measured table into a marked block of a docs page."""

from __future__ import annotations

import pathlib
from typing import Any

from ctco.core.markdown import replace_block as replace_block_in

DOCS = pathlib.Path(__file__).resolve().parents[1] / "docs"


def replace_block(page: str, name: str, text: str) -> pathlib.Path:
    """Replaces what stands between ``<!-- name:begin -->`` and ``<!-- name:end -->``."""
    require_blocks(page, [name])
    return replace_block_in(DOCS / page, name, text)


def require_blocks(page: str, names: list[str]) -> None:
    """Exits with a message naming the markers to add where ``docs/page`` lacks blocks of
    ``names`` (or has a block's end before its begin); a script that measures for minutes
    calls this before it starts."""
    path = DOCS / page
    if not path.is_file():
        raise SystemExit(f"error: no docs page {path.name} in {DOCS} (--page {page})")
    content = path.read_text()
    markers = {name: (f"<!-- {name}:begin -->", f"<!-- {name}:end -->") for name in names}
    missing = [
        name
        for name, (begin, end) in markers.items()
        if begin not in content or end not in content.split(begin, 1)[1]
    ]
    if missing:
        lines = "; ".join(f"{markers[n][0]} and below it {markers[n][1]}" for n in missing)
        raise SystemExit(
            f"error: docs/{page} has no block {', '.join(repr(n) for n in missing)} to write: "
            f"put the lines {lines} where the tables should go, or leave out --write"
        )


def measured_on(what: str) -> str:
    """``Measured <date> on <machine> (<arch>), <what>.``: the first line of a table's block."""
    import datetime
    import platform

    today = datetime.date.today().isoformat()
    return f"Measured {today} on {platform.node()} ({platform.machine()}), {what}."


def publish(lines: list[str], page: str, name: str, write: bool) -> None:
    """Prints the table and, with ``write``, puts it into block ``name`` of ``docs/page``."""
    table = "\n".join(lines)
    print(table)
    if write:
        print(f"wrote {replace_block(page, name, table)}")


def save_figure(fig: Any, name: str) -> pathlib.Path:
    """Lays out a matplotlib figure, writes it to ``docs/images/name`` and closes it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    out = DOCS / "images" / name
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
