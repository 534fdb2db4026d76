"""The command line: listings, the random-option comparison, and clear errors."""

import subprocess
import sys

import pytest

from ctco.cli import main


def test_tasks_lists_every_task_with_spaces_rates_and_lengths(capsys):
    assert main(["tasks"]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line.split() for line in out.splitlines()[2:] if line[:1].isalpha()}
    assert rows["point_mass"][1:5] == ["[-1,", "1]^2", "4", "50"]
    assert rows["cheetah"][1:6] == ["[-1,", "1]^6", "17", "100", "10"]
    assert rows["ball_in_cup"][3:6] == ["8", "50", "20"]
    assert rows["point_mass_obstacle"][1:6] == ["[-0.29,", "0.29]^2", "6", "50", "20"]


def test_random_prints_both_rates_side_by_side(capsys):
    assert main(["random", "--task", "cheetah", "--hz", "50", "500", "--episodes", "2"]) == 0
    out = capsys.readouterr().out
    header = next(line for line in out.splitlines() if line.startswith("task"))
    assert "50 Hz" in header and "500 Hz" in header
    row = next(line for line in out.splitlines() if line.startswith("cheetah"))
    assert row.count("J=") == 2


def test_bad_frequency_is_a_clear_error(capsys):
    assert main(["random", "--task", "point_mass", "--hz", "300", "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert "not a whole multiple of the physics timestep 0.002 s" in err
    assert "Traceback" not in err


def test_negative_frequency_is_rejected_by_the_parser(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["random", "--hz", "-5"])
    assert exit_info.value.code == 2
    assert "expected a number > 0, got '-5'" in capsys.readouterr().err


def test_console_script_is_installed():
    done = subprocess.run(
        [sys.executable, "-m", "ctco.cli", "--help"], capture_output=True, text=True, check=True
    )
    assert "tasks" in done.stdout and "random" in done.stdout
