"""Options that react (CTCO's ``interrupt_every``): the rest of an option, the rule that ends it,
and the executor's accounting of an interrupted option."""

import dataclasses
import json
import sys

import jax.numpy as jnp
import numpy as np
import pytest

import ctco
from ctco.agents import CTCO, SAC
from ctco.core.options import action_at, remaining_option
from ctco.core.statistics import mean_and_interval
from ctco.envs.executor import Interruption, execute

SMALL = {"hidden": (16, 16), "batch_size": 8}


def test_the_rest_of_a_constant_option_is_the_same_constant_for_the_time_left():
    omega = np.array([[0.3], [-0.7]])
    rest, d = remaining_option(omega, 0.8, 0.3)
    np.testing.assert_array_equal(rest, omega)
    assert d == pytest.approx(0.5)
    same, d0 = remaining_option(omega, 0.8, 0.0)
    np.testing.assert_array_equal(same, omega)
    assert d0 == 0.8


def test_the_rest_of_an_rbf_option_follows_its_trajectory_closely():
    rng = np.random.default_rng(0)
    errors = []
    for _ in range(100):
        omega = rng.uniform(-1, 1, (2, 3))
        duration = rng.uniform(0.1, 1.0)
        elapsed = rng.uniform(0, 0.9 * duration)
        rest, left = remaining_option(omega, duration, elapsed)
        assert left == pytest.approx(duration - elapsed)
        assert rest.min() >= omega.min() - 1e-12 and rest.max() <= omega.max() + 1e-12
        u = np.linspace(0, 1, 101)
        errors.append(
            np.abs(action_at(rest, u * left, left) - action_at(omega, elapsed + u * left, duration))
        )
    errors = np.array(errors)
    assert np.median(errors.max(axis=(1, 2))) < 0.05 and errors.max() < 0.2  # in a [-1, 1] box


@pytest.mark.parametrize("elapsed", [-0.1, 0.8, 1.0])
def test_a_rest_outside_the_option_is_refused(elapsed):
    with pytest.raises(ValueError, match=r"elapsed must be in \[0, 0.8\)"):
        remaining_option(np.zeros((1, 3)), 0.8, elapsed)


def constant_decision(env, steps, value=0.4):
    actions = np.full((steps, env.action_dim), value)
    return ctco.core.decision.Decision(actions, steps * env.dt, np.zeros(1))


@pytest.mark.parametrize("fast", [True, False])
def test_an_interrupted_option_earns_the_reward_steps_and_discount_of_what_it_executed(fast):
    gamma = 0.999
    env, reference = (ctco.make("point_mass", hz=100, seed=1) for _ in range(2))
    env.reset(), reference.reset()
    decision = constant_decision(env, 30)
    asked = []

    def stop(obs, elapsed_steps):
        asked.append(elapsed_steps)
        return elapsed_steps == 12

    cut = execute(env, decision, gamma, fast, Interruption(4, stop))
    assert asked == [4, 8, 12] and cut.interrupted and cut.steps == 12
    executed = dataclasses.replace(decision, actions=decision.actions[:12])
    whole = execute(reference, executed, gamma, fast)
    assert cut.reward == pytest.approx(whole.reward, rel=1e-12)
    assert cut.reward_sum == pytest.approx(whole.reward_sum, rel=1e-12)
    np.testing.assert_allclose(cut.observation, whole.observation, rtol=0, atol=1e-12)
    assert not whole.interrupted


def test_a_check_that_never_stops_leaves_the_option_as_it_was():
    env, reference = (ctco.make("point_mass", hz=500, seed=2) for _ in range(2))
    env.reset(), reference.reset()
    decision = constant_decision(env, 50, value=-0.6)
    checked = execute(env, decision, 0.9995, True, Interruption(10, lambda obs, k: False))
    plain = execute(reference, decision, 0.9995, True)
    assert checked.steps == plain.steps == 50 and not checked.interrupted
    assert checked.reward == pytest.approx(plain.reward, rel=1e-12)
    np.testing.assert_array_equal(checked.observation, plain.observation)


