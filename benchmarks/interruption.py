"""What interruption sees and what it buys, for trained CTCO runs on point_mass_moving.

    python benchmarks/interruption.py RUN [RUN ...]            # print
    python benchmarks/interruption.py RUN [RUN ...] --write    # docs/ctco.md
    python benchmarks/interruption.py RUN ... --pool --page results.md \
        --name moving-target-static --write    # a sweep's one-seed parts, a row per configuration

Each RUN is a run folder (its model.npz; every seed of a population is measured). Two tables:

1. **The gain at the checks** (block ``interruption-gain``): the deterministic policy runs its
   options to the end on the moving task (jump_every = 4 s) while, every 20 ms of task time,
   the interruption gain ``min Q(s, mean option) - min Q(s, rest)`` (docs/ctco.md) is computed
   and not acted on. The checks are split by whether the target jumped while the running
   option ran (the world changed under it) or not; per split, the quantiles of the gain less
   beta_h, its median in the first and the last fifth of an option, and the share of checks
   at which ``interrupt_every=0.02`` with each margin would end the option (each seed's beta_h).
2. **Evaluation** (block ``interruption-eval``): the deterministic policy with and without
   interruption (checks every 20 ms, margins 0 and the ones given) on the moving task and on
   its static variant: the discounted return J, the return in the second after a jump,
   decisions and interruptions per task second.
"""

from __future__ import annotations

import argparse
import pathlib
import re

import numpy as np
from _docs import measured_on, publish

from ctco.agents.base import DeterministicPolicy
from ctco.agents.ctco import CTCO
from ctco.core.statistics import mean_and_interval
from ctco.training.evaluate import Pooled, run_episode
from ctco.training.run_dir import RunDir

CHECK_EVERY = 0.02
JUMP_EVERY = 4.0
EVAL_SEED = 50_000


def gains(agent: CTCO, index: int, episodes: int) -> np.ndarray:
    """Rows ``(jumped under the running option, gain - beta_h, elapsed fraction)`` at every
    check (every 20 ms of task time) inside an option."""
    env = agent.envs[index]
    policy = DeterministicPolicy(agent, index)
    every = max(1, round(CHECK_EVERY / env.dt))
    beta_h = agent.beta_h_of(index)
    rows = []
    for episode in range(episodes):
        obs, _ = env.reset(seed=EVAL_SEED + episode)
        over = False
        while not over:
            decision = policy.decide(obs)
            omega = decision.params[:-1].reshape(agent.action_dim, agent.config.n_rbf)
            target = env.task.target.copy()
            for k, action in enumerate(decision.actions):
                obs, _, terminated, truncated, _ = env.step(action)
                over = terminated or truncated
                elapsed = (k + 1) * env.dt
                if over or elapsed >= decision.duration - 1e-9:
                    break
                if (k + 1) % every:
                    continue
                jumped = not np.array_equal(env.task.target, target)
                gain = agent.interruption_gain(index, obs, omega, decision.duration, elapsed)
                rows.append((jumped, gain - beta_h, elapsed / decision.duration))
    return np.array(rows)


def grouped(runs: list[pathlib.Path], pool: bool) -> list[tuple[str, list[pathlib.Path]]]:
    """Each run alone, or with ``pool`` the one-seed parts of a configuration together (their
    folder names without the ``_seedN`` a sweep's parts end with)."""
    if not pool:
        return [(run.name, [run]) for run in runs]
    groups: dict[str, list[pathlib.Path]] = {}
    for run in runs:
        groups.setdefault(re.sub(r"_seeds?[0-9+-]+$", "", run.name), []).append(run)
    return list(groups.items())


