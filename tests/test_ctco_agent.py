"""The CTCO agent's mathematics (thesis 4.2): densities, bounds, the critic target, the options."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import ctco
from ctco.agents import CTCO
from ctco.agents.ctco import squash_option
from ctco.agents.soft_actor_critic import critic_target
from ctco.core.options import rbf_features
from ctco.core.timing import gamma_step, option_steps
from ctco.envs.executor import execute

SMALL = {"hidden": (32, 32), "batch_size": 16}

LOW, HIGH = jnp.array([-1.0]), jnp.array([1.0])
MEAN = jnp.array([0.4, -0.7])
LOG_STD = jnp.log(jnp.array([0.6, 1.1]))
D_MIN, D_MAX = 0.1, 1.0


def density(omega, d):
    """p(omega, d) in task units (per radian of omega, per second of d) from the inverse
    squashings u = atanh(omega), v = logit((d - d_min)/span): the agent's densities are in the
    normalized box, so the task-unit density divides by the box's size (1 for omega here) and
    by the duration's span."""
    u = jnp.arctanh(omega)
    x = (d - D_MIN) / (D_MAX - D_MIN)
    v = jnp.log(x) - jnp.log1p(-x)
    z = jnp.stack([u, v], axis=-1)
    s = squash_option(z, MEAN, LOG_STD, LOW, HIGH, D_MIN, D_MAX)
    np.testing.assert_allclose(s.omega[..., 0], omega, atol=1e-5)
    np.testing.assert_allclose(s.d, d, atol=1e-5)
    return jnp.exp(s.log_p_omega + s.log_p_d) / (D_MAX - D_MIN)


def test_log_density_of_omega_and_d_integrates_to_one():
    n = 1200
    omega = jnp.linspace(-1, 1, n + 1)[:-1] + 1.0 / n  # midpoints of (-1, 1)
    d = D_MIN + (D_MAX - D_MIN) * (jnp.arange(n) + 0.5) / n  # midpoints of (d_min, d_max)
    grid_o, grid_d = jnp.meshgrid(omega, d, indexing="ij")
    p = density(grid_o, grid_d)
    integral = float(p.sum() * (2.0 / n) * ((D_MAX - D_MIN) / n))
    assert integral == pytest.approx(1.0, abs=2e-3)


def test_density_matches_a_monte_carlo_histogram():
    key = jax.random.PRNGKey(0)
    n = 400_000
    z = MEAN + jnp.exp(LOG_STD) * jax.random.normal(key, (n, 2))
    s = squash_option(z, MEAN, LOG_STD, LOW, HIGH, D_MIN, D_MAX)
    bins_o, bins_d = np.linspace(-1, 1, 11), np.linspace(D_MIN, D_MAX, 11)
    counts, _, _ = np.histogram2d(np.asarray(s.omega[:, 0]), np.asarray(s.d), [bins_o, bins_d])
    empirical = counts / n
    # the exact probability of each bin, from the density on a fine grid inside it
    fine = 40
    exact = np.zeros((10, 10))
    for i in range(10):
        for j in range(10):
            o = np.linspace(bins_o[i], bins_o[i + 1], fine + 1)[:-1] + (bins_o[1] - bins_o[0]) / (
                2 * fine
            )
            dd = np.linspace(bins_d[j], bins_d[j + 1], fine + 1)[:-1] + (bins_d[1] - bins_d[0]) / (
                2 * fine
            )
            go, gd = np.meshgrid(o, dd, indexing="ij")
            cell = (bins_o[1] - bins_o[0]) * (bins_d[1] - bins_d[0]) / fine**2
            exact[i, j] = float(density(jnp.asarray(go), jnp.asarray(gd)).sum()) * cell
    sigma = np.sqrt(exact * (1 - exact) / n)
    assert np.all(np.abs(empirical - exact) < 5 * sigma + 2e-4)
    # and the log-densities the sampler returns are those of the values it returns
    np.testing.assert_allclose(
        np.exp(np.asarray(s.log_p_omega[:1000] + s.log_p_d[:1000])) / (D_MAX - D_MIN),
        np.asarray(density(s.omega[:1000, 0], s.d[:1000])),
        rtol=2e-3,
    )


def test_sigmoid_and_tanh_bounds_hold_far_into_the_tails():
    z = jnp.array([[-60.0, -60.0], [60.0, 60.0], [0.0, 0.0]])
    s = squash_option(z, MEAN, LOG_STD, jnp.array([-0.29]), jnp.array([0.29]), D_MIN, D_MAX)
    assert np.all(np.asarray(s.d) >= D_MIN) and np.all(np.asarray(s.d) <= D_MAX)
    assert np.all(np.abs(np.asarray(s.omega)) <= 0.29)
    assert np.all(np.isfinite(np.asarray(s.log_p_omega))) and np.all(
        np.isfinite(np.asarray(s.log_p_d))
    )
    assert float(s.d[2]) == pytest.approx(D_MIN + 0.5 * (D_MAX - D_MIN))


