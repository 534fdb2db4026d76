"""point_mass_moving: the target jumps at random times in task seconds, the same at every rate,
the reward follows it, and an episode resumes exactly."""

import itertools

import numpy as np
import pytest

import ctco
from ctco.envs.suite import DENSE_REACH_RADIUS, TARGET_AREA

SECONDS = 20.0


def towards_the_target(obs):
    """A PD controller on the observation: position, velocity, target."""
    return np.clip(5.0 * (obs[4:6] - obs[:2]) - 1.0 * obs[2:4], -1.0, 1.0)


def episode(hz, seed=3, jump_every=2.0, action=(0.3, -0.2)):
    """Per base step: task time, target (from the observation), mass, reward, next jump;
    ``action`` a constant, or a function of the observation."""
    env = ctco.make("point_mass_moving", hz=hz, seed=seed, jump_every=jump_every)
    obs, _ = env.reset()
    rows, done = [], False
    while not done:
        a = action(obs) if callable(action) else np.array(action)
        obs, reward, terminated, truncated, info = env.step(a)
        mass = env.physics.named.data.geom_xpos["pointmass", :2].copy()
        rows.append((info["task_time"], obs[4:6].copy(), mass, reward, env.task.next_jump))
        done = terminated or truncated
    return rows, env


def targets_at(rows, times):
    by_time = {round(t, 9): target for t, target, *_ in rows}
    return np.array([by_time[round(t, 9)] for t in times])


def test_the_target_jumps_at_the_same_task_times_at_50_and_500_hz():
    slow, _ = episode(50)
    fast, _ = episode(500)
    assert len(slow) == 1000 and len(fast) == 10000  # 20 s at both rates
    common = [t for t, *_ in slow]
    np.testing.assert_array_equal(targets_at(slow, common), targets_at(fast, common))
    jumps = {tuple(target) for _, target, *_ in fast}
    assert 4 <= len(jumps) <= 30  # about 10 jumps in 20 s at a mean of 2 s
    assert np.abs(np.array(list(jumps))).max() <= TARGET_AREA


def test_the_target_moves_only_in_the_step_where_a_jump_time_falls():
    rows, _ = episode(500)
    dt = 1.0 / 500
    for (_, before, _, _, due), (t, after, *_) in itertools.pairwise(rows):
        if due <= t + 1e-12:  # a jump was due within this step (t - dt, t]
            assert not np.array_equal(before, after) and due > t - dt - 1e-12
        else:
            np.testing.assert_array_equal(before, after)


def test_the_reward_is_the_dense_rate_towards_the_current_target_times_dt():
    for hz in (50, 500):
        rows, _ = episode(hz)
        for _, target, mass, reward, _ in rows:
            rate = max(0.0, 1.0 - np.linalg.norm(target - mass) / DENSE_REACH_RADIUS)
            assert reward == pytest.approx(rate / hz, abs=1e-12)
    assert max(r for *_, r, _ in rows) > 0  # the mass passes near some target


def test_with_jump_every_inf_the_target_stays_where_the_episode_put_it():
    rows, _ = episode(50, jump_every=float("inf"))
    assert len({tuple(target) for _, target, *_ in rows}) == 1


def state_after(hz, steps):
    """An env with the target jumping every second on average, ``steps`` base steps into its
    episode (pushed to one corner), and its state."""
    env = ctco.make("point_mass_moving", hz=hz, seed=5, jump_every=1.0)
    env.reset()
    for _ in range(steps):
        env.step(np.array([0.5, 0.5]))
    return env, env.get_state()


def restored(hz, state):
    """Another env (another seed) set to ``state``."""
    other = ctco.make("point_mass_moving", hz=hz, seed=99, jump_every=1.0)
    other.reset()
    other.set_state(state)
    return other


def test_an_episode_restored_mid_way_goes_on_exactly():
    env, state = state_after(100, 250)
    ahead = [env.step(np.array([-0.4, 0.1]))[:2] for _ in range(500)]
    other = restored(100, state)
    again = [other.step(np.array([-0.4, 0.1]))[:2] for _ in range(500)]
    for (obs_a, r_a), (obs_b, r_b) in zip(ahead, again, strict=True):
        np.testing.assert_array_equal(obs_a, obs_b)
        assert r_a == r_b


