"""Sweeps: named experiments, the local and Ray backends, and nothing lost or redone."""

import json
from dataclasses import replace

import numpy as np
import pytest

from ctco.experiments import sweep
from ctco.experiments.specs import EXPERIMENTS, experiment
from ctco.experiments.sweep import plan_runs, run_sweep, status_of
from ctco.training.run_log import read_csv
from tiny_sweeps import COMPARED, SECONDS, episodes, tiny


def test_experiments_list_the_thesis_grids():
    table = experiment("table5_1").runs()
    assert len(table) == 36 and {r.task for r in table} == {"point_mass"}
    assert {(dict(r.settings)["beta_h"], dict(r.settings)["n_rbf"]) for r in table} == {
        (b, n) for b in (0.0, 0.005, 0.01) for n in (1, 2, 3)
    }
    assert all(r.seeds == tuple(range(30)) and r.minutes == 400 for r in table)
    fig = experiment("fig5_3").runs(seeds=[0, 1], minutes=5, hz=[50, 500], tasks=["point_mass"])
    assert sorted({r.agent for r in fig}) == ["ctco", "dac", "figar", "sac"]
    assert {dict(r.settings).get("beta_h") for r in fig if r.agent == "ctco"} == {0.005, 0.05}
    assert len(fig) == 10 and len({r.folder for r in fig}) == 10
    baselines = experiment("fig5_3").runs(hz=[50], tasks=["point_mass"], agents=["sac", "dac"])
    assert [r.agent for r in baselines] == ["sac", "dac"]
    assert len(experiment("fig5_4").runs()) == 8
    assert {r.label for r in experiment("fig5_5").runs()} == {
        "figar",
        "ctco beta_h=0.005 N_RBF=2",
        "ctco beta_h=0.005 N_RBF=3",
    }
    assert set(EXPERIMENTS) >= {"table5_2", "table5_3", "fig4_2"}
    reacher = experiment("fig5_6").runs()
    assert [(r.label, r.hz) for r in reacher[:2]] == [
        ("ctco beta_h=0.02 N_RBF=2", 25.0),
        ("sac", 25.0),
    ]
    assert len(reacher) == 6 and all(
        r.seeds == tuple(range(5)) and r.minutes == 100 for r in reacher
    )


def test_bad_overrides_are_named():
    with pytest.raises(ValueError, match="not at 60 Hz"):
        experiment("table5_1").runs(hz=[60])
    with pytest.raises(ValueError, match="no task 'cartpole'"):
        experiment("fig5_3").runs(tasks=["cartpole"])
    with pytest.raises(ValueError, match="no agent 'ppo'; its agents: ctco, dac, figar, sac"):
        experiment("fig5_3").runs(agents=["ppo"])
    with pytest.raises(ValueError, match="unknown experiment 'table9'"):
        experiment("table9")


def test_a_sweep_keeps_what_is_done_resumes_what_is_not_and_survives_a_failure(tmp_path):
    first, second = tiny(0), tiny(1)
    broken = tiny(0, n_rbf=0)  # refused by the config
    result = run_sweep([first], tmp_path, workers=1, say=lambda _: None)
    assert result.done == [first.folder]
    finished = (tmp_path / first.folder / "summary.json").stat().st_mtime_ns

    # a half-finished run: stopped after its first episode, with a checkpoint
    from ctco.agents import CTCO

    half = CTCO(
        "point_mass_dense",
        hz=50,
        seeds=[0, 1],
        **dict(second.settings),
    )
    stop_after_an_episode = lambda event: event["kind"] != "episode"  # noqa: E731
    half.learn(
        30.0, run_dir=tmp_path / second.folder, progress=False, callback=stop_after_an_episode
    )
    assert status_of(second, tmp_path).state == "partial"
    before = read_csv(tmp_path / second.folder / "metrics.csv")

    lines = []
    result = run_sweep([first, second, broken], tmp_path, workers=2, say=lines.append)
    assert sorted(result.done) == sorted([first.folder, second.folder])
    assert list(result.failed) == [broken.folder]
    assert "n_rbf" in result.failed[broken.folder]
    assert "ValueError" in (tmp_path / broken.folder / "error.txt").read_text()
    assert any("1 failed" in line for line in lines)
    # nothing redone: the finished run was not touched, the partial one kept its first rows
    assert (tmp_path / first.folder / "summary.json").stat().st_mtime_ns == finished
    after = read_csv(tmp_path / second.folder / "metrics.csv")
    for column in COMPARED:
        np.testing.assert_array_equal(after[column][: len(before["seed"])], before[column])
    assert 0 < len(before["seed"]) < len(after["seed"])
    assert len(after["seed"]) == len(read_csv(tmp_path / first.folder / "metrics.csv")["seed"])

    # starting again: the failure is reported and skipped, nothing else runs
    lines = []
    result = run_sweep([first, second, broken], tmp_path, workers=2, say=lines.append)
    assert result.skipped_failed == [broken.folder] and not result.failed
    assert any("failed before" in line for line in lines)
    assert json.loads((tmp_path / "sweep.json").read_text()).keys() == {
        first.folder,
        second.folder,
        broken.folder,
    }


