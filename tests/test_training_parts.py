"""The loop's parts on their own: the evaluation schedule, the logger, the run summary, and
settings given as values (how a sweep's runs pass them)."""

import numpy as np
import pytest

from ctco.agents.ctco import CTCOConfig
from ctco.core.config import parse_settings, typed_settings
from ctco.experiments.specs import RunSpec
from ctco.experiments.train_spec import agent_for
from ctco.training.eval_schedule import EvalSchedule, on_schedule_after
from ctco.training.logger import RunLogger
from ctco.training.run_dir import RunDir
from ctco.training.run_log import read_csv
from ctco.training.summary import summarize


def test_evaluations_fall_on_the_schedule_and_once_at_the_budget():
    schedule = EvalSchedule(every=10.0, budget=25.0, population=2)
    times = {0: [], 1: []}
    reached = np.zeros(2)
    for step in np.arange(0.0, 40.0, 3.0):  # seed 0 moves by 3 s, seed 1 by 4.5 s
        reached = np.array([step, step * 1.5])
        for s, t in schedule.due(reached, np.array([True, True])):
            times[s].append(t)
            schedule.evaluated(s, t, float(reached[s]))
    assert times[0] == [0.0, 12.0, 21.0, 25.0]  # the first time at or after 0, 10, 20; the end
    assert times[1] == [0.0, 13.5, 22.5, 25.0]
    assert np.all(np.isinf(schedule.next_eval))
    # the closing evaluations were capped at 25 s: on the schedule, the next one is 30 s
    assert list(schedule.next_on_schedule) == [30.0, 30.0]
    assert on_schedule_after(20.0, 10.0) == 30.0 and on_schedule_after(19.99, 10.0) == 20.0


def test_a_seed_that_owes_updates_is_not_evaluated_until_it_catches_up():
    schedule = EvalSchedule(every=10.0, budget=100.0, population=2)
    assert schedule.due(np.array([0.0, 0.0]), np.array([False, True])) == [(1, 0.0)]


def test_extending_moves_a_pending_closing_evaluation_onto_the_schedule():
    schedule = EvalSchedule(every=10.0, budget=25.0, population=1)
    for t in (0.0, 10.0, 20.0):
        schedule.evaluated(0, t, t)
    assert schedule.next_eval[0] == 25.0
    schedule.budget = 50.0
    schedule.extend(old_budget=25.0)
    assert schedule.next_eval[0] == 30.0


def test_no_evaluation_without_a_period_even_after_extending():
    schedule = EvalSchedule(every=None, budget=10.0, population=3)
    assert schedule.due(np.full(3, 5.0), np.ones(3, bool)) == []
    schedule.budget = 20.0
    schedule.extend(old_budget=10.0)  # an extension of a run without evaluations had one
    assert schedule.due(np.full(3, 20.0), np.ones(3, bool)) == []


def _episode_row(seed, t):
    return {
        "seed": seed,
        "episode": 0,
        "task_seconds": t,
        "discounted_return": 0.5 * t,
        "integral_return": t,
        "decisions": 4,
        "decisions_per_second": 2.0,
        "duration_mean": 0.5,
        "duration_std": 0.1,
        "duration_p05": 0.4,
        "duration_p50": 0.5,
        "duration_p95": 0.6,
        "updates": 7,
        "wall_seconds": 1.0,
    }


def test_the_logger_keeps_rows_in_memory_and_in_the_tables_and_restores_a_checkpoints(tmp_path):
    run = RunDir(tmp_path)
    log = RunLogger(run, [0, 1])
    log.open()
    log.updates({"critic_loss": np.array([1.0, 3.0])}, np.array([True, False]))
    log.updates({"critic_loss": np.array([2.0, np.nan])}, np.array([True, True]))
    assert list(log.update_sums["critic_loss"]) == [3.0, 0.0]  # NaN counts as 0
    assert list(log.update_counts) == [2, 1]
    log.episode(0, _episode_row(0, 2.0), np.array([0.5] * 4))
    assert log.update_counts[0] == 0 and log.update_sums["critic_loss"][0] == 0.0
    assert log.update_counts[1] == 1  # the other seed's episode goes on
    log.episode(1, _episode_row(1, 3.0), np.array([0.5] * 4))
    assert log.rows_written() == (2, 0)
    log.close()
    assert list(read_csv(run.metrics)["task_seconds"]) == [2.0, 3.0]
    episodes, evaluations = log.tables()
    assert list(episodes["discounted_return"]) == [1.0, 1.5] and evaluations == {}

    again = RunLogger(run, [0, 1])
    again.restore(metric_rows=1, eval_rows=0, purge_ms=np.array([2000, 2000]))
    again.close()
    assert [r["seed"] for r in again.episodes] == [0]
    assert list(read_csv(run.metrics)["seed"]) == [0]


