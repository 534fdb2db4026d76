"""The robot boundary: the five calls a real arm's driver implements for ctco.

A `Robot` reads the joint state and the wrist image, holds a joint-velocity command, stops,
and moves to a reset pose. Everything above it (the task, the safety layer, the real-time
runner) is the same for the simulated arm process (`ctco.robot.sim_arm`) and for a real arm;
see docs/realtime.md for how a Franka driver plugs in.

Every command passes the `SafetyLayer` on the workstation before it leaves: NaN or malformed
commands become a stop, speeds are clipped to the joint velocity limit, and the visual
reacher's `Guard` (joint limits, the TCP's safety box) is applied with the arm's own
kinematics. The robot side keeps its own watchdog: a command older than its timeout stops the
arm, so a dead agent process cannot leave it moving.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from ctco.envs.visual_reacher import JOINT_LIMITS, Guard, model_xml

JOINTS = 7


class RobotError(RuntimeError):
    """The robot failed, refused a request or stopped answering."""


@dataclass(frozen=True)
class ArmState:
    """What the arm reports at one instant.

    Attributes:
        time: the robot's clock (s).
        positions: joint positions (rad), shape (7,).
        velocities: joint velocities (rad/s), shape (7,).
        image: the wrist camera's RGB image (uint8, 60 x 80 x 3), or None when not asked for.
    """

    time: float
    positions: np.ndarray
    velocities: np.ndarray
    image: np.ndarray | None = None


class Robot(ABC):
    """A 7-DoF arm in joint-velocity mode, as the task sees it."""

    @abstractmethod
    def read(self, image: bool = True) -> ArmState:
        """The latest joint state (and wrist image when ``image``)."""

    @abstractmethod
    def command(self, velocities: np.ndarray) -> None:
        """Joint velocities (rad/s) to hold until the next command or the robot's timeout."""

    @abstractmethod
    def stop(self) -> None:
        """Zero velocity now."""

    @abstractmethod
    def reset(self, pose: Sequence[float], seed: int | None = None) -> ArmState:
        """Moves to ``pose`` (rad) and returns there; a simulated arm also places the target
        from ``seed``. Blocks until the arm is at rest."""

    def close(self) -> None:  # noqa: B027  (optional)
        """Releases the connection (the arm is stopped first)."""

    def __enter__(self) -> Robot:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class SafetyLayer:
    """What every command passes before it reaches a `Robot`.

    A command that is not 7 finite numbers, or a measured state that is not, becomes zero
    velocity (and is counted in ``rejected``); the rest are clipped to ``[-max_speed,
    max_speed]`` and edited by the visual reacher's `Guard` on a kinematic model of the arm
    set to the measured joint positions. The guard looks ``max(dt, horizon)`` ahead: a command
    is held until the next one or the robot's watchdog (0.1 s), which can be longer than
    ``dt``.
    """

    def __init__(self, max_speed: float, dt: float, horizon: float = 0.1) -> None:
        if not max_speed > 0.0:
            raise ValueError(f"max_speed must be > 0 rad/s, got {max_speed!r}")
        self.max_speed = float(max_speed)
        self.model = mujoco.MjModel.from_xml_string(model_xml())
        self.data = mujoco.MjData(self.model)
        self.guard = Guard(self.model, max(dt, horizon), self.max_speed)
        self.rejected = 0

    def __call__(self, state: ArmState, command: Any) -> np.ndarray:
        v = finite_command(command)
        if v is None or finite_command(state.positions) is None:
            self.rejected += 1
            return np.zeros(JOINTS)
        v = np.clip(v, -self.max_speed, self.max_speed)
        self.data.qpos[:JOINTS] = np.clip(
            state.positions, [lo for lo, _ in JOINT_LIMITS], [hi for _, hi in JOINT_LIMITS]
        )
        mujoco.mj_fwdPosition(self.model, self.data)
        return self.guard(self.data, v)


def finite_command(velocities: Any) -> np.ndarray | None:
    """``velocities`` as 7 finite floats, or None when they are anything else."""
    try:
        v = np.asarray(velocities, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    return v if v.shape == (JOINTS,) and np.isfinite(v).all() else None


def check_command(velocities: Any, limit: float) -> np.ndarray:
    """The robot side's own check: 7 finite numbers clipped to ``limit``, else a stop."""
    v = finite_command(velocities)
    return np.zeros(JOINTS) if v is None else np.clip(v, -limit, limit)
