"""A task in real time: the `RealTimeTask` protocol (send an action, receive what a cycle later
the world did), `PacedTask` for a simulated task, and the log of every cycle's lateness."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from ctco.core.observations import ObservationLayout

if TYPE_CHECKING:
    from ctco.envs.control_task import ControlTask


class RealTimeTask(Protocol):
    """A task that moves in real time: an action is sent, time passes, the result is read."""

    dt: float

    def reset(self, seed: int | None = None) -> np.ndarray: ...

    def send(self, action: np.ndarray) -> None: ...

    def receive(self) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]: ...

    def stop(self) -> None: ...


class PacedTask:
    """An in-process task (`ControlTask`) run at the pace of the wall clock: `send` holds the
    action, `receive` steps the simulation by one base step."""

    def __init__(self, env: ControlTask) -> None:
        self.env = env
        self.dt = env.dt
        self._flat = ObservationLayout.of(env.observation_space, env.name).flatten
        self._action: np.ndarray | None = None

    def reset(self, seed: int | None = None) -> np.ndarray:
        return self._flat(self.env.reset(seed=seed)[0])

    def send(self, action: np.ndarray) -> None:
        self._action = self.env.check_action(action)

    def receive(self) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        assert self._action is not None, "send() comes before receive()"
        obs, reward, terminated, truncated, info = self.env.step(self._action)
        return self._flat(obs), float(reward), terminated, truncated, info

    def stop(self) -> None:
        self._action = None


@dataclass
class CycleLog:
    """What the actor measured: per cycle the lateness of its action, per decision the time
    inference took (s), and the missed deadlines."""

    lateness: list[float] = field(default_factory=list)
    inference: list[float] = field(default_factory=list)
    missed: int = 0

    def summary(self) -> dict[str, float]:
        def ms(values: list[float], q: float) -> float:
            return float(np.quantile(values, q) * 1000) if values else float("nan")

        cycles = len(self.lateness)
        return {
            "cycles": cycles,
            "missed_deadlines": self.missed,
            "missed_per_1000_cycles": 1000.0 * self.missed / max(cycles, 1),
            "lateness_p50_ms": ms(self.lateness, 0.5),
            "lateness_p99_ms": ms(self.lateness, 0.99),
            "lateness_max_ms": ms(self.lateness, 1.0),
            "inference_p50_ms": ms(self.inference, 0.5),
            "inference_p99_ms": ms(self.inference, 0.99),
        }
