"""`ControlTask.step`'s lean path equals dm_control's own path, bit for bit.

Tasks with a fast path step their physics with MuJoCo's calls directly and take their reward
from the task's ``reward_rate`` and their observation from its ``observation`` builder
(`ctco.envs.suite`); ``lean_step = False`` gives dm_control's ``before_step``,
``Physics.step``, ``after_step``, ``get_reward`` and ``get_observation``, the reference here.
"""

import mujoco
import numpy as np
import pytest
from dm_control.rl.control import PhysicsError

import ctco
from test_fast_path import FAST_TASKS, states_that_earn_reward


def random_actions(env, count, seed):
    """Actions over the whole box and beyond it (clipped), with some exact zeros and bounds."""
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    actions = rng.uniform(1.2 * low, 1.2 * high, (count, env.action_dim))
    actions[rng.uniform(size=actions.shape) < 0.1] = 0.0
    actions[::7] = high
    return actions


@pytest.mark.parametrize("hz", [50, 500])
@pytest.mark.parametrize("name", FAST_TASKS)
def test_lean_step_equals_dm_controls_step(name, hz):
    lean, reference = ctco.make(name, hz=hz, seed=3), ctco.make(name, hz=hz, seed=3)
    assert lean.lean_step
    reference.lean_step = False
    steps = int(1.5 * lean.episode_steps)  # across an episode's end and a reset
    rewards = []
    for a, b in zip(lean.reset(), reference.reset(), strict=True):
        np.testing.assert_array_equal(a, b)
    for action in random_actions(lean, steps, seed=hz):
        got, expected = lean.step(action), reference.step(action)
        np.testing.assert_array_equal(got[0], expected[0])
        assert got[0].dtype == expected[0].dtype == np.float64
        assert got[1:] == expected[1:]  # reward, terminated, truncated, info: exactly
        rewards.append(got[1])
        if got[3]:
            lean.reset(), reference.reset()
    np.testing.assert_array_equal(
        lean.physics.data.qacc_warmstart, reference.physics.data.qacc_warmstart
    )
    sparse = name in ("point_mass", "ball_in_cup")  # random actions rarely earn their reward;
    assert len(set(rewards)) > 1 or sparse  # the next test covers its whole range


@pytest.mark.parametrize("name", FAST_TASKS)
def test_state_observation_is_dm_controls_observation_flattened(name):
    env = ctco.make(name, hz=50, seed=0)
    env.reset(seed=1)
    observe = ctco.envs.task_spec(name).observation(env.physics)
    qpos, qvel = states_that_earn_reward(name, env)
    for p, v in zip(qpos, qvel, strict=True):
        env.physics.data.qpos[:], env.physics.data.qvel[:] = p, v
        mujoco.mj_forward(env.physics.model.ptr, env.physics.data.ptr)
        expected = np.concatenate(
            [np.ravel(x) for x in env.task.get_observation(env.physics).values()]
        )
        got = observe()
        np.testing.assert_array_equal(got, expected)
        assert got.dtype == np.float64 and got.shape == env.observation_space.shape


@pytest.mark.parametrize("name", FAST_TASKS)
def test_reward_rate_equals_get_reward_bit_for_bit(name):
    env = ctco.make(name, hz=50, seed=0)
    env.reset(seed=1)
    physics = env.physics
    rate = ctco.envs.task_spec(name).rate(physics)
    qpos, qvel = states_that_earn_reward(name, env)
    rng = np.random.default_rng(2)
    controls = rng.uniform(-1.3, 1.3, (len(qpos), env.action_dim))
    controls[::5] = 0.0
    values = []
    for q, v, u in zip(qpos, qvel, controls, strict=True):
        physics.data.qpos[:], physics.data.qvel[:], physics.data.ctrl[:] = q, v, u
        mujoco.mj_forward(physics.model.ptr, physics.data.ptr)
        expected = float(env.task.get_reward(physics))
        assert rate() == expected
        values.append(expected)
    assert np.ptp(values) > 0.3  # the states span much of the reward's range


