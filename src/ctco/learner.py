"""Gradient updates for a population of seeds: ``vmap`` over seeds, ``scan`` over updates, masks.

An agent supplies a pure single-seed ``update_step(state, batch) -> (state, metrics)``. This
module turns it into one jit-compiled call that runs ``L`` consecutive updates for every seed of
a population at once, where each seed ``s`` applies only its first ``counts[s]`` of them (the
others leave its state untouched). ``L`` is always one of ``CHUNKS``, so at most four programs
are ever compiled, and each seed's result does not depend on how its updates were chunked.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

State = Any
Batch = dict[str, Any]
UpdateStep = Callable[[State, Batch], tuple[State, dict[str, jax.Array]]]

CHUNKS = (64, 16, 4, 1)
"""Updates per compiled call, largest first."""


def chunk_size(owed: int) -> int:
    """The largest chunk length not above ``owed`` (>= 1)."""
    return next(c for c in CHUNKS if c <= max(owed, 1))


class PopulationLearner:
    """Runs masked, vmapped, scanned updates of a stacked population state."""

    def __init__(self, update_step: UpdateStep) -> None:
        def masked_step(state: State, inputs: tuple[Batch, jax.Array]) -> tuple[State, Any]:
            batch, active = inputs
            new_state, metrics = jax.vmap(update_step)(state, batch)
            keep = jax.tree.map(
                lambda new, old: jnp.where(_expand(active, new), new, old), new_state, state
            )
            return keep, metrics

        def run(state: State, batches: Batch, active: jax.Array) -> tuple[State, Any]:
            return jax.lax.scan(masked_step, state, (batches, active))

        self._run = jax.jit(run, donate_argnums=0)

    def update(
        self, state: State, batches: Batch, counts: np.ndarray
    ) -> tuple[State, dict[str, np.ndarray]]:
        """Applies ``counts[s]`` updates to seed ``s`` using ``batches`` of shape (L, S, B, ...).

        Returns the new state and, per metric, the mean over each seed's applied updates
        (NaN for a seed that had none).
        """
        length = next(iter(batches.values())).shape[0]
        active = np.arange(length)[:, None] < np.asarray(counts)[None, :]
        state, metrics = self._run(state, batches, jnp.asarray(active))
        summary = {}
        applied = active.sum(axis=0)
        for name, values in metrics.items():
            v = np.asarray(values)
            with np.errstate(invalid="ignore", divide="ignore"):
                summary[name] = np.where(active, v, 0.0).sum(axis=0) / applied
        return state, summary


def _expand(mask: jax.Array, like: jax.Array) -> jax.Array:
    return mask.reshape(mask.shape + (1,) * (like.ndim - 1))
