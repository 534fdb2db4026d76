"""The training loop: reproducibility, resume after a kill, populations, logs."""

import functools
import json
import signal
import subprocess
import sys
import textwrap

import jax
import numpy as np
import pytest

from ctco.agents import CTCO
from ctco.training.run_log import EPISODE_COLUMNS, read_csv

SMALL = {"hidden": (32, 32), "batch_size": 16}
COMPARED = [c for c in EPISODE_COLUMNS if c != "wall_seconds"]


def short_run(run_dir=None, seeds=(0,), seconds=60.0, **kwargs):
    agent = CTCO("point_mass_dense", hz=50, seeds=list(seeds), **SMALL)
    return agent.learn(
        seconds, run_dir=run_dir, eval_every=20.0, eval_episodes=1, progress=False, **kwargs
    )


def test_two_runs_with_one_seed_give_identical_metrics():
    a, b = short_run(), short_run()
    for column in COMPARED:
        np.testing.assert_array_equal(a.episodes[column], b.episodes[column])
    np.testing.assert_array_equal(
        a.evaluations["discounted_return_mean"], b.evaluations["discounted_return_mean"]
    )
    assert a.episodes["updates"][-1] > 1000  # it really learned in between


def test_the_budget_and_the_update_rate_are_in_task_seconds():
    result = short_run(seconds=60.0)
    assert result.summary["task_seconds_done"][0] >= 60.0
    # learning starts once the replay holds a batch (16 decisions, a few task seconds);
    # from then on exactly update_rate = 50 updates per task second, capped at the budget
    updates = result.summary["updates"][0]
    assert 50 * 50 < updates <= 50 * 60
    episodes = result.episodes
    np.testing.assert_allclose(episodes["task_seconds"], 20.0 * (1 + np.arange(3)))


