"""A learned cost per decision: ``beta_h="auto"`` tunes CTCO's beta_h to a decision rate.

The thesis fixes beta_h, the penalty each decision pays in the critic's target (eq. 4.9, 4.11),
and notes (6.1) that the right value depends on the task's reward scale. With a target rate
``r*`` in decisions per task second, beta_h becomes the Lagrange multiplier of the constraint
"decide at most ``r*`` times per second":

    max_pi  E[return]   subject to   r(pi) <= r*,

where ``r`` is the rate at which the seed really decides: its executed decisions per task
second, measured over its recent task time (`RateMeter`: decisions and executed seconds, each
weighted by ``exp(-age / 30 s)``). As SAC's temperature follows its entropy target, beta_h
follows the rate target by projected dual gradient steps, one per gradient update:

    beta_h <- max(0, beta_h + eta * (r - r*) / r*)

It rises while the agent decides more often than the target (each decision then costs more, so
the critic favours longer options) and falls towards 0 while the constraint is slack. The error
is relative, so ``eta`` (``beta_h_lr``) is in units of beta_h per update whatever the target;
the target, the rate and its window are in task seconds, so 2 decisions per second mean the
same at 50 and at 500 Hz, and with the update rate in task seconds beta_h moves at the same
speed per task second at every frequency.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

RATE_SECONDS = 30.0
"""The time constant of the measured decision rate, task seconds."""


class RateMeter:
    """Each seed's recent decision rate, from its executed decisions."""

    def __init__(self, population: int, seconds: float = RATE_SECONDS) -> None:
        self.window = seconds
        self.decisions = np.zeros(population)
        self.seconds = np.zeros(population)

    def add(self, s: int, executed: float) -> None:
        """Seed index ``s`` made a decision that ran ``executed`` seconds: what came before
        it is ``executed`` seconds older."""
        decay = np.exp(-executed / self.window)
        self.decisions[s] = self.decisions[s] * decay + 1.0
        self.seconds[s] = self.seconds[s] * decay + executed

    def rate(self) -> np.ndarray:
        """Decisions per task second of each seed (0 before its first decision)."""
        return np.divide(
            self.decisions, self.seconds, out=np.zeros_like(self.seconds), where=self.seconds > 0
        )

    def state(self) -> dict[str, np.ndarray]:
        return {"decisions": self.decisions.copy(), "seconds": self.seconds.copy()}

    def load_state(self, state: dict[str, np.ndarray]) -> None:
        self.decisions = np.asarray(state["decisions"], np.float64).copy()
        self.seconds = np.asarray(state["seconds"], np.float64).copy()


def dual_step(beta_h: jax.Array, rate: jax.Array, target: float, lr: float) -> jax.Array:
    """One projected dual gradient step of beta_h towards the target rate (module docstring)."""
    step = lr * (jax.lax.stop_gradient(rate) - target) / target
    return jnp.maximum(beta_h + step, 0.0)
