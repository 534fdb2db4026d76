"""What a sweep says while it runs: runs done, running, failed and waiting, seed-task-seconds
trained, and the wall time left at the pace each configuration's runs have shown."""

from __future__ import annotations

import pathlib
import time
from collections.abc import Callable, Sequence
from typing import Any

from ctco.experiments.run_status import RunStatus
from ctco.training.run_dir import RunDir
from ctco.training.run_log import last_task_and_wall_seconds


class Progress:
    """Runs done / running / failed / waiting, the task time trained, and the time left.

    Task time is counted per seed (seed-task-seconds: a 5-seed population's task second is
    five), so populations and parts of one seed (`split_seeds`) weigh what they cost. A run
    counts as far as its metrics say (its latest episode), so a sweep of a few long runs
    shows progress long before the first of them finishes. The time left comes from paces in
    seed-task-seconds per wall second of one worker: each run's at the pace its configuration's
    runs have shown (their metrics' task and wall time, across resumes and parts: SAC at 500 Hz
    is slower than CTCO at 50 Hz), else at this sweep's pace since it started. The unfinished
    runs, in the order they are started, are laid onto ``workers`` workers, each run going to
    the worker that frees up first, and the last to finish sets the time. So the estimate stays
    right when fewer runs than workers are left."""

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
        self.configuration = {s.folder: s.spec.configuration for s in statuses}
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
        trained, lefts, _ = self._trained_and_left()
        return trained, sum(lefts.values())

    def _trained_and_left(self) -> tuple[float, dict[pathlib.Path, float], dict[str, float]]:
        """Seed-task-seconds trained; what each run still owes, in the order the sweep starts
        them (a failed run owes nothing); and each configuration's pace so far (seed-task-s per
        wall s, where its runs' metrics show one)."""
        reached: dict[pathlib.Path, float] = {}
        shown: dict[str, list[float]] = {}
        for f, budget in self.budget.items():
            task, wall = last_task_and_wall_seconds(RunDir(f).metrics)
            reached[f] = budget if f in self.done else min(budget, task)
            if task > 0 and wall > 0:
                seen = shown.setdefault(self.configuration[f], [0.0, 0.0])
                seen[0] += task * self.seeds[f]
                seen[1] += wall
        lefts = {
            f: (self.budget[f] - r) * self.seeds[f]
            for f, r in reached.items()
            if f not in self.failed
        }
        paces = {c: task / wall for c, (task, wall) in shown.items()}
        return sum(r * self.seeds[f] for f, r in reached.items()), lefts, paces

    def wall_seconds_left(
        self, lefts: Sequence[float], trained_here: float, paces: Sequence[float | None] = ()
    ) -> float | None:
        """The time until the last run ends (None where a run's pace is not known): each run at
        its own pace in ``paces`` (in the order of ``lefts``) where one is given, else at this
        sweep's pace per busy worker; runs go in order to the worker that frees up first."""
        self._count_busy_time()
        known = trained_here > 0 and self.busy_seconds > 0
        sweep_pace = trained_here / self.busy_seconds if known else None
        free_at = [0.0] * max(1, self.workers)
        for k, left in enumerate(lefts):
            if left <= 0:  # finished: its pace does not matter
                continue
            pace = paces[k] if k < len(paces) and paces[k] is not None else sweep_pace
            if pace is None:
                return None
            first = free_at.index(min(free_at))
            free_at[first] += left / pace
        return max(free_at)

    def report(self) -> None:
        waiting = len(self.budget) - len(self.done) - len(self.failed) - self.running
        trained, lefts, paces = self._trained_and_left()
        left = sum(lefts.values())
        line = (
            f"sweep: {len(self.done)}/{len(self.budget)} done, {self.running} running, "
            f"{len(self.failed)} failed, {max(0, waiting)} waiting; "
            f"{trained:,.0f} of {trained + left:,.0f} seed-task-s"
        )
        # a resumed run first cuts its metrics back to its checkpoint
        self.seconds_at_start = min(self.seconds_at_start, trained)
        run_paces = [paces.get(self.configuration[f]) for f in lefts]
        wall_left = self.wall_seconds_left(
            list(lefts.values()), trained - self.seconds_at_start, run_paces
        )
        if left > 0 and wall_left is not None:
            line += f", about {_duration(wall_left)} left"
        self.say(line)


def _duration(seconds: float) -> str:
    minutes = seconds / 60.0
    return f"{minutes:.0f} min" if minutes < 90 else f"{minutes / 60:.1f} h"
