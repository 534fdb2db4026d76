"""The training loop in task time, the same for every agent and every population size.

Per seed, the loop repeats what Algorithm 3 of the thesis does:

    decide -> execute the decision for k base steps (integrating R, stopping at the episode's
    end) -> store one row -> catch up to ``update_rate * task_seconds`` gradient updates.

A population of seeds runs in rounds. In each round every seed that is caught up decides and
executes (all of them in one batched policy call), then the seeds that owe updates get one
batched learner call. A seed therefore sees exactly the sequence it would see on its own, and
no learner slot is spent on a seed that has nothing to do while others owe updates.

The budget is seconds of task time per seed. Evaluations (deterministic policy, fixed start
states, not counted as task time) run every ``eval_every`` seconds; checkpoints every
``checkpoint_every`` seconds, at the end, and on Ctrl-C. A checkpoint holds the learner, the
replay, the counters and the exact state of every seed's task, so ``resume=True`` continues a
killed run and produces the same metrics as a run that never stopped.
"""

from __future__ import annotations

import pathlib
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ctco.agents.base import Agent
from ctco.agents.saving import flatten, unflatten
from ctco.core.decision import Decision
from ctco.core.npz_files import read_checkpoint, write_npz
from ctco.core.timing import check_positive
from ctco.envs.executor import execute
from ctco.training import provenance
from ctco.training.episodes import INTERRUPTION_COLUMNS, EpisodeTally
from ctco.training.eval_schedule import EvalSchedule
from ctco.training.evaluate import evaluate_policy, task_measure_names, task_measures
from ctco.training.interrupts import StopOnInterrupt
from ctco.training.logger import RunLogger
from ctco.training.progress_bar import ProgressBar
from ctco.training.resume import (
    budget_to_extend,
    check_same_settings,
    env_state_arrays,
    env_state_from_arrays,
    tallies_from_arrays,
    tally_arrays,
)
from ctco.training.run_dir import RunDir
from ctco.training.run_log import plot_learning_curve
from ctco.training.summary import RunSummary, summarize

EVAL_SEED_OFFSET = 1_000_003
"""Evaluation episode j of seed s starts from reset(seed=s + EVAL_SEED_OFFSET + j)."""

Callback = Callable[[dict[str, Any]], bool | None]


@dataclass
class TrainResult:
    """What `train` returns: the run folder (if any), the summary and the episode table."""

    run_dir: pathlib.Path | None
    summary: RunSummary
    episodes: dict[str, np.ndarray]
    evaluations: dict[str, np.ndarray]


def train(
    agent: Agent,
    task_seconds: float,
    run_dir: str | pathlib.Path | None = None,
    *,
    eval_every: float | None = 300.0,
    eval_episodes: int = 3,
    checkpoint_every: float | None = 600.0,
    resume: bool = False,
    extend: bool = False,
    progress: bool = True,
    callback: Callback | None = None,
) -> TrainResult:
    """Trains ``agent`` (every seed of its population) for ``task_seconds`` of task time.

    Args:
        run_dir: folder for metrics, TensorBoard events, checkpoints, plot and summary; None
            keeps everything in memory (no checkpoints).
        eval_every: seconds of task time between evaluations (None: no evaluation).
        eval_episodes: episodes per evaluation.
        checkpoint_every: seconds of task time between checkpoints (None: only at the end).
        resume: continue the run in ``run_dir`` from its checkpoint.
        extend: continue it to a budget longer than the one it was started with (implies
            ``resume``; a finished run trains on from its last checkpoint). Its course is the
            one a run started with the longer budget takes; the one trace of the old budget is
            its closing evaluation, capped there, which stays in ``eval.csv`` as an extra row
            unless the seed ended exactly at the old budget.
        progress: show a progress bar in task time.
        callback: called with a dict (``kind``, ``row``, ``agent``) after every decision
            (``kind`` "decision", like SB3's ``on_step``), training episode ("episode") and
            evaluation ("eval"); returning False stops the run (with a checkpoint).
    """
    loop = _Loop(
        agent, task_seconds, run_dir, eval_every, eval_episodes, checkpoint_every, callback
    )
    if resume or extend:
        loop.restore(extend=extend)
    else:
        loop.start()
    return loop.run(progress)