def edge_cases(physics, name):
    """Writes, straight into MuJoCo's arrays, states at each reward's edges: exactly at a bound
    and one float step either side, zero and negative-zero controls (no ``mj_forward``: the
    rewards read these arrays as they are)."""
    data, model = physics.data, physics.model
    if name in ("point_mass", "point_mass_dense"):
        mass = mujoco.mj_name2id(model.ptr, mujoco.mjtObj.mjOBJ_GEOM, "pointmass")
        target = mujoco.mj_name2id(model.ptr, mujoco.mjtObj.mjOBJ_GEOM, "target")
        edge = model.geom_size[target, 0] if name == "point_mass" else 0.3
        for d in (edge, np.nextafter(edge, 0), np.nextafter(edge, 1), 0.0, 2 * edge):
            for u in ((0.0, -0.0), (1.0, -1.0), (np.nextafter(1.0, 0), 0.5)):
                data.geom_xpos[target] = data.geom_xpos[mass] + np.array([d, 0.0, 0.0])
                data.ctrl[:] = u
                yield
    if name == "cheetah":
        column = model.sensor_adr[
            mujoco.mj_name2id(model.ptr, mujoco.mjtObj.mjOBJ_SENSOR, "torso_subtreelinvel")
        ]
        for v in (10.0, np.nextafter(10.0, 0), np.nextafter(10.0, 20), 0.0, -0.0, -10.0, 25.0):
            data.sensordata[column] = v
            yield
    if name == "ball_in_cup":
        target = mujoco.mj_name2id(model.ptr, mujoco.mjtObj.mjOBJ_SITE, "target")
        ball = mujoco.mj_name2id(model.ptr, mujoco.mjtObj.mjOBJ_BODY, "ball")
        room = (
            model.site_size[target, [0, 2]]
            - model.geom_size[mujoco.mj_name2id(model.ptr, mujoco.mjtObj.mjOBJ_GEOM, "ball"), 0]
        )
        for axis, r in zip((0, 2), room, strict=True):
            for offset in (r, np.nextafter(r, 0), np.nextafter(r, 1), -r, 0.0):
                data.xpos[ball] = data.site_xpos[target]
                data.xpos[ball, axis] = data.site_xpos[target, axis] - offset
                yield


@pytest.mark.parametrize("name", FAST_TASKS)
def test_reward_rate_equals_get_reward_at_the_rewards_edges(name):
    env = ctco.make(name, hz=50, seed=0)
    env.reset(seed=1)
    rate = ctco.envs.task_spec(name).rate(env.physics)
    values = set()
    for _ in edge_cases(env.physics, name):
        expected = float(env.task.get_reward(env.physics))
        assert rate() == expected
        values.add(expected)
    assert len(values) > 1


def test_a_task_with_its_own_step_hooks_keeps_dm_controls_path():
    from dm_control.suite import point_mass as dm_point_mass

    from ctco.envs import suite
    from ctco.envs.control_task import ControlTask

    class CountsSteps(dm_point_mass.PointMass):
        steps = 0

        def after_step(self, physics):
            self.steps += 1

    def task_with(task):
        physics, _ = suite.load_suite_task("point_mass", "easy", 0)
        return ControlTask(
            "point_mass",
            physics,
            task,
            hz=500,
            episode_seconds=20.0,
            physics_timestep=0.002,
            reward_rates=suite.point_mass_rates(physics),
            reward_rate=suite.point_mass_rate(physics),
        )

    plain = task_with(dm_point_mass.PointMass(randomize_gains=False, random=0))
    assert plain.lean_step
    counting = task_with(CountsSteps(randomize_gains=False, random=0))
    assert not counting.lean_step
    counting.reset()
    before = counting.task.steps
    counting.step(np.zeros(2))
    assert counting.task.steps == before + 1  # its after_step ran
    shown = dm_point_mass.PointMass(randomize_gains=False, random=0)
    shown.visualize_reward = True
    assert not task_with(shown).lean_step


@pytest.mark.parametrize("hz", [50, 500])
@pytest.mark.parametrize("lean", [True, False])
def test_both_step_paths_raise_on_invalid_physics(lean, hz):
    env = ctco.make("point_mass", hz=hz, seed=0)
    env.lean_step = lean
    env.reset()
    env.physics.data.qvel[:] = np.nan
    with pytest.raises(PhysicsError):
        env.step(np.zeros(env.action_dim))
