"""Where a sweep's runs train: ``local`` worker processes (one run each, spawned,
single-threaded XLA, told to stop when the sweep dies) or Ray tasks; and `train_run`, what each
runs."""

from __future__ import annotations

import ctypes
import multiprocessing
import multiprocessing.connection
import os
import pathlib
import signal
import sys
import traceback
from collections.abc import Callable
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from typing import Any, cast

from ctco.core.jax_cache import use_single_threaded_xla
from ctco.experiments.progress import Progress
from ctco.experiments.run_status import CHECKPOINT_EVERY, RunStatus, other_run, shorter_run
from ctco.experiments.specs import RunSpec
from ctco.training.interrupts import STOP_SIGNAL, listen_for_stop_signal, remember_ctrl_c
from ctco.training.run_dir import RunDir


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
    from ctco.core.jax_cache import configure_jax
    from ctco.experiments.train_spec import train_spec

    path = pathlib.Path(folder)
    spec = RunSpec.from_dict(spec_dict)
    other = other_run(spec, path)
    if other and not (extend and shorter_run(spec, path)):  # never train over another run
        return {"error": other}
    path.mkdir(parents=True, exist_ok=True)
    run = RunDir(path)
    run.error.unlink(missing_ok=True)  # retried
    try:
        configure_jax()
        has_checkpoint = run.holds_run()
        result = train_spec(
            spec,
            path,
            resume=has_checkpoint,
            extend=extend and has_checkpoint,
            checkpoint_every=checkpoint_every,
        )
        return {"completed": bool(result.summary["completed"])}
    except Exception as error:  # reported in error.txt, never fatal to the sweep
        run.write_error(traceback.format_exc())
        return {"error": f"{type(error).__name__}: {error}"}


Outcomes = Any  # an iterator of (RunStatus, outcome dict) as runs finish


def run_local(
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
    process dies first (killed), the run is asked to stop (`interrupts.STOP_SIGNAL`): it checkpoints
    and ends, rather than training on beside the next sweep that resumes it."""
    remember_ctrl_c()  # Ctrl-C while the run starts: it stops at its loop's first round
    stop_when_parent_dies()
    use_single_threaded_xla()  # one run per core: XLA's own pool would take every core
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
    """Asks Linux to send this process `interrupts.STOP_SIGNAL` when its parent dies (prctl
    PR_SET_PDEATHSIG), and asks for the stop at once if the parent is already gone; False
    where that is not available."""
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
    hint = {
        -signal.SIGKILL: "; out of memory?",
        1: "; it printed why above (a script that starts a sweep needs `if __name__ == "
        "'__main__':`)",
    }.get(code, "")
    error = f"the run's process died ({how}{hint}) before it returned"
    RunDir(status.folder).write_error(error)
    return {"error": error}


def run_ray(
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
            RunDir(status.folder).write_error(outcome["error"])
        yield status, outcome


def _train_run_single_threaded(
    spec_dict: dict[str, Any], folder: str, extend: bool, checkpoint_every: float | None
) -> dict[str, Any]:
    use_single_threaded_xla()  # one run per core, before this worker process first uses JAX
    return train_run(spec_dict, folder, extend, checkpoint_every)
