"""The mistakes a first-time user makes get a clear word (what was wrong, what to do)."""

import sys

import numpy as np
import pytest

import ctco
from ctco.cli import main


def test_bad_observations_and_rates_are_named():
    model = ctco.CTCO("point_mass", hz=50, seed=0)
    with pytest.raises(
        ValueError, match=r"point_mass: the observation must have 4 entries .*got 3"
    ):
        model.predict(np.zeros(3))
    with pytest.raises(ValueError, match=r"must be finite, got nan at entry 1$"):
        model.predict(np.array([0.0, np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match=r"must be finite, got inf at entry 0 \(2 entries are"):
        model.predict_option(np.array([np.inf, np.nan, 0.0, 0.0]))
    for hz in (True, "50", 0, float("nan")):
        with pytest.raises(ValueError, match=r"hz must be a finite number > 0, got"):
            ctco.make("point_mass", hz=hz)


def test_the_real_time_reacher_without_pyzmq_says_what_to_install(monkeypatch, capsys):
    from ctco.robot.sim_arm import SimArmProcess

    monkeypatch.setitem(sys.modules, "zmq", None)  # import zmq fails, as without the extra
    with pytest.raises(ValueError, match=r"needs pyzmq: pip install \"ctco\[robot\]\""):
        SimArmProcess()
    args = ["train", "--task", "visual_reacher", "--realtime", "--minutes", "0.1"]
    assert main([*args, "--no-progress"]) == 2
    assert 'needs pyzmq: pip install "ctco[robot]"' in capsys.readouterr().err
