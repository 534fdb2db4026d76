"""Running a set of runs (a sweep) on this machine or on a Ray cluster, without losing any.

A sweep lives in one folder: ``sweep.json`` (its runs) and one sub-folder per run, as
`ctco train` writes it. Before doing anything the sweep reads each run's folder:

- finished (``summary.json`` says completed): kept and skipped, never redone;
- half-finished (a ``checkpoint.npz``): resumed from its checkpoint;
- failed (an ``error.txt`` with the exception): reported and skipped, or retried from its
  checkpoint with ``retry_failed``;
- foreign (its ``config.json`` has other seeds or another budget, a folder copied in from
  elsewhere): reported and skipped, never trained over;
- shorter (the same seeds trained, or being trained, for a shorter budget, with a
  checkpoint), with ``extend``: trained on from its checkpoint to the sweep's budget (without
  ``extend`` it is foreign, and a sweep folder that records the shorter budget refuses);
- new: started.

A run that raises writes ``error.txt`` and the sweep goes on with the others. Stopping a sweep
(Ctrl-C) checkpoints the runs in progress; starting it again continues them.

Backends: ``local`` runs ``workers`` runs at once in worker processes with single-threaded XLA
(one run per core); ``ray`` sends each run as a Ray task asking for one CPU to the cluster at
``address`` (a local Ray instance if None), writing to the same folder (a shared file system
on a real cluster).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import pathlib
import shutil
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace

from ctco.experiments.backends import (
    run_in_child,
    run_local,
    run_ray,
    stop_when_parent_dies,
    train_run,
)
from ctco.experiments.planning import (
    check_own_folders,
    check_same_sweep,
    in_start_order,
    plan_runs,
    seeds_first,
)
from ctco.experiments.progress import Progress
from ctco.experiments.run_status import CHECKPOINT_EVERY, RunStatus, resumes, status_of
from ctco.experiments.specs import RunSpec
from ctco.training.run_dir import RunDir


def archive_sweep(
    root: pathlib.Path | str, dest: pathlib.Path | str, *, models: bool = False
) -> list[str]:
    """Copies the finished runs of the sweep in ``root`` to ``dest`` without their checkpoints
    (`RunDir.archived_files`: what `ctco report` reads, and with ``models`` the trained agents):
    kilobytes per run, to keep under version control. ``dest`` is a sweep folder that `ctco
    report` reads as it reads ``root``; copied back into a sweep folder, its runs count as done.
    Returns the runs copied."""
    root, dest = pathlib.Path(root), pathlib.Path(dest)
    if dest.resolve() == root.resolve():
        raise ValueError(f"the archive {dest} is the sweep folder itself; name another folder")
    if not root.exists():
        raise ValueError(f"there is no folder {root}")
    if not (root / "sweep.json").exists():
        raise ValueError(f"{root} is not a sweep folder (it has no sweep.json)")
    specs = [RunSpec.from_dict(d) for d in json.loads((root / "sweep.json").read_text()).values()]
    dest.mkdir(parents=True, exist_ok=True)
    check_same_sweep(dest, specs, suggest_extend=False)
    copied = []
    for spec in specs:
        if status_of(spec, root).state != "done":
            continue
        (dest / spec.folder).mkdir(exist_ok=True)
        for path in RunDir(root / spec.folder).archived_files(models):
            if path.exists():
                shutil.copyfile(path, dest / spec.folder / path.name)
        copied.append(spec.folder)
    return copied


@dataclass
class SweepResult:
    done: list[str]
    failed: dict[str, str]
    skipped_failed: list[str]


def run_sweep(
    runs: Sequence[RunSpec],
    root: str | pathlib.Path,
    *,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    retry_failed: bool = False,
    extend: bool = False,
    say: Callable[[str], None] = print,
    report_every: float = 300.0,
    checkpoint_every: float | None = CHECKPOINT_EVERY,
) -> SweepResult:
    """Runs what is not finished yet; returns what finished and what failed. Says how far it
    has got when it starts, whenever a run ends and every ``report_every`` wall seconds. With
    ``extend``, runs the folder holds for a shorter budget are trained on to the sweep's. Each
    run checkpoints every ``checkpoint_every`` task seconds (None: at its end and when
    stopped)."""
    _refuse_inside_a_run_process()
    _hear_ctrl_c()
    root = pathlib.Path(root)
    check_own_folders(runs)
    if root.exists() and not root.is_dir():
        raise ValueError(f"the sweep folder {root} is a file; name a folder")
    root.mkdir(parents=True, exist_ok=True)
    with _only_sweep_in(root):
        return _run_sweep(
            runs,
            root,
            backend,
            workers,
            address,
            retry_failed,
            extend,
            say,
            report_every,
            checkpoint_every,
        )


def _refuse_inside_a_run_process() -> None:
    """A run's process starts by importing the script that started the sweep (multiprocessing's
    spawn does); a script that calls `run_sweep` at its top level would start a sweep there."""
    importing_main_script = sys.modules.get("__mp_main__")  # only while spawn imports it
    if importing_main_script not in (None, sys.modules.get("__main__")):
        raise RuntimeError(
            "run_sweep was called again in a run's process, which imports the script that "
            "started the sweep: put the script's call under `if __name__ == '__main__':`"
        )


def _hear_ctrl_c() -> None:
    """A program a shell starts in the background (``nohup ctco sweep ... &``) ignores SIGINT,
    and so would every run it starts; a sweep is stopped with SIGINT (Ctrl-C, ``kill -INT``),
    so it hears it again, and its runs with it."""
    is_main = threading.current_thread() is threading.main_thread()
    if is_main and signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


@contextlib.contextmanager
def _only_sweep_in(root: pathlib.Path) -> Iterator[None]:
    """Holds ``root/sweep.lock`` while a sweep runs there: a second sweep started on the same
    folder is refused rather than training the same runs twice (the lock goes with the
    process, however it ends)."""
    with (root / "sweep.lock").open("a+") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.seek(0)
            raise ValueError(
                f"another sweep is running in {root} (process {lock.read().strip() or '?'}); "
                "wait for it to end or stop it first"
            ) from None
        lock.truncate(0)
        lock.write(str(os.getpid()))
        lock.flush()
        yield


def _run_sweep(
    runs: Sequence[RunSpec],
    root: pathlib.Path,
    backend: str,
    workers: int | None,
    address: str | None,
    retry_failed: bool,
    extend: bool,
    say: Callable[[str], None],
    report_every: float,
    checkpoint_every: float | None,
) -> SweepResult:
    check_same_sweep(root, runs, extend)
    statuses = [status_of(spec, root, extend) for spec in runs]
    skipped, retried = [], set()
    for s in (s for s in statuses if s.state == "foreign"):
        skipped.append(s.spec.folder)
        say(f"sweep: skipped: {s.error}")
    for s in (s for s in statuses if s.state == "failed"):
        if retry_failed:  # its error.txt goes when it starts again (`train_run`)
            retried.add(s.folder.name)
        else:
            skipped.append(s.spec.folder)
            say(f"sweep: {s.spec.folder} failed before ({s.error}); --retry-failed to retry")
    ordered = in_start_order(statuses)
    todo = [
        replace(s, checkpoint_every=checkpoint_every)
        for s in ordered
        if s.state in ("new", "partial", "shorter") or s.folder.name in retried
    ]
    done = [s.spec.folder for s in statuses if s.state == "done"]
    workers = workers or max(1, (os.cpu_count() or 1))
    skipped_folders = [s.folder for s in statuses if s.spec.folder in skipped]
    progress = Progress(ordered, say, failed=skipped_folders, every=report_every, workers=workers)
    failed: dict[str, str] = {}
    run_all = run_local if backend == "local" else run_ray if backend == "ray" else None
    if run_all is None:
        raise ValueError(f"backend must be 'local' or 'ray', got {backend!r}")
    for status, outcome in run_all(todo, workers, address, progress):
        progress.finished(status.folder, outcome)
        if "error" in outcome:
            failed[status.spec.folder] = outcome["error"]
            say(f"sweep: {status.spec.folder} failed: {outcome['error']}")
        elif outcome.get("completed"):
            done.append(status.spec.folder)
    progress.report()
    return SweepResult(done, failed, skipped)


__all__ = [  # the sweep's own calls, and what it was one module with
    "CHECKPOINT_EVERY",
    "Progress",
    "RunStatus",
    "SweepResult",
    "archive_sweep",
    "check_own_folders",
    "check_same_sweep",
    "in_start_order",
    "plan_runs",
    "resumes",
    "run_in_child",
    "run_local",
    "run_ray",
    "run_sweep",
    "seeds_first",
    "status_of",
    "stop_when_parent_dies",
    "train_run",
]
