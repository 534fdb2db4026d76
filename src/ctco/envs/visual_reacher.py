"""The visual reacher (thesis 5.1.3, 5.4): a Panda-like 7-DoF arm reaches a red bag from images.

Written for ctco from primitive shapes; nothing is taken from another model. The arm has the
Franka Panda's published kinematics (Craig's modified DH parameters from Franka's
documentation), joint limits and approximate link masses, with velocity actuators (gains ``KV``,
Panda torque limits) and gravity compensation, like the real arm in its joint-velocity mode.

- Scene: a table top at z = 0 under the arm's base; a red bag (a 12 x 12 x 3 cm box, no
  collision) placed uniformly at random in x in [0.4, 0.6], y in [-0.15, 0.15] before each
  episode; a camera on the hand looking along the gripper axis, 80 x 60 RGB, rendered
  offscreen (EGL or OSMesa) without shadows or multisampling (they cost 30x in software GL).
  The arm's own geoms are in group 1, which the wrist camera does not draw.
- Action: 7 joint velocities (rad/s) in [-max_speed, max_speed] (0.3, thesis; 0.2 in the
  original code). Two guards edit the command before it reaches the actuators:
  a joint at its limit does not move further out, and the tool centre point (TCP) stays in
  the safety box (30 x 50 x 30 cm): with the TCP Jacobian ``J`` the TCP after the base step is
  predicted as ``p + J q_dot dt``, and the Cartesian velocity that would carry it out through a
  face is removed, ``q_dot -= pinv(J) v_out``; outside the box (numerically) the velocity
  towards it is put back in.
- Observation: a gymnasium Dict (`ControlTask` builds it from ``image_shape``): ``"image"``,
  the latest wrist image (60 x 80 x 3, uint8), and ``"proprio"``, the 7 joint positions and
  the 7 joint velocities (float32). ``images=False`` drops the image (a fast mode for tests):
  the 14 numbers alone, a flat vector.
- Reward rate: 1 while ``rho(s) >= threshold`` (0.0125, thesis), else 0, where
  ``rho = sum over red pixels of (1/2 - |x|)(1/2 - |y|) / (W H)`` with ``x, y`` the pixel
  centre in [-1/2, 1/2] (thesis 5.1.3): an all-red image gives 1/16. ``images=False`` (a fast
  mode that needs no OpenGL) renders nothing: the image leaves the observation and rho is
  computed from the bag's outline projected through the camera (the pixels whose centres lie in
  the convex hull of its eight projected corners: the arm is never drawn, so nothing occludes
  it); it is within 0.001 of the rendered rho (tested).
- Episodes last 8 s and start from a fixed joint pose.
"""

from __future__ import annotations

import collections
import os
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from dm_control.mujoco import Physics
from dm_control.suite import base

# Franka Panda, Craig's modified DH: (a_{i-1} [m], d_i [m], alpha_{i-1} [rad]) per joint.
PANDA_DH = (
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -np.pi / 2),
    (0.0, 0.316, np.pi / 2),
    (0.0825, 0.0, np.pi / 2),
    (-0.0825, 0.384, -np.pi / 2),
    (0.0, 0.0, np.pi / 2),
    (0.088, 0.0, np.pi / 2),
)
FLANGE_OFFSET = 0.107
"""Flange along joint 7's axis (m)."""
TCP_OFFSET = 0.1034
"""Tool centre point along the hand's axis from the flange (m), between the fingertips."""
JOINT_LIMITS = (
    (-2.8973, 2.8973),
    (-1.7628, 1.7628),
    (-2.8973, 2.8973),
    (-3.0718, -0.0698),
    (-2.8973, 2.8973),
    (-0.0175, 3.7525),
    (-2.8973, 2.8973),
)
VELOCITY_LIMITS = (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)
TORQUE_LIMITS = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
LINK_MASSES = (4.97, 0.65, 3.23, 3.59, 1.23, 1.67, 0.74)
"""kg, rounded from franka_ros' published inertial parameters; the hand weighs 0.73 kg."""
HAND_MASS = 0.73
START_POSE = (0.0, 0.0, 0.0, -1.9, 0.0, 1.9, 0.785)
"""The TCP 56 cm in front of the base and 39 cm above the table, the camera looking down."""

