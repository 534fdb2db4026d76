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


def mean_and_interval(values: Any) -> tuple[float, float]:
    """Mean and the half-width of its 95% interval (Student's t; nan for one value)."""
    x = np.asarray(values, dtype=np.float64)
    if x.size < 2:
        return float(x.mean()), float("nan")
    return float(x.mean()), float(half_width(x.std(ddof=1), x.size))
