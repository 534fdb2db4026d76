"""One seed's episode, tallied decision by decision: the same totals for training, evaluation
and real time.

For decisions ``i`` of ``k_i`` executed base steps, starting at base step ``t_i`` of the episode,
the discounted return from the episode's start (thesis eq. 5.1) is

    G = sum_i gamma_step^(t_i) * R_i,        R_i = sum_{j < k_i} gamma_step^j r_(t_i + j),

where ``R_i`` is the segment's reward of eq. 4.3, which the executor computes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ctco.envs.executor import Segment
from ctco.training.run_log import episode_row

INTERRUPTION_COLUMNS = ["interruptions", "interruptions_per_second", "executed_fraction"]
"""metrics.csv's extra columns of an agent that interrupts (`interruption_columns`)."""


@dataclass
class EpisodeTally:
    """The running totals of the current episode."""

    discounted: float = 0.0
    integral: float = 0.0
    steps: int = 0
    durations: list[float] = field(default_factory=list)
    """The executed duration of each decision (``segment.steps * dt``), in seconds."""
    interruptions: int = 0
    """Decisions that an interruption check ended early (CTCO's ``interrupt_every``)."""
    executed_share: float = 0.0
    """The sum over decisions of executed over asked base steps (where the steps were given)."""

    def add(
        self, segment: Segment, dt: float, gamma: float, asked_steps: int | None = None
    ) -> None:
        """Adds one decision's segment; ``gamma`` is ``gamma_step``; ``asked_steps``: the
        steps the decision asked for (for `interruption_columns`)."""
        self.discounted += gamma**self.steps * segment.reward  # R_i from its own start
        self.integral += segment.reward_sum
        self.steps += segment.steps
        self.durations.append(segment.steps * dt)
        self.interruptions += int(segment.interrupted)
        if asked_steps is not None:
            self.executed_share += segment.steps / asked_steps

    def interruption_columns(self, dt: float) -> dict[str, float]:
        """metrics.csv's columns of an agent that interrupts: interruptions (and per task
        second) and the mean executed fraction of the asked steps (1: none was cut)."""
        return {
            "interruptions": self.interruptions,
            "interruptions_per_second": self.interruptions / (self.steps * dt),
            "executed_fraction": self.executed_share / len(self.durations)
            if self.durations
            else 1.0,
        }

    def row(
        self,
        *,
        seed: int,
        episode: int,
        task_seconds: float,
        dt: float,
        updates: int,
        wall_seconds: float,
    ) -> dict[str, Any]:
        """The episode's row of metrics.csv."""
        return episode_row(
            seed=seed,
            episode=episode,
            task_seconds=task_seconds,
            discounted_return=float(self.discounted),
            integral_return=float(self.integral),
            durations=np.asarray(self.durations),
            episode_seconds=float(self.steps * dt),
            updates=updates,
            wall_seconds=wall_seconds,
        )
