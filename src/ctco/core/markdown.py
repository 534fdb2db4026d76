"""Writing measured tables into marked blocks of markdown pages (docs/benchmarks.md, ...)."""

from __future__ import annotations

import pathlib
import re


def replace_block(path: str | pathlib.Path, name: str, text: str) -> pathlib.Path:
    """Replaces what stands between ``<!-- name:begin -->`` and ``<!-- name:end -->``."""
    path = pathlib.Path(path)
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    content = path.read_text()
    if begin not in content or end not in content:
        raise ValueError(f"{path} has no block {begin} ... {end}")
    block = f"{begin}\n{text}\n{end}"
    path.write_text(
        re.sub(re.escape(begin) + ".*?" + re.escape(end), lambda _: block, content, flags=re.S)
    )
    return path


def count(n: float, noun: str) -> str:
    """``count(1, "episode")`` -> "1 episode"; ``count(2.5, "task-minute")`` -> "2.5
    task-minutes"."""
    return f"{n:g} {noun}" + ("" if n == 1 else "s")
