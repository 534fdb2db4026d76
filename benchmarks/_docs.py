"""Writing a measured table into a marked block of a docs page."""

from __future__ import annotations

import pathlib
import re

DOCS = pathlib.Path(__file__).resolve().parents[1] / "docs"


def replace_block(page: str, name: str, text: str) -> pathlib.Path:
    """Replaces what stands between ``<!-- name:begin -->`` and ``<!-- name:end -->``."""
    path = DOCS / page
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    content = path.read_text()
    if begin not in content or end not in content:
        raise ValueError(f"{path} has no block {begin} ... {end}")
    block = f"{begin}\n{text}\n{end}"
    path.write_text(
        re.sub(re.escape(begin) + ".*?" + re.escape(end), lambda _: block, content, flags=re.S)
    )
    return path
