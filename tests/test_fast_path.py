"""The executor's open-loop fast path gives the same segments as the step-by-step path."""

import mujoco
import numpy as np
import pytest

import ctco
from ctco.agents.random_options import RandomOptions
from ctco.core.timing import gamma_step
from ctco.envs.executor import execute
from ctco.envs.open_loop import AffinePoints, Trajectory

FAST_TASKS = ["point_mass", "point_mass_dense", "cheetah", "ball_in_cup"]
TOLERANCE = 1e-9


def run_segments(name, hz, fast, episodes=1, seed=0, mix_every=0):
    """Segments of random options over whole episodes; ``mix_every`` > 0 forces the
    step-by-step path on every n-th segment (the two paths must hand over cleanly)."""
    env = ctco.make(name, hz=hz, seed=seed)
    policy = RandomOptions(env.action_space, env.dt, seed=seed)
    gamma = gamma_step(env.dt)
    segments = []
    for _ in range(episodes):
        obs, _ = env.reset()
        done = False
        while not done:
            use_fast = fast and not (mix_every and len(segments) % mix_every == 0)
            segment = execute(env, policy.decide(obs), gamma, fast=use_fast)
            segments.append(segment)
            obs, done = segment.observation, segment.episode_over
    return segments


@pytest.mark.parametrize("hz", [50, 500])
@pytest.mark.parametrize("name", FAST_TASKS)
def test_fast_path_equals_step_by_step_path(name, hz):
    reference = run_segments(name, hz, fast=False, episodes=2)
    fast = run_segments(name, hz, fast=True, episodes=2, mix_every=3)
    assert len(fast) == len(reference) > 10
    for ref, got in zip(reference, fast, strict=True):
        assert got.steps == ref.steps
        assert (got.terminated, got.truncated) == (ref.terminated, ref.truncated)
        np.testing.assert_allclose(got.observation, ref.observation, rtol=0, atol=TOLERANCE)
        assert got.reward == pytest.approx(ref.reward, rel=0, abs=TOLERANCE)
        assert got.reward_sum == pytest.approx(ref.reward_sum, rel=0, abs=TOLERANCE)
        assert got.info["task_time"] == pytest.approx(ref.info["task_time"])
    # the comparison is not vacuous: some segments earn reward and the last one ends the episode
    assert sum(abs(s.reward_sum) for s in reference) > 0 or name in ("point_mass",)
    assert reference[-1].truncated


def states_that_earn_reward(name, env):
    """Joint positions and velocities covering the reward's whole range for each task."""
    rng = np.random.default_rng(0)
    nq, nv = env.physics.model.nq, env.physics.model.nv
    qpos = np.tile(env.physics.data.qpos, (40, 1)) + rng.normal(0, 0.02, (40, nq))
    qvel = rng.normal(0, 1.0, (40, nv))
    if name == "point_mass":  # the target is at the origin, 1.5 cm in radius
        qpos = rng.uniform(-0.05, 0.05, (40, nq))
    if name == "point_mass_dense":  # the reward falls to 0 at 0.3 m
        qpos = rng.uniform(-0.3, 0.3, (40, nq))
    if name == "cheetah":  # forward speeds from standstill to beyond the 10 m/s target
        qvel[:, 0] = np.linspace(-2.0, 14.0, 40)
    if name == "ball_in_cup":  # the ball placed around the cup's target site
        physics = env.physics
        ball_to_target = physics.named.data.site_xpos["target"] - physics.named.data.xpos["ball"]
        qpos[:, 2] += ball_to_target[0] + rng.uniform(-0.06, 0.06, 40)
        qpos[:, 3] += ball_to_target[2] + rng.uniform(-0.06, 0.06, 40)
    return qpos, qvel


@pytest.mark.parametrize("name", FAST_TASKS)
def test_vectorized_rewards_equal_dm_control_rewards(name):
    env = ctco.make(name, hz=50, seed=0)
    env.reset(seed=1)
    physics, spec = env.physics, ctco.envs.task_spec(name)
    rates = spec.rates(physics)
    qpos, qvel = states_that_earn_reward(name, env)
    ctrl = np.random.default_rng(1).uniform(-1, 1, (len(qpos), env.action_dim))
    expected, sensors = [], []
    for q, v, u in zip(qpos, qvel, ctrl, strict=True):
        physics.data.qpos[:], physics.data.qvel[:], physics.data.ctrl[:] = q, v, u
        mujoco.mj_forward(physics.model.ptr, physics.data.ptr)
        expected.append(env.task.get_reward(physics))
        sensors.append(physics.data.sensordata.copy())
    got = rates(Trajectory(qpos=qpos, qvel=qvel, ctrl=ctrl, sensordata=np.array(sensors)))
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
    assert np.ptp(expected) > 0.3  # the states span much of the reward's range


def test_point_mass_obstacle_has_no_fast_path_and_says_why():
    env = ctco.make("point_mass_obstacle", hz=50, seed=0)
    env.reset()
    assert not env.has_fast_path
    with pytest.raises(NotImplementedError, match="decided from the state at every step"):
        env.step_open_loop(np.zeros((3, 2)))
    reference = run_segments("point_mass_obstacle", 50, fast=False)
    fast = run_segments("point_mass_obstacle", 50, fast=True)  # falls back: the same path
    assert [s.reward for s in fast] == [s.reward for s in reference]


def test_a_task_that_can_terminate_gets_no_fast_path():
    """The fast path cannot see a termination inside a sequence: such a task is refused."""
    from dm_control.suite import point_mass

    from ctco.envs.control_task import ControlTask

    class EndsInTheCentre(point_mass.PointMass):
        def get_termination(self, physics):
            return 0.0 if np.linalg.norm(physics.position()) < 0.01 else None

    physics = point_mass.Physics.from_xml_string(*point_mass.get_model_and_assets())
    with pytest.raises(ValueError, match="terminating_pm: its task defines get_termination"):
        ControlTask(
            "terminating_pm",
            physics,
            EndsInTheCentre(randomize_gains=False, random=0),
            hz=50,
            episode_seconds=20,
            physics_timestep=0.002,
            reward_rates=lambda trajectory: np.zeros(1),
        )


def test_bad_action_sequences_get_clear_errors():
    env = ctco.make("point_mass", hz=50, seed=0)
    env.reset()
    with pytest.raises(ValueError, match=r"shape \(k >= 1, 2\), got \(3, 3\)"):
        env.step_open_loop(np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"shape \(k >= 1, 2\), got \(0, 2\)"):
        env.step_open_loop(np.zeros((0, 2)))
    actions = np.zeros((4, 2))
    actions[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"action 2 must be finite, got \[0.0, nan\]"):
        env.step_open_loop(actions)


def test_a_segment_past_the_episode_end_stops_there():
    env = ctco.make("point_mass", hz=50, seed=0)
    env.reset()
    env.step_open_loop(np.zeros((990, 2)))
    _, rewards, terminated, truncated, info = env.step_open_loop(np.zeros((50, 2)))
    assert rewards.shape == (10,) and truncated and not terminated
    assert info["task_time"] == pytest.approx(20.0)
    with pytest.raises(RuntimeError, match="call reset"):
        env.step_open_loop(np.zeros((1, 2)))


def test_affine_points_refuse_points_behind_hinges():
    env = ctco.make("cheetah", hz=50, seed=0)
    with pytest.raises(ValueError, match="do not move affinely"):
        AffinePoints(env.physics.model.ptr, [("body", "bfoot")])
    with pytest.raises(ValueError, match="no geom named 'nothing'"):
        AffinePoints(env.physics.model.ptr, [("geom", "nothing")])
