"""Damaged and wrong files: a checkpoint cut short or with changed bytes falls back to the one
before it; loading something that is not a model says what it is."""

import numpy as np
import pytest

import ctco
from ctco.training.run_log import EPISODE_COLUMNS, read_csv

TINY = {"hidden": (32, 32), "batch_size": 16, "n_rbf": 1, "beta_h": 0.0}
BUDGET = 40.0  # two 20-second episodes of point_mass_dense


def stop_after(seconds):
    def callback(event):
        return not (event["kind"] == "decision" and event["row"]["task_seconds"] >= seconds)

    return callback


def train(folder, **kwargs):
    agent = ctco.CTCO("point_mass_dense", hz=50, seed=0, **TINY)
    return agent.learn(BUDGET, run_dir=folder, eval_every=None, progress=False, **kwargs)


def metrics(folder):
    m = read_csv(folder / "metrics.csv")
    return {c: m[c] for c in EPISODE_COLUMNS if c != "wall_seconds"}


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    folder = tmp_path_factory.mktemp("whole")
    train(folder, checkpoint_every=10.0)
    return folder


def stopped_run(folder):
    """A run stopped at 25 task-s with checkpoints at 10 and 20 s and at its stop."""
    result = train(folder, checkpoint_every=10.0, callback=stop_after(25.0))
    assert not result.summary["completed"]
    assert (folder / "checkpoint.npz").exists() and (folder / "checkpoint.previous.npz").exists()
    return folder


def cut_short(path):
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def flip_bytes(path):
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 16] = bytes(255 - b for b in data[middle : middle + 16])
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("damage", [cut_short, flip_bytes], ids=["truncated", "flipped"])
def test_a_damaged_checkpoint_falls_back_to_the_previous_one_and_the_run_ends_the_same(
    tmp_path, uninterrupted, damage, capsys
):
    folder = stopped_run(tmp_path)
    damage(folder / "checkpoint.npz")
    capsys.readouterr()
    result = train(folder, checkpoint_every=10.0, resume=True)
    said = capsys.readouterr().err
    assert f"{folder / 'checkpoint.npz'} is damaged" in said
    assert f"resuming from the previous checkpoint {folder / 'checkpoint.previous.npz'}" in said
    assert result.summary["completed"]
    assert (folder / "checkpoint.damaged.npz").exists()  # kept to look at, never a fallback
    whole, resumed = metrics(uninterrupted), metrics(folder)
    for column in whole:  # from the 20-second checkpoint on, exactly the run that never stopped
        np.testing.assert_array_equal(resumed[column], whole[column], err_msg=column)


def test_without_a_previous_checkpoint_a_damaged_one_is_named_with_what_to_do(tmp_path):
    folder = stopped_run(tmp_path)
    cut_short(folder / "checkpoint.npz")
    (folder / "checkpoint.previous.npz").unlink()
    with pytest.raises(
        ValueError, match=r"checkpoint.npz cannot be read: .* no previous checkpoint"
    ):
        train(folder, resume=True)


def test_loading_what_is_not_a_model_says_what_it_is(tmp_path, uninterrupted):
    text = tmp_path / "notes.npz"
    text.write_text("not a model\n")
    with pytest.raises(ValueError, match=r"notes.npz cannot be read: it is not an npz archive"):
        ctco.CTCO.load(text)
    plain = tmp_path / "plain.npz"
    np.savez(plain, weights=np.zeros(3))
    with pytest.raises(ValueError, match=r"plain.npz is an npz archive but not a ctco file"):
        ctco.CTCO.load(plain)
    with pytest.raises(ValueError, match="no saved agent at"):
        ctco.CTCO.load(tmp_path / "missing.npz")
    cut = tmp_path / "model.npz"
    cut.write_bytes((uninterrupted / "model.npz").read_bytes()[:1000])
    with pytest.raises(ValueError, match=r"model.npz cannot be read"):
        ctco.CTCO.load(cut)


def test_a_checkpoint_loads_as_a_model_and_acts_as_the_saved_model(uninterrupted):
    from_model = ctco.CTCO.load(uninterrupted / "model.npz")
    from_checkpoint = ctco.CTCO.load(uninterrupted / "checkpoint.npz")
    obs, _ = ctco.make("point_mass_dense", hz=50, seed=5).reset()
    a, b = (m.predict_option(obs) for m in (from_model, from_checkpoint))
    np.testing.assert_array_equal(a.actions, b.actions)
    assert a.duration == b.duration
