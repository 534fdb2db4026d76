"""`ctco demo`: the product's point in about two minutes on one core.

CTCO trains on `point_mass_dense` (point_mass's physics with a dense reward, ``1 - distance /
0.3 m``) with the same settings and the same budget in task seconds at 50 and at 500 Hz, one
seed each. It prints, per rate: the final performance (the mean discounted return, eq. 5.1, of
the training episodes in the last 10% of the budget), the learned deterministic policy's
return and random options' return on the same fixed starts, and the decisions per task second
and mean duration of the learned policy. With ten times more base steps per second at 500 Hz,
the returns and the decisions per task second come out about the same: that is frequency
invariance. It writes one figure of both learning curves.

The settings are the sanity task's (tests/test_learning.py): N_RBF 1, 64 x 64 networks,
learning rates 1e-3, batch 64; the thesis' defaults learn the same task, more slowly.
"""

from __future__ import annotations

import pathlib
import shutil
from dataclasses import dataclass
from typing import Any

import numpy as np

from ctco.core.markdown import count
from ctco.training.run_dir import RunDir

TASK = "point_mass_dense"
SETTINGS: dict[str, Any] = {
    "n_rbf": 1,
    "hidden": (64, 64),
    "actor_lr": 1e-3,
    "critic_lr": 1e-3,
    "batch_size": 64,
}
STARTS = range(1000, 1010)
"""The fixed start states (reset seeds) of the policy comparisons."""
EVAL_EVERY = 30.0
"""Task seconds between the runs' evaluations (5 episodes of the deterministic policy)."""


@dataclass(frozen=True)
class RateResult:
    hz: float
    run_dir: pathlib.Path
    final_performance: float | None
    learned: float
    random: float
    decisions_per_second: float
    duration_mean: float
    wall_seconds: float


def run_demo(
    out: pathlib.Path,
    rates: tuple[float, ...] = (50.0, 500.0),
    minutes: float = 4.0,
    progress: bool = True,
) -> list[RateResult]:
    """Trains CTCO at each rate into ``out/<hz>hz`` and measures it (see the module)."""
    from ctco.agents import CTCO, RandomOptions
    from ctco.envs import make
    from ctco.training.evaluate import run_episode

    results = []
    for hz in rates:
        run_dir = out / f"{hz:g}hz"
        _clear_previous_demo(run_dir)
        agent = CTCO(TASK, hz=hz, seed=0, **SETTINGS)
        result = agent.learn(
            minutes * 60.0,
            run_dir=run_dir,
            eval_every=EVAL_EVERY,
            eval_episodes=5,
            progress=progress,
        )
        env = make(TASK, hz=hz, seed=0)
        policy = agent.deterministic_policy(0)
        learned = [run_episode(env, policy, seed=s) for s in STARTS]
        guess = RandomOptions(env.action_space, env.dt, seed=1)
        random = [run_episode(env, guess, seed=s).discounted_return for s in STARTS]
        results.append(
            RateResult(
                hz,
                run_dir,
                result.summary["final_performance"]["mean"],
                float(np.mean([r.discounted_return for r in learned])),
                float(np.mean(random)),
                float(np.mean([r.decisions_per_second for r in learned])),
                float(np.mean([r.durations.mean() for r in learned])),
                float(result.summary["wall_seconds"]),
            )
        )
    return results


def _clear_previous_demo(run_dir: pathlib.Path) -> None:
    """A demo run folder from before is replaced; any other folder there is not touched."""
    if not run_dir.exists():
        return
    if not RunDir(run_dir).config.exists() and any(run_dir.iterdir()):
        raise ValueError(f"{run_dir} holds files that are not a ctco run; choose another --out")
    shutil.rmtree(run_dir)


def table(results: list[RateResult], minutes: float) -> str:
    """The side-by-side table `ctco demo` prints."""
    lines = [
        f"CTCO on {TASK}, the same settings and {count(minutes, 'task-minute')} at each rate "
        "(seed 0)",
        "",
        "| rate | final performance | learned policy | random options "
        "| decisions per task second | mean duration | wall |",
        "|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in results:
        final = "n/a" if r.final_performance is None else f"{r.final_performance:.2f}"
        lines.append(
            f"| {r.hz:g} Hz | {final} | {r.learned:.2f} | {r.random:.2f} "
            f"| {r.decisions_per_second:.2f} | {r.duration_mean:.2f} s | {r.wall_seconds:.0f} s |"
        )
    steps = ", ".join(f"{r.hz * 60 * minutes:,.0f}" for r in results)
    lines += [
        "",
        "Returns are the discounted return of eq. 5.1 (rewards are rates times dt, so they mean "
        f"the same at every rate); the policies are measured on {len(STARTS)} fixed starts. The "
        f"runs took {steps} base steps: the returns and the decisions per task second do not "
        "follow them.",
    ]
    return "\n".join(lines)


def plot(results: list[RateResult], out: pathlib.Path) -> pathlib.Path:
    """Both rates' learning curves (training episodes' return and executed duration)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ctco.training.run_log import read_csv, save_learning_figure

    fig, (ax, ax_d) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, height_ratios=(3, 1.4))
    for r in results:
        episodes = read_csv(RunDir(r.run_dir).metrics)
        minutes = episodes["task_seconds"] / 60.0
        line = ax.plot(minutes, episodes["discounted_return"], lw=0.8, alpha=0.35)[0]
        evaluations = read_csv(RunDir(r.run_dir).evaluations)
        ax.plot(
            evaluations["task_seconds"] / 60.0,
            evaluations["discounted_return_mean"],
            "o-",
            lw=2,
            ms=4,
            color=line.get_color(),
            label=f"{r.hz:g} Hz: deterministic policy (thin: training episodes)",
        )
        ax_d.plot(minutes, episodes["duration_mean"], lw=1, color=line.get_color())
    ax.axhline(np.mean([r.random for r in results]), color="grey", ls=":", label="random options")
    title = f"CTCO on {TASK}: the same learning at every interaction frequency"
    return save_learning_figure(fig, title, "lower right", out / "demo.png", dpi=120)
