"""Episodes in continuous time: the discounted return of eq. 5.1 and decision statistics."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ctco.core.decision import Decision, Policy
from ctco.core.observations import ObservationLayout
from ctco.core.statistics import finite_mean
from ctco.core.timing import RHO, gamma_step
from ctco.envs.executor import Interruption, execute
from ctco.training.episodes import EpisodeTally

if TYPE_CHECKING:
    from ctco.envs.control_task import ControlTask


def task_measure_names(env: Any) -> tuple[str, ...]:
    """The task's own measures of an episode (`ControlTask.episode_measure_names`); none for
    an env that has none."""
    return tuple(getattr(env, "episode_measure_names", ()))


def task_measures(env: Any) -> dict[str, float]:
    """The task's own measures of the episode that just ended (e.g. point_mass_moving's
    ``return_after_jump``)."""
    return env.episode_measures() if task_measure_names(env) else {}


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
    measures: dict[str, float] = field(default_factory=dict)
    """The task's own measures of the episode (`task_measures`)."""
    interruptions: int = 0
    """Decisions an interruption check ended early."""

    @property
    def decisions(self) -> int:
        return int(self.durations.size)

    @property
    def decisions_per_second(self) -> float:
        return self.decisions / self.seconds


def check_of(policy: Policy, decision: Decision) -> Interruption | None:
    """The policy's check on a running decision (CTCO's ``interrupt_every``), if it has one."""
    return policy.interruption(decision) if hasattr(policy, "interruption") else None


def run_episode(
    env: ControlTask, policy: Policy, rho: float = RHO, seed: int | None = None
) -> EpisodeResult:
    """Runs one episode of ``policy`` on ``env`` decision by decision."""
    gamma = gamma_step(env.dt, rho)
    obs, _ = env.reset(seed=seed)
    policy.reset()
    tally = EpisodeTally()
    while True:
        decision = policy.decide(obs)
        segment = execute(env, decision, gamma, check=check_of(policy, decision))
        tally.add(segment, env.dt, gamma)
        obs = segment.observation
        if segment.episode_over:
            break
    seconds = tally.steps * env.dt
    return EpisodeResult(
        tally.discounted,
        tally.integral,
        seconds,
        np.asarray(tally.durations),
        task_measures(env),
        tally.interruptions,
    )


@dataclass(frozen=True)
class Pooled:
    """Episodes taken together: their decisions and interruptions over all their task
    seconds, and each task measure's mean over the episodes that had it."""

    decisions_per_second: float
    interruptions_per_second: float
    measures: dict[str, float]

    @classmethod
    def of(cls, results: list[EpisodeResult]) -> Pooled:
        seconds = sum(r.seconds for r in results)
        names = results[0].measures if results else {}
        return cls(
            sum(r.decisions for r in results) / seconds,
            sum(r.interruptions for r in results) / seconds,
            {name: finite_mean([r.measures[name] for r in results]) for name in names},
        )


def evaluate_policy(
    env: ControlTask, policy: Policy, rho: float, seeds: list[int], interrupts: bool = False
) -> dict[str, float | int]:
    """One episode of ``policy`` per start seed: the columns of an ``eval.csv`` row that
    describe them (mean and spread of the discounted return, mean decision statistics; with
    ``interrupts``, interruptions per task second), then the means of the task's own measures
    (not NaN in any episode: NaN if none)."""
    results = [run_episode(env, policy, rho, seed=seed) for seed in seeds]
    returns = [r.discounted_return for r in results]
    row: dict[str, float | int] = {
        "episodes": len(results),
        "discounted_return_mean": float(np.mean(returns)),
        "discounted_return_std": float(np.std(returns)),
        "integral_return_mean": float(np.mean([r.integral_return for r in results])),
        "decisions_per_second": float(np.mean([r.decisions_per_second for r in results])),
        "duration_mean": float(np.mean([r.durations.mean() for r in results])),
    }
    pooled = Pooled.of(results)
    if interrupts:
        row["interruptions_per_second"] = pooled.interruptions_per_second
    row.update(pooled.measures)
    return row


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
    observations flat, as the agents read them: `ctco.core.observations`)."""
    flat = ObservationLayout.of(env.observation_space, env.name).flatten
    obs, _ = env.reset(seed=seed)
    policy.reset()
    actions: list[np.ndarray] = []
    observations, starts = [flat(obs)], []
    over = False
    while not over:
        starts.append(len(actions))
        decision = policy.decide(obs)
        check = check_of(policy, decision)
        for done, action in enumerate(decision.actions):
            due = done > 0 and check is not None and done % check.every_steps == 0
            if due and check is not None and check.stop(obs, done):
                break  # as the executor does: the option ends, the policy decides anew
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
