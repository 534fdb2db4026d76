"""Wall time of a CTCO training at 50 Hz and at 500 Hz: with a fixed update rate per task second
the work per task second does not grow with the frequency, so the two should be close.

    python benchmarks/wall_time.py                 # 20 task-minutes on point_mass, seed 0
    python benchmarks/wall_time.py --write         # docs/benchmarks.md
    python benchmarks/wall_time.py --runs runs/ctco_pm_50 runs/ctco_pm_500 --write

``--runs`` reads the wall time at ``--minutes`` from the metrics of two runs that were trained
side by side (one core each), e.g. the 5-seed populations of point_mass_frequencies.py, instead
of training two new ones.

Both runs start together, one per core, with single-threaded XLA (so they do not compete for
threads), and the ratio is taken within this one run of the script.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import pathlib
import platform
import subprocess
import sys
import tempfile

import numpy as np
from _docs import replace_block


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="point_mass")
    parser.add_argument("--agent", default="ctco")
    parser.add_argument("--minutes", type=float, default=20.0)
    parser.add_argument("--hz", type=float, nargs=2, default=[50.0, 500.0])
    parser.add_argument("--runs", type=pathlib.Path, nargs=2, help="read two finished runs")
    parser.add_argument("--write", action="store_true")
    args = parser.parse_args()
    rows = from_runs(args) if args.runs else train_two(args)
    base = rows[0][1]
    how = (
        f"read from the runs {args.runs[0].name} and {args.runs[1].name} "
        f"({len(rows[0][3])} seeds each, one population per core, trained side by side)"
        if args.runs
        else "seed 0, no evaluation or checkpoints, both runs at once, one core each"
    )
    lines = [
        f"Measured {datetime.date.today().isoformat()} on {platform.node()} ({os.cpu_count()} "
        f"cores): {args.minutes:g} task-minutes of default {args.agent} on {args.task}, {how}. "
        f"`python benchmarks/wall_time.py{' --runs ...' if args.runs else ''}`.",
        "",
        "| Hz | wall seconds | ratio to the first | decisions per task second |",
        "|---:|---:|---:|---:|",
    ]
    for hz, wall, rate, _ in rows:
        lines.append(f"| {hz:g} | {wall:.0f} | {wall / base:.2f} | {rate:.1f} |")
    table = "\n".join(lines)
    print(table)
    if args.write:
        print(f"wrote {replace_block('benchmarks.md', f'wall-time-{args.agent}', table)}")


Row = tuple[float, float, float, list[int]]


def from_runs(args: argparse.Namespace) -> list[Row]:
    """Wall seconds when every seed has passed ``--minutes`` of task time, from metrics.csv."""
    from ctco.training.run_log import read_csv

    rows = []
    for folder in args.runs:
        config = json.loads((folder / "config.json").read_text())
        m = read_csv(folder / "metrics.csv")
        budget = 60.0 * args.minutes
        seeds = [int(s) for s in np.unique(m["seed"])]
        walls, rates = [], []
        for s in seeds:
            mine = (m["seed"] == s) & (m["task_seconds"] >= budget)
            if not mine.any():
                raise SystemExit(f"{folder}: seed {s} has not reached {args.minutes:g} task-min")
            first = np.flatnonzero(mine)[0]
            walls.append(m["wall_seconds"][first] * budget / m["task_seconds"][first])
            early = (m["seed"] == s) & (m["task_seconds"] <= budget)
            rates.append(m["decisions"][early].sum() / m["task_seconds"][first])
        rows.append((config["env"]["hz"], max(walls), float(np.mean(rates)), seeds))
    return rows


def train_two(args: argparse.Namespace) -> list[Row]:
    env = {
        **os.environ,
        "XLA_FLAGS": "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1",
    }
    root = pathlib.Path(tempfile.mkdtemp(prefix="ctco_wall_"))
    processes = []
    for core, hz in enumerate(args.hz):
        out = root / f"{hz:g}"
        command = [
            "taskset",
            "-c",
            str(core % (os.cpu_count() or 1)),
            sys.executable,
            "-m",
            "ctco.cli",
            "train",
            "--agent",
            args.agent,
            "--task",
            args.task,
            "--hz",
            f"{hz:g}",
            "--minutes",
            f"{args.minutes:g}",
            "--out",
            str(out),
            "--no-progress",
            "--eval-every",
            "0",
            "--checkpoint-every",
            "0",
        ]
        processes.append((hz, out, subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL)))
    rows: list[Row] = []
    for hz, out, process in processes:
        process.wait()
        summary = json.loads((out / "summary.json").read_text())
        rows.append((hz, summary["wall_seconds"], summary.get("decisions_per_second", 0.0), [0]))
        print(f"{hz:g} Hz: {summary['wall_seconds']:.0f} s wall", flush=True)
    return rows


if __name__ == "__main__":
    main()
