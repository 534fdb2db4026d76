"""How CTCO's default update_rate (gradient updates per task second) was chosen, by measurement.

    python benchmarks/update_rate.py                    # rates 12.5, 25, 50, 100; 3 seeds
    python benchmarks/update_rate.py --write            # docs/results.md

The thesis fixes a number of updates per unit of task time but does not publish it. For each
rate this trains the default CTCO (256x256 networks, N_RBF 3) on point_mass_dense at 50 Hz for
a fixed task budget, then evaluates the deterministic policy on 10 fixed start states, and
times it (one process per core, single-threaded XLA). point_mass_dense is used because
point_mass itself needs about 30 task-minutes before any reward is seen.
"""

from __future__ import annotations

import argparse
import datetime
import multiprocessing
import os
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from _docs import replace_block


def one_run(rate: float, seed: int, minutes: float) -> tuple[float, int, float, float]:
    os.environ["XLA_FLAGS"] = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
    import ctco
    from ctco.training.evaluate import run_episode

    start = time.perf_counter()
    agent = ctco.CTCO("point_mass_dense", hz=50, seed=seed, update_rate=rate)
    agent.learn(minutes * 60.0, eval_every=None, progress=False)
    wall = time.perf_counter() - start
    env = ctco.make("point_mass_dense", hz=50, seed=0)
    policy = agent.deterministic_policy(0)
    returns = [run_episode(env, policy, seed=700 + j).discounted_return for j in range(10)]
    return rate, seed, float(np.mean(returns)), wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rates", type=float, nargs="+", default=[12.5, 25.0, 50.0, 100.0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--minutes", type=float, default=6.0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--write", action="store_true")
    args = parser.parse_args()
    jobs = [(r, s) for r in sorted(args.rates, reverse=True) for s in range(args.seeds)]
    results: dict[float, list[tuple[float, float]]] = {r: [] for r in args.rates}
    with ProcessPoolExecutor(args.workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = [pool.submit(one_run, r, s, args.minutes) for r, s in jobs]
        for f in futures:
            rate, seed, score, wall = f.result()
            results[rate].append((score, wall))
            print(
                f"update_rate {rate:g}: seed {seed} J = {score:.3f}, wall {wall:.0f} s", flush=True
            )
    lines = [
        f"Measured {datetime.date.today().isoformat()} on {platform.node()} ({os.cpu_count()} "
        f"cores), {args.minutes:g} task-minutes of default CTCO on point_mass_dense at 50 Hz, "
        f"{args.seeds} seeds, deterministic policy on 10 fixed starts (random options score "
        "about 0.4, a tuned PD controller about 1.7). `python benchmarks/update_rate.py`.",
        "",
        "| update_rate (per task second) | J, mean over seeds | per seed "
        "| wall s per run (1 core) |",
        "|---:|---:|---|---:|",
    ]
    for rate in sorted(results):
        scores = [s for s, _ in results[rate]]
        walls = [w for _, w in results[rate]]
        per_seed = ", ".join(f"{s:.2f}" for s in scores)
        lines.append(f"| {rate:g} | {np.mean(scores):.2f} | {per_seed} | {np.mean(walls):.0f} |")
    table = "\n".join(lines)
    print(table)
    if args.write:
        print(f"wrote {replace_block('results.md', 'update-rate', table)}", file=sys.stderr)


if __name__ == "__main__":
    main()
