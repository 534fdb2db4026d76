"""Gradient updates for a population of seeds: ``vmap`` over seeds, ``scan`` over updates.

An agent supplies a pure single-seed ``update_step(state, batch) -> (state, metrics)``. This
module turns it into one jit-compiled call that runs ``L`` consecutive updates for the seeds of
a population that owe them (``members``), leaving the others untouched. Only those seeds are
computed: seeds of one population owe updates at different moments (FiGAR-SAC's repetitions end
at different base steps), and computing every seed with masks wasted up to half the learner's
work. ``L`` is always one of ``CHUNKS``, so a population of ``S`` seeds compiles at most
``len(CHUNKS) * S`` programs (only the pairs that occur), and each seed's result does not depend
on how its updates were chunked or on which other seeds shared a call (up to float rounding:
XLA may choose other kernels for another number of seeds).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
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
    """Runs vmapped, scanned updates of some seeds of a stacked population state."""

    def __init__(self, update_step: UpdateStep) -> None:
        def run(state: State, batches: Batch) -> tuple[State, Any]:
            return jax.lax.scan(jax.vmap(update_step), state, batches)

        def run_some(state: State, batches: Batch, members: jax.Array) -> tuple[State, Any]:
            some = jax.tree.map(lambda x: x[members], state)
            some, metrics = run(some, batches)
            return jax.tree.map(lambda x, y: x.at[members].set(y), state, some), metrics

        self._run_all = jax.jit(run, donate_argnums=0)
        self._run_some = jax.jit(run_some, donate_argnums=0)

    def update(
        self, state: State, batches: Batch, members: np.ndarray, population: int
    ) -> tuple[State, dict[str, np.ndarray]]:
        """Applies ``L`` updates to each seed in ``members`` (sorted indices into the population
        of ``population`` seeds), with ``batches`` of shape (L, len(members), B, ...).

        Returns the new state and, per metric, each seed's mean over its ``L`` updates (NaN for
        a seed not in ``members``).
        """
        members = np.asarray(members, dtype=np.int64)
        if len(members) == population:
            state, metrics = self._run_all(state, batches)
        else:
            state, metrics = self._run_some(state, batches, members)
        summary = {}
        for name, values in metrics.items():
            summary[name] = np.full(population, np.nan)
            summary[name][members] = np.asarray(values).mean(axis=0)
        return state, summary
