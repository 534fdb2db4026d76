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
import ctypes
import fcntl
import json
import multiprocessing
import multiprocessing.connection
import os
import pathlib
import shutil
import signal
import sys
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from typing import Any, cast

from ctco.experiments import RunSpec, split_seeds
from ctco.jax_cache import SINGLE_THREADED_XLA
from ctco.run_log import last_task_seconds

CHECKPOINT_EVERY = 600.0
"""Task seconds between a sweep's run checkpoints, by default: what a kill -9 can cost."""


@dataclass(frozen=True)
class RunStatus:
    spec: RunSpec
    folder: pathlib.Path
    state: str
    """``done``, ``partial``, ``failed``, ``new``, ``shorter`` (the same seeds for a shorter
    budget, to extend), or ``foreign``: the folder holds another run (other seeds or another
    budget), which the sweep never trains over, not even to retry."""
    error: str = ""
    extends: bool = False
    """Whether training it extends a shorter run (``shorter``, or ``failed`` while extending)."""
    checkpoint_every: float | None = CHECKPOINT_EVERY
    """Task seconds between the run's checkpoints (None: only at its end and when stopped)."""


def status_of(spec: RunSpec, root: pathlib.Path, extend: bool = False) -> RunStatus:
    """What the run's folder says about it (a folder whose ``config.json`` has other seeds or
    another budget than the spec, one copied in from elsewhere, is ``foreign``, never done;
    with ``extend``, one of the same seeds and a shorter budget is ``shorter``)."""
    folder = root / spec.folder
    try:
        other = _other_run(spec, folder)
        is_shorter = bool(other) and _shorter_run(spec, folder)
        summary = folder / "summary.json"
        completed = summary.exists() and _completed(json.loads(summary.read_text()), spec)
    except ValueError as error:  # a JSON file cut short
        return RunStatus(spec, folder, "foreign", f"{folder}: unreadable ({error})")
    extendable = is_shorter and _extendable(folder)
    shorter = extend and extendable
    if extend and is_shorter and not extendable:
        other += " (it has no checkpoint to extend from: an archived copy?)"
    elif extendable and not extend:
        other += ", or extend it to this budget (--extend)"
    elif shorter:
        other = ""
    if other:
        return RunStatus(spec, folder, "foreign", other)
    if completed:
        return RunStatus(spec, folder, "done")
    if (folder / "error.txt").exists():
        last = (folder / "error.txt").read_text().strip().splitlines()
        return RunStatus(spec, folder, "failed", last[-1] if last else "", extends=shorter)
    if shorter:
        return RunStatus(spec, folder, "shorter", extends=True)
    if (folder / "checkpoint.npz").exists():
        return RunStatus(spec, folder, "partial")
    return RunStatus(spec, folder, "new")


def _completed(summary: dict[str, Any], spec: RunSpec) -> bool:
    """Whether the summary is of the spec's run finished (a summary that names no budget, as
    hand-made ones may, is taken to be of the spec's)."""
    budget = spec.minutes * 60.0
    return bool(summary.get("completed")) and summary.get("task_seconds", budget) == budget


def _shorter_run(spec: RunSpec, folder: pathlib.Path) -> bool:
    """Whether ``folder`` holds the spec's seeds trained for a shorter budget."""
    config = json.loads((folder / "config.json").read_text())
    budget = float(config.get("task_seconds", float("inf")))
    return list(config.get("seeds", [])) == list(spec.seeds) and budget < spec.minutes * 60.0


def _other_run(spec: RunSpec, folder: pathlib.Path) -> str:
    """Why the run in ``folder`` is not the one ``spec`` asks for ('' when it is, or when the
    folder has no ``config.json`` yet)."""
    path = folder / "config.json"
    if not path.exists():
        return ""
    config = json.loads(path.read_text())
    have = (list(config.get("seeds", [])), float(config.get("task_seconds", -1.0)))
    want = (list(spec.seeds), spec.minutes * 60.0)
    if have == want:
        return ""
    return (
        f"{folder} holds a run of seeds {have[0]} for {have[1]:g} task-s, not the sweep's "
        f"seeds {want[0]} for {want[1]:g} task-s; move it away or use another --out"
    )


