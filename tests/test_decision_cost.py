"""The learned cost per decision (``beta_h="auto"``): the dual step, its settings, and a run."""

import jax.numpy as jnp
import numpy as np
import pytest

from ctco.agents import CTCO
from ctco.agents.ctco import CTCOConfig
from ctco.agents.decision_cost import (
    BETA_H_FLOOR,
    RateMeter,
    ShortEpisodes,
    dual_step,
    largest_error,
)
from ctco.cli import main
from ctco.core.config import parse_settings
from ctco.training.run_log import read_csv

SMALL = {"hidden": (32, 32), "batch_size": 16}
AUTO = {"beta_h": "auto", "target_decision_rate": 1.5, "beta_h_lr": 1e-3, **SMALL}


def test_the_measured_rate_counts_executed_decisions_over_recent_task_time():
    meter = RateMeter(2, seconds=30.0)
    for _ in range(400):  # 4 decisions per second for 100 s on seed 0, none on seed 1
        meter.add(0, 0.25)
    assert meter.rate()[0] == pytest.approx(4.0) and meter.rate()[1] == 0.0
    for _ in range(60):  # then 1 per second for 60 s: two time constants later, near 1
        meter.add(0, 1.0)
    rate = meter.rate()[0]
    assert 1.0 < rate < 1.5  # about 1.39: what came before weighs exp(-2)
    again = RateMeter(2)
    again.load_state(meter.state())
    assert again.rate()[0] == rate


def test_the_dual_step_moves_log_beta_h_by_the_log_rate_error_and_stays_positive():
    lr, target = 0.1, 2.0
    beta = jnp.float32(0.01)
    durations = (0.25, 0.25, 1.0, 1.0, 0.5)  # 4/s twice, then 1/s twice, then on target
    path = []
    for d in durations:
        beta = dual_step(beta, jnp.float32(1.0 / d), target, lr)
        path.append(float(beta))
    # twice the target: log beta + lr * log 2 each time, i.e. beta * 2 ** lr
    assert path[0] == pytest.approx(0.01 * 2**0.1, rel=1e-5)
    assert path[1] == pytest.approx(0.01 * 2**0.2, rel=1e-5)
    # half the target: the same step down, so two of each bring it back where it started
    assert path[2] == pytest.approx(0.01 * 2**0.1, rel=1e-5)
    assert path[3] == pytest.approx(0.01, rel=1e-5)
    assert path[4] == pytest.approx(0.01, rel=1e-5)  # on target: no step
    # the error is clipped to +-bound: 8 times the target steps as 2 times it does; within the
    # bound the step is the unbounded one, bit for bit
    bounded = dual_step(beta, jnp.float32(16.0), target, lr, bound=np.log(2.0))
    assert float(bounded) == pytest.approx(float(beta) * 2**0.1, rel=1e-5)
    inside = dual_step(beta, jnp.float32(3.0), target, lr, bound=np.log(2.0))
    assert float(inside) == float(dual_step(beta, jnp.float32(3.0), target, lr))
    assert float(inside) == pytest.approx(float(beta) * 1.5**0.1, rel=1e-5)
    assert float(dual_step(beta, jnp.float32(0.25), target, lr, np.log(2.0))) == pytest.approx(
        float(beta) * 2**-0.1, rel=1e-5
    )
    slack = jnp.float32(1e-6)
    assert float(dual_step(slack, jnp.float32(0.5), target, lr)) == pytest.approx(BETA_H_FLOOR)
    assert float(dual_step(beta, jnp.float32(0.0), target, lr)) == float(beta)  # no rate yet


def test_the_largest_step_up_is_the_largest_step_down():
    """A rate can fall below the target only as far as the fewest decisions a policy can make,
    so the dual step's error is clipped there both ways."""
    assert largest_error(2.0, 1.0) == pytest.approx(np.log(2.0))
    assert largest_error(4.0, 0.7) == pytest.approx(np.log(4.0 / 0.7))
    assert largest_error(2.0, 0.0) == np.inf
    agent = CTCO("point_mass", hz=50, beta_h="auto", target_decision_rate=1.3, **SMALL)
    assert agent.fewest_decisions_per_second == pytest.approx(1.0)  # 20 s episodes, d_max 1 s
    extras = agent.batch_extras(np.array([0]), 3)
    np.testing.assert_allclose(extras["largest_rate_error"], np.full((3, 1), np.log(1.3)), 1e-6)
    # the update's step reads that bound: 10 decisions a second steps as 1.3 * 1.3 would
    beta = jnp.float32(0.01)
    batch = {"decision_rate": jnp.float32(10.0), "largest_rate_error": jnp.float32(np.log(1.3))}
    stepped, _ = agent.next_beta_h(beta, batch)
    assert float(stepped) == pytest.approx(0.01 * 1.3**agent.config.beta_h_lr, rel=1e-6)


