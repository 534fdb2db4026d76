"""The reduced Figure 5.6 (visual reacher from images) as a table, from its sweep folder.

    python benchmarks/fig5_6_reduced.py            # print
    python benchmarks/fig5_6_reduced.py --write    # docs/results.md + docs/images

Reads ``runs/sweeps/fig5_6_reduced`` (see docs/results.md for the sweep commands). Per run
(one seed each): the final performance (eq. 5.1, training episodes in the last 10% of the
run's budget), the same over minutes 4.5-5 so that runs of different budgets meet, the seconds
with reward per 8-second training episode over the last 10%, how many training episodes of
the first 5 minutes had any reward, and the deterministic policy's seconds with reward at the end.
"""

from __future__ import annotations

import argparse
import datetime
import json
import pathlib
import shutil

import numpy as np
from _docs import DOCS, publish

from ctco.training.run_log import read_csv

ROOT = pathlib.Path(__file__).resolve().parents[1]


def window_mean(m: dict[str, np.ndarray], column: str, budget: float) -> float:
    late = (m["task_seconds"] > 0.9 * budget) & (m["task_seconds"] <= budget)
    return float(m[column][late].mean()) if late.any() else float("nan")


def rows(sweep: pathlib.Path) -> list[str]:
    lines = [
        f"Measured {datetime.date.today().isoformat()}, one seed per run. "
        "`python benchmarks/fig5_6_reduced.py`.",
        "",
        "| agent | F (Hz) | task-min | final performance | same at minute 5 "
        "| s with reward per 8-s episode, last 10% | episodes with reward, first 5 min | "
        "deterministic policy at the end: s with reward | decisions / task s | wall s / task s |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    specs = json.loads((sweep / "sweep.json").read_text())
    for name, spec in sorted(specs.items(), key=lambda kv: (kv[1]["hz"], kv[1]["agent"])):
        folder = sweep / name
        if not (folder / "summary.json").exists():
            continue
        summary = json.loads((folder / "summary.json").read_text())
        m = read_csv(folder / "metrics.csv")
        e = read_csv(folder / "eval.csv")
        budget = 60.0 * spec["minutes"]
        first = m["task_seconds"] <= 300.0
        last_eval = e["integral_return_mean"][e["task_seconds"] == e["task_seconds"].max()]
        lines.append(
            f"| {spec['agent']} | {spec['hz']:g} | {spec['minutes']:g} "
            f"| {window_mean(m, 'discounted_return', budget):.2f} "
            f"| {window_mean(m, 'discounted_return', 300.0):.2f} "
            f"| {window_mean(m, 'integral_return', budget):.2f} "
            f"| {int((m['integral_return'][first] > 0).sum())} of {int(first.sum())} "
            f"| {float(last_eval.mean()):.2f} "
            f"| {summary['decisions_per_second']:.2f} "
            f"| {summary['wall_seconds'] / budget:.2f} |"
        )
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweep", type=pathlib.Path, default=ROOT / "runs/sweeps/fig5_6_reduced")
    parser.add_argument("--write", action="store_true")
    args = parser.parse_args()
    lines = rows(args.sweep)
    if args.write:
        figure = args.sweep / "learning_curves.png"  # `ctco report` draws it
        if figure.exists():
            shutil.copy(figure, DOCS / "images" / "fig5_6_reduced.png")
    publish(lines, "results.md", "fig5-6-reduced", args.write)


if __name__ == "__main__":
    main()
