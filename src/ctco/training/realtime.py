"""Real-time learning (thesis 5.1.2): the actor keeps the cycle time, the learner runs beside it.

In the real world time does not wait for the agent. The actor (the calling thread) runs the
task at its base step ``dt`` on the wall clock; cycle ``k`` starts at ``t0 + k dt``:

1. when the current decision is used up, the actor picks the next one with the weights the
   learner last published (never waiting for the learner);
2. it sends the decision's next action, and records how late after the cycle's start it went
   out (lateness); every whole cycle that passed without an action is a missed deadline,
   counted and reported, and the schedule moves on from the present instead of bursting to
   catch up;
3. it waits for the end of the cycle and reads what the task did.

The finished decisions go to the learner through a queue; the learner, a thread, stores them in
the replay, runs the gradient updates the agent owes for the task time that has passed
(``update_rate`` per second, the same budget as in simulation), ``updates_per_call`` at a time
(1 by default: sampling a batch of images copies megabytes while holding the GIL, which the
actor would wait for; 64 at a time held it for tens of milliseconds), publishes a copy of the new
weights (one reference assignment: the actor picks it up at its next decision) and writes the
checkpoints. Only the learner touches the replay and the learner state, so the actor holds no
lock. A thread and not a process: a compiled JAX update releases the GIL, so the actor's
Python runs while the learner computes; the cost in lateness was measured (docs/realtime.md).

``ctco train --realtime`` runs XLA on one thread per computation (`SINGLE_THREADED_XLA`,
unless XLA_FLAGS sets the threading): with XLA's default pool the learner's updates take every
core and the actor's inference and the arm process wait behind them (measured in
docs/realtime.md).

Faults: a learner that raises is reported, the actor goes on with the last weights, and the run
is checkpointed; a task that raises (a robot that stops answering) ends the run after the learner
has stored every finished decision and checkpointed; Ctrl-C does the same and returns.
"""

from __future__ import annotations

import pathlib
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ctco.agents.learner import MAX_UPDATES_PER_CALL
from ctco.agents.off_policy import OffPolicyAgent
from ctco.agents.saving import flatten, unflatten
from ctco.core.decision import Decision
from ctco.core.npz_files import read_checkpoint, write_npz
from ctco.core.timing import check_positive
from ctco.envs.executor import Segment
from ctco.training.episodes import EpisodeTally
from ctco.training.interrupts import StopOnInterrupt
from ctco.training.pacing import CycleLog, PacedTask, RealTimeTask
from ctco.training.realtime_learner import Learner
from ctco.training.run_dir import RunDir, read_json
from ctco.training.run_log import EPISODE_COLUMNS, CsvTable

SWITCH_INTERVAL = 0.0005
"""Python's thread switch interval during a real-time run (s; 0.005 by default): how long the
learner's Python may hold the GIL before the actor gets it back."""


@dataclass
class RealTimeResult:
    run_dir: pathlib.Path | None
    summary: dict[str, Any]
    episodes: list[dict[str, Any]]


