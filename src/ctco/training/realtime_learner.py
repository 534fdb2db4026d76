"""The learner of a real-time run: a thread beside the actor that stores what the actor did, runs
the gradient updates the task time owes, publishes the new policy and checkpoints on a schedule;
if it fails, acting goes on with the last published weights."""

from __future__ import annotations

import queue
import sys
import threading
import time
import traceback
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ctco.agents.off_policy import OffPolicyAgent
from ctco.core.decision import Decision
from ctco.envs.executor import Segment


class Learner(threading.Thread):
    """The learner thread: stores finished decisions, runs the owed updates, publishes weights.

    ``fault(updates_done)`` (tests) runs before every update and may raise or sleep.
    """

    def __init__(
        self,
        agent: OffPolicyAgent,
        task_seconds: Callable[[], float],
        checkpoint: Callable[[], None],
        checkpoint_every: float,
        updates_per_call: int = 1,
        fault: Callable[[int], None] | None = None,
    ) -> None:
        super().__init__(name="ctco-learner", daemon=True)
        self.updates_per_call = updates_per_call
        self.agent = agent
        self.task_seconds = task_seconds
        self.checkpoint = checkpoint
        self.checkpoint_every = checkpoint_every
        self.fault = fault
        self.rows: queue.SimpleQueue[tuple[np.ndarray, Decision, Segment]] = queue.SimpleQueue()
        self.published = _copy(agent.state)
        self.stopping = threading.Event()
        self.error: str | None = None
        self.busy_seconds = 0.0

    def store_pending(self) -> int:
        """Moves the finished decisions into the replay (the learner's thread, or any thread
        once the learner has stopped)."""
        stored = 0
        while True:
            try:
                obs, decision, segment = self.rows.get_nowait()
            except queue.Empty:
                return stored
            self.agent.observe(0, obs, decision, segment)
            stored += 1

    def run(self) -> None:
        next_checkpoint = time.perf_counter() + self.checkpoint_every
        try:
            while not self.stopping.is_set():
                self.store_pending()
                owed = self.agent.updates_owed(np.array([self.task_seconds()]))
                if time.perf_counter() >= next_checkpoint:
                    self.checkpoint()
                    next_checkpoint = time.perf_counter() + self.checkpoint_every
                if not owed.any():
                    self.stopping.wait(0.002)
                    continue
                if self.fault is not None:
                    self.fault(int(self.agent.updates[0]))
                start = time.perf_counter()
                self.agent.update(np.minimum(owed, self.updates_per_call))
                self.published = _copy(self.agent.state)
                self.busy_seconds += time.perf_counter() - start
        except Exception as error:
            self.error = f"{type(error).__name__}: {error}"
            print(
                f"ctco: the learner failed; acting goes on with the last weights\n"
                f"{traceback.format_exc()}",
                file=sys.stderr,
            )
            self.agent.state = _copy(self.published)  # an update that raised may have eaten it
            self._store_and_checkpoint_only()

    def _store_and_checkpoint_only(self) -> None:
        """After a failure: no more updates, but the replay keeps every decision and the
        checkpoints go on (a later hard kill loses at most ``checkpoint_every``)."""
        next_checkpoint = time.perf_counter()
        try:
            while not self.stopping.wait(0.01):
                self.store_pending()
                if time.perf_counter() >= next_checkpoint:
                    self.checkpoint()
                    next_checkpoint = time.perf_counter() + self.checkpoint_every
        except Exception:
            print(f"ctco: storing decisions failed too\n{traceback.format_exc()}", file=sys.stderr)


def _copy(state: Any) -> Any:
    """A copy of a learner state that survives the next update (which donates its input)."""
    return jax.tree.map(jnp.copy, state)
