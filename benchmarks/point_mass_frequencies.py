"""CTCO (or a baseline) on point_mass at several frequencies, next to thesis Table 5.1.

    python benchmarks/point_mass_frequencies.py run --hz 50 500 --minutes 60 --seeds 0-4
    python benchmarks/point_mass_frequencies.py report --write     # docs/results.md

``run`` trains one population (all seeds in one process) per frequency, one process per core
at a time, with single-threaded XLA so that two processes do not fight over the cores; each
run is a folder ``runs/<agent>_pm_<hz>`` as ``ctco train`` writes it (``--resume`` works).
``report`` reads those folders. Final performance is the thesis' measure: the mean discounted
return (eq. 5.1) of the training episodes in the last 10% of the budget, per seed; the table
gives the mean over seeds and its 95% interval (Student's t, `ctco.core.statistics`; tables
recorded before 2026-12-14 used 1.96 standard errors).
"""

from __future__ import annotations

import argparse
import os
import pathlib
import subprocess
import sys
from typing import Any

import numpy as np
from _docs import replace_block, save_figure

from ctco.core.statistics import half_width
from ctco.experiments.thesis import SENSITIVITY_TABLES
from ctco.training.run_log import final_performance, read_csv

ROOT = pathlib.Path(__file__).resolve().parents[1]
THESIS_TABLE_5_1 = {  # beta_h = 0.005, N_RBF = 3, 400 task-minutes, 30 seeds
    int(hz): cell
    for (beta_h, n_rbf, hz), cell in SENSITIVITY_TABLES["point_mass"].items()
    if (beta_h, n_rbf) == (0.005, 3)
}


def run_folder(agent: str, hz: float) -> pathlib.Path:
    return ROOT / "runs" / f"{agent}_pm_{hz:g}"


def launch(args: argparse.Namespace) -> None:
    env = {
        **os.environ,
        "XLA_FLAGS": "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1",
    }
    cores = max(1, min(args.workers, os.cpu_count() or 1))
    pending = list(args.hz)
    running: list[tuple[subprocess.Popen[bytes], float]] = []
    while pending or running:
        while pending and len(running) < cores:
            hz = pending.pop(0)
            folder = run_folder(args.agent, hz)
            command = [
                sys.executable,
                "-m",
                "ctco.cli",
                "train",
                "--agent",
                args.agent,
                "--task",
                "point_mass",
                "--hz",
                f"{hz:g}",
                "--minutes",
                f"{args.minutes:g}",
                "--seeds",
                args.seeds,
                "--out",
                str(folder),
                "--checkpoint-every",
                "300",
                "--no-progress",
            ]
            if (folder / "checkpoint.npz").exists():
                command.append("--resume")
            log = open(folder.with_suffix(".log"), "ab")  # noqa: SIM115  (closed with the process)
            running.append((subprocess.Popen(command, env=env, stdout=log, stderr=log), hz))
            print(f"started {hz:g} Hz: {folder}", flush=True)
        process, hz = running.pop(0)
        process.wait()
        print(f"finished {hz:g} Hz with exit code {process.returncode}", flush=True)


def summarize(folder: pathlib.Path, minutes: float) -> dict[str, Any] | None:
    """Final performance at a budget of ``minutes`` task-minutes, read from the run's episodes.

    A run trained for longer holds the shorter budget's run inside it: the loop with a fixed seed
    is deterministic and nothing before minute B depends on the total budget, so the first B
    minutes of a 60-minute run are a B-minute run."""
    if not (folder / "metrics.csv").exists():
        return None
    episodes = read_csv(folder / "metrics.csv")
    budget = 60.0 * minutes
    seeds = [int(s) for s in np.unique(episodes["seed"])]
    reached = min(episodes["task_seconds"][episodes["seed"] == s].max() for s in seeds)
    if reached < budget:
        return {"reached_minutes": reached / 60.0}
    within = {k: v[episodes["task_seconds"] <= budget] for k, v in episodes.items()}
    final = final_performance(within, seeds, budget)
    window = within["task_seconds"] > budget - final["window_seconds"]
    per_seed = [v for v in final["per_seed"].values() if v is not None]
    wall = max(within["wall_seconds"])
    return {
        "mean": final["mean"],
        "ci": final["ci95"],
        "per_seed": per_seed,
        "seeds": len(per_seed),
        "decisions_per_second": float(within["decisions_per_second"][window].mean()),
        "duration": float(within["duration_mean"][window].mean()),
        "wall_minutes_per_task_minute": wall / budget,
    }


