"""The visual reacher: kinematics, limits, the safety box, rho, the camera, a scripted servo."""

import os

import mujoco
import numpy as np
import pytest

import ctco
from ctco.envs import visual_reacher as vr

RATES = [25.0, 50.0, 100.0]
needs_rendering = pytest.mark.skipif(
    os.environ.get("MUJOCO_GL") == "disable",
    reason="no offscreen OpenGL (EGL or OSMesa): apt install libegl1 libgl1-mesa-dri or libosmesa6",
)


def dh_flange(q):
    """The flange pose from Franka's modified DH table, computed here by hand."""
    pose = np.eye(4)
    for (a, d, alpha), theta in zip(vr.PANDA_DH, q, strict=True):
        ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
        pose = pose @ np.array(
            [
                [ct, -st, 0, a],
                [st * ca, ct * ca, -sa, -d * sa],
                [st * sa, ct * sa, ca, d * ca],
                [0, 0, 0, 1],
            ]
        )
    return pose @ np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, vr.FLANGE_OFFSET], [0, 0, 0, 1]])


def test_the_arm_has_the_panda_kinematics_and_limits():
    env = ctco.make("visual_reacher", hz=25, seed=0, images=False)
    model, data = env.physics.model.ptr, env.physics.data.ptr
    assert model.nq == 7 and model.nu == 7 and model.opt.timestep == 0.002
    np.testing.assert_allclose(model.jnt_range, vr.JOINT_LIMITS)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(*np.array(vr.JOINT_LIMITS).T)
        data.qpos[:7] = q
        mujoco.mj_kinematics(model, data)
        flange = dh_flange(q)
        # the hand is turned 45 degrees about the flange axis; the TCP lies on that axis
        np.testing.assert_allclose(data.xpos[model.body("hand").id], flange[:3, 3], atol=1e-9)
        tcp = flange[:3, 3] + vr.TCP_OFFSET * flange[:3, 2]
        np.testing.assert_allclose(data.site_xpos[model.site("tcp").id], tcp, atol=1e-9)
    assert dh_flange(np.zeros(7))[:3, 3] == pytest.approx([0.088, 0.0, 0.926])


