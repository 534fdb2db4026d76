"""The four agents on point_mass at 50 and 500 Hz, at one budget (thesis Figure 5.3, reduced).

    python benchmarks/baselines_point_mass.py            # print
    python benchmarks/baselines_point_mass.py --write    # docs/results.md + docs/images

Reads the baselines and fig5_3's own CTCO cells (N_RBF 3, beta_h 0.005 and the caption's 0.05)
from a sweep folder (``ctco sweep fig5_3 --tasks point_mass --hz 50 500 --seeds 0-4 --minutes 30
--out runs/sweeps/fig5_3_pm``), and CTCO's Table 5.1 runs from
``benchmarks/point_mass_frequencies.py``'s folders (``runs/ctco_pm_<hz>``, beta_h 0.005,
60 task-minutes, whose first 30 minutes are a 30-minute run; earlier code). Final performance
is the thesis' measure (eq. 5.1, training episodes in the last 10% of the budget, per seed);
the interquartile mean and its 95% stratified-bootstrap interval come from rliable. The
learning curves are the mean over seeds of each seed's mean return in 3-minute bins, with a 95%
band over seeds (Student's t; the table recorded before 2026-12-14 used 1.96 standard
errors). A run not finished yet shows how far it got; its curve stops there.
"""

from __future__ import annotations

import argparse
import datetime
import pathlib
from typing import Any

import numpy as np
from _docs import publish, save_figure
from point_mass_frequencies import summarize

from ctco.experiments.plots import binned_curve
from ctco.training.run_log import read_csv

ROOT = pathlib.Path(__file__).resolve().parents[1]
BASELINES = {"sac": "SAC", "figar": "FiGAR-SAC", "dac": "DAC-PPO"}
BIN_MINUTES = 3.0


def run_folders(hz: float, sweep: pathlib.Path) -> list[tuple[str, pathlib.Path]]:
    """(name, run folder) of every row at ``hz``."""
    return [
        ("CTCO (Table 5.1 runs)", ROOT / "runs" / f"ctco_pm_{hz:g}"),
        *(
            (f"CTCO beta_h {b:g}", sweep / f"ctco_point_mass_{hz:g}hz_beta_h{b:g}_n_rbf3")
            for b in (0.005, 0.05)
        ),
        *((name, sweep / f"{agent}_point_mass_{hz:g}hz") for agent, name in BASELINES.items()),
    ]


def binned(folder: pathlib.Path, minutes: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(bin ends in minutes, mean over seeds, 95% half-width) of the training returns up to
    ``minutes``."""
    m = read_csv(folder / "metrics.csv")
    within = {k: v[m["task_seconds"] <= 60.0 * minutes] for k, v in m.items()}
    return binned_curve(within, BIN_MINUTES)


def iqm_text(per_seed: list[float]) -> str:
    try:
        from rliable import library, metrics

        from ctco.experiments.tables import iqm_interval
    except ImportError:
        return "(pip install 'ctco[stats]')"
    iqm, (low, high) = iqm_interval(np.asarray(per_seed), 2000, library, metrics)
    return f"{iqm:.2f} [{low:.2f}, {high:.2f}]"


def tables(sweep: pathlib.Path, minutes: float) -> list[str]:
    lines = [
        f"Measured {datetime.date.today().isoformat()}: 5 seeds per cell, {minutes:g} "
        "task-minutes, "
        "`python benchmarks/baselines_point_mass.py`.",
        "",
        "| agent | F (Hz) | final performance (mean +- 95%) | per seed | IQM [95%] "
        "| decisions / task s | mean duration (s) | wall s / task s (5 seeds) |",
        "|---|---:|---|---|---|---:|---:|---:|",
    ]
    bins = round(minutes / BIN_MINUTES)
    ends = " | ".join(f"{BIN_MINUTES * (i + 1):g}" for i in range(bins))
    curves = [
        "",
        f"| training return, mean of seeds, {BIN_MINUTES:g}-minute bins ending at | {ends} |",
        "|---|" + "---:|" * bins,
    ]
    for hz in (50.0, 500.0):
        for name, folder in run_folders(hz, sweep):
            s: dict[str, Any] | None = summarize(folder, minutes)
            if s is None:
                lines.append(f"| {name} | {hz:g} | (not run) | | | | | |")
                continue
            if "mean" not in s:
                got = f"(at {s['reached_minutes']:.1f} task-min)"
                lines.append(f"| {name} | {hz:g} | {got} | | | | | |")
            else:
                per_seed = ", ".join(f"{v:.2f}" for v in s["per_seed"])
                lines.append(
                    f"| {name} | {hz:g} | {s['mean']:.2f} +- {s['ci']:.2f} | {per_seed} "
                    f"| {iqm_text(s['per_seed'])} | {s['decisions_per_second']:.1f} "
                    f"| {s['duration']:.3f} | {s['wall_minutes_per_task_minute']:.2f} |"
                )
            _, mean, _ = binned(folder, minutes)
            padded = np.concatenate([mean, np.full(max(0, bins - mean.size), np.nan)])
            values = " | ".join("-" if np.isnan(v) else f"{v:.2f}" for v in padded)
            curves.append(f"| {name}, {hz:g} Hz | {values} |")
    return lines + curves


def plot(sweep: pathlib.Path, minutes: float) -> pathlib.Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for axis, hz in zip(axes, (50.0, 500.0), strict=True):
        for name, folder in run_folders(hz, sweep):
            if not (folder / "metrics.csv").exists():
                continue
            ends, mean, half = binned(folder, minutes)
            if ends.size == 0 or ends[-1] < minutes:
                name += f" (to minute {ends[-1] if ends.size else 0:g})"
            axis.plot(ends, mean, marker="o", markersize=3, label=name)
            axis.fill_between(ends, mean - half, mean + half, alpha=0.2)
        axis.set_title(f"point_mass, {hz:g} Hz (5 seeds, 95% band)")
        axis.set_xlabel("task time (minutes)")
        axis.grid(alpha=0.3)
    axes[0].set_ylabel("discounted return (eq. 5.1)")
    axes[0].legend(fontsize=8)
    return save_figure(fig, "baselines_point_mass.png")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweep", type=pathlib.Path, default=ROOT / "runs/sweeps/fig5_3_pm")
    parser.add_argument("--minutes", type=float, default=30.0)
    parser.add_argument("--write", action="store_true")
    args = parser.parse_args()
    lines = tables(args.sweep, args.minutes)
    lines += ["", "![the four agents on point_mass](images/baselines_point_mass.png)"]
    if args.write:
        print(f"wrote {plot(args.sweep, args.minutes)}")
    publish(lines, "results.md", "baselines-point-mass", args.write)


if __name__ == "__main__":
    main()
