"""The executor: runs one decision on a task and integrates its reward (thesis eq. 4.3).

For a decision of ``k`` base steps it applies the actions in order and accumulates

    R = sum_{j < k_exec} gamma_step^j * r_j,

where ``r_j`` is what the task returns (the reward rate times ``dt``), and stops early when the
episode terminates or is truncated, so that ``k_exec <= k``.

With a ``check`` (`Interruption`: CTCO's options that react, off by default), the decision
runs in pieces of ``check.every_steps`` base steps; after each piece but the last the check
sees the observation and may end the option there (``Segment.interrupted``). The reward,
steps and discount of an interrupted option are those of the steps it executed, as for an
option cut by the time limit.

Tasks with an open-loop fast path (`ControlTask.has_fast_path`) run a segment of two or more
base steps in one call to MuJoCo; the others (and any wrapped env) go one ``env.step`` per
base step. Both give
the same segment (see tests/test_fast_path.py).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import gymnasium
import numpy as np

from ctco.core.decision import Decision
from ctco.envs import is_control_task

if TYPE_CHECKING:
    from ctco.envs.control_task import ControlTask

FAST_PATH_MIN_STEPS = 2
"""Shorter decisions go through ``env.step``: for one base step its fixed cost is lower.
Since ``env.step`` became lean on the fast-path tasks the crossover is at 4-8 steps
(docs/tasks.md); the value stays 2 because moving it changes the rewards of 2-7-step options
in the 16th digit, and so every run that has them."""


@dataclass(frozen=True)
class Segment:
    """What one decision did.

    Attributes:
        observation: the observation after the last executed base step (as the task gives
            it; the loop flattens it for the agent, see `ctco.core.observations`).
        reward: the option's discounted reward ``R`` of eq. 4.3 (rewards already times dt).
        reward_sum: the undiscounted sum of the rewards, ``sum_j r_j``.
        steps: base steps actually executed, ``k_exec``.
        terminated: the episode reached a terminal state (no bootstrapping).
        truncated: the episode hit its time limit (bootstrapping still applies).
        info: the task's ``info`` of the last executed step.
        interrupted: an `Interruption` check ended the option before its last step.
    """

    observation: Any
    reward: float
    reward_sum: float
    steps: int
    terminated: bool
    truncated: bool
    info: dict[str, Any]
    interrupted: bool = False

    @property
    def episode_over(self) -> bool:
        return self.terminated or self.truncated

    def with_observation(self, observation: Any) -> Segment:
        """The same segment with another ``observation`` (``dataclasses.replace``, without its
        field-by-field introspection: the loop calls it at every decision)."""
        return Segment(
            observation,
            self.reward,
            self.reward_sum,
            self.steps,
            self.terminated,
            self.truncated,
            self.info,
            self.interrupted,
        )

    @classmethod
    def of_rewards(
        cls,
        observation: Any,
        rewards: Any,
        gamma: float,
        terminated: bool,
        truncated: bool,
        info: dict[str, Any],
    ) -> Segment:
        """The segment of the executed steps' ``rewards`` (eq. 4.3: ``R = sum_j gamma^j r_j``),
        for a path that has them all at once (the fast path, the real-time runner)."""
        r = np.asarray(rewards, dtype=np.float64)
        weights = gamma ** np.arange(r.shape[0])
        return cls(
            observation,
            float(weights @ r),
            float(r.sum()),
            int(r.shape[0]),
            terminated,
            truncated,
            info,
        )


@dataclass(frozen=True)
class Interruption:
    """A check on a running option: ``stop(observation, elapsed_steps)`` says whether to end
    it after ``elapsed_steps`` executed base steps; asked every ``every_steps`` steps."""

    every_steps: int
    stop: Callable[[Any, int], bool]


def execute(
    env: gymnasium.Env,
    decision: Decision,
    gamma: float,
    fast: bool = True,
    check: Interruption | None = None,
) -> Segment:
    """Runs ``decision.actions`` on ``env``; ``gamma`` is ``gamma_step``.

    ``fast=False`` forces the step-by-step path (the reference the fast path is tested against).
    With ``check``, the option may end early (see the module's docstring).
    """
    if check is not None and decision.steps > check.every_steps:
        return _execute_with_checks(env, decision, gamma, fast, check)
    if (
        fast
        and decision.steps >= FAST_PATH_MIN_STEPS
        and is_control_task(env)
        and env.has_fast_path
    ):
        return _execute_open_loop(env, decision, gamma)
    return _execute_step_by_step(env, decision, gamma)


def _execute_open_loop(env: ControlTask, decision: Decision, gamma: float) -> Segment:
    obs, rewards, terminated, truncated, info = env.step_open_loop(decision.actions)
    return Segment.of_rewards(obs, rewards, gamma, terminated, truncated, info)


def _execute_step_by_step(env: gymnasium.Env, decision: Decision, gamma: float) -> Segment:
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
    return Segment(obs, reward, reward_sum, steps, terminated, truncated, info)


def _execute_with_checks(
    env: gymnasium.Env, decision: Decision, gamma: float, fast: bool, check: Interruption
) -> Segment:
    """The decision in pieces of ``check.every_steps`` steps, joined into one segment."""
    done = 0
    pieces: list[Segment] = []
    while True:
        actions = decision.actions[done : done + check.every_steps]
        piece = execute(env, replace(decision, actions=actions), gamma, fast)
        pieces.append(piece)
        done += piece.steps
        if piece.episode_over or done == decision.steps:
            return _joined(pieces, gamma, interrupted=False)
        if check.stop(piece.observation, done):
            return _joined(pieces, gamma, interrupted=True)


def _joined(pieces: list[Segment], gamma: float, interrupted: bool) -> Segment:
    """One segment of consecutive pieces: ``R = sum_p gamma^(steps before p) R_p``."""
    reward, before = 0.0, 0
    for piece in pieces:
        reward += gamma**before * piece.reward
        before += piece.steps
    last = pieces[-1]
    return Segment(
        last.observation,
        reward,
        sum(p.reward_sum for p in pieces),
        before,
        last.terminated,
        last.truncated,
        last.info,
        interrupted,
    )
