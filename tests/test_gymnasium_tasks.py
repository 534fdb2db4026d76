"""Gymnasium's MuJoCo tasks at any frequency (`ctco.make("HalfCheetah-v5", hz=500)`)."""

import gymnasium
import numpy as np
import pytest

import ctco
from ctco.envs.gymnasium_tasks import GYMNASIUM_TASKS


@pytest.mark.parametrize("name", list(GYMNASIUM_TASKS))
def test_at_the_native_rate_and_timestep_it_is_gymnasiums_env_with_rewards_times_dt(name):
    task = GYMNASIUM_TASKS[name]
    ours = ctco.make(name, physics_timestep=task.timestep, seed=3)
    theirs = gymnasium.make(name)
    assert ours.dt == pytest.approx(theirs.unwrapped.dt) and ours.hz == pytest.approx(
        task.native_hz
    )
    np.testing.assert_array_equal(ours.reset()[0], theirs.reset(seed=3)[0])
    rng = np.random.default_rng(0)
    low, high = ours.action_space.low, ours.action_space.high
    for _ in range(40):
        action = rng.uniform(low, high)
        obs, reward, terminated, truncated, _ = ours.step(action)
        obs_g, reward_g, terminated_g, truncated_g, _ = theirs.step(action)
        np.testing.assert_array_equal(obs, obs_g)
        assert reward == pytest.approx(reward_g * ours.dt, rel=1e-12, abs=1e-15)
        assert (terminated, truncated) == (terminated_g, truncated_g)
        if terminated:
            break


def test_at_500_hz_one_physics_step_per_base_step_and_the_episode_lasts_its_seconds():
    env = ctco.make("Reacher-v5", hz=500, seed=0)
    assert env.dt == 0.002 and env.physics_timestep == 0.002 and env.env.unwrapped.frame_skip == 1
    assert env.episode_seconds == pytest.approx(1.0)  # 50 steps of 0.02 s
    env.reset()
    steps = 0
    while True:
        steps += 1
        if env.step(np.zeros(2))[3]:
            break
    assert steps == 500
    cheetah = ctco.make("HalfCheetah-v5", hz=50, seed=0)  # on 0.002 s, not its own 0.01 s
    assert cheetah.env.unwrapped.frame_skip == 10 and cheetah.episode_steps == 2500


def test_a_rate_that_the_timestep_does_not_divide_is_refused_with_the_rates_that_work():
    with pytest.raises(ValueError, match=r"HalfCheetah-v5.*not a whole multiple .*0.002"):
        ctco.make("HalfCheetah-v5", hz=300)
    with pytest.raises(ValueError, match="has no option 'gains'"):
        ctco.make("Hopper-v5", gains=(1, 2, 3))


def test_a_mujoco_tasks_state_is_restored_exactly():
    env = ctco.make("Hopper-v5", hz=250, seed=1)
    env.reset()
    rng = np.random.default_rng(2)
    for _ in range(30):
        assert not env.step(rng.uniform(-0.1, 0.1, 3))[2]  # still healthy
    state = env.get_state()
    other = ctco.make("Hopper-v5", hz=250, seed=1)
    other.set_state(state)
    for _ in range(10):
        a = rng.uniform(-0.1, 0.1, 3)
        np.testing.assert_array_equal(env.step(a)[0], other.step(a)[0])
    np.testing.assert_array_equal(env.reset()[0], other.reset()[0])


def test_an_agent_trains_on_one_and_evaluates_on_a_fresh_copy():
    agent = ctco.SAC("InvertedPendulum-v5", hz=100, seeds=[0, 1], hidden=(16, 16), batch_size=8)
    result = agent.learn(4.0, eval_every=2.0, eval_episodes=1, progress=False)
    assert result.summary["task"] == "InvertedPendulum-v5" and result.summary["hz"] == 100.0
    assert len(result.evaluations["task_seconds"]) >= 4  # seeds x evaluations
    assert ctco.make("InvertedPendulum-v5").hz == 25.0  # its native rate by default
