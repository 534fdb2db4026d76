"""DeepMind Control Suite tasks used by the thesis (5.1.3): built as (physics, task) pairs.

Each builder loads the suite's own physics and task; `ControlTask` then sets the physics
timestep and steps them at the requested frequency. Nothing of dm_control's ``Environment``
(its control step or time limit) is used.

Each task with an open-loop fast path also has a ``*_rates(physics)`` builder: its reward, the
same formula dm_control evaluates per step, vectorized over a recorded `Trajectory` (tested
against dm_control's own ``get_reward`` on the same states); and a ``*_rate(physics)``
builder: the reward rate of the current state for `ControlTask.step`, dm_control's own
arithmetic in the same order on plain floats, without its named lookups and array wrappers
(about 5 us instead of 15-60 per step; equal to ``get_reward`` bit for bit, tested); and a
``*_observation(physics)`` builder: the flat observation dm_control's ``get_observation``
gives, read from the state without building its dict (about 1 us instead of 5-8).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np
from dm_control import suite
from dm_control.mujoco import Physics
from dm_control.rl import control
from dm_control.suite import cheetah
from dm_control.suite import point_mass as dm_point_mass
from dm_control.utils import rewards

from ctco.envs.open_loop import (
    AffinePoints,
    FloatArray,
    RewardRate,
    RewardRates,
    StateObservation,
    Trajectory,
)

CHEETAH_SETTLE_SECONDS = 2.0
"""dm_control lets the cheetah settle for 200 physics steps before an episode: 2 s at its native
0.01 s timestep. At a finer timestep 200 steps would be only 0.4 s and the cheetah would start
still falling; we keep the 2 s."""


class SettledCheetah(cheetah.Cheetah):
    """dm_control's ``cheetah/run`` with the settling time kept at 2 s at any physics timestep."""

    def initialize_episode(self, physics: Physics) -> None:
        super().initialize_episode(physics)  # random joint angles, then 200 physics steps
        remaining = round(CHEETAH_SETTLE_SECONDS / physics.timestep()) - 200
        if remaining > 0:
            physics.step(nstep=remaining)
            physics.data.time = 0.0


def load_suite_task(domain: str, task_name: str, random: Any) -> tuple[Physics, control.Task]:
    """Physics and task of a suite task, with the task's random stream ``random``."""
    env = suite.load(domain, task_name, task_kwargs={"random": random})
    return env.physics, env.task


def point_mass(random: Any) -> tuple[Physics, control.Task]:
    """``point_mass/easy``: a planar mass pushed towards a target at the centre."""
    return load_suite_task("point_mass", "easy", random)


DENSE_REACH_RADIUS = 0.3
"""point_mass_dense's reward rate falls linearly from 1 at the target to 0 at this distance (m)."""


class DensePointMass(dm_point_mass.PointMass):
    """``point_mass/easy`` with a dense reward: ``max(0, 1 - distance / 0.3 m)``.

    A sanity task for tests: dm_control's own reward is non-zero only within about 3 cm of
    the target, so learning it takes tens of task-minutes; this one is learned in a few.
    """

    def get_reward(self, physics: Physics) -> float:
        return max(0.0, 1.0 - float(physics.mass_to_target_dist()) / DENSE_REACH_RADIUS)


def point_mass_dense(random: Any) -> tuple[Physics, control.Task]:
    """``point_mass/easy`` physics with the dense reward of `DensePointMass`."""
    physics, _ = load_suite_task("point_mass", "easy", random)
    return physics, DensePointMass(randomize_gains=False, random=random)


TARGET_AREA = 0.2
"""point_mass_moving puts its target uniformly within +-0.2 m of the centre on each axis (the
arena's walls are at +-0.3 m)."""


RECOVERY_SECONDS = 1.0
"""The window after a jump of `MovingTargetPointMass.episode_measures` (s)."""