def test_a_folder_refuses_the_same_run_with_another_budget(tmp_path):
    run_sweep([], tmp_path, say=lambda _: None)
    (tmp_path / "sweep.json").write_text(json.dumps({tiny(0).folder: {"minutes": 99}}))
    with pytest.raises(ValueError, match=r"already holds run .* with other settings"):
        run_sweep([tiny(0)], tmp_path, say=lambda _: None)


def test_extend_trains_a_shorter_run_on_to_the_longer_budget_keeping_what_it_did(tmp_path):
    # that an extended run equals one started with the longer budget: tests/test_loop.py
    quiet = lambda _: None  # noqa: E731
    short = tiny(0, seeds=(0,))  # one 20-second episode
    long = replace(short, minutes=0.75)  # two
    assert run_sweep([short], tmp_path, say=quiet).done
    before = read_csv(tmp_path / short.folder / "metrics.csv")

    # without --extend the longer sweep is refused; with it the run trains on
    with pytest.raises(ValueError, match=r"other settings .* extend it to this budget"):
        run_sweep([long], tmp_path, say=quiet)
    assert status_of(long, tmp_path).state == "foreign"
    assert status_of(long, tmp_path, extend=True).state == "shorter"
    assert run_sweep([long], tmp_path, extend=True, say=quiet).done == [long.folder]
    assert status_of(long, tmp_path).state == "done"
    summary = json.loads((tmp_path / long.folder / "summary.json").read_text())
    assert summary["task_seconds"] == 45.0 and min(summary["task_seconds_done"]) >= 45.0
    after = read_csv(tmp_path / long.folder / "metrics.csv")
    assert len(before["seed"]) == 1 and len(after["seed"]) == 2
    for column in COMPARED:
        np.testing.assert_array_equal(after[column][: len(before["seed"])], before[column])

    # a failed extension is failed (retried with --retry-failed, as an extension)
    further = replace(long, minutes=1.0)
    (tmp_path / long.folder / "error.txt").write_text("RuntimeError: boom\n")
    status = status_of(further, tmp_path, extend=True)
    assert status.state == "failed" and status.extends and "boom" in status.error
    (tmp_path / long.folder / "error.txt").unlink()

    # a shorter run without its checkpoint (an archived copy) cannot be extended: it is
    # skipped, and sweep.json keeps its budget
    (tmp_path / long.folder / "checkpoint.npz").unlink()
    status = status_of(further, tmp_path, extend=True)
    assert status.state == "foreign" and "no checkpoint to extend from" in status.error
    result = run_sweep([further], tmp_path, extend=True, say=quiet)
    assert result.skipped_failed == [further.folder] and not result.done
    assert json.loads((tmp_path / "sweep.json").read_text())[long.folder]["minutes"] == 0.75

    # one killed before its first checkpoint (no summary either) starts afresh at the budget
    (tmp_path / long.folder / "summary.json").unlink()
    assert status_of(further, tmp_path, extend=True).state == "shorter"


def test_sweep_extend_needs_minutes(capsys):
    from ctco.cli import main

    assert main(["sweep", "table5_1", "--extend", "--dry-run"]) == 2
    assert "--extend needs --minutes" in capsys.readouterr().err


