"""A sweep's runs as results: per configuration its seeds' training episodes, joined from
its parts, with the thesis' final performance (last 10% of the budget) and the authors' moving
average. Read by the tables, the plots and the report."""

from __future__ import annotations

import json
import pathlib
from collections.abc import Sequence
from dataclasses import dataclass, replace
from dataclasses import field as dataclass_field

import numpy as np

from ctco.core.statistics import mean_and_interval
from ctco.experiments.specs import RunSpec
from ctco.training.run_dir import RunDir
from ctco.training.run_log import (
    final_performance,
    moving_average_performance,
    read_csv,
)


@dataclass(frozen=True)
class RunResult:
    """One run's final performance over its seeds."""

    spec: RunSpec
    per_seed: list[float]
    mean: float
    ci: float
    minutes: float
    """The budget the numbers are for: the run's own, or what a half-finished run reached."""
    completed: bool
    episodes: dict[str, np.ndarray]
    wall_seconds: float = float("nan")
    """Wall time of the configuration's runs, added up (one run: its population's)."""
    folders: tuple[str, ...] = ()
    """The run folders it joins (one, or a configuration's parts)."""
    folder_seeds: tuple[tuple[int, ...], ...] = ()
    """The seeds each of ``folders`` trains."""
    moving_average: dict[int, float] = dataclass_field(default_factory=dict)
    """Per seed, the authors' measure (`run_log.moving_average_performance`)."""
    seeds_with_values: tuple[int, ...] = ()
    """The seeds of ``per_seed``, in its order."""
    measures: tuple[str, ...] = ()
    """The task's own measures of each episode that ``episodes`` has columns of (the run's
    config names them: ``task_measures``; e.g. point_mass_obstacle's ``rejected_share``)."""

    @property
    def name(self) -> str:
        """What the configuration is called in tables and legends: its label, else its agent."""
        return self.spec.label or self.spec.agent

    @property
    def seed_values(self) -> dict[int, float]:
        """Per seed with episodes, the final performance (last 10% of the budget)."""
        return dict(zip(self.seeds_with_values, self.per_seed, strict=True))


def load_results(root: str | pathlib.Path) -> list[RunResult]:
    """The runs of ``root/sweep.json`` that have episodes, in the sweep's order."""
    root = pathlib.Path(root)
    path = root / "sweep.json"
    if not root.exists():
        raise ValueError(f"there is no folder {root}")
    if not path.exists():
        raise ValueError(f"{root} is not a sweep folder (no sweep.json); see ctco sweep --help")
    runs: dict[str, list[tuple[RunSpec, dict[str, np.ndarray], bool]]] = {}
    measures: dict[str, list[str]] = {}
    for name, spec_dict in json.loads(path.read_text()).items():
        spec = RunSpec.from_dict(spec_dict)
        key = f"{spec.configuration} {spec.minutes:g}"
        group = runs.setdefault(key, [])
        measures.setdefault(key, []).extend(_task_measures(RunDir(root / name)))
        metrics = RunDir(root / name).metrics
        episodes = read_csv(metrics) if metrics.exists() else {}
        if not episodes or len(episodes["seed"]) == 0:
            group.append((spec, {}, False))
            continue
        mine = np.isin(episodes["seed"], spec.seeds)
        if not mine.any():
            raise ValueError(
                f"{metrics} has episodes of seeds {sorted({int(s) for s in episodes['seed']})}, "
                f"none of the run's seeds {list(spec.seeds)}; is it another run's folder?"
            )
        episodes = {k: v[mine] for k, v in episodes.items()}  # curves and costs: its seeds only
        group.append((spec, episodes, _summary_says_done(RunDir(root / name), spec.minutes)))
    return [
        _with_measures(_joined(_started(group)), measures[key])
        for key, group in runs.items()
        if any(e for _, e, _ in group)
    ]


