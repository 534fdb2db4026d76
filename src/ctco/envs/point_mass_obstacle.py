"""Point-Mass-with-Obstacle (thesis 5.1.3 and 5.3), written for ctco.

The thesis gives the rules but not the geometry or the gains; the authors' code has no such task.
Our choices (see docs/tasks.md for the reasoning and the checks behind them):

- Arena: dm_control's point-mass arena, positions in [-0.29, 0.29] m on both axes.
- The action is the desired position (x, y) in metres, in the arena. A PID controller (MuJoCo's
  ``mujoco.pid`` actuator plugin, running at the physics rate, derivative on the measured
  velocity) drives the mass towards the accepted setpoint: kp = 10 N/m, kd = 1 N s/m, ki = 0.
  The plane has no gravity along the slide joints and no friction but the joints' damping, so a
  PD has no steady-state error; ki stays 0 by default because an integral state would be hidden
  from the agent (with ki > 0 the integral is appended to the observation).
- The 4 cm rule: a desired position more than 4 cm from the mass (at the start of the base step)
  is not executed, the controller keeps its previous setpoint, and the step costs a reward rate
  of -0.2.
- The obstacle: a wall 4 cm thick and 30 cm long across the x = 0 line, between the start region
  and the goal; only the mass collides with it.
- The goal: fixed at (0.2, 0); the sparse reward rate is 1 while the mass is within 3 cm of it.
- The start: x in [-0.2, -0.15], y in [-0.05, 0.05], at rest, setpoint at the start position.
- Episodes last 20 s, like ``point_mass``.

Observation: position (2), velocity (2), the controller's setpoint (2), [the PID integral (2)].
"""

from __future__ import annotations

import collections
from typing import Any

import numpy as np
from dm_control.mujoco import Physics
from dm_control.rl import control
from dm_control.suite import base

ARENA_HALF_WIDTH = 0.29
MAX_LEAD = 0.04
"""A desired position further than this from the mass (metres) is not executed."""
REJECTION_RATE = -0.2
"""Reward rate of a base step whose desired position was not executed."""
GOAL = (0.2, 0.0)
GOAL_RADIUS = 0.03
OBSTACLE_CENTRE = (0.0, 0.0)
OBSTACLE_HALF_SIZE = (0.02, 0.15)
START_X = (-0.2, -0.15)
START_Y = (-0.05, 0.05)
MASS_RADIUS = 0.01
DEFAULT_GAINS = (10.0, 0.0, 1.0)
"""PID gains (kp [N/m], ki [N/(m s)], kd [N s/m]). With the joints' damping of 1 N s/m and the
0.3 kg mass, kp = 10 and kd = 1 give a damping ratio of 0.58, a settling time near 1 s, and a
speed of about 0.15 m/s when the setpoint leads the mass by 3 cm."""
MAX_FORCE = 1.0


def model_xml(gains: tuple[float, float, float] = DEFAULT_GAINS) -> str:
    """MJCF of the arena, obstacle, goal marker, mass and its two PID-controlled slide joints."""
    kp, ki, kd = gains
    actdim = 1 if ki != 0.0 else 0
    pid = "".join(
        f'<instance name="pid_{axis}"><config key="kp" value="{kp!r}"/>'
        f'<config key="ki" value="{ki!r}"/><config key="kd" value="{kd!r}"/></instance>'
        for axis in "xy"
    )
    actuators = "".join(
        f'<plugin name="pid_{axis}" joint="root_{axis}" plugin="mujoco.pid" '
        f'instance="pid_{axis}" actdim="{actdim}" ctrllimited="true" '
        f'ctrlrange="{-ARENA_HALF_WIDTH} {ARENA_HALF_WIDTH}" forcelimited="true" '
        f'forcerange="{-MAX_FORCE} {MAX_FORCE}"/>'
        for axis in "xy"
    )
    ox, oy = OBSTACLE_CENTRE
    hx, hy = OBSTACLE_HALF_SIZE
    gx, gy = GOAL
    w = ARENA_HALF_WIDTH
    return f"""
<mujoco model="point mass with obstacle">
  <option timestep="0.002"/>
  <extension><plugin plugin="mujoco.pid">{pid}</plugin></extension>
  <default>
    <joint type="slide" limited="true" range="{-w} {w}" damping="1"/>
    <geom contype="0" conaffinity="0"/>
  </default>
  <worldbody>
    <light name="light" pos="0 0 1"/>
    <camera name="fixed" pos="0 0 .75" quat="1 0 0 0"/>
    <geom name="ground" type="plane" size=".3 .3 .1" rgba=".2 .3 .4 1"/>
    <geom name="obstacle" type="box" pos="{ox} {oy} .02" size="{hx} {hy} .02"
          contype="1" conaffinity="1" rgba=".7 .3 .3 1"/>
    <site name="goal" type="cylinder" pos="{gx} {gy} 0" size="{GOAL_RADIUS} .001"
          rgba=".3 .8 .3 .6"/>
    <body name="pointmass" pos="0 0 {MASS_RADIUS}">
      <joint name="root_x" axis="1 0 0"/>
      <joint name="root_y" axis="0 1 0"/>
      <geom name="pointmass" type="sphere" size="{MASS_RADIUS}" mass=".3"
            contype="1" conaffinity="1" rgba=".9 .6 .2 1"/>
    </body>
  </worldbody>
  <actuator>{actuators}</actuator>
</mujoco>
"""


