"""Open-loop continuous options: normalized radial-basis-function trajectories (thesis 4.1.2).

An option is a parameter matrix ``omega`` of shape ``(action_dim, n_rbf)`` and a duration ``d``
in seconds. It runs ``k = option_steps(d, dt)`` base steps; the action at base step ``j`` is
(eq. 4.5)

    a_j = phi(j * dt / d) @ omega[i, :]    for each action dimension i,

where ``phi`` is the normalized RBF basis of eq. 4.6. Because the basis is normalized (its
features are positive and sum to 1), every action is a convex combination of the entries of
``omega`` and stays inside the action bounds whenever ``omega`` does. With one RBF the option
is a constant action: action repetition.

The thesis leaves centres and widths open; as in the authors' code, the centres are
``linspace(-0.5/N, 1 + 0.5/N, N)`` and the standard deviation is ``(1 + 1/N) / (N * sqrt(2))``.
A flat ``omega`` vector of length ``action_dim * n_rbf`` is laid out row-major: the first
``n_rbf`` entries belong to action dimension 0.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ctco.core.timing import check_positive, option_steps


def _check_n_rbf(n_rbf: int) -> int:
    if isinstance(n_rbf, bool) or not isinstance(n_rbf, int | np.integer) or n_rbf < 1:
        raise ValueError(f"n_rbf must be an integer >= 1, got {n_rbf!r}")
    return int(n_rbf)


def rbf_centres(n_rbf: int) -> NDArray[np.float64]:
    """Centres ``c_j`` of the ``n_rbf`` basis functions on normalized time (eq. 4.6)."""
    n = _check_n_rbf(n_rbf)
    return np.linspace(-0.5 / n, 1.0 + 0.5 / n, n)


def rbf_std(n_rbf: int) -> float:
    """Standard deviation ``sqrt(h_j)`` shared by all basis functions (eq. 4.6)."""
    n = _check_n_rbf(n_rbf)
    return (1.0 + 1.0 / n) / (n * math.sqrt(2.0))


def rbf_features(x: ArrayLike, n_rbf: int) -> NDArray[np.float64]:
    """Normalized RBF features ``phi(x)`` of eq. 4.6 at normalized times ``x = t / d``.

    Returns an array of shape ``x.shape + (n_rbf,)`` whose last axis sums to 1.
    """
    centres = rbf_centres(n_rbf)
    h = rbf_std(n_rbf) ** 2
    z = -((np.asarray(x, dtype=np.float64)[..., None] - centres) ** 2) / (2.0 * h)
    # Subtracting the maximum before exp leaves the ratio unchanged and avoids 0/0 far from [0, 1].
    w = np.exp(z - z.max(axis=-1, keepdims=True))
    return w / w.sum(axis=-1, keepdims=True)


def as_omega(omega: ArrayLike, action_dim: int) -> NDArray[np.float64]:
    """``omega`` as a ``(action_dim, n_rbf)`` matrix, from a flat vector or a matrix."""
    w = np.asarray(omega, dtype=np.float64)
    if w.ndim == 1:
        if w.size == 0 or w.size % action_dim:
            raise ValueError(
                f"a flat omega must have a multiple of action_dim={action_dim} entries, "
                f"got {w.size}"
            )
        return w.reshape(action_dim, w.size // action_dim)
    if w.ndim != 2 or w.shape[0] != action_dim:
        raise ValueError(f"omega must have shape ({action_dim}, n_rbf), got {w.shape}")
    return w


def action_at(omega: ArrayLike, t: ArrayLike, duration: float) -> NDArray[np.float64]:
    """Actions of the option ``(omega, duration)`` at times ``t`` (seconds from its start), eq. 4.5.

    ``omega`` has shape ``(action_dim, n_rbf)``; returns shape ``t.shape + (action_dim,)``.
    """
    d = check_positive("option duration", duration)
    return _actions_at_normalized_times(omega, np.asarray(t, dtype=np.float64) / d)


def _actions_at_normalized_times(omega: ArrayLike, x: ArrayLike) -> NDArray[np.float64]:
    w = np.asarray(omega, dtype=np.float64)
    if w.ndim != 2:
        raise ValueError(f"omega must have shape (action_dim, n_rbf), got {w.shape}")
    return rbf_features(x, w.shape[1]) @ w.T


def option_actions(omega: ArrayLike, duration: float, dt: float) -> NDArray[np.float64]:
    """The whole action sequence of an option at base step ``dt``: shape ``(k, action_dim)``.

    ``k = max(1, ceil(duration / dt))``; step ``j`` uses time ``j * dt`` (eq. 4.2 and 4.5).
    A duration of 0 (a sigmoid that underflowed) is one step at normalized time 0.
    """
    k = int(option_steps(duration, dt))
    x = np.arange(k) * dt / duration if duration > 0 else np.zeros(1, dtype=np.float64)
    return _actions_at_normalized_times(omega, x)


REMAINDER_GRID = 64
"""Normalized times at which `remaining_option` fits the rest of an option."""


def remaining_option(
    omega: ArrayLike, duration: float, elapsed: float
) -> tuple[NDArray[np.float64], float]:
    """The rest of the option ``(omega, duration)`` after ``elapsed`` seconds, as an option of
    its own: ``(omega_rest, duration - elapsed)`` with ``omega_rest`` the least-squares fit of
    the remaining trajectory ``a(elapsed + u * (duration - elapsed))``, ``u`` in [0, 1], on the
    same normalized basis (eq. 4.5, 4.6), clipped to the range of ``omega``'s own entries.

    Exact for one RBF (a constant action's rest is the same constant) and at ``elapsed = 0``;
    for more RBFs the rest of a trajectory is in general not one of the basis' trajectories, and
    this is the closest one. Interruption asks the critic about it (docs/ctco.md).
    """
    w = np.asarray(omega, dtype=np.float64)
    if w.ndim != 2:
        raise ValueError(f"omega must have shape (action_dim, n_rbf), got {w.shape}")
    d = check_positive("option duration", duration)
    if not 0.0 <= elapsed < d:
        raise ValueError(f"elapsed must be in [0, {d:g}) seconds, got {elapsed!r}")
    if elapsed == 0.0:
        return w.copy(), d
    rest = d - elapsed
    u = np.linspace(0.0, 1.0, REMAINDER_GRID)
    target = _actions_at_normalized_times(w, (elapsed + u * rest) / d)  # (grid, action_dim)
    basis = rbf_features(u, w.shape[1])  # (grid, n_rbf)
    fit, *_ = np.linalg.lstsq(basis, target, rcond=None)
    low, high = w.min(axis=1, keepdims=True), w.max(axis=1, keepdims=True)
    return np.clip(fit.T, low, high), rest
