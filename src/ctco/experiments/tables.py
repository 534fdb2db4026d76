"""The report's tables: Tables 5.1-5.3 next to the thesis' numbers, final performance against
the frequency, paired differences, costs, the interquartile mean (rliable), and seeds.csv."""

from __future__ import annotations

import csv
import pathlib
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from scipy import special

from ctco.core.statistics import finite_mean, mean_and_interval, welch_difference
from ctco.experiments.results import RunResult
from ctco.experiments.thesis import SENSITIVITY_TABLES, TABLE_NUMBERS
from ctco.training.episodes import INTERRUPTION_COLUMNS
from ctco.training.run_dir import RunDir
from ctco.training.run_log import (
    by_budget,
    final_episodes,
    final_performance,
    final_window,
    read_csv,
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
    """The CTCO runs of the thesis' table tasks, per task, by their cell; runs with a learned
    beta_h (``beta_h="auto"``) are no cell of those fixed-beta_h tables and are left out."""
    cells: dict[str, dict[Cell, RunResult]] = {}
    for r in results:
        if r.spec.agent == "ctco" and r.spec.task_name in TABLE_NUMBERS:
            settings = _ctco_settings(r)
            if isinstance(settings["beta_h"], str):
                continue
            cell = (settings["beta_h"], settings["n_rbf"], r.spec.hz)
            cells.setdefault(r.spec.task_name, {})[cell] = r
    return dict(sorted(cells.items()))


def _ctco_settings(r: RunResult) -> dict[str, Any]:
    """A CTCO run's settings with every default its spec leaves out filled in."""
    from dataclasses import asdict

    from ctco.agents.ctco import CTCOConfig

    return {**asdict(CTCOConfig()), **dict(r.spec.settings)}


def budget_note(cells: dict[Cell, RunResult]) -> str:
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
            f"### Table {TABLE_NUMBERS[task]}: CTCO on {task} ({budget_note(mine)})",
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


def _frequency_tables(
    results: Sequence[RunResult], heading: str, cell: Callable[[RunResult], str], seeds: bool
) -> list[str]:
    """Per task: a row per configuration (label), a column per frequency, ``cell(run)`` in
    each (and the number of seeds at the end of the row if ``seeds``)."""
    tables = []
    for task in sorted({r.spec.task_name for r in results}):
        mine = [r for r in results if r.spec.task_name == task]
        hz = sorted({r.spec.hz for r in mine})
        tail = (" seeds |", "---:|") if seeds else ("", "")
        lines = [
            f"### {task}: {heading}",
            "",
            "| configuration | " + " | ".join(f"F = {f:g} Hz" for f in hz) + " |" + tail[0],
            "|---|" + "---:|" * len(hz) + tail[1],
        ]
        for label in dict.fromkeys(r.name for r in mine):
            by_hz = {r.spec.hz: r for r in mine if r.name == label}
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
    return _mean_cell(list(r.moving_average.values()))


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
    p = float(2 * special.stdtr(d.size - 1, -abs(mean) / (sd / np.sqrt(d.size)))) if sd > 0 else 0.0
    return mean, half, p, int(d.size)


def paired_tables(results: Sequence[RunResult]) -> list[str]:
    """Per task with runs at two or more rates: for each configuration, the paired difference
    of its final performance between the highest and the lowest rate (same seeds)."""
    tables = []
    for task in sorted({r.spec.task_name for r in results}):
        mine = [r for r in results if r.spec.task_name == task]
        rows = []
        for label in dict.fromkeys(r.name for r in mine):
            by_hz = {r.spec.hz: r for r in mine if r.name == label}
            if len(by_hz) < 2:
                continue
            low, high = min(by_hz), max(by_hz)
            mean, half, p, n = paired_difference(by_hz[low], by_hz[high])
            ci = "" if np.isnan(half) else f" +- {half:.2f}"
            rows.append(
                f"| {label} | {high:g} - {low:g} Hz | {mean:+.2f}{ci} | {_p_value(p)} | {n} |"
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


def agent_difference_tables(results: Sequence[RunResult]) -> list[str]:
    """Per task whose runs hold more than one agent: at each rate (and budget), every
    configuration's final performance against the task's first (in the sweep's order; fig5_3's
    CTCO): the first minus it, its 95% interval and Welch's t test (the seeds of two agents are
    independent samples, not pairs; the p values are per comparison, not adjusted for how many
    the table makes)."""
    tables = []
    for task, mine in _by_task(results):
        if len({r.spec.agent for r in mine}) < 2:
            continue
        first = mine[0].name
        reference = {(r.spec.hz, r.minutes): r for r in mine if r.name == first}
        rows = [
            _difference_row(reference[(r.spec.hz, r.minutes)], r)
            for r in mine
            if r.name != first and (r.spec.hz, r.minutes) in reference
        ]
        if rows:
            lines = _table_head(
                f"{task}: {first} minus each other configuration, rate by rate",
                "configuration | F | difference (mean +- 95%) | Welch's t test p | seeds",
            )
            tables.append("\n".join([*lines, *rows]))
    return tables


def _difference_row(reference: RunResult, other: RunResult) -> str:
    if not reference.per_seed or not other.per_seed:
        seeds = f"{len(reference.per_seed)} / {len(other.per_seed)}"
        return f"| {other.name} | {other.spec.hz:g} Hz | | | {seeds} |"
    diff, half, p = welch_difference(reference.per_seed, other.per_seed)
    ci = "" if np.isnan(half) else f" +- {half:.2f}"
    return (
        f"| {other.name} | {other.spec.hz:g} Hz | {diff:+.2f}{ci} "
        f"| {_p_value(p)} "
        f"| {len(reference.per_seed)} / {len(other.per_seed)} |"
    )


def _p_value(p: float) -> str:
    """Two decimals, or one significant digit below 0.01 (not "0.00")."""
    return "" if np.isnan(p) else f"{p:.2f}" if p >= 0.01 else f"{p:.1g}"


def cost_tables(results: Sequence[RunResult]) -> list[str]:
    """Per task: what each run cost and how often it decided. Wall seconds per seed-task-minute
    are the configuration's wall time over its seeds' task-minutes: a population's wall (all
    its seeds at once) shared among its seeds, or, trained in one-seed parts, a part's mean;
    either is what one core spent on a seed. Decisions per task second and the mean executed
    duration are over the episodes of the final 10% of the budget."""
    tables = []
    for task, mine in _by_task(results):
        lines = _table_head(
            f"{task}: wall time and decisions",
            "configuration | F | seeds | task-minutes | wall s per seed-task-minute "
            "| decisions per task second | mean duration (s)",
        )
        for r in mine:
            lines.append(
                f"| {r.name} | {r.spec.hz:g} Hz | {len(r.per_seed)} "
                f"| {r.minutes:.0f} | {r.wall_seconds / (r.minutes * len(r.per_seed)):.1f} "
                f"| {_late_mean(r, 'decisions_per_second'):.2f} "
                f"| {_late_mean(r, 'duration_mean'):.3f} |"
            )
        tables.append("\n".join(lines))
    return tables


def _late_mean(r: RunResult, column: str) -> float:
    """``column``'s mean over every seed's episodes in the final 10% of the budget (over the
    last episodes where a half-finished run has none there yet)."""
    e = r.episodes
    late = final_window(e["task_seconds"], 60.0 * r.minutes)
    late = late if late.any() else e["task_seconds"] == e["task_seconds"].max()
    return float(e[column][late].mean())


INTERRUPTION_MEASURES = tuple(INTERRUPTION_COLUMNS[1:])
"""Columns of CTCO's runs with ``interrupt_every`` that `measure_tables` and ``seeds.csv`` give
beside the task's own measures (per task second and fractions; not the counts)."""


def episode_measures(r: RunResult) -> tuple[str, ...]:
    """The run's per-episode measures beyond the return and the decisions: the task's own
    (`RunResult.measures`), then the interruption columns where it has them."""
    return (*r.measures, *(c for c in INTERRUPTION_MEASURES if c in r.episodes))


def measure_tables(results: Sequence[RunResult]) -> list[str]:
    """Per task whose runs have `episode_measures`: for each run, each measure's mean over a
    seed's episodes in the final 10% of the budget, then mean over seeds +- 95% (over the
    seeds that have it; their count beside the cell where some have not). A measure no run of
    the task has a value of (the return after a jump where the target never jumps) is left
    out, and a task left with none has no table."""
    tables = []
    for task, mine in _by_task([r for r in results if episode_measures(r)]):
        names = list(dict.fromkeys(m for r in mine for m in episode_measures(r)))
        names = [name for name in names if any(_measure_cell(r, name) for r in mine)]
        if not names:
            continue
        lines = _table_head(
            f"{task}: the episodes' own measures, final 10% (mean +- 95% over seeds)",
            "configuration | F | seeds | " + " | ".join(names),
        )
        for r in mine:
            seeds = len(r.seeds_with_values)
            cells = " | ".join(_measure_cell(r, name) for name in names)
            lines.append(f"| {r.name} | {r.spec.hz:g} Hz | {seeds} | {cells} |")
        tables.append("\n".join(lines))
    return tables


def _measure_cell(r: RunResult, name: str) -> str:
    """The mean over seeds of ``name``'s per-seed means in the final 10% of the budget."""
    if name not in episode_measures(r):
        return ""
    values = [_seed_measure(r, name, s) for s in r.seeds_with_values]
    finite = [v for v in values if np.isfinite(v)]
    cell = _mean_cell(finite)
    return f"{cell} ({len(finite)} seeds)" if cell and len(finite) < len(values) else cell


def _seed_measure(r: RunResult, name: str, seed: int) -> float:
    return finite_mean(r.episodes[name][final_episodes(r.episodes, seed, 60.0 * r.minutes)])


def _mean_cell(values: Sequence[float]) -> str:
    if not values:
        return ""
    mean, ci = mean_and_interval(values)
    return f"{mean:.2f}" + ("" if np.isnan(ci) else f" +- {ci:.2f}")


def learned_beta_h(r: RunResult) -> bool:
    """Whether the run learns beta_h towards a target decision rate (``beta_h="auto"``)."""
    return dict(r.spec.settings).get("beta_h") == "auto" and "beta_h" in r.episodes


def decision_rate_tables(results: Sequence[RunResult]) -> list[str]:
    """Per task, the runs with a learned beta_h: the target decision rate, the rate each seed
    measured in the final 10% of the budget (mean over seeds +- 95%), how far off the target
    that is (the constraint is "at most the target": a rate below it with beta_h near its floor
    is a slack constraint, not a miss), and where beta_h ended (mean over seeds, lowest and
    highest)."""
    tables = []
    for task, mine in _by_task([r for r in results if learned_beta_h(r)]):
        lines = _table_head(
            f"{task}: the learned beta_h against its target decision rate",
            "configuration | F | seeds | target (decisions per task second) "
            "| measured, final 10% (mean +- 95%) | off the target (below: slack) "
            "| beta_h at the end (mean; lowest - highest)",
        )
        for r in mine:
            target = float(dict(r.spec.settings)["target_decision_rate"])
            rates, ends = [], []
            for seed in r.seeds_with_values:
                late = final_episodes(r.episodes, seed, 60.0 * r.minutes)
                rates.append(float(r.episodes["decisions_per_second"][late].mean()))
                ends.append(float(r.episodes["beta_h"][late][-1]))
            mean, ci = mean_and_interval(rates)
            interval = "" if np.isnan(ci) else f" +- {ci:.2f}"
            lines.append(
                f"| {r.name} | {r.spec.hz:g} Hz | {len(rates)} | {target:g} "
                f"| {mean:.2f}{interval} | {100.0 * (mean / target - 1.0):+.0f}% "
                f"| {np.mean(ends):.2g}; {min(ends):.2g} - {max(ends):.2g} |"
            )
        tables.append("\n".join(lines))
    return tables


LEARNED_COST_SETTINGS = ("beta_h", "target_decision_rate", "beta_h_lr", "beta_h_init")
"""The settings that make beta_h learned or fixed (or only matter when it is learned); a
fixed-beta_h run is comparable with a learned one where all the others agree (N_RBF, ...)."""


def learned_against_fixed_tables(
    results: Sequence[RunResult], fixed: Sequence[tuple[str, RunResult]]
) -> list[str]:
    """Per task with runs that learn beta_h: at each rate, the learned run next to every CTCO run
    with a fixed beta_h in ``fixed`` (each named by the sweep it comes from) of the same task
    (and task options), rate, budget and other settings; the best and the worst fixed one by
    mean marked (among those with two or more seeds). Each row gives the final performance (mean
    +- 95%), the decisions per task second in the final 10%, and the learned run minus it with
    its 95% interval and Welch's t test (the claim of ``beta_h="auto"``: one target serves each
    task as well as its best fixed beta_h does). Where the learned run is half-finished, the
    fixed ones are read at the budget it has reached, so that both sides of a difference come
    from the same task time."""
    tables = []
    for task, mine in _by_task([r for r in results if learned_beta_h(r)]):
        rows = []
        for learned in mine:
            peers = sorted(
                (
                    (name, _at_budget(r, learned.minutes))
                    for name, r in fixed
                    if _fixed_peer(learned, r)
                ),
                key=lambda item: float(_ctco_settings(item[1])["beta_h"]),
            )
            if not peers:
                continue
            rows.append(_against_row(learned, "this sweep", None, ""))
            ranks = _best_and_worst(
                [r.mean for _, r in peers], [len(r.seeds_with_values) for _, r in peers]
            )
            rows += [
                _against_row(r, name, learned, rank)
                for (name, r), rank in zip(peers, ranks, strict=True)
            ]
        if rows:
            lines = _table_head(
                f"{task}: the learned beta_h against fixed ones (same rate, budget and N_RBF)",
                "configuration | from | F | seeds | final (mean +- 95%) "
                "| decisions per task second | learned minus it (mean +- 95%) "
                "| Welch's t test p",
            )
            tables.append("\n".join([*lines, *rows]))
    return tables


def _fixed_peer(learned: RunResult, r: RunResult) -> bool:
    """Whether ``r`` is a CTCO run with a fixed beta_h comparable with ``learned``."""
    if r.spec.agent != "ctco" or isinstance(_ctco_settings(r)["beta_h"], str):
        return False
    same = (r.spec.task_name, r.spec.hz, r.spec.minutes) == (
        learned.spec.task_name,
        learned.spec.hz,
        learned.spec.minutes,
    )
    theirs, mine = (
        {k: v for k, v in _ctco_settings(x).items() if k not in LEARNED_COST_SETTINGS}
        for x in (r, learned)
    )
    return same and theirs == mine


def _at_budget(r: RunResult, minutes: float) -> RunResult:
    """``r`` read at ``minutes`` of task time where that is less than it has reached."""
    if minutes >= r.minutes:
        return r
    seeds = list(r.seeds_with_values)
    values = final_performance(r.episodes, seeds, 60.0 * minutes)["per_seed"]
    per_seed = [np.nan if (v := values[str(s)]) is None else float(v) for s in seeds]
    mean, ci = mean_and_interval(per_seed)
    return replace(r, per_seed=per_seed, mean=mean, ci=ci, minutes=minutes)


def _best_and_worst(means: Sequence[float], seeds: Sequence[int]) -> list[str]:
    """ " (best)" and " (worst)" by mean among the finite ones measured on two or more seeds
    (``seeds``, one count per mean; a one-seed mean is not ranked: nothing says how far it is
    from its configuration's), nothing where fewer than two differ."""
    pairs = zip(means, seeds, strict=True)
    ranked = [m if n >= 2 and np.isfinite(m) else np.nan for m, n in pairs]
    finite = [m for m in ranked if np.isfinite(m)]
    if len(set(finite)) < 2:
        return [""] * len(means)
    high, low = max(finite), min(finite)
    return [" (best)" if m == high else " (worst)" if m == low else "" for m in ranked]


def _against_row(r: RunResult, sweep: str, learned: RunResult | None, rank: str) -> str:
    final = _mean_cell(r.per_seed) or "nan"
    if not np.all(np.isfinite(r.per_seed)):
        final = f"nan ({_not_finite(r)} of {len(r.per_seed)} seeds not finite)"
    difference, p = "", ""
    if learned is not None and learned.per_seed and r.per_seed:
        diff, half, p_value = welch_difference(learned.per_seed, r.per_seed)
        difference = f"{diff:+.2f}" + ("" if np.isnan(half) else f" +- {half:.2f}")
        p = _p_value(p_value)
    if r.minutes < r.spec.minutes:  # a half-finished run, or one read where another is
        rank += f" (at {r.minutes:.0f} of {r.spec.minutes:g} task-min)"
    return (
        f"| {r.name}{rank} | {sweep} | {r.spec.hz:g} Hz | {len(r.per_seed)} | {final} "
        f"| {_late_mean(r, 'decisions_per_second'):.2f} | {difference} | {p} |"
    )


def _by_task(results: Sequence[RunResult]) -> list[tuple[str, list[RunResult]]]:
    """Per task (sorted), its runs: configurations in the order given, each from the lowest
    rate to the highest."""
    out = []
    for task in sorted({r.spec.task_name for r in results}):
        mine = [r for r in results if r.spec.task_name == task]
        labels = list(dict.fromkeys(r.name for r in mine))
        out.append((task, sorted(mine, key=lambda r: (labels.index(r.name), r.spec.hz))))
    return out


def _table_head(title: str, columns: str) -> list[str]:
    """A report table's heading and header rows: ``columns`` as ``a | b | c``, the first
    left-aligned and the others right-aligned."""
    count = columns.count("|") + 1
    return [f"### {title}", "", f"| {columns} |", "|---|" + "---:|" * (count - 1)]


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
"""The columns of a sweep's ``seeds.csv``: one row per seed of every configuration (then the
task's own measures, `RunResult.measures`, where a run has any)."""


def seed_rows(results: Sequence[RunResult], root: pathlib.Path) -> list[dict[str, Any]]:
    """One row per seed: its final performance (eq. 5.1, the final 10% of the budget), its
    best training episode by the budget, its deterministic evaluation latest by the budget
    (``eval.csv``; nan where the run evaluated none), and its decisions per task second and mean
    executed duration over the final 10% (and the task's own measures, means over the same
    episodes), for the numbers behind a cell's mean."""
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
                    "configuration": r.name,
                    "task": r.spec.task_name,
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
                    **{m: finite_mean(r.episodes[m][late]) for m in episode_measures(r)},
                }
            )
    return rows


def _evaluations(root: pathlib.Path, folders: Sequence[str]) -> dict[str, np.ndarray]:
    paths = [RunDir(root / f).evaluations for f in folders]
    tables = [read_csv(p) for p in paths if p.exists()]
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
    measures = dict.fromkeys(m for r in results for m in episode_measures(r))
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, [*SEED_COLUMNS, *measures])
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
