"""`ctco report SWEEP_DIR`: a sweep's runs as the thesis' tables and figures, next to its numbers.

For every run it reads ``metrics.csv`` and computes the thesis' final performance: per seed, the
mean discounted return (eq. 5.1) of the training episodes in the last 10% of the run's budget;
over seeds, the mean and its 95% interval (Student's t, `ctco.statistics`). Tables 5.1-5.3
print a mean +- an interval they do not name; it is read as the 95% one the figures name.
A half-finished run is reported at the budget it has reached, marked as such.

Where a run has at least five seeds, ``report.md`` also gives the interquartile mean with a 95%
stratified-bootstrap interval from rliable (``pip install 'ctco[stats]'``).

Outputs in the sweep folder: ``report.md`` (the tables; for Tables 5.1-5.3 each cell next to
the thesis' value, marked where the two agree within the interval of their difference),
``final_vs_frequency.png/.pdf`` (final performance against F per configuration and task) and
``learning_curves.png/.pdf``.
"""

from __future__ import annotations

import csv
import json
import pathlib
import shutil
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from dataclasses import field as dataclass_field
from typing import Any, cast

import numpy as np
from scipy import stats

from ctco.experiments import RunSpec
from ctco.markdown import replace_block
from ctco.run_log import (
    by_budget,
    final_episodes,
    final_performance,
    final_window,
    moving_average_performance,
    read_csv,
)
from ctco.statistics import half_width, mean_and_interval
from ctco.thesis import SENSITIVITY_TABLES, TABLE_NUMBERS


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
    for name, spec_dict in json.loads(path.read_text()).items():
        spec = RunSpec.from_dict(spec_dict)
        group = runs.setdefault(f"{spec.configuration} {spec.minutes:g}", [])
        metrics = root / name / "metrics.csv"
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
        group.append((spec, episodes, _summary_says_done(root / name, spec.minutes)))
    return [_joined(_started(group)) for group in runs.values() if any(e for _, e, _ in group)]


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
    episodes = {k: np.concatenate([e[k] for _, e in with_episodes]) for k in with_episodes[0][1]}
    first = group[0][0]
    spec = replace(first, seeds=tuple(sorted(seeds)), part=False) if first.part else first
    result = _result(spec, episodes, all(done for _, _, done in group))
    return replace(
        result,
        wall_seconds=sum(float(e["wall_seconds"].max()) for _, e in with_episodes),
        folders=tuple(spec.folder for spec, _, _ in group),
        folder_seeds=tuple(spec.seeds for spec, _, _ in group),
    )


def _summary_says_done(folder: pathlib.Path, minutes: float) -> bool:
    """Whether the run's ``summary.json`` says it completed this budget (an unreadable or
    older summary says nothing)."""
    try:
        summary = json.loads((folder / "summary.json").read_text())
        done = bool(summary.get("completed"))
        return done and float(summary.get("task_seconds", 0.0)) >= 60.0 * minutes - 1e-9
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


def means_agree(a: tuple[float, float], b: tuple[float, float]) -> bool:
    """Whether two ``mean +- 95% half-width`` estimates agree: their difference lies within
    the difference's own 95% interval, sqrt(h_a^2 + h_b^2) (stricter than intervals that
    merely overlap, whose half-widths add)."""
    return abs(a[0] - b[0]) <= float(np.hypot(a[1], b[1]))


def _not_finite(r: RunResult) -> int:
    """How many of the run's seeds have a value that is not finite (a diverged learner)."""
    return sum(not np.isfinite(v) for v in r.per_seed)


def _cell(r: RunResult) -> str:
    reached = f"{r.minutes:.0f}" if r.minutes >= 1 else f"{r.minutes:.2g}"
    notes = []
    if len(r.per_seed) < len(r.spec.seeds):  # a configuration trained in parts, some not yet
        notes.append(f"{len(r.per_seed)} of {len(r.spec.seeds)} seeds")
    not_finite = _not_finite(r)
    if not_finite:  # a diverged seed: the mean is nan, and the cell says why
        notes.append(f"{not_finite} {'seed' if not_finite == 1 else 'seeds'} not finite")
    if not r.completed and (r.minutes < r.spec.minutes - 1e-9 or not notes):
        notes.append(f"at {reached} min")
    mark = f" ({', '.join(notes)})" if notes else ""
    ci = "" if np.isnan(r.ci) else f" +- {r.ci:.2f}"
    return f"{r.mean:.2f}{ci}{mark}"


