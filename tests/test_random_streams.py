"""Every numpy random stream of a run has its own key of fixed length
(`ctco.core.random_streams`)."""

import itertools

import numpy as np
import pytest

from ctco.agents.replay import Replay
from ctco.core.random_streams import Purpose, stream


def draws(rng: np.random.Generator) -> list[int]:
    return rng.integers(0, 2**62, 4).tolist()


def test_numpy_pads_keys_with_zeros_which_is_why_keys_have_one_length():
    """The collision the fixed length avoids: (s, 1) and (s, 1, 0) are one stream in numpy."""
    assert draws(np.random.default_rng((5, 1))) == draws(np.random.default_rng((5, 1, 0)))


def test_replay_batch_one_and_warmup_decision_zero_are_different_streams():
    assert draws(stream(5, Purpose.REPLAY_BATCH, 1)) != draws(stream(5, Purpose.WARMUP_DECISION, 0))


def test_no_two_keys_of_a_small_grid_give_the_same_stream():
    keys = list(itertools.product(range(3), Purpose, range(4)))
    seen = {tuple(draws(stream(*key))) for key in keys}
    assert len(seen) == len(keys)


def test_a_key_out_of_range_is_refused_with_its_value():
    with pytest.raises(ValueError, match=r"index must be in \[0, 2\^32\), got 4294967296"):
        stream(0, Purpose.REPLAY_BATCH, 2**32)


def test_the_replay_draws_batch_u_from_the_replay_batch_stream():
    replay = Replay({"x": ((), np.float32)}, capacity=50, seeds=1)
    for i in range(50):
        replay.add(0, {"x": float(i)})
    batch = replay.sample(np.array([0]), [7], np.array([3]), 2, 8)["x"]
    for i, u in enumerate((3, 4)):
        expected = stream(7, Purpose.REPLAY_BATCH, u).integers(0, 50, 8)
        np.testing.assert_array_equal(batch[i, 0], expected.astype(np.float32))
