"""Gradient updates for a population of seeds: ``vmap`` over seeds, a loop over updates (one
lane: the seed's own update in a loop).

An agent supplies a pure single-seed ``update_step(state, batch) -> (state, metrics)``. This
module turns it into one jit-compiled call that runs ``n`` consecutive updates (1 to
``MAX_UPDATES_PER_CALL``) for the seeds of a population that owe them (``members``), leaving the
others untouched. Only those seeds are computed: seeds of one population owe updates at
different moments (FiGAR-SAC's repetitions end at different base steps), and computing every
seed with masks wasted up to half the learner's work. ``n`` is an argument of the compiled loop,
not part of its shape: the batches go in a buffer of one of the ``BUFFERS`` lengths (the
shortest that holds ``n``; the rest is padding the loop never reads), and a call for ``M`` of
the ``S`` seeds runs ``M`` rounded up to a power of two lanes (or ``S``; the extra lanes repeat
the first member's state and batch, so they compute what it computes, and are dropped). So a
population compiles at most ``len(BUFFERS) * (log2(S) + 2)`` programs (only the pairs that
occur: 21 for S = 30), a seed alone at most ``len(BUFFERS)``, and a debt of 7 updates is one
call, not four. Each seed's result does not depend on how its updates were grouped into calls
(bit for bit), nor on which other seeds shared a call up to float rounding: XLA may choose other
kernels for another number of lanes, and a call of one lane (a seed alone, or one member of a
population) runs the seed's own update without ``vmap``, which as a rule rounds differently from
the same seed's update among others.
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

MAX_UPDATES_PER_CALL = 64
BUFFERS = (1, 16, MAX_UPDATES_PER_CALL)
"""Lengths of the batch buffers a compiled call takes, shortest first: a call of one update
(what a one-step agent at 500 Hz makes between decisions) carries no padding, and the padding of
the others costs about 25 us per unused update of a 256-row batch, against about 10 ms for an
update of the default networks (copying the buffer in is what costs: measured)."""


def lanes(members: int, population: int) -> int:
    """How many seeds a call for ``members`` of ``population`` computes: the next power of two,
    or the whole population when that is no larger."""
    padded = 1 << max(members - 1, 0).bit_length()
    return population if padded >= population else padded


def updates_per_call(owed: int) -> int:
    """How many updates one call runs for a debt of ``owed``: all of it, up to
    `MAX_UPDATES_PER_CALL` (at least 1)."""
    return min(max(owed, 1), MAX_UPDATES_PER_CALL)


def buffer_length(updates: int) -> int:
    """The shortest of `BUFFERS` that holds ``updates`` batches."""
    if not 1 <= updates <= MAX_UPDATES_PER_CALL:
        raise ValueError(f"a call runs 1 to {MAX_UPDATES_PER_CALL} updates, got {updates}")
    return next(b for b in BUFFERS if b >= updates)


def padded(batches: Batch, length: int, lanes: np.ndarray | None = None) -> Batch:
    """``batches`` (``n`` along the first axis) in buffers of ``length``, with ``lanes`` (indices
    into the second axis) taken in one copy where given; the padding is zeros (never read: the
    loop runs ``n`` steps)."""
    out = {}
    for name, values in batches.items():
        values = np.asarray(values)
        if lanes is None and values.shape[0] == length:
            out[name] = values
            continue
        width = values.shape[1] if lanes is None else len(lanes)
        buffer = np.zeros((length, width, *values.shape[2:]), values.dtype)
        buffer[: values.shape[0]] = values if lanes is None else values[:, lanes]
        out[name] = buffer
    return out


def over_seeds(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``jax.vmap(fn)`` over the leading (seed) axis of every argument and result, except that
    one seed runs ``fn`` itself on its arguments without that axis. Vmapped over one seed, the
    matrix products become batched products of batch 1, and XLA's CPU backend compiled SAC's
    update with 14 transposes and 2.55 MB of copies per update, the seed's own update with none
    and 0.83 MB: about 8% of its time. Results agree with the vmapped ones to float rounding
    (other kernels)."""
    batched = jax.vmap(fn)

    def call(*args: Any) -> Any:
        if _axis_size(args[0], 0) != 1:
            return batched(*args)
        return _expanded(fn(*_squeezed(args, 0)), 0)

    return call


def _axis_size(tree: Any, axis: int) -> int:
    """The size of ``axis`` of the first leaf of ``tree`` (every leaf has the same)."""
    return int(jax.tree.leaves(tree)[0].shape[axis])


def _squeezed(tree: Any, axis: int) -> Any:
    return jax.tree.map(lambda x: jnp.squeeze(x, axis), tree)