def test_without_a_folder_the_logger_only_keeps_rows():
    log = RunLogger(None, [3])
    log.open()
    log.episode(0, _episode_row(3, 1.0), np.array([0.5]))
    assert log.rows_written() == (0, 0) and len(log.episodes) == 1


def test_the_summary_reads_the_final_window_of_the_episodes():
    rows = [_episode_row(0, t) for t in (10.0, 50.0, 95.0, 100.0)]
    rows[-1]["duration_mean"] = 1.5
    episodes = {k: np.array([r[k] for r in rows], dtype=float) for k in rows[0]}
    summary = summarize(
        agent="ctco",
        env_spec={"task": "point_mass", "hz": 50.0},
        seeds=[0],
        budget=100.0,
        completed=True,
        seconds_done=np.array([100.0]),
        episodes=episodes,
        updates=np.array([7]),
        wall_seconds=3.0,
    )
    # the last 10% of 100 s: the episodes ending after 90 s
    assert summary["final_performance"]["mean"] == pytest.approx((47.5 + 50.0) / 2)
    assert summary["duration_mean"] == pytest.approx(1.0)
    assert summary["episodes"] == 4 and summary["updates"] == [7]
    assert summary["duration_quantiles"] == {"p05": 0.4, "p50": 0.5, "p95": 0.6}


def test_settings_given_as_values_take_the_fields_types_and_keep_every_digit():
    typed = typed_settings(CTCOConfig, {"beta_h": 0, "hidden": [32, 16], "actor_lr": 1.2345678e-4})
    assert typed["beta_h"] == 0.0 and isinstance(typed["beta_h"], float)
    assert typed["hidden"] == (32, 16)
    assert typed["actor_lr"] == 1.2345678e-4  # the text form "%g" would give 0.000123457
    assert typed_settings(CTCOConfig, {"n_rbf": "3"}) == parse_settings(CTCOConfig, ["n_rbf=3"])
    with pytest.raises(ValueError, match="no setting 'beta'"):
        typed_settings(CTCOConfig, {"beta": 0.1})


def test_a_run_spec_builds_the_agent_ctco_train_builds():
    spec = RunSpec(
        "ctco", "point_mass", 50.0, (0, 1), 1.0, (("beta_h", 0), ("actor_lr", 1.2345678e-4))
    )
    agent = agent_for(spec)
    from_text = parse_settings(CTCOConfig, ["beta_h=0", "actor_lr=1.2345678e-4"])
    assert agent.config == CTCOConfig(**from_text)
    assert agent.seeds == [0, 1] and agent.dt == pytest.approx(0.02)


def test_the_progress_bar_moves_at_most_every_tenth_of_a_second_and_ends_at_the_end(capsys):
    from ctco.training import progress_bar

    bar = progress_bar.ProgressBar(100.0, enabled=True)
    calls = []
    done = 0.0

    def seconds_done():
        calls.append(done)
        return done

    for step in range(1, 2001):  # far faster than one move per 0.1 s
        done = step * 0.05
        bar.update(seconds_done, lambda: "")
    assert 1 <= len(calls) < 200
    bar.close()
    assert bar.bar.n == pytest.approx(100.0)  # close moved it to the last position
    before = len(calls)
    quiet = progress_bar.ProgressBar(100.0, enabled=False)
    quiet.update(seconds_done, lambda: "")
    quiet.close()
    assert len(calls) == before  # without a bar nothing is asked
