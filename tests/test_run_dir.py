"""The run folder: its files' names live in one place, and one rule says when a run is done."""

import json

import pytest

from ctco.training.run_dir import RunDir


def write_summary(run, **summary):
    run.path.mkdir(parents=True, exist_ok=True)
    run.summary.write_text(json.dumps(summary))


def test_done_means_completed_and_of_this_budget(tmp_path):
    run = RunDir(tmp_path / "run")
    assert not run.completed(600.0)  # no summary yet
    write_summary(run, completed=True, task_seconds=600.0)
    assert run.completed(600.0)
    assert not run.completed(1200.0)  # a shorter run, to extend
    assert not run.completed(300.0)  # a longer one is another run
    write_summary(run, completed=False, task_seconds=600.0)
    assert not run.completed(600.0)  # stopped early
    write_summary(run, completed=True)  # a hand-made summary that names no budget
    assert run.completed(600.0)
    write_summary(run, completed=True, task_seconds=600.0 + 1e-10)  # rounding
    assert run.completed(600.0)


def test_a_summary_cut_short_is_an_error_not_a_verdict(tmp_path):
    run = RunDir(tmp_path)
    run.summary.write_text('{"completed": tr')
    with pytest.raises(ValueError):
        run.completed(600.0)


def test_remove_run_deletes_only_ctco_files(tmp_path):
    run = RunDir(tmp_path)
    for path in run.own_files():
        path.write_text("x")
    (run.tensorboard / "seed_0").mkdir(parents=True)
    (tmp_path / "notes.txt").write_text("mine")
    run.remove_run()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_the_archive_keeps_what_the_report_reads(tmp_path):
    run = RunDir(tmp_path)
    kept = {p.name for p in run.archived_files()}
    assert kept == {"config.json", "metrics.csv", "eval.csv", "summary.json"}  # no checkpoint
    assert {p.name for p in run.archived_files(models=True)} == kept | {"model.npz"}
    assert run.last_error() is None
    run.write_error("Traceback ...\nValueError: bad")
    assert run.last_error() == "ValueError: bad"
    assert str(run) == str(tmp_path) and run.holds_run() is False
