"""What a run ran on: config.json's ``provenance``, kept across resumes, and the report's
table of it."""

import json

import jax
import mujoco
import numpy as np

from ctco.agents import CTCO
from ctco.experiments.report import provenance_tables
from ctco.training import provenance

SMALL = {"hidden": (16, 16), "batch_size": 8}


def test_a_record_names_the_installed_versions_and_the_machine():
    record = provenance.record(12.5)
    assert record["from_task_seconds"] == 12.5
    assert record["software"]["jax"] == jax.__version__
    assert record["software"]["mujoco"] == mujoco.__version__
    assert record["machine"]["cpus"] >= 1 and record["machine"]["processor"]
    assert len(record["software"]["ctco_source"]) == 12
    same = provenance.extended([record], 30.0)
    assert same == [record]  # nothing changed: no new record
    older, now = provenance.extended([], 30.0)  # a run started before ctco recorded it
    assert older == provenance.UNRECORDED and now["from_task_seconds"] == 30.0


def test_a_resumed_run_adds_a_record_only_where_the_software_changed(tmp_path, monkeypatch):
    run = tmp_path / "run"

    def train(seconds, **kwargs):
        agent = CTCO("point_mass", hz=50, seeds=[0], **SMALL)
        agent.learn(seconds, run_dir=run, eval_every=None, progress=False, **kwargs)
        return json.loads((run / "config.json").read_text())["provenance"]

    first = train(4.0)
    assert len(first) == 1 and first[0]["from_task_seconds"] == 0.0
    assert first[0]["software"] == provenance.software()

    newer = {**provenance.software(), "mujoco": "99.0.0"}
    monkeypatch.setattr(provenance, "software", lambda: newer)
    second = train(8.0, extend=True)
    assert second[0] == first[0] and len(second) == 2
    assert second[1]["software"]["mujoco"] == "99.0.0"
    assert np.isclose(second[1]["from_task_seconds"], 4.0, atol=1.0)  # where it stood
    assert train(12.0, extend=True) == second  # the same software again: no record


def test_the_report_counts_the_runs_per_software_and_machine(tmp_path):
    def run_with(name, records):
        folder = tmp_path / name
        folder.mkdir()
        config = {"agent": "ctco"} | ({"provenance": records} if records is not None else {})
        (folder / "config.json").write_text(json.dumps(config))

    (tmp_path / "sweep.json").write_text("{}")
    assert provenance_tables(tmp_path) == []
    record = {**provenance.record(0.0), "xla_flags": ""}
    moved = {**record, "from_task_seconds": 60.0, "machine": {"processor": "X", "cpus": 4}}
    run_with("old", None)
    run_with("a", [record])
    run_with("b", [record, moved, {**record, "from_task_seconds": 90.0}])  # back: counted once
    run_with("not_in_the_sweep", [moved])
    (tmp_path / "sweep.json").write_text(json.dumps({"old": {}, "a": {}, "b": {}}))
    (table,) = provenance_tables(tmp_path)
    rows = [line.strip("| ").split(" | ") for line in table.splitlines()[4:]]
    here = f"{record['machine']['processor']}, {record['machine']['cpus']} CPUs"
    counts = {(where, int(n)) for _, where, n in rows}
    assert counts == {("", 1), (here, 2), ("X, 4 CPUs", 1)}
    by_machine = {where: software for software, where, _ in rows}
    assert by_machine[""].startswith("not recorded")
    assert f"mujoco {mujoco.__version__}" in by_machine[here]
