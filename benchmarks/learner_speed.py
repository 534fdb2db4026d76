"""Gradient updates per second of the CTCO learner, and how close that is to the machine's limit.

    python benchmarks/learner_speed.py                 # S = 1, 8, 30 seeds per population
    python benchmarks/learner_speed.py --write         # also writes docs/benchmarks.md
    python benchmarks/learner_speed.py --seeds 1 8     # other population sizes

For each population size S it builds the default CTCO (256x256 twin critics and actor, batch
256) on point_mass, fills the replay with random decisions, and times the learner's 16-update
calls (the chunk the loop uses most). The floating-point work of one update comes from XLA's
own cost analysis of the compiled update; the machine's rate is a float32 matrix multiply of
the same width measured in the same process, so the ratio is "fraction of what this CPU does
on dense matmuls of this size" (not of its theoretical peak).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform

import jax
from _docs import replace_block

from ctco.experiments.speed import (
    ctco_updates_per_second,
    filled_agent,
    flops_per_update,
    matmul_rate,
)


def measure(populations: list[int]) -> tuple[list[dict[str, float]], float]:
    rate = matmul_rate()
    print(f"float32 matmul (256x256 layers, batch 256): {rate / 1e9:.1f} GFLOP/s")
    rows = []
    for seeds in populations:
        agent = filled_agent("ctco", "point_mass", 50, seeds)
        flops = flops_per_update(agent)
        ups = ctco_updates_per_second(agent, 96)
        rows.append(
            {"seeds": seeds, "updates": ups, "flops": flops, "fraction": ups * flops / rate}
        )
        print(
            f"S={seeds:>3}: {ups:8.1f} seed-updates/s ({ups / seeds:7.1f} per seed), "
            f"{flops / 1e6:.0f} MFLOP per update, {ups * flops / 1e9:.1f} GFLOP/s "
            f"= {100 * ups * flops / rate:.0f}% of the matmul rate",
            flush=True,
        )
    return rows, rate


def markdown(rows: list[dict[str, float]], rate: float) -> str:
    threads = os.environ.get("XLA_FLAGS", "") or "XLA defaults (all cores)"
    lines = [
        f"Measured {datetime.date.today().isoformat()} on {platform.node() or 'this machine'} "
        f"({os.cpu_count()} cores, {platform.machine()}), jax {jax.__version__}, {threads}. "
        "`python benchmarks/learner_speed.py`.",
        "",
        f"float32 matmul rate of the networks' layer shape (256x256, batch 256): "
        f"**{rate / 1e9:.1f} GFLOP/s**.",
        "",
        "| seeds S | updates/s (all seeds) | per seed | MFLOP per update | GFLOP/s "
        "| of matmul rate |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['seeds']} | {r['updates']:,.1f} | {r['updates'] / r['seeds']:,.1f} | "
            f"{r['flops'] / 1e6:,.0f} | {r['updates'] * r['flops'] / 1e9:.1f} | "
            f"{100 * r['fraction']:.0f}% |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 8, 30])
    parser.add_argument("--write", action="store_true", help="update docs/benchmarks.md")
    args = parser.parse_args()
    rows, rate = measure(args.seeds)
    table = markdown(rows, rate)
    print()
    print(table)
    if args.write:
        print(f"\nwrote {replace_block('benchmarks.md', 'learner-speed', table)}")


if __name__ == "__main__":
    main()
