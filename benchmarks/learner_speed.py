"""Gradient updates per second of the CTCO learner, and how close that is to the machine's limit.

    python benchmarks/learner_speed.py                 # S = 1, 8, 30 seeds per population
    python benchmarks/learner_speed.py --write         # also writes docs/benchmarks.md
    python benchmarks/learner_speed.py --seeds 1 8     # other population sizes
    python benchmarks/learner_speed.py --one-seed --write   # one seed: alone against vmap

For each population size S it builds the default CTCO (256x256 twin critics and actor, batch
256) on point_mass, fills the replay with random decisions, and times the learner's 16-update
calls (a common debt after a decision). The floating-point work of one update comes from XLA's
own cost analysis of the compiled update; the machine's rate is a float32 matrix multiply of
the same width measured in the same process, so the ratio is "fraction of what this CPU does
on dense matmuls of this size" (not of its theoretical peak).

With ``--one-seed``, the learner of one seed (which runs its own update, without ``vmap``)
is timed against the same update vmapped over a seed axis of 1, alternated in one process.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import time
from typing import Any

import jax
import numpy as np
from _docs import measured_on, publish, replace_block

from ctco.core.jax_cache import SINGLE_THREADED_XLA
from ctco.experiments.speed import (
    BATCH,
    WALL_TASK,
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


def one_seed_against_vmap(agent_name: str, per_call: int, repetitions: int) -> dict[str, Any]:
    """Milliseconds of CPU time per update of the learner of one seed (its own update, without
    ``vmap``) and of the same update vmapped over a seed axis of 1 (what one seed ran before
    2026-12-20), alternated in one process on the same replay, 32 updates per measurement."""
    agent = filled_agent(agent_name, WALL_TASK, 50, 1)
    vmapped = jax.jit(
        lambda state, batches: jax.lax.scan(jax.vmap(agent._update_from_replay), state, batches),
        donate_argnums=0,
    )

    def ours(batches: dict[str, np.ndarray]) -> None:
        agent.state, _ = agent.learner.update(agent.state, batches, np.array([0]), 1)

    def theirs(batches: dict[str, np.ndarray]) -> None:
        agent.state, metrics = vmapped(agent.state, batches)
        jax.block_until_ready(metrics)

    def ms_per_update(run: Any) -> float:
        calls = max(1, 32 // per_call)
        start = time.process_time()
        for _ in range(calls):
            run(agent.replay.sample(np.array([0]), agent.seeds, agent.updates, per_call, BATCH))
        return (time.process_time() - start) / (calls * per_call) * 1e3

    times: dict[str, list[float]] = {"alone": [], "vmapped": []}
    ms_per_update(ours), ms_per_update(theirs)  # compiles
    for i in range(repetitions):
        pair = [("alone", ours), ("vmapped", theirs)]
        for name, run in pair if i % 2 == 0 else pair[::-1]:
            times[name].append(ms_per_update(run))
    ratios = [a / v for a, v in zip(times["alone"], times["vmapped"], strict=True)]
    return {"agent": agent_name, "per_call": per_call, "ratios": ratios, **times}


def one_seed_table(repetitions: int, note: str) -> list[str]:
    os.environ.setdefault("XLA_FLAGS", SINGLE_THREADED_XLA)  # read at JAX's first computation
    rows = []
    for agent in ("ctco", "sac"):
        for per_call in (64, 1):
            r = one_seed_against_vmap(agent, per_call, repetitions)
            low, _, high = statistics.quantiles(r["ratios"], n=4)
            rows.append(
                f"| {agent} | {per_call} | {statistics.median(r['alone']):.2f} | "
                f"{statistics.median(r['vmapped']):.2f} | {statistics.median(r['ratios']):.3f} "
                f"| {low:.3f}-{high:.3f} |"
            )
            print(rows[-1], flush=True)
    return [
        measured_on(
            f"{os.cpu_count()} cores{', ' + note if note else ''}, jax {jax.__version__}, "
            f"single-threaded XLA; CPU ms per update of one seed, cheetah's shapes, "
            f"{repetitions} alternations of 32 updates (in calls of 64: one call). "
            "`python benchmarks/learner_speed.py --one-seed`"
        ),
        "",
        "| agent | updates per call | alone (ms) | vmapped over 1 seed (ms) | "
        "alone / vmapped (median) | quartiles |",
        "|---|---:|---:|---:|---:|---:|",
        *rows,
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 8, 30])
    parser.add_argument("--write", action="store_true", help="update docs/benchmarks.md")
    parser.add_argument("--one-seed", action="store_true", help="one seed against vmap")
    parser.add_argument("--repetitions", type=int, default=30)
    parser.add_argument("--note", default="", help="the machine's conditions, for the table")
    args = parser.parse_args()
    if args.one_seed:
        lines = one_seed_table(args.repetitions, args.note)
        publish(lines, "benchmarks.md", "learner-one-seed", args.write)
        return
    rows, rate = measure(args.seeds)
    table = markdown(rows, rate)
    print()
    print(table)
    if args.write:
        print(f"\nwrote {replace_block('benchmarks.md', 'learner-speed', table)}")


if __name__ == "__main__":
    main()
