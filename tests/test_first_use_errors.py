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


def test_a_sweep_script_without_a_main_guard_is_told_what_to_add(tmp_path):
    """multiprocessing's spawn imports the main script in every run's process; a script that
    calls run_sweep at its top level would start a sweep there. The run says why it died."""
    import subprocess

    script = tmp_path / "my_sweep.py"
    script.write_text(
        "from ctco.experiments import RunSpec\n"
        "from ctco.experiments.sweep import run_sweep\n"
        "run = RunSpec('ctco', 'point_mass_dense', 50.0, (0,), 0.05, (('hidden', (8, 8)),))\n"
        f"result = run_sweep([run], {str(tmp_path / 'sweep')!r}, workers=1, say=print)\n"
        "print('failed:', list(result.failed.values()))\n"
    )
    out = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=600, check=True
    )
    assert "run_sweep was called again in a run's process" in out.stderr
    assert "put the script's call under `if __name__ == '__main__':`" in out.stderr
    (failure,) = [line for line in out.stdout.splitlines() if line.startswith("failed:")]
    assert "exit code 1; it printed why above (a script that starts a sweep needs" in failure