class RealTimeRunner:
    """Runs an off-policy agent (CTCO, SAC, FiGAR-SAC) on a `RealTimeTask` in real time.

    The agent is built as usual (on the task's in-process twin, which gives it the
    observation and action spaces); `run(seconds)` then acts on ``task``. With ``run_dir`` the
    run writes ``metrics.csv`` (one row per episode), ``checkpoint.npz`` (agent, replay and
    where the run stands) and ``summary.json``; ``resume=True`` continues from the checkpoint
    with a new episode.
    """

    def __init__(
        self,
        agent: OffPolicyAgent,
        task: RealTimeTask,
        run_dir: str | pathlib.Path | None = None,
        *,
        resume: bool = False,
        checkpoint_every: float | None = 60.0,
        seed: int = 0,
        updates_per_call: int = 1,
        learner_fault: Callable[[int], None] | None = None,
    ) -> None:
        if not isinstance(agent, OffPolicyAgent):
            raise TypeError(
                f"real-time learning runs the off-policy agents (ctco, sac, figar), not {agent!r}"
            )
        if agent.population != 1:
            raise ValueError(f"a real-time run has one seed, got {agent.population}")
        if agent.interrupts:
            raise ValueError(
                "a real-time run does not interrupt options yet: train with interrupt_every=None "
                "(the real-time actor sends each option's actions without looking back)"
            )
        if abs(task.dt - agent.dt) > 1e-12:
            raise ValueError(
                f"the task's base step ({task.dt} s) differs from the agent's ({agent.dt} s)"
            )
        self.agent, self.task, self.seed = agent, task, seed
        self.dt = task.dt
        self.gamma = agent.gamma_step
        self.checkpoint_every = (  # None: only at the end (and on a failure)
            np.inf
            if checkpoint_every is None
            else check_positive("checkpoint_every", checkpoint_every)
        )
        if not (
            isinstance(updates_per_call, int | np.integer)
            and not isinstance(updates_per_call, bool)
            and 1 <= updates_per_call <= MAX_UPDATES_PER_CALL
        ):
            raise ValueError(
                f"updates_per_call must be a whole number from 1 to {MAX_UPDATES_PER_CALL}, "
                f"got {updates_per_call!r}"
            )
        self.updates_per_call = updates_per_call
        self.learner_fault = learner_fault
        self.dir = None if run_dir is None else RunDir(run_dir)
        self.steps = 0
        self.episodes: list[dict[str, Any]] = []
        self.wall_before = 0.0
        self.log = CycleLog()
        self.stop_requested = False
        if self.dir is not None:
            self.dir.path.mkdir(parents=True, exist_ok=True)
            if resume:
                self._restore()
            elif self.dir.holds_run():
                raise ValueError(f"{self.dir} already holds a run; pass resume=True")
            self.metrics: CsvTable | None = CsvTable(self.dir.metrics, EPISODE_COLUMNS)
        else:
            self.metrics = None

    # ------------------------------------------------------------------------------ the run
    def run(self, seconds: float) -> RealTimeResult:
        """Acts for ``seconds`` of task time in all (a resumed run counts what it had done)."""
        budget = check_positive("seconds", seconds)
        self.agent.compile_now(self.updates_per_call)  # before the clock: it takes seconds
        self.learner = Learner(
            self.agent,
            lambda: self.steps * self.dt,
            self.checkpoint,
            self.checkpoint_every,
            self.updates_per_call,
            self.learner_fault,
        )
        self.clock = time.perf_counter()
        self._at_start = (int(self.agent.updates[0]), int(self.agent.decisions[0]))
        previous_interval = sys.getswitchinterval()
        sys.setswitchinterval(SWITCH_INTERVAL)
        self.learner.start()
        error: BaseException | None = None
        try:
            with StopOnInterrupt(self, "stopping the real-time run"):
                self._act(budget)
        except BaseException as raised:  # the task failed: store, checkpoint, then re-raise
            error = raised
        finally:
            self.acted_until = time.perf_counter()
            sys.setswitchinterval(previous_interval)
            self._stop_task()  # the arm first: storing and checkpointing take seconds
            try:
                self._stop_learner()
            except Exception as failed:  # reported; the task's own error goes first
                print(f"ctco: could not store or checkpoint the run: {failed}", file=sys.stderr)
                error = error or failed
        summary = self._summary(budget)
        if self.dir is not None:
            self.dir.write_summary(summary)
            self.agent.save(self.dir.model)  # for `ctco eval` and `Agent.load`
        if error is not None:
            raise error
        return RealTimeResult(None if self.dir is None else self.dir.path, summary, self.episodes)

    def _act(self, budget: float) -> None:
        obs = self.task.reset(seed=self.seed + len(self.episodes))
        start_obs, decision, step = obs, None, 0
        rewards: list[float] = []
        ep = EpisodeTally()
        cycle_start = time.perf_counter()
        try:
            while self.steps * self.dt < budget and not self.stop_requested:
                if decision is None or step == decision.steps:
                    decision = self._decide(obs)
                    start_obs, step, rewards = obs, 0, []
                self.task.send(decision.actions[step])
                late = self._record_lateness(time.perf_counter() - cycle_start)
                cycle_start += late * self.dt  # cycles that passed without an action are gone
                _sleep_until(cycle_start + self.dt)
                obs, reward, terminated, truncated, info = self.task.receive()
                rewards.append(reward)
                step += 1
                self.steps += 1
                cycle_start += self.dt
                over = terminated or truncated
                if over or step == decision.steps:
                    segment = Segment.of_rewards(
                        obs, rewards, self.gamma, terminated, truncated, info
                    )
                    self.learner.rows.put((start_obs, decision, segment))
                    ep.add(segment, self.dt, self.gamma)
                    step, rewards = decision.steps, []
                if over:
                    self._end_episode(ep)
                    ep = EpisodeTally()
                    obs = self.task.reset(seed=self.seed + len(self.episodes))
                    decision = None
                    cycle_start = time.perf_counter()  # the reset takes its own time
        finally:
            if decision is not None and rewards:  # cut short: stored as truncated (it bootstraps)
                segment = Segment.of_rewards(obs, rewards, self.gamma, False, True, {})
                self.learner.rows.put((start_obs, decision, segment))

    def _decide(self, obs: np.ndarray) -> Decision:
        start = time.perf_counter()
        decision = self.agent.decide(
            obs[None, :],
            np.array([self.steps * self.dt]),
            np.array([True]),
            state=self.learner.published,
        )[0]
        assert decision is not None
        self.log.inference.append(time.perf_counter() - start)
        return decision

    def _record_lateness(self, lateness: float) -> int:
        """Records an action's lateness; returns the whole cycles that passed without one
        (each a missed deadline)."""
        self.log.lateness.append(lateness)
        missed = int(lateness // self.dt)
        self.log.missed += missed
        return missed

    def _end_episode(self, ep: EpisodeTally) -> None:
        row = ep.row(
            seed=self.agent.seeds[0],
            episode=len(self.episodes),
            task_seconds=self.steps * self.dt,
            dt=self.dt,
            updates=int(self.agent.updates[0]),
            wall_seconds=self._wall(),
        )
        self.episodes.append(row)
        if self.metrics is not None:
            self.metrics.append(row)

    def _stop_learner(self) -> None:
        self.learner.stopping.set()
        self.learner.join(timeout=120.0)  # one update at most (plus a checkpoint)
        if self.learner.is_alive():
            raise RuntimeError("the learner did not stop within 120 s; nothing was stored")
        self.learner.store_pending()
        self.checkpoint()

    def _stop_task(self) -> None:
        try:
            self.task.stop()
        except Exception as error:  # the task's own failure is reported by the caller
            print(f"ctco: could not stop the task: {error}", file=sys.stderr)

    def _wall(self) -> float:
        return self.wall_before + time.perf_counter() - self.clock

    def _summary(self, budget: float) -> dict[str, Any]:
        wall = self.acted_until - self.clock  # acting only (not the learner's last call)
        summary: dict[str, Any] = {
            "task_seconds": self.steps * self.dt,
            "completed": self.steps * self.dt >= budget - 1e-9,
            "hz": 1.0 / self.dt,
            "wall_seconds": wall,
            "episodes": len(self.episodes),
            "decisions": int(self.agent.decisions[0]),
            "updates": int(self.agent.updates[0]),
            "updates_per_second": (int(self.agent.updates[0]) - self._at_start[0])
            / max(wall, 1e-9),  # this session's (a resumed run's totals include earlier ones)
            "learner_busy_fraction": self.learner.busy_seconds / max(wall, 1e-9),
            "learner_error": self.learner.error,
            **self.log.summary(),
        }
        round_trips = getattr(getattr(self.task, "robot", None), "round_trips", None)
        if round_trips:
            summary["round_trip_p50_ms"] = float(np.quantile(round_trips, 0.5) * 1000)
            summary["round_trip_p99_ms"] = float(np.quantile(round_trips, 0.99) * 1000)
        return summary

    # ------------------------------------------------------------------------ checkpoints
    def checkpoint(self) -> None:
        """Agent, replay and where the run stands to ``checkpoint.npz``, the file format of
        the training loop's checkpoints (called by the learner's thread, or once it has
        stopped): one file, so that a kill can never leave the agent of one moment beside the
        step count of another; the one before it is kept."""
        if self.dir is None:
            return
        arrays = flatten({"agent": self.agent.state_dict(include_replay=True)})
        where = {
            "steps": self.steps,
            "dt": self.dt,
            "episodes": self.episodes,
            "wall_seconds": self._wall(),
        }
        meta = {**self.agent.identity(), "realtime": where}
        write_npz(self.dir.checkpoint, arrays, meta, keep_previous=True)

    def _restore(self) -> None:
        assert self.dir is not None
        path = self.dir.checkpoint
        if not path.exists():
            raise ValueError(f"nothing to resume: {path} does not exist")
        meta, arrays = read_checkpoint(path)
        if meta["agent"] != self.agent.name:
            raise ValueError(f"{path} holds a {meta['agent']!r} agent, not {self.agent.name!r}")
        if "realtime" in meta:
            where, state = meta["realtime"], unflatten(arrays)["agent"]
        elif self.dir.realtime_state.exists():  # written before ctco kept it in the checkpoint
            where, state = read_json(self.dir.realtime_state), unflatten(arrays)
        else:
            raise ValueError(
                f"{self.dir} holds a run of the training loop, not a real-time one: resume it "
                "without --realtime"
            )
        self.agent.load_state_dict(state)
        if abs(float(where["dt"]) - self.dt) > 1e-12:
            raise ValueError(
                f"{self.dir} was started at {1 / float(where['dt']):g} Hz, not "
                f"{1 / self.dt:g} Hz; resume at the same rate"
            )
        self.steps = int(where["steps"])
        self.episodes = list(where["episodes"])
        self.wall_before = float(where["wall_seconds"])
        CsvTable(self.dir.metrics, EPISODE_COLUMNS).truncate(len(self.episodes))


def _sleep_until(deadline: float) -> None:
    remaining = deadline - time.perf_counter()
    if remaining > 0:
        time.sleep(remaining)


__all__ = ["CycleLog", "Learner", "PacedTask", "RealTimeResult", "RealTimeRunner", "RealTimeTask"]