Cell = tuple[float, int, float]
"""A cell of Tables 5.1-5.3: (beta_h, N_RBF, F in Hz)."""


def sensitivity_cells(results: Sequence[RunResult]) -> dict[str, dict[Cell, RunResult]]:
    """The CTCO runs of the thesis' table tasks, per task, by their cell."""
    cells: dict[str, dict[Cell, RunResult]] = {}
    for r in results:
        if r.spec.agent == "ctco" and r.spec.task in TABLE_NUMBERS:
            settings = dict(r.spec.settings)
            cell = (settings.get("beta_h", 0.005), settings.get("n_rbf", 3), r.spec.hz)
            cells.setdefault(r.spec.task, {})[cell] = r
    return dict(sorted(cells.items()))


def _budgets(cells: dict[Cell, RunResult]) -> str:
    """The cells' planned seeds and budget; cells with seeds still to train are counted (each
    cell says how many seeds it has)."""
    seeds = sorted({len(r.spec.seeds) for r in cells.values()})
    minutes = sorted({r.spec.minutes for r in cells.values()})
    short = sum(len(r.per_seed) < len(r.spec.seeds) for r in cells.values())
    waiting = f" ({short} {'cell' if short == 1 else 'cells'} with seeds to come)" if short else ""
    return (
        f"ours: {'/'.join(map(str, seeds))} seeds{waiting}, "
        f"{'/'.join(f'{m:g}' for m in minutes)} task-minute"
        f"{'' if minutes == [1.0] else 's'}; thesis: 30 seeds, 400"
    )


def sensitivity_tables(results: Sequence[RunResult]) -> list[str]:
    """Tables 5.1-5.3: rows beta_h x N_RBF, columns F; each cell ours / the thesis'."""
    tables = []
    for task, mine in sensitivity_cells(results).items():
        hz = sorted({k[2] for k in mine})
        rows = sorted({k[:2] for k in mine})
        lines = [
            f"### Table {TABLE_NUMBERS[task]}: CTCO on {task} ({_budgets(mine)})",
            "",
            "| beta_h | N_RBF | " + " | ".join(f"F = {f:g} Hz: ours / thesis" for f in hz) + " |",
            "|---:|---:|" + "---|" * len(hz),
        ]
        for beta_h, n_rbf in rows:
            cells = []
            for f in hz:
                r = mine.get((beta_h, n_rbf, f))
                thesis = SENSITIVITY_TABLES[task].get((beta_h, n_rbf, f))
                if r is None:
                    cells.append("")
                    continue
                text = _cell(r)
                if thesis is not None:
                    agree = means_agree((r.mean, 0.0 if np.isnan(r.ci) else r.ci), thesis)
                    text += f" / {thesis[0]:.2f} +- {thesis[1]:.2f}{' (agree)' if agree else ''}"
                cells.append(text)
            lines.append(f"| {beta_h:g} | {n_rbf} | " + " | ".join(cells) + " |")
        tables.append("\n".join(lines))
    return tables


def _label(r: RunResult) -> str:
    return r.spec.label or r.spec.agent


def _frequency_tables(
    results: Sequence[RunResult], heading: str, cell: Callable[[RunResult], str], seeds: bool
) -> list[str]:
    """Per task: a row per configuration (label), a column per frequency, ``cell(run)`` in
    each (and the number of seeds at the end of the row if ``seeds``)."""
    tables = []
    for task in sorted({r.spec.task for r in results}):
        mine = [r for r in results if r.spec.task == task]
        hz = sorted({r.spec.hz for r in mine})
        tail = (" seeds |", "---:|") if seeds else ("", "")
        lines = [
            f"### {task}: {heading}",
            "",
            "| configuration | " + " | ".join(f"F = {f:g} Hz" for f in hz) + " |" + tail[0],
            "|---|" + "---:|" * len(hz) + tail[1],
        ]
        for label in dict.fromkeys(_label(r) for r in mine):
            by_hz = {r.spec.hz: r for r in mine if _label(r) == label}
            row = f"| {label} | " + " | ".join(cell(by_hz[f]) if f in by_hz else "" for f in hz)
            count = f" | {max(len(r.per_seed) for r in by_hz.values())}" if seeds else ""
            lines.append(row + count + " |")
        tables.append("\n".join(lines))
    return tables


