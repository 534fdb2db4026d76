"""The numpy random streams of a run: ``(seed, purpose, index)``, three words each.

numpy's ``SeedSequence`` pads its entropy with zeros, so ``default_rng((s, 1))`` and
``default_rng((s, 1, 0))`` are the same stream: keys of different lengths can collide (replay
batch 1 and warm-up decision 0 once did). Every stream here has the same length and its own
purpose word, so two streams are equal only if seed, purpose and index all are. JAX's keys
(``fold_in``) are a separate family and not affected.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

_WORD = 2**32


class Purpose(IntEnum):
    """What a stream is for (the middle word of its key; values are fixed: they shape runs)."""

    REPLAY_BATCH = 1
    """The rows of one gradient update (index: the update's number)."""
    WARMUP_DECISION = 2
    """A random decision of the warm-up (index: the decision's number)."""
    PPO_MINIBATCHES = 3
    """DAC-PPO's minibatch order for one rollout (index: the rollout's number)."""


def stream(seed: int, purpose: Purpose, index: int) -> np.random.Generator:
    """The generator keyed by ``(seed, purpose, index)``; seed and index are in [0, 2^32)."""
    for name, value in (("seed", seed), ("index", index)):
        if not 0 <= int(value) < _WORD:
            raise ValueError(f"a stream's {name} must be in [0, 2^32), got {value}")
    return np.random.default_rng((int(seed), int(purpose), int(index)))
