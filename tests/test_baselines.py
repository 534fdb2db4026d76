"""SAC, FiGAR-SAC and DAC-PPO: their losses by hand, FiGAR's repetitions, the shared loop."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from ctco.agents import CTCO, DAC, SAC, FiGAR
from ctco.agents.dac import gae, pi_hat, ppo_policy_loss
from ctco.agents.figar import figar_soft_value
from ctco.core.timing import gamma_step
from ctco.envs.executor import execute

SMALL = {"hidden": (32, 32), "batch_size": 16}


def fill(agent, decisions=60):
    env = agent.envs[0]
    obs = env.reset(seed=0)[0]
    for _ in range(decisions):
        decision = agent.decide(obs[None], np.zeros(1), np.ones(1, bool))[0]
        segment = execute(env, decision, gamma_step(env.dt))
        agent.observe(0, obs, decision, segment)
        obs = segment.observation if not segment.episode_over else env.reset()[0]


def first_seed(tree):
    return jax.tree.map(lambda x: x[0], tree)


@pytest.mark.parametrize("cls", [CTCO, SAC, FiGAR])
def test_critic_loss_is_eq_4_11_with_each_agents_soft_value(cls):
    """One shared critic loss: y = R - penalty + (1 - term) gamma^k_exec V_target(s')."""
    agent = cls("point_mass", hz=100, seed=0, **SMALL)
    fill(agent)
    batch = {k: jnp.asarray(v[0, :16]) for k, v in agent.replay.data.items()}
    batch["terminal"] = batch["terminal"].at[:3].set(1.0)
    state = first_seed(agent.state)
    key = jax.random.PRNGKey(5)
    loss, _ = agent.critic_loss(state.critic, state, batch, key)
    temps = agent.temperatures(state.log_alpha)
    following = agent.soft_value(state.actor, state.target, temps, batch["next_obs"], key)
    discount = gamma_step(0.01) ** np.asarray(batch["steps"])
    y = (
        np.asarray(batch["reward"])
        - agent.penalty
        + (1 - np.asarray(batch["terminal"])) * discount * np.asarray(following.value)
    )
    q = np.asarray(agent.q_stored(state.critic, batch))
    assert q.shape == (2, 16)
    assert float(loss) == pytest.approx(0.5 * ((q - y) ** 2).mean(axis=1).sum(), rel=1e-5)


def test_sac_soft_value_by_hand():
    agent = SAC("point_mass", hz=50, seed=0, **SMALL)
    state = first_seed(agent.state)
    obs = jnp.asarray(np.random.default_rng(1).normal(size=(6, 4)), jnp.float32)
    key = jax.random.PRNGKey(2)
    soft = agent.soft_value(state.actor, state.critic, jnp.array([0.2]), obs, key)
    mean, log_std = (np.asarray(x) for x in agent.heads(state.actor, obs))
    u = mean + np.exp(log_std) * np.asarray(jax.random.normal(key, mean.shape))
    action = np.tanh(u)  # the box is [-1, 1]
    log_p = (
        -0.5 * ((u - mean) / np.exp(log_std)) ** 2 - log_std - 0.5 * math.log(2 * math.pi)
    ).sum(1)
    log_p -= np.log(1 - np.tanh(u) ** 2).sum(1)
    q = np.asarray(agent.q_values(state.critic, obs, jnp.asarray(action, jnp.float32))).min(0)
    np.testing.assert_allclose(np.asarray(soft.value), q - 0.2 * log_p, rtol=1e-4, atol=1e-4)
    assert agent.target_entropies().tolist() == [-2.0]


def test_figar_soft_value_is_the_exact_expectation_over_repetitions():
    rng = np.random.default_rng(0)
    q = rng.normal(size=(5, 10))
    logits = rng.normal(size=(5, 10))
    log_p_action = rng.normal(size=5)
    temps = np.array([0.3, 0.05])
    value, neg_entropy = figar_soft_value(
        jnp.asarray(q), jnp.asarray(logits), jnp.asarray(log_p_action), jnp.asarray(temps)
    )
    pi = np.exp(logits) / np.exp(logits).sum(1, keepdims=True)
    expected = (pi * (q - 0.05 * np.log(pi))).sum(1) - 0.3 * log_p_action
    np.testing.assert_allclose(np.asarray(value), expected, rtol=1e-5)
    np.testing.assert_allclose(np.asarray(neg_entropy), (pi * np.log(pi)).sum(1), rtol=1e-5)


def test_figar_repetition_gradient_reaches_every_row_of_the_batch():
    """The published code's categorical gradient reached only row 0 of a batch."""
    rng = np.random.default_rng(1)
    q, logits = jnp.asarray(rng.normal(size=(8, 10))), jnp.asarray(rng.normal(size=(8, 10)))

    def objective(lg):
        return figar_soft_value(q, lg, jnp.zeros(8), jnp.array([0.1, 0.1]))[0].mean()

    grads = np.asarray(jax.grad(objective)(logits))
    assert np.all(np.abs(grads).sum(axis=1) > 1e-4)


def test_figar_critic_reads_the_stored_repetition():
    agent = FiGAR("point_mass", hz=50, seed=0, **SMALL)
    fill(agent)
    batch = {k: jnp.asarray(v[0, :16]) for k, v in agent.replay.data.items()}
    state = first_seed(agent.state)
    every = np.asarray(agent.q_values(state.critic, batch["obs"], batch["action"]))
    stored = np.asarray(agent.q_stored(state.critic, batch))
    k = np.asarray(batch["repeats"]) - 1
    np.testing.assert_allclose(stored, every[:, np.arange(16), k], rtol=1e-6)
    assert set(np.unique(np.asarray(batch["repeats"]))) <= set(range(1, 11))
    assert agent.target_entropies().tolist() == pytest.approx([-2.0, 0.5 * math.log(10)])


@pytest.mark.parametrize("hz", [50, 100, 250, 500])
def test_figar_executes_exactly_k_base_steps_for_every_k(hz):
    agent = FiGAR("point_mass", hz=hz, seed=0, **SMALL)
    env = agent.envs[0]
    env.reset(seed=0)
    for k in range(1, 11):
        before = env.task_time
        decision = agent.to_decision(np.array([0.3, -0.2, float(k)]))
        segment = execute(env, decision, gamma_step(env.dt))
        assert decision.steps == segment.steps == k
        assert decision.duration == pytest.approx(k / hz, rel=1e-12)
        assert round((env.task_time - before) * hz) == k
        np.testing.assert_array_equal(decision.actions, np.tile([0.3, -0.2], (k, 1)))
    with pytest.raises(ValueError, match=r"repetitions must be in 1\.\.10, got 11"):
        agent.to_decision(np.array([0.0, 0.0, 11.0]))


# ------------------------------------------------------------------------------------ DAC
def test_pi_hat_keeps_the_option_unless_it_terminates():
    out = {
        "logits": jnp.log(jnp.array([[0.1, 0.2, 0.3, 0.4], [0.25, 0.25, 0.25, 0.25]])),
        "beta": jnp.array([[0.5, 0.2, 0.9, 0.1], [0.3, 0.3, 0.3, 0.3]]),
    }
    high = np.asarray(pi_hat(out, jnp.array([1, 3]), jnp.array([False, True])))
    # row 0: option 1 continues with 1 - 0.2, else 0.2 * pi
    np.testing.assert_allclose(high[0], [0.02, 0.8 + 0.04, 0.06, 0.08], rtol=1e-6)
    # row 1: the first step of an episode uses the master policy alone
    np.testing.assert_allclose(high[1], [0.25] * 4, rtol=1e-6)


def test_gae_by_hand_with_truncation_and_termination():
    gamma, lam = 0.9, 0.8
    rewards = np.array([1.0, 0.0, 2.0, 1.0])
    values = np.array([0.5, 0.4, 0.3, 0.2])
    next_values = np.array([0.4, 7.0, 0.2, 0.6])  # step 1 truncated: 7.0 is V(final obs)
    terminal = np.array([0.0, 0.0, 0.0, 1.0])  # step 3 terminated: no bootstrap
    episode_end = np.array([0.0, 1.0, 0.0, 1.0])
    adv, ret = gae(rewards, values, next_values, terminal, episode_end, gamma, lam)
    d3 = 1.0 - 0.2
    d2 = 2.0 + 0.9 * 0.2 - 0.3
    a2 = d2 + gamma * lam * d3
    d1 = 0.0 + 0.9 * 7.0 - 0.4
    d0 = 1.0 + 0.9 * 0.4 - 0.5
    a0 = d0 + gamma * lam * d1
    np.testing.assert_allclose(adv, [a0, d1, a2, d3])
    np.testing.assert_allclose(ret, adv + values)


def test_ppo_clipping_by_hand():
    log_p_old = jnp.zeros(4)
    log_p = jnp.log(jnp.array([1.5, 0.5, 1.1, 0.7]))
    adv = jnp.array([1.0, 1.0, -1.0, -1.0])
    loss = float(ppo_policy_loss(log_p, log_p_old, adv, 0.2))
    # min(r A, clip(r) A): 1.2 (clipped), 0.5, -1.1, -0.8 (clipped)
    assert loss == pytest.approx(-np.mean([1.2, 0.5, -1.1, -0.8]))


def test_dac_regresses_each_mdp_on_its_own_value():
    """The published code swapped them (ShangtongZhang/DeepRL issue 69)."""
    agent = DAC("point_mass", hz=50, seed=0, rollout_seconds=2.0)
    env = agent.envs[0]
    obs = env.reset(seed=0)[0]
    for _ in range(agent.rollout_steps):
        decision = agent.decide(obs[None], np.zeros(1), np.ones(1, bool))[0]
        segment = execute(env, decision, gamma_step(env.dt))
        agent.observe(0, obs, decision, segment)
        obs = segment.observation
    batch = {k: jnp.asarray(v[0]) for k, v in agent.rollout_batch().items() if k != "index"}
    params = first_seed(agent.state.params)
    out = agent._forward(
        params, agent._normalize(batch["obs"], batch["norm_mean"], batch["norm_var"])
    )
    option = np.asarray(batch["option"]).astype(int)
    high = np.asarray(pi_hat(out, batch["prev_option"].astype(jnp.int32), batch["initial"] > 0.5))
    q = np.asarray(out["q"])
    _, info_hat = agent.loss(params, batch, "hat")
    _, info_bar = agent.loss(params, batch, "bar")
    v_hat = (high * q).sum(1)
    v_bar = q[np.arange(len(option)), option]
    assert float(info_hat["value_loss_hat"]) == pytest.approx(
        0.5 * np.mean((np.asarray(batch["ret_hat"]) - v_hat) ** 2), rel=1e-4
    )
    assert float(info_bar["value_loss_bar"]) == pytest.approx(
        0.5 * np.mean((np.asarray(batch["ret_bar"]) - v_bar) ** 2), rel=1e-4
    )
    # at acting time the stored values were computed the same way
    np.testing.assert_allclose(np.asarray(agent.buffer["v_hat"][0]), v_hat, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(np.asarray(agent.buffer["v_bar"][0]), v_bar, rtol=1e-4, atol=1e-5)


def test_dac_work_per_rollout_does_not_grow_with_the_frequency():
    slow = DAC("point_mass", hz=50, seed=0)
    fast = DAC("point_mass", hz=500, seed=0)
    assert slow.rollout_steps == 2048 and fast.rollout_steps == 20480
    assert slow._minibatch_index(0).shape == fast._minibatch_index(0).shape == (5, 32, 64)
    assert slow.lam == pytest.approx(0.95, abs=1e-3)
    assert fast.lam == pytest.approx(slow.lam**0.1, rel=1e-9)  # the same decay per second
    assert len(np.unique(slow._minibatch_index(0)[0])) == 2048  # each step once per epoch


def test_dac_deterministic_policy_keeps_its_option_within_an_episode():
    agent = DAC("point_mass", hz=50, seed=0)
    policy = agent.deterministic_policy(0)
    env = agent.envs[0]
    obs = env.reset(seed=0)[0]
    decisions = [policy.decide(obs) for _ in range(3)]
    assert all(d.steps == 1 for d in decisions)
    assert not policy.initial[0]
    policy.reset()
    assert policy.initial[0]


# ------------------------------------------------------------------------- on the one loop
@pytest.mark.parametrize("cls", [SAC, FiGAR, DAC])
def test_every_agent_trains_on_the_loop_and_logs_its_decisions(cls, tmp_path):
    settings = {"rollout_seconds": 5.0} if cls is DAC else SMALL
    agent = cls("point_mass_dense", hz=50, seed=0, **settings)  # populations: test_loop.py
    result = agent.learn(20.0, run_dir=tmp_path / cls.name, eval_every=None, progress=False)
    rate = result.episodes["decisions_per_second"]
    if cls is FiGAR:
        assert np.all((rate >= 5.0) & (rate <= 50.0))  # repetitions of 1..10 base steps
    else:
        np.testing.assert_allclose(rate, 50.0)  # one decision per base step: 1 / dt
        np.testing.assert_allclose(result.episodes["duration_p50"], 0.02)
    assert result.summary["completed"] and min(result.summary["updates"]) > 0
    loaded = type(agent).load(tmp_path / cls.name / "model.npz", hz=250)
    assert loaded.envs[0].dt == 0.004
    obs = loaded.envs[0].reset(seed=0)[0]
    assert loaded.deterministic_policy(0).decide(obs).steps >= 1
