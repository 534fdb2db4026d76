"""Two codes side by side: temporary git worktrees of commits, for scripts that compare them."""

from __future__ import annotations

import contextlib
import subprocess
import tempfile
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@contextlib.contextmanager
def sources(old: str, new: str | None) -> Iterator[tuple[Path, Path | None, Path]]:
    """``(old's src, new's src or None for the working tree, a scratch folder)``; the
    worktrees are removed on the way out, whatever happened."""
    git = ["git", "-C", str(ROOT)]
    with tempfile.TemporaryDirectory() as tmp:
        trees = []
        try:
            for name, commit in (("old", old), ("new", new)):
                if commit is not None:
                    tree = Path(tmp) / name
                    subprocess.run(
                        [*git, "worktree", "add", "--detach", str(tree), commit], check=True
                    )
                    trees.append(tree)
            yield trees[0] / "src", (trees[1] / "src" if new else None), Path(tmp)
        finally:
            for tree in trees:
                subprocess.run([*git, "worktree", "remove", "--force", str(tree)], check=False)