def test_critic_target_by_hand():
    """eq. 4.11: penalty per decision, discount by executed steps, truncation vs termination."""
    dt, rho, beta_h = 0.02, 0.4, 0.005
    reward = jnp.array([0.30, 0.20, 0.10, 0.05])
    steps = jnp.array([25, 3, 50, 7])  # k_exec: what the options really ran
    terminal = jnp.array([0.0, 0.0, 1.0, 0.0])  # row 2 terminated; row 3 was cut by truncation
    next_value = jnp.array([1.5, 0.8, 2.0, 1.1])
    y = critic_target(reward, steps, terminal, next_value, beta_h, rho, dt)
    expected = []
    for i in range(4):
        bootstrap = (
            0.0 if terminal[i] else gamma_step(dt, rho) ** int(steps[i]) * float(next_value[i])
        )
        expected.append(float(reward[i]) - beta_h + bootstrap)
    np.testing.assert_allclose(np.asarray(y), expected, rtol=1e-6)
    assert float(y[2]) == pytest.approx(0.10 - 0.005)  # no bootstrap after termination


def test_soft_value_is_min_q_minus_both_entropy_terms():
    agent = make_agent(hz=100)
    state = jax.tree.map(lambda x: x[0], agent.state)
    obs = jnp.asarray(np.random.default_rng(0).normal(size=(8, 4)), jnp.float32)
    temps = jnp.array([0.3, 0.07])
    key = jax.random.PRNGKey(1)
    soft = agent.soft_value(state.actor, state.critic, temps, obs, key)
    s = agent.sample_option(state.actor, obs, key)
    q = np.asarray(agent.q_values(state.critic, obs, s.omega, s.d)).min(axis=0)
    expected = q - 0.3 * np.asarray(s.log_p_omega) - 0.07 * np.asarray(s.log_p_d)
    np.testing.assert_allclose(np.asarray(soft.value), expected, rtol=1e-5, atol=1e-6)
    lp_omega, lp_d = agent.log_prob(state.actor, obs, s.omega, s.d)
    np.testing.assert_allclose(
        np.asarray(lp_omega), np.asarray(s.log_p_omega), rtol=1e-3, atol=1e-3
    )
    np.testing.assert_allclose(np.asarray(lp_d), np.asarray(s.log_p_d), rtol=1e-3, atol=1e-3)


def make_agent(hz=50, **settings):
    return CTCO("point_mass", hz=hz, seed=0, **{**SMALL, **settings})


def fill_replay(agent, decisions=40):
    env = agent.envs[0]
    obs = env.reset(seed=0)[0]
    rows = []
    for _ in range(decisions):
        decision = agent.decide(obs[None], np.zeros(1), np.ones(1, bool))[0]
        segment = execute(env, decision, gamma_step(env.dt))
        agent.observe(0, obs, decision, segment)
        rows.append((obs, decision, segment))
        obs = segment.observation if not segment.episode_over else env.reset()[0]
    return rows


def test_critic_loss_uses_the_replay_rows_as_eq_4_11_says():
    agent = make_agent(hz=100, beta_h=0.01)
    fill_replay(agent)
    batch = {k: jnp.asarray(v[0, :16]) for k, v in agent.replay.data.items()}
    batch["terminal"] = batch["terminal"].at[:4].set(1.0)
    state = jax.tree.map(lambda x: x[0], agent.state)
    key = jax.random.PRNGKey(3)
    loss, _ = agent.critic_loss(state.critic, state, batch, key)
    # the same by hand from the agent's parts
    nxt = agent.sample_option(state.actor, batch["next_obs"], key)
    q_next = agent.q_values(state.target, batch["next_obs"], nxt.omega, nxt.d).min(axis=0)
    temps = np.exp(np.asarray(state.log_alpha))
    y = (
        np.asarray(batch["reward"])
        - 0.01
        + (1 - np.asarray(batch["terminal"]))
        * np.exp(-0.4 * 0.01 * np.asarray(batch["steps"]))
        * (
            np.asarray(q_next)
            - temps[0] * np.asarray(nxt.log_p_omega)
            - temps[1] * np.asarray(nxt.log_p_d)
        )
    )
    q = np.asarray(agent.q_values(state.critic, batch["obs"], batch["omega"], batch["d"]))
    assert float(loss) == pytest.approx(0.5 * ((q - y) ** 2).mean(axis=1).sum(), rel=1e-5)


def test_replay_rows_store_the_option_and_the_executed_steps():
    agent = make_agent(hz=50)
    for _obs, decision, segment in fill_replay(agent, 60):
        assert segment.steps <= option_steps(decision.duration, 0.02)
    env = agent.envs[0]
    data = {k: v[0, : agent.replay.size[0]] for k, v in agent.replay.data.items()}
    assert np.all(data["terminal"] == 0.0)  # point_mass only truncates: always bootstrap
    cut = data["steps"] < option_steps(data["d"], env.dt)
    assert cut.sum() >= 1  # the option running into the end of an episode was cut...
    assert np.all(data["d"] > 0) and np.all(data["d"] < 1.0)


