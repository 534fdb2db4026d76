"""The executor: runs one decision on a task and integrates its reward (thesis eq. 4.3).

For a decision of ``k`` base steps it applies the actions in order and accumulates

    R = sum_{j < k_exec} gamma_step^j * r_j,

where ``r_j`` is what the task returns (the reward rate times ``dt``), and stops early when the
episode terminates or is truncated, so that ``k_exec <= k``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium
import numpy as np
from numpy.typing import NDArray

from ctco.decision import Decision


@dataclass(frozen=True)
class Segment:
    """What one decision did.

    Attributes:
        observation: the observation after the last executed base step.
        reward: the option's discounted reward ``R`` of eq. 4.3 (rewards already times dt).
        reward_sum: the undiscounted sum of the rewards, ``sum_j r_j``.
        steps: base steps actually executed, ``k_exec``.
        terminated: the episode reached a terminal state (no bootstrapping).
        truncated: the episode hit its time limit (bootstrapping still applies).
        info: the task's ``info`` of the last executed step.
    """

    observation: NDArray[np.float64]
    reward: float
    reward_sum: float
    steps: int
    terminated: bool
    truncated: bool
    info: dict[str, Any]

    @property
    def episode_over(self) -> bool:
        return self.terminated or self.truncated


def execute(env: gymnasium.Env, decision: Decision, gamma: float) -> Segment:
    """Runs ``decision.actions`` on ``env`` one base step at a time; ``gamma`` is ``gamma_step``."""
    reward = 0.0
    reward_sum = 0.0
    weight = 1.0
    obs: Any = None
    info: dict[str, Any] = {}
    terminated = truncated = False
    steps = 0
    for action in decision.actions:
        obs, r, terminated, truncated, info = env.step(action)
        reward += weight * float(r)
        reward_sum += float(r)
        weight *= gamma
        steps += 1
        if terminated or truncated:
            break
    if steps == 0:
        raise ValueError("a decision must ask for at least one base step, got 0 actions")
    return Segment(np.asarray(obs), reward, reward_sum, steps, terminated, truncated, info)