def test_the_settings_say_what_auto_needs_and_refuse_nonsense():
    assert parse_settings(CTCOConfig, ["beta_h=auto", "target_decision_rate=2"]) == {
        "beta_h": "auto",
        "target_decision_rate": 2.0,
    }
    assert parse_settings(CTCOConfig, ["beta_h=0.01"]) == {"beta_h": 0.01}
    with pytest.raises(ValueError, match="give target_decision_rate"):
        CTCOConfig(beta_h="auto")
    with pytest.raises(ValueError, match="set beta_h='auto'"):
        CTCOConfig(target_decision_rate=2.0)
    with pytest.raises(ValueError, match="target_decision_rate must be None or a number > 0"):
        CTCOConfig(beta_h="auto", target_decision_rate=-1.0)
    with pytest.raises(ValueError, match="beta_h must be a number >= 0 or 'auto', got 'often'"):
        CTCOConfig(beta_h="often")
    with pytest.raises(ValueError, match=r"not above 1 / d_max = 1 decisions per second"):
        CTCOConfig(beta_h="auto", target_decision_rate=1.0)
    with pytest.raises(ValueError, match="above the base rate of 50 Hz"):
        CTCO("point_mass", hz=50, beta_h="auto", target_decision_rate=60.0)
    # 20 s episodes with options of at most 1.5 s take at least 14 decisions: 0.7 per second
    auto = {"beta_h": "auto", "d_max": 1.5, **SMALL}
    with pytest.raises(ValueError, match=r"not above 0\.7 decisions per second, the fewest"):
        CTCO("point_mass", hz=50, target_decision_rate=0.68, **auto)
    assert CTCO("point_mass", hz=50, target_decision_rate=0.72, **auto).learns_beta_h


def test_episodes_that_end_too_early_for_the_target_are_named_once_per_seed():
    short = ShortEpisodes(2, longest=1.0, target=1.5)
    for _ in range(9):  # episodes of 0.3 + 0.2 s: at least ceil(0.5 / 1) / 0.5 = 2 a second
        assert short.add(0, 0.3, False) is None and short.add(0, 0.2, True) is None
    told = short.add(0, 0.5, True)
    assert told is not None and "no fewer than 2 decisions" in told and "1.5" in told
    assert short.add(0, 0.5, True) is None  # once
    for _ in range(30):  # whole 20-second episodes allow 1 a second: nothing to say
        assert short.add(1, 20.0, True) is None
    assert short.fewest[1] == pytest.approx(1.0)


def test_a_task_whose_episodes_end_early_is_warned_about_an_unreachable_target():
    agent = CTCO(  # gymnasium's InvertedPendulum falls within a second under young policies
        "InvertedPendulum-v5",
        hz=50,
        beta_h="auto",
        target_decision_rate=1.5,
        hidden=(16, 16),
        batch_size=16,
        update_rate=5.0,
    )
    assert agent.fewest_decisions_per_second == 1.0  # its 40-second limit alone allows 1.5
    with pytest.warns(RuntimeWarning, match="CTCO seed 0: .* target_decision_rate=1.5 is out"):
        agent.learn(8.0, progress=False, eval_every=None)


def test_the_command_line_names_a_bad_target(capsys):
    code = main(["train", "--task", "point_mass", "--set", "beta_h=auto", "--minutes", "0.1"])
    assert code == 2
    assert "give target_decision_rate" in capsys.readouterr().err


def test_a_fixed_beta_h_is_not_learned_and_adds_no_column(tmp_path):
    agent = CTCO("point_mass_dense", hz=50, seed=0, beta_h=0.01, **SMALL)
    agent.learn(30.0, run_dir=tmp_path / "run", eval_every=None, progress=False)
    np.testing.assert_array_equal(np.asarray(agent.state.beta_h), [np.float32(0.01)])
    assert "beta_h" not in read_csv(tmp_path / "run" / "metrics.csv")


