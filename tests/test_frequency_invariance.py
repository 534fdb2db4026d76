"""Frequency changes the sampling, not the task.

The same open-loop control signal u(t) (a function of task time, held constant over each base
step) is applied at 50, 100, 250 and 500 Hz. The state trajectories, sampled every 20 ms, and
the integrals of reward must nearly agree.

Tolerances, from measurement (docs/tasks.md): a zero-order hold delays the signal by dt/2 on
average, so the gap to the 500 Hz run is first order in dt and must shrink as the rate rises.
Measured worst-case state gaps to 500 Hz at 50 / 100 / 250 Hz:
point_mass 4.9e-4 / 2.2e-4 / 5e-5 m, point_mass_obstacle 9.7e-4 / 4.3e-4 / 1.1e-4 m,
ball_in_cup 0.035 / 0.015 / 0.011, cheetah 0.082 / 0.045 / 0.023 (mixed m and rad: contacts
amplify small differences). Reward integrals agreed within 1.3% (point_mass), 1.1% (cheetah),
0.9% (ball_in_cup) and 0.1% (point_mass_obstacle). The bounds below leave about 2x margin.
"""

import numpy as np
import pytest

import ctco
from ctco.core.timing import discounted_return

RATES = (50, 100, 250, 500)


def point_mass_signal(t):
    return 0.3 * np.array([np.sin(np.pi * t), np.cos(0.8 * np.pi * t)])


def cheetah_signal(t):
    i = np.arange(6)
    return 0.6 * np.sin(2 * np.pi * (0.5 + 0.2 * i) * t + i)


# a smooth signal (found by search) under which the ball is in the cup for about 3.2 of the
# 20 s at every rate
_F = np.array([[0.222, 1.069, 0.529], [1.949, 1.816, 1.929]])
_P = np.array([[3.792, 3.235, 5.229], [4.097, 1.561, 5.867]])
_A = np.array([[0.376, 0.509, 0.4], [0.273, 0.318, 0.43]])


def ball_in_cup_signal(t):
    return np.clip((_A * np.sin(2 * np.pi * _F * t + _P)).sum(axis=-1), -1, 1)


_W = np.array([(-0.17, 0.0), (-0.1, 0.2), (0.1, 0.2), (0.2, 0.0)])
_L = np.linalg.norm(np.diff(_W, axis=0), axis=1)
_S = np.concatenate([[0.0], np.cumsum(_L)])


def obstacle_signal(t):
    """Desired positions around the wall to the goal at 0.1 m/s."""
    s = min(0.1 * t, _S[-1])
    i = min(int(np.searchsorted(_S, s, side="right")) - 1, len(_L) - 1)
    return _W[i] + (_W[i + 1] - _W[i]) * (s - _S[i]) / _L[i]


def place_at(env, position):
    env.physics.data.qpos[: len(position)] = position
    env.physics.data.qvel[:] = 0.0
    if env.name == "point_mass_obstacle":
        env.physics.data.ctrl[:2] = position


CASES = {
    # name: (signal, start position or None for the seeded start, state tolerance at 50 Hz)
    "point_mass": (point_mass_signal, (0.01, -0.01), 1e-3),
    "cheetah": (cheetah_signal, None, 0.16),
    "ball_in_cup": (ball_in_cup_signal, None, 0.065),
    "point_mass_obstacle": (obstacle_signal, (-0.17, 0.0), 2e-3),
}


def rollout(name, hz):
    signal, start, _ = CASES[name]
    env = ctco.make(name, hz=hz, seed=0)
    env.reset(seed=0)
    if start is not None:
        place_at(env, start)
    every = round(hz / 50)
    states = [env.physics.data.qpos.copy()]
    rewards = []
    for j in range(env.episode_steps):
        _, r, _, _, _ = env.step(signal(j * env.dt))
        rewards.append(r)
        if (j + 1) % every == 0:
            states.append(env.physics.data.qpos.copy())
    return np.array(states), np.array(rewards), env.dt


@pytest.mark.parametrize("name", list(CASES))
def test_same_signal_same_trajectory_and_reward_at_every_rate(name):
    runs = {hz: rollout(name, hz) for hz in RATES}
    reference_states, reference_rewards, reference_dt = runs[500]
    reference_integral = reference_rewards.sum()
    reference_discounted = discounted_return(reference_rewards, reference_dt)
    assert reference_integral > 0.1  # the signal earns reward: the comparison is not vacuous
    gaps = {}
    for hz in RATES[:-1]:
        states, rewards, dt = runs[hz]
        assert states.shape == reference_states.shape
        gaps[hz] = float(np.abs(states - reference_states).max())
        assert rewards.sum() == pytest.approx(reference_integral, rel=0.03)
        assert discounted_return(rewards, dt) == pytest.approx(reference_discounted, rel=0.04)
    assert gaps[50] < CASES[name][2]
    assert gaps[50] > gaps[100] > gaps[250]  # the gap is a sampling effect: it shrinks with dt