def test_without_interrupt_every_no_agent_has_a_check():
    for agent in (CTCO("point_mass", hz=50, **SMALL), SAC("point_mass", hz=50, **SMALL)):
        decision = agent.decide_deterministic(np.zeros((1, agent.obs_dim)))[0]
        assert agent.interruption(0, decision) is None


@pytest.mark.parametrize("margin", [0.0, 0.12])
def test_the_gain_is_the_critic_of_the_new_option_less_that_of_the_rest(margin):
    """A constructed critic, Q(s, omega, d) = 3 d: the gain of deciding anew is 3 (d_new -
    d_rest), and the option is ended exactly when that exceeds beta_h plus the margin."""
    agent = CTCO(
        "point_mass", hz=100, interrupt_every=0.05, beta_h=0.05, interrupt_margin=margin, **SMALL
    )
    agent.q_values = lambda critic, obs, omega, d: jnp.stack([3.0 * d, 3.0 * d + 1.0])
    agent.updates[:] = 1  # checks start with the seed's first update
    obs = np.zeros(agent.obs_dim)
    decision = agent.decide_deterministic(obs[None])[0]
    d_new = decision.duration  # the mean option at this observation
    omega = decision.params[:-1].reshape(agent.action_dim, -1)
    check = agent.interruption(0, decision)
    assert check is not None and check.every_steps == 5
    for elapsed_steps in (1, 5, 20, 40):
        elapsed = elapsed_steps * agent.dt
        if elapsed >= d_new:
            continue
        expected = 3.0 * (d_new - (d_new - elapsed))
        gain = agent.interruption_gain(0, obs, omega, d_new, elapsed)
        assert gain == pytest.approx(expected, abs=1e-5)
        assert check.stop(obs, elapsed_steps) == (expected > 0.05 + margin)


def test_a_margin_without_checks_is_refused_by_name():
    with pytest.raises(ValueError, match=r"interrupt_margin=0\.1 is a margin of interruption"):
        CTCO("point_mass", hz=50, interrupt_margin=0.1, **SMALL)
    with pytest.raises(ValueError, match="interrupt_margin"):
        CTCO("point_mass", hz=50, interrupt_every=0.02, interrupt_margin=-1.0, **SMALL)


@pytest.mark.parametrize(("margin", "cut"), [(-1e-4, False), (1e-4, True)])
def test_an_option_is_ended_at_the_first_check_iff_deciding_anew_beats_beta_h(margin, cut):
    agent = CTCO("point_mass", hz=50, interrupt_every=0.1, beta_h=0.005, **SMALL)
    agent.interruption_gain = lambda *args: 0.005 + margin
    rows, before_learning = [], []
    agent.learn(
        20.0,
        eval_every=None,
        progress=False,
        callback=lambda e: (
            (rows if agent.updates[0] else before_learning).append(e["row"])
            if e["kind"] == "decision"
            else None
        ),
    )
    long_enough = [  # the episode's end cut none of them
        r
        for r in rows
        if r["chosen_duration"] > 0.1 + 1e-9 and round(r["task_seconds"] / 20.0, 9) % 1 != 0
    ]
    assert long_enough and before_learning
    # before the first update no option is checked: each runs its ceil(d / dt) steps
    first = [r for r in before_learning if round(r["task_seconds"] / 20.0, 9) % 1 != 0]
    np.testing.assert_allclose(
        [r["duration"] for r in first],
        [np.ceil(r["chosen_duration"] / 0.02 - 1e-9) * 0.02 for r in first],
    )
    executed = np.array([r["duration"] for r in long_enough])
    if cut:
        np.testing.assert_allclose(executed, 0.1)  # every one at its first check, 5 steps
    else:  # each ran all its ceil(d / dt) steps
        chosen = np.array([r["chosen_duration"] for r in long_enough])
        np.testing.assert_allclose(executed, np.ceil(chosen / 0.02 - 1e-9) * 0.02)


