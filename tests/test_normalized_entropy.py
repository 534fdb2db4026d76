"""The temperatures' target entropies are measured in the normalized action box.

SAC's convention (Stable-Baselines3 and SBX rescale actions to [-1, 1] first): a policy's
entropy is that of its normalized action, so a target of ``-dim`` means the same spread on
point_mass_obstacle's +-0.29 m box as on point_mass's +-1. The task-unit entropy is the
normalized one plus ``sum log(scale)``; these tests compute the task-unit entropy numerically,
from the density of ``x = scale * tanh(u) + centre`` written independently of ctco, and check
the agents' own log-probabilities against it.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import integrate, optimize

from ctco.agents import CTCO, DAC, SAC, FiGAR
from ctco.envs.point_mass_obstacle import MAX_LEAD, point_mass_obstacle

SMALL = {"hidden": (16, 16), "batch_size": 8}
SAMPLES = 200_000


def task_unit_entropy(mean: float, std: float, low: float, high: float) -> float:
    """``-int p(x) log p(x) dx`` of ``x = scale * tanh(u) + centre``, ``u ~ N(mean, std)``."""
    scale, centre = 0.5 * (high - low), 0.5 * (high + low)

    def density(x: float) -> float:
        y = (x - centre) / scale
        u = math.atanh(y)
        gauss = math.exp(-0.5 * ((u - mean) / std) ** 2) / (std * math.sqrt(2 * math.pi))
        return gauss / (scale * (1.0 - y * y))

    def integrand(x: float) -> float:
        p = density(x)
        return -p * math.log(p) if p > 0 else 0.0

    eps = 1e-12 * scale
    value, _ = integrate.quad(integrand, low + eps, high - eps, limit=400, points=[centre])
    return value


def first_seed(tree):
    return jax.tree.map(lambda x: x[0], tree)


def with_fixed_heads(agent, mean: np.ndarray, log_std: np.ndarray):
    """Makes the agent's actor output ``mean`` and ``log_std`` for every observation (FiGAR's
    repetition logits are zeros)."""
    m, s = jnp.asarray(mean, jnp.float32), jnp.asarray(log_std, jnp.float32)

    def heads(actor, obs):
        shape = (*obs.shape[:-1], m.size)
        out = (jnp.broadcast_to(m, shape), jnp.broadcast_to(s, shape))
        if isinstance(agent, FiGAR):
            out = (*out, jnp.zeros((*obs.shape[:-1], agent.config.max_repeats)))
        return out

    agent.heads = heads
    return agent


def reported_entropy(agent, samples: int = SAMPLES, seed: int = 0) -> float:
    """``-mean log p`` of the agent's own action part (omega for CTCO) over its own samples."""
    state = first_seed(agent.state)
    obs = jnp.zeros((samples, agent.obs_dim), jnp.float32)
    temps = jnp.zeros(len(agent.temperature_names), jnp.float32)
    soft = agent.soft_value(state.actor, state.critic, temps, obs, jax.random.PRNGKey(seed))
    return float(-soft.log_probs[0].mean())


@pytest.mark.parametrize("cls", [SAC, FiGAR, CTCO])
def test_reported_entropy_is_the_task_unit_entropy_less_the_log_box_size(cls):
    """On point_mass_obstacle's +-0.29 m box: H_reported = H_task - sum log(0.29), numerically."""
    settings = {"n_rbf": 1} if cls is CTCO else {}
    agent = cls("point_mass_obstacle", hz=50, seed=0, **SMALL, **settings)
    low, high = agent.action_low, agent.action_high
    assert np.allclose(high, 0.29) and np.allclose(low, -0.29)
    mean = np.array([0.4, -0.9])
    log_std = np.log(np.array([0.3, 0.8]))
    if cls is CTCO:  # the duration's head comes last
        mean, log_std = np.append(mean, 0.0), np.append(log_std, 0.0)
    with_fixed_heads(agent, mean, log_std)
    task = sum(
        task_unit_entropy(float(mean[j]), float(np.exp(log_std[j])), low[j], high[j])
        for j in range(2)
    )
    normalized = task - 2 * math.log(0.29)
    reported = reported_entropy(agent)
    assert reported == pytest.approx(normalized, abs=0.02)
    # the task-unit value is 2.5 nats lower: the old convention's entropy, now not the target's
    assert task - reported == pytest.approx(2 * math.log(0.29), abs=0.02)


def test_on_the_unit_box_the_normalized_entropy_is_the_task_units_one():
    """point_mass, cheetah and ball_in_cup act in [-1, 1]: nothing changes for them."""
    agent = with_fixed_heads(
        SAC("point_mass", hz=50, seed=0, **SMALL), np.array([0.4, -0.9]), np.log([0.3, 0.8])
    )
    task = task_unit_entropy(0.4, 0.3, -1.0, 1.0) + task_unit_entropy(-0.9, 0.8, -1.0, 1.0)
    assert reported_entropy(agent) == pytest.approx(task, abs=0.02)


