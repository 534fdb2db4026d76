"""Any gymnasium env on ctco's protocol (`ctco.TimedEnv`), and ctco's agents on it."""

import json

import gymnasium
import numpy as np
import pytest

import ctco
from ctco.agents import CTCO, DAC, SAC, FiGAR
from ctco.core.timing import gamma_step
from ctco.envs.executor import execute

SMALL = {"hidden": (16, 16), "batch_size": 8}


class Countdown(gymnasium.Env):
    """A task without a dt that terminates after ``length`` steps; reward = the action's sum."""

    observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (2,), np.float64)
    action_space = gymnasium.spaces.Box(-2.0, 2.0, (1,), np.float64)

    def __init__(self, length=3):
        self.length = length

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.left = self.length
        return np.array([self.left, self.np_random.uniform()]), {}

    def step(self, action):
        self.left -= 1
        obs = np.array([self.left, self.np_random.uniform()])
        return obs, float(np.sum(action)), self.left == 0, False, {}


def pendulum(**kwargs):
    return ctco.TimedEnv(gymnasium.make("Pendulum-v1"), **kwargs)


def test_the_time_step_comes_from_the_env_or_the_wrapper_and_its_absence_is_named():
    assert pendulum().dt == 0.05 and pendulum().hz == 20.0
    assert pendulum(dt=0.01).dt == 0.01
    with pytest.raises(
        ValueError, match=r"Countdown does not say its time step .*TimedEnv\(env, dt="
    ):
        ctco.TimedEnv(Countdown())
    with pytest.raises(ValueError, match="dt must be"):
        ctco.TimedEnv(Countdown(), dt=-1.0)


def test_rewards_are_rates_times_dt_or_pass_through_when_already_scaled():
    raw = gymnasium.make("Pendulum-v1")
    timed, scaled = pendulum(), pendulum(reward="scaled")
    for env in (raw, timed, scaled):
        env.reset(seed=4)
    for action in np.linspace(-2.0, 2.0, 7):
        _, r, *_ = raw.step([action])
        _, r_timed, _, _, info = timed.step(np.array([action]))
        _, r_scaled, *_ = scaled.step(np.array([action]))
        assert r_timed == pytest.approx(r * 0.05, rel=1e-12)
        assert info["task_reward"] == pytest.approx(r)
        assert r_scaled == r
    with pytest.raises(ValueError, match=r"reward must be 'rate'.* got 'per_step'"):
        pendulum(reward="per_step")


def test_the_time_limit_is_in_seconds_and_truncation_still_bootstraps():
    env = pendulum(dt=0.01, episode_seconds=0.3)
    env.reset(seed=0)
    flags = [env.step(np.zeros(1))[2:4] for _ in range(30)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])
    # the env's own 200-step limit still truncates
    own = pendulum()
    own.reset(seed=0)
    steps = 0
    while True:
        steps += 1
        if own.step(np.zeros(1))[3]:
            break
    assert steps == 200
    # an option cut by the time limit is truncated, not terminal, in the agent's replay
    agent = SAC(pendulum(episode_seconds=0.1), seed=0, **SMALL)
    e = agent.envs[0]
    obs = e.reset()[0]
    decision = agent.to_decision(np.array([0.5]))
    for _ in range(2):
        segment = execute(e, decision, gamma_step(e.dt))
    assert segment.truncated and not segment.terminated
    agent.observe(0, obs, decision, segment)
    assert agent.replay.data["terminal"][0, 0] == 0.0


def test_the_envs_own_termination_ends_the_episode_without_bootstrap():
    env = ctco.TimedEnv(Countdown(3), dt=0.1, episode_seconds=10.0)
    env.reset(seed=0)
    out = [env.step(np.ones(1)) for _ in range(3)]
    assert [o[2] for o in out] == [False, False, True] and not out[-1][3]
    assert out[0][1] == pytest.approx(0.1)  # a rate of 1 for 0.1 s
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.ones(1))