class MovingTargetPointMass(DensePointMass):
    """`DensePointMass` whose target starts at a random place and jumps to a new one at random
    times: intervals drawn from an exponential distribution of mean ``jump_every`` seconds
    (``inf``: it never jumps), in task time and from the task's random stream, one draw per
    jump in order, so that a seed gives the same jumps at every interaction frequency. The
    target moves at the end of the base step in which its time falls (the reward of that step
    is already the new target's); the observation holds the target's position.

    The target and the time of the next jump are the task's state beyond the physics
    (`extra_state`), saved with the env's state so that a resumed episode goes on exactly.

    It measures how an agent recovers (`episode_measures`): ``return_after_jump``, the mean
    over the episode's jumps of the return in the second after the target moved (the rewards
    of the base steps ending in ``[m, m + 1)`` s, ``m`` the end of the step in which it moved;
    rates times dt, so 1 is the most; jumps with less than a second of episode left are not
    counted; NaN without a counted jump).
    """

    EPISODE_MEASURES = ("return_after_jump",)

    def __init__(self, jump_every: float, random: Any = None) -> None:
        super().__init__(randomize_gains=False, random=random)
        self.jump_every = float(jump_every)
        self.target = np.zeros(2)
        self.next_jump = np.inf
        self.moved_at: list[float] = []
        """Task times (s) at which the target moved this episode (the start not counted)."""
        self.after_move: list[float] = []
        """The return so far in the second after each of ``moved_at``."""
        self.last_time = 0.0

    def initialize_episode(self, physics: Physics) -> None:
        super().initialize_episode(physics)  # the mass's random start
        self._move_target(physics, start=0.0)
        self.moved_at, self.after_move, self.last_time = [], [], 0.0

    def after_step(self, physics: Physics) -> None:
        super().after_step(physics)
        now = float(physics.data.time)
        if now >= self.next_jump:
            while now >= self.next_jump:
                self._move_target(physics, start=self.next_jump)
            self.moved_at.append(now)
            self.after_move.append(0.0)
        reward = self.get_reward(physics) * (now - self.last_time)
        for i, moved in enumerate(self.moved_at):
            if now < moved + RECOVERY_SECONDS - 1e-9:
                self.after_move[i] += reward
        self.last_time = now

    def episode_measures(self) -> dict[str, float]:
        """``return_after_jump`` of the episode so far (its counted jumps: class docstring)."""
        counted = [
            total
            for moved, total in zip(self.moved_at, self.after_move, strict=True)
            if self.last_time >= moved + RECOVERY_SECONDS - 1e-9
        ]
        return {"return_after_jump": float(np.mean(counted)) if counted else float("nan")}

    def _move_target(self, physics: Physics, start: float) -> None:
        self.target = self.random.uniform(-TARGET_AREA, TARGET_AREA, size=2)
        self.next_jump = (
            start + self.random.exponential(self.jump_every)
            if np.isfinite(self.jump_every)
            else np.inf
        )
        self._place_target(physics)

    def _place_target(self, physics: Physics) -> None:
        physics.named.model.geom_pos["target", :2] = self.target
        physics.forward()  # the target's geom_xpos, for rendering and mass_to_target

    def get_observation(self, physics: Physics) -> Any:
        obs = super().get_observation(physics)
        obs["target"] = self.target.copy()
        return obs

    def get_reward(self, physics: Physics) -> float:
        mass = physics.named.data.geom_xpos["pointmass", :2]
        return max(0.0, 1.0 - float(np.linalg.norm(self.target - mass)) / DENSE_REACH_RADIUS)

    def extra_state(self) -> np.ndarray:
        """``[target x, target y, time of the next jump, time of the last step, then a
        (time it moved, return after it) pair per move so far]``."""
        pairs = np.column_stack([self.moved_at, self.after_move]).ravel()
        return np.array([*self.target, self.next_jump, self.last_time, *pairs])

    def set_extra_state(self, physics: Physics, state: np.ndarray) -> None:
        """Restores `extra_state`; a state of three numbers (saved before the measure existed)
        resumes with no moves recorded (its episode's measure counts the later jumps only)."""
        state = np.asarray(state, dtype=np.float64)
        if state.size < 3 or (state.size > 3 and state.size % 2):
            raise ValueError(
                "point_mass_moving: a saved task state is [target x, target y, next jump, "
                f"last step's time, (moved at, return after) pairs...], got {state.size} numbers"
            )
        self.target, self.next_jump = state[:2].copy(), float(state[2])
        self.last_time = float(state[3]) if state.size > 3 else float(physics.data.time)
        pairs = state[4:].reshape(-1, 2)
        self.moved_at, self.after_move = pairs[:, 0].tolist(), pairs[:, 1].tolist()
        self._place_target(physics)