def test_interruptions_are_counted_per_episode_and_an_extended_run_equals_the_longer_one(tmp_path):
    """On point_mass_moving with checks every 20 ms: metrics.csv counts the decisions that a
    check ended (not those the episode's end cut); the checkpoint holds the running episode's
    counts, so a run stopped mid-episode and extended equals the run made at the longer
    budget."""
    from ctco.training.run_log import read_csv

    settings = {"hidden": (32, 32), "batch_size": 16, "interrupt_every": 0.02}

    def run_for(seconds, run_dir=None, callback=None, **kwargs):
        agent = CTCO("point_mass_moving", hz=50, seeds=[0], **settings)
        return agent.learn(
            seconds, run_dir=run_dir, eval_every=None, progress=False, callback=callback, **kwargs
        )

    rows = []
    longer = run_for(40.0, tmp_path / "longer", lambda e: rows.append(e) if e["kind"] else None)
    cut = {0: 0, 1: 0}
    for event in rows:
        row = event["row"]
        if event["kind"] != "decision" or round(row["task_seconds"] / 20.0, 9) % 1 == 0:
            continue
        asked = max(1, int(np.ceil(row["chosen_duration"] / 0.02 - 1e-9)))
        cut[int((row["task_seconds"] - 1e-9) // 20.0)] += row["steps"] < asked
    metrics = read_csv(tmp_path / "longer" / "metrics.csv")
    np.testing.assert_array_equal(metrics["interruptions"], [cut[0], cut[1]])
    np.testing.assert_allclose(metrics["interruptions_per_second"], [cut[0] / 20, cut[1] / 20])
    assert cut[1] > 0 and np.all(metrics["executed_fraction"] < 1)
    assert longer.summary["interruptions_per_second"] == pytest.approx(cut[1] / 20)

    run_for(30.0, tmp_path / "run")
    extended = run_for(40.0, tmp_path / "run", extend=True)
    for column in ("discounted_return", "decisions", "interruptions", "executed_fraction"):
        np.testing.assert_array_equal(
            extended.episodes[column], longer.episodes[column], err_msg=column
        )


def test_checks_start_with_the_first_update_and_fall_on_whole_base_steps():
    agent = CTCO("point_mass", hz=500, interrupt_every=0.02, **SMALL)
    decision = agent.decide_deterministic(np.zeros((1, agent.obs_dim)))[0]
    assert agent.interruption(0, decision) is None  # the initial critic is random
    agent.updates[:] = 1
    check = agent.interruption(0, decision)
    assert check is not None and check.every_steps == 10
    for hz, every in ((50, 0.03), (50, 0.01), (100, 0.025)):
        with pytest.raises(ValueError, match=rf"interrupt_every={every:g} s is not a whole"):
            CTCO("point_mass", hz=hz, interrupt_every=every, **SMALL)


def test_no_check_where_the_rest_would_be_shorter_than_d_min():
    agent = CTCO("point_mass", hz=100, interrupt_every=0.05, d_min=0.2, **SMALL)
    agent.updates[:] = 1
    agent.interruption_gain = lambda *args: 1.0  # deciding anew always better
    omega = np.zeros(agent.omega_dim)
    decision = agent.to_decision(np.append(omega, 0.5))
    check = agent.interruption(0, decision)
    obs = np.zeros(agent.obs_dim)
    assert check.stop(obs, 25)  # 0.25 s left
    assert not check.stop(obs, 35)  # 0.15 s left < d_min


def test_predict_and_recorded_episodes_end_options_where_the_executor_does():
    """The step-wise ``predict`` and the recorded trajectories (the plots) ask the same checks
    at the same steps as the executor: the same decisions, the same executed lengths."""
    from ctco.training.evaluate import evaluate_policy, record_episode, run_episode

    agent = CTCO("point_mass", hz=100, interrupt_every=0.02, **SMALL)
    agent.updates[:] = 1
    # deciding anew wins at every second check (4 steps into an option), whatever the state
    agent.interruption_gain = lambda s, obs, omega, d, e: 1.0 if round(e / 0.01) % 4 == 0 else 0.0
    env = ctco.make("point_mass", hz=100, seed=0)
    executed = run_episode(env, agent.deterministic_policy(0), seed=3)
    lengths = np.round(executed.durations / 0.01).astype(int)
    assert executed.interruptions > 0 and lengths.max() == 4
    row = evaluate_policy(env, agent.deterministic_policy(0), agent.rho, [3], interrupts=True)
    assert row["interruptions_per_second"] == executed.interruptions / executed.seconds

    recorded = record_episode(env, agent.deterministic_policy(0), seed=3)
    np.testing.assert_array_equal(np.diff(recorded.decision_starts), lengths[:-1])

    obs, _ = env.reset(seed=3)
    state, actions, starts, start = None, [], [], True
    while True:
        action, state = agent.predict(obs, state, episode_start=start, deterministic=True)
        if state.step == 1:
            starts.append(len(actions))
        actions.append(action)
        obs, _, terminated, truncated, _ = env.step(action)
        start = False
        if terminated or truncated:
            break
    np.testing.assert_array_equal(starts, recorded.decision_starts)
    np.testing.assert_array_equal(np.array(actions), recorded.actions)


def interruption_benchmark():
    """benchmarks/interruption.py as a module (it imports its helpers, _docs, by name)."""
    import importlib.util
    import pathlib
    import sys

    benchmarks = pathlib.Path(__file__).resolve().parents[1] / "benchmarks"
    sys.path.insert(0, str(benchmarks))
    try:
        spec = importlib.util.spec_from_file_location(
            "interruption_bench", benchmarks / "interruption.py"
        )
        module = importlib.util.module_from_spec(spec)
        sys.modules["interruption_bench"] = module  # where its dataclass looks itself up
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(benchmarks))
    return module


def test_the_interruption_benchmark_pools_a_configurations_one_seed_parts():
    import pathlib

    module = interruption_benchmark()
    runs = [pathlib.Path(f"sweep/ctco_pm_50hz_n_rbf3_seed{s}") for s in (0, 1)]
    runs += [pathlib.Path("sweep/ctco_pm_500hz_n_rbf3_seeds0-1"), pathlib.Path("other/run")]
    assert module.grouped(runs, pool=True) == [
        ("ctco_pm_50hz_n_rbf3", runs[:2]),
        ("ctco_pm_500hz_n_rbf3", [runs[2]]),
        ("run", [runs[3]]),
    ]
    assert [name for name, _ in module.grouped(runs, pool=False)] == [r.name for r in runs]


def test_the_interruption_benchmark_keeps_its_measurements_and_tables_them_without_models(
    tmp_path,
):
    """Stored measurements read back equal, are used where the run has no model (and refused
    for other settings), and the evaluation rows are the hand-computed seed means and pooled
    rates."""
    module = interruption_benchmark()
    margins = [0.2]
    cases = len(module.cases(margins))
    # (seed, task, case, episode, FIELDS): return, seconds, decisions, interruptions, after jump
    one = np.zeros((1, 2, cases, 2, 5))
    one[0, :, :, 0] = (1.0, 20.0, 40, 4, 0.5)
    one[0, :, :, 1] = (0.5, 10.0, 20, 0, np.nan)
    other = one.copy()
    other[0, :, :, :, 0] = (0.0, 0.25)
    gains = [np.array([[0.0, 0.1, 0.1], [1.0, -0.1, 0.1], [0.0, 0.3, 0.9], [1.0, 0.2, 0.85]])]
    run = tmp_path / "sweep" / "ctco_pm_50hz_seed0"
    run.mkdir(parents=True)
    store = tmp_path / "store"
    module.Measured(gains, one, np.array(margins)).save(store / f"{run.name}.npz")

    found = module.measured(run, 2, margins, store)
    np.testing.assert_array_equal(found.episodes, one)
    np.testing.assert_array_equal(found.gains[0], gains[0])  # kept exactly, as float64
    with pytest.raises(SystemExit, match=r"no model\.npz, and no measurements of it with 3"):
        module.measured(run, 3, margins, store)
    with pytest.raises(SystemExit, match="margins"):
        module.measured(run, 2, [0.1], store)

    other[0, 0, 1, :, 0] = (0.5, 0.75)  # the second seed gains 0.5 with checks, moving only
    second = module.Measured(gains, other, np.array(margins))
    rows = module.eval_table([("pm", [found, second])], margins)[2:]
    assert len(rows) == 2 * cases
    seed_means = [0.75, 0.125]
    mean, half = mean_and_interval(seed_means)
    first = rows[0].split(" | ")
    assert first[1:4] == ["2", "moving", "none"]
    assert first[4] == f"{mean:.3f} +- {half:.3f}"
    assert first[5:7] == ["", "+0.000 +- 0.000"]  # no pair for itself; the jumps cost nothing
    assert first[7] == "0.500"  # the one finite return_after_jump of each seed
    assert first[8] == f"{120 / 60:.2f}" and first[9] == f"{8 / 60:.2f} |"
    # paired by seed: gains 0 and 0.5 over no checks, and over the static task with checks
    gain, gain_half = mean_and_interval([0.0, 0.5])
    checked = rows[1].split(" | ")
    assert checked[5] == checked[6] == f"{gain:+.3f} +- {gain_half:.3f}"
    assert rows[cases + 1].split(" | ")[5:7] == ["+0.000 +- 0.000", ""]  # static, checks
    assert module._paired(np.array([-0.0004, -0.0002]), np.zeros(2)).startswith("+0.000 +- ")
    gain_rows = module.gain_table([("pm", [found])], margins)[2:]
    assert gain_rows[0].split(" | ")[1:3] == ["1", "2"]  # two checks without a jump
    assert gain_rows[0].endswith("| 1.00 | 0.50 |")  # gains 0.1, 0.3 above 0 and above 0.2


def test_stored_interruption_measurements_are_of_the_run_as_it_is_now(tmp_path, monkeypatch):
    """A store is read back only for the run it was made from: a run trained on since (another
    model.npz) or another run of the same name (another config.json) is measured again, and
    measurements stored without a record are used only once the run has no model."""
    module = interruption_benchmark()
    margins = [0.2]
    run = tmp_path / "sweep" / "ctco_pm_50hz_seed0"
    run.mkdir(parents=True)
    (run / "config.json").write_text('{"seed": 0, "env": {"task": "point_mass_moving"}}')
    (run / "model.npz").write_bytes(b"first model")
    store = tmp_path / "store"
    episodes = np.zeros((1, 2, len(module.cases(margins)), 2, 5))
    made = []

    def fake_measure(folder, n, ms, every):
        made.append(folder)
        episodes[0, 0, 0, 0, 0] = len(made)  # each measurement tells itself apart
        return module.Measured(
            [np.zeros((1, 3))], episodes.copy(), np.array(ms), module.made_from(folder)
        )

    monkeypatch.setattr(module, "measure", fake_measure)
    first = module.measured(run, 2, margins, store)
    assert module.measured(run, 2, margins, store).episodes[0, 0, 0, 0, 0] == 1  # read back
    (run / "model.npz").write_bytes(b"trained on")
    assert module.measured(run, 2, margins, store).episodes[0, 0, 0, 0, 0] == 2
    (run / "model.npz").unlink()  # archived: the stored measurements are all there is
    assert module.measured(run, 2, margins, store).episodes[0, 0, 0, 0, 0] == 2
    # another run of the same name
    (run / "config.json").write_text('{"seed": 1, "env": {"task": "point_mass_moving"}}')
    with pytest.raises(SystemExit, match=r"another config\.json"):
        module.measured(run, 2, margins, store)
    legacy = module.Measured(first.gains, first.episodes, first.margins)  # no record
    legacy.save(store / f"{run.name}.npz")
    assert module.measured(run, 2, margins, store).episodes[0, 0, 0, 0, 0] == 1
    (run / "model.npz").write_bytes(b"a model again")
    assert module.measured(run, 2, margins, store).episodes[0, 0, 0, 0, 0] == 3
    assert len(made) == 3


def test_the_interruption_tables_say_when_their_stored_measurements_were_made():
    module = interruption_benchmark()
    empty = np.zeros((1, 2, 1, 1, 5))
    dated = module.Measured([], empty, np.array([]), {"measured": "2026-12-21 on vm"})
    undated = module.Measured([], empty, np.array([]))
    line = module.measured_line([("a", [dated, undated]), ("b", [dated])], 10)
    assert line.startswith("Measured before dates were stored; 2026-12-21 on vm, 10 episodes")
    today = module.Measured([], empty, np.array([]), {"measured": module.measured_on_today()})
    assert "(" in module.measured_line([("a", [today])], 10)  # today's: with the architecture


def test_the_interruption_benchmark_measures_the_moving_bag_at_its_own_check_interval(
    tmp_path, monkeypatch
):
    """visual_reacher_moving (without images, for speed), a policy trained on the still bag:
    on the moving task the bag moves under every running option and on the static one it
    stands still, whatever the run was trained on; checks every 40 ms (a base step at 25 Hz);
    a run of a task that does not move is refused by name."""
    module = interruption_benchmark()
    run = tmp_path / "ctco_bag_seed0"
    agent = CTCO(
        lambda seed: ctco.make(
            "visual_reacher_moving", hz=25, seed=seed, images=False, bag_speed=0.0
        ),
        seeds=[0],
        hidden=(32, 32),
        batch_size=16,
    )
    agent.learn(8.0, run_dir=run, eval_every=None, progress=False)
    speeds = []

    def recording(env, policy, seed):
        speeds.append(float(np.linalg.norm(env.task.velocity)))
        return run_episode(env, policy, seed=seed)

    run_episode = module.run_episode
    monkeypatch.setattr(module, "run_episode", recording)
    found = module.measure(run, 1, [])  # the interval: one base step at 25 Hz
    np.testing.assert_allclose(speeds, [0.05, 0.05, 0.0, 0.0])  # (moving, static) x 2 cases
    assert found.source["bag_speed"] == 0.05 and found.source["check_every"] == 0.04
    moved, _, fraction = found.gains[0].T
    assert moved.size > 100 and np.all(moved == 1.0) and np.all((fraction > 0) & (fraction < 1))
    assert found.episodes.shape == (1, 2, 2, 1, 5)
    np.testing.assert_array_equal(found.episodes[..., 1], 8.0)  # every episode 8 task-s
    (gain_row,) = module.gain_table([("bag", [found])], [])[2:]  # no row without motion
    assert "| yes |" in gain_row
    eval_rows = module.eval_table([("bag", [found])], [])[2:]
    assert [row.split(" | ")[2:4] for row in eval_rows] == [
        ["moving", "none"],
        ["moving", "every 40 ms, margin 0"],
        ["static", "none"],
        ["static", "every 40 ms, margin 0"],
    ]
    assert all(row.split(" | ")[7] == "" for row in eval_rows)  # no jumps to recover from
    config = (run / "config.json").read_text().replace("visual_reacher_moving", "point_mass")
    (run / "config.json").write_text(config)
    with pytest.raises(SystemExit, match="task 'point_mass'; this script measures"):
        module.measure(run, 1, [])


@pytest.mark.parametrize(
    ("hz", "asked", "interval"),
    [(50, None, 0.02), (500, None, 0.02), (25, None, 0.04), (70, None, 2 / 70), (100, 0.04, 0.04)],
)
def test_the_interruption_benchmark_checks_on_whole_base_steps(tmp_path, hz, asked, interval):
    module = interruption_benchmark()
    (tmp_path / "config.json").write_text(json.dumps({"env": {"task": "x", "hz": hz}}))
    assert module.check_interval(tmp_path, asked) == pytest.approx(interval, rel=1e-12)


def test_the_interruption_benchmark_refuses_checks_between_base_steps(tmp_path):
    module = interruption_benchmark()
    (tmp_path / "config.json").write_text(json.dumps({"env": {"task": "x", "hz": 25}}))
    with pytest.raises(SystemExit, match=r"--check-every 0.02 is not a whole .* nearest is 0.04"):
        module.check_interval(tmp_path, 0.02)


def test_the_interruption_benchmark_refuses_a_page_without_its_blocks_before_measuring(
    tmp_path, monkeypatch
):
    """--write to a page without the NAME-gain / NAME-eval markers stops at once with the
    markers to add (not a traceback after minutes of measuring); a page with them passes."""
    module = interruption_benchmark()
    docs = sys.modules["_docs"]
    monkeypatch.setattr(docs, "DOCS", tmp_path)
    (tmp_path / "page.md").write_text("<!-- x-gain:begin -->\n<!-- x-gain:end -->\n")
    with pytest.raises(SystemExit, match=r"no block 'x-eval' to write.*<!-- x-eval:begin -->"):
        module.require_blocks("page.md", ["x-gain", "x-eval"])
    with pytest.raises(SystemExit, match=r"no block 'y-gain', 'y-eval' to write"):
        module.require_blocks("page.md", ["y-gain", "y-eval"])  # every missing one at once
    (tmp_path / "reversed.md").write_text("<!-- x-gain:end -->\n<!-- x-gain:begin -->\n")
    with pytest.raises(SystemExit, match=r"no block 'x-gain'"):
        module.require_blocks("reversed.md", ["x-gain"])  # would write nothing
    with pytest.raises(SystemExit, match=r"no docs page missing\.md"):
        module.require_blocks("missing.md", ["x-gain"])
    monkeypatch.setattr(
        sys,
        "argv",
        ["interruption.py", "no/such/run", "--page", "page.md", "--name", "y", "--write"],
    )
    with pytest.raises(SystemExit, match="no block 'y-gain'"):
        module.main()
    (tmp_path / "page.md").write_text("<!-- x-eval:begin -->\nold\n<!-- x-eval:end -->\n")
    module.require_blocks("page.md", ["x-eval"])
    assert docs.replace_block("page.md", "x-eval", "new").read_text() == (
        "<!-- x-eval:begin -->\nnew\n<!-- x-eval:end -->\n"
    )


def test_the_separation_table_tells_the_gain_s_time_trend_from_what_it_sees_of_a_jump():
    """Checks whose gain only grows with the option's elapsed fraction separate "the target
    moved under the option" exactly as the fraction does, and nothing once the trend is taken
    out (AUC 0.5); a gain that rises by a jump separates it fully."""
    module = interruption_benchmark()
    assert module.auc(np.array([0.1, 0.4, 0.35, 0.8]), np.array([0, 0, 1, 1], bool)) == 0.75
    fraction = np.repeat(np.arange(10) / 10 + 0.05, 10)
    moved = np.zeros(100)
    for t in range(10):  # a jump is likelier the longer an option has run: t of 10 moved
        moved[10 * t : 10 * t + t] = 1.0

    def row_of(gain):
        found = module.Measured([np.column_stack([moved, gain, fraction])], np.zeros(0), [])
        (row,) = module.separation_table([("pm", [found])])[2:]
        return [float(x) for x in row.strip("| ").split(" | ")[2:]]

    by_fraction = module.auc(fraction, moved == 1.0)
    assert 0.7 < by_fraction < 1.0
    assert row_of(fraction) == pytest.approx([by_fraction, by_fraction, 0.5], abs=0.006)
    assert row_of(fraction + moved)[2] == 1.0  # the jump lifts the gain above its tenth's
    all_moved = module.Measured([np.column_stack([np.ones(5), np.ones(5), np.ones(5)])], [], [])
    assert module.separation_table([("bag", [all_moved])]) == []
