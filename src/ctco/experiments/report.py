"""`ctco report SWEEP_DIR`: a sweep's runs as the thesis' tables and figures, next to its numbers.

For every run it reads ``metrics.csv`` and computes the thesis' final performance: per seed, the
mean discounted return (eq. 5.1) of the training episodes in the last 10% of the run's budget;
over seeds, the mean and its 95% interval (Student's t, `ctco.core.statistics`). Tables 5.1-5.3
print a mean +- an interval they do not name; it is read as the 95% one the figures name.
A half-finished run is reported at the budget it has reached, marked as such.

Where a run has at least five seeds, ``report.md`` also gives the interquartile mean with a 95%
stratified-bootstrap interval from rliable (``pip install 'ctco[stats]'``).

Outputs in the sweep folder: ``report.md`` (the tables; for Tables 5.1-5.3 each cell next to
the thesis' value, marked where the two agree within the interval of their difference),
``final_vs_frequency.png/.pdf`` (final performance against F per configuration and task),
``learning_curves.png/.pdf`` and, for runs that learn beta_h towards a target decision rate,
``learned_beta_h.png/.pdf`` (beta_h's path and the decision rate against the target) with a
table of the rate each reached, and with ``--against OTHER_SWEEP ...`` a table of those runs
beside the fixed-beta_h runs of the other sweeps.
"""

from __future__ import annotations

import json
import pathlib
import shutil
from collections.abc import Sequence
from typing import Any

from ctco.core.markdown import replace_block
from ctco.experiments.plots import (
    TRAJECTORY_LABELS,
    binned_curve,
    plot_final_vs_frequency,
    plot_learned_beta_h,
    plot_learning_curves,
    plot_rbf_basis,
    plot_sensitivity_grid,
    plot_trajectories,
    sensitivity_grid,
)
from ctco.experiments.results import (
    RunResult,
    load_results,
)
from ctco.experiments.tables import (
    IQM_MIN_SEEDS,
    SEED_COLUMNS,
    Cell,
    agent_difference_tables,
    budget_note,
    comparison_tables,
    cost_tables,
    decision_rate_tables,
    iqm_interval,
    iqm_tables,
    learned_against_fixed_tables,
    means_agree,
    measure_tables,
    paired_difference,
    paired_tables,
    seed_rows,
    sensitivity_cells,
    sensitivity_tables,
    write_seed_table,
)
from ctco.training.run_dir import RunDir


def write_report(
    root: str | pathlib.Path, against: Sequence[str | pathlib.Path] = ()
) -> pathlib.Path:
    """Writes ``report.md`` and the figures into the sweep folder; returns the report's path.
    ``against``: other sweep folders whose fixed-beta_h CTCO runs the sweep's learned-beta_h
    runs are set beside (`learned_against_fixed_tables`)."""
    root = pathlib.Path(root)
    return _write_report_md(root, *_report(root, against))


def _write_report_md(
    root: pathlib.Path, tables: list[str], figures: list[pathlib.Path]
) -> pathlib.Path:
    parts = [f"# Report of {root.name}", *tables]
    parts += [f"![{p.stem}]({p.name})" for p in figures if p.suffix == ".png"]
    path = root / "report.md"
    path.write_text("\n\n".join(parts) + "\n")
    return path


def publish_report(
    root: str | pathlib.Path,
    page: str | pathlib.Path,
    against: Sequence[str | pathlib.Path] = (),
) -> pathlib.Path:
    """Puts the sweep's report into block ``report-<sweep folder>`` of the markdown ``page``,
    its PNG figures copied to ``images/<sweep folder>_<figure>.png`` beside the page (the way
    docs/results.md shows a sweep); also writes ``report.md`` as `write_report` does."""
    root, page = pathlib.Path(root), pathlib.Path(page)
    tables, figures = _report(root, against)
    _write_report_md(root, tables, figures)
    images = page.parent / "images"
    images.mkdir(exist_ok=True)
    links = []
    for figure in (p for p in figures if p.suffix == ".png"):
        copy = images / f"{root.name}_{figure.name}"
        shutil.copyfile(figure, copy)
        links.append(f"![{root.name}: {figure.stem}](images/{copy.name})")
    return replace_block(page, f"report-{root.name}", "\n\n".join([*tables, *links]))