def test_the_duration_entropy_is_that_of_d_scaled_to_the_unit_interval():
    """With d in (0.2, 0.7) s: H_reported(d) = H_seconds(d) - log(0.5)."""
    agent = CTCO("point_mass", hz=50, seed=0, d_min=0.2, d_max=0.7, n_rbf=1, **SMALL)
    with_fixed_heads(agent, np.array([0.0, 0.0, 0.3]), np.log([0.5, 0.5, 0.7]))
    state = first_seed(agent.state)
    obs = jnp.zeros((SAMPLES, agent.obs_dim), jnp.float32)
    s = agent.sample_option(state.actor, obs, jax.random.PRNGKey(3))
    reported = float(-s.log_p_d.mean())

    def logistic_entropy_seconds() -> float:
        def integrand(d: float) -> float:
            y = (d - 0.2) / 0.5
            v = math.log(y) - math.log1p(-y)
            gauss = math.exp(-0.5 * ((v - 0.3) / 0.7) ** 2) / (0.7 * math.sqrt(2 * math.pi))
            p = gauss / (0.5 * y * (1.0 - y))
            return -p * math.log(p) if p > 0 else 0.0

        return integrate.quad(integrand, 0.2 + 1e-12, 0.7 - 1e-12, limit=400)[0]

    assert reported == pytest.approx(logistic_entropy_seconds() - math.log(0.5), abs=0.02)


def accepted_share(log_std: float, samples: int = 20_000) -> tuple[float, float]:
    """SAC on point_mass_obstacle, its mean command at the mass's start position and both
    log-stds ``log_std``: (the share of sampled commands the task accepts, the entropy the
    agent reports)."""
    agent = SAC("point_mass_obstacle", hz=50, seed=0, **SMALL)
    physics, task = point_mass_obstacle(np.random.RandomState(0))
    with physics.reset_context():
        task.initialize_episode(physics)
    position = physics.data.qpos[:2].copy()
    mean = np.arctanh(position / agent.action_high)  # tanh(mean) * 0.29 = the mass's position
    with_fixed_heads(agent, mean, np.full(2, log_std))
    state = first_seed(agent.state)
    keys = jax.random.split(jax.random.PRNGKey(7), samples)
    obs = jnp.zeros(agent.obs_dim, jnp.float32)
    commands = np.asarray(jax.vmap(lambda k: agent.act(state.actor, obs, k, False))(keys))
    accepted = 0
    for command in commands:
        task.before_step(command, physics)  # the task's own 4 cm rule
        accepted += not task.rejected
    return accepted / samples, reported_entropy(agent, samples=50_000)


def test_at_the_target_entropy_most_sampled_commands_are_accepted():
    """At SAC's target entropy -2, measured in the normalized box, about 70% of the commands
    fall within 4 cm of the mass; had the target been in metres (the old convention: the
    entropy 2 log(0.29) lower), only about 7% would."""
    target = -2.0

    def gap(log_std: float, in_metres: bool) -> float:
        entropy = accepted_share(log_std, samples=200)[1]
        return entropy + (2 * math.log(0.29) if in_metres else 0.0) - target

    now = optimize.brentq(lambda x: gap(x, False), -5.0, 0.0, xtol=1e-3)
    before = optimize.brentq(lambda x: gap(x, True), -5.0, 0.0, xtol=1e-3)
    share_now, entropy_now = accepted_share(now)
    share_before, _ = accepted_share(before)
    assert entropy_now == pytest.approx(target, abs=0.05)
    # a 2-D Gaussian of sigma 2.6 cm (entropy -1 per normalized axis: 0.089 x 0.29 m) puts
    # 1 - exp(-(4 / 2.6)^2 / 2) = 69% within 4 cm; one of sigma 8.9 cm puts 10% there (7% of
    # these: at the start position, near the box's edge, more of the spread lies outside)
    sigma_now = 0.29 * math.exp(-1.0) / math.sqrt(2 * math.pi * math.e)
    expected_now = 1 - math.exp(-0.5 * (MAX_LEAD / sigma_now) ** 2)
    assert share_now == pytest.approx(expected_now, abs=0.05)
    assert 0.03 < share_before < 0.12


def test_dac_draws_in_the_normalized_box_and_maps_onto_the_tasks():
    agent = DAC("point_mass_obstacle", hz=50, seed=0, hidden=(8, 8))
    params = np.array([0.5, -3.0, 0.0, 0.0, 0.0, 0.0, 0.0])[: agent.action_dim + 5]
    actions = agent.to_decision(params).actions[0]
    np.testing.assert_allclose(actions, [0.145, -0.29])
    unit = DAC("point_mass", hz=50, seed=0, hidden=(8, 8))
    np.testing.assert_array_equal(unit.to_decision(params).actions[0], [0.5, -1.0])