def comparison_tables(results: Sequence[RunResult]) -> list[str]:
    """Per task: a row per configuration (label), a column per frequency; the final
    performance (last 10% of the budget), then the same with the authors' measure."""
    heading = "final performance (mean +- 95% over seeds)"
    moving = (
        "the thesis' code's measure: moving average of the last 2 one-minute bins "
        "(mean +- 95% over seeds)"
    )
    return _frequency_tables(results, heading, _cell, True) + _frequency_tables(
        results, moving, _moving_average_cell, False
    )


def _moving_average_cell(r: RunResult) -> str:
    values = list(r.moving_average.values())
    if not values:
        return ""
    mean, ci = mean_and_interval(values)
    return f"{mean:.2f}" + ("" if np.isnan(ci) else f" +- {ci:.2f}")


def paired_difference(low: RunResult, high: RunResult) -> tuple[float, float, float, int]:
    """``high - low`` over the seeds both ran (the same seeds at two rates): mean, 95% t
    half-width, the paired t test's p value, and the number of seeds."""
    a, b = low.seed_values, high.seed_values
    common = sorted(set(a) & set(b))
    d = np.array([b[s] - a[s] for s in common], dtype=np.float64)
    if d.size < 2:
        return (float(d.mean()) if d.size else float("nan")), float("nan"), float("nan"), d.size
    mean, half = mean_and_interval(d)
    sd = float(d.std(ddof=1))
    p = float(2 * stats.t.sf(abs(mean) / (sd / np.sqrt(d.size)), d.size - 1)) if sd > 0 else 0.0
    return mean, half, p, int(d.size)


def paired_tables(results: Sequence[RunResult]) -> list[str]:
    """Per task with runs at two or more rates: for each configuration, the paired difference
    of its final performance between the highest and the lowest rate (same seeds)."""
    tables = []
    for task in sorted({r.spec.task for r in results}):
        mine = [r for r in results if r.spec.task == task]
        rows = []
        for label in dict.fromkeys(_label(r) for r in mine):
            by_hz = {r.spec.hz: r for r in mine if _label(r) == label}
            if len(by_hz) < 2:
                continue
            low, high = min(by_hz), max(by_hz)
            mean, half, p, n = paired_difference(by_hz[low], by_hz[high])
            ci = "" if np.isnan(half) else f" +- {half:.2f}"
            rows.append(
                f"| {label} | {high:g} - {low:g} Hz | {mean:+.2f}{ci} | "
                f"{'' if np.isnan(p) else f'{p:.2f}'} | {n} |"
            )
        if rows:
            tables.append(
                "\n".join(
                    [
                        f"### {task}: the highest rate minus the lowest, seed by seed",
                        "",
                        "| configuration | difference | mean +- 95% | paired t test p | seeds |",
                        "|---|---|---:|---:|---:|",
                        *rows,
                    ]
                )
            )
    return tables


def cost_tables(results: Sequence[RunResult]) -> list[str]:
    """Per task: what each run cost and how often it decided. Wall seconds per task-minute are
    the population's (all its seeds at once, as the sweep ran it; a configuration trained in
    parts adds up its parts' wall times, as one core would spend them); decisions per task second
    and the mean executed duration are over the episodes of the final 10% of the budget."""
    tables = []
    for task in sorted({r.spec.task for r in results}):
        lines = [
            f"### {task}: wall time and decisions",
            "",
            "| configuration | F | seeds | task-minutes | wall s per task-minute "
            "| decisions per task second | mean duration (s) |",
            "|---|---:|---:|---:|---:|---:|---:|",
        ]
        mine = [r for r in results if r.spec.task == task]
        labels = list(dict.fromkeys(r.spec.label or r.spec.agent for r in mine))
        mine.sort(key=lambda r: (labels.index(r.spec.label or r.spec.agent), r.spec.hz))
        for r in mine:  # configurations as given, each from the lowest rate to the highest
            e = r.episodes
            late = final_window(e["task_seconds"], 60.0 * r.minutes)
            late = late if late.any() else e["task_seconds"] == e["task_seconds"].max()
            lines.append(
                f"| {r.spec.label or r.spec.agent} | {r.spec.hz:g} Hz | {len(r.per_seed)} "
                f"| {r.minutes:.0f} | {r.wall_seconds / r.minutes:.1f} "
                f"| {e['decisions_per_second'][late].mean():.2f} "
                f"| {e['duration_mean'][late].mean():.3f} |"
            )
        tables.append("\n".join(lines))
    return tables


SEED_COLUMNS = (
    "configuration",
    "task",
    "hz",
    "seed",
    "task_minutes",
    "final_performance",
    "final_performance_moving_average",
    "best_training_episode",
    "evaluation",
    "evaluation_task_minutes",
    "decisions_per_second",
    "duration_mean",
    "folder",
)
"""The columns of a sweep's ``seeds.csv``: one row per seed of every configuration."""