def train_run(
    spec_dict: dict[str, Any],
    folder: str,
    extend: bool = False,
    checkpoint_every: float | None = CHECKPOINT_EVERY,
) -> dict[str, Any]:
    """Trains one run into ``folder`` (resuming it if it has a checkpoint; with ``extend``, a
    run of the same seeds and a shorter budget is trained on to the spec's), checkpointing
    every ``checkpoint_every`` task seconds; never raises:
    an exception is written to ``folder/error.txt`` and returned as ``{"error": ...}``."""
    from ctco.agents import AGENTS
    from ctco.config import parse_settings
    from ctco.jax_cache import enable_compilation_cache

    path = pathlib.Path(folder)
    spec = RunSpec.from_dict(spec_dict)
    other = _other_run(spec, path)
    if other and not (extend and _shorter_run(spec, path)):  # never train over another run
        return {"error": other}
    path.mkdir(parents=True, exist_ok=True)
    (path / "error.txt").unlink(missing_ok=True)  # retried
    try:
        enable_compilation_cache()
        cls = AGENTS[spec.agent]
        settings = parse_settings(cls.config_class, spec.setting_strings())
        agent = cls(spec.task, hz=spec.hz, seeds=list(spec.seeds), **settings)
        has_checkpoint = (path / "checkpoint.npz").exists()
        result = agent.learn(
            spec.minutes * 60.0,
            run_dir=path,
            resume=has_checkpoint,
            extend=extend and has_checkpoint,
            checkpoint_every=checkpoint_every,
            progress=False,
        )
        return {"completed": bool(result.summary["completed"])}
    except Exception as error:  # reported in error.txt, never fatal to the sweep
        (path / "error.txt").write_text(traceback.format_exc())
        return {"error": f"{type(error).__name__}: {error}"}


ARCHIVED_FILES = ("config.json", "metrics.csv", "eval.csv", "summary.json")
"""What `archive_sweep` keeps of a finished run: all that `ctco report` reads for its tables
and curves (``model.npz`` too on request, for figures drawn from trained policies)."""