@pytest.mark.parametrize("value", [0, -1.0, "soon"])
def test_a_jump_interval_that_is_not_positive_is_refused_by_name(value):
    with pytest.raises(ValueError, match="jump_every must be > 0 seconds"):
        ctco.make("point_mass_moving", hz=50, jump_every=value)


@pytest.mark.parametrize(
    "task, measures",
    [("point_mass_moving", ["return_after_jump"]), ("point_mass_obstacle", ["rejected_share"])],
)
def test_a_run_extended_from_mid_episode_equals_the_longer_run(tmp_path, task, measures):
    """The checkpoint holds the task's own state (point_mass_moving: the target and the next
    jump's time; point_mass_obstacle: the episode's step counts; the run stops 10 s into its
    second episode), so the extension goes on with the same jumps and measures."""
    from ctco.agents import CTCO
    from ctco.training.run_log import EPISODE_COLUMNS

    def run_for(seconds, run_dir=None, **kwargs):
        agent = CTCO(task, hz=50, seeds=[0], hidden=(32, 32), batch_size=16)
        return agent.learn(seconds, run_dir=run_dir, eval_every=None, progress=False, **kwargs)

    longer = run_for(40.0)
    run_for(30.0, tmp_path / "run")
    extended = run_for(40.0, tmp_path / "run", extend=True)
    assert longer.episodes[measures[0]][-1] > 0.0 or task == "point_mass_moving"
    for column in [*(c for c in EPISODE_COLUMNS if c != "wall_seconds"), *measures]:
        np.testing.assert_array_equal(
            extended.episodes[column], longer.episodes[column], err_msg=column
        )


def returns_after_jumps_by_hand(rows):
    """The return in the second after each move of the target, from the per-step rows: the
    rewards of the steps ending in [m, m + 1), m the end of the step in which it moved;
    only moves with a whole second left in the episode."""
    times = np.array([t for t, *_ in rows])
    rewards = np.array([r for *_, r, _ in rows])
    targets = np.array([target for _, target, *_ in rows])
    moved = [
        times[i] for i in range(1, len(rows)) if not np.array_equal(targets[i - 1], targets[i])
    ]
    return [
        rewards[(times >= m - 1e-9) & (times < m + 1 - 1e-9)].sum()
        for m in moved
        if times[-1] >= m + 1 - 1e-9
    ]


@pytest.mark.parametrize("hz", [50, 500])
def test_the_return_after_a_jump_is_the_rewards_of_the_second_after_it(hz):
    rows, env = episode(hz, seed=4, jump_every=2.0, action=towards_the_target)
    by_hand = returns_after_jumps_by_hand(rows)
    assert len(by_hand) >= 4
    measured = env.episode_measures()["return_after_jump"]
    assert measured == pytest.approx(np.mean(by_hand), abs=1e-12)
    assert 0.05 < measured < 0.9  # it heads for each new target within the second (0.13)


def test_the_run_logs_the_measure_in_metrics_eval_and_summary_and_nan_without_a_jump(tmp_path):
    """metrics.csv, eval.csv and summary.json carry the measure; an episode without a counted
    jump writes NaN, read back as NaN, and a final window without one summarizes to None."""
    import json

    from ctco.agents import CTCO
    from ctco.training.run_log import read_csv

    _, env = episode(50, jump_every=float("inf"))
    assert np.isnan(env.episode_measures()["return_after_jump"])
    for jump_every, folder in ((2.0, tmp_path / "moving"), (np.inf, tmp_path / "static")):
        agent = CTCO(
            lambda seed, j=jump_every: ctco.make("point_mass_moving", seed=seed, jump_every=j),
            seeds=[0],
            hidden=(32, 32),
            batch_size=16,
        )
        run = agent.learn(40.0, run_dir=folder, eval_every=40.0, eval_episodes=1, progress=False)
        logged = read_csv(folder / "metrics.csv")["return_after_jump"]
        np.testing.assert_array_equal(logged, run.episodes["return_after_jump"])
        evaluated = read_csv(folder / "eval.csv")["return_after_jump"]
        summary = json.loads((folder / "summary.json").read_text())["task_measures"]
        config = json.loads((folder / "config.json").read_text())
        assert config["task_measures"] == ["return_after_jump"]  # what the report reads
        if np.isfinite(jump_every):
            assert logged.shape == (2,) and np.all((logged >= 0) & (logged <= 1))
            assert summary["return_after_jump"] == pytest.approx(logged[-1])
            assert np.all((evaluated >= 0) & (evaluated <= 1))
        else:
            assert np.all(np.isnan(logged)) and np.all(np.isnan(evaluated))
            assert summary["return_after_jump"] is None


