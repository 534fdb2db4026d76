"""Sweeps: named experiments, the local and Ray backends, and nothing lost or redone."""

import json
import os
from dataclasses import replace

import numpy as np
import pytest

from ctco import sweep
from ctco.experiments import EXPERIMENTS, RunSpec, experiment
from ctco.run_log import EPISODE_COLUMNS, read_csv
from ctco.sweep import plan_runs, run_sweep, status_of

SECONDS = 0.5  # task-minutes per run: a 30-second run of point_mass_dense, learning included
COMPARED = [c for c in EPISODE_COLUMNS if c != "wall_seconds"]


def tiny(beta_h, n_rbf=1, seeds=(0, 1)):
    """Configurations of the same network shapes, so that they share compiled programs."""
    options = (("beta_h", beta_h), ("n_rbf", n_rbf), ("batch_size", 16), ("hidden", (32, 32)))
    return RunSpec("ctco", "point_mass_dense", 50.0, seeds, SECONDS, options, f"beta_h {beta_h}")


def episodes(folder):
    m = read_csv(folder / "metrics.csv")
    order = np.lexsort((m["episode"], m["seed"]))
    return {c: m[c][order] for c in COMPARED}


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
    first, second = tiny(0.0), tiny(0.01)
    broken = tiny(0.0, n_rbf=0)  # refused by the config
    result = run_sweep([first], tmp_path, workers=1, say=lambda _: None)
    assert result.done == [first.folder]
    finished = (tmp_path / first.folder / "summary.json").stat().st_mtime_ns

    # a half-finished run: stopped after its first episode, with a checkpoint
    from ctco.agents import CTCO

    half = CTCO(
        "point_mass_dense",
        hz=50,
        seeds=[0, 1],
        beta_h=0.01,
        n_rbf=1,
        batch_size=16,
        hidden=(32, 32),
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
    (tmp_path / "sweep.json").write_text(json.dumps({tiny(0.0).folder: {"minutes": 99}}))
    with pytest.raises(ValueError, match=r"already holds run .* with other settings"):
        run_sweep([tiny(0.0)], tmp_path, say=lambda _: None)


def test_extend_trains_a_shorter_run_on_to_the_longer_budget_keeping_what_it_did(tmp_path):
    # that an extended run equals one started with the longer budget: tests/test_loop.py
    quiet = lambda _: None  # noqa: E731
    short = tiny(0.0, seeds=(0,))  # one 20-second episode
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
    parts = plan_runs([tiny(0.0)], tmp_path, seeds_per_run=1)
    sweep._check_same_sweep(tmp_path, parts)  # as a sweep that trained them records them
    long = replace(tiny(0.0), minutes=2 * SECONDS)
    assert plan_runs([long], tmp_path) == [long]  # another budget: another run
    longer = plan_runs([long], tmp_path, extend=True)
    assert [r.folder for r in longer] == [r.folder for r in parts]
    assert {r.minutes for r in longer} == {2 * SECONDS}
    sweep._check_same_sweep(tmp_path, longer, extend=True)
    stored = json.loads((tmp_path / "sweep.json").read_text())
    assert {d["minutes"] for d in stored.values()} == {2 * SECONDS}


def test_the_ray_backend_gives_the_same_run_folders(tmp_path, monkeypatch):
    ray = pytest.importorskip("ray")
    monkeypatch.setenv("RAY_worker_niceness", "0")  # Ray's default, 15, starves on a busy machine
    runs = [tiny(0.0), tiny(0.01)]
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


def sweep_then_ctrl_c(root, runs, workers, ready):
    """Starts a sweep as `ctco sweep` would, waits until ``ready()``, sends Ctrl-C to its
    process group, and returns what it printed."""
    import os
    import signal
    import subprocess
    import sys
    import textwrap
    import time

    script = textwrap.dedent(
        f"""
        from ctco.experiments import RunSpec
        from ctco.sweep import run_sweep
        runs = [RunSpec.from_dict(d) for d in {[r.as_dict() for r in runs]!r}]
        run_sweep(runs, {str(root)!r}, workers={workers})
        """
    )
    sweep = subprocess.Popen(
        [sys.executable, "-c", script],
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    deadline = time.monotonic() + 300
    while not ready() and time.monotonic() < deadline:
        time.sleep(0.5)
    time.sleep(5.0)  # it is learning
    os.killpg(sweep.pid, signal.SIGINT)  # Ctrl-C reaches the whole process group
    output, _ = sweep.communicate(timeout=300)
    return output


def test_ctrl_c_checkpoints_the_running_run_and_starts_no_waiting_one(tmp_path):
    import dataclasses

    runs = [tiny(b, seeds=(0,)) for b in (0.0, 0.01, 0.02)]
    long = [dataclasses.replace(r, minutes=5.0) for r in runs]
    first = tmp_path / long[0].folder
    output = sweep_then_ctrl_c(tmp_path, long, 1, (first / "metrics.csv").exists)
    assert (first / "checkpoint.npz").exists(), output
    assert json.loads((first / "summary.json").read_text())["completed"] is False
    for waiting in long[1:]:
        assert not (tmp_path / waiting.folder / "config.json").exists(), output
    assert status_of(long[0], tmp_path).state == "partial"


def test_ctrl_c_at_a_sweeps_end_with_a_worker_idle_still_checkpoints(tmp_path):
    import dataclasses

    long = dataclasses.replace(tiny(0.0, seeds=(0,)), minutes=5.0)
    short = dataclasses.replace(tiny(0.01, seeds=(0,)), minutes=0.1)
    ended = tmp_path / short.folder / "summary.json"
    output = sweep_then_ctrl_c(tmp_path, [long, short], 2, ended.exists)
    assert status_of(short, tmp_path).state == "done", output
    assert (tmp_path / long.folder / "checkpoint.npz").exists(), output
    assert status_of(long, tmp_path).state == "partial", output


def write_metrics(folder, task_seconds):
    folder.mkdir(parents=True, exist_ok=True)
    from ctco.run_log import CsvTable

    table = CsvTable(folder / "metrics.csv", EPISODE_COLUMNS)
    for t in task_seconds:
        table.append({c: 0 for c in EPISODE_COLUMNS} | {"task_seconds": float(t)})


def test_the_last_task_time_is_read_from_the_end_of_a_long_metrics_file(tmp_path):
    from ctco.run_log import last_task_seconds

    assert last_task_seconds(tmp_path / "missing.csv") == 0.0
    write_metrics(tmp_path / "short", [])
    assert last_task_seconds(tmp_path / "short" / "metrics.csv") == 0.0
    # seeds of a population end episodes in turn; thousands of rows, more than the tail read
    write_metrics(tmp_path / "long", [20.0 * (i // 5 + 1) + (i % 5) * 0.01 for i in range(4000)])
    assert last_task_seconds(tmp_path / "long" / "metrics.csv") == pytest.approx(16000.04)
    with (tmp_path / "long" / "metrics.csv").open("a") as f:
        f.write("3,801,160")  # a row being written
    assert last_task_seconds(tmp_path / "long" / "metrics.csv") == pytest.approx(16000.04)
    episodes = read_csv(tmp_path / "long" / "metrics.csv")  # the report reads it meanwhile
    assert len(episodes["task_seconds"]) == 4000 and episodes["task_seconds"].max() == 16000.04


def test_cutting_the_metrics_back_on_resume_replaces_the_file_whole(tmp_path):
    from ctco.run_log import CsvTable

    write_metrics(tmp_path, [20.0, 40.0, 60.0])
    table = CsvTable(tmp_path / "metrics.csv", EPISODE_COLUMNS)
    table.truncate(2)
    assert list(read_csv(tmp_path / "metrics.csv")["task_seconds"]) == [20.0, 40.0]
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.csv"]  # no partial file left


def test_progress_counts_task_time_and_estimates_the_time_left_from_the_pace(tmp_path):
    from ctco.sweep import Progress, RunStatus

    a, b, c = (tiny(x) for x in (0.0, 0.01, 0.02))  # 30 task-seconds each
    statuses = [
        RunStatus(a, tmp_path / a.folder, "done"),
        RunStatus(b, tmp_path / b.folder, "partial"),
        RunStatus(c, tmp_path / c.folder, "new"),
    ]
    write_metrics(tmp_path / b.folder, [6.0])
    now = [100.0]
    lines = []
    progress = Progress(statuses, lines.append, workers=2, clock=lambda: now[0])
    progress.running = 2
    progress.report()
    # two seeds each: a task second of a run is two seed-task-seconds
    assert lines[-1] == "sweep: 1/3 done, 2 running, 0 failed, 0 waiting; 72 of 180 seed-task-s"
    write_metrics(tmp_path / b.folder, [18.0])  # b: 6 -> 18 task-s
    write_metrics(tmp_path / c.folder, [6.0])
    now[0] = 118.0  # 18 task-s in 2 x 18 busy s: b's 12 and c's 24 left end in 48 s
    progress.report()
    assert lines[-1].endswith("108 of 180 seed-task-s, about 1 min left")
    progress.finished(tmp_path / c.folder, {"error": "ValueError: boom"})
    progress.report()  # the failed run owes nothing: b's 12 task-s are left
    assert lines[-1].startswith("sweep: 1/3 done, 1 running, 1 failed, 0 waiting; 108 of 132")


def test_time_left_counts_the_workers_the_remaining_runs_can_use():
    from ctco.sweep import Progress

    now = [0.0]
    progress = Progress([], lambda line: None, workers=2, clock=lambda: now[0])
    progress.running = 2
    now[0] = 10.0  # 10 task-s trained in 2 x 10 busy s: 0.5 task-s per s and worker
    assert progress.wall_seconds_left([30.0, 30.0, 30.0, 30.0], 10.0) == pytest.approx(120.0)
    assert progress.wall_seconds_left([0.0, 30.0], 10.0) == pytest.approx(60.0)  # one run left
    assert progress.wall_seconds_left([40.0, 10.0, 10.0], 10.0) == pytest.approx(80.0)
    progress.running = 1  # from here one worker is busy: 5 more task-s in 10 s
    now[0] = 20.0
    assert progress.wall_seconds_left([30.0], 15.0) == pytest.approx(30.0 / (15.0 / 30.0))
    assert Progress([], print, clock=lambda: 0.0).wall_seconds_left([30.0], 0.0) is None


def test_no_two_runs_of_a_sweep_share_a_folder(tmp_path, capsys):
    from ctco.cli import main
    from ctco.experiments import experiment
    from ctco.sweep import run_sweep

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


CRASHING_SWEEP = """
import json, os, pathlib, sys
from ctco import sweep
from ctco.experiments import RunSpec

def dies_or_trains(spec_dict, folder, sender, extend):
    if "beta_h0.01" in folder:
        os._exit(9)  # as a process killed for memory would, without a word
    sweep.run_in_child(spec_dict, folder, sender, extend)

if __name__ == "__main__":
    root = pathlib.Path(sys.argv[1])
    runs = [RunSpec.from_dict(d) for d in json.loads(sys.argv[2])]
    statuses = [sweep.status_of(r, root) for r in runs]
    progress = sweep.Progress(statuses, print, workers=2)
    outcomes = sweep._run_local(statuses, 2, None, progress, child=dies_or_trains)
    print(json.dumps({s.spec.folder: o for s, o in outcomes}))
"""


def test_a_run_whose_process_dies_is_named_and_the_others_go_on(tmp_path):
    import subprocess
    import sys

    runs = [tiny(0.0, seeds=(0,)), tiny(0.01, seeds=(0,)), tiny(0.02, seeds=(0,))]
    script = tmp_path / "crashing_sweep.py"
    script.write_text(CRASHING_SWEEP)
    done = subprocess.run(
        [sys.executable, str(script), str(tmp_path), json.dumps([r.as_dict() for r in runs])],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    outcomes = json.loads(done.stdout.strip().splitlines()[-1])
    died = outcomes[runs[1].folder]["error"]
    assert died == "the run's process died (exit code 9) before it returned"
    assert outcomes[runs[0].folder] == outcomes[runs[2].folder] == {"completed": True}
    assert status_of(runs[1], tmp_path).state == "failed"
    assert died in (tmp_path / runs[1].folder / "error.txt").read_text()
    assert [status_of(r, tmp_path).state for r in (runs[0], runs[2])] == ["done", "done"]


def test_a_second_sweep_on_a_busy_folder_a_file_as_folder_and_backward_seeds_are_named(
    tmp_path, capsys
):
    from ctco.cli import main
    from ctco.sweep import _only_sweep_in

    busy = rf"another sweep is running in .* \(process {os.getpid()}\)"
    with _only_sweep_in(tmp_path), pytest.raises(ValueError, match=busy):  # a sweep there
        run_sweep([tiny(0.0)], tmp_path, say=lambda _: None)
    assert not (tmp_path / tiny(0.0).folder).exists()  # nothing started
    run_sweep([], tmp_path, say=lambda _: None)  # free again once it ends
    (tmp_path / "a_file").write_text("")
    with pytest.raises(ValueError, match="is a file; name a folder"):
        run_sweep([tiny(0.0)], tmp_path / "a_file", say=lambda _: None)
    with pytest.raises(SystemExit):
        main(["sweep", "table5_1", "--seeds", "5-2", "--dry-run"])
    assert "the seed range 5-2 runs backwards; write 2-5" in capsys.readouterr().err


def test_a_runs_process_is_interrupted_when_the_sweeps_process_dies():
    import ctypes
    import signal
    import sys

    from ctco.sweep import interrupt_when_parent_dies

    if not sys.platform.startswith("linux"):
        pytest.skip("PR_SET_PDEATHSIG is Linux's")
    previous = ctypes.c_int(0)
    libc = ctypes.CDLL(None)
    libc.prctl(2, ctypes.byref(previous), 0, 0, 0)  # PR_GET_PDEATHSIG
    try:
        assert interrupt_when_parent_dies()
        asked = ctypes.c_int(0)
        libc.prctl(2, ctypes.byref(asked), 0, 0, 0)
        assert asked.value == signal.SIGINT
    finally:
        libc.prctl(1, previous.value, 0, 0, 0)


def test_a_run_interrupted_before_its_loop_is_not_failed(tmp_path):
    import signal

    from ctco.sweep import RunStatus, _outcome

    class Died:
        def __init__(self, code):
            self.exitcode = code

        def join(self):
            pass

    class Closed:
        def recv(self):
            raise EOFError

    status = RunStatus(tiny(0.0), tmp_path / "run", "new")
    assert _outcome(Died(-signal.SIGINT), Closed(), status) == {"completed": False}
    assert not (tmp_path / "run" / "error.txt").exists()
    killed = _outcome(Died(-signal.SIGKILL), Closed(), status)["error"]
    assert killed == "the run's process died (killed by SIGKILL; out of memory?) before it returned"
    assert "memory" not in _outcome(Died(3), Closed(), status)["error"]  # exit code 3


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
