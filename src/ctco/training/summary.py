"""A run's summary (``summary.json``): what `train` returns and what reports and sweeps read.

Typed as dictionaries (they are written to and read from JSON as they are), so that a reader
and the type checker see every key in one place.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, TypedDict

import numpy as np

from ctco.core.statistics import finite_mean
from ctco.training.run_log import (
    FinalPerformance,
    final_performance,
    final_window,
    moving_average_performance,
)


class DurationQuantiles(TypedDict):
    p05: float
    p50: float
    p95: float


class _RunSummaryRequired(TypedDict):
    agent: str
    task: str
    hz: float
    seeds: list[int]
    task_seconds: float
    """The budget, task seconds per seed."""
    completed: bool
    task_seconds_done: list[float]
    final_performance: FinalPerformance
    """Over the training episodes of the last 10% of the budget."""
    final_performance_moving_average: FinalPerformance
    """The thesis' code's measure: the last 2 one-minute bins."""
    episodes: int
    updates: list[int]
    wall_seconds: float


class RunSummary(_RunSummaryRequired, total=False):
    """``summary.json`` of a simulated run; the decision statistics are over the episodes of
    the final window (absent without episodes), ``plot`` the learning curve's file."""

    decisions_per_second: float
    duration_mean: float
    duration_quantiles: DurationQuantiles
    plot: str | None
    beta_h: list[float]
    """CTCO's learned cost per decision at the end, per seed (``beta_h="auto"``)."""
    interruptions_per_second: float
    executed_fraction: float
    """With CTCO's ``interrupt_every``: over the final window, as the decision statistics."""
    task_measures: dict[str, float | None]
    """The task's own measures of an episode (point_mass_moving: ``return_after_jump``), each
    the mean over the final window's episodes that had it (None if none did)."""


def summarize(
    *,
    agent: str,
    env_spec: dict[str, Any],
    seeds: Sequence[int],
    budget: float,
    completed: bool,
    seconds_done: np.ndarray,
    episodes: dict[str, np.ndarray],
    updates: np.ndarray,
    wall_seconds: float,
    measures: Sequence[str] = (),
) -> RunSummary:
    """The summary of a run whose training episodes are ``episodes`` (columns)."""
    summary: RunSummary = {
        "agent": agent,
        "task": env_spec["task"],
        "hz": env_spec["hz"],
        "seeds": list(seeds),
        "task_seconds": budget,
        "completed": completed,
        "task_seconds_done": seconds_done.tolist(),
        "final_performance": final_performance(episodes, seeds, budget),
        "final_performance_moving_average": moving_average_performance(episodes, seeds, budget),
        "episodes": len(episodes.get("seed", ())),
        "updates": updates.tolist(),
        "wall_seconds": wall_seconds,
    }
    if episodes:
        late = final_window(episodes["task_seconds"], budget)
        late = late if late.any() else np.ones_like(late, dtype=bool)
        summary["decisions_per_second"] = float(episodes["decisions_per_second"][late].mean())
        summary["duration_mean"] = float(episodes["duration_mean"][late].mean())
        summary["duration_quantiles"] = {
            "p05": float(np.median(episodes["duration_p05"][late])),
            "p50": float(np.median(episodes["duration_p50"][late])),
            "p95": float(np.median(episodes["duration_p95"][late])),
        }
        if "interruptions_per_second" in episodes:
            rate = episodes["interruptions_per_second"][late]
            summary["interruptions_per_second"] = float(rate.mean())
            summary["executed_fraction"] = float(episodes["executed_fraction"][late].mean())
        if measures:
            means = {name: finite_mean(episodes[name][late]) for name in measures}
            summary["task_measures"] = {k: v if np.isfinite(v) else None for k, v in means.items()}
    return summary