@pytest.mark.parametrize("hz", [50, 500])
def test_executed_actions_are_equation_4_5(hz):
    agent = make_agent(hz=hz, n_rbf=3)
    env = agent.envs[0]
    obs = env.reset(seed=0)[0]
    decision = agent.decide(obs[None], np.zeros(1), np.ones(1, bool))[0]
    omega = decision.params[:-1].reshape(2, 3)
    d = decision.duration
    k = int(np.ceil(d / env.dt - 1e-9))
    assert decision.actions.shape == (k, 2)
    for j in (0, k // 2, k - 1):
        phi = rbf_features(j * env.dt / d, 3)
        np.testing.assert_allclose(decision.actions[j], omega @ phi, rtol=1e-12)
    assert np.all(np.abs(omega) <= 1.0)
    applied = []
    for a in decision.actions:
        env.step(a)
        applied.append(env.physics.data.ctrl.copy())
    np.testing.assert_allclose(applied, decision.actions, rtol=1e-12)


def test_predict_option_returns_the_option_and_its_actions():
    agent = make_agent(hz=100)
    obs = agent.envs[0].reset(seed=0)[0]
    option = agent.predict_option(obs)
    assert option.omega.shape == (2, 3)
    assert 0.0 < option.duration < 1.0
    assert option.actions.shape == (option_steps(option.duration, 0.01), 2)
    again = agent.predict_option(obs)
    np.testing.assert_array_equal(option.omega, again.omega)  # deterministic is deterministic
    sampled = [agent.predict_option(obs, deterministic=False).duration for _ in range(3)]
    assert len(set(sampled)) == 3
    # sampling predictions leaves the training stream alone
    untouched = make_agent(hz=100)
    mine = agent.decide(obs[None], np.zeros(1), np.ones(1, bool))[0]
    theirs = untouched.decide(obs[None], np.zeros(1), np.ones(1, bool))[0]
    np.testing.assert_array_equal(mine.params, theirs.params)


@pytest.mark.parametrize(
    ("setting", "message"),
    [
        ({"batch_size": 0}, "batch_size must be an integer >= 1, got 0"),
        ({"n_rbf": 1.5}, "n_rbf must be an integer >= 1, got 1.5"),
        ({"beta_h": -0.1}, "beta_h must be a number >= 0 or 'auto', got -0.1"),
        ({"d_max": 0}, r"d_max must be a number > 0 \(seconds\), got 0"),
        ({"d_min": 1.0, "d_max": 0.5}, "d_min must be < d_max"),
        ({"tau": 1.5}, r"tau must be a number in \(0, 1\], got 1.5"),
        ({"hidden": (64, 0)}, "hidden must be a tuple of integers >= 1"),
        ({"update_rate": float("nan")}, "update_rate must be a number > 0, got nan"),
        ({"learning_rate": 1e-3}, "CTCOConfig has no setting 'learning_rate'"),
    ],
)
def test_every_setting_is_validated_with_a_clear_error(setting, message):
    with pytest.raises(ValueError, match=message):
        CTCO("point_mass", **setting)


def test_a_population_needs_a_task_per_seed():
    with pytest.raises(ValueError, match="needs one env per seed"):
        CTCO(ctco.make("point_mass"), seeds=[0, 1])
    with pytest.raises(ValueError, match=r"seeds must be distinct integers in \[0, 4294967295\]"):
        CTCO("point_mass", seeds=[1, 1])
    with pytest.raises(ValueError, match=r"4294967295\], got \[4294967296\]"):
        CTCO("point_mass", seeds=[2**32])  # PRNGKey would give it seed 0's stream


def test_step_wise_predict_replays_the_deterministic_options_step_by_step():
    """SB3's ``predict(obs, state, episode_start) -> (action, state)`` at the base rate gives
    the actions the loop's executor would run: each option's actions, then a new decision."""
    from ctco.training.evaluate import run_episode

    agent = make_agent(hz=100)
    env = ctco.make("point_mass", hz=100, seed=0)
    reference = []

    class Recording:
        def reset(self):
            pass

        def decide(self, observation):
            decision = agent.deterministic_policy(0).decide(observation)
            reference.extend(decision.actions)
            return decision

    run_episode(env, Recording(), seed=5)
    obs, _ = env.reset(seed=5)
    state, actions, start = None, [], True
    while True:
        action, state = agent.predict(obs, state, episode_start=start, deterministic=True)
        actions.append(action)
        obs, _, terminated, truncated, _ = env.step(action)
        start = False
        if terminated or truncated:
            break
    assert len(actions) == 2000  # 20 s at 100 Hz; the last option was cut by the time limit
    np.testing.assert_array_equal(np.array(actions), np.array(reference[:2000]))
    # a batch of observations (a vectorized env): one running option per row
    rows = np.stack([env.reset(seed=1)[0], env.reset(seed=2)[0]])
    batch, states = agent.predict(rows, deterministic=True)
    assert batch.shape == (2, 2) and len(states) == 2
    for i in range(2):
        np.testing.assert_array_equal(batch[i], agent.predict_option(rows[i]).actions[0])
    with pytest.raises(ValueError, match=r"observation must have 4 entries \(shape \(4,\)\)"):
        agent.predict(np.zeros(5))