def test_extend_plans_a_configurations_parts_with_the_longer_budget(tmp_path):
    parts = plan_runs([tiny(0)], tmp_path, seeds_per_run=1)
    sweep.check_same_sweep(tmp_path, parts)  # as a sweep that trained them records them
    long = replace(tiny(0), minutes=2 * SECONDS)
    assert plan_runs([long], tmp_path) == [long]  # another budget: another run
    longer = plan_runs([long], tmp_path, extend=True)
    assert [r.folder for r in longer] == [r.folder for r in parts]
    assert {r.minutes for r in longer} == {2 * SECONDS}
    sweep.check_same_sweep(tmp_path, longer, extend=True)
    stored = json.loads((tmp_path / "sweep.json").read_text())
    assert {d["minutes"] for d in stored.values()} == {2 * SECONDS}


def test_the_ray_backend_gives_the_same_run_folders(tmp_path, monkeypatch):
    ray = pytest.importorskip("ray")
    monkeypatch.setenv("RAY_worker_niceness", "0")  # Ray's default, 15, starves on a busy machine
    runs = [tiny(0), tiny(1)]
    run_sweep(runs, tmp_path / "local", workers=2, say=lambda _: None)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        result = run_sweep(runs, tmp_path / "ray", backend="ray", say=lambda _: None)
    finally:
        ray.shutdown()
    assert sorted(result.done) == sorted(r.folder for r in runs)
    for run in runs:
        local, remote = (
            episodes(tmp_path / "local" / run.folder),
            episodes(tmp_path / "ray" / run.folder),
        )
        for column in COMPARED:
            np.testing.assert_array_equal(remote[column], local[column], err_msg=column)


def test_settings_for_every_run_join_the_folder_names_and_bad_ones_are_named(tmp_path, capsys):
    from ctco.cli import main

    out = str(tmp_path / "reacher")
    args = ["sweep", "fig5_6", "--dry-run", "--hz", "25", "--seeds", "0", "--out", out]
    assert main([*args, "--set", "encoder_channels=8", "--set", "batch_size=64"]) == 0
    listing = capsys.readouterr().out
    assert "ctco_visual_reacher_25hz_beta_h0.02_n_rbf2_encoder_channels8_batch_size64 " in listing
    assert "sac_visual_reacher_25hz_encoder_channels8_batch_size64 " in listing
    # a setting of the experiment's own grid is replaced, not repeated
    assert main([*args, "--agents", "ctco", "--set", "n_rbf=3"]) == 0
    listing = capsys.readouterr().out
    assert "ctco_visual_reacher_25hz_beta_h0.02_n_rbf3 " in listing
    assert "ctco beta_h=0.02 N_RBF=3 " in listing  # the label follows
    for bad, message in (
        ("encoder_channels=0", "encoder_channels must be an integer >= 1, got 0"),
        ("beta_h=0.01", "SACConfig has no setting 'beta_h'"),
    ):
        assert main([*args, "--set", bad]) == 2
        assert message in capsys.readouterr().err


def test_no_two_runs_of_a_sweep_share_a_folder(tmp_path, capsys):
    from ctco.cli import main
    from ctco.experiments.specs import experiment
    from ctco.experiments.sweep import run_sweep

    out = str(tmp_path / "t")
    args = ["sweep", "table5_1", "--dry-run", "--tasks", "point_mass", "--seeds", "0", "--out", out]
    assert main([*args, "--hz", "50", "50.0"]) == 0  # a frequency given twice runs once
    assert capsys.readouterr().out.count("ctco_point_mass_50hz_beta_h0_n_rbf1 ") == 1
    assert main([*args, "--hz", "50", "--set", "n_rbf=3"]) == 2  # 9 runs, 3 folders
    assert "two runs of the sweep would train into" in capsys.readouterr().err
    capsys.readouterr()
    assert main([*args, "--hz", "50", "--set", "d-max=2"]) == 0  # typed, named as the grid's
    assert "ctco_point_mass_50hz_beta_h0.01_n_rbf3_d_max2 " in capsys.readouterr().out
    runs = experiment("table5_1").runs(seeds=[0], hz=[50], tasks=["point_mass"])
    one = runs[0].with_settings({"d_max": 2.0})
    assert one.folder == "ctco_point_mass_50hz_beta_h0_n_rbf1_d_max2"
    assert one.label == "ctco beta_h=0 N_RBF=1 d_max=2" and dict(one.settings)["d_max"] == 2.0
    with pytest.raises(ValueError, match="would train into"):
        run_sweep([runs[0], runs[0]], tmp_path / "twice")


