"""visual_reacher_moving: the bag glides and bounces on a path in task seconds, the same at
every rate; the image and the reward follow it; an episode resumes exactly."""

import os

import numpy as np
import pytest

import ctco
from ctco.envs.visual_reacher import BAG_X, BAG_Y, reflected

needs_rendering = pytest.mark.skipif(
    os.environ.get("MUJOCO_GL") == "disable", reason="no offscreen OpenGL (EGL or OSMesa)"
)
LOW, HIGH = np.array([BAG_X[0], BAG_Y[0]]), np.array([BAG_X[1], BAG_Y[1]])


def bag(env):
    return env.physics.data.mocap_pos[0, :2].copy()


def path(hz, seed=3, steps=None, **options):
    """The bag's (x, y) after every base step of one episode with the arm at rest."""
    env = ctco.make("visual_reacher_moving", hz=hz, seed=seed, images=False, **options)
    env.reset()
    positions, done = [bag(env)], False
    while not done and (steps is None or len(positions) <= steps):
        *_, terminated, truncated, _ = env.step(np.zeros(7))
        positions.append(bag(env))
        done = terminated or truncated
    return np.array(positions), env


def bounced_slowly(start, velocity, seconds, substeps=100_000):
    """A slow reference: many small straight steps, each reflected at the wall it crosses."""
    position, velocity, dt = np.array(start, float), np.array(velocity, float), seconds / substeps
    for _ in range(substeps):
        position = position + velocity * dt
        for axis in (0, 1):
            if position[axis] > HIGH[axis]:
                position[axis], velocity[axis] = 2 * HIGH[axis] - position[axis], -velocity[axis]
            elif position[axis] < LOW[axis]:
                position[axis], velocity[axis] = 2 * LOW[axis] - position[axis], -velocity[axis]
    return position


def test_reflection_equals_a_point_bouncing_off_the_walls_step_by_step():
    for start, velocity, seconds in [
        ((0.45, 0.0), (0.05, 0.03), 8.0),
        ((0.59, -0.14), (0.31, -0.47), 3.3),
        ((0.5, 0.1), (-0.2, 0.0), 0.1),
    ]:
        expected = bounced_slowly(start, velocity, seconds)
        got = reflected(np.add(start, np.multiply(velocity, seconds)), LOW, HIGH)
        np.testing.assert_allclose(got, expected, atol=1e-5)


def test_the_bag_moves_at_its_speed_on_the_same_path_at_25_and_100_hz():
    slow, _ = path(25)
    fast, _ = path(100)
    assert len(slow) == 201 and len(fast) == 801  # 8 s at both rates
    np.testing.assert_allclose(fast[::4], slow, atol=1e-12)
    assert np.all(slow >= LOW - 1e-12) and np.all(slow <= HIGH + 1e-12)
    speeds = np.linalg.norm(np.diff(fast, axis=0), axis=1) * 100
    assert np.median(speeds) == pytest.approx(0.05, rel=1e-9)
    assert speeds.max() <= 0.05 + 1e-9  # a bounce shortens a step's chord, never lengthens it
    direction_changes = np.sum(np.diff(np.sign(np.diff(fast, axis=0)), axis=0) != 0)
    assert direction_changes >= 1  # 0.4 m of travel in a 0.2 x 0.3 m area bounces


def test_the_start_is_the_static_tasks_and_speed_zero_is_the_static_task():
    moving, still = path(25, bag_speed=0.0)
    np.testing.assert_array_equal(moving, np.repeat(moving[:1], len(moving), axis=0))
    static = ctco.make("visual_reacher", hz=25, seed=3, images=False)
    static.reset()
    np.testing.assert_array_equal(bag(static), moving[0])
    for _ in range(3):  # later episodes too: speed 0 draws nothing more from the stream
        np.testing.assert_array_equal(static.reset()[0], still.reset()[0])
        np.testing.assert_array_equal(bag(static), bag(still))
    fast, _ = path(25, bag_speed=0.2)
    np.testing.assert_array_equal(fast[0], moving[0])
    assert np.linalg.norm(fast[1] - fast[0]) == pytest.approx(0.2 / 25)


@needs_rendering
def test_the_rendered_image_and_the_reward_follow_the_bag():
    """The wrist image is rendered from the bag's pose after it moved (rendered rho against the
    projected outline of the bag where it is now), and the reward is read from it."""
    env = ctco.make("visual_reacher_moving", hz=25, seed=1, bag_speed=0.1)
    env.reset()
    body = env.physics.model.body("bag").id
    rhos = []
    for _ in range(100):
        _, reward, *_ = env.step(np.zeros(7))
        np.testing.assert_array_equal(env.physics.data.xpos[body, :2], bag(env))  # drawn there
        rendered = env.task.rho(env.physics)
        assert rendered == pytest.approx(env.task.projected_rho(env.physics), abs=1e-3)
        assert reward == float(rendered >= env.task.options.rho_threshold) / 25
        rhos.append(rendered)
    assert np.ptp(rhos) > 0.002  # the bag moves through the view of an arm at rest (0.0046)


def test_a_restored_episode_goes_on_exactly():
    env = ctco.make("visual_reacher_moving", hz=50, seed=5, images=False, bag_speed=0.1)
    env.reset()
    rng = np.random.default_rng(0)
    for _ in range(60):
        env.step(rng.uniform(-0.3, 0.3, 7))
    state = env.get_state()
    actions = rng.uniform(-0.3, 0.3, (80, 7))
    first = [(*env.step(a)[:2], bag(env)) for a in actions]
    other = ctco.make("visual_reacher_moving", hz=50, seed=9, images=False, bag_speed=0.1)
    other.reset()
    other.set_state(state)
    again = [(*other.step(a)[:2], bag(other)) for a in actions]
    for (obs_a, r_a, bag_a), (obs_b, r_b, bag_b) in zip(first, again, strict=True):
        np.testing.assert_array_equal(obs_a, obs_b)
        np.testing.assert_array_equal(bag_a, bag_b)
        assert r_a == r_b
    np.testing.assert_array_equal(bag(env), bag(other))


@pytest.mark.parametrize("speed", [-0.1, 0.6, "fast", float("nan")])
def test_a_bad_bag_speed_is_refused_by_name(speed):
    with pytest.raises(ValueError, match=r"bag_speed must be in \[0, 0.5\] m/s"):
        ctco.make("visual_reacher_moving", images=False, bag_speed=speed)


def test_it_is_registered():
    assert "visual_reacher_moving" in ctco.task_names()
