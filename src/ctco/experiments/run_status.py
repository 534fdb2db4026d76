"""What a run's folder says about it, before a sweep touches it: done, partial, failed,
new, shorter (to extend) or foreign (another run's, never trained over)."""

from __future__ import annotations

import pathlib
from dataclasses import dataclass

from ctco.experiments.specs import RunSpec
from ctco.training.run_dir import RunDir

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
    run = RunDir(folder)
    try:
        other = other_run(spec, folder)
        is_shorter = bool(other) and shorter_run(spec, folder)
        completed = run.summary.exists() and run.completed(spec.minutes * 60.0)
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
    failure = run.last_error()
    if failure is not None:
        return RunStatus(spec, folder, "failed", failure, extends=shorter)
    if shorter:
        return RunStatus(spec, folder, "shorter", extends=True)
    if run.holds_run():
        return RunStatus(spec, folder, "partial")
    return RunStatus(spec, folder, "new")


def shorter_run(spec: RunSpec, folder: pathlib.Path) -> bool:
    """Whether ``folder`` holds the spec's seeds trained for a shorter budget."""
    config = RunDir(folder).read_config()
    budget = float(config.get("task_seconds", float("inf")))
    return list(config.get("seeds", [])) == list(spec.seeds) and budget < spec.minutes * 60.0


def other_run(spec: RunSpec, folder: pathlib.Path) -> str:
    """Why the run in ``folder`` is not the one ``spec`` asks for ('' when it is, or when the
    folder has no ``config.json`` yet)."""
    config = RunDir(folder).read_config()
    if not config:
        return ""
    have = (list(config.get("seeds", [])), float(config.get("task_seconds", -1.0)))
    want = (list(spec.seeds), spec.minutes * 60.0)
    if have == want:
        return ""
    return (
        f"{folder} holds a run of seeds {have[0]} for {have[1]:g} task-s, not the sweep's "
        f"seeds {want[0]} for {want[1]:g} task-s; move it away or use another --out"
    )


def _extendable(folder: pathlib.Path) -> bool:
    """Whether a shorter run in ``folder`` can be trained on: from its checkpoint, or afresh if
    it never wrote one; not a finished run without its checkpoint (an archived copy)."""
    run = RunDir(folder)
    return run.holds_run() or not run.summary.exists()


def can_extend(folder: pathlib.Path, spec: RunSpec) -> bool:
    """Whether ``folder`` can become ``spec``'s run by extending: nothing trained there yet, an
    extension begun, or the spec's seeds trained for less, extendable."""
    try:
        if not other_run(spec, folder):
            return True
        return shorter_run(spec, folder) and _extendable(folder)
    except ValueError:  # an unreadable config.json: status_of reports it
        return False


def resumes(status: RunStatus) -> bool:
    """Whether training the run goes on from a checkpoint rather than from its first step."""
    if status.state in ("partial", "shorter"):
        return True
    return status.state == "failed" and RunDir(status.folder).holds_run()
