"""A learned cost per decision: ``beta_h="auto"`` tunes CTCO's beta_h to a decision rate.

The thesis fixes beta_h, the penalty each decision pays in the critic's target (eq. 4.9, 4.11),
and notes (6.1) that the right value depends on the task's reward scale. With a target rate
``r*`` in decisions per task second, beta_h becomes the Lagrange multiplier of the constraint
"decide at most ``r*`` times per second":

    max_pi  E[return]   subject to   r(pi) <= r*,
    r(pi) = 1 / E_{s ~ replay, d ~ pi(.|s)} [k(d) dt],     k(d) = max(1, ceil(d / dt)),

the long-run rate of options whose executed durations are ``k(d) dt`` seconds. As SAC's
temperature follows its entropy target, beta_h follows the rate target by projected dual
gradient steps, one per gradient update, on the rate measured from the current policy's
durations on the update's batch:

    beta_h <- max(0, beta_h + eta * (r - r*) / r*)

It rises while the agent decides more often than the target (each decision then costs more, so
the critic favours longer options) and falls towards 0 while the constraint is slack. The error
is relative, so ``eta`` (``beta_h_lr``) is in units of beta_h per update whatever the target;
both the target and the rate are in task seconds, so 2 decisions per second mean the same at
50 and at 500 Hz, and with the update rate in task seconds beta_h moves at the same speed per
task second at every frequency.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ctco.core.timing import STEP_TOLERANCE


def executed_seconds(d: jax.Array, dt: float) -> jax.Array:
    """``k(d) * dt``: the seconds an option of ``d`` seconds runs (as `option_steps`)."""
    steps = jnp.maximum(jnp.ceil(d / dt * (1.0 - STEP_TOLERANCE)), 1.0)
    return steps * dt


def decision_rate(d: jax.Array, dt: float) -> jax.Array:
    """Decisions per task second of options of durations ``d``: ``1 / mean(k(d) dt)``."""
    return 1.0 / jnp.mean(executed_seconds(d, dt))


def dual_step(beta_h: jax.Array, rate: jax.Array, target: float, lr: float) -> jax.Array:
    """One projected dual gradient step of beta_h towards the target rate (module docstring)."""
    step = lr * (jax.lax.stop_gradient(rate) - target) / target
    return jnp.maximum(beta_h + step, 0.0)
