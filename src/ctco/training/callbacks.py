"""Callbacks for `learn`, in Stable-Baselines3's shape: an object with ``on_...`` methods.

The loop calls ``callback(event)`` with ``event = {"kind", "row", "agent"}`` after every
decision ("decision": seed, task seconds, executed and chosen duration, steps, reward,
updates), training episode ("episode": a metrics.csv row) and evaluation ("eval": an eval.csv
row); a plain function of the event works too. Returning False from any of them stops the run
at the end of that round, with a checkpoint, as Ctrl-C does.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


class Callback:
    """Override what you need; each method gets the row and the agent."""

    def on_decision(self, row: dict[str, Any], agent: Any) -> bool | None:
        """After every decision of every seed."""
        return None

    def on_episode_end(self, row: dict[str, Any], agent: Any) -> bool | None:
        """After every training episode of every seed."""
        return None

    def on_evaluation(self, row: dict[str, Any], agent: Any) -> bool | None:
        """After every evaluation (one seed's deterministic episodes)."""
        return None

    def __call__(self, event: dict[str, Any]) -> bool | None:
        method = {
            "decision": self.on_decision,
            "episode": self.on_episode_end,
            "eval": self.on_evaluation,
        }[event["kind"]]
        return method(event["row"], event["agent"])


class CallbackList(Callback):
    """Several callbacks, each called in order; the run stops if any returns False."""

    def __init__(self, callbacks: Sequence[Any]) -> None:
        self.callbacks = list(callbacks)

    def __call__(self, event: dict[str, Any]) -> bool | None:
        answers = [callback(event) for callback in self.callbacks]
        return False if any(a is False for a in answers) else None


class StopOnEvaluationReturn(Callback):
    """Stops training once an evaluation's mean discounted return reaches ``threshold``
    (SB3's StopTrainingOnRewardThreshold, in ctco's discounted returns)."""

    def __init__(self, threshold: float) -> None:
        self.threshold = float(threshold)

    def on_evaluation(self, row: dict[str, Any], agent: Any) -> bool | None:
        return False if row["discounted_return_mean"] >= self.threshold else None
