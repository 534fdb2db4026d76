"""The real-time runner: pacing, the learner beside the actor, and the faults it must survive."""

import json
import os
import time

import jax
import numpy as np
import pytest

import ctco
from ctco.robot.boundary import RobotError
from ctco.training.realtime import PacedTask, RealTimeRunner

TINY = {"hidden": (16, 16), "batch_size": 8, "update_rate": 10.0}
HZ = 25


def make_agent(**settings):
    return ctco.SAC("point_mass_dense", hz=HZ, seed=0, **{**TINY, **settings})


def paced():
    return PacedTask(ctco.make("point_mass_dense", hz=HZ, seed=0))


class FailingTask(PacedTask):
    """A task whose robot stops answering after ``cycles`` cycles."""

    def __init__(self, cycles: int) -> None:
        super().__init__(ctco.make("point_mass_dense", hz=HZ, seed=0))
        self.left = cycles

    def receive(self):
        self.left -= 1
        if self.left < 0:
            raise RobotError("the robot at tcp://127.0.0.1:1 did not answer 'read' within 0.5 s")
        return super().receive()


@pytest.mark.parametrize("bad", [0, 65, 2.5, True])
def test_updates_per_call_is_a_whole_number_from_1_to_64(bad):
    with pytest.raises(
        ValueError, match=f"updates_per_call must be a whole number from 1 to 64, got {bad}"
    ):
        RealTimeRunner(make_agent(), paced(), updates_per_call=bad)


def test_a_run_keeps_the_cycle_time_stores_every_decision_and_learns(tmp_path):
    agent = make_agent()
    start = time.perf_counter()
    result = RealTimeRunner(agent, paced(), tmp_path / "run").run(4.0)
    wall = time.perf_counter() - start
    s = result.summary
    assert s["completed"] and s["cycles"] == 4 * HZ
    assert s["decisions"] == 4 * HZ  # SAC decides every base step
    assert agent.replay.size[0] == s["decisions"]  # every finished decision reached the replay
    assert s["updates"] > 0 and s["learner_error"] is None
    assert 4.0 <= s["wall_seconds"] < wall  # paced by the wall clock (compiling came first)
    saved = ctco.SAC.load(tmp_path / "run" / "checkpoint.npz")
    assert saved.updates[0] == s["updates"]


@pytest.mark.parametrize("updates_per_call", [1, 5])
def test_nothing_is_compiled_once_the_clock_runs(updates_per_call):
    """The acting and update programs are compiled before the clock starts (ahead of time,
    from their shapes; calls of up to 5 updates use the buffers of 1 and 16), so none lands in
    the learner's thread nor in a cycle."""
    agent = make_agent(batch_size=12)  # programs no other test compiled first
    runner = RealTimeRunner(agent, paced(), updates_per_call=updates_per_call)
    compiled = []

    def listen(name, seconds, **kwargs):
        if name == "/jax/core/compile/backend_compile_duration":
            compiled.append(runner.steps)

    jax.monitoring.register_event_duration_secs_listener(listen)
    try:
        summary = runner.run(2.0).summary
    finally:
        jax.monitoring.unregister_event_duration_listener(listen)
    assert summary["updates"] > 0
    assert set(compiled) <= {0}  # all before the first cycle


def test_the_actor_decides_with_the_weights_the_learner_published():
    agent = make_agent()
    runner = RealTimeRunner(agent, paced())
    seen = []

    def fault(updates):
        seen.append(runner.learner.published)

    runner.learner_fault = fault
    runner.run(3.0)
    assert len(seen) > 1 and seen[0] is not seen[-1]  # new weights were published
    obs = np.zeros((1, agent.obs_dim))
    published = np.asarray(agent._policy_params(obs, True, state=runner.learner.published))
    current = np.asarray(agent._policy_params(obs, True))
    np.testing.assert_allclose(published, current)  # the last publication is the final state


def test_a_crashed_learner_leaves_the_actor_acting_and_the_run_checkpointed(tmp_path):
    def fault(updates):
        if updates >= 5:
            raise RuntimeError("injected learner failure")

    agent = make_agent()
    runner = RealTimeRunner(agent, paced(), tmp_path / "run", learner_fault=fault)
    result = runner.run(3.0)
    s = result.summary
    assert s["completed"] and s["cycles"] == 3 * HZ  # the actor went on
    assert "injected learner failure" in s["learner_error"]
    saved = ctco.SAC.load(tmp_path / "run" / "checkpoint.npz")
    assert saved.updates[0] == s["updates"] >= 5  # no update after the crash
    assert saved.replay.size[0] == s["decisions"]  # and every decision stored

    resumed_agent = make_agent()
    resumed = RealTimeRunner(resumed_agent, paced(), tmp_path / "run", resume=True).run(5.0)
    assert resumed.summary["task_seconds"] == pytest.approx(5.0)
    assert resumed.summary["learner_error"] is None
    assert resumed_agent.updates[0] > s["updates"]
    assert resumed_agent.replay.size[0] == 5 * HZ