def test_a_task_state_saved_before_the_measure_resumes_with_no_moves_recorded():
    env, state = state_after(50, 150)
    state["task"] = state["task"][:3]  # [target x, target y, next jump]: the older layout
    other = restored(50, state)
    assert other.task.moved_at == [] and other.task.last_time == pytest.approx(3.0)
    np.testing.assert_array_equal(other.step(np.zeros(2))[0], env.step(np.zeros(2))[0])
    state["task"] = state["task"][:2]
    with pytest.raises(ValueError, match=r"a saved task state is .* got 2 numbers"):
        other.set_state(state)


def test_a_static_policy_is_evaluated_on_the_moving_task_with_interruption(tmp_path, capsys):
    """`ctco eval --option jump_every=... --set interrupt_every=...`: the same learned state on
    the moving variant, with checks; a setting that shaped the networks cannot change."""
    from ctco.agents import CTCO
    from ctco.cli import main

    env = lambda seed: ctco.make("point_mass_moving", hz=50, seed=seed, jump_every=np.inf)  # noqa: E731
    CTCO(env, seeds=[0], hidden=(32, 32), batch_size=16).learn(
        20.0, run_dir=tmp_path / "static", eval_every=None, progress=False
    )
    model = tmp_path / "static" / "model.npz"
    plain = CTCO.load(model)
    moving = CTCO.load(model, options={"jump_every": 2.0}, settings={"interrupt_every": 0.02})
    assert plain.envs[0].task.jump_every == np.inf and moving.envs[0].task.jump_every == 2.0
    assert plain.config.interrupt_every is None and moving.config.interrupt_every == 0.02
    obs = np.random.default_rng(0).normal(size=(1, plain.obs_dim))
    np.testing.assert_array_equal(
        plain.decide_deterministic(obs)[0].params, moving.decide_deterministic(obs)[0].params
    )
    with pytest.raises(ValueError, match=r"'hidden' cannot change .* interrupt_every, interrupt"):
        CTCO.load(model, settings={"hidden": (8, 8)})
    with pytest.raises(ValueError, match="give env, or hz and options for the saved task"):
        CTCO.load(model, env=env, options={"jump_every": 2.0})
    checked = CTCO.load(model, settings={"interrupt_every": "0.06", "interrupt_margin": 0.1})
    assert checked.config.interrupt_every == 0.06 and checked.config.interrupt_margin == 0.1
    checked.save(tmp_path / "checked.npz")
    off = CTCO.load(tmp_path / "checked.npz", settings={"interrupt_every": None})
    assert off.config.interrupt_every is None and off.config.interrupt_margin == 0.0
    args = ["eval", "--run", str(tmp_path / "static"), "--episodes", "2"]
    assert main([*args, "--option", "jump_every=2", "--set", "interrupt_every=0.02"]) == 0
    printed = capsys.readouterr().out
    assert "with jump_every=2, interrupt_every=0.02" in printed
    assert "interruptions/s" in printed and "return_after_jump" in printed
    assert main([*args, "--set", "interrupt_every=0.05"]) == 2  # 2.5 base steps at 50 Hz
    assert "use a multiple of 0.02 s, e.g. 0.04" in capsys.readouterr().err
