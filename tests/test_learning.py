"""Every agent learns: a test-sized check on point_mass_dense (CTCO at 50 and 500 Hz).

Why this task: point_mass's own reward is non-zero only within about 3 cm of the target, and a
plain CTCO there scores 0 for about 30 task-minutes before it climbs (docs/design.md, Calibration),
far beyond test time. point_mass_dense keeps the same physics with a reward that falls linearly
from 1 at the target to 0 at 30 cm, so the learning signal is there from the start.

Why these settings: with N_RBF = 1, learning rates of 1e-3 and 64x64 networks CTCO reaches
1.37-1.52 (three seeds, 4 task-minutes, at 50 and at 500 Hz) against 0.38-0.41 for random
options and about 1.6 for a hand-tuned PD controller on the same start states; with N_RBF = 3
or learning rates of 3e-4 it gets there too, but needs about twice the task time.

The baselines need more task time on the same task (measured, one seed, 50 Hz): SAC 1.48-1.63
after 10 task-minutes (0.65 after 4), FiGAR-SAC 1.31 after 5, DAC-PPO 1.43 after 20 (0.80
after 10; on-policy, it needs more samples but each costs little).
"""

import numpy as np
import pytest

import ctco
from ctco.agents import CTCO, DAC, SAC, FiGAR, RandomOptions
from ctco.core.timing import discounted_return
from ctco.training.evaluate import run_episode

STARTS = [500 + j for j in range(5)]


def pd_controller_return(env, seed):
    obs, _ = env.reset(seed=seed)
    rewards = []
    for _ in range(env.episode_steps):
        obs, r, *_ = env.step(np.clip(-20 * obs[:2] - 3 * obs[2:], -1, 1))
        rewards.append(r)
    return discounted_return(rewards, env.dt)


FAST = {"actor_lr": 1e-3, "critic_lr": 1e-3, "hidden": (64, 64), "batch_size": 64}
CASES = {
    # id: (agent, hz, task minutes, settings)
    "ctco-50Hz": (CTCO, 50, 4, {**FAST, "n_rbf": 1}),
    "ctco-500Hz": (CTCO, 500, 4, {**FAST, "n_rbf": 1}),
    "sac-50Hz": (SAC, 50, 10, FAST),
    "figar-50Hz": (FiGAR, 50, 6, FAST),
    "dac-50Hz": (DAC, 50, 20, {}),
}


SLOW = {"sac-50Hz", "figar-50Hz", "dac-50Hz"}
"""Minutes each on two cores: deselected by default, run with ``pytest -m slow`` (their
results: docs/benchmarks.md)."""


@pytest.mark.parametrize(
    "case", [pytest.param(c, marks=pytest.mark.slow) if c in SLOW else c for c in CASES]
)
def test_every_agent_learns_the_sanity_task(case):
    cls, hz, minutes, settings = CASES[case]
    agent = cls("point_mass_dense", hz=hz, seed=0, **settings)
    result = agent.learn(minutes * 60.0, eval_every=None, progress=False)
    env = ctco.make("point_mass_dense", hz=hz, seed=0)
    learned = np.mean(
        [run_episode(env, agent.deterministic_policy(0), seed=s).discounted_return for s in STARTS]
    )
    policy = RandomOptions(env.action_space, env.dt, seed=1)
    random = np.mean([run_episode(env, policy, seed=s).discounted_return for s in STARTS])
    controller = np.mean([pd_controller_return(env, s) for s in STARTS])
    final = result.summary["final_performance"]["mean"]
    print(f"{case}: learned {learned:.2f}, random {random:.2f}, PD {controller:.2f}")
    print(f"{case}: final performance {final:.2f}")
    assert learned > 2.5 * random, (learned, random)
    assert learned > 0.65 * controller, (learned, controller)
    assert final > 2 * random