class PointMassObstacle(base.Task):
    """Reach the goal behind the obstacle by commanding nearby desired positions.

    It measures each episode (`episode_measures`): ``rejected_share``, the share of its base
    steps whose desired position was not executed (penalized), and ``goal_share``, the share
    that ended with the mass at the goal: shares of task time (of the episode penalized, and
    at the goal), comparable between rates. The counts are the task's state beyond the
    physics (`extra_state`)."""

    EPISODE_MEASURES = ("rejected_share", "goal_share")

    def __init__(self, gains: tuple[float, float, float] = DEFAULT_GAINS, random: Any = None):
        super().__init__(random=random)
        self._integral = gains[1] != 0.0
        self.rejected = False
        """Whether the desired position of the latest base step was not executed."""
        self.counts = np.zeros(3, dtype=np.int64)
        """This episode's base steps: taken, rejected, ended at the goal."""

    def initialize_episode(self, physics: Physics) -> None:
        start = np.array([self.random.uniform(*START_X), self.random.uniform(*START_Y)])
        physics.data.qpos[:2] = start
        physics.data.qvel[:2] = 0.0
        physics.data.ctrl[:2] = start
        self.rejected = False
        super().initialize_episode(physics)  # calls after_step once: the counts start after it
        self.counts = np.zeros(3, dtype=np.int64)

    def before_step(self, action: Any, physics: Physics) -> None:
        desired = np.asarray(action, dtype=np.float64)
        self.rejected = bool(np.linalg.norm(desired - mass_position(physics)) > MAX_LEAD)
        if not self.rejected:
            physics.set_control(desired)

    def after_step(self, physics: Physics) -> None:
        super().after_step(physics)
        self.counts += (1, self.rejected, at_goal(physics))

    def episode_measures(self) -> dict[str, float]:
        """``rejected_share`` and ``goal_share`` of the episode so far (NaN before its first
        step)."""
        steps, rejected, goal = (int(c) for c in self.counts)
        if not steps:
            return {"rejected_share": float("nan"), "goal_share": float("nan")}
        return {"rejected_share": rejected / steps, "goal_share": goal / steps}

    def extra_state(self) -> np.ndarray:
        """``[steps, rejected steps, steps at the goal]`` of the episode so far."""
        return self.counts.astype(np.float64)

    def set_extra_state(self, physics: Physics, state: np.ndarray) -> None:
        """Restores `extra_state`; an empty state (saved before the measures existed) resumes
        with the counts at zero (its episode's measures count the later steps only)."""
        state = np.asarray(state, dtype=np.float64).ravel()
        if state.size not in (0, 3):
            raise ValueError(
                "point_mass_obstacle: a saved task state is [steps, rejected steps, steps at "
                f"the goal], got {state.size} numbers"
            )
        self.counts = state.astype(np.int64) if state.size else np.zeros(3, dtype=np.int64)

    def get_observation(self, physics: Physics) -> collections.OrderedDict[str, np.ndarray]:
        obs: collections.OrderedDict[str, np.ndarray] = collections.OrderedDict()
        obs["position"] = mass_position(physics)
        obs["velocity"] = physics.data.qvel[:2].copy()
        obs["setpoint"] = physics.data.ctrl[:2].copy()
        if self._integral:
            obs["integral"] = physics.data.act[:2].copy()
        return obs

    def get_reward(self, physics: Physics) -> float:
        return float(at_goal(physics)) + (REJECTION_RATE if self.rejected else 0.0)


def mass_position(physics: Physics) -> np.ndarray:
    """The mass's (x, y) position in metres."""
    return physics.data.qpos[:2].copy()


def at_goal(physics: Physics) -> bool:
    """Whether the mass is within `GOAL_RADIUS` of the goal (the sparse reward's region)."""
    return bool(np.linalg.norm(mass_position(physics) - np.asarray(GOAL)) < GOAL_RADIUS)


def point_mass_obstacle(
    random: Any, gains: tuple[float, float, float] = DEFAULT_GAINS
) -> tuple[Physics, control.Task]:
    """Physics and task of Point-Mass-with-Obstacle with the given PID gains."""
    if len(gains) != 3 or not all(np.isfinite(g) and g >= 0 for g in gains):
        raise ValueError(f"gains must be three finite numbers >= 0 (kp, ki, kd), got {gains!r}")
    physics = Physics.from_xml_string(model_xml(tuple(float(g) for g in gains)))  # type: ignore[arg-type]
    return physics, PointMassObstacle(gains=gains, random=random)
