"""When each seed is evaluated: at 0, E, 2E, ... seconds of task time and at the budget's end.

Per seed it keeps two times: ``next_eval``, the next evaluation (capped at the budget, infinite
once the closing one ran), and ``next_on_schedule``, the same time not capped, which a run
extended to a longer budget needs to put its evaluations where a run started with that budget
has them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


class EvalSchedule:
    """The evaluation times of a population's seeds; ``every`` None means no evaluation."""

    def __init__(self, every: float | None, budget: float, population: int) -> None:
        self.every = every
        self.budget = budget
        self.next_eval = np.zeros(population) if every is not None else np.full(population, np.inf)
        self.next_on_schedule = self.next_eval.copy()

    def due(self, reached: np.ndarray, caught_up: np.ndarray) -> list[tuple[int, float]]:
        """The seeds (index, time of the evaluation) that are caught up with their updates and
        whose next evaluation has come, given the task seconds each has ``reached``."""
        if reached.max() < self.next_eval.min():  # the common case, in two reductions
            return []
        seconds = np.minimum(reached, self.budget)
        due = caught_up & (seconds >= self.next_eval)
        return [(int(s), float(seconds[s])) for s in np.flatnonzero(due)]

    def evaluated(self, s: int, t: float, reached: float) -> None:
        """Seed ``s`` was evaluated at ``t`` (having reached ``reached`` task seconds)."""
        assert self.every is not None
        following = on_schedule_after(t, self.every)
        self.next_eval[s] = np.inf if t >= self.budget else min(following, self.budget)
        if reached <= t + 1e-9:  # not a closing evaluation capped at the budget
            self.next_on_schedule[s] = following

    def extend(self, old_budget: float) -> None:
        """Puts each seed's evaluation that was due at the old budget's end where a run started
        with the longer budget has it: at its next time on the schedule 0, E, 2E, ... That is
        not the capped closing evaluation's when the seed's last option ran past the old end,
        so that one stays in ``eval.csv`` as an extra row."""
        if self.every is None:  # no evaluations, before or after
            return
        pending = self.next_eval >= old_budget - 1e-9
        self.next_eval[pending] = np.minimum(self.next_on_schedule[pending], self.budget)

    def on_schedule_from_evaluations(
        self,
        budget: float,
        reached: np.ndarray,
        seeds: Sequence[int],
        evaluations: list[dict[str, Any]],
    ) -> np.ndarray:
        """``next_on_schedule`` worked out from ``eval.csv``'s rows and the seeds' task times,
        for a checkpoint written before ctco recorded it (right unless the run was extended
        before)."""
        out = self.next_eval.copy()
        if self.every is None:
            return out
        every = self.every
        for s, seed in enumerate(seeds):
            if np.isinf(self.next_eval[s]):  # evaluated at the end, capped there
                earlier = [
                    float(r["task_seconds"])
                    for r in evaluations
                    if r["seed"] == seed and r["task_seconds"] < budget - 1e-9
                ]
                due = on_schedule_after(max(earlier), every) if earlier else 0.0
                ended_there = reached[s] <= budget + 1e-9
                out[s] = on_schedule_after(budget, every) if ended_there else due
            elif self.next_eval[s] >= budget - 1e-9:  # due at the end, not reached
                out[s] = np.ceil(budget / every - 1e-9) * every
        return out


def on_schedule_after(t: float, every: float) -> float:
    """The first time on the evaluation schedule 0, E, 2E, ... after ``t``."""
    return float((np.floor(t / every + 1e-9) + 1) * every)
