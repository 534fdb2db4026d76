"""Tasks at any frequency: gymnasium API, dm_control's own rewards, episode lengths, errors."""

import warnings

import numpy as np
import pytest
from dm_control.rl import control
from gymnasium.utils.env_checker import check_env

import ctco
from ctco.envs import TASKS

SUITE_TASKS = ["point_mass", "cheetah", "ball_in_cup"]
ALL_TASKS = [*SUITE_TASKS, "point_mass_dense", "point_mass_obstacle"]


@pytest.mark.parametrize("hz", [50, 500])
@pytest.mark.parametrize("name", ALL_TASKS)
def test_check_env_passes(name, hz):
    env = ctco.make(name, hz=hz, seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # gymnasium reports most problems as warnings
        # dm_control observations (velocities) are unbounded; we declare that honestly
        warnings.filterwarnings("ignore", message=r".*Box observation space m(in|ax)imum value")
        check_env(env, skip_render_check=True)


@pytest.mark.parametrize("name", SUITE_TASKS)
@pytest.mark.parametrize("hz", [50, 250, 500])
def test_rewards_equal_dm_control_rewards_times_dt(name, hz):
    """Our loop against dm_control's own Environment, built correctly at the same timesteps."""
    env = ctco.make(name, hz=hz, seed=7)
    physics, task = TASKS[name].build(7)
    physics.model.opt.timestep = env.physics_timestep
    reference = control.Environment(
        physics, task, time_limit=env.episode_seconds, control_timestep=env.dt
    )
    obs, _ = env.reset(seed=7)
    task.random.seed(7)
    first = reference.reset()
    np.testing.assert_array_equal(obs, np.concatenate(list(first.observation.values())))
    rng = np.random.default_rng(0)
    steps = 0
    while True:
        action = rng.uniform(-1, 1, env.action_dim)
        obs, reward, terminated, truncated, info = env.step(action)
        ts = reference.step(action)
        steps += 1
        np.testing.assert_array_equal(obs, np.concatenate(list(ts.observation.values())))
        assert info["task_reward"] == ts.reward
        assert reward == ts.reward * env.dt
        assert not terminated
        assert truncated == ts.last()
        if truncated:
            break
    assert steps == env.episode_steps


@pytest.mark.parametrize("name", ALL_TASKS)
def test_episodes_last_the_same_seconds_at_every_rate(name):
    seconds = set()
    for hz in (50, 100, 250, 500):
        env = ctco.make(name, hz=hz, seed=0)
        assert env.dt == 1.0 / hz
        assert env.n_sub_steps * env.physics_timestep == pytest.approx(env.dt, rel=1e-12)
        seconds.add(env.episode_steps * env.dt)
    assert len(seconds) == 1
    assert seconds.pop() == pytest.approx(TASKS[name].episode_seconds)


@pytest.mark.parametrize("name", ALL_TASKS)
@pytest.mark.parametrize("hz", [50, 500])
def test_no_hidden_reset_inside_an_episode(name, hz):
    """Physics time advances by dt every step and the state never jumps, up to truncation."""
    env = ctco.make(name, hz=hz, seed=1)
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    previous = env.physics.data.qpos.copy()
    largest_jump = 0.0
    for j in range(1, env.episode_steps + 1):
        action = rng.uniform(env.action_space.low, env.action_space.high)
        _, _, terminated, truncated, info = env.step(action)
        assert env.physics.data.time == pytest.approx(j * env.dt, abs=1e-9)
        assert info["task_time"] == pytest.approx(j * env.dt)
        qpos = env.physics.data.qpos.copy()
        largest_jump = max(largest_jump, float(np.abs(qpos - previous).max()))
        previous = qpos
        assert not terminated
        assert truncated == (j == env.episode_steps)
    # a reset would move the body by a sizeable part of the arena in one step
    assert largest_jump < 0.05 if "point_mass" in name else largest_jump < 0.5
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(env.action_space.sample())


def test_reset_seed_reproduces_the_start_and_differs_across_seeds():
    env = ctco.make("point_mass", hz=100, seed=0)
    a, _ = env.reset(seed=5)
    b, _ = env.reset(seed=5)
    c, _ = env.reset(seed=6)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    # the construction seed seeds the first episode
    np.testing.assert_array_equal(ctco.make("point_mass", seed=5).reset()[0], a)


def test_attributes_and_native_rate():
    env = ctco.make("cheetah")
    assert env.hz == 100 and env.dt == 0.01 and env.episode_seconds == 10 and env.n_sub_steps == 5
    assert env.physics.model.opt.timestep == 0.002
    env = ctco.make("ball_in_cup", hz=25, physics_timestep=0.004)
    assert env.n_sub_steps == 10 and env.episode_steps == 500


def test_point_mass_dense_reward_falls_linearly_with_distance():
    env = ctco.make("point_mass_dense", hz=100, seed=0)
    for position, rate in [
        ((0.0, 0.0), 1.0),
        ((0.15, 0.0), 0.5),
        ((0.0, -0.06), 0.8),
        ((0.25, 0.2), 0.0),
    ]:
        env.reset(seed=0)
        env.physics.data.qpos[:] = position
        env.physics.data.qvel[:] = 0.0
        *_, info = env.step(np.zeros(2))
        assert info["task_reward"] == pytest.approx(
            rate, abs=2e-3
        )  # the mass barely moves in 10 ms


def test_cheetah_settles_for_two_seconds_at_any_timestep():
    env = ctco.make("cheetah", hz=500, seed=0)
    env.reset(seed=0)
    # dm_control's 200 steps of settling would leave it still falling at 0.002 s (|qvel| ~ 0.5)
    assert np.linalg.norm(env.physics.data.qvel) < 0.1
    assert env.physics.data.time == 0.0


def test_gymnasium_make_works_too():
    import gymnasium

    env = gymnasium.make("ctco/cheetah-v0", hz=250)
    assert env.unwrapped.dt == 0.004
    env.reset(seed=0)
    env.step(env.action_space.sample())


# --------------------------------------------------------------------------- bad input, clearly
def test_unknown_task():
    with pytest.raises(
        ValueError,
        match=r"unknown task .walker.; known tasks: point_mass, point_mass_dense, cheetah",
    ):
        ctco.make("walker")


@pytest.mark.parametrize("hz", [0, -50, float("nan"), float("inf")])
def test_non_positive_frequency(hz):
    with pytest.raises(ValueError, match=r"hz must be a finite number > 0"):
        ctco.make("point_mass", hz=hz)


@pytest.mark.parametrize("hz", [300, 1000, 75])
def test_frequency_not_a_multiple_of_the_physics_timestep(hz):
    with pytest.raises(
        ValueError, match=rf"hz={hz}\) is not a whole multiple of the physics timestep 0.002 s"
    ):
        ctco.make("point_mass", hz=hz)


def test_unknown_option_and_bad_seed():
    with pytest.raises(
        ValueError, match=r"task 'cheetah' has no option 'gains'; its options: none"
    ):
        ctco.make("cheetah", gains=(1, 0, 0))
    with pytest.raises(
        ValueError, match=r"seed must be an integer in \[0, 2\*\*32\) or None, got -1"
    ):
        ctco.make("cheetah", seed=-1)


@pytest.mark.parametrize("name", ALL_TASKS)
def test_bad_actions(name):
    env = ctco.make(name, hz=50, seed=0)
    env.reset(seed=0)
    dim = env.action_dim
    with pytest.raises(ValueError, match=rf"action must have shape \({dim},\), got \({dim + 1},\)"):
        env.step(np.zeros(dim + 1))
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.full(dim, np.nan))
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.full(dim, np.inf))