def point_mass_moving(random: Any, jump_every: float = 4.0) -> tuple[Physics, control.Task]:
    """``point_mass/easy`` physics with the jumping target of `MovingTargetPointMass`."""
    try:
        jump_every = float(jump_every)
    except (TypeError, ValueError):
        jump_every = float("nan")
    if not jump_every > 0:
        raise ValueError(
            f"point_mass_moving: jump_every must be > 0 seconds (inf: the target never jumps), "
            f"got {jump_every!r}"
        )
    physics, _ = load_suite_task("point_mass", "easy", random)
    return physics, MovingTargetPointMass(jump_every, random=random)


def cheetah_run(random: Any) -> tuple[Physics, control.Task]:
    """``cheetah/run``: a planar cheetah rewarded for running forward at 10 m/s."""
    physics, _ = load_suite_task("cheetah", "run", random)
    return physics, SettledCheetah(random=random)


def ball_in_cup(random: Any) -> tuple[Physics, control.Task]:
    """``ball_in_cup/catch``: swing a ball on a string into a cup; reward 1 while inside."""
    return load_suite_task("ball_in_cup", "catch", random)


# ------------------------------------------------------------- vectorized rewards (fast path)
def _mass_to_target_distance(physics: Physics) -> Callable[[Trajectory], FloatArray]:
    points = AffinePoints(physics.model.ptr, [("geom", "pointmass"), ("geom", "target")])

    def distance(trajectory: Trajectory) -> FloatArray:
        p = points(trajectory.qpos)
        return np.asarray(np.linalg.norm(p[:, 1] - p[:, 0], axis=-1))

    return distance


def point_mass_rates(physics: Physics) -> RewardRates:
    """``PointMass.get_reward``: near the target, times a small bonus for small controls."""
    distance = _mass_to_target_distance(physics)
    size = float(physics.named.model.geom_size["target", 0])

    def rates(trajectory: Trajectory) -> FloatArray:
        near = rewards.tolerance(distance(trajectory), bounds=(0, size), margin=size)
        control = rewards.tolerance(
            trajectory.ctrl, margin=1, value_at_margin=0, sigmoid="quadratic"
        ).mean(axis=1)
        return np.asarray(near * (control + 4) / 5)

    return rates


def point_mass_dense_rates(physics: Physics) -> RewardRates:
    """`DensePointMass.get_reward`: ``max(0, 1 - distance / 0.3 m)``."""
    distance = _mass_to_target_distance(physics)
    return lambda trajectory: np.maximum(0.0, 1.0 - distance(trajectory) / DENSE_REACH_RADIUS)


RUN_SPEED = 10.0
"""cheetah/run's target speed (m/s): the reward rises linearly from 0 at rest to 1 at it."""


def _torso_speed_column(physics: Physics) -> int:
    """The ``sensordata`` column of the torso subtree's forward speed (cheetah's reward)."""
    sensor = _index(physics, mujoco.mjtObj.mjOBJ_SENSOR, "torso_subtreelinvel")
    return int(physics.model.sensor_adr[sensor])


def cheetah_rates(physics: Physics) -> RewardRates:
    """``Cheetah.get_reward``: the torso subtree's forward speed, linear up to 10 m/s."""
    column = _torso_speed_column(physics)

    def rates(trajectory: Trajectory) -> FloatArray:
        speed = trajectory.sensordata[:, column]
        return np.asarray(
            rewards.tolerance(
                speed,
                bounds=(RUN_SPEED, float("inf")),
                margin=RUN_SPEED,
                value_at_margin=0,
                sigmoid="linear",
            )
        )

    return rates


def ball_in_cup_rates(physics: Physics) -> RewardRates:
    """``BallInCup.get_reward``: 1 while the ball is inside the cup (x and z), else 0."""
    points = AffinePoints(physics.model.ptr, [("site", "target"), ("body", "ball")])
    room = (
        physics.named.model.site_size["target", [0, 2]] - physics.named.model.geom_size["ball", 0]
    )

    def rates(trajectory: Trajectory) -> FloatArray:
        p = points(trajectory.qpos)
        ball_to_target = np.abs(p[:, 0, [0, 2]] - p[:, 1, [0, 2]])
        return np.all(ball_to_target < room, axis=1).astype(np.float64)

    return rates


# ------------------------------------------------------------------- one state's reward rate
_GAUSSIAN_SCALE = np.sqrt(-2.0 * np.log(0.1))
"""dm_control's gaussian tolerance at its default value 0.1 at the margin. Computed, as its
exponential below, with numpy's functions as dm_control does: numpy's own exp and log (SIMD
code on CPUs with AVX-512) differ from the math module's in the last bit for some inputs."""


