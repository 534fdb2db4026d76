"""A learned cost per decision: ``beta_h="auto"`` tunes CTCO's beta_h to a decision rate.

The thesis fixes beta_h, the penalty each decision pays in the critic's target (eq. 4.9, 4.11),
and notes (6.1) that the right value depends on the task's reward scale. With a target rate
``r*`` in decisions per task second, beta_h becomes the Lagrange multiplier of the constraint
"decide at most ``r*`` times per second":

    max_pi  E[return]   subject to   r(pi) <= r*,

where ``r`` is the rate at which the seed really decides: its executed decisions per task
second, measured over its recent task time (`RateMeter`: decisions and executed seconds, each
weighted by ``exp(-age / 30 s)``). As SAC's temperature follows its entropy target (on log
alpha), beta_h follows the rate target by dual steps on log beta_h, one per gradient update:

    log beta_h <- max(log BETA_H_FLOOR, log beta_h + eta * clip(log(r / r*), -c, c))

with ``c = log(r* / r_fewest)`` (`largest_error`): over a whole episode no policy decides less
often than ``r_fewest``, so the step down is at most about ``eta c``, and the step up is held to
it.

It rises while the agent decides more often than the target (each decision then costs more, so
the critic favours longer options) and falls geometrically towards 0 (to ``BETA_H_FLOOR``)
while the constraint is slack. The step is on the logarithms because (1) the right beta_h
depends on the task's reward scale by orders of magnitude (the reason it is learned), so its
steps are relative: one ``eta`` (``beta_h_lr``) serves any scale; (2) deciding twice as often as
asked and half as often move it by the same amount, up and down (a step on ``(r - r*) / r*``
rose up to three times faster than it could fall, and overshot: docs/ctco.md), as far as the
clip allows: unclipped, a young policy's burst of short options (10-18 decisions a second for a
minute) raised beta_h by up to ten times more than the slack after it could lower it, and beta_h
ran away; (3) it stays positive without a projection. The target, the rate and its window
are in task seconds, so 2 decisions per second mean the same at 50 and at 500 Hz, and with the
update rate in task seconds beta_h moves at the same speed per task second at every frequency.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

RATE_SECONDS = 30.0
"""The time constant of the measured decision rate, task seconds."""

BETA_H_FLOOR = 1e-6
"""The smallest learned beta_h: "0" for any reward scale ctco's tasks have (a step's reward is
at most dt), from which it can still climb (a multiplicative step could not leave 0)."""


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


class ShortEpisodes:
    """Whether a seed's episodes end so early that its target rate is out of reach.

    The target is refused at the start where a whole episode of the task's time limit
    allows no policy to meet it (`CTCO`); an episode that ends sooner (a task with
    termination, e.g. a fallen Hopper) allows fewer: one of ``T`` seconds needs at least
    ``ceil(T / d_longest) / T`` decisions a second. This keeps that rate's mean over each seed's
    recent episodes (weights ``(1 - 1 / EPISODES)^age``) and says so once per seed when it
    reaches the target after ``EPISODES`` episodes: beta_h then grows while they stay that
    short, and the clip only bounds how fast.
    """

    EPISODES = 10

    def __init__(self, population: int, longest: float, target: float) -> None:
        self.longest, self.target = longest, target
        self.seconds = np.zeros(population)
        self.fewest = np.zeros(population)
        self.episodes = np.zeros(population, np.int64)
        self.told = np.zeros(population, bool)

    def add(self, s: int, executed: float, episode_over: bool) -> str | None:
        """Seed index ``s`` ran a decision for ``executed`` seconds; at an episode's end, the
        warning to give (once per seed), else None."""
        self.seconds[s] += executed
        if not episode_over or self.seconds[s] <= 0:
            return None
        seconds, self.seconds[s] = self.seconds[s], 0.0
        fewest = np.ceil(seconds / self.longest - 1e-9) / seconds
        weight = 1.0 / min(self.episodes[s] + 1, self.EPISODES)
        self.fewest[s] += weight * (fewest - self.fewest[s])
        self.episodes[s] += 1
        if self.told[s] or self.episodes[s] < self.EPISODES or self.fewest[s] < self.target:
            return None
        self.told[s] = True
        return (
            f"its recent episodes allow no fewer than {self.fewest[s]:.3g} decisions per task "
            f"second (options of at most {self.longest:g} s; this one lasted {seconds:.3g} s): "
            f"target_decision_rate={self.target:g} is out of reach while they end this early, "
            "and beta_h grows"
        )


def dual_step(
    beta_h: jax.Array,
    rate: jax.Array,
    target: float,
    lr: float,
    bound: float | jax.Array = np.inf,
) -> jax.Array:
    """One dual step of log beta_h towards the target rate (module docstring), its error
    ``log(r / r*)`` clipped to ``+-bound`` (`largest_error`); no step while the seed has no
    measured rate."""
    rate = jax.lax.stop_gradient(rate)
    error = jnp.clip(jnp.log(jnp.maximum(rate, 1e-12) / target), -bound, bound)
    stepped = jnp.maximum(beta_h * jnp.exp(lr * error), BETA_H_FLOOR)
    return jnp.where(rate > 0, stepped, beta_h)


def largest_error(target: float, fewest: float) -> float:
    """The largest ``|log(r / r*)|`` a dual step takes: ``log(r* / fewest)``, the error of the
    slowest rate a policy can reach, so that beta_h never climbs faster than it can fall
    (unbounded where ``fewest`` is 0)."""
    return float(np.log(target / fewest)) if fewest > 0 else float("inf")
