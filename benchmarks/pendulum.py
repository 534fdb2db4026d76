"""CTCO on gymnasium's Pendulum-v1 at its own 20 Hz and at 200 Hz through `ctco.TimedEnv`.

    python benchmarks/pendulum.py                # 3 seeds, 10 task-minutes per rate
    python benchmarks/pendulum.py --write        # docs/your_task.md

Trains CTCO (default settings) as a population of seeds at each rate, then evaluates each
seed's deterministic policy and random options (N_RBF 3, d ~ U(0, 1] s) on the same 10 start
states per seed: the discounted return of eq. 5.1 (rewards are Pendulum's cost rates times dt,
so both rates measure the same quantity), mean +- 95% over seeds.
"""

from __future__ import annotations

import argparse
import datetime
import platform
import time

import numpy as np

EPISODE_SECONDS = 10.0
EVAL_SEED = 10_000


def pendulum(dt: float, seed: int):
    import gymnasium

    import ctco

    env = gymnasium.make("Pendulum-v1", max_episode_steps=10**7)
    env.unwrapped.dt = dt
    return ctco.TimedEnv(env, dt=dt, episode_seconds=EPISODE_SECONDS, seed=seed)


def measure(dt: float, seeds: list[int], minutes: float, episodes: int) -> dict[str, float]:
    import ctco
    from ctco.agents import RandomOptions
    from ctco.core.statistics import mean_and_interval
    from ctco.training.evaluate import run_episode

    model = ctco.CTCO(lambda s: pendulum(dt, s), seeds=seeds)
    start = time.perf_counter()
    model.learn(task_seconds=60.0 * minutes, eval_every=None, progress=False)
    wall = time.perf_counter() - start
    learned, random = [], []
    for i, seed in enumerate(seeds):
        env = pendulum(dt, seed)
        policy = model.deterministic_policy(i)
        chance = RandomOptions(env.action_space, dt, n_rbf=3, d_max=1.0, seed=seed)
        learned.append(
            np.mean(
                [
                    run_episode(env, policy, seed=EVAL_SEED + j).discounted_return
                    for j in range(episodes)
                ]
            )
        )
        random.append(
            np.mean(
                [
                    run_episode(env, chance, seed=EVAL_SEED + j).discounted_return
                    for j in range(episodes)
                ]
            )
        )
    (m_l, h_l), (m_r, h_r) = mean_and_interval(learned), mean_and_interval(random)
    return {"learned": m_l, "learned_ci": h_l, "random": m_r, "random_ci": h_r, "wall": wall}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--write", action="store_true")
    args = parser.parse_args()
    seeds = list(range(args.seeds))
    rows = []
    for hz in (20.0, 200.0):
        m = measure(1.0 / hz, seeds, args.minutes, args.episodes)
        rows.append(
            f"| {hz:g} Hz | {m['learned']:.2f} +- {m['learned_ci']:.2f} | "
            f"{m['random']:.2f} +- {m['random_ci']:.2f} | {m['wall'] / args.minutes:.0f} |"
        )
        print(rows[-1], flush=True)
    lines = [
        f"Measured {datetime.date.today().isoformat()} on {platform.node()} ({platform.machine()}"
        f"): CTCO defaults on Pendulum-v1, {args.seeds} seeds, {args.minutes:g} task-minutes per "
        f"rate, {args.episodes} evaluation episodes of {EPISODE_SECONDS:g} s per seed. "
        "`python benchmarks/pendulum.py`.",
        "",
        "| rate | deterministic CTCO (discounted return, mean +- 95% over seeds) "
        "| random options | wall s per task-minute (the population) |",
        "|---|---:|---:|---:|",
        *rows,
    ]
    from _docs import publish

    publish(lines, "your_task.md", "your-task-numbers", args.write)


if __name__ == "__main__":
    main()