def archive_sweep(
    root: pathlib.Path | str, dest: pathlib.Path | str, *, models: bool = False
) -> list[str]:
    """Copies the finished runs of the sweep in ``root`` to ``dest`` without their checkpoints:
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
    _check_same_sweep(dest, specs, suggest_extend=False)
    names = ARCHIVED_FILES + (("model.npz",) if models else ())
    copied = []
    for spec in specs:
        if status_of(spec, root).state != "done":
            continue
        (dest / spec.folder).mkdir(exist_ok=True)
        for name in names:
            if (root / spec.folder / name).exists():
                shutil.copyfile(root / spec.folder / name, dest / spec.folder / name)
        copied.append(spec.folder)
    return copied


@dataclass
class SweepResult:
    done: list[str]
    failed: dict[str, str]
    skipped_failed: list[str]


class Progress:
    """Runs done / running / failed / waiting, the task time trained, and the time left.

    Task time is counted per seed (seed-task-seconds: a 5-seed population's task second is
    five), so populations and parts of one seed (`split_seeds`) weigh what they cost. A run
    counts as far as its metrics say (its latest episode), so a sweep of a few long runs
    shows progress long before the first of them finishes. The time left comes from the pace
    of one run so far (seed-task-seconds per wall second of a busy worker, since this sweep
    started): the unfinished runs, in the order they are started, are laid onto ``workers``
    workers, each run going to the worker that frees up first, and the last to finish sets the
    time. So the estimate stays right when fewer runs than workers are left."""

    def __init__(
        self,
        statuses: Sequence[RunStatus],
        say: Callable[[str], None],
        *,
        failed: Sequence[pathlib.Path] = (),
        every: float = 300.0,
        workers: int = 1,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.budget = {s.folder: s.spec.minutes * 60.0 for s in statuses}
        self.seeds = {s.folder: len(s.spec.seeds) for s in statuses}
        self.done = {s.folder for s in statuses if s.state == "done"}
        self.failed = set(failed)
        self.say, self.every, self.workers, self.clock = say, every, workers, clock
        self._running, self.busy_seconds, self._since = 0, 0.0, clock()
        self.seconds_at_start = self.task_seconds()[0]

    @property
    def running(self) -> int:
        return self._running

    @running.setter
    def running(self, count: int) -> None:
        self._count_busy_time()
        self._running = count

    def _count_busy_time(self) -> None:
        now = self.clock()
        self.busy_seconds += self._running * (now - self._since)
        self._since = now

    def finished(self, folder: pathlib.Path, outcome: dict[str, Any]) -> None:
        self.running -= 1
        if "error" in outcome:
            self.failed.add(folder)
        elif outcome.get("completed"):
            self.done.add(folder)

    def task_seconds(self) -> tuple[float, float]:
        """Seed-task-seconds trained and left (a failed run owes nothing)."""
        trained, lefts = self._trained_and_left()
        return trained, sum(lefts)

    def _trained_and_left(self) -> tuple[float, list[float]]:
        """Seed-task-seconds trained, and what each run still owes in the order the sweep starts
        them (a failed run owes nothing)."""
        reached = {f: b if f in self.done else self._reached(f, b) for f, b in self.budget.items()}
        lefts = [
            (self.budget[f] - r) * self.seeds[f] for f, r in reached.items() if f not in self.failed
        ]
        return sum(r * self.seeds[f] for f, r in reached.items()), lefts

    def wall_seconds_left(self, lefts: Sequence[float], trained_here: float) -> float | None:
        """The time until the last run ends at this sweep's pace per busy worker (None before
        any pace is known): runs go in order to the worker that frees up first."""
        self._count_busy_time()
        if trained_here <= 0 or self.busy_seconds <= 0:
            return None
        pace = trained_here / self.busy_seconds
        free_at = [0.0] * max(1, self.workers)
        for left in lefts:
            first = free_at.index(min(free_at))
            free_at[first] += left / pace
        return max(free_at)

    def report(self) -> None:
        waiting = len(self.budget) - len(self.done) - len(self.failed) - self.running
        trained, lefts = self._trained_and_left()
        left = sum(lefts)
        line = (
            f"sweep: {len(self.done)}/{len(self.budget)} done, {self.running} running, "
            f"{len(self.failed)} failed, {max(0, waiting)} waiting; "
            f"{trained:,.0f} of {trained + left:,.0f} seed-task-s"
        )
        # a resumed run first cuts its metrics back to its checkpoint
        self.seconds_at_start = min(self.seconds_at_start, trained)
        wall_left = self.wall_seconds_left(lefts, trained - self.seconds_at_start)
        if left > 0 and wall_left is not None:
            line += f", about {_duration(wall_left)} left"
        self.say(line)

    @staticmethod
    def _reached(folder: pathlib.Path, budget: float) -> float:
        return min(budget, last_task_seconds(folder / "metrics.csv"))


def _duration(seconds: float) -> str:
    minutes = seconds / 60.0
    return f"{minutes:.0f} min" if minutes < 90 else f"{minutes / 60:.1f} h"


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
    _check_same_sweep(root, runs, extend)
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
    run_all = _run_local if backend == "local" else _run_ray if backend == "ray" else None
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


Outcomes = Any  # an iterator of (RunStatus, outcome dict) as runs finish


def _run_local(
    todo: list[RunStatus],
    workers: int,
    address: str | None,
    progress: Progress,
    child: Callable[[dict[str, Any], str, Connection, bool, float | None], None] | None = None,
) -> Outcomes:
    """Each run in a process of its own (spawned), at most ``workers`` at a time.

    A process of its own, not a pool: a run whose process dies (killed for memory, a crash in
    native code) is named with its exit code and the others go on; and a Ctrl-C, which reaches
    every process of the group, finds no idle worker to kill. The runs checkpoint and return;
    none starts after it."""
    context = multiprocessing.get_context("spawn")
    waiting = list(todo)
    running: dict[int, tuple[BaseProcess, Connection, RunStatus]] = {}
    stopping = interrupted = False
    try:
        while waiting or running:
            while waiting and len(running) < workers and not stopping:
                status = waiting.pop(0)
                receiver, sender = context.Pipe(duplex=False)
                args = (
                    status.spec.as_dict(),
                    str(status.folder),
                    sender,
                    status.extends,
                    status.checkpoint_every,
                )
                started: BaseProcess = context.Process(target=child or run_in_child, args=args)
                started.start()
                sender.close()
                running[started.sentinel] = (started, receiver, status)
            progress.running = len(running)
            if not running:
                break
            progress.report()  # at the start, after a run ended, or every `every` seconds
            try:
                ended = multiprocessing.connection.wait(list(running), timeout=progress.every)
            except KeyboardInterrupt:  # the runs had it too: they checkpoint and return
                stopping = interrupted = True
                continue
            for sentinel in ended:
                process, receiver, status = running.pop(cast(int, sentinel))
                outcome = _outcome(process, receiver, status)
                stopping |= outcome.get("completed") is False  # stopped early: Ctrl-C
                yield status, outcome
    finally:  # however the sweep ends, no run is left behind half-written
        for process, _, _ in running.values():
            process.join()
    if interrupted:
        progress.report()
        raise KeyboardInterrupt


def run_in_child(
    spec_dict: dict[str, Any],
    folder: str,
    sender: Connection,
    extend: bool = False,
    checkpoint_every: float | None = CHECKPOINT_EVERY,
) -> None:
    """A run's process: single-threaded XLA, `train_run`, its outcome sent back. If the sweep's
    process dies first (killed), the run is asked to stop (`loop.STOP_SIGNAL`): it checkpoints
    and ends, rather than training on beside the next sweep that resumes it."""
    stop_when_parent_dies()
    _single_threaded_xla()
    try:
        outcome = train_run(spec_dict, folder, extend, checkpoint_every)
    except KeyboardInterrupt:  # a second Ctrl-C: stopped at once, its checkpoint kept
        outcome = {"completed": False}
    try:
        sender.send(outcome)
        sender.close()
    except OSError:  # the sweep is gone (killed): the run's files say all there is to say
        pass


def stop_when_parent_dies() -> bool:
    """Asks Linux to send this process `loop.STOP_SIGNAL` when its parent dies (prctl
    PR_SET_PDEATHSIG), and asks for the stop at once if the parent is already gone; False
    where that is not available."""
    from ctco.loop import STOP_SIGNAL, listen_for_stop_signal

    listen_for_stop_signal()
    if not sys.platform.startswith("linux"):
        return False
    parent = multiprocessing.parent_process()
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        armed = bool(libc.prctl(_PR_SET_PDEATHSIG, int(STOP_SIGNAL), 0, 0, 0) == 0)
    except (OSError, AttributeError):
        return False
    if parent is not None and os.getppid() != parent.pid:  # it died before prctl
        os.kill(os.getpid(), STOP_SIGNAL)
    return armed


_PR_SET_PDEATHSIG = 1


def _outcome(process: BaseProcess, receiver: Connection, status: RunStatus) -> dict[str, Any]:
    """What the run's process sent, or, if it died without a word, an error naming how."""
    process.join()
    try:
        return cast(dict[str, Any], receiver.recv())
    except EOFError:  # it closed the pipe by dying
        pass
    code = process.exitcode or 0
    if code == -signal.SIGINT:  # a Ctrl-C before its loop was there to checkpoint: not failed
        return {"completed": False}
    how = f"killed by {signal.Signals(-code).name}" if code < 0 else f"exit code {code}"
    memory = "; out of memory?" if code == -signal.SIGKILL else ""
    error = f"the run's process died ({how}{memory}) before it returned"
    status.folder.mkdir(parents=True, exist_ok=True)
    (status.folder / "error.txt").write_text(error + "\n")
    return {"error": error}