def _report(
    root: pathlib.Path, against: Sequence[str | pathlib.Path] = ()
) -> tuple[list[str], list[pathlib.Path]]:
    """The report's text parts (method note and tables) and its figure files."""
    results = load_results(root)
    if not results:
        raise ValueError(f"{root}: no run has finished an episode yet")
    others = [(pathlib.Path(a).name, r) for a in against for r in load_results(a)]
    figures = plot_final_vs_frequency(results, root) + plot_learning_curves(results, root)
    figures += plot_sensitivity_grid(results, root) + plot_learned_beta_h(results, root)
    figures += plot_trajectories(results, root, root)
    write_seed_table(results, root)
    tables = [_method_note(results)]
    tables += sensitivity_tables(results) + comparison_tables(results) + iqm_tables(results)
    tables += paired_tables(results) + agent_difference_tables(results)
    tables += cost_tables(results) + decision_rate_tables(results)
    tables += learned_against_fixed_tables(results, others) + measure_tables(results)
    return tables + provenance_tables(root), figures


def provenance_tables(root: pathlib.Path) -> list[str]:
    """What the sweep's runs ran on (their config.json's ``provenance``), one row per
    software and machine; none where no run has recorded it."""
    counts: dict[tuple[str, str], int] = {}
    runs = [RunDir(root / folder) for folder in json.loads((root / "sweep.json").read_text())]
    for config in (run.read_config() for run in runs if run.config.exists()):
        records = config.get("provenance") or [None]
        for key in dict.fromkeys(_provenance_row(record) for record in records):
            counts[key] = counts.get(key, 0) + 1
    if set(counts) <= {_provenance_row(None)}:
        return []
    lines = [
        "What the runs ran on (each run's config.json, `provenance`; a run resumed with other "
        "software or on another machine counts once for each):",
        "",
        "| software | machine | runs |",
        "|---|---|---:|",
    ]
    lines += [f"| {soft} | {where} | {n} |" for (soft, where), n in counts.items()]
    return ["\n".join(lines)]


def _provenance_row(record: dict[str, Any] | None) -> tuple[str, str]:
    if record is None or not record.get("software"):
        return "not recorded (started before ctco recorded it)", ""
    software = ", ".join(f"{k} {v}" for k, v in record.get("software", {}).items())
    machine = record.get("machine", {})
    where = f"{machine.get('processor', '?')}, {machine.get('cpus', '?')} CPUs"
    if record.get("xla_flags"):
        where += f", XLA_FLAGS='{record['xla_flags']}'"
    return software, where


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
        "decisions per task second, mean duration, the task's own measures): seeds.csv, beside "
        "report.md."
    )
    if unfinished:
        note += f" Not finished (reported where they are): {', '.join(unfinished)}."
    return note


__all__ = [  # the report's own calls, and what it was one module with (results, tables, plots)
    "IQM_MIN_SEEDS",
    "SEED_COLUMNS",
    "TRAJECTORY_LABELS",
    "Cell",
    "RunResult",
    "agent_difference_tables",
    "binned_curve",
    "budget_note",
    "comparison_tables",
    "cost_tables",
    "decision_rate_tables",
    "iqm_interval",
    "iqm_tables",
    "learned_against_fixed_tables",
    "load_results",
    "means_agree",
    "measure_tables",
    "paired_difference",
    "paired_tables",
    "plot_final_vs_frequency",
    "plot_learned_beta_h",
    "plot_learning_curves",
    "plot_rbf_basis",
    "plot_sensitivity_grid",
    "plot_trajectories",
    "publish_report",
    "seed_rows",
    "sensitivity_cells",
    "sensitivity_grid",
    "sensitivity_tables",
    "write_report",
    "write_seed_table",
]