def seed_rows(results: Sequence[RunResult], root: pathlib.Path) -> list[dict[str, Any]]:
    """One row per seed: its final performance (eq. 5.1, the final 10% of the budget), its
    best training episode by the budget, its deterministic evaluation latest by the budget
    (``eval.csv``; nan where the run evaluated none), and its decisions per task second and mean
    executed duration over the final 10%, for the numbers behind a cell's mean."""
    rows = []
    for r in results:
        budget = 60.0 * r.minutes
        evaluations = _evaluations(root, r.folders)
        for seed in r.spec.seeds:
            mine = by_budget(r.episodes, seed, budget)
            if not mine.any():
                continue
            late = final_episodes(r.episodes, seed, budget)
            evaluation, at = _latest_evaluation(evaluations, seed, budget)
            rows.append(
                {
                    "configuration": r.spec.label or r.spec.agent,
                    "task": r.spec.task,
                    "hz": r.spec.hz,
                    "seed": seed,
                    "task_minutes": float(r.episodes["task_seconds"][mine].max()) / 60.0,
                    "final_performance": float(r.episodes["discounted_return"][late].mean()),
                    "final_performance_moving_average": r.moving_average.get(seed, float("nan")),
                    "best_training_episode": float(r.episodes["discounted_return"][mine].max()),
                    "evaluation": evaluation,
                    "evaluation_task_minutes": at / 60.0,
                    "decisions_per_second": float(r.episodes["decisions_per_second"][late].mean()),
                    "duration_mean": float(r.episodes["duration_mean"][late].mean()),
                    "folder": _folder_of(r, seed),
                }
            )
    return rows


def _evaluations(root: pathlib.Path, folders: Sequence[str]) -> dict[str, np.ndarray]:
    tables = [read_csv(root / f / "eval.csv") for f in folders if (root / f / "eval.csv").exists()]
    tables = [t for t in tables if t]
    if not tables:
        return {}
    return {
        k: np.concatenate([t[k] for t in tables])
        for k in ("seed", "task_seconds", "discounted_return_mean")
    }


def _latest_evaluation(
    evaluations: dict[str, np.ndarray], seed: int, budget: float
) -> tuple[float, float]:
    """The seed's latest evaluation by the budget: (discounted return, task seconds)."""
    if not evaluations:
        return float("nan"), float("nan")
    mine = by_budget(evaluations, seed, budget)
    if not mine.any():
        return float("nan"), float("nan")
    last = np.flatnonzero(mine)[np.argmax(evaluations["task_seconds"][mine])]
    return float(evaluations["discounted_return_mean"][last]), float(
        evaluations["task_seconds"][last]
    )


def _folder_of(result: RunResult, seed: int) -> str:
    """The run folder that trained ``seed`` (one of a configuration's parts, or its run)."""
    for folder, seeds in zip(result.folders, result.folder_seeds, strict=True):
        if seed in seeds:
            return folder
    return ""


def _rounded(value: Any) -> Any:
    return round(value, 4) + 0.0 if isinstance(value, float) else value  # + 0.0: no "-0.0"


def write_seed_table(results: Sequence[RunResult], root: pathlib.Path) -> pathlib.Path:
    """Writes `seed_rows` to ``root/seeds.csv`` (numbers rounded to 4 decimals)."""
    path = root / "seeds.csv"
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, SEED_COLUMNS)
        writer.writeheader()
        for row in seed_rows(results, root):
            writer.writerow({k: _rounded(v) for k, v in row.items()})
    return path


IQM_MIN_SEEDS = 5
"""Interval estimates with rliable only where a run has at least this many seeds."""


def iqm_tables(results: Sequence[RunResult], reps: int = 2000) -> list[str]:
    """Per task: the interquartile mean over seeds with its 95% stratified-bootstrap interval
    (rliable; Agarwal et al. 2021), for every run of at least ``IQM_MIN_SEEDS`` seeds."""
    enough = [r for r in results if len(r.per_seed) >= IQM_MIN_SEEDS]
    if not enough:
        return []
    try:
        from rliable import library, metrics
    except ImportError:
        return ["Interval estimates with rliable: pip install 'ctco[stats]'."]

    def cell(run: RunResult) -> str:
        not_finite = _not_finite(run)
        if not_finite:
            return f"nan ({not_finite} of {len(run.per_seed)} seeds not finite)"
        iqm, (low, high) = iqm_interval(run.per_seed, reps, library, metrics)
        return f"{iqm:.2f} [{low:.2f}, {high:.2f}]"

    heading = "IQM over seeds [95% stratified bootstrap interval] (rliable)"
    return _frequency_tables(enough, heading, cell, False)


