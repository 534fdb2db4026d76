"""Writing a measured table into a marked block of a docs page."""

from __future__ import annotations

import pathlib

from ctco.markdown import replace_block as replace_block_in

DOCS = pathlib.Path(__file__).resolve().parents[1] / "docs"


def replace_block(page: str, name: str, text: str) -> pathlib.Path:
    """Replaces what stands between ``<!-- name:begin -->`` and ``<!-- name:end -->``."""
    return replace_block_in(DOCS / page, name, text)
