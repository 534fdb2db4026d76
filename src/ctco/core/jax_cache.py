"""JAX's persistent compilation cache: compiled learner programs are reused across processes.

A CTCO learner compiles four programs (5-20 s in all on a laptop CPU); with the cache a second
run of the same configuration starts in about a second. The command line turns it on; set
``CTCO_JAX_CACHE=0`` to keep it off, or ``CTCO_JAX_CACHE=/some/dir`` to choose the folder.
"""

from __future__ import annotations

import os
import pathlib

SINGLE_THREADED_XLA = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
"""XLA_FLAGS for one thread per computation (set before JAX's first computation): one sweep
run per core, or a real-time learner that leaves the other cores to the actor and the arm."""


def default_cache_dir() -> pathlib.Path:
    base = os.environ.get("XDG_CACHE_HOME") or pathlib.Path.home() / ".cache"
    return pathlib.Path(base) / "ctco" / "jax"


def enable_compilation_cache(path: str | os.PathLike[str] | None = None) -> pathlib.Path | None:
    """Turns on JAX's persistent compilation cache (in ``path`` or the default folder)."""
    setting = os.environ.get("CTCO_JAX_CACHE", "")
    if setting == "0":
        return None
    folder = pathlib.Path(path or setting or default_cache_dir())
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    import jax

    jax.config.update("jax_compilation_cache_dir", str(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
    return folder