def report(args: argparse.Namespace) -> str:
    lines = [
        f"| budget (task min) | F (Hz) | final performance, {args.agent} (mean +- 95%) | per seed "
        "| thesis Table 5.1 (400 min, 30 seeds) | decisions / task s | mean d (s) "
        "| wall s / task s |",
        "|---:|---:|---|---|---|---:|---:|---:|",
    ]
    for minutes in args.minutes:
        for hz in args.hz:
            s = summarize(run_folder(args.agent, hz), minutes)
            thesis = THESIS_TABLE_5_1.get(int(hz))
            reference = f"{thesis[0]:.2f} +- {thesis[1]:.2f}" if thesis else ""
            if s is None or "mean" not in s:
                got = "not run" if s is None else f"reached {s['reached_minutes']:.0f} min"
                lines.append(f"| {minutes:g} | {hz:g} | ({got}) | | {reference} | | | |")
                continue
            per_seed = ", ".join(f"{v:.2f}" for v in s["per_seed"])
            lines.append(
                f"| {minutes:g} | {hz:g} | {s['mean']:.2f} +- {s['ci']:.2f} ({s['seeds']} seeds) "
                f"| {per_seed} | {reference} | {s['decisions_per_second']:.2f} "
                f"| {s['duration']:.2f} | {s['wall_minutes_per_task_minute']:.2f} |"
            )
    return "\n".join(lines)


def plot(args: argparse.Namespace) -> pathlib.Path | None:
    """Learning curves per frequency: mean over seeds of the discounted return in 1-minute bins,
    with a 95% band over seeds (Student's t), and the mean chosen duration."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax_d) = plt.subplots(1, 2, figsize=(11, 4))
    drawn = False
    for hz in args.hz:
        path = run_folder(args.agent, hz) / "metrics.csv"
        if not path.exists():
            continue
        m = read_csv(path)
        minutes = np.floor(m["task_seconds"] / 60.0)
        for axis, column in ((ax, "discounted_return"), (ax_d, "duration_mean")):
            seeds = np.unique(m["seed"])
            bins = np.unique(minutes)
            per_seed = np.full((seeds.size, bins.size), np.nan)
            for i, s in enumerate(seeds):
                for j, b in enumerate(bins):
                    pick = (m["seed"] == s) & (minutes == b)
                    if pick.any():
                        per_seed[i, j] = m[column][pick].mean()
            mean = np.nanmean(per_seed, axis=0)
            count = np.sum(np.isfinite(per_seed), 0)
            std = np.nanstd(per_seed, axis=0, ddof=1) if seeds.size > 1 else 0.0 * mean
            half = np.nan_to_num(half_width(std, count))
            axis.plot(bins + 1, mean, label=f"{hz:g} Hz")
            axis.fill_between(bins + 1, mean - half, mean + half, alpha=0.2)
        drawn = True
    if not drawn:
        return None
    ax.set_xlabel("task time (minutes)")
    ax.set_ylabel("discounted return (eq. 5.1)")
    ax.set_title(f"{args.agent} on point_mass, mean of seeds, 95% band")
    ax_d.set_xlabel("task time (minutes)")
    ax_d.set_ylabel("mean chosen duration (s)")
    for axis in (ax, ax_d):
        axis.grid(alpha=0.3)
        axis.legend()
    return save_figure(fig, f"{args.agent}_point_mass_frequencies.png")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run")
    p.add_argument("--agent", default="ctco")
    p.add_argument("--hz", type=float, nargs="+", default=[50, 100, 250, 500])
    p.add_argument("--minutes", type=float, default=60.0)
    p.add_argument("--seeds", default="0-4")
    p.add_argument("--workers", type=int, default=2)
    p = sub.add_parser("report")
    p.add_argument("--agent", default="ctco")
    p.add_argument("--hz", type=float, nargs="+", default=[50, 100, 250, 500])
    p.add_argument("--minutes", type=float, nargs="+", default=[60.0])
    p.add_argument("--write", action="store_true")
    args = parser.parse_args()
    if args.command == "run":
        launch(args)
        return
    table = report(args)
    print(table)
    if args.write:
        image = plot(args)
        if image is not None:
            table += f"\n\n![learning curves](images/{image.name})"
        print(f"\nwrote {replace_block('results.md', f'point-mass-{args.agent}', table)}")


if __name__ == "__main__":
    main()