def _run_ray(
    todo: list[RunStatus], workers: int, address: str | None, progress: Progress
) -> Outcomes:
    try:
        import ray
    except ImportError:
        raise ValueError("the ray backend needs Ray: pip install 'ctco[ray]'") from None
    if not ray.is_initialized():
        if address is None:  # Ray's workers run at nice 15 by default: starved on a busy machine
            os.environ.setdefault("RAY_worker_niceness", "0")
        ray.init(address=address)
    remote = ray.remote(num_cpus=1)(_train_run_single_threaded)
    pending = {
        remote.remote(s.spec.as_dict(), str(s.folder.resolve()), s.extends, s.checkpoint_every): s
        for s in todo
    }
    cpus = int(ray.cluster_resources().get("CPU", 1))
    progress.workers = cpus
    while pending:
        progress.running = min(len(pending), cpus)
        progress.report()  # at the start, after a run ended, or every `every` seconds
        ready, _ = ray.wait(list(pending), num_returns=1, timeout=progress.every)
        if not ready:
            continue
        status = pending.pop(ready[0])
        try:
            outcome = ray.get(ready[0])
        except Exception as error:  # the task's worker died: the run failed, the sweep goes on
            outcome = {"error": f"the run's Ray task failed: {type(error).__name__}: {error}"}
            status.folder.mkdir(parents=True, exist_ok=True)
            (status.folder / "error.txt").write_text(outcome["error"] + "\n")
        yield status, outcome