def test_fig5_5_uses_fig5_4s_folder_by_default(tmp_path, monkeypatch, capsys):
    """Figure 5.5 draws fig5_4's trained runs, so its sweep must find them, not train anew."""
    from ctco.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["sweep", "fig5_5", "--dry-run", "--seeds", "0"]) == 0
    listing = capsys.readouterr().out
    assert "3 runs in runs/sweeps/fig5_4" in listing
    assert main(["sweep", "fig5_4", "--dry-run", "--seeds", "0"]) == 0
    assert "8 runs in runs/sweeps/fig5_4" in capsys.readouterr().out
    assert not (tmp_path / "runs").exists()  # a dry run writes nothing


def test_configs_pick_runs_by_label_and_an_unknown_one_is_named(tmp_path, capsys):
    from ctco.cli import main

    out = str(tmp_path / "obstacle")
    args = ["sweep", "fig5_4", "--dry-run", "--seeds", "0", "--out", out, "--configs"]
    assert main([*args, "ctco beta_h=0.005 N_RBF=3", "figar"]) == 0
    listing = capsys.readouterr().out
    assert "2 runs in" in listing
    assert "ctco_point_mass_obstacle_50hz_beta_h0.005_n_rbf3 " in listing
    assert "figar_point_mass_obstacle_50hz " in listing
    assert main([*args, "ctco N_RBF=3"]) == 2
    error = capsys.readouterr().err
    assert "has no label 'ctco N_RBF=3'; its labels: 'ctco beta_h=0 N_RBF=1'," in error


def test_order_seeds_trains_every_configurations_first_seed_before_any_second(tmp_path, capsys):
    from ctco.cli import main

    args = ["sweep", "fig5_4", "--dry-run", "--seeds", "0-1", "--seeds-per-run", "1"]
    assert main([*args, "--out", str(tmp_path), "--order", "seeds"]) == 0
    folders = [line.split()[0] for line in capsys.readouterr().out.splitlines()[1:]]
    assert len(folders) == 16
    assert all(f.endswith("_seed0") for f in folders[:8])
    assert all(f.endswith("_seed1") for f in folders[8:])
    assert [f[: -len("_seed0")] for f in folders[:8]] == [f[: -len("_seed1")] for f in folders[8:]]
    assert main([*args, "--out", str(tmp_path)]) == 0
    by_configs = [line.split()[0] for line in capsys.readouterr().out.splitlines()[1:]]
    assert by_configs[:2] == [folders[0], folders[8]]  # a configuration's seeds together


def test_a_sweep_started_again_first_resumes_what_it_had_begun(tmp_path):
    from ctco.experiments.sweep import RunStatus, in_start_order

    specs = [tiny(w) for w in range(7)]
    states = ["new", "partial", "new", "shorter", "failed", "partial", "failed"]
    statuses = [
        RunStatus(s, tmp_path / s.folder, state) for s, state in zip(specs, states, strict=True)
    ]
    (tmp_path / specs[6].folder).mkdir()
    (tmp_path / specs[6].folder / "checkpoint.npz").write_bytes(b"")  # retried, it resumes
    started = [s.spec for s in in_start_order(statuses)]
    assert started == [specs[i] for i in (1, 3, 5, 6, 0, 2, 4)]


def test_a_dry_run_lists_the_runs_in_the_order_a_sweep_starts_them(tmp_path, capsys):
    from ctco.cli import main

    args = ["sweep", "fig5_4", "--dry-run", "--seeds", "0", "--out", str(tmp_path)]
    assert main(args) == 0
    planned = [line.split()[0] for line in capsys.readouterr().out.splitlines()[1:]]
    (tmp_path / planned[5]).mkdir()
    (tmp_path / planned[5] / "checkpoint.npz").write_bytes(b"")  # a run stopped midway
    assert main(args) == 0
    listed = capsys.readouterr().out.splitlines()[1:]
    assert listed[0].split()[0] == planned[5] and listed[0].endswith("[partial]")
    assert [line.split()[0] for line in listed[1:]] == planned[:5] + planned[6:]