def test_spaces_ctco_cannot_use_are_refused_with_what_to_do():
    class Unbounded(Countdown):
        action_space = gymnasium.spaces.Box(-np.inf, np.inf, (1,), np.float64)

    class Discrete(Countdown):
        action_space = gymnasium.spaces.Discrete(3)

    class TwoCameras(Countdown):
        camera = gymnasium.spaces.Box(0, 255, (4, 4, 3), np.uint8)
        observation_space = gymnasium.spaces.Dict({"left": camera, "right": camera})

    class Counted(Countdown):
        observation_space = gymnasium.spaces.Discrete(4)

    with pytest.raises(ValueError, match=r"bounds must be finite .*RescaleAction"):
        ctco.TimedEnv(Unbounded(), dt=0.1)
    with pytest.raises(ValueError, match="1-D Box action space"):
        ctco.TimedEnv(Discrete(), dt=0.1)
    with pytest.raises(ValueError, match=r"at most one image .*\['left', 'right'\]"):
        ctco.TimedEnv(TwoCameras(), dt=0.1)
    with pytest.raises(ValueError, match="a Box or a Dict of Boxes, got Discrete"):
        ctco.TimedEnv(Counted(), dt=0.1)
    with pytest.raises(ValueError, match=r"action must have shape \(1,\), got \(2,\)"):
        env = pendulum()
        env.reset(seed=0)
        env.step(np.zeros(2))


def test_the_first_reset_uses_the_wrappers_seed():
    a, b = pendulum(seed=3), gymnasium.make("Pendulum-v1")
    np.testing.assert_array_equal(a.reset()[0], b.reset(seed=3)[0])
    np.testing.assert_array_equal(a.reset()[0], b.reset()[0])  # the stream continues


@pytest.mark.parametrize("make_env", [pendulum, lambda: ctco.TimedEnv(Countdown(50), dt=0.1)])
def test_a_state_is_restored_exactly_or_refused_with_a_reason(make_env):
    env = make_env()
    env.reset(seed=1)
    for _ in range(5):
        env.step(np.full(1, 0.3))
    state = env.get_state()
    other = make_env()
    if not json.loads(str(state["meta"]))["restorable"]:
        with pytest.raises(ValueError, match=r"cannot be restored .*cannot resume"):
            other.set_state(state)
        return
    other.set_state(state)
    for a in (0.5, -1.0, 2.0):
        np.testing.assert_array_equal(env.step(np.array([a]))[0], other.step(np.array([a]))[0])
    np.testing.assert_array_equal(env.reset()[0], other.reset()[0])  # the random stream too


@pytest.mark.parametrize("cls", [CTCO, SAC, FiGAR, DAC])
def test_every_agent_learns_on_a_gymnasium_env(cls):
    settings = {"hidden": (8, 8)} if cls is DAC else SMALL
    alone = cls(gymnasium.make("Pendulum-v1"), seed=0, **settings)
    result = alone.learn(12.0, eval_every=10.0, eval_episodes=1, progress=False)
    assert result.summary["task"] == "Pendulum-v1" and result.summary["hz"] == 20.0
    assert result.evaluations["task_seconds"].max() >= 10.0
    assert alone.envs[0].task_time > 0.0  # evaluations ran on an env of their own
    assert np.all(result.episodes["discounted_return"] < 0.0)  # Pendulum's costs, times dt


def test_a_population_of_gymnasium_envs_runs_each_seed_as_it_would_run_alone():
    alone = CTCO(gymnasium.make("Pendulum-v1"), seed=1, **SMALL)
    first = alone.learn(10.0, eval_every=None, progress=False)
    population = CTCO(lambda s: gymnasium.make("Pendulum-v1"), seeds=[0, 1], **SMALL)
    both = population.learn(10.0, eval_every=None, progress=False)
    mine = both.episodes["seed"] == 1
    np.testing.assert_allclose(
        both.episodes["discounted_return"][mine], first.episodes["discounted_return"], rtol=1e-6
    )
    assert not np.allclose(
        both.episodes["discounted_return"][~mine], first.episodes["discounted_return"]
    )


def test_hz_cannot_change_an_env_that_is_already_made():
    with pytest.raises(ValueError, match=r"hz=500 cannot change an env .*TimedEnv\(env, dt"):
        CTCO(gymnasium.make("Pendulum-v1"), hz=500, **SMALL)


def test_a_run_on_pendulum_resumes_exactly(tmp_path):
    def run(**kwargs):
        agent = CTCO(lambda s: gymnasium.make("Pendulum-v1"), seed=0, **SMALL)
        return agent.learn(
            30.0, run_dir=tmp_path / "run", eval_every=None, progress=False, **kwargs
        )

    whole = CTCO(lambda s: gymnasium.make("Pendulum-v1"), seed=0, **SMALL).learn(
        30.0, eval_every=None, progress=False
    )

    def stop_at_13_seconds(event):
        return not (event["kind"] == "decision" and event["row"]["task_seconds"] > 13.0)

    assert not run(callback=stop_at_13_seconds).summary["completed"]
    resumed = run(resume=True)
    for column in ("task_seconds", "discounted_return", "decisions"):
        np.testing.assert_array_equal(resumed.episodes[column], whole.episodes[column])
