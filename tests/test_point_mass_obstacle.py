"""The rules of Point-Mass-with-Obstacle (thesis 5.1.3, 5.3)."""

import numpy as np
import pytest

import ctco
from ctco.envs import point_mass_obstacle as pmo


def position(env):
    return env.physics.data.qpos[:2].copy()


def follow(env, waypoints, speed=0.1, seconds=20.0):
    """Moves the desired position along straight lines between waypoints at ``speed`` m/s."""
    w = np.asarray(waypoints, dtype=float)
    lengths = np.linalg.norm(np.diff(w, axis=0), axis=1)
    ends = np.concatenate([[0.0], np.cumsum(lengths)])
    rewards, rates = [], []
    for j in range(round(seconds / env.dt)):
        s = min(speed * j * env.dt, ends[-1])
        i = min(int(np.searchsorted(ends, s, side="right")) - 1, len(lengths) - 1)
        desired = w[i] + (w[i + 1] - w[i]) * (s - ends[i]) / lengths[i]
        _, r, _, _, info = env.step(desired)
        rewards.append(r)
        rates.append(info["task_reward"])
    return np.array(rewards), np.array(rates)


def test_start_region_and_initial_setpoint():
    env = ctco.make("point_mass_obstacle", hz=50, seed=0)
    starts = np.array([env.reset(seed=s)[0] for s in range(200)])
    assert np.all((starts[:, 0] >= -0.2) & (starts[:, 0] <= -0.15))
    assert np.all((starts[:, 1] >= -0.05) & (starts[:, 1] <= 0.05))
    assert np.ptp(starts[:, 0]) > 0.04 and np.ptp(starts[:, 1]) > 0.08  # it really spreads
    np.testing.assert_array_equal(starts[:, 2:4], 0.0)  # at rest
    np.testing.assert_array_equal(starts[:, 4:6], starts[:, 0:2])  # setpoint = start


@pytest.mark.parametrize("hz", [50, 500])
def test_four_centimetre_rule(hz):
    env = ctco.make("point_mass_obstacle", hz=hz, seed=3)
    obs, _ = env.reset(seed=3)
    start = obs[:2]
    # 5 cm away: not executed, the setpoint stays, the rate is -0.2, the mass does not move
    obs, r, *_, info = env.step(start + np.array([0.05, 0.0]))
    assert info["task_reward"] == pytest.approx(-0.2)
    assert r == pytest.approx(-0.2 * env.dt)
    np.testing.assert_array_equal(obs[4:6], start)
    np.testing.assert_allclose(obs[:2], start, atol=1e-12)
    # 3.9 cm away: executed, no penalty, the mass moves towards it
    obs, r, *_, info = env.step(start + np.array([0.0, 0.039]))
    assert info["task_reward"] == 0.0 and r == 0.0
    np.testing.assert_allclose(obs[4:6], start + np.array([0.0, 0.039]))
    for _ in range(round(0.5 / env.dt)):
        obs, *_ = env.step(obs[4:6])
    assert obs[1] - start[1] > 0.02


def test_rejection_is_measured_from_the_mass_not_the_setpoint():
    env = ctco.make("point_mass_obstacle", hz=100, seed=0)
    obs, _ = env.reset(seed=0)
    target = obs[:2] + np.array([0.035, 0.0])
    obs, *_ = env.step(target)  # accepted; the mass starts moving towards it
    # 4.1 cm from the mass, but within 4 cm of the accepted setpoint: still rejected
    obs, _, _, _, info = env.step(obs[:2] + np.array([0.041, 0.0]))
    assert info["task_reward"] == pytest.approx(-0.2)


def test_the_obstacle_blocks_the_straight_path():
    env = ctco.make("point_mass_obstacle", hz=50, seed=1)
    obs, _ = env.reset(seed=1)
    _, rates = follow(env, [obs[:2], pmo.GOAL], speed=0.1, seconds=20.0)
    p = position(env)
    # the mass is stuck on the near face of the wall, never at the goal
    assert p[0] < pmo.OBSTACLE_CENTRE[0] - pmo.OBSTACLE_HALF_SIZE[0]
    assert abs(p[0] - (pmo.OBSTACLE_CENTRE[0] - pmo.OBSTACLE_HALF_SIZE[0] - pmo.MASS_RADIUS)) < 0.01
    assert rates.max() < 1.0


