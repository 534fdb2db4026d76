"""Gradient updates for a population of seeds: ``vmap`` over seeds, ``scan`` over updates.

An agent supplies a pure single-seed ``update_step(state, batch) -> (state, metrics)``. This
module turns it into one jit-compiled call that runs ``L`` consecutive updates for the seeds of
a population that owe them (``members``), leaving the others untouched. Only those seeds are
computed: seeds of one population owe updates at different moments (FiGAR-SAC's repetitions end
at different base steps), and computing every seed with masks wasted up to half the learner's
work. ``L`` is always one of ``CHUNKS``, and a call for ``M`` of the ``S`` seeds runs ``M``
rounded up to a power of two (or ``S``; the extra lanes repeat the first member's state and
batch, so they compute what it computes, and are dropped), so a population compiles at most
``len(CHUNKS) * (log2(S) + 2)`` programs (only the pairs that occur: 28 for S = 30, where one
program per member count could be 120). Each seed's result does not depend on how its updates
were chunked or on which other seeds shared a call (up to float rounding: XLA may choose other
kernels for another number of lanes).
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


def lanes(members: int, population: int) -> int:
    """How many seeds a call for ``members`` of ``population`` computes: the next power of two,
    or the whole population when that is no larger."""
    padded = 1 << max(members - 1, 0).bit_length()
    return population if padded >= population else padded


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
        count = len(members)
        if count == population:
            state, metrics = self._run_all(state, batches)
        else:
            width = lanes(count, population)
            if width > count:  # repeat the first member in the extra lanes
                repeat = np.concatenate([np.arange(count), np.zeros(width - count, np.int64)])
                members = members[repeat]
                batches = {k: np.asarray(v)[:, repeat] for k, v in batches.items()}
            state, metrics = self._run_some(state, batches, members)
        summary = {}
        for name, values in metrics.items():
            summary[name] = np.full(population, np.nan)
            summary[name][members[:count]] = np.asarray(values)[:, :count].mean(axis=0)
        return state, summary

    def compile_all(self, state: State, batches: Batch) -> None:
        """Compiles, without running, the program that `update` runs for the whole
        population on ``batches`` of these shapes (arrays or `jax.ShapeDtypeStruct`)."""
        self._run_all.lower(state, batches).compile()

    def programs(self) -> int:
        """How many programs the learner has compiled so far."""
        compiled: list[Any] = [self._run_all, self._run_some]
        return sum(int(f._cache_size()) for f in compiled)