def _expanded(tree: Any, axis: int) -> Any:
    return jax.tree.map(lambda x: jnp.expand_dims(x, axis), tree)


class PopulationLearner:
    """Runs vmapped updates in a loop for some seeds of a stacked population state (of one seed:
    its own update in a loop)."""

    def __init__(self, update_step: UpdateStep) -> None:
        # jitted once, so that each is traced once per lane count for all buffers and for the
        # metrics' shapes (nested in the programs below, they compile as if inlined)
        one_seed, some_seeds = jax.jit(update_step), jax.jit(jax.vmap(update_step))

        def run(state: State, batches: Batch, length: jax.Array) -> tuple[State, Any]:
            if _axis_size(state, 0) != 1:
                return loop_of_updates(some_seeds, state, batches, length)
            # one seed without vmap (see `over_seeds`): batches (buffer, 1, B, ...), metrics too
            seed, metrics = loop_of_updates(
                one_seed, _squeezed(state, 0), _squeezed(batches, 1), length
            )
            return _expanded(seed, 0), _expanded(metrics, 1)

        def loop_of_updates(
            step_fn: UpdateStep, state: State, batches: Batch, length: jax.Array
        ) -> tuple[State, Any]:
            """``scan(step_fn, state, batches[:length])`` as a loop whose trip count XLA does not
            see: one program serves every ``length`` up to the buffer's, and XLA cannot inline a
            loop of one step (whose update would then compile with other fusions and round
            differently, so that a run's results would depend on how its updates were
            grouped into calls). Metrics past ``length`` stay zero."""
            first = jax.tree.map(lambda x: x[0], batches)
            shapes = jax.eval_shape(step_fn, state, first)[1]
            steps = _axis_size(batches, 0)
            metrics = jax.tree.map(lambda m: jnp.zeros((steps, *m.shape), m.dtype), shapes)

            def step(i: jax.Array, carry: tuple[State, Any]) -> tuple[State, Any]:
                state, metrics = carry
                batch = jax.tree.map(
                    lambda x: jax.lax.dynamic_index_in_dim(x, i, 0, False), batches
                )
                state, new = step_fn(state, batch)
                put = lambda buf, v: jax.lax.dynamic_update_index_in_dim(buf, v, i, 0)  # noqa: E731
                return state, jax.tree.map(put, metrics, new)

            return jax.lax.fori_loop(0, length, step, (state, metrics))

        def run_some(
            state: State, batches: Batch, length: jax.Array, members: jax.Array
        ) -> tuple[State, Any]:
            some = jax.tree.map(lambda x: x[members], state)
            some, metrics = run(some, batches, length)
            return jax.tree.map(lambda x, y: x.at[members].set(y), state, some), metrics

        self._run_all = jax.jit(run, donate_argnums=0)
        self._run_some = jax.jit(run_some, donate_argnums=0)

    def update(
        self, state: State, batches: Batch, members: np.ndarray, population: int
    ) -> tuple[State, dict[str, np.ndarray]]:
        """Applies ``n`` updates to each seed in ``members`` (sorted indices into the population
        of ``population`` seeds), with ``batches`` of shape (n, len(members), B, ...), n from 1
        to `MAX_UPDATES_PER_CALL`.

        Returns the new state and, per metric, each seed's mean over its ``n`` updates (NaN for
        a seed not in ``members``).
        """
        members = np.asarray(members, dtype=np.int64)
        count = len(members)
        steps = _axis_size(batches, 0)
        length, buffer = np.int32(steps), buffer_length(steps)
        width, repeat = lanes(count, population), None
        if width > count:  # the first member repeated in the extra lanes
            repeat = np.concatenate([np.arange(count), np.zeros(width - count, np.int64)])
            members = members[repeat]
        batches = padded(batches, buffer, repeat)  # one copy, lanes and padding together
        if count == population:
            state, metrics = self._run_all(state, batches, length)
        else:
            state, metrics = self._run_some(state, batches, length, members)
        summary = {}
        for name, values in metrics.items():
            summary[name] = np.full(population, np.nan)
            summary[name][members[:count]] = np.asarray(values)[:steps, :count].mean(axis=0)
        return state, summary

    def compile_all(self, state: State, batches: Batch) -> None:
        """Compiles, without running, the program that `update` runs for the whole
        population on ``batches`` of these shapes (arrays or `jax.ShapeDtypeStruct`; the first
        axis one of `BUFFERS`)."""
        length = jax.ShapeDtypeStruct((), np.int32)
        self._run_all.lower(state, batches, length).compile()

    def programs(self) -> int:
        """How many programs the learner has compiled so far."""
        compiled: list[Any] = [self._run_all, self._run_some]
        return sum(int(f._cache_size()) for f in compiled)
