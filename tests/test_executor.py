"""The executor integrates an option's reward (eq. 4.3) and stops at the episode's end."""

import numpy as np
import pytest

import ctco
from ctco.agents import RandomOptions
from ctco.core.decision import Decision
from ctco.core.options import option_actions
from ctco.core.statistics import mean_and_interval
from ctco.core.timing import discounted_return, gamma_step, option_steps
from ctco.envs.executor import execute
from ctco.training.evaluate import run_episode


class Recording:
    """Wraps a policy and keeps every decision it made."""

    def __init__(self, policy):
        self.policy = policy
        self.decisions = []

    def reset(self):
        self.policy.reset()

    def decide(self, obs):
        decision = self.policy.decide(obs)
        self.decisions.append(decision)
        return decision


def step_by_step_rewards(name, hz, seed, actions):
    env = ctco.make(name, hz=hz, seed=seed)
    env.reset(seed=seed)
    return np.array([env.step(a)[1] for a in actions])


@pytest.mark.parametrize("hz", [50, 500])
def test_option_reward_is_the_discounted_sum_of_its_step_rewards(hz):
    env = ctco.make("ball_in_cup", hz=hz, seed=4)
    env.reset(seed=4)
    omega = np.array([[0.9, -0.8, 0.7], [-0.5, 0.6, -0.9]])
    actions = option_actions(omega, 0.73, env.dt)
    gamma = gamma_step(env.dt)
    segment = execute(env, Decision(actions, 0.73, omega.ravel()), gamma)
    rewards = step_by_step_rewards("ball_in_cup", hz, 4, actions)
    assert segment.steps == len(actions) == int(np.ceil(0.73 * hz))
    expected = sum(gamma**j * r for j, r in enumerate(rewards))
    assert segment.reward == pytest.approx(expected, rel=1e-12, abs=1e-15)
    assert segment.reward_sum == pytest.approx(rewards.sum(), rel=1e-12, abs=1e-15)
    assert not segment.episode_over


def test_option_is_cut_at_the_end_of_the_episode():
    env = ctco.make("point_mass", hz=100, seed=0)
    env.reset(seed=0)
    for _ in range(env.episode_steps - 30):
        env.step(np.zeros(2))
    long_option = Decision(np.zeros((80, 2)), 0.8, np.zeros(2))
    segment = execute(env, long_option, gamma_step(env.dt))
    assert segment.steps == 30 < long_option.steps
    assert segment.truncated and not segment.terminated


@pytest.mark.parametrize(("name", "hz"), [("cheetah", 50), ("point_mass_obstacle", 500)])
def test_episode_return_equals_eq_5_1_on_the_step_rewards(name, hz):
    env = ctco.make(name, hz=hz, seed=3)
    policy = Recording(RandomOptions(env.action_space, env.dt, seed=3))
    result = run_episode(env, policy, seed=3)
    actions = np.concatenate([d.actions for d in policy.decisions])[: env.episode_steps]
    rewards = step_by_step_rewards(name, hz, 3, actions)
    assert result.discounted_return == pytest.approx(discounted_return(rewards, env.dt), rel=1e-10)
    assert result.integral_return == pytest.approx(rewards.sum(), rel=1e-10)
    assert result.seconds == pytest.approx(env.episode_seconds)
    assert result.durations.sum() == pytest.approx(env.episode_seconds)
    # uniform durations in (0, 1] s: about 2 decisions per second
    assert 1.5 < result.decisions_per_second < 3.0


def test_random_options_decide_the_same_in_task_time_at_every_rate():
    slow = RandomOptions(ctco.make("point_mass", hz=50).action_space, 0.02, seed=9)
    fast = RandomOptions(ctco.make("point_mass", hz=500).action_space, 0.002, seed=9)
    for _ in range(5):
        a, b = slow.decide(None), fast.decide(None)
        assert a.duration == b.duration
        np.testing.assert_array_equal(a.params, b.params)
        assert a.steps == option_steps(a.duration, 0.02)
        assert b.steps == option_steps(a.duration, 0.002)


def test_mean_and_interval():
    mean, half = mean_and_interval([1.0, 2.0, 3.0, 4.0])
    assert mean == 2.5
    assert half == pytest.approx(3.182446 * np.std([1, 2, 3, 4], ddof=1) / 2)  # t(0.975, 3)