IMAGE_HEIGHT, IMAGE_WIDTH = 60, 80
BAG_HALF_SIZE = (0.06, 0.06, 0.015)
BAG_X, BAG_Y = (0.4, 0.6), (-0.15, 0.15)
SAFETY_BOX = ((0.35, 0.65), (-0.25, 0.25), (0.25, 0.55))
"""TCP bounds (m): 30 x 50 x 30 cm above the bag's area (thesis)."""
RHO_THRESHOLD = 0.0125
KV = (200.0, 200.0, 200.0, 200.0, 60.0, 60.0, 60.0)
"""Velocity actuator gains (N m s / rad). The wrist's are lower: with its 12 N m torque limit
a gain of 200 saturates and makes the light last joint chatter (median tracking error 0.1 rad/s
under random commands at 25 Hz; 0.005 with 60)."""


@dataclass(frozen=True)
class ReacherOptions:
    """What `visual_reacher` can be built with (``ctco.make("visual_reacher", **options)``)."""

    images: bool = True
    max_speed: float = 0.3
    rho_threshold: float = RHO_THRESHOLD
    fovy: float = 58.0

    def __post_init__(self) -> None:
        if not 0.0 < self.max_speed <= min(VELOCITY_LIMITS):
            raise ValueError(
                f"max_speed must be in (0, {min(VELOCITY_LIMITS)}] rad/s, got {self.max_speed!r}"
            )
        if not 0.0 < self.rho_threshold <= 0.0625:
            raise ValueError(
                f"rho_threshold must be in (0, 0.0625] (1/16: an all-red image), "
                f"got {self.rho_threshold!r}"
            )
        if not 10.0 <= self.fovy <= 120.0:
            raise ValueError(f"fovy must be in [10, 120] degrees, got {self.fovy!r}")


def _rx_quat(alpha: float) -> str:
    return f"{np.cos(alpha / 2):.12g} {np.sin(alpha / 2):.12g} 0 0"


def model_xml(fovy: float = 58.0) -> str:
    """MJCF of the table, the bag, the arm (modified-DH frames) with its hand and camera."""
    links = []
    for i, ((a, d, alpha), (low, high), mass, torque) in enumerate(
        zip(PANDA_DH, JOINT_LIMITS, LINK_MASSES, TORQUE_LIMITS, strict=True), start=1
    ):
        pos = f"{a:.12g} {-d * np.sin(alpha):.12g} {d * np.cos(alpha):.12g}"
        links.append(
            f'<body name="link{i}" pos="{pos}" quat="{_rx_quat(alpha)}" gravcomp="1">'
            f'<joint name="joint{i}" range="{low} {high}" actuatorfrcrange="{-torque} {torque}"/>'
            f'<inertial pos="0 0 0" mass="{mass}" diaginertia="{0.02 * mass:.4g} '
            f'{0.02 * mass:.4g} {0.01 * mass:.4g}"/>'
            f'<geom type="capsule" fromto="0 0 -0.06 0 0 0.06" size="0.055"/>'
        )
    hand = (
        f'<body name="hand" pos="0 0 {FLANGE_OFFSET}" quat="0.9238795 0 0 -0.3826834" '
        'gravcomp="1">'
        f'<inertial pos="0 0 0.03" mass="{HAND_MASS}" diaginertia="0.003 0.003 0.002"/>'
        '<geom type="box" size="0.02 0.1 0.03" pos="0 0 0.03"/>'
        '<geom type="box" size="0.01 0.01 0.025" pos="0 0.03 0.08"/>'
        '<geom type="box" size="0.01 0.01 0.025" pos="0 -0.03 0.08"/>'
        f'<site name="tcp" pos="0 0 {TCP_OFFSET}" size="0.005"/>'
        f'<camera name="wrist" pos="0.06 0 0.02" quat="0 1 0 0" fovy="{fovy}"/>'
        "</body>"
    )
    chain = "".join(links) + hand + "</body>" * len(links)
    actuators = "".join(
        f'<velocity name="v{i}" joint="joint{i}" kv="{kv}" ctrlrange="-3 3"/>'
        for i, kv in enumerate(KV, start=1)
    )
    bx, by, bz = BAG_HALF_SIZE
    return f"""
<mujoco model="visual reacher">
  <compiler angle="radian"/>
  <option timestep="0.002" integrator="implicitfast"/>
  <visual>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient=".4 .4 .4" diffuse=".3 .3 .3" specular="0 0 0"/>
    <global offwidth="{IMAGE_WIDTH}" offheight="{IMAGE_HEIGHT}"/>
  </visual>
  <default>
    <joint type="hinge" axis="0 0 1" limited="true" damping="1" armature="0.1"/>
    <geom contype="0" conaffinity="0" group="1" rgba=".9 .9 .9 1"/>
  </default>
  <worldbody>
    <light name="top" pos="0.5 0 2" dir="0 0 -1" castshadow="false" diffuse=".6 .6 .6"/>
    <geom name="table" type="box" pos="0.5 0 -0.02" size="0.6 0.6 0.02" group="0"
          rgba=".55 .5 .45 1"/>
    <body name="bag" mocap="true" pos="0.5 0 {bz}">
      <geom name="bag" type="box" size="{bx} {by} {bz}" group="0" rgba=".85 .05 .05 1"/>
    </body>
    <body name="base" pos="0 0 0">
      <geom type="cylinder" size="0.06 0.03" pos="0 0 0.03"/>
      {chain}
    </body>
  </worldbody>
  <actuator>{actuators}</actuator>
</mujoco>
"""