def _task_measures(run: RunDir) -> list[str]:
    """The task measures the run's config names; for a run whose config is older than that
    key, those of its summary (none where neither has them)."""
    try:
        config = run.read_config()
        if "task_measures" in config:
            return [str(m) for m in config["task_measures"]]
        return [str(m) for m in run.read_summary().get("task_measures", {})]
    except (OSError, ValueError, AttributeError, TypeError):
        return []


def _with_measures(result: RunResult, names: Sequence[str]) -> RunResult:
    """``result`` with `RunResult.measures`: ``names`` (once each) that its episodes have."""
    found = tuple(m for m in dict.fromkeys(names) if m in result.episodes)
    return replace(result, measures=found)


def _started(
    group: list[tuple[RunSpec, dict[str, np.ndarray], bool]],
) -> list[tuple[RunSpec, dict[str, np.ndarray], bool]]:
    """A configuration's runs, less a whole run never started where it is trained in parts."""
    if not any(spec.part for spec, _, _ in group):
        return group
    return [(spec, e, done) for spec, e, done in group if spec.part or e]


def _joined(group: Sequence[tuple[RunSpec, dict[str, np.ndarray], bool]]) -> RunResult:
    """One configuration's result from its run, or from its parts (runs of some of its seeds
    each, `ctco sweep --seeds-per-run`): their seeds and episodes together, finished when
    every part is."""
    seeds = [s for spec, _, _ in group for s in spec.seeds]
    if len(set(seeds)) != len(seeds):
        folders = ", ".join(spec.folder for spec, _, _ in group)
        raise ValueError(f"runs {folders} train some seeds twice; keep one of them")
    with_episodes = [(spec, e) for spec, e, _ in group if e]
    episodes = _joined_columns([e for _, e in with_episodes])
    first = group[0][0]
    spec = replace(first, seeds=tuple(sorted(seeds)), part=False) if first.part else first
    result = _result(spec, episodes, all(done for _, _, done in group))
    return replace(
        result,
        wall_seconds=sum(float(e["wall_seconds"].max()) for _, e in with_episodes),
        folders=tuple(spec.folder for spec, _, _ in group),
        folder_seeds=tuple(spec.seeds for spec, _, _ in group),
    )


def _joined_columns(tables: Sequence[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """The tables' rows one after another, with every column any of them has: NaN where a
    table lacks it (a part written by an older version, whose file kept its columns)."""
    columns = dict.fromkeys(k for t in tables for k in t)
    return {
        k: np.concatenate([t[k] if k in t else np.full(len(t["seed"]), np.nan) for t in tables])
        for k in columns
    }


def _summary_says_done(run: RunDir, minutes: float) -> bool:
    """Whether the run's summary says it completed this budget (`RunDir.completed`; an
    unreadable summary says nothing)."""
    try:
        return run.completed(60.0 * minutes)
    except (OSError, ValueError, AttributeError, TypeError):
        return False


def _result(spec: RunSpec, episodes: dict[str, np.ndarray], finished: bool = False) -> RunResult:
    """``finished``: the run's summary says it completed its budget (its last episode may have
    been cut by the budget, so the episodes alone end before it)."""
    budget = 60.0 * spec.minutes
    reached = min(
        float(episodes["task_seconds"][episodes["seed"] == s].max())
        for s in spec.seeds
        if (episodes["seed"] == s).any()
    )
    every_seed = all((episodes["seed"] == s).any() for s in spec.seeds)
    completed = every_seed and (finished or reached >= budget - 1e-9)
    reached = budget if completed else reached
    final = final_performance(episodes, list(spec.seeds), min(budget, reached))
    moving = moving_average_performance(episodes, list(spec.seeds), min(budget, reached))
    known = {int(s): v for s, v in final["per_seed"].items() if v is not None}
    values = list(known.values())
    mean, ci = mean_and_interval(values) if values else (float("nan"), float("nan"))
    return RunResult(
        spec,
        values,
        mean,
        ci,
        min(budget, reached) / 60.0,
        completed,
        episodes,
        moving_average={int(s): v for s, v in moving["per_seed"].items() if v is not None},
        seeds_with_values=tuple(known),
    )