@pytest.mark.parametrize("hz", [50, 500])
def test_a_detour_reaches_the_goal_and_earns_the_sparse_reward(hz):
    env = ctco.make("point_mass_obstacle", hz=hz, seed=2)
    obs, _ = env.reset(seed=2)
    rewards, rates = follow(env, [obs[:2], (-0.1, 0.2), (0.1, 0.2), pmo.GOAL], seconds=20.0)
    assert np.linalg.norm(position(env) - pmo.GOAL) < 0.005
    assert set(np.unique(rates)) <= {0.0, 1.0}  # sparse, no rejections on a smooth path
    first = np.argmax(rates > 0) * env.dt
    assert 5.0 < first < 8.0  # about 0.63 m of path at 0.1 m/s, ending within 3 cm of the goal
    np.testing.assert_allclose(rewards, rates * env.dt)
    # reward only within the goal radius
    env.reset(seed=2)
    env.physics.data.qpos[:2] = np.asarray(pmo.GOAL) + np.array([pmo.GOAL_RADIUS + 0.002, 0.0])
    env.physics.data.ctrl[:2] = env.physics.data.qpos[:2]
    *_, info = env.step(env.physics.data.qpos[:2].copy())
    assert info["task_reward"] == 0.0


def test_random_options_rarely_reach_the_goal():
    from ctco.agents import RandomOptions
    from ctco.training.evaluate import run_episode

    env = ctco.make("point_mass_obstacle", hz=50, seed=0)
    policy = RandomOptions(env.action_space, env.dt, seed=0)
    results = [run_episode(env, policy) for _ in range(10)]
    # random desired positions are mostly > 4 cm away: penalties, and the mass barely moves
    assert all(r.integral_return < 0 for r in results)


def test_integral_gain_adds_its_state_to_the_observation():
    env = ctco.make("point_mass_obstacle", hz=50, seed=0, gains=(10.0, 1.0, 1.0))
    assert env.observation_space.shape == (8,)
    with pytest.raises(ValueError, match=r"gains must be three finite numbers >= 0"):
        ctco.make("point_mass_obstacle", gains=(1.0, -1.0, 0.0))


@pytest.mark.parametrize("hz", [50, 500])
def test_the_episode_measures_are_the_shares_of_steps_the_rewards_say(hz):
    env = ctco.make("point_mass_obstacle", hz=hz, seed=2)
    obs, _ = env.reset(seed=2)
    start = obs[:2]
    assert np.isnan(env.episode_measures()["rejected_share"])  # before the first step
    rates = [env.step(start + np.array([0.05, 0.0]))[-1]["task_reward"] for _ in range(hz)]
    _, detour = follow(env, [start, (-0.1, 0.2), (0.1, 0.2), pmo.GOAL], seconds=19.0)
    rates = np.concatenate([rates, detour])
    measures = env.episode_measures()
    # a rejected step's rate is -0.2 (or 0.8 at the goal), a step at the goal's 1 (or 0.8)
    assert measures["rejected_share"] == np.isin(rates, (-0.2, 0.8)).mean()
    assert measures["goal_share"] == (rates >= 0.8).mean()
    assert measures["rejected_share"] == pytest.approx(0.05)  # the first of 20 seconds
    assert 0.55 < measures["goal_share"] < 0.75  # at the goal from about 6-7 s on, both rates
    env.reset(seed=2)
    env.step(start)
    assert env.episode_measures() == {"rejected_share": 0.0, "goal_share": 0.0}  # a new episode


def test_an_episode_restored_mid_way_measures_as_if_never_stopped():
    env = ctco.make("point_mass_obstacle", hz=100, seed=4)
    obs, _ = env.reset(seed=4)
    commands = obs[:2] + np.random.default_rng(0).uniform(-0.06, 0.06, size=(600, 2))
    for c in commands[:300]:
        env.step(c)
    saved = env.get_state()
    for c in commands[300:]:
        env.step(c)
    other = ctco.make("point_mass_obstacle", hz=100, seed=9)
    other.reset(seed=9)
    other.set_state(saved)
    for c in commands[300:]:
        other.step(c)
    assert other.episode_measures() == env.episode_measures()
    assert 0.0 < env.episode_measures()["rejected_share"] < 1.0
    # a state saved before the measures existed resumes with the counts at zero
    del saved["task"]
    other.set_state(saved)
    other.step(other.physics.data.qpos[:2] + 0.05)
    assert other.episode_measures() == {"rejected_share": 1.0, "goal_share": 0.0}
    with pytest.raises(ValueError, match=r"point_mass_obstacle: a saved task state .* got 2"):
        other.set_state({**saved, "task": np.zeros(2)})