def test_resume_after_a_kill_equals_an_uninterrupted_run(tmp_path):
    whole = short_run(tmp_path / "whole", seconds=80.0, checkpoint_every=20.0)
    script = textwrap.dedent(
        f"""
        import os, signal
        from ctco.agents import CTCO
        from ctco.core.jax_cache import enable_compilation_cache
        enable_compilation_cache()
        def die(event):  # SIGKILL in the middle of the third episode's bookkeeping
            if event["kind"] == "episode" and event["row"]["episode"] == 2:
                os.kill(os.getpid(), signal.SIGKILL)
        agent = CTCO("point_mass_dense", hz=50, seeds=[0], hidden=(32, 32), batch_size=16)
        agent.learn(80.0, run_dir={str(tmp_path / "killed")!r}, eval_every=20.0, eval_episodes=1,
                    progress=False, checkpoint_every=20.0, callback=die)
        """
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert done.returncode == -signal.SIGKILL, done.stderr
    killed = read_csv(tmp_path / "killed" / "metrics.csv")
    assert len(killed["episode"]) == 3  # it died after writing the third row
    resumed = short_run(tmp_path / "killed", seconds=80.0, checkpoint_every=20.0, resume=True)
    assert resumed.summary["completed"]
    for column in COMPARED:
        np.testing.assert_array_equal(
            resumed.episodes[column], whole.episodes[column], err_msg=column
        )
    after = read_csv(tmp_path / "killed" / "eval.csv")
    np.testing.assert_array_equal(
        after["discounted_return_mean"], whole.evaluations["discounted_return_mean"]
    )


def test_resume_refuses_other_settings_and_a_fresh_start_refuses_an_existing_run(tmp_path):
    short_run(tmp_path / "run", seconds=20.0)
    refused = r"already holds a run; pass resume=True to continue it, or choose another run_dir"
    with pytest.raises(ValueError, match=refused):
        short_run(tmp_path / "run", seconds=20.0)
    with pytest.raises(ValueError, match=r"was started with task_seconds=20\.0, not 30\.0"):
        short_run(tmp_path / "run", seconds=30.0, resume=True)
    with pytest.raises(ValueError, match="nothing to resume"):
        short_run(tmp_path / "other", seconds=20.0, resume=True)


def run_for(seconds, run_dir, eval_every, **kwargs):
    agent = CTCO("point_mass_dense", hz=50, seeds=[0], **SMALL)
    return agent.learn(
        seconds, run_dir=run_dir, eval_every=eval_every, eval_episodes=1, progress=False, **kwargs
    )


@functools.cache
def started_with_60_seconds(eval_every):
    """The run an extension must equal (no folder: it is only compared with), once per schedule."""
    return run_for(60.0, None, eval_every)


@pytest.mark.parametrize(
    ("old", "every", "extra"),
    [
        (30.0, 20.0, 1),  # the old end is off the schedule: its closing evaluation is extra
        (30.0, 15.0, 1),  # on it, mid-episode: the last option ran past it, evaluated again
        (40.0, 20.0, 0),  # on it, at an episode's end: the closing one is the longer run's
    ],
)
def test_extending_a_finished_run_equals_a_run_started_with_the_longer_budget(
    tmp_path, old, every, extra
):
    longer = started_with_60_seconds(every)
    run_for(old, tmp_path / "run", every)
    extended = run_for(60.0, tmp_path / "run", every, extend=True)
    assert extended.summary["completed"] and extended.summary["task_seconds"] == 60.0
    for column in COMPARED:
        np.testing.assert_array_equal(
            extended.episodes[column], longer.episodes[column], err_msg=column
        )
    times, values = (extended.evaluations[c] for c in ("task_seconds", "discounted_return_mean"))
    kept = np.ones(len(times), dtype=bool)
    if extra:
        assert np.count_nonzero(times == old) == 1 and old not in longer.evaluations["task_seconds"]
        kept = times != old
    np.testing.assert_array_equal(times[kept], longer.evaluations["task_seconds"])
    np.testing.assert_array_equal(values[kept], longer.evaluations["discounted_return_mean"])
    assert json.loads((tmp_path / "run" / "config.json").read_text())["task_seconds"] == 60.0
    assert extended.summary["final_performance"] == longer.summary["final_performance"]


def test_a_run_extended_twice_equals_a_run_started_with_the_longest_budget(tmp_path):
    longer = started_with_60_seconds(15.0)
    run_for(30.0, tmp_path / "run", 15.0)
    run_for(45.0, tmp_path / "run", 15.0, extend=True)
    extended = run_for(60.0, tmp_path / "run", 15.0, extend=True)
    for column in COMPARED:
        np.testing.assert_array_equal(
            extended.episodes[column], longer.episodes[column], err_msg=column
        )
    times, values = (extended.evaluations[c] for c in ("task_seconds", "discounted_return_mean"))
    extra = np.isin(times, [30.0, 45.0]) & ~np.isin(times, longer.evaluations["task_seconds"])
    np.testing.assert_array_equal(times[~extra], longer.evaluations["task_seconds"])
    np.testing.assert_array_equal(values[~extra], longer.evaluations["discounted_return_mean"])


def test_an_extension_stopped_midway_resumes_as_the_longer_run(tmp_path):
    longer = started_with_60_seconds(20.0)
    run_for(30.0, tmp_path / "run", 20.0)
    stop = lambda event: event["kind"] != "episode"  # noqa: E731  (after the next episode)
    stopped = run_for(60.0, tmp_path / "run", 20.0, extend=True, callback=stop)
    assert not stopped.summary["completed"]
    assert json.loads((tmp_path / "run" / "config.json").read_text())["task_seconds"] == 60.0
    resumed = run_for(60.0, tmp_path / "run", 20.0, resume=True)  # a plain resume now
    for column in COMPARED:
        np.testing.assert_array_equal(
            resumed.episodes[column], longer.episodes[column], err_msg=column
        )


def test_extend_needs_a_longer_budget_and_a_plain_resume_names_it(tmp_path):
    short_run(tmp_path / "run", seconds=20.0)
    with pytest.raises(
        ValueError, match=r"task_seconds=20; extending it needs a budget of at least that, not 10"
    ):
        short_run(tmp_path / "run", seconds=10.0, extend=True)
    with pytest.raises(ValueError, match=r"not 40\.0; resume with the same settings \(or extend"):
        short_run(tmp_path / "run", seconds=40.0, resume=True)
    (tmp_path / "realtime").mkdir()  # a real-time run's checkpoint has no budget
    np.savez(tmp_path / "realtime" / "checkpoint.npz", __meta__=np.array(json.dumps({})))
    with pytest.raises(ValueError, match="holds a real-time run, which has no budget to extend"):
        short_run(tmp_path / "realtime", seconds=40.0, extend=True)


def test_resume_does_not_depend_on_the_order_of_the_stored_settings(tmp_path):
    short_run(tmp_path / "run", seconds=20.0)
    path = tmp_path / "run" / "checkpoint.npz"
    with np.load(path) as f:
        arrays = dict(f)
    meta = json.loads(str(arrays["__meta__"]))
    meta["config"] = dict(reversed(list(meta["config"].items())))  # as an older version wrote it
    arrays["__meta__"] = np.array(json.dumps(dict(reversed(list(meta.items())))))
    np.savez(path, **arrays)
    assert short_run(tmp_path / "run", seconds=20.0, resume=True).summary["completed"]


def catch_up(agent, target):
    """Calls ``update`` (up to 64 updates per call) until every seed has had ``target``
    updates."""
    while (owed := target - agent.updates).any():
        agent.update(owed)


def test_a_population_decides_and_updates_like_single_seed_runs():
    """S seeds in one process (vmap) start exactly like S separate runs (to float tolerance)."""
    seeds = [0, 1]
    population = CTCO("point_mass_dense", hz=50, seeds=seeds, **SMALL)
    singles = [CTCO("point_mass_dense", hz=50, seed=s, **SMALL) for s in seeds]
    from ctco.core.timing import gamma_step
    from ctco.envs.executor import execute

    gamma = gamma_step(0.02)
    obs = np.stack([env.reset()[0] for env in population.envs])
    single_obs = [agent.envs[0].reset()[0] for agent in singles]
    for step in range(30):
        seconds = np.array([step * 1.0] * len(seeds))
        decisions = population.decide(obs, seconds, np.ones(len(seeds), bool))
        for i, agent in enumerate(singles):
            mine = agent.decide(single_obs[i][None], seconds[:1], np.ones(1, bool))[0]
            np.testing.assert_allclose(decisions[i].params, mine.params, rtol=1e-5, atol=1e-6)
            seg = execute(agent.envs[0], mine, gamma)
            agent.observe(0, single_obs[i], mine, seg)
            single_obs[i] = seg.observation
            seg = execute(population.envs[i], decisions[i], gamma)
            population.observe(i, obs[i], decisions[i], seg)
            obs[i] = seg.observation
        if step >= 20:  # unequal debts: seed s owes s + 1 updates per decision
            target = (step - 19) * np.array([1, 2])
            catch_up(population, target)
            for i, agent in enumerate(singles):
                catch_up(agent, target[i : i + 1])
    for i, agent in enumerate(singles):
        assert population.updates[i] == agent.updates[0] == 10 * (i + 1)
        for name in ("actor", "critic", "target", "log_alpha"):
            mine = jax.tree.leaves(getattr(agent.state, name))
            theirs = jax.tree.leaves(getattr(population.state, name))
            for m, t in zip(mine, theirs, strict=True):
                np.testing.assert_allclose(np.asarray(t[i]), np.asarray(m[0]), rtol=1e-4, atol=1e-6)


def test_run_folder_has_config_metrics_tensorboard_plot_and_summary(tmp_path):
    result = short_run(tmp_path / "run", seeds=(3, 4), seconds=40.0)
    folder = tmp_path / "run"
    config = json.loads((folder / "config.json").read_text())
    assert config["agent"] == "ctco" and config["seeds"] == [3, 4]
    assert config["env"]["task"] == "point_mass_dense" and config["config"]["batch_size"] == 16
    metrics = read_csv(folder / "metrics.csv")
    assert sorted(set(metrics["seed"])) == [3.0, 4.0] and len(metrics["seed"]) == 4
    assert np.all(metrics["decisions_per_second"] == metrics["decisions"] / 20.0)
    events = list((folder / "tb").glob("seed_*/events.out.tfevents.*"))
    assert len(events) == 2 and all(e.stat().st_size > 0 for e in events)
    assert (folder / "learning_curve.png").stat().st_size > 10_000
    summary = json.loads((folder / "summary.json").read_text())
    last = {s: metrics["discounted_return"][metrics["seed"] == s][-1] for s in (3.0, 4.0)}
    assert summary["final_performance"]["per_seed"]["3"] == pytest.approx(last[3.0])
    assert summary["final_performance"]["mean"] == pytest.approx(np.mean(list(last.values())))
    # a 40-s run: its last bin, (-20, 40], holds both episodes of each seed; the one before none
    both = {s: metrics["discounted_return"][metrics["seed"] == s].mean() for s in (3.0, 4.0)}
    moving = summary["final_performance_moving_average"]
    assert moving["per_seed"]["4"] == pytest.approx(both[4.0])
    assert moving["window_seconds"] == 120.0
    assert result.summary["completed"] is True
    assert (folder / "model.npz").exists()
    evals = read_csv(folder / "eval.csv")
    np.testing.assert_allclose(sorted(set(evals["task_seconds"])), [0.0, 20.0, 40.0])


def test_a_saved_model_loads_and_acts_the_same(tmp_path):
    agent = CTCO("point_mass_dense", hz=50, seed=0, **SMALL)
    agent.learn(30.0, eval_every=None, progress=False)
    path = agent.save(tmp_path / "model")
    loaded = CTCO.load(path)
    obs = agent.envs[0].reset(seed=4)[0]
    np.testing.assert_array_equal(agent.predict_option(obs).omega, loaded.predict_option(obs).omega)
    at_500 = CTCO.load(path, hz=500)
    assert at_500.envs[0].dt == 0.002
    np.testing.assert_allclose(
        at_500.predict_option(obs).omega, agent.predict_option(obs).omega, rtol=1e-6
    )
    assert (
        at_500.predict_option(obs).actions.shape[0] > 5 * agent.predict_option(obs).actions.shape[0]
    )


def test_decision_events_add_up_to_the_episodes_and_can_stop_a_run_mid_episode(tmp_path):
    events = []

    def record(event):
        events.append(event)

    whole = short_run(tmp_path / "whole", seconds=20.0, callback=record)
    decided = [e["row"] for e in events if e["kind"] == "decision"]
    assert len(decided) == sum(whole.episodes["decisions"])
    times = np.array([row["task_seconds"] for row in decided])
    steps = np.array([row["steps"] for row in decided])
    np.testing.assert_allclose(np.diff(times), steps[1:] * 0.02, atol=1e-9)
    # the logged duration is the executed one (steps x dt, as in evaluations), not the chosen
    executed = np.array([row["duration"] for row in decided])
    chosen = np.array([row["chosen_duration"] for row in decided])
    np.testing.assert_allclose(executed, steps * 0.02, atol=1e-12)
    cut = np.cumsum(steps) % 1000 == 0  # the options the episode's end cut short
    np.testing.assert_array_equal(executed[~cut] >= chosen[~cut] - 1e-9, True)
    assert np.any(executed[~cut] > chosen[~cut] + 1e-6)  # ceil(d / dt) dt rounds up
    first = int(whole.episodes["decisions"][0])
    assert whole.episodes["duration_mean"][0] == pytest.approx(executed[:first].mean())

    def stop_after_five_task_seconds(event):
        return not (event["kind"] == "decision" and event["row"]["task_seconds"] > 5.0)

    stopped = short_run(tmp_path / "stopped", seconds=20.0, callback=stop_after_five_task_seconds)
    assert not stopped.summary["completed"] and len(stopped.episodes.get("episode", [])) == 0
    resumed = short_run(tmp_path / "stopped", seconds=20.0, resume=True)
    for column in COMPARED:
        np.testing.assert_array_equal(resumed.episodes[column], whole.episodes[column])


def _rewrite_checkpoint_config(run_dir, change):
    path = run_dir / "checkpoint.npz"
    with np.load(path) as f:
        arrays = dict(f)
    meta = json.loads(str(arrays["__meta__"]))
    change(meta["config"])
    arrays["__meta__"] = np.array(json.dumps(meta))
    np.savez(path, **arrays)


def test_resume_accepts_a_setting_added_since_at_its_default_and_names_a_changed_one(tmp_path):
    short_run(tmp_path / "run", seconds=20.0)
    # as a version of ctco written before `image_replay_size` existed stored it
    _rewrite_checkpoint_config(tmp_path / "run", lambda c: c.pop("image_replay_size"))
    assert short_run(tmp_path / "run", seconds=20.0, resume=True).summary["completed"]
    # a missing setting counts as its default (256), which this run did not use (16)
    _rewrite_checkpoint_config(tmp_path / "run", lambda c: c.pop("batch_size"))
    with pytest.raises(ValueError, match=r"config\.batch_size=256, not 16"):
        short_run(tmp_path / "run", seconds=20.0, resume=True)

    short_run(tmp_path / "other", seconds=20.0)
    _rewrite_checkpoint_config(tmp_path / "other", lambda c: c.update(batch_size=7))
    with pytest.raises(ValueError, match=r"was started with config\.batch_size=7, not \d+"):
        short_run(tmp_path / "other", seconds=20.0, resume=True)


def test_learning_starts_in_task_seconds_and_the_wait_is_said():
    from ctco.agents import DAC, SAC

    agent = SAC("point_mass", hz=50, seed=0, learning_starts=3.0, **SMALL)
    assert agent.waiting_to_learn() == "learning waits for 16 decisions and 3 task-s (0 so far)"
    result = agent.learn(5.0, eval_every=None, progress=False)
    # 16 decisions fill the batch by 0.32 s, but nothing is learned before 3 s: 2 s x 50 / s
    assert int(result.summary["updates"][0]) == 100
    assert agent.waiting_to_learn() == ""
    assert DAC("point_mass", hz=50, seed=0, hidden=(8, 8)).waiting_to_learn() == (
        "learning waits for the first rollout (40.96 task-s)"
    )


def test_sb3_style_callback_objects_see_every_event_and_can_stop_the_run():
    import ctco

    class Counting(ctco.Callback):
        def __init__(self):
            self.decisions = self.episodes = self.evaluations = 0

        def on_decision(self, row, agent):
            self.decisions += 1

        def on_episode_end(self, row, agent):
            self.episodes += 1

        def on_evaluation(self, row, agent):
            self.evaluations += 1

    counting = Counting()
    stop = ctco.StopOnEvaluationReturn(-1e9)  # any evaluation reaches it
    result = short_run(seconds=60.0, callback=ctco.CallbackList([counting, stop]))
    assert not result.summary["completed"]  # stopped at the evaluation of task second 0
    assert (counting.evaluations, counting.episodes, counting.decisions) == (1, 0, 0)
    whole = Counting()
    done = short_run(seconds=40.0, callback=whole)
    assert whole.episodes == 2 and whole.decisions == int(done.episodes["decisions"].sum())
    assert whole.evaluations == 3  # at 0, 20 and 40 task seconds