def gain_table(
    runs: list[pathlib.Path], episodes: int, margins: list[float], pool: bool
) -> list[str]:
    fire = " | ".join(f"fires, margin {m:g}" for m in [0.0, *margins])
    lines = [
        "| run | seeds | checks | jump under the option | gain - beta_h p10 / p50 / p90 "
        "| p50 in the first / last fifth of an option | " + fire + " |",
        "|---|---:|---:|---|---|---|" + "---:|" * (len(margins) + 1),
    ]
    for name, group in grouped(runs, pool):
        agents = [load(run, JUMP_EVERY, None, 0.0) for run in group]
        rows = np.concatenate(
            [gains(agent, i, episodes) for agent in agents for i in range(agent.population)]
        )
        seeds = sum(agent.population for agent in agents)
        for jumped, label in ((0.0, "no"), (1.0, "yes")):
            part = rows[rows[:, 0] == jumped]
            g, fraction = part[:, 1], part[:, 2]
            p10, p50, p90 = np.quantile(g, [0.1, 0.5, 0.9])
            early, late = np.median(g[fraction < 0.2]), np.median(g[fraction >= 0.8])
            shares = " | ".join(f"{np.mean(g > m):.2f}" for m in [0.0, *margins])
            lines.append(
                f"| {name} | {seeds} | {g.size:,} | {label} | "
                f"{p10:.3f} / {p50:.3f} / {p90:.3f} | {early:.3f} / {late:.3f} | {shares} |"
            )
    return lines


def load(run: pathlib.Path, jump_every: float, every: float | None, margin: float) -> CTCO:
    settings = {"interrupt_every": every, "interrupt_margin": margin if every else 0.0}
    agent = CTCO.load(RunDir(run).model, options={"jump_every": jump_every}, settings=settings)
    assert isinstance(agent, CTCO)
    return agent


def eval_table(
    runs: list[pathlib.Path], episodes: int, margins: list[float], pool: bool
) -> list[str]:
    """J is the mean discounted return over seeds (+- its 95% interval over seeds where a
    row has more than one seed); the rest are pooled over every episode of the row."""
    lines = [
        "| run | seeds | task | interruption | J | return in the second after a jump "
        "| decisions / task s | interruptions / task s |",
        "|---|---:|---|---|---:|---:|---:|---:|",
    ]
    cases: list[tuple[str, float | None, float]] = [("none", None, 0.0)]
    cases += [(f"every 20 ms, margin {m:g}", CHECK_EVERY, m) for m in [0.0, *margins]]
    for name, group in grouped(runs, pool):
        for task, jump_every in (("moving", JUMP_EVERY), ("static", np.inf)):
            for label, every, margin in cases:
                per_seed, results = [], []
                for run in group:
                    agent = load(run, jump_every, every, margin)
                    for i in range(agent.population):
                        policy = DeterministicPolicy(agent, i)
                        seed_results = [
                            run_episode(agent.envs[i], policy, seed=EVAL_SEED + j)
                            for j in range(episodes)
                        ]
                        per_seed.append(np.mean([r.discounted_return for r in seed_results]))
                        results += seed_results
                pooled = Pooled.of(results)
                mean, half = mean_and_interval(per_seed)
                spread = "" if np.isnan(half) else f" +- {half:.3f}"
                lines.append(
                    f"| {name} | {len(per_seed)} | {task} | {label} | {mean:.3f}{spread} "
                    f"| {pooled.measures['return_after_jump']:.3f} "
                    f"| {pooled.decisions_per_second:.2f} "
                    f"| {pooled.interruptions_per_second:.2f} |"
                )
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+", type=pathlib.Path)
    parser.add_argument("--episodes", type=int, default=10, help="per seed (default 10)")
    parser.add_argument("--margins", type=float, nargs="*", default=[0.1, 0.2, 0.3])
    parser.add_argument("--write", action="store_true")
    parser.add_argument(
        "--pool", action="store_true", help="a configuration's one-seed parts as one row"
    )
    parser.add_argument("--page", default="ctco.md", help="the docs page to write (ctco.md)")
    parser.add_argument(
        "--name", default="interruption", help="its blocks: NAME-gain and NAME-eval"
    )
    args = parser.parse_args()
    header = [
        measured_on(f"{args.episodes} episodes per seed at the training rate")
        + " `python benchmarks/interruption.py RUN ...`.",
        "",
    ]
    publish(
        header + gain_table(args.runs, args.episodes, args.margins, args.pool),
        args.page,
        f"{args.name}-gain",
        args.write,
    )
    publish(
        header + eval_table(args.runs, args.episodes, args.margins, args.pool),
        args.page,
        f"{args.name}-eval",
        args.write,
    )


if __name__ == "__main__":
    main()