def _single_threaded_xla() -> None:
    """One run per core: with XLA's own thread pool every run would use every core."""
    os.environ.setdefault("XLA_FLAGS", SINGLE_THREADED_XLA)


def _train_run_single_threaded(
    spec_dict: dict[str, Any], folder: str, extend: bool, checkpoint_every: float | None
) -> dict[str, Any]:
    _single_threaded_xla()  # before this worker process first uses JAX
    return train_run(spec_dict, folder, extend, checkpoint_every)


def plan_runs(
    runs: Sequence[RunSpec],
    root: pathlib.Path,
    seeds_per_run: int | None = None,
    extend: bool = False,
) -> list[RunSpec]:
    """The runs to train for ``runs`` in the sweep folder ``root``: each configuration as the
    folder already holds it, whole (its folder exists) or in parts (listed in ``sweep.json``;
    with ``extend``, parts of a shorter budget too, now with the longer one), so that no seed
    is trained twice; any other whole, or in parts of ``seeds_per_run`` seeds (`split_seeds`)."""
    stored_path = root / "sweep.json"
    stored = json.loads(stored_path.read_text()) if stored_path.exists() else {}
    held = [RunSpec.from_dict(d) for d in stored.values()]
    planned: list[RunSpec] = []
    for run in runs:
        parts = [
            replace(h, minutes=run.minutes)
            for h in held
            if h.part
            and h.configuration == run.configuration
            and _same_budget(h, run, extend)
            and set(h.seeds) <= set(run.seeds)
        ]
        whole_held = (root / run.folder).exists()
        if whole_held or not (parts or seeds_per_run):
            planned.append(run)
            continue
        covered = {s for h in parts for s in h.seeds}
        rest = tuple(s for s in run.seeds if s not in covered)
        planned += parts
        if rest:
            new = split_seeds(replace(run, seeds=rest), seeds_per_run or len(rest))
            planned += [replace(r, part=True) for r in new] if parts else new
    return planned


def _extendable(folder: pathlib.Path) -> bool:
    """Whether a shorter run in ``folder`` can be trained on: from its checkpoint, or afresh if
    it never wrote one; not a finished run without its checkpoint (an archived copy)."""
    return (folder / "checkpoint.npz").exists() or not (folder / "summary.json").exists()


