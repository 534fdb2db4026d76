"""Decision replay for a population of seeds: one row per decision, numpy ring buffers.

Every seed has its own buffer (the arrays carry a leading seed axis). Sampling draws indices
uniformly with replacement, O(batch) per batch whatever the size, from a random stream keyed by
(the seed's entropy, the update's number): batch ``u`` of a seed is the same however the updates
are grouped into calls, and a resumed run needs no sampler state.
Rows are stored as float32 (images, later, as uint8); ``nbytes_per_row`` reports the memory.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import DTypeLike

Fields = Mapping[str, tuple[tuple[int, ...], DTypeLike]]


class Replay:
    """Ring buffers of ``capacity`` rows per seed; ``fields`` maps name -> (shape, dtype)."""

    def __init__(self, fields: Fields, capacity: int, seeds: int) -> None:
        if capacity < 1:
            raise ValueError(f"replay capacity must be >= 1 row, got {capacity}")
        self.capacity = int(capacity)
        self.seeds = int(seeds)
        self.data = {
            name: np.zeros((self.seeds, self.capacity, *shape), dtype=dtype)
            for name, (shape, dtype) in fields.items()
        }
        self.size = np.zeros(self.seeds, dtype=np.int64)
        self.cursor = np.zeros(self.seeds, dtype=np.int64)

    @property
    def nbytes_per_row(self) -> int:
        return sum(a[0, 0].nbytes for a in self.data.values())

    def add(self, seed: int, row: Mapping[str, Any]) -> None:
        """Stores one row for ``seed``, overwriting the oldest once the buffer is full."""
        i = self.cursor[seed]
        for name, array in self.data.items():
            array[seed, i] = row[name]
        self.cursor[seed] = (i + 1) % self.capacity
        self.size[seed] = min(self.size[seed] + 1, self.capacity)

    def sample(
        self,
        entropy: list[int],
        first_update: np.ndarray,
        counts: np.ndarray,
        batch_size: int,
    ) -> dict[str, np.ndarray]:
        """Batches of shape ``(max(counts), seeds, batch_size, ...)``.

        Seed ``s`` gets the batches of its updates ``first_update[s] ... + counts[s] - 1``; the
        slots beyond ``counts[s]`` hold row 0 and must be masked by the learner.
        """
        n = int(counts.max())
        index = np.zeros((n, self.seeds, batch_size), dtype=np.int64)
        for s in range(self.seeds):
            for i in range(int(counts[s])):
                rng = np.random.default_rng((entropy[s], int(first_update[s]) + i))
                index[i, s] = rng.integers(0, self.size[s], batch_size)
        seed_index = np.arange(self.seeds)[None, :, None]
        return {name: array[seed_index, index] for name, array in self.data.items()}

    def state(self) -> dict[str, Any]:
        """Everything needed to restore the buffer exactly (only the filled rows)."""
        filled = int(self.size.max())
        return {
            "data": {k: v[:, :filled] for k, v in self.data.items()},
            "size": self.size.copy(),
            "cursor": self.cursor.copy(),
        }

    def load_state(self, state: Mapping[str, Any]) -> None:
        for name, array in self.data.items():
            rows = state["data"][name]
            array[:, : rows.shape[1]] = rows
        self.size[:] = state["size"]
        self.cursor[:] = state["cursor"]