def _index(physics: Physics, kind: mujoco.mjtObj, name: str) -> int:
    return int(mujoco.mj_name2id(physics.model.ptr, kind, name))


def _geom_distance(physics: Physics, a: str, b: str) -> Callable[[], float]:
    """The distance between two geoms' centres now: the square root of the summed squares of
    their offset (what dm_control's ``np.linalg.norm`` gives, bit for bit on the tested CPU)."""
    xpos = physics.data.geom_xpos  # a view: it follows the state
    i, j = (_index(physics, mujoco.mjtObj.mjOBJ_GEOM, name) for name in (a, b))

    def distance() -> float:
        dx, dy, dz = (xpos[j] - xpos[i]).tolist()
        return math.sqrt(dx * dx + dy * dy + dz * dz)

    return distance


def _gaussian(x: np.float64) -> float:
    """dm_control's gaussian sigmoid at ``x`` with numpy's scalar arithmetic, as it computes it."""
    return float(np.exp(-0.5 * (x * _GAUSSIAN_SCALE) ** 2))


def point_mass_rate(physics: Physics) -> RewardRate:
    """``PointMass.get_reward`` now: gaussian tolerance of the distance (1 within the target),
    times ``(4 + mean quadratic tolerance of the controls) / 5``."""
    distance = _geom_distance(physics, "pointmass", "target")
    size = float(physics.named.model.geom_size["target", 0])
    ctrl = physics.data.ctrl

    def rate() -> float:
        d = distance()
        near = 1.0 if d <= size else _gaussian(np.float64((d - size) / size))
        total = 0.0
        for u in ctrl.tolist():
            total += 1.0 if u == 0.0 else (1.0 - u * u if abs(u) < 1.0 else 0.0)
        return near * ((total / len(ctrl) + 4) / 5)

    return rate


def point_mass_dense_rate(physics: Physics) -> RewardRate:
    """`DensePointMass.get_reward` now: ``max(0, 1 - distance / 0.3 m)``."""
    distance = _geom_distance(physics, "pointmass", "target")
    return lambda: max(0.0, 1.0 - distance() / DENSE_REACH_RADIUS)


def cheetah_rate(physics: Physics) -> RewardRate:
    """``Cheetah.get_reward`` now: the torso subtree's forward speed, linear up to 10 m/s."""
    column = _torso_speed_column(physics)
    sensordata = physics.data.sensordata

    def rate() -> float:
        speed = float(sensordata[column])
        if speed >= RUN_SPEED:
            return 1.0
        below = (RUN_SPEED - speed) / RUN_SPEED
        return 1.0 - below if abs(below) < 1.0 else 0.0

    return rate


def ball_in_cup_rate(physics: Physics) -> RewardRate:
    """``BallInCup.get_reward`` now: 1 while the ball is inside the cup (x and z), else 0."""
    target = _index(physics, mujoco.mjtObj.mjOBJ_SITE, "target")
    ball = _index(physics, mujoco.mjtObj.mjOBJ_BODY, "ball")
    site_xpos, xpos = physics.data.site_xpos, physics.data.xpos
    room = (
        physics.named.model.site_size["target", [0, 2]] - physics.named.model.geom_size["ball", 0]
    ).tolist()

    def rate() -> float:
        tx, _, tz = site_xpos[target].tolist()
        bx, _, bz = xpos[ball].tolist()
        return float(abs(tx - bx) < room[0] and abs(tz - bz) < room[1])

    return rate


# ---------------------------------------------------- observations of the state (lean step)
def position_velocity_observation(physics: Physics) -> StateObservation:
    """``get_observation`` of point_mass and ball_in_cup flattened: ``position`` (qpos), then
    ``velocity`` (qvel)."""
    qpos, qvel = physics.data.qpos, physics.data.qvel  # views: they follow the state
    return lambda: np.concatenate((qpos, qvel))


def cheetah_observation(physics: Physics) -> StateObservation:
    """``get_observation`` of cheetah flattened: ``position`` without the horizontal position
    (qpos[1:]), then ``velocity`` (qvel)."""
    position, qvel = physics.data.qpos[1:], physics.data.qvel
    return lambda: np.concatenate((position, qvel))