def adversarial_commands(env, rng, steps):
    """Random commands, then each joint and each Cartesian direction pushed at full speed."""
    guard = vr.Guard(env.physics.model.ptr, env.dt)
    for _ in range(steps):
        yield rng.uniform(-0.3, 0.3, 7)
    for j in range(7):
        for sign in (-1.0, 1.0):
            for _ in range(steps // 4):
                yield sign * 0.3 * np.eye(7)[j]
    for axis in range(3):
        for sign in (-1.0, 1.0):
            for _ in range(steps // 2):
                jac = guard.jacobian(env.physics.data.ptr)
                push = np.linalg.pinv(jac) @ (sign * 10.0 * np.eye(3)[axis])
                yield np.clip(push, -0.3, 0.3) * 1e3  # far out of range: clipped by the task


@pytest.mark.parametrize("hz", RATES)
def test_joint_limits_speed_limits_and_the_safety_box_hold_whatever_is_commanded(hz):
    env = ctco.make("visual_reacher", hz=hz, seed=0, images=False)
    env.reset(seed=1)
    low, high = np.array(vr.SAFETY_BOX).T
    joint_low, joint_high = np.array(vr.JOINT_LIMITS).T
    data = env.physics.data.ptr
    tcp = env.physics.model.ptr.site("tcp").id
    worst = {"box": 0.0, "speed": np.zeros(7)}
    step_physics = env.physics.step

    def step_and_check(n_sub_steps=1):  # checked at every physics step, not only per base step
        for _ in range(n_sub_steps):
            step_physics(1)
            p, q = data.site_xpos[tcp], data.qpos[:7]
            worst["box"] = max(worst["box"], np.max(low - p), np.max(p - high))
            worst["speed"] = np.maximum(worst["speed"], np.abs(data.qvel[:7]))
            assert np.all(q >= joint_low - 1e-3) and np.all(q <= joint_high + 1e-3)

    env.physics.step = step_and_check
    tracking = []
    for command in adversarial_commands(env, np.random.default_rng(0), steps=int(2 * hz)):
        _, _, terminated, truncated, _ = env.step(command)
        tracking.append(np.max(np.abs(data.qvel[:7] - data.ctrl[:7])))
        if terminated or truncated:
            env.reset()
    assert worst["box"] <= 0.0, f"the TCP left the safety box by {1e3 * worst['box']:.1f} mm"
    # the actuators track the guarded command, which never asks for more than 0.3 rad/s; at
    # a step change of the command a joint overshoots for a few milliseconds (up to 0.55 rad/s
    # measured, at the physics step), far under the Panda's own limits of 2.175 and 2.61 rad/s
    assert np.all(worst["speed"] < 0.3 * 2) and np.median(tracking) < 0.01


def test_rho_matches_its_formula_on_synthetic_images():
    red = np.zeros((60, 80, 3), np.uint8)
    red[..., 0] = 200
    assert vr.rho(red) == pytest.approx(1 / 16)
    # a centred 40 x 30 square: columns sum to 2 * (20 * 0.5 - sum_k (k + 0.5) / 80) = 15,
    # rows to 2 * (15 * 0.5 - sum_k (k + 0.5) / 60) = 11.25, over 80 * 60 pixels
    square = np.zeros_like(red)
    square[15:45, 20:60, 0] = 200
    assert vr.rho(square) == pytest.approx(15 * 11.25 / 4800)
    not_red = square.copy()
    not_red[..., 1] = 120  # r < 2 g: orange, not the bag
    assert vr.rho(not_red) == 0.0


@needs_rendering
def test_the_bag_appears_where_the_camera_projection_puts_it():
    env = ctco.make("visual_reacher", hz=25, seed=0)
    env.reset(seed=3)
    physics, model, data = env.physics, env.physics.model.ptr, env.physics.data.ptr
    bag = model.body("bag").mocapid[0]
    data.mocap_pos[bag] = (0.52, 0.06, vr.BAG_HALF_SIZE[2])
    mujoco.mj_forward(model, data)
    image = env.task.render(physics)
    camera = model.camera("wrist").id
    rotation = data.cam_xmat[camera].reshape(3, 3)
    local = rotation.T @ (data.mocap_pos[bag] + [0, 0, vr.BAG_HALF_SIZE[2]] - data.cam_xpos[camera])
    focal = 0.5 * vr.IMAGE_HEIGHT / np.tan(np.radians(model.cam_fovy[camera]) / 2)
    column = vr.IMAGE_WIDTH / 2 + focal * local[0] / -local[2]
    row = vr.IMAGE_HEIGHT / 2 - focal * local[1] / -local[2]
    rows, cols = np.nonzero(vr.red_mask(image))
    assert rows.size > 50
    assert abs(cols.mean() + 0.5 - column) < 1.5 and abs(rows.mean() + 0.5 - row) < 1.5


@needs_rendering
@pytest.mark.parametrize("hz", [25.0, 100.0])
def test_the_scripted_visual_servo_reaches_the_reward(hz):
    env = ctco.make("visual_reacher", hz=hz, seed=0)
    for episode in range(3):
        obs, _ = env.reset(seed=episode)
        servo = vr.VisualServo(env)
        for _ in range(int(4.0 * hz)):
            obs, reward, *_ = env.step(servo.decide(obs).actions[0])
            if reward > 0:
                break
        assert reward == pytest.approx(env.dt), f"no reward within 4 s in episode {episode}"


def test_random_motion_rarely_reaches_the_reward():
    env = ctco.make("visual_reacher", hz=25, seed=0, images=False)
    rng = np.random.default_rng(0)
    rewarded = 0
    for episode in range(10):
        env.reset(seed=100 + episode)
        total, over = 0.0, False
        while not over:
            _, reward, terminated, truncated, _ = env.step(rng.uniform(-0.3, 0.3, 7))
            total += reward
            over = terminated or truncated
        rewarded += total > 0
    assert rewarded <= 3


@needs_rendering
def test_without_images_nothing_is_rendered_and_the_projected_rho_matches_the_rendered():
    with_images = ctco.make("visual_reacher", hz=50, seed=0)
    without = ctco.make("visual_reacher", hz=50, seed=0, images=False)
    a, _ = with_images.reset(seed=5)
    b, _ = without.reset(seed=5)
    assert a["image"].shape == (60, 80, 3) and a["image"].dtype == np.uint8
    assert a["proprio"].shape == (14,) and a["proprio"].dtype == np.float32
    assert b.shape == (14,)
    assert with_images.task.image_shape == (60, 80, 3) and without.task.image_shape is None
    np.testing.assert_allclose(a["proprio"], b, rtol=1e-6)
    servo = vr.VisualServo(with_images)
    gaps, same_reward = [], 0
    for _ in range(200):  # the servo approaches the bag: rho sweeps through the threshold
        action = servo.decide(a).actions[0]
        a, r_a, *_ = with_images.step(action)
        b, r_b, *_ = without.step(action)
        gaps.append(
            abs(
                without.task.projected_rho(without.physics)
                - with_images.task.rho(with_images.physics)
            )
        )
        same_reward += r_a == r_b
    assert without.task._renderer is None  # no OpenGL needed
    np.testing.assert_allclose(a["proprio"], b, rtol=1e-6)
    assert with_images.observation_space.contains(a)
    assert max(gaps) < 1e-3 and same_reward >= 198
    assert with_images.task.rho(with_images.physics) > vr.RHO_THRESHOLD  # it got there


def test_the_convex_hull_and_the_polygon_test():
    square = np.array([[0, 0], [2, 0], [2, 2], [0, 2], [1, 1], [1, 0.5]], float)
    hull = vr.convex_hull(square)
    assert sorted(map(tuple, hull)) == [(0, 0), (0, 2), (2, 0), (2, 2)]
    x, y = np.array([1.0, 3.0, 1.9, -0.1]), np.array([1.0, 1.0, 0.1, 1.0])
    np.testing.assert_array_equal(vr.inside_polygon(hull, x, y), [True, False, True, False])
    np.testing.assert_array_equal(vr.inside_polygon(hull[::-1], x, y), [True, False, True, False])


def test_bad_options_name_the_value_and_the_range():
    with pytest.raises(ValueError, match=r"max_speed must be in \(0, 2.175\] rad/s, got 5"):
        ctco.make("visual_reacher", max_speed=5)
    with pytest.raises(ValueError, match="rho_threshold must be in"):
        ctco.make("visual_reacher", rho_threshold=0.2)


TINY_IMAGE_AGENT = {
    "hidden": (16, 16),
    "batch_size": 4,
    "replay_size": 500,
    "encoder_channels": 4,
    "encoder_layers": 2,
    "update_rate": 5.0,
}


@needs_rendering
def test_ctco_learns_from_images_end_to_end_alone_and_in_a_population():
    from ctco.agents import CTCO

    alone = CTCO("visual_reacher", hz=25, seeds=[0], **TINY_IMAGE_AGENT)
    pair = CTCO("visual_reacher", hz=25, seeds=[0, 1], **TINY_IMAGE_AGENT)
    results = [agent.learn(8.0, eval_every=None, progress=False) for agent in (alone, pair)]
    for agent, result in zip((alone, pair), results, strict=True):
        assert np.all(agent.updates > 15)
        episodes = np.array([np.sum(result.episodes["seed"] == s) for s in agent.seeds])
        # every image is stored once: one per decision plus the first of each episode
        np.testing.assert_array_equal(agent.replay.frames_written, agent.replay.size + episodes)
        # one uint8 frame and the rest of the row (the original code kept two float64 copies,
        # 230 kB per row)
        assert agent.replay.nbytes_per_row < 60 * 80 * 3 + 300
    # seed 0 sees the same run whether or not another seed trains beside it (to float32
    # rounding of the batched policy: a few pixels differ by one level)
    rows = alone.replay.size[0]
    a, b = (agent.replay.frames[0, :rows].astype(int) for agent in (alone, pair))
    assert np.abs(a - b).max() <= 1 and np.mean(a != b) < 1e-4
    np.testing.assert_allclose(
        pair.replay.data["omega"][0, :rows], alone.replay.data["omega"][0, :rows], atol=1e-4
    )
    obs, _ = alone.envs[0].reset(seed=3)
    decision = alone.predict_option(obs)
    assert decision.actions.shape[1] == 7 and np.all(np.abs(decision.actions) <= 0.3 + 1e-9)


@needs_rendering
def test_dac_refuses_images_with_a_clear_message():
    from ctco.agents import DAC

    with pytest.raises(
        ValueError, match=r"dac does not learn from images .* use ctco, sac or figar"
    ):
        DAC("visual_reacher", hz=25, seed=0)


@needs_rendering
def test_sac_learns_from_images_end_to_end():
    from ctco.agents import SAC

    agent = SAC("visual_reacher", hz=25, seed=0, **TINY_IMAGE_AGENT)
    agent.learn(8.0, eval_every=None, progress=False)
    assert agent.updates[0] > 20 and agent.replay.frames_written[0] == agent.replay.size[0] + 1