class _Loop:
    def __init__(
        self,
        agent: Agent,
        budget: float,
        run_dir: str | pathlib.Path | None,
        eval_every: float | None,
        eval_episodes: int,
        checkpoint_every: float | None,
        callback: Callback | None,
    ) -> None:
        self.agent = agent
        self.budget = check_positive("task_seconds", budget)
        self.eval_every = None if eval_every is None else check_positive("eval_every", eval_every)
        if eval_episodes < 1:
            raise ValueError(f"eval_episodes must be an integer >= 1, got {eval_episodes}")
        self.eval_episodes = int(eval_episodes)
        self.checkpoint_every = (
            None
            if checkpoint_every is None
            else check_positive("checkpoint_every", checkpoint_every)
        )
        self.callback = callback
        self.dir = None if run_dir is None else RunDir(run_dir)
        self.envs = agent.envs
        self.dt = agent.dt
        self.gamma = agent.gamma_step
        S = agent.population
        self.base_steps = np.zeros(S, dtype=np.int64)
        self.obs = np.zeros((S, agent.obs_dim))
        self.tallies = [EpisodeTally() for _ in range(S)]
        self.episode = np.zeros(S, dtype=np.int64)
        self.schedule = EvalSchedule(self.eval_every, self.budget, S)
        self.next_checkpoint = self.checkpoint_every or np.inf
        self.wall_before = 0.0
        extras = list(agent.episode_extras(0))
        if agent.interrupts:
            extras += INTERRUPTION_COLUMNS
        self.measures = task_measure_names(self.envs[0])
        checked = ["interruptions_per_second"] if agent.interrupts else []
        self.log = RunLogger(
            self.dir, agent.seeds, [*extras, *self.measures], [*checked, *self.measures]
        )
        self.stop_requested = False
        self.completed = False
        self.provenance: list[dict[str, Any]] = []
        """What the run ran on, from which task second (`ctco.training.provenance`)."""
        self.eval_envs = [self._eval_env(s) for s in agent.seeds] if self.eval_every else []

    # ----------------------------------------------------------------------------- set up
    def _eval_env(self, seed: int) -> Any:
        return self.agent.new_env(seed)

    def _meta(self) -> dict[str, Any]:
        return {
            **self.agent.identity(),
            "task_seconds": self.budget,
            "eval_every": self.eval_every,
            "eval_episodes": self.eval_episodes,
            "checkpoint_every": self.checkpoint_every,
        }

    def _config(self) -> dict[str, Any]:
        """``config.json``: the settings (`_meta`, which a checkpoint holds and resuming
        compares) and what the run logs beyond them (the task's measures, read by reports)."""
        return {
            **self._meta(),
            "task_measures": list(self.measures),
            "provenance": self.provenance,
        }

    def start(self) -> None:
        for s, env in enumerate(self.envs):
            self.obs[s] = self.agent.layout.flatten(env.reset()[0])
        if self.dir is not None:
            if self.dir.holds_run():
                raise ValueError(
                    f"{self.dir} already holds a run; pass resume=True to continue it, or "
                    "choose another run_dir"
                )
            self.dir.path.mkdir(parents=True, exist_ok=True)
            for stale in (self.dir.metrics, self.dir.evaluations):
                stale.unlink(missing_ok=True)
            self.provenance = provenance.extended([], 0.0)
            self.dir.write_config(self._config())
        self.log.open()

    # -------------------------------------------------------------------------- the loop
    def run(self, progress: bool) -> TrainResult:
        bar = ProgressBar(self.budget, enabled=progress)
        self.clock = time.perf_counter()
        with StopOnInterrupt(self):
            try:
                self._rounds(bar)
            finally:
                bar.close()
        self._checkpoint()
        summary = self._finish()
        episodes, evaluations = self.log.tables()
        return TrainResult(
            None if self.dir is None else self.dir.path, summary, episodes, evaluations
        )

    def _rounds(self, bar: ProgressBar) -> None:
        agent = self.agent
        # what the seeds owe changes only when they step or learn: asked after each of those
        seconds = self.base_steps * self.dt
        owed = agent.updates_owed(seconds, self.budget)
        while True:
            active = seconds < self.budget
            self._evaluate_due(owed == 0)
            if self.stop_requested:
                return
            if (
                seconds.max() >= self.next_checkpoint  # first the cheap test
                and active.any()
                and np.min(seconds[active]) >= self.next_checkpoint
            ):
                self.next_checkpoint += self.checkpoint_every or np.inf
                self._checkpoint()
            deciding = active & (owed == 0)
            if not deciding.any() and not owed.any():
                self.completed = True
                return
            if deciding.any():
                self._decide_and_execute(deciding)
                seconds = self.base_steps * self.dt
                owed = agent.updates_owed(seconds, self.budget)
            if owed.any():
                self.log.updates(agent.update(owed), owed > 0)
                owed = agent.updates_owed(seconds, self.budget)
            bar.update(self._mean_seconds_done, self._postfix)

    def _decide_and_execute(self, deciding: np.ndarray) -> None:
        decisions = self.agent.decide(self.obs, self.base_steps * self.dt, deciding)
        for s, (decides, decision) in enumerate(zip(deciding.tolist(), decisions, strict=True)):
            if not decides:
                continue
            assert decision is not None
            check = self.agent.interruption(s, decision)
            segment = execute(self.envs[s], decision, self.gamma, check=check)
            segment = segment.with_observation(self.agent.layout.flatten(segment.observation))
            self.agent.observe(s, self.obs[s], decision, segment)
            self.tallies[s].add(segment, self.dt, self.gamma, decision.steps)
            self.base_steps[s] += segment.steps
            self.obs[s] = segment.observation
            if self.callback is not None:
                self._notify("decision", self._decision_row(s, decision, segment))
            if segment.episode_over:
                self._end_episode(s)
                self.obs[s] = self.agent.layout.flatten(self.envs[s].reset()[0])

    def _decision_row(self, s: int, decision: Decision, segment: Any) -> dict[str, Any]:
        """``duration`` is the executed one (steps x dt), ``chosen_duration`` the decision's."""
        return {
            "seed": self.agent.seeds[s],
            "task_seconds": float(self.base_steps[s] * self.dt),
            "duration": float(segment.steps * self.dt),
            "chosen_duration": float(decision.duration),
            "steps": int(segment.steps),
            "reward": float(segment.reward),
            "updates": int(self.agent.updates[s]),
        }

    def _end_episode(self, s: int) -> None:
        row = self.tallies[s].row(
            seed=self.agent.seeds[s],
            episode=int(self.episode[s]),
            task_seconds=float(self.base_steps[s] * self.dt),
            dt=self.dt,
            updates=int(self.agent.updates[s]),
            wall_seconds=self._wall(),
        )
        row.update(self.agent.episode_extras(s))
        if self.agent.interrupts:
            row.update(self.tallies[s].interruption_columns(self.dt))
        row.update(task_measures(self.envs[s]))
        self.log.episode(s, row, np.asarray(self.tallies[s].durations))
        self.episode[s] += 1
        self.tallies[s] = EpisodeTally()
        self._notify("episode", row)

    def _evaluate_due(self, caught_up: np.ndarray) -> None:
        """Evaluates every caught-up seed whose next evaluation time (`EvalSchedule`) has come."""
        reached = self.base_steps * self.dt
        for s, t in self.schedule.due(reached, caught_up):
            self._evaluate(s, t)
            self.schedule.evaluated(s, t, float(reached[s]))

    def _evaluate(self, s: int, seconds: float) -> None:
        first = self.agent.seeds[s] + EVAL_SEED_OFFSET
        starts = [first + j for j in range(self.eval_episodes)]
        agent = self.agent
        policy = agent.deterministic_policy(s)
        measured = evaluate_policy(self.eval_envs[s], policy, agent.rho, starts, agent.interrupts)
        row = {
            "seed": self.agent.seeds[s],
            "task_seconds": seconds,
            **measured,
            "updates": int(self.agent.updates[s]),
            "wall_seconds": self._wall(),
        }
        self.log.evaluation(row)
        self._notify("eval", row)

    def _notify(self, kind: str, row: dict[str, Any]) -> None:
        if (
            self.callback is not None
            and self.callback({"kind": kind, "row": row, "agent": self.agent}) is False
        ):
            self.stop_requested = True

    def _mean_seconds_done(self) -> float:
        return float(np.minimum(self.base_steps * self.dt, self.budget).mean())

    def _wall(self) -> float:
        return self.wall_before + (time.perf_counter() - self.clock)

    def _postfix(self) -> str:
        waiting = self.agent.waiting_to_learn()
        if not self.log.episodes:
            return waiting
        last = self.log.episodes[-1]
        return (
            f"J={last['discounted_return']:.3f} {last['decisions_per_second']:.1f} dec/s "
            f"d={last['duration_mean']:.2f}s upd={int(self.agent.updates.sum())}"
            + (f" ({waiting})" if waiting else "")
        )

    # ------------------------------------------------------------------------ checkpoints
    def _checkpoint(self) -> None:
        if self.dir is None:
            return
        arrays = flatten({"agent": self.agent.state_dict(include_replay=True)})
        metric_rows, eval_rows = self.log.rows_written()
        loop = {
            "base_steps": self.base_steps,
            "obs": self.obs,
            **tally_arrays(self.tallies),
            "episode": self.episode,
            "next_eval": self.schedule.next_eval,
            "next_on_schedule": self.schedule.next_on_schedule,
            "next_checkpoint": np.array(self.next_checkpoint),
            "wall_seconds": np.array(self._wall()),
            "metric_rows": np.array(metric_rows),
            "eval_rows": np.array(eval_rows),
        }
        arrays.update(flatten({"loop": loop}))
        for i, env in enumerate(self.envs):
            arrays.update(flatten({"env": {str(i): env_state_arrays(env)}}))
        write_npz(self.dir.checkpoint, arrays, self._meta(), keep_previous=True)
        self.log.flush()

    def restore(self, extend: bool = False) -> None:
        if self.dir is None:
            raise ValueError("resume needs the run's folder (run_dir)")
        path = self.dir.checkpoint
        if not path.exists():
            raise ValueError(f"nothing to resume: {path} does not exist")
        meta, arrays = read_checkpoint(path)
        tree = unflatten(arrays)
        started_with = budget_to_extend(self.dir.path, meta, self.budget) if extend else self.budget
        if extend:
            meta = {**meta, "task_seconds": self.budget}
        check_same_settings(self.dir.path, meta, self._meta(), self.agent.config)
        self.agent.load_state_dict(tree["agent"])
        loop = tree["loop"]
        for name in ("base_steps", "obs", "episode"):
            getattr(self, name)[...] = loop[name]
        self.schedule.next_eval[...] = loop["next_eval"]
        self.tallies = tallies_from_arrays(loop)
        self.next_checkpoint = float(loop["next_checkpoint"])
        self.wall_before = float(loop["wall_seconds"])
        for i, env in enumerate(self.envs):
            env.set_state(env_state_from_arrays(env, tree["env"][str(i)]))
        purge_ms = np.round(self.base_steps * self.dt * 1000).astype(np.int64)
        self.log.restore(int(loop["metric_rows"]), int(loop["eval_rows"]), purge_ms)
        if "next_on_schedule" in loop:
            self.schedule.next_on_schedule[...] = loop["next_on_schedule"]
        else:  # a checkpoint written before ctco recorded it
            self.schedule.next_on_schedule[...] = self.schedule.on_schedule_from_evaluations(
                started_with, self.base_steps * self.dt, self.agent.seeds, self.log.evaluations
            )
        config = self.dir.read_config()
        self.provenance = provenance.extended(
            config.get("provenance", []), float(self.base_steps.min() * self.dt)
        )
        if extend:
            self._extend(started_with)
        elif (config.get("task_seconds"), config.get("provenance")) != (
            self.budget,
            self.provenance,
        ):
            self.dir.write_config(self._config())  # killed while extending, or moved

    def _extend(self, old_budget: float) -> None:
        """Makes the restored run one of the longer budget: first in its checkpoint, then in
        ``config.json``, so that a run stopped or killed at any point resumes as the longer
        run; the shorter run's ``summary.json`` goes (the run's end writes the new one)."""
        assert self.dir is not None
        if self.budget > old_budget:
            self.schedule.extend(old_budget)
            self.clock = time.perf_counter()
            self._checkpoint()
        self.dir.write_config(self._config())
        if self.dir.read_summary().get("task_seconds", self.budget) != self.budget:
            self.dir.summary.unlink()

    # ----------------------------------------------------------------------------- finish
    def _finish(self) -> RunSummary:
        episodes, _ = self.log.tables()
        summary = summarize(
            agent=self.agent.name,
            env_spec=self.agent.env_spec(),
            seeds=self.agent.seeds,
            budget=self.budget,
            completed=self.completed,
            seconds_done=self.base_steps * self.dt,
            episodes=episodes,
            updates=self.agent.updates,
            wall_seconds=self._wall(),
            measures=[m for m in self.measures if m in episodes],
        )
        learned = [self.agent.episode_extras(s) for s in range(self.agent.population)]
        if "beta_h" in learned[0]:
            summary["beta_h"] = [row["beta_h"] for row in learned]
        if self.dir is not None:
            self.agent.save(self.dir.model)
            self.dir.write_summary(dict(summary))
            self.log.close()
            spec = self.agent.env_spec()
            title = f"{self.agent.name} on {spec['task']} at {spec['hz']:g} Hz"
            plot = plot_learning_curve(self.dir, title)
            summary["plot"] = None if plot is None else str(plot)
        return summary
