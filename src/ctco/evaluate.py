"""Episodes in continuous time: the discounted return of eq. 5.1 and decision statistics."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from ctco.decision import Decision
from ctco.envs.control_task import ControlTask
from ctco.executor import execute
from ctco.observations import ObservationLayout
from ctco.timing import RHO, gamma_step


class Policy(Protocol):
    """Anything that decides from an observation. A policy with memory (DAC's options) also
    has ``reset()``, which `run_episode` calls at the start of every episode."""

    def decide(self, observation: Any) -> Decision: ...


@dataclass(frozen=True)
class EpisodeResult:
    """One episode, measured in task time.

    ``discounted_return`` is ``sum_t gamma_step^t r_t`` from the episode start (eq. 5.1),
    ``integral_return`` is ``sum_t r_t``; ``durations`` are the executed decision lengths (s).
    """

    discounted_return: float
    integral_return: float
    seconds: float
    durations: np.ndarray

    @property
    def decisions(self) -> int:
        return int(self.durations.size)

    @property
    def decisions_per_second(self) -> float:
        return self.decisions / self.seconds


def run_episode(
    env: ControlTask, policy: Policy, rho: float = RHO, seed: int | None = None
) -> EpisodeResult:
    """Runs one episode of ``policy`` on ``env`` decision by decision."""
    gamma = gamma_step(env.dt, rho)
    obs, _ = env.reset(seed=seed)
    reset = getattr(policy, "reset", None)
    if reset is not None:
        reset()
    discounted = integral = 0.0
    steps = 0
    durations = []
    while True:
        segment = execute(env, policy.decide(obs), gamma)
        discounted += gamma**steps * segment.reward  # R_i is discounted from its own start
        integral += segment.reward_sum
        steps += segment.steps
        durations.append(segment.steps * env.dt)
        obs = segment.observation
        if segment.episode_over:
            break
    return EpisodeResult(discounted, integral, steps * env.dt, np.asarray(durations))


@dataclass(frozen=True)
class Trajectory:
    """One episode base step by base step: what a figure of action trajectories shows."""

    times: np.ndarray
    """(N,) task time at the start of each base step (s)."""
    actions: np.ndarray
    """(N, action_dim) the action applied in each base step."""
    observations: np.ndarray
    """(N + 1, obs_dim) the observation before each base step, and the last one after it."""
    decision_starts: np.ndarray
    """Indices of the base steps where a decision began."""


def record_episode(env: ControlTask, policy: Policy, seed: int | None = None) -> Trajectory:
    """Runs one episode of ``policy`` one ``env.step`` at a time, recording every step (the
    observations flat, as the agents read them: `ctco.observations`)."""
    flat = ObservationLayout.of(env.observation_space, env.name).flatten
    obs, _ = env.reset(seed=seed)
    reset = getattr(policy, "reset", None)
    if reset is not None:
        reset()
    actions: list[np.ndarray] = []
    observations, starts = [flat(obs)], []
    over = False
    while not over:
        starts.append(len(actions))
        for action in policy.decide(obs).actions:
            obs, _, terminated, truncated, _ = env.step(action)
            actions.append(action)
            observations.append(flat(obs))
            over = terminated or truncated
            if over:
                break
    return Trajectory(
        np.arange(len(actions)) * env.dt,
        np.asarray(actions),
        np.asarray(observations),
        np.asarray(starts),
    )