def test_a_learned_beta_h_moves_is_logged_and_resumes_exactly(tmp_path):
    whole = CTCO("point_mass_dense", hz=50, seed=0, **AUTO)
    result = whole.learn(50.0, run_dir=tmp_path / "whole", eval_every=None, progress=False)
    logged = read_csv(tmp_path / "whole" / "metrics.csv")["beta_h"]
    assert result.summary["beta_h"][0] == float(np.asarray(whole.state.beta_h)[0])
    assert len(set(logged)) > 1 and result.summary["beta_h"][0] != 0.005  # it moved

    first = CTCO("point_mass_dense", hz=50, seed=0, **AUTO)
    first.learn(30.0, run_dir=tmp_path / "part", eval_every=None, progress=False)
    rest = CTCO("point_mass_dense", hz=50, seed=0, **AUTO)
    rest.learn(50.0, run_dir=tmp_path / "part", eval_every=None, progress=False, extend=True)
    np.testing.assert_array_equal(np.asarray(rest.state.beta_h), np.asarray(whole.state.beta_h))
    resumed = read_csv(tmp_path / "part" / "metrics.csv")
    np.testing.assert_array_equal(resumed["beta_h"], logged)


def test_each_seed_of_a_population_learns_its_own_beta_h_as_it_would_alone():
    population = CTCO("point_mass_dense", hz=50, seeds=[0, 1], **AUTO)
    population.learn(40.0, eval_every=None, progress=False)
    alone = CTCO("point_mass_dense", hz=50, seeds=[1], **AUTO)
    alone.learn(40.0, eval_every=None, progress=False)
    betas = np.asarray(population.state.beta_h)
    assert betas[0] != betas[1]
    np.testing.assert_allclose(betas[1], np.asarray(alone.state.beta_h)[0], rtol=1e-3, atol=1e-6)


def test_ctco_train_with_a_learned_beta_h_says_where_it_ended(tmp_path, capsys):
    args = ["train", "--task", "point_mass_dense", "--minutes", "0.4", "--no-progress"]
    args += ["--out", str(tmp_path / "run"), "--set", "beta_h=auto"]
    args += ["--set", "target_decision_rate=2", "--set", "batch_size=16", "--set", "hidden=16,16"]
    assert main(args) == 0
    said = capsys.readouterr().out
    assert "learned beta_h (per seed) " in said and "towards 2 decisions per task second" in said


def rate_of_the_last_two_minutes(task, hz, target, folder, **settings):
    """A 10-task-minute run (64x64 networks, batch 64) with a learned beta_h towards ``target``:
    the mean decision rate of its last two minutes' episodes, and the agent."""
    agent = CTCO(
        task,
        hz=hz,
        seed=0,
        hidden=(64, 64),
        batch_size=64,
        beta_h="auto",
        target_decision_rate=target,
        **settings,
    )
    agent.learn(600.0, run_dir=folder, eval_every=None, progress=False)
    rows = read_csv(folder / "metrics.csv")
    last = np.asarray(rows["task_seconds"]) > 480.0
    return float(np.mean(np.asarray(rows["decisions_per_second"])[last])), agent


@pytest.mark.slow
@pytest.mark.parametrize("hz", [50.0, 500.0])
def test_a_short_run_meets_its_target_decision_rate_within_15_percent(hz, tmp_path):
    """point_mass_dense, 10 task-minutes: the episodes of the last two minutes decide at the
    target rate within 15%, at 50 and at 500 Hz (`pytest -m slow`). Once it holds the mass at
    the goal the agent decides 1.2-1.7 times a second by itself (the fewest possible: 1), so a
    target of 1.3 binds; while it learns it decides 2-4 times a second, so beta_h has to rise.
    Measured with seeds 0-2: 0.88-1.05 of the target; without the clip of the dual step's
    error, two of three seeds at 50 Hz ran away (2.5 and 3.0 times the target)."""
    rate, agent = rate_of_the_last_two_minutes("point_mass_dense", hz, 1.3, tmp_path / "run")
    assert abs(rate / 1.3 - 1.0) < 0.15, f"{rate:.2f} decisions per second at {hz:g} Hz"
    assert float(np.asarray(agent.state.beta_h)[0]) > 0.005  # it had to rise to get there


@pytest.mark.slow
@pytest.mark.parametrize("hz", [50.0, 500.0])
def test_on_cheetah_the_constraint_binds_and_a_short_run_meets_its_target_within_15_percent(
    hz, tmp_path
):
    """cheetah decides about 4 times a second at beta_h 0.005: a target of 2 binds, and after 10
    task-minutes (beta_h_lr 1e-3) the last two minutes' episodes decide at it within 15% at 50
    and at 500 Hz (measured 2.12 and 2.22 with the clipped step, 2.10 and 1.87 before it;
    `pytest -m slow`)."""
    rate, agent = rate_of_the_last_two_minutes("cheetah", hz, 2.0, tmp_path / "run", beta_h_lr=1e-3)
    assert abs(rate / 2.0 - 1.0) < 0.15, f"{rate:.2f} decisions per second at {hz:g} Hz"
    assert float(np.asarray(agent.state.beta_h)[0]) > 0.005  # it had to rise to get there