def test_a_run_of_a_sweep_trains_on_its_tasks_options_and_names_them(tmp_path):
    from ctco.experiments.specs import RunSpec

    runs = experiment("moving_target").runs(seeds=[0], minutes=1, hz=[50])
    static = [r for r in runs if r.task_options]
    assert [r.label for r in runs[:3]] == [
        "ctco beta_h=0.005 N_RBF=3",
        "ctco beta_h=0.005 N_RBF=3 interrupt_every=0.02",
        "sac",
    ]
    assert len(runs) == 4 and [r.task_options for r in static] == [(("jump_every", np.inf),)]
    assert static[0].folder == "ctco_point_mass_moving_jump_everyinf_50hz_beta_h0.005_n_rbf3"
    assert RunSpec.from_dict(json.loads(json.dumps(static[0].as_dict()))) == static[0]
    assert "task_options" not in runs[0].as_dict()  # sweeps without options read as before
    small = (("n_rbf", 1), ("batch_size", 16), ("hidden", (32, 32)))
    spec = replace(static[0], settings=small, minutes=SECONDS, label="static")
    assert run_sweep([spec], tmp_path, workers=1).failed == {}
    config = json.loads((tmp_path / spec.folder / "config.json").read_text())
    assert config["env"]["task"] == "point_mass_moving"
    assert config["env"]["options"] == {"jump_every": np.inf}
    measured = read_csv(tmp_path / spec.folder / "metrics.csv")
    # a target that never jumps: the return in the second after a jump has nothing to measure
    assert np.isnan(measured["return_after_jump"]).all()


def test_task_options_and_labels_survive_sweep_json_and_settings_for_every_run(tmp_path):
    from ctco.cli.train import parse_task_options
    from ctco.experiments.specs import RunSpec

    spec = RunSpec(
        "ctco", "point_mass_obstacle", 50.0, (0,), 1.0, task_options=(("gains", (10, 0, 1)),)
    )
    assert RunSpec.from_dict(json.loads(json.dumps(spec.as_dict()))) == spec
    assert spec.task_name == "point_mass_obstacle (gains=10x0x1)"
    assert parse_task_options("point_mass_moving", ["jump_every=inf"]) == {"jump_every": np.inf}
    runs = experiment("moving_target").runs(seeds=[0], minutes=1, hz=[50])
    labels = [r.with_settings({"batch_size": 16}).label for r in runs]
    assert len(set(labels)) == 4  # each keeps what follows its beta_h and N_RBF
    assert labels[1] == "ctco beta_h=0.005 N_RBF=3 interrupt_every=0.02 batch_size=16"
    assert runs[0].with_settings({"beta_h": 0.01}).label == "ctco beta_h=0.01 N_RBF=3"


def test_the_moving_bag_experiment_runs_figure_5_6s_reduced_ctco_on_a_moving_and_a_still_bag():
    import ctco
    from ctco.agents import CTCO

    runs = experiment("moving_bag").runs()
    assert [(r.hz, r.seeds, r.minutes) for r in runs] == [(25.0, (0,), 10.0)] * 3
    assert {r.task for r in runs} == {"visual_reacher_moving"}
    assert [r.task_options for r in runs] == [(), (), (("bag_speed", 0.0),)]
    for r in runs:
        settings = dict(r.settings)
        assert (settings["beta_h"], settings["n_rbf"], settings["encoder_channels"]) == (0.02, 2, 4)
        assert (settings["encoder_layers"], settings["batch_size"]) == (2, 32)
    assert [dict(r.settings).get("interrupt_every") for r in runs] == [None, 0.04, None]
    for hz in (25, 50, 100):  # a whole number of base steps at each of Figure 5.6's rates
        make = lambda seed, hz=hz: ctco.make("visual_reacher_moving", hz=hz, images=False)  # noqa: E731
        assert CTCO(make, interrupt_every=0.04).config.interrupt_every == 0.04