def red_mask(image: np.ndarray) -> np.ndarray:
    """Pixels that count as the bag: ``r > 90``, ``r > 2 g`` and ``r > 2 b``."""
    rgb = image.astype(np.int32)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return (r > 90) & (r > 2 * g) & (r > 2 * b)


def rho_weights(height: int = IMAGE_HEIGHT, width: int = IMAGE_WIDTH) -> np.ndarray:
    """``(1/2 - |x|)(1/2 - |y|) / (W H)`` at every pixel centre ``(x, y)`` in [-1/2, 1/2]."""
    x = (np.arange(width) + 0.5) / width - 0.5
    y = (np.arange(height) + 0.5) / height - 0.5
    return np.outer(0.5 - np.abs(y), 0.5 - np.abs(x)) / (width * height)


def convex_hull(points: np.ndarray) -> np.ndarray:
    """The convex hull of 2-D ``points``, its vertices in order (Andrew's monotone chain)."""
    pts = sorted(map(tuple, points))

    def turn(o: tuple[float, ...], a: tuple[float, ...], b: tuple[float, ...]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    chains: list[list[tuple[float, ...]]] = [[], []]
    for chain, ordered in zip(chains, (pts, pts[::-1]), strict=True):
        for p in ordered:
            while len(chain) >= 2 and turn(chain[-2], chain[-1], p) <= 0:
                chain.pop()
            chain.append(p)
    return np.array(chains[0][:-1] + chains[1][:-1])


def inside_polygon(polygon: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Whether the points ``(x, y)`` lie in the convex ``polygon`` (vertices in order)."""
    sides = [
        (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])
        for a, b in zip(polygon, np.roll(polygon, -1, axis=0), strict=True)
    ]
    return np.all(np.array(sides) >= 0, axis=0) | np.all(np.array(sides) <= 0, axis=0)


def rho(image: np.ndarray, weights: np.ndarray | None = None) -> float:
    """The thesis' centredness of the red pixels (5.1.3); 1/16 for an all-red image."""
    w = rho_weights(*image.shape[:2]) if weights is None else weights
    return float(np.sum(w[red_mask(image)]))


class Guard:
    """Edits joint-velocity commands so that joints stay in their limits and the TCP in the
    safety box, for a command held for ``dt`` seconds; the result is scaled down as a whole
    (its direction kept) where a correction took a joint over ``max_speed``."""

    def __init__(self, model: Any, dt: float, max_speed: float = 0.3, margin: float = 0.005):
        self.model, self.dt, self.max_speed, self.margin = model, dt, max_speed, margin
        self.tcp = model.site("tcp").id
        self.low = np.array([b[0] for b in SAFETY_BOX]) + margin
        self.high = np.array([b[1] for b in SAFETY_BOX]) - margin
        self.joint_low = np.array([lim[0] for lim in JOINT_LIMITS])
        self.joint_high = np.array([lim[1] for lim in JOINT_LIMITS])

    def jacobian(self, data: Any) -> np.ndarray:
        """(3, 7) translational Jacobian of the TCP."""
        jacp = np.zeros((3, self.model.nv))
        mujoco.mj_jacSite(self.model, data, jacp, None, self.tcp)
        return jacp[:, :7]

    def __call__(self, data: Any, command: np.ndarray) -> np.ndarray:
        q = data.qpos[:7]
        v = np.array(command, dtype=np.float64)
        reach = v * self.dt
        locked = ((q + reach < self.joint_low + 0.01) & (v < 0)) | (
            (q + reach > self.joint_high - 0.01) & (v > 0)
        )
        v[locked] = 0.0
        jac = self.jacobian(data)
        p = data.site_xpos[self.tcp]
        cartesian = jac @ v
        ahead = p + cartesian * self.dt
        out = np.zeros(3)
        below, above = ahead < self.low, ahead > self.high
        # keep only what moves the TCP to the face's limit within dt
        out[below] = cartesian[below] - (self.low[below] - p[below]) / self.dt
        out[above] = cartesian[above] - (self.high[above] - p[above]) / self.dt
        if out.any():  # corrected by the joints that are free to move
            free = jac.copy()
            free[:, locked] = 0.0
            v = v - np.linalg.pinv(free) @ out
            v[locked] = 0.0
        return v / max(1.0, float(np.max(np.abs(v))) / self.max_speed)


def bag_mocap(physics: Physics) -> int:
    """The index of the bag's body among the model's mocap bodies."""
    return int(physics.model.body("bag").mocapid[0])


class VisualReacher(base.Task):
    """Reach the red bag: reward rate 1 while it is large and central in the wrist image."""

    def __init__(self, options: ReacherOptions, random: Any = None):
        super().__init__(random=random)
        self.options = options
        self.image_shape = (IMAGE_HEIGHT, IMAGE_WIDTH, 3) if options.images else None
        self._weights = rho_weights()
        self._renderer: mujoco.Renderer | None = None
        self._scene_option = mujoco.MjvOption()
        self._scene_option.geomgroup[1] = 0  # the arm is behind the camera: never draw it
        self.guard: Guard | None = None
        self.control_dt: float | None = None
        """The base step (s) the guard predicts over; `ControlTask` sets it."""
        self.image = np.zeros((IMAGE_HEIGHT, IMAGE_WIDTH, 3), np.uint8)
        self._image_state: bytes = b""

    # -------------------------------------------------------------------------- episode
    def initialize_episode(self, physics: Physics) -> None:
        physics.data.qpos[:7] = START_POSE
        physics.data.qvel[:] = 0.0
        physics.data.ctrl[:] = 0.0
        self.place_bag_at_start(physics)
        self._image_state = b""
        super().initialize_episode(physics)

    def place_bag_at_start(self, physics: Physics) -> None:
        """The bag anywhere in its area, uniformly."""
        start = (self.random.uniform(*BAG_X), self.random.uniform(*BAG_Y))
        physics.data.mocap_pos[bag_mocap(physics), :2] = start

    def action_spec(self, physics: Physics) -> Any:
        from dm_env import specs

        s = self.options.max_speed
        return specs.BoundedArray((7,), np.float64, -s, s, name="joint_velocities")

    def before_step(self, action: Any, physics: Physics) -> None:
        if self.guard is None:
            self.guard = Guard(
                physics.model.ptr, self.control_dt or physics.timestep(), self.options.max_speed
            )
        command = np.clip(
            np.asarray(action, dtype=np.float64), -self.options.max_speed, self.options.max_speed
        )
        physics.data.ctrl[:7] = self.guard(physics.data.ptr, command)

    # ------------------------------------------------------------------------ observation
    def render(self, physics: Physics) -> np.ndarray:
        """The wrist camera's 60 x 80 RGB image of the current state (uint8)."""
        if self._renderer is None:
            try:
                self._renderer = mujoco.Renderer(physics.model.ptr, IMAGE_HEIGHT, IMAGE_WIDTH)
            except Exception as error:  # mujoco raises its FatalError from deep inside GL
                raise RuntimeError(
                    "visual_reacher cannot render its wrist camera "
                    f"(MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}: {error}). It renders offscreen "
                    "with MUJOCO_GL=egl or osmesa (apt install libegl1 libgl1-mesa-dri, or "
                    "libosmesa6); set it before mujoco is first imported (importing ctco "
                    "first does that)."
                ) from error
        self._renderer.update_scene(physics.data.ptr, "wrist", self._scene_option)
        return self._renderer.render()

    def current_image(self, physics: Physics) -> np.ndarray:
        """The wrist image of the current state, rendered once per state (the observation and
        the reward of a step share it; a restored state renders anew)."""
        data = physics.data
        state = data.qpos.tobytes() + data.mocap_pos.tobytes() + np.float64(data.time).tobytes()
        if state != self._image_state:
            self.image = self.render(physics)
            self._image_state = state
        return self.image

    def get_observation(self, physics: Physics) -> collections.OrderedDict[str, np.ndarray]:
        obs: collections.OrderedDict[str, np.ndarray] = collections.OrderedDict()
        if self.options.images:
            obs["image"] = self.current_image(physics)
        obs["joint_positions"] = physics.data.qpos[:7].copy()
        obs["joint_velocities"] = physics.data.qvel[:7].copy()
        return obs

    def get_reward(self, physics: Physics) -> float:
        seen = self.rho(physics) if self.options.images else self.projected_rho(physics)
        return float(seen >= self.options.rho_threshold)

    def projected_rho(self, physics: Physics) -> float:
        """rho without rendering: the weights of the pixels inside the bag's projected outline."""
        model, data = physics.model.ptr, physics.data.ptr
        camera = model.camera("wrist").id
        rotation = data.cam_xmat[camera].reshape(3, 3)
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        corners = data.mocap_pos[bag_mocap(physics)] + signs * BAG_HALF_SIZE
        local = (corners - data.cam_xpos[camera]) @ rotation  # camera frame, looking along -z
        depth = -local[:, 2]
        if np.any(depth < 1e-3):
            return 0.0
        focal = 0.5 * IMAGE_HEIGHT / np.tan(np.radians(model.cam_fovy[camera]) / 2)
        column = IMAGE_WIDTH / 2 + focal * local[:, 0] / depth
        row = IMAGE_HEIGHT / 2 - focal * local[:, 1] / depth
        outline = convex_hull(np.stack([column, row], axis=1))
        rows, columns = np.mgrid[0:IMAGE_HEIGHT, 0:IMAGE_WIDTH] + 0.5
        return float(self._weights[inside_polygon(outline, columns, rows)].sum())

    def rho(self, physics: Physics) -> float:
        """rho of the current wrist image (rendered once per state, whether or not the
        observation holds it)."""
        return rho(self.current_image(physics), self._weights)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def reflected(value: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """``value`` folded into ``[low, high]`` by reflection at the bounds: where a point moving
    in a straight line from inside the box is after bouncing off its walls."""
    width = high - low
    folded = np.mod(value - low, 2.0 * width)
    return np.asarray(low + np.where(folded <= width, folded, 2.0 * width - folded))


class MovingBagReacher(VisualReacher):
    """`VisualReacher` whose bag glides over the table during the episode (thesis 6.1: "may
    fail in tracking the object if the object location is changed too fast").

    The bag starts where the static task puts it, then moves at ``bag_speed`` m/s in a random
    direction (one more draw from the task's stream; none at speed 0), bouncing off the edges
    of the area it is placed in (x in [0.4, 0.6], y in [-0.15, 0.15] m). Its position is a
    function of task time alone, ``reflected(start + velocity t)``, set at the end of every
    base step, so that a seed gives the same path at every interaction frequency. Start and
    velocity are the task's state beyond the physics (`extra_state`)."""

    def __init__(self, options: ReacherOptions, bag_speed: float, random: Any = None):
        super().__init__(options, random=random)
        self.bag_speed = float(bag_speed)
        self.start = np.zeros(2)
        self.velocity = np.zeros(2)

    def place_bag_at_start(self, physics: Physics) -> None:
        super().place_bag_at_start(physics)
        self.start = physics.data.mocap_pos[bag_mocap(physics), :2].copy()
        self.velocity = np.zeros(2)
        if self.bag_speed > 0:  # at 0 the task's stream stays the static task's
            angle = self.random.uniform(0.0, 2.0 * np.pi)
            self.velocity = self.bag_speed * np.array([np.cos(angle), np.sin(angle)])

    def after_step(self, physics: Physics) -> None:
        super().after_step(physics)
        self._place_bag(physics)

    def bag_position(self, time: float) -> np.ndarray:
        """The bag's (x, y) at ``time`` seconds into the episode."""
        low, high = np.array([BAG_X[0], BAG_Y[0]]), np.array([BAG_X[1], BAG_Y[1]])
        return reflected(self.start + self.velocity * time, low, high)

    def _place_bag(self, physics: Physics) -> None:
        physics.data.mocap_pos[bag_mocap(physics), :2] = self.bag_position(physics.data.time)
        mujoco.mj_kinematics(physics.model.ptr, physics.data.ptr)  # the bag's pose, for rendering

    def extra_state(self) -> np.ndarray:
        """``[start x, start y, velocity x, velocity y]``."""
        return np.array([*self.start, *self.velocity])

    def set_extra_state(self, physics: Physics, state: np.ndarray) -> None:
        self.start = np.array(state[:2], dtype=np.float64)
        self.velocity = np.array(state[2:4], dtype=np.float64)
        self._place_bag(physics)


def visual_reacher(random: Any, **options: Any) -> tuple[Physics, VisualReacher]:
    """Physics and task of the visual reacher."""
    opts = ReacherOptions(**options)
    return Physics.from_xml_string(model_xml(opts.fovy)), VisualReacher(opts, random=random)


MAX_BAG_SPEED = 0.5
"""m/s: about the tool centre point's top speed with every joint at the 0.3 rad/s limit."""


def visual_reacher_moving(
    random: Any, bag_speed: float = 0.05, **options: Any
) -> tuple[Physics, MovingBagReacher]:
    """Physics and task of the visual reacher with a moving bag (`MovingBagReacher`)."""
    try:
        speed = float(bag_speed)
    except (TypeError, ValueError):
        speed = float("nan")
    if not 0.0 <= speed <= MAX_BAG_SPEED:
        raise ValueError(
            f"visual_reacher_moving: bag_speed must be in [0, {MAX_BAG_SPEED}] m/s "
            f"(0: the bag stays put), got {bag_speed!r}"
        )
    physics, static = visual_reacher(random, **options)
    return physics, MovingBagReacher(static.options, speed, random=random)


class VisualServo:
    """A scripted visual servo: centre the red pixels in the wrist image and move the camera
    towards the bag, keeping its orientation. It reads only the image and the arm's own
    kinematics (the Jacobian a real arm's driver gives), never the bag's position.

    ``decide(observation)`` returns one base step's joint velocities (a `Decision`)."""

    def __init__(self, env: Any, gain: float = 0.6, approach: float = 0.12):
        self.env, self.gain, self.approach = env, gain, approach
        self.model, self.data = env.physics.model.ptr, env.physics.data.ptr
        self.tcp = self.model.site("tcp").id
        self.camera = self.model.camera("wrist").id

    def joint_velocities(self, image: np.ndarray) -> np.ndarray:
        mask = red_mask(image)
        height, width = mask.shape
        if not mask.any():
            return np.zeros(7)
        rows, cols = np.nonzero(mask)
        right = (cols.mean() + 0.5) / width - 0.5
        up = 0.5 - (rows.mean() + 0.5) / height
        centred = max(0.0, 1.0 - 4.0 * np.hypot(right, up))
        # camera frame: x right, y up, looking along -z
        v_camera = np.array([self.gain * right, self.gain * up, -self.approach * centred])
        v_world = self.data.cam_xmat[self.camera].reshape(3, 3) @ v_camera
        jacp, jacr = np.zeros((3, self.model.nv)), np.zeros((3, self.model.nv))
        mujoco.mj_jacSite(self.model, self.data, jacp, jacr, self.tcp)
        jac = np.vstack([jacp[:, :7], jacr[:, :7]])
        return np.linalg.pinv(jac) @ np.concatenate([v_world, np.zeros(3)])

    def reset(self) -> None:
        """No memory: nothing to forget."""

    def decide(self, observation: np.ndarray) -> Any:
        from ctco.core.decision import Decision

        image = self.env.task.current_image(self.env.physics)
        limit = self.env.task.options.max_speed
        action = np.clip(self.joint_velocities(image), -limit, limit)
        return Decision(action[None, :], self.env.dt, action)
