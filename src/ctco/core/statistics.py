"""Means over seeds (or episodes) and their 95% intervals.

The interval is Student's t interval, mean +- t(0.975, n - 1) s / sqrt(n): with the 5 seeds
of a reduced run t is 2.78, so the normal approximation's 1.96 would make it 30% too narrow;
with the thesis' 30 seeds the two differ by 4% (t = 2.05).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import special  # Student's t; scipy.stats has the same, but takes 1 s more to import


def t_factor(count: Any) -> np.ndarray:
    """t(0.975, n - 1) for each count n (nan where n < 2)."""
    n = np.asarray(count, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        return np.where(n >= 2, special.stdtrit(np.maximum(n - 1, 1), 0.975), np.nan)


def half_width(std: Any, count: Any) -> np.ndarray:
    """Half-widths of 95% intervals from sample standard deviations (ddof 1) and counts."""
    n = np.asarray(count, dtype=np.float64)
    return t_factor(n) * np.asarray(std) / np.sqrt(np.maximum(n, 1))


def finite_mean(values: Any) -> float:
    """The mean of the finite values (NaN: a measure an episode did not have), NaN if none."""
    finite = np.asarray(values, dtype=np.float64)
    finite = finite[np.isfinite(finite)]
    return float(finite.mean()) if finite.size else float("nan")


def mean_and_interval(values: Any) -> tuple[float, float]:
    """Mean and the half-width of its 95% interval (Student's t; nan for one value)."""
    x = np.asarray(values, dtype=np.float64)
    if x.size < 2:
        return float(x.mean()), float("nan")
    return float(x.mean()), float(half_width(x.std(ddof=1), x.size))


def welch_difference(a: Any, b: Any) -> tuple[float, float, float]:
    """``mean(a) - mean(b)`` of two independent samples, the half-width of its 95% interval and
    the two-sided p value of Welch's t test (unequal variances; Welch-Satterthwaite degrees of
    freedom). nan for the interval and p where a sample has fewer than 2 values; p is 0 (1)
    for a nonzero (zero) difference of two samples without spread."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    diff = float(x.mean() - y.mean()) if x.size and y.size else float("nan")
    if x.size < 2 or y.size < 2:
        return diff, float("nan"), float("nan")
    va, vb = x.var(ddof=1) / x.size, y.var(ddof=1) / y.size
    se = float(np.sqrt(va + vb))
    if se == 0.0:
        return diff, 0.0, 0.0 if diff else 1.0
    df = (va + vb) ** 2 / (va**2 / (x.size - 1) + vb**2 / (y.size - 1))
    half = float(special.stdtrit(df, 0.975)) * se
    return diff, half, float(2.0 * special.stdtr(df, -abs(diff) / se))
