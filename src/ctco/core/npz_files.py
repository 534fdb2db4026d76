"""ctco's files of arrays (saved models, checkpoints): written whole, verified, read with a
clear word when they are not what they should be.

A file is written to ``NAME.tmp.npz``, read back (every member's CRC checked), and only then
moved over ``NAME.npz``; with ``keep_previous`` the file it replaces stays beside it as
``NAME.previous.npz``, so a checkpoint damaged later (a disk error, a copy cut short) still
has the one before it to fall back to (`read_checkpoint`; the damaged file is kept as
``NAME.damaged.npz``).
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import sys
import zipfile
from typing import Any

import numpy as np

META = "__meta__"
"""The entry that holds the file's JSON description (agent, config, task, seeds)."""


class DamagedFileError(ValueError):
    """A ctco file that cannot be read: cut short, bytes changed, or not an npz archive."""


def previous_of(path: pathlib.Path) -> pathlib.Path:
    """``checkpoint.npz`` -> ``checkpoint.previous.npz``."""
    return path.with_name(f"{path.stem}.previous{path.suffix}")


def damaged_of(path: pathlib.Path) -> pathlib.Path:
    """``checkpoint.npz`` -> ``checkpoint.damaged.npz``."""
    return path.with_name(f"{path.stem}.damaged{path.suffix}")


def write_npz(
    path: pathlib.Path, arrays: dict[str, np.ndarray], meta: dict[str, Any], keep_previous: bool
) -> pathlib.Path:
    """Writes ``arrays`` and ``meta`` to ``path`` whole: nothing is replaced until the new file
    has been read back intact."""
    tmp = path.with_name(f"{path.stem}.tmp{path.suffix}")
    text = json.dumps(meta, default=json_default)
    np.savez(tmp, **arrays, **{META: np.array(text)})  # type: ignore[arg-type]
    _check_intact(tmp)
    if keep_previous and path.exists():  # a second name for it: `path` never goes missing
        previous = previous_of(path)
        previous.unlink(missing_ok=True)
        try:
            os.link(path, previous)
        except OSError:  # a file system without hard links
            shutil.copyfile(path, previous)
    tmp.replace(path)
    return path


def json_default(value: Any) -> Any:
    """NumPy scalars and arrays (and tuples) as JSON takes them: ``json.dumps(default=...)``."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple):
        return list(value)
    raise TypeError(f"not JSON serializable: {value!r}")


def read_npz(path: pathlib.Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """``(meta, arrays)`` of a ctco file; `DamagedFileError` naming the file and what is wrong."""
    try:
        _check_intact(path)
        with np.load(path, allow_pickle=False) as f:
            if META not in f.files:
                raise DamagedFileError(
                    f"{path} is an npz archive but not a ctco file (it has no {META} entry); "
                    "ctco writes them with agent.save(path) and in a run's folder"
                )
            meta = json.loads(str(f[META]))
            arrays = {k: f[k] for k in f.files if k != META}
    except DamagedFileError:
        raise
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as error:
        raise DamagedFileError(f"{path} cannot be read: {_why(error)}") from None
    return meta, arrays


def read_checkpoint(path: pathlib.Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """A run's checkpoint, or, when it is damaged, the previous one, saying so on stderr."""
    try:
        return read_npz(path)
    except DamagedFileError as damaged:
        previous = previous_of(path)
        if not previous.exists():
            raise DamagedFileError(
                f"{damaged}; there is no previous checkpoint ({previous.name}) to fall back to: "
                "start the run again (--overwrite)"
            ) from None
        try:
            out = read_npz(previous)
        except DamagedFileError as also:
            raise DamagedFileError(f"{damaged}; and the previous one: {also}") from None
        kept = damaged_of(path)
        path.replace(kept)  # never the next checkpoint's "previous"
        shutil.copyfile(previous, path)
        print(
            f"ctco: {path} is damaged ({_why_short(damaged)}); resuming from the previous "
            f"checkpoint {previous} (the damaged file is kept as {kept.name})",
            file=sys.stderr,
        )
        return out


def _check_intact(path: pathlib.Path) -> None:
    try:
        with zipfile.ZipFile(path) as archive:
            bad = archive.testzip()
    except zipfile.BadZipFile:
        raise DamagedFileError(
            f"{path} cannot be read: it is not an npz archive (cut short, or another kind of file)"
        ) from None
    except (OSError, EOFError, ValueError) as error:
        raise DamagedFileError(f"{path} cannot be read: {_why(error)}") from None
    if bad is not None:
        raise DamagedFileError(
            f"{path} cannot be read: its entry {bad!r} is damaged (CRC mismatch)"
        )


def _why(error: BaseException) -> str:
    return f"{type(error).__name__}: {error}"


def _why_short(damaged: DamagedFileError) -> str:
    return str(damaged).split(": ", 1)[-1]
