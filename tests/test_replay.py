"""The replay: uniform O(batch) sampling keyed by the update number; images stored once."""

import numpy as np
import pytest

from ctco.agents.replay import Replay

FIELDS = {
    "image": ((2, 3, 3), np.uint8),
    "obs": ((2,), np.float32),
    "next_image": ((2, 3, 3), np.uint8),
}


def frame(value):
    return np.full((2, 3, 3), value, np.uint8)


def episode_rows(start, decisions):
    """Rows of one episode whose images are numbered start, start + 1, ...: each decision
    starts from the image the previous one ended on."""
    return [
        {
            "image": frame(start + i),
            "obs": np.array([start + i, 0.0]),
            "next_image": frame(start + i + 1),
        }
        for i in range(decisions)
    ]


def test_each_image_is_stored_once_and_comes_back_with_its_row():
    replay = Replay(FIELDS, capacity=100, seeds=1, frames=("image", "next_image"))
    rows = episode_rows(0, 10) + episode_rows(50, 10)  # two episodes: 11 + 11 distinct images
    for row in rows:
        replay.add(0, row)
    assert replay.frames_written[0] == 22
    assert replay.nbytes_per_row == 18 + 8 + 2 * 8  # one frame, obs, two frame numbers
    batch = replay.sample([0], [7], np.array([0]), 3, 16)
    assert batch["image"].shape == (3, 1, 16, 2, 3, 3) and batch["image"].dtype == np.uint8
    first = batch["obs"][..., 0]  # the row's own number tells which images it must carry
    np.testing.assert_array_equal(batch["image"][..., 0, 0, 0], first)
    np.testing.assert_array_equal(batch["next_image"][..., 0, 0, 0], first + 1)


def test_rows_whose_frames_were_overwritten_are_never_sampled():
    replay = Replay(FIELDS, capacity=8, seeds=1, frames=("image", "next_image"))
    assert replay.frame_capacity == 8 + 2 + 1
    for start in range(0, 60, 10):  # one-decision episodes: two new frames per row
        for row in episode_rows(start, 1):
            replay.add(0, row)
    usable = replay._usable(0, np.arange(replay.size[0]))
    assert 0 < usable.sum() < replay.size[0]
    for update in range(20):
        batch = replay.sample([0], [1], np.array([update]), 1, 32)
        np.testing.assert_array_equal(batch["image"][..., 0, 0, 0], batch["obs"][..., 0])


def test_the_state_restores_rows_and_frames_exactly():
    replay = Replay(FIELDS, capacity=10, seeds=2, frames=("image", "next_image"))
    for s in range(2):
        for row in episode_rows(10 * s, 14):
            replay.add(s, row)
    copy = Replay(FIELDS, capacity=10, seeds=2, frames=("image", "next_image"))
    copy.load_state(replay.state())
    a = replay.sample([0, 1], [3, 4], np.array([5, 6]), 2, 8)
    b = copy.sample([0, 1], [3, 4], np.array([5, 6]), 2, 8)
    for name in a:
        np.testing.assert_array_equal(a[name], b[name])
    # both rings have wrapped: the restored rows still carry their own images
    assert replay.size[0] == 10 and replay.frames_written[0] == 15 > copy.frame_capacity
    np.testing.assert_array_equal(b["image"][..., 0, 0, 0], b["obs"][..., 0])
    np.testing.assert_array_equal(b["next_image"][..., 0, 0, 0], b["obs"][..., 0] + 1)


def test_sampling_is_keyed_by_the_update_number_not_by_the_grouping():
    replay = Replay({"obs": ((1,), np.float32)}, capacity=50, seeds=1)
    for i in range(50):
        replay.add(0, {"obs": np.array([i])})
    together = replay.sample([0], [9], np.array([0]), 4, 5)["obs"]
    apart = [replay.sample([0], [9], np.array([u]), 1, 5)["obs"][0] for u in range(4)]
    np.testing.assert_array_equal(together, np.stack(apart))


def test_a_seed_draws_the_same_rows_whichever_seeds_share_the_call():
    replay = Replay({"obs": ((1,), np.float32)}, capacity=50, seeds=3)
    for s in range(3):
        for i in range(20 + 10 * s):
            replay.add(s, {"obs": np.array([100 * s + i])})
    entropy, first = [4, 5, 6], np.array([3, 0, 7])
    all_three = replay.sample([0, 1, 2], entropy, first, 2, 8)["obs"]
    last_alone = replay.sample([2], entropy, first, 2, 8)["obs"]
    np.testing.assert_array_equal(last_alone[:, 0], all_three[:, 2])
    assert np.all(last_alone // 100 == 2)  # its own rows, not seed 0's


def test_the_replay_spans_the_same_task_time_at_every_rate():
    """``replay_seconds`` (default an hour) of one-step decisions at 50 and at 500 Hz: a 1M-row
    buffer would hold 333 task-minutes of SAC's decisions at 50 Hz but 33 at 500 Hz."""
    from ctco.agents import CTCO, SAC

    small = {"hidden": (8, 8), "batch_size": 4}
    assert SAC("point_mass", hz=50, seed=0, **small).replay.capacity == 180_000
    assert SAC("point_mass", hz=500, seed=0, **small).replay.capacity == 1_800_000
    assert CTCO("point_mass", hz=250, seed=0, replay_seconds=60, **small).replay.capacity == 15_000
    assert SAC("point_mass", hz=500, seed=0, replay_size=123, **small).replay.capacity == 123
    with pytest.raises(ValueError, match=r"replay_seconds must be a number > 0 .*, got 0"):
        SAC("point_mass", hz=50, seed=0, replay_seconds=0, **small)
