"""Decision replay for a population of seeds: one row per decision, numpy ring buffers.

Every seed has its own buffer (the arrays carry a leading seed axis). Sampling draws indices
uniformly with replacement, O(batch) per batch whatever the size, from the random stream
``(the seed's entropy, REPLAY_BATCH, the update's number)`` (`ctco.core.random_streams`):
batch ``u`` of a seed is the same however the updates are grouped into calls, and a resumed run
needs no sampler state.
Rows are stored as float32; ``nbytes_per_row`` reports the memory per stored decision.

Images are stored once, as uint8, in a ring of frames beside the rows (``frames=`` names the
image fields, e.g. ``image`` and ``next_image``): a row holds the frames' numbers, and the image
a decision starts from is the one the previous decision ended on, so each frame is written once
(plus one per episode start). The ring holds ``capacity + capacity // 4 + 1`` frames: room for
every row's two frames unless episodes average fewer than four decisions; a row whose frame was
overwritten is never sampled (the draw is repeated from the same stream).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import DTypeLike

from ctco.core.random_streams import Purpose, stream

Fields = Mapping[str, tuple[tuple[int, ...], DTypeLike]]


class Replay:
    """Ring buffers of ``capacity`` rows per seed; ``fields`` maps name -> (shape, dtype);
    the fields named in ``frames`` (all of one image shape, uint8) go to the frame ring."""

    def __init__(
        self, fields: Fields, capacity: int, seeds: int, frames: tuple[str, ...] = ()
    ) -> None:
        if capacity < 1:
            raise ValueError(f"replay capacity must be >= 1 row, got {capacity}")
        self.capacity = int(capacity)
        self.seeds = int(seeds)
        self.frame_fields = tuple(frames)
        self.data = {
            name: np.zeros((self.seeds, self.capacity, *shape), dtype=dtype)
            for name, (shape, dtype) in fields.items()
            if name not in self.frame_fields
        }
        self.size = np.zeros(self.seeds, dtype=np.int64)
        self.cursor = np.zeros(self.seeds, dtype=np.int64)
        if self.frame_fields:
            shapes = {tuple(fields[name][0]) for name in self.frame_fields}
            if len(shapes) != 1:
                raise ValueError(f"frame fields {self.frame_fields} must share one image shape")
            self.frame_capacity = self.capacity + self.capacity // 4 + 1
            self.frames = np.zeros((self.seeds, self.frame_capacity, *shapes.pop()), np.uint8)
            for name in self.frame_fields:  # the row keeps the frame's number
                self.data[name] = np.full((self.seeds, self.capacity), -1, np.int64)
            self.frames_written = np.zeros(self.seeds, dtype=np.int64)

    @property
    def nbytes_per_row(self) -> int:
        """Bytes per stored decision: the row, and one frame if images are stored."""
        frame = self.frames[0, 0].nbytes if self.frame_fields else 0
        return sum(a[0, 0].nbytes for a in self.data.values()) + frame

    def add(self, seed: int, row: Mapping[str, Any]) -> None:
        """Stores one row for ``seed``, overwriting the oldest once the buffer is full."""
        i = self.cursor[seed]
        for name, array in self.data.items():
            array[seed, i] = (
                self._frame_number(seed, row[name]) if name in self.frame_fields else row[name]
            )
        self.cursor[seed] = (i + 1) % self.capacity
        self.size[seed] = min(self.size[seed] + 1, self.capacity)

    def _frame_number(self, seed: int, image: Any) -> int:
        """The number of ``image`` in the frame ring: the newest frame if it is the same image
        (a decision starts where the previous one ended), else a newly written one."""
        newest = self.frames_written[seed] - 1
        slot = self.frames[seed, newest % self.frame_capacity]
        if newest >= 0 and np.array_equal(slot, image):
            return int(newest)
        number = int(self.frames_written[seed])
        self.frames[seed, number % self.frame_capacity] = image
        self.frames_written[seed] += 1
        return number

    def _usable(self, seed: int, index: np.ndarray) -> np.ndarray:
        """Whether the rows at ``index`` still have all their frames in the ring."""
        oldest = self.frames_written[seed] - self.frame_capacity
        return np.all(
            [self.data[name][seed, index] >= oldest for name in self.frame_fields], axis=0
        )

    def sample(
        self,
        members: np.ndarray,
        entropy: list[int],
        first_update: np.ndarray,
        length: int,
        batch_size: int,
    ) -> dict[str, np.ndarray]:
        """Batches of shape ``(length, len(members), batch_size, ...)``.

        Seed ``s`` of ``members`` gets the batches of its updates ``first_update[s] ...
        first_update[s] + length - 1``; each update's rows are drawn from the seed's own stream
        ``(entropy[s], REPLAY_BATCH, update index)``, so they do not depend on which seeds
        share the call.
        """
        members = np.asarray(members, dtype=np.int64)
        index = np.zeros((length, len(members), batch_size), dtype=np.int64)
        for j, s in enumerate(members):
            for i in range(length):
                rng = stream(entropy[s], Purpose.REPLAY_BATCH, int(first_update[s]) + i)
                index[i, j] = rng.integers(0, self.size[s], batch_size)
                if self.frame_fields:
                    index[i, j] = self._redraw_unusable(s, index[i, j], rng)
        seed_index = members[None, :, None]
        batch = {name: array[seed_index, index] for name, array in self.data.items()}
        for name in self.frame_fields:
            batch[name] = self.frames[seed_index, batch[name] % self.frame_capacity]
        return batch

    def _redraw_unusable(
        self, seed: int, index: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        bad = ~self._usable(seed, index)
        while bad.any():
            index[bad] = rng.integers(0, self.size[seed], int(bad.sum()))
            bad = ~self._usable(seed, index)
        return index

    def state(self) -> dict[str, Any]:
        """Everything needed to restore the buffer exactly (only the filled rows)."""
        filled = int(self.size.max())
        state: dict[str, Any] = {
            "data": {k: v[:, :filled] for k, v in self.data.items()},
            "size": self.size.copy(),
            "cursor": self.cursor.copy(),
        }
        if self.frame_fields:
            written = min(int(self.frames_written.max()), self.frame_capacity)
            state["frames"] = self.frames[:, :written]
            state["frames_written"] = self.frames_written.copy()
        return state

    def load_state(self, state: Mapping[str, Any]) -> None:
        for name, array in self.data.items():
            rows = state["data"][name]
            array[:, : rows.shape[1]] = rows
        self.size[:] = state["size"]
        self.cursor[:] = state["cursor"]
        if self.frame_fields:
            frames = state["frames"]
            self.frames[:, : frames.shape[1]] = frames
            self.frames_written[:] = state["frames_written"]