def test_a_checkpoint_holds_where_the_run_stands_and_older_real_time_runs_still_resume(tmp_path):
    from ctco.core.npz_files import read_npz

    run = tmp_path / "run"
    RealTimeRunner(make_agent(), paced(), run).run(1.0)
    meta, _ = read_npz(run / "checkpoint.npz")
    assert meta["realtime"]["steps"] == HZ and meta["realtime"]["dt"] == pytest.approx(1 / HZ)
    assert not (run / "realtime.json").exists()  # one file: agent and step count together

    old = tmp_path / "old"  # how ctco wrote a real-time checkpoint before: two files
    trained = ctco.SAC.load(run / "checkpoint.npz")
    trained.save(old / "checkpoint.npz", include_replay=True)
    where = {"steps": HZ, "dt": 1 / HZ, "episodes": [], "wall_seconds": 1.0}
    (old / "realtime.json").write_text(json.dumps(where))
    agent = make_agent()
    resumed = RealTimeRunner(agent, paced(), old, resume=True)
    assert resumed.steps == HZ and agent.replay.size[0] == trained.replay.size[0] == HZ
    assert resumed.run(2.0).summary["task_seconds"] == pytest.approx(2.0)


def test_a_slow_learner_never_delays_the_actor():
    calls, cycles_during = [], []

    def slow(updates):
        calls.append(updates)
        before = runner.steps
        time.sleep(0.5)
        cycles_during.append(runner.steps - before)

    agent = make_agent(update_rate=50.0)
    runner = RealTimeRunner(agent, paced(), learner_fault=slow)
    s = runner.run(4.0).summary
    # the learner really was slow: half a second a call, over the run's wall time
    assert 2 <= len(calls) <= s["wall_seconds"] / 0.5 + 1
    assert s["cycles"] == 4 * HZ
    # the actor went on acting through every slow call (a learner that held it up would leave
    # 0 cycles in each); not the missed deadlines, which the machine's own stalls also make
    # (28 with four busy processes on 2 cores; 188 once in the full suite beside a sweep run)
    finished = cycles_during[:-1]  # the last call may outlast the run
    assert finished and min(finished) > 0
    assert s["wall_seconds"] < 4.0 * 1.5  # a blocking learner would add about 4 s


def test_a_robot_that_stops_answering_ends_the_run_with_its_error_and_loses_nothing(tmp_path):
    agent = make_agent()
    runner = RealTimeRunner(agent, FailingTask(cycles=40), tmp_path / "run")
    with pytest.raises(RobotError, match="did not answer"):
        runner.run(10.0)
    saved = ctco.SAC.load(tmp_path / "run" / "checkpoint.npz")
    assert saved.replay.size[0] == 40  # every finished decision is in the checkpoint
    summary = (tmp_path / "run" / "summary.json").read_text()
    assert '"completed": false' in summary


needs_rendering = pytest.mark.skipif(
    os.environ.get("MUJOCO_GL") == "disable", reason="needs offscreen OpenGL (EGL or OSMesa)"
)


@needs_rendering
def test_the_visual_reacher_learns_in_real_time_against_the_arm_process_and_survives_its_death(
    tmp_path,
):
    pytest.importorskip("zmq")
    from ctco.robot.reacher import RobotReacher
    from ctco.robot.sim_arm import SimArmProcess

    agent = ctco.SAC(
        "visual_reacher",
        hz=25,
        seed=0,
        hidden=(16, 16),
        batch_size=8,
        update_rate=5.0,
        encoder_channels=4,
        encoder_layers=1,
    )
    with SimArmProcess() as arm:  # a failing assertion must not leave the arm running
        # 2 s: an arm process starved of CPU (a loaded 2-core machine) may be late, not dead
        task = RobotReacher(arm.connect(timeout=2.0), hz=25)
        runner = RealTimeRunner(agent, task, tmp_path / "run")

        killed_at = []

        def kill_the_arm(updates):
            if runner.steps >= 50 and not killed_at:
                arm.kill()
                killed_at.append(time.perf_counter())

        runner.learner_fault = kill_the_arm
        with pytest.raises(RobotError, match="did not answer"):
            runner.run(8.0)
        task.robot.disconnect()
        assert killed_at, "the arm stopped answering before it was killed"
        # the arm's death ends the run at its next cycle (one 2 s timeout), not at some later
        # deadline; measured from the kill, so that a slow start on a loaded machine does not count
        assert time.perf_counter() - killed_at[0] < 20
    saved = ctco.SAC.load(tmp_path / "run" / "checkpoint.npz")
    assert 50 <= saved.replay.size[0] == runner.steps
    # the action of the cycle that failed went out (its lateness is recorded), its result not
    assert runner.log.summary()["cycles"] in (runner.steps, runner.steps + 1)


def test_ctco_train_realtime_prints_the_cycle_statistics_and_refuses_bad_options(tmp_path, capsys):
    from ctco.cli import main

    out = tmp_path / "run"
    code = main(
        [
            "train",
            "--agent",
            "sac",
            "--task",
            "point_mass_dense",
            "--hz",
            "25",
            "--minutes",
            "0.05",
            "--realtime",
            "--set",
            "hidden=16,16",
            "--set",
            "batch_size=8",
            "--out",
            str(out),
        ]
    )
    printed = capsys.readouterr().out
    assert code == 0
    assert "in real time at 25 Hz: 3.0 s" in printed and "cycles 75, missed deadlines" in printed
    assert (out / "model.npz").exists() and (out / "summary.json").exists()
    assert main(["train", "--task", "point_mass", "--option", "images=false"]) == 2
    assert "point_mass's options (none)" in capsys.readouterr().err
    assert main(["train", "--task", "point_mass", "--realtime", "--robot", "sim"]) == 2
    assert "--robot drives the visual_reacher task" in capsys.readouterr().err
