"""The command line: listings, the random-option comparison, and clear errors."""

import json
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
    # gymnasium's MuJoCo tasks: native rate and episode seconds of their own registrations
    assert rows["HalfCheetah-v5"][1:6] == ["[-1,", "1]^6", "17", "20", "50"]
    assert rows["Hopper-v5"][3:6] == ["11", "125", "8"]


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


HEAVY = ("jax", "flax", "dm_control", "mujoco", "scipy")


def modules_loaded_by(code: str) -> list[str]:
    """The heavy libraries a fresh interpreter has imported after running ``code``."""
    probe = f"{code}\nimport sys\nprint(*[m for m in {HEAVY!r} if m in sys.modules])"
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return done.stdout.split()


def test_the_command_line_and_the_registry_load_without_jax_or_physics():
    """`ctco --help`, `ctco report` and `ctco sweep --dry-run` need neither: JAX's import alone
    takes seconds."""
    assert modules_loaded_by("import ctco, ctco.cli; ctco.cli.build_parser()") == []
    assert modules_loaded_by("import ctco; ctco.task_names()") == []
    made = modules_loaded_by("import ctco; ctco.make('point_mass')")
    assert "dm_control" in made and "jax" not in made and "flax" not in made
    assert "jax" in modules_loaded_by("import ctco; ctco.CTCO")


def test_lazy_names_are_the_real_ones():
    import ctco
    import ctco.agents
    import ctco.envs.control_task
    from ctco.experiments.specs import AGENT_NAMES

    assert ctco.CTCO is ctco.agents.CTCO and ctco.Option is ctco.agents.Option
    assert ctco.ControlTask is ctco.envs.ControlTask is ctco.envs.control_task.ControlTask
    assert sorted(AGENT_NAMES) == sorted(ctco.agents.AGENTS)
    assert set(ctco.__all__) <= set(dir(ctco))
    with pytest.raises(AttributeError, match="no attribute 'PPO'"):
        ctco.PPO  # noqa: B018


def test_train_then_eval_at_another_frequency(tmp_path, capsys):
    out = tmp_path / "run"
    args = [
        "train",
        "--task",
        "point_mass_dense",
        "--hz",
        "50",
        "--minutes",
        "0.5",
        "--seeds",
        "0-1",
        "--out",
        str(out),
        "--set",
        "hidden=32,32",  # test_loop.py's, so that they share compiled programs
        "--set",
        "batch_size=16",
        "--no-progress",
        "--eval-every",
        "15",
    ]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "seed 0:" in printed and "seed 1:" in printed and "mean:" in printed
    assert (out / "learning_curve.png").exists() and (out / "summary.json").exists()
    assert main(args) == 2  # the folder holds a run now
    said = capsys.readouterr().err
    assert "already holds a run: --resume continues it, --overwrite replaces it" in said
    assert "resume=True" not in said  # the command line's words, not the API's
    assert main([*args, "--resume"]) == 0
    said = capsys.readouterr().err
    assert "is already finished (0.5 task-minutes): nothing to resume; --extend" in said
    assert main([*args, "--overwrite"]) == 0
    longer = [*args, "--minutes", "0.75", "--extend"]  # the later --minutes wins
    assert main(longer) == 0
    assert "0.75 task-minutes" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["task_seconds"] == 45.0 and min(summary["task_seconds_done"]) >= 45.0
    assert main([*longer, "--overwrite"]) == 2
    assert "--overwrite would delete it" in capsys.readouterr().err
    assert main(["eval", "--run", str(out), "--hz", "250", "--episodes", "2"]) == 0
    printed = capsys.readouterr().out
    assert "evaluated at 250 Hz" in printed and printed.count("J =") == 3


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--set", "batch_size=zero"], "setting batch_size: cannot read 'zero'"),
        (["--set", "nonsense=1"], "CTCOConfig has no setting 'nonsense'"),
        (["--set", "tau=2"], r"tau must be a number in (0, 1], got 2.0"),
    ],
)
def test_train_settings_errors_are_clear(extra, message, tmp_path, capsys):
    code = main(["train", "--minutes", "0.1", "--out", str(tmp_path / "x"), *extra])
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


@pytest.mark.parametrize(
    ("text", "seeds"), [("0-4", [0, 1, 2, 3, 4]), ("3", [3]), ("0,2,5", [0, 2, 5])]
)
def test_seed_lists(text, seeds):
    from ctco.cli import parse_seeds

    assert parse_seeds(text) == seeds


def test_bad_seed_list(capsys):
    with pytest.raises(SystemExit):
        main(["train", "--seeds", "1-x"])
    assert "expected seeds like 0-4 or 0,2,5, got '1-x'" in capsys.readouterr().err


def test_task_options_are_parsed_to_their_values_and_checked_against_the_task():
    from ctco.cli import parse_task_options

    options = parse_task_options(
        "visual_reacher", ["images=false", "max-speed=0.2", "rho_threshold=1e-2"]
    )
    assert options == {"images": False, "max_speed": 0.2, "rho_threshold": 0.01}
    assert parse_task_options("point_mass_obstacle", ["gains=(10, 0, 2)"]) == {"gains": (10, 0, 2)}
    with pytest.raises(ValueError, match=r"visual_reacher's options \(fovy, images"):
        parse_task_options("visual_reacher", ["colour=red"])


def test_a_reader_that_leaves_early_gets_no_traceback(tmp_path):
    """`ctco sweep ... --dry-run | head -1`: the pipe closes after the first of 1081 lines
    (140 kB, more than a pipe holds, so the writer meets the closed pipe)."""
    listing = [sys.executable, "-m", "ctco.cli", "sweep", "table5_1", "--dry-run"]
    listing += ["--seeds-per-run", "1", "--out", str(tmp_path / "sweep")]
    with subprocess.Popen(listing, stdout=subprocess.PIPE, stderr=subprocess.PIPE) as child:
        assert child.stdout is not None and child.stderr is not None
        assert child.stdout.readline().startswith(b"Table 5.1")
        child.stdout.close()
        errors = child.stderr.read().decode()
    assert child.returncode == 1 and "Traceback" not in errors, errors


def test_resume_without_a_folder_and_a_budget_shorter_than_an_episode_are_named(tmp_path, capsys):
    assert main(["train", "--task", "point_mass", "--resume"]) == 2
    assert "--resume continues an existing run: name its folder with --out" in (
        capsys.readouterr().err
    )
    short = ["train", "--task", "point_mass_dense", "--minutes", "0.1", "--no-progress"]
    tiny = ["--set", "hidden=32,32", "--set", "batch_size=16", "--out", str(tmp_path / "r")]
    assert main([*short, *tiny]) == 0
    said = capsys.readouterr().err
    assert "a budget of 6 task seconds ends before the first episode of point_mass_dense" in said
    assert "(20 s) does: there will be no final performance (it needs --minutes 0.33" in said
