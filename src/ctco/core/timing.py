"""Seconds, steps and discounts: the continuous-time protocol (thesis 5.1).

This is the one place with arithmetic between physical time and step counts.
Everything inside ctco is in seconds; frequencies (Hz) appear only at the edges.

- A base step lasts ``dt = 1 / hz`` seconds.
- Discounting is in physical time: ``rho`` per second, so one base step discounts by
  ``gamma_step = exp(-rho * dt)`` and ``k`` base steps by ``gamma_step ** k``.
- Rewards returned by ctco tasks are reward *rates* times ``dt``, so the sum of an
  episode's rewards is the integral of the reward rate over time, and the discounted
  sum approximates ``integral exp(-rho t) r(t) dt`` (thesis eq. 5.1).
"""

from __future__ import annotations

import math
import numbers

import numpy as np
from numpy.typing import ArrayLike, NDArray

RHO: float = 0.4
"""Default discount rate per second (thesis 5.1.1: rho = 0.4 for every task)."""

STEP_TOLERANCE = 1e-9
"""Relative slack when a duration is compared with a whole number of steps: 0.06 / 0.02 is
2.9999999999999996 in floating point and must count as 3 steps, not be rounded up to 4."""


def check_positive(name: str, value: float) -> float:
    """``value`` as a float; a ValueError naming it unless it is a finite number > 0 (not a
    bool: ``hz=True`` is a mistake, not 1 Hz)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return value


def dt_from_hz(hz: float) -> float:
    """Seconds per base step for an interaction frequency in Hz."""
    return 1.0 / check_positive("hz", hz)


def gamma_step(dt: float, rho: float = RHO) -> float:
    """Discount of one base step of ``dt`` seconds: ``exp(-rho * dt)`` (thesis 5.1.1)."""
    check_positive("dt", dt)
    if not math.isfinite(rho) or rho < 0.0:
        raise ValueError(f"rho must be a finite number >= 0 (per second), got {rho!r}")
    return math.exp(-rho * dt)


def discount(steps: ArrayLike, dt: float, rho: float = RHO) -> NDArray[np.float64]:
    """Discount of ``steps`` base steps: ``gamma_step ** steps = exp(-rho * steps * dt)``."""
    return np.exp(-rho * dt * np.asarray(steps, dtype=np.float64))


def option_steps(duration: ArrayLike, dt: float) -> NDArray[np.int64]:
    """Base steps an option of ``duration`` seconds runs: ``max(1, ceil(d / dt))`` (thesis eq. 4.2).

    Durations that are a whole number of steps up to floating-point noise count as that number.
    """
    check_positive("dt", dt)
    d = np.asarray(duration, dtype=np.float64)
    if not np.all(np.isfinite(d)) or np.any(d < 0.0):
        raise ValueError(f"option durations must be finite and >= 0 seconds, got {duration!r}")
    steps = np.ceil(d / dt * (1.0 - STEP_TOLERANCE))
    return np.maximum(steps, 1).astype(np.int64)


def whole_steps(seconds: float, dt: float, what: str = "duration") -> int:
    """The number of base steps in ``seconds``; raises unless it is a whole number of steps."""
    check_positive(what, seconds)
    check_positive("dt", dt)
    steps = seconds / dt
    rounded = round(steps)
    if rounded < 1 or abs(steps - rounded) > STEP_TOLERANCE * max(1.0, steps):
        raise ValueError(
            f"{what} of {seconds!r} s is not a whole number of base steps of {dt!r} s "
            f"({steps:.6g} steps)"
        )
    return int(rounded)


def discounted_return(rewards: ArrayLike, dt: float, rho: float = RHO) -> float:
    """Discounted return from the start of an episode: ``sum_t gamma_step^t r_t`` (eq. 5.1).

    ``rewards`` are what ctco tasks return, i.e. already multiplied by ``dt``.
    """
    r = np.asarray(rewards, dtype=np.float64)
    return float(np.dot(discount(np.arange(r.size), dt, rho), r))


def integral_return(rewards: ArrayLike) -> float:
    """Undiscounted return ``sum_t r_t``: the integral of the reward rate over the episode."""
    return float(np.sum(np.asarray(rewards, dtype=np.float64)))
