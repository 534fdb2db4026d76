"""The visual reacher on a `Robot`: the same task as ``ctco.make("visual_reacher")``, in real time.

Observation (the wrist image, 7 joint positions, 7 joint velocities, flattened in that order),
reward rate (1 while ``rho(image) >= rho_threshold``), 8-second episodes from the fixed start
pose: all as in the simulated task, so an agent built on ``make("visual_reacher", hz=...)``
acts here unchanged. Every command passes the `SafetyLayer`; the arm is stopped when an
episode ends. On a robot the reward comes from the camera, so images are always on.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ctco.core.timing import dt_from_hz, whole_steps
from ctco.envs import task_spec
from ctco.envs.visual_reacher import (
    RHO_THRESHOLD,
    START_POSE,
    rho,
    rho_weights,
)
from ctco.robot.boundary import ArmState, Robot, RobotError, SafetyLayer


class RobotReacher:
    """A `ctco.training.pacing.RealTimeTask`: `send` commands the arm, `receive` reads it a
    cycle later."""

    def __init__(
        self,
        robot: Robot,
        hz: float,
        max_speed: float = 0.3,
        rho_threshold: float = RHO_THRESHOLD,
    ) -> None:
        self.robot = robot
        self.hz = float(hz)
        self.dt = dt_from_hz(hz)
        self.episode_steps = whole_steps(
            task_spec("visual_reacher").episode_seconds, self.dt, what="the episode"
        )
        self.rho_threshold = float(rho_threshold)
        self.safety = SafetyLayer(max_speed, self.dt)
        self._weights = rho_weights()
        self._state: ArmState | None = None
        self._steps = 0

    def reset(self, seed: int | None = None) -> np.ndarray:
        """Stops the arm, moves it to the start pose (a simulated arm also places the bag)."""
        self.robot.stop()
        self.robot.reset(START_POSE, seed)
        self._steps = 0
        return self._observe()

    def send(self, action: np.ndarray) -> None:
        if self._state is None:
            raise RuntimeError("reset() comes before send()")
        self.robot.command(self.safety(self._state, action))

    def receive(self) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs = self._observe()
        assert self._state is not None and self._state.image is not None
        rate = float(rho(self._state.image, self._weights) >= self.rho_threshold)
        self._steps += 1
        truncated = self._steps >= self.episode_steps
        if truncated:
            self.robot.stop()
        info = {"task_reward": rate, "robot_time": self._state.time}
        return obs, rate * self.dt, False, truncated, info

    def stop(self) -> None:
        self.robot.stop()

    def _observe(self) -> np.ndarray:
        state = self.robot.read(image=True)
        if state.image is None:
            raise RobotError("the robot sent no wrist image; the reacher's reward needs it")
        self._state = state
        return np.concatenate([state.image.ravel(), state.positions, state.velocities]).astype(
            np.float64
        )
