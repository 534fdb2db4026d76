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
import time

import jax
import jax.numpy as jnp
import numpy as np
from _docs import replace_block

from ctco.agents import CTCO
from ctco.executor import execute
from ctco.timing import gamma_step


def matmul_rate(n: int = 256, batch: int = 256, repeats: int = 200) -> float:
    """float32 FLOP/s of (batch x n) @ (n x n) products, the shape of the networks' layers."""
    a = jnp.ones((batch, n), jnp.float32)
    w = jnp.ones((n, n), jnp.float32)

    @jax.jit
    def chain(a: jax.Array) -> jax.Array:
        for _ in range(16):
            a = jnp.tanh(a @ w) * 0.5
        return a

    chain(a).block_until_ready()
    best = np.inf
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(repeats // 16):
            a = chain(a)
        a.block_until_ready()
        best = min(best, time.perf_counter() - start)
    return 2.0 * batch * n * n * (repeats // 16) * 16 / best


def filled_agent(seeds: int) -> CTCO:
    agent = CTCO("point_mass", hz=50, seeds=list(range(seeds)))
    gamma = gamma_step(agent.dt)
    for s, env in enumerate(agent.envs):
        obs = env.reset()[0]
        rng = np.random.default_rng(s)
        for _ in range(600):
            decision = agent.random_decision(rng)
            segment = execute(env, decision, gamma)
            agent.observe(s, obs, decision, segment)
            obs = segment.observation if not segment.episode_over else env.reset()[0]
    return agent


def flops_per_update(agent: CTCO) -> float:
    state = jax.tree.map(lambda x: x[0], agent.state)
    batch = {k: jnp.asarray(v[0, : agent.config.batch_size]) for k, v in agent.replay.data.items()}
    compiled = jax.jit(agent.update_step).lower(state, batch).compile()
    analysis = compiled.cost_analysis()
    if isinstance(analysis, list):
        analysis = analysis[0]
    return float(analysis["flops"])


def updates_per_second(agent: CTCO, chunk: int = 16, calls: int = 6) -> float:
    owed = np.full(agent.population, chunk)
    agent.update(owed)  # compile
    jax.block_until_ready(agent.state)
    start = time.perf_counter()
    for _ in range(calls):
        agent.update(owed)
    jax.block_until_ready(agent.state)
    return agent.population * chunk * calls / (time.perf_counter() - start)


def measure(populations: list[int]) -> tuple[list[dict[str, float]], float]:
    rate = matmul_rate()
    print(f"float32 matmul (256x256 layers, batch 256): {rate / 1e9:.1f} GFLOP/s")
    rows = []
    for seeds in populations:
        agent = filled_agent(seeds)
        flops = flops_per_update(agent)
        ups = updates_per_second(agent)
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
