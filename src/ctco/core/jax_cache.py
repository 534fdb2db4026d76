"""How ctco sets JAX up before its first computation: the compilation cache, inline CPU calls.

- The persistent compilation cache: a CTCO learner compiles four programs (5-20 s in all on a
  laptop CPU); with the cache a second run of the same configuration starts in about a second.
  Set ``CTCO_JAX_CACHE=0`` to keep it off, or ``CTCO_JAX_CACHE=/some/dir`` to choose the folder.
- Inline CPU calls: by default JAX hands every CPU computation with a matrix product to a
  worker thread and the caller waits for it, about 70 us per call on a 2-core VM; a decision is
  one such call of about 30 us, so a 500 Hz run spent most of its acting time in that handover.
  ctco runs them on the calling thread (``jax_cpu_enable_async_dispatch`` off; the GIL is still
  released while XLA computes). It takes effect only if set before JAX's CPU backend starts,
  and not where ``JAX_CPU_ENABLE_ASYNC_DISPATCH`` is set.

`configure_jax` does both; the command line and ``import ctco.agents`` call it.
"""

from __future__ import annotations

import os
import pathlib

SINGLE_THREADED_XLA = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
"""XLA_FLAGS for one thread per computation (set before JAX's first computation): one sweep
run per core, or a real-time learner that leaves the other cores to the actor and the arm."""


def use_single_threaded_xla() -> None:
    """Adds `SINGLE_THREADED_XLA` to XLA_FLAGS, before JAX's first computation, unless XLA_FLAGS
    already chooses the threading (other flags there, a dump folder say, are kept)."""
    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_cpu_multi_thread_eigen" in flags or "intra_op_parallelism_threads" in flags:
        return
    os.environ["XLA_FLAGS"] = f"{flags} {SINGLE_THREADED_XLA}".strip()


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


def run_cpu_computations_inline() -> None:
    """Turns off JAX's asynchronous CPU dispatch (see the module's docstring), unless the
    environment chooses with ``JAX_CPU_ENABLE_ASYNC_DISPATCH``."""
    if "JAX_CPU_ENABLE_ASYNC_DISPATCH" in os.environ:
        return
    import jax

    jax.config.update("jax_cpu_enable_async_dispatch", False)


def configure_jax() -> None:
    """The compilation cache and inline CPU calls, before JAX's first computation."""
    enable_compilation_cache()
    run_cpu_computations_inline()