def iqm_interval(
    values: Sequence[float], reps: int, library: Any, metrics: Any
) -> tuple[float, tuple[float, float]]:
    """rliable's IQM of ``values`` (one task, one score per seed) and its 95% interval; the
    bootstrap has a fixed seed, so a report says the same every time it is written."""
    scores = {"run": np.asarray(values, dtype=float).reshape(-1, 1)}
    # rliable 1.x resamples with numpy's global generator whatever its random_state says
    saved = np.random.get_state()  # noqa: NPY002
    np.random.seed(0)  # noqa: NPY002
    try:
        point, interval = library.get_interval_estimates(
            scores, lambda x: np.array([metrics.aggregate_iqm(x)]), reps=reps
        )
    finally:
        np.random.set_state(saved)  # noqa: NPY002
    return float(point["run"][0]), (float(interval["run"][0, 0]), float(interval["run"][1, 0]))


def plot_final_vs_frequency(results: Sequence[RunResult], out: pathlib.Path) -> list[pathlib.Path]:
    """Final performance against F (log axis) per configuration, one panel per task; each
    configuration's points sit a little aside of the others' so that the intervals show."""
    plt = _pyplot()
    tasks = sorted({r.spec.task for r in results})
    fig, axes = plt.subplots(1, len(tasks), figsize=(4.5 * len(tasks) + 2.0, 3.8), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        mine = [r for r in results if r.spec.task == task]
        labels = list(dict.fromkeys(r.spec.label or r.spec.agent for r in mine))
        for i, label in enumerate(labels):
            points = sorted(
                (r.spec.hz, r.mean, r.ci) for r in mine if (r.spec.label or r.spec.agent) == label
            )
            f, m, c = (np.array(v) for v in zip(*points, strict=True))
            aside = 10 ** (0.012 * (i - (len(labels) - 1) / 2))  # in decades of the log axis
            ax.errorbar(f * aside, m, yerr=np.nan_to_num(c), marker="o", capsize=3, label=label)
        _frequency_axis(ax, sorted({r.spec.hz for r in mine}))
        ax.set_ylabel("final performance (eq. 5.1)")
        ax.set_title(task)
        ax.grid(alpha=0.3)
    axes[0][-1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    return _save(fig, out / "final_vs_frequency")


def _frequency_axis(ax: Any, frequencies: Sequence[float]) -> None:
    """A log axis of interaction frequencies labelled at the measured ones only (a log
    axis' own minor labels, 2x10^2 and the like, would land on top of them)."""
    ax.set_xscale("log")
    ax.set_xticks(list(frequencies), [f"{f:g}" for f in frequencies])
    ax.set_xticks([], minor=True)
    ax.set_xlabel("interaction frequency (Hz)")


def sensitivity_grid(
    cells: dict[Cell, RunResult], task: str, hz: float
) -> tuple[list[float], list[int], np.ndarray, np.ndarray]:
    """The grid of one task and frequency: beta_h (rows), N_RBF (columns), and per cell our
    ``[mean, 95% half-width]`` (``ours[i, j]``) and the thesis' (``thesis[i, j]``); NaN where
    a cell has not run or the thesis has no number."""
    table = SENSITIVITY_TABLES.get(task, {})
    beta_hs = sorted({k[0] for k in (*cells, *table)})
    n_rbfs = sorted({k[1] for k in (*cells, *table)})
    ours = np.full((len(beta_hs), len(n_rbfs), 2), np.nan)
    thesis = np.full_like(ours, np.nan)
    for i, beta_h in enumerate(beta_hs):
        for j, n_rbf in enumerate(n_rbfs):
            r = cells.get((beta_h, n_rbf, hz))
            if r is not None:
                ours[i, j] = (r.mean, r.ci)
            if (beta_h, n_rbf, hz) in table:
                thesis[i, j] = table[(beta_h, n_rbf, hz)]
    return beta_hs, n_rbfs, ours, thesis


def plot_sensitivity_grid(results: Sequence[RunResult], out: pathlib.Path) -> list[pathlib.Path]:
    """Tables 5.1-5.3 as pictures: per task, a beta_h x N_RBF grid per frequency, ours above
    the thesis', in one colour scale; each cell says its mean and 95% half-width."""
    paths: list[pathlib.Path] = []
    plt = _pyplot()
    for task, cells in sensitivity_cells(results).items():
        hz = sorted({k[2] for k in cells})
        grids = [sensitivity_grid(cells, task, f) for f in hz]
        values = np.concatenate([np.ravel(grid[..., 0]) for g in grids for grid in g[2:]])
        low, high = np.nanmin(values), np.nanmax(values)
        fig, axes = plt.subplots(
            2,
            len(hz),
            figsize=(1.5 + 3.0 * len(hz), 6.0),
            squeeze=False,
            sharex=True,
            sharey=True,
            layout="constrained",
        )
        for column, (f, (beta_hs, n_rbfs, ours, thesis)) in enumerate(zip(hz, grids, strict=True)):
            for row, (grid, whose) in enumerate(((ours, "ours"), (thesis, "thesis"))):
                ax = axes[row][column]
                image = ax.imshow(grid[..., 0], vmin=low, vmax=high, cmap="viridis")
                for (i, j), mean in np.ndenumerate(grid[..., 0]):
                    if np.isfinite(mean):
                        ci = "" if np.isnan(grid[i, j, 1]) else f"\n+- {grid[i, j, 1]:.2f}"
                        ax.text(
                            j,
                            i,
                            f"{mean:.2f}{ci}",
                            ha="center",
                            va="center",
                            fontsize=8,
                            color="white" if mean < (low + high) / 2 else "black",
                        )
                    else:
                        ax.text(j, i, "not run", ha="center", va="center", fontsize=7)
                ax.set_xticks(range(len(n_rbfs)), [str(n) for n in n_rbfs])
                ax.set_yticks(range(len(beta_hs)), [f"{b:g}" for b in beta_hs])
                ax.set_title(f"{f:g} Hz, {whose}", fontsize=9)
                if row == 1:
                    ax.set_xlabel("N_RBF")
                if column == 0:
                    ax.set_ylabel("beta_h")
        fig.colorbar(image, ax=axes, shrink=0.8, label="final performance (eq. 5.1)")
        fig.suptitle(
            f"Table {TABLE_NUMBERS[task]}, {task}: mean +- 95% interval\n({_budgets(cells)})",
            fontsize=10,
        )
        paths += _save(fig, out / f"sensitivity_grid_{task}", tight=False)
    return paths


def plot_learning_curves(results: Sequence[RunResult], out: pathlib.Path) -> list[pathlib.Path]:
    """Discounted return of training episodes against task minutes: mean over seeds in 1-minute
    bins with a 95% band, one panel per task and frequency."""
    plt = _pyplot()
    panels = sorted({(r.spec.task, r.spec.hz) for r in results})
    fig, axes = plt.subplots(1, len(panels), figsize=(4.5 * len(panels), 3.8), squeeze=False)
    for ax, (task, hz) in zip(axes[0], panels, strict=True):
        for r in (r for r in results if (r.spec.task, r.spec.hz) == (task, hz)):
            minutes, mean, half = binned_curve(r.episodes)
            ax.plot(minutes, mean, label=r.spec.label or r.spec.agent)
            ax.fill_between(minutes, mean - half, mean + half, alpha=0.2)
        ax.set_title(f"{task}, {hz:g} Hz")
        ax.set_xlabel("task time (minutes)")
        ax.set_ylabel("discounted return (eq. 5.1)")
        ax.grid(alpha=0.3)
    axes[0][-1].legend(fontsize=7)
    return _save(fig, out / "learning_curves")


def _model(result: RunResult, root: pathlib.Path) -> pathlib.Path | None:
    """The saved model of the configuration's first run (its first seed) that has one."""
    models = (root / folder / "model.npz" for folder in result.folders or (result.spec.folder,))
    return next((m for m in models if m.exists()), None)


TRAJECTORY_LABELS = ("figar", "ctco beta_h=0.005 N_RBF=2", "ctco beta_h=0.005 N_RBF=3")
"""The trained agents whose action trajectories Figure 5.5 shows (point_mass_obstacle)."""


def plot_trajectories(
    results: Sequence[RunResult], root: pathlib.Path, out: pathlib.Path
) -> list[pathlib.Path]:
    """Figure 5.5: one evaluation episode of each trained FiGAR-SAC and CTCO (N_RBF 2, 3) run
    on point_mass_obstacle (its first seed, from ``model.npz``): the desired positions it
    commanded and the path of the mass in the plane (top), and the commands against time with
    a tick at every decision (bottom). Nothing is drawn if no such run has a saved model."""
    from ctco.agents import AGENTS
    from ctco.envs import point_mass_obstacle as pmo
    from ctco.evaluate import record_episode
    from ctco.loop import EVAL_SEED_OFFSET

    runs = [
        r
        for label in TRAJECTORY_LABELS
        for r in results
        if r.spec.task == "point_mass_obstacle"
        and (r.spec.label or r.spec.agent) == label
        and _model(r, root) is not None
    ]
    if not runs:
        return []
    plt = _pyplot()
    fig, axes = plt.subplots(2, len(runs), figsize=(4.2 * len(runs), 7.0), squeeze=False)
    for column, run in enumerate(runs):
        agent = AGENTS[run.spec.agent].load(cast(pathlib.Path, _model(run, root)))
        env = agent.envs[0]
        path = record_episode(
            env, agent.deterministic_policy(0), seed=run.spec.seeds[0] + EVAL_SEED_OFFSET
        )
        plane, timeline = axes[0][column], axes[1][column]
        (ox, oy), (hx, hy) = pmo.OBSTACLE_CENTRE, pmo.OBSTACLE_HALF_SIZE
        plane.add_patch(plt.Rectangle((ox - hx, oy - hy), 2 * hx, 2 * hy, color="0.4"))
        plane.add_patch(plt.Circle(pmo.GOAL, pmo.GOAL_RADIUS, color="tab:green", alpha=0.4))
        plane.plot(*path.observations[:, :2].T, color="tab:blue", lw=1.5, label="mass")
        plane.scatter(*path.actions.T, s=3, color="tab:orange", label="desired position")
        plane.set_xlim(-pmo.ARENA_HALF_WIDTH, pmo.ARENA_HALF_WIDTH)
        plane.set_ylim(-pmo.ARENA_HALF_WIDTH, pmo.ARENA_HALF_WIDTH)
        plane.set_aspect("equal")
        plane.set_title(f"{run.spec.label or run.spec.agent}, {run.spec.hz:g} Hz")
        for axis, name in enumerate("xy"):
            timeline.step(path.times, path.actions[:, axis], where="post", label=f"desired {name}")
        for start in path.times[path.decision_starts]:
            timeline.axvline(start, color="0.8", lw=0.5, zorder=0)
        timeline.set_xlabel(f"task time (s); {path.decision_starts.size} decisions")
        timeline.set_ylabel("desired position (m)")
    axes[0][0].legend(fontsize=7)
    axes[1][0].legend(fontsize=7)
    return _save(fig, out / "fig5_5_trajectories")


def binned_curve(
    episodes: dict[str, np.ndarray], minutes_per_bin: float = 1.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(bin end in minutes, mean over seeds, 95% half-width) of per-seed means in bins of
    ``minutes_per_bin`` task-minutes."""
    bins = np.floor(episodes["task_seconds"] / (60.0 * minutes_per_bin) - 1e-9).astype(int)
    seeds = np.unique(episodes["seed"])
    table = np.full((seeds.size, bins.max() + 1), np.nan)
    for i, s in enumerate(seeds):
        for b in np.unique(bins[episodes["seed"] == s]):
            pick = (episodes["seed"] == s) & (bins == b)
            table[i, b] = episodes["discounted_return"][pick].mean()
    count = np.sum(np.isfinite(table), axis=0)
    with warnings.catch_warnings():  # a bin that only one seed reached has no spread
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(table, axis=0)
        std = np.where(count > 1, np.nanstd(table, axis=0, ddof=1), 0.0)
    ends = minutes_per_bin * np.arange(1, table.shape[1] + 1)
    return ends, mean, np.nan_to_num(half_width(std, count))


def plot_rbf_basis(out: pathlib.Path, n_rbf: int = 3, seed: int = 0) -> list[pathlib.Path]:
    """Figure 4.2: the normalized RBF basis of eq. 4.6 over normalized time, and three options
    with random weights in [-1, 1] and durations in (0, 1 s], sampled at 50 Hz (eq. 4.5)."""
    from ctco.options import option_actions, rbf_centres, rbf_features

    plt = _pyplot()
    fig, (basis, options) = plt.subplots(1, 2, figsize=(10, 3.6))
    x = np.linspace(0.0, 1.0, 201)
    for j, column in enumerate(rbf_features(x, n_rbf).T):
        basis.plot(x, column, label=f"phi_{j + 1} (centre {rbf_centres(n_rbf)[j]:.2f})")
    basis.set_xlabel("normalized time t / d")
    basis.set_title(f"normalized RBF basis, N_RBF = {n_rbf}")
    basis.legend(fontsize=7)
    rng = np.random.default_rng(seed)
    for _ in range(3):
        omega, d = rng.uniform(-1.0, 1.0, (1, n_rbf)), rng.uniform(0.2, 1.0)
        actions = option_actions(omega, d, 0.02)
        options.step(
            np.arange(len(actions)) * 0.02,
            actions[:, 0],
            where="post",
            label=f"d = {d:.2f} s, omega = {np.round(omega[0], 2).tolist()}",
        )
    options.set_xlabel("time since the decision (s)")
    options.set_ylabel("action")
    options.set_title("sampled options at 50 Hz")
    options.legend(fontsize=7)
    for ax in (basis, options):
        ax.grid(alpha=0.3)
    return _save(fig, out / "fig4_2_rbf_basis")


def write_report(root: str | pathlib.Path) -> pathlib.Path:
    """Writes ``report.md`` and the figures into the sweep folder; returns the report's path."""
    root = pathlib.Path(root)
    return _write_report_md(root, *_report(root))


def _write_report_md(
    root: pathlib.Path, tables: list[str], figures: list[pathlib.Path]
) -> pathlib.Path:
    parts = [f"# Report of {root.name}", *tables]
    parts += [f"![{p.stem}]({p.name})" for p in figures if p.suffix == ".png"]
    path = root / "report.md"
    path.write_text("\n\n".join(parts) + "\n")
    return path


def publish_report(root: str | pathlib.Path, page: str | pathlib.Path) -> pathlib.Path:
    """Puts the sweep's report into block ``report-<sweep folder>`` of the markdown ``page``,
    its PNG figures copied to ``images/<sweep folder>_<figure>.png`` beside the page (the way
    docs/results.md shows a sweep); also writes ``report.md`` as `write_report` does."""
    root, page = pathlib.Path(root), pathlib.Path(page)
    tables, figures = _report(root)
    _write_report_md(root, tables, figures)
    images = page.parent / "images"
    images.mkdir(exist_ok=True)
    links = []
    for figure in (p for p in figures if p.suffix == ".png"):
        copy = images / f"{root.name}_{figure.name}"
        shutil.copyfile(figure, copy)
        links.append(f"![{root.name}: {figure.stem}](images/{copy.name})")
    return replace_block(page, f"report-{root.name}", "\n\n".join([*tables, *links]))


def _report(root: pathlib.Path) -> tuple[list[str], list[pathlib.Path]]:
    """The report's text parts (method note and tables) and its figure files."""
    results = load_results(root)
    if not results:
        raise ValueError(f"{root}: no run has finished an episode yet")
    figures = plot_final_vs_frequency(results, root) + plot_learning_curves(results, root)
    figures += plot_sensitivity_grid(results, root)
    figures += plot_trajectories(results, root, root)
    write_seed_table(results, root)
    tables = [_method_note(results)]
    tables += sensitivity_tables(results) + comparison_tables(results) + iqm_tables(results)
    tables += paired_tables(results)
    tables += cost_tables(results)
    return tables, figures


def _method_note(results: Sequence[RunResult]) -> str:
    unfinished = [r.spec.folder for r in results if not r.completed]
    note = (
        "Final performance: per seed, the mean discounted return (eq. 5.1) of the training "
        "episodes in the last 10% of the budget; mean over seeds +- its 95% interval "
        "(Student's t). The thesis' code read it differently: the mean per one-minute bin of "
        "task time, averaged over the last 2 bins; the comparison tables give that too. "
        "'(agree)' marks a cell whose mean differs from the thesis' by less "
        "than the 95% interval of the difference (sqrt(h^2 + h_thesis^2)); at a budget "
        "below the thesis' 400 minutes that compares an earlier point of learning with its end. "
        "Per seed (final performance, best training episode, latest deterministic evaluation, "
        "decisions per task second, mean duration): seeds.csv, beside report.md."
    )
    if unfinished:
        note += f" Not finished (reported where they are): {', '.join(unfinished)}."
    return note


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, stem: pathlib.Path, tight: bool = True) -> list[pathlib.Path]:
    if tight:  # a figure with a colour bar over several panels lays itself out
        fig.tight_layout()
    paths = [stem.with_suffix(".png"), stem.with_suffix(".pdf")]
    for p in paths:
        fig.savefig(p, dpi=110)
    _pyplot().close(fig)
    return paths