def _can_extend(folder: pathlib.Path, spec: RunSpec) -> bool:
    """Whether ``folder`` can become ``spec``'s run by extending: nothing trained there yet, an
    extension begun, or the spec's seeds trained for less, extendable."""
    try:
        if not _other_run(spec, folder):
            return True
        return _shorter_run(spec, folder) and _extendable(folder)
    except ValueError:  # an unreadable config.json: status_of reports it
        return False


def _longer(stored: dict[str, Any], spec: dict[str, Any]) -> bool:
    """Whether ``spec`` is the run ``stored`` with a longer budget."""
    try:
        old, new = RunSpec.from_dict(stored), RunSpec.from_dict(spec)
    except (KeyError, TypeError, ValueError):
        return False
    return old.minutes < new.minutes and replace(old, minutes=new.minutes) == new


def in_start_order(todo: Sequence[RunStatus]) -> list[RunStatus]:
    """The runs to train with those that resume from a checkpoint (``partial``, ``shorter``,
    and a ``failed`` one that left a checkpoint, for ``--retry-failed``) first, the rest after
    them, each group in the plan's order: a sweep started again first finishes what it had
    begun, so a stop costs the fewest unfinished runs."""
    return sorted(todo, key=lambda status: not resumes(status))


def resumes(status: RunStatus) -> bool:
    """Whether training the run goes on from a checkpoint rather than from its first step."""
    if status.state in ("partial", "shorter"):
        return True
    return status.state == "failed" and (status.folder / "checkpoint.npz").exists()


def seeds_first(runs: Sequence[RunSpec]) -> list[RunSpec]:
    """The runs with every configuration's first seed before any second seed, and so on (a
    stable sort by a run's first seed): a sweep of one-seed parts stopped midway has then
    trained each configuration about as far as the others."""
    return sorted(runs, key=lambda run: min(run.seeds))


def check_own_folders(runs: Sequence[RunSpec]) -> None:
    """Two runs of one sweep must never train into one folder."""
    seen: dict[str, RunSpec] = {}
    for run in runs:
        if run.folder in seen:
            raise ValueError(
                f"two runs of the sweep would train into {run.folder} ({seen[run.folder].label!r} "
                f"and {run.label!r}): does a --set fix a setting that the experiment varies?"
            )
        seen[run.folder] = run


def _same_budget(held: RunSpec, run: RunSpec, extend: bool) -> bool:
    """Whether ``held`` is ``run``'s budget, or, extending, a shorter one."""
    return held.minutes == run.minutes or (extend and held.minutes < run.minutes)


def _check_same_sweep(
    root: pathlib.Path, runs: Sequence[RunSpec], extend: bool = False, suggest_extend: bool = True
) -> None:
    """``sweep.json`` records the runs; a folder holds one sweep (more runs may be added;
    extending, a run recorded with a shorter budget is recorded again with the longer one
    where its folder can be extended, and stays as it was where it cannot)."""
    path = root / "sweep.json"
    mine = {r.folder: r.as_dict() for r in runs}
    if path.exists():
        stored = json.loads(path.read_text())
        for name, spec in list(mine.items()):
            if name not in stored or stored[name] == spec:
                continue
            longer = _longer(stored[name], spec)
            if extend and longer:
                if not _can_extend(root / name, RunSpec.from_dict(spec)):
                    mine[name] = stored[name]  # it stays the shorter run (skipped as foreign)
                continue
            hint = " or extend it to this budget (--extend)" if suggest_extend and longer else ""
            raise ValueError(
                f"{root} already holds run {name} with other settings ({stored[name]}); "
                f"use another folder for a sweep with another budget or seeds{hint}"
            )
        split = [r for r in runs if r.part]
        for name, spec in list(stored.items()):  # a run never started, now trained in parts
            whole = RunSpec.from_dict(spec)
            planned = any(
                whole.configuration == r.configuration and _same_budget(whole, r, extend)
                for r in split
            )
            if planned and not whole.part and not (root / name).exists():
                del stored[name]
        mine = {**stored, **mine}
    partial = path.with_name("sweep.json.partial")  # a kill midway leaves the old file whole
    partial.write_text(json.dumps(mine, indent=2))
    partial.replace(path)
