"""`ControlTask.step`'s lean path equals dm_control's own path, bit for bit.

Tasks with a fast path step their physics with MuJoCo's calls directly and take their reward
from the task's ``reward_rate`` (`ctco.envs.suite`); ``lean_step = False`` gives dm_control's
``before_step``, ``Physics.step``, ``after_step`` and ``get_reward``, the reference here.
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


@pytest.mark.parametrize("lean", [True, False])
def test_both_step_paths_raise_on_invalid_physics(lean):
    env = ctco.make("point_mass", hz=500, seed=0)
    env.lean_step = lean
    env.reset()
    env.physics.data.qvel[:] = np.nan
    with pytest.raises(PhysicsError):
        env.step(np.zeros(env.action_dim))
