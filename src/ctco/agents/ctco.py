"""CTCO: Continuous-Time Continuous-Option actor-critic (thesis chapter 4, Algorithm 3).

The policy maps a state to an option: RBF parameters ``omega`` (|A| x N_RBF numbers) and a
duration ``d`` in seconds, conditionally independent given the state (4.2):

    omega = scale * tanh(u) + centre,  u ~ N(mu_u(s), sigma_u(s))   (4.7, squashed into the box)
    d = d_min + (d_max - d_min) * sigmoid(v),  v ~ N(mu_v(s), sigma_v(s))  (4.8)

The option runs ``k = max(1, ceil(d / dt))`` base steps with actions ``phi(j dt / d) @ omega``
(4.5) and earns ``R = sum_{j < k_exec} gamma_step^j r_j`` (4.3). One replay row per decision.
Twin critics ``Q_i(s, omega, d)`` (omega scaled to [-1, 1], d to [0, 1] by d_max) learn towards
the target of eq. 4.11,

    y = R - beta_h + (1 - terminal) * gamma_step^k_exec
                    * (min_i Qtarget_i(s', omega', d')
                       - a_omega log p(omega'|s') - a_d log p(d'|s')),

with ``(omega', d')`` drawn from the current policy and the discount of the steps the option
really ran; a truncated episode bootstraps, a terminated one does not. The actor follows the
reparameterized gradient of eq. 4.18; the two temperatures are learned towards entropies
``-dim(omega)`` and ``-1`` (or one fixed temperature, the thesis' beta_E, weights both).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple, cast

import jax
import jax.numpy as jnp
import numpy as np
import optax

from ctco.agents.base import OffPolicyAgent
from ctco.agents.networks import (
    GaussianHeads,
    TwinQ,
    normal_log_prob,
    polyak,
    sigmoid_interval,
    tanh_box,
)
from ctco.config import (
    field,
    fraction,
    layer_sizes,
    non_negative,
    positive,
    positive_int,
    validate,
)
from ctco.decision import Decision
from ctco.executor import Segment
from ctco.options import option_actions
from ctco.replay import Fields


@dataclass(frozen=True)
class CTCOConfig:
    """CTCO hyperparameters. Defaults, next to the thesis (which does not publish most of them):

    n_rbf 3 and beta_h 0.005 are the thesis' middle setting (Tables 5.1-5.3, Fig. 5.3);
    d_max 1 s and rho 0.4 /s are the thesis' and the authors' code's values. Network sizes,
    learning rates, batch, tau and the replay size are the usual SAC ones (Haarnoja et al.;
    SB3, CleanRL), which the thesis builds on. update_rate: see docs/results.md.
    """

    n_rbf: int = field(3, positive_int, "an integer >= 1", "RBFs per action dimension (N_RBF)")
    beta_h: float = field(0.005, non_negative, "a number >= 0", "penalty per decision (eq. 4.9)")
    d_min: float = field(0.0, non_negative, "a number >= 0 (seconds)", "shortest duration")
    d_max: float = field(1.0, positive, "a number > 0 (seconds)", "longest duration")
    rho: float = field(0.4, non_negative, "a number >= 0 (per second)", "discount rate")
    hidden: tuple[int, ...] = field((256, 256), layer_sizes, "a tuple of integers >= 1", "layers")
    actor_lr: float = field(3e-4, positive, "a number > 0", "actor Adam learning rate")
    critic_lr: float = field(3e-4, positive, "a number > 0", "critic Adam learning rate")
    temperature_lr: float = field(3e-4, positive, "a number > 0", "temperature learning rate")
    init_temperature: float = field(0.1, positive, "a number > 0", "initial temperatures")
    fixed_temperature: float | None = field(
        None, lambda x: x is None or non_negative(x), "None or a number >= 0", "one fixed beta_E"
    )
    batch_size: int = field(256, positive_int, "an integer >= 1", "rows per gradient update")
    replay_size: int = field(1_000_000, positive_int, "an integer >= 1", "decisions kept")
    tau: float = field(0.005, fraction, "a number in (0, 1]", "Polyak rate of the targets")
    update_rate: float = field(50.0, positive, "a number > 0", "updates per task second")
    warmup_seconds: float = field(0.0, non_negative, "a number >= 0", "random options first")

    def __post_init__(self) -> None:
        validate(self)
        if self.d_min >= self.d_max:
            raise ValueError(f"d_min must be < d_max, got d_min={self.d_min}, d_max={self.d_max}")


class Option(NamedTuple):
    """What `CTCO.predict` returns: the option and the base-step actions it implies."""

    omega: np.ndarray
    """(action_dim, n_rbf) RBF parameters, inside the action bounds."""
    duration: float
    """Seconds."""
    actions: np.ndarray
    """(k, action_dim) actions at the task's dt."""


class OptionSample(NamedTuple):
    omega: jax.Array
    d: jax.Array
    log_p_omega: jax.Array
    log_p_d: jax.Array


def squash_option(
    z: jax.Array,
    mean: jax.Array,
    log_std: jax.Array,
    low: jax.Array,
    high: jax.Array,
    d_min: float,
    d_max: float,
) -> OptionSample:
    """Maps a Gaussian draw ``z = (u, v)`` to ``(omega, d)`` with exact log-densities.

    ``omega = scale * tanh(u) + centre`` inside ``[low, high]`` and
    ``d = d_min + (d_max - d_min) * sigmoid(v)`` (eq. 4.8); each log-density is the Gaussian's
    minus the log-Jacobian of its squashing. ``low``/``high`` have omega's length.
    """
    m = low.shape[-1]
    omega, log_det_omega = tanh_box(z[..., :m], low, high)
    d, log_det_d = sigmoid_interval(z[..., m], d_min, d_max)
    log_n = normal_log_prob(z, mean, log_std)
    return OptionSample(omega, d, log_n[..., :m].sum(-1) - log_det_omega, log_n[..., m] - log_det_d)


def critic_target(
    reward: jax.Array,
    steps: jax.Array,
    terminal: jax.Array,
    next_q: jax.Array,
    next_log_p_omega: jax.Array,
    next_log_p_d: jax.Array,
    temperatures: jax.Array,
    beta_h: float,
    rho: float,
    dt: float,
) -> jax.Array:
    """The soft target of eq. 4.11 with twin critics (``next_q`` is already the minimum).

    ``gamma_step ** steps = exp(-rho * dt * steps)``, the discount of the executed base steps.
    """
    soft_next = next_q - temperatures[0] * next_log_p_omega - temperatures[1] * next_log_p_d
    return reward - beta_h + (1.0 - terminal) * jnp.exp(-rho * dt * steps) * soft_next


class CTCO(OffPolicyAgent):
    """The CTCO agent. ``CTCO("point_mass", hz=100, seeds=range(5), beta_h=0.005)``.

    ``predict(obs)`` returns an `Option` (omega, duration, actions); ``learn(task_seconds=...)``
    trains; ``save``/``load`` as in Stable-Baselines3. See `CTCOConfig` for the settings.
    """

    name = "ctco"
    config_class = CTCOConfig
    config: CTCOConfig

    def build_networks(self) -> None:
        self.actor_net = GaussianHeads(self.config.hidden, self.omega_dim + 1)
        self.critic_net = TwinQ(self.config.hidden)

    # --------------------------------------------------------------------------- the policy
    @property
    def action_dim(self) -> int:
        return int(self.action_low.size)

    @property
    def omega_dim(self) -> int:
        return self.action_dim * self.config.n_rbf

    def _omega_bounds(self) -> tuple[jax.Array, jax.Array]:
        n = self.config.n_rbf
        return (
            jnp.asarray(np.repeat(self.action_low, n), jnp.float32),
            jnp.asarray(np.repeat(self.action_high, n), jnp.float32),
        )

    def heads(self, actor: Any, obs: jax.Array) -> tuple[jax.Array, jax.Array]:
        """Means and log standard deviations of (u, v) for the observation."""
        return cast(tuple[jax.Array, jax.Array], self.actor_net.apply(actor, obs))

    def sample_option(self, actor: Any, obs: jax.Array, key: jax.Array) -> OptionSample:
        """A reparameterized sample (eq. 4.13, 4.14) with the exact log-densities."""
        mean, log_std = self.heads(actor, obs)
        z = mean + jnp.exp(log_std) * jax.random.normal(key, mean.shape)
        return self._squash(z, mean, log_std)

    def _squash(self, z: jax.Array, mean: jax.Array, log_std: jax.Array) -> OptionSample:
        low, high = self._omega_bounds()
        return squash_option(z, mean, log_std, low, high, self.config.d_min, self.config.d_max)

    def log_prob(
        self, actor: Any, obs: jax.Array, omega: jax.Array, d: jax.Array
    ) -> tuple[jax.Array, jax.Array]:
        """``log p(omega | s)`` and ``log p(d | s)`` of given values (inverting the squashings)."""
        low, high = self._omega_bounds()
        u = jnp.arctanh((omega - 0.5 * (high + low)) / (0.5 * (high - low)))
        cfg = self.config
        x = (d - cfg.d_min) / (cfg.d_max - cfg.d_min)
        v = jnp.log(x) - jnp.log1p(-x)
        mean, log_std = self.heads(actor, obs)
        z = jnp.concatenate([u, v[..., None]], axis=-1)
        s = self._squash(z, mean, log_std)
        return s.log_p_omega, s.log_p_d

    def q_values(self, critic: Any, obs: jax.Array, omega: jax.Array, d: jax.Array) -> jax.Array:
        """Both critics at (s, omega, d), with omega scaled to [-1, 1] and d to [0, 1]."""
        low, high = self._omega_bounds()
        omega01 = (omega - 0.5 * (high + low)) / (0.5 * (high - low))
        x = jnp.concatenate([omega01, (d / self.config.d_max)[..., None]], axis=-1)
        return cast(jax.Array, self.critic_net.apply(critic, obs, x))

    def temperatures(self, log_alpha: jax.Array) -> jax.Array:
        if self.config.fixed_temperature is not None:
            return jnp.full(2, self.config.fixed_temperature, jnp.float32)
        return jnp.exp(log_alpha)

    # --------------------------------------------------------------------------- the learner
    def fields(self) -> Fields:
        return {
            "obs": ((self.obs_dim,), np.float32),
            "omega": ((self.omega_dim,), np.float32),
            "d": ((), np.float32),
            "reward": ((), np.float32),
            "steps": ((), np.int32),
            "terminal": ((), np.float32),
            "next_obs": ((self.obs_dim,), np.float32),
        }

    def init_state(self, key: jax.Array) -> dict[str, Any]:
        cfg = self.config
        k_actor, k_critic, k_run = jax.random.split(key, 3)
        obs = jnp.zeros((1, self.obs_dim))
        actor = self.actor_net.init(k_actor, obs)
        critic = self.critic_net.init(k_critic, obs, jnp.zeros((1, self.omega_dim + 1)))
        log_alpha = jnp.full(2, jnp.log(cfg.init_temperature), jnp.float32)
        return {
            "actor": actor,
            "critic": critic,
            "target": jax.tree.map(jnp.copy, critic),
            "log_alpha": log_alpha,
            "actor_opt": self._actor_opt().init(actor),
            "critic_opt": self._critic_opt().init(critic),
            "alpha_opt": self._alpha_opt().init(log_alpha),
            "key": k_run,
            "updates": jnp.zeros((), jnp.int32),
        }

    def _actor_opt(self) -> optax.GradientTransformation:
        return optax.adam(self.config.actor_lr)

    def _critic_opt(self) -> optax.GradientTransformation:
        return optax.adam(self.config.critic_lr)

    def _alpha_opt(self) -> optax.GradientTransformation:
        return optax.adam(self.config.temperature_lr)

    def critic_loss(
        self, critic: Any, state: dict[str, Any], batch: dict[str, jax.Array], key: jax.Array
    ) -> tuple[jax.Array, dict[str, jax.Array]]:
        """``0.5 * sum_i mean (Q_i(s, omega, d) - y)^2`` with the target of eq. 4.11."""
        cfg = self.config
        nxt = self.sample_option(state["actor"], batch["next_obs"], key)
        next_q = self.q_values(state["target"], batch["next_obs"], nxt.omega, nxt.d).min(axis=0)
        y = critic_target(
            batch["reward"],
            batch["steps"],
            batch["terminal"],
            next_q,
            nxt.log_p_omega,
            nxt.log_p_d,
            self.temperatures(state["log_alpha"]),
            cfg.beta_h,
            cfg.rho,
            self.dt,
        )
        q = self.q_values(critic, batch["obs"], batch["omega"], batch["d"])
        loss = 0.5 * jnp.sum(jnp.mean((q - jax.lax.stop_gradient(y)) ** 2, axis=-1))
        return loss, {"critic_loss": loss, "q": q.mean(), "target": y.mean()}

    def actor_loss(
        self, actor: Any, state: dict[str, Any], obs: jax.Array, key: jax.Array
    ) -> tuple[jax.Array, tuple[OptionSample, dict[str, jax.Array]]]:
        """``mean(a_omega log p(omega) + a_d log p(d) - min_i Q_i(s, omega, d))`` (eq. 4.18)."""
        sample = self.sample_option(actor, obs, key)
        q = self.q_values(state["critic"], obs, sample.omega, sample.d).min(axis=0)
        a = jax.lax.stop_gradient(self.temperatures(state["log_alpha"]))
        loss = jnp.mean(a[0] * sample.log_p_omega + a[1] * sample.log_p_d - q)
        return loss, (sample, {"actor_loss": loss, "d": sample.d.mean()})

    def temperature_loss(self, log_alpha: jax.Array, sample: OptionSample) -> jax.Array:
        """SAC's temperature loss for each part, towards entropies -dim(omega) and -1."""
        gap_omega = jax.lax.stop_gradient(sample.log_p_omega - self.omega_dim)
        gap_d = jax.lax.stop_gradient(sample.log_p_d - 1.0)
        return -jnp.mean(log_alpha[0] * gap_omega + log_alpha[1] * gap_d)

    def update_step(
        self, state: dict[str, Any], batch: dict[str, jax.Array]
    ) -> tuple[dict[str, Any], dict[str, jax.Array]]:
        """One gradient update: critic, then actor and temperatures, then the Polyak targets."""
        key = jax.random.fold_in(state["key"], state["updates"])
        k_critic, k_actor = jax.random.split(key)
        (_, critic_info), grads = jax.value_and_grad(self.critic_loss, has_aux=True)(
            state["critic"], state, batch, k_critic
        )
        updates, critic_opt = self._critic_opt().update(grads, state["critic_opt"])
        critic = optax.apply_updates(state["critic"], updates)
        state = {**state, "critic": critic, "critic_opt": critic_opt}

        (_, (sample, actor_info)), grads = jax.value_and_grad(self.actor_loss, has_aux=True)(
            state["actor"], state, batch["obs"], k_actor
        )
        updates, actor_opt = self._actor_opt().update(grads, state["actor_opt"])
        actor = optax.apply_updates(state["actor"], updates)

        log_alpha, alpha_opt = state["log_alpha"], state["alpha_opt"]
        if self.config.fixed_temperature is None:
            grads = jax.grad(self.temperature_loss)(log_alpha, sample)
            updates, alpha_opt = self._alpha_opt().update(grads, alpha_opt)
            log_alpha = optax.apply_updates(log_alpha, updates)
        temps = self.temperatures(log_alpha)
        info = {
            **critic_info,
            **actor_info,
            "alpha_omega": temps[0],
            "alpha_d": temps[1],
            "entropy_omega": -sample.log_p_omega.mean(),
            "entropy_d": -sample.log_p_d.mean(),
        }
        new_state = {
            **state,
            "actor": actor,
            "actor_opt": actor_opt,
            "log_alpha": log_alpha,
            "alpha_opt": alpha_opt,
            "target": polyak(state["target"], critic, self.config.tau),
            "updates": state["updates"] + 1,
        }
        return new_state, info

    # ------------------------------------------------------------------------- the decisions
    def act(self, state: Any, obs: jax.Array, key: jax.Array, deterministic: bool) -> jax.Array:
        if deterministic:
            mean, log_std = self.heads(state["actor"], obs)
            s = self._squash(mean, mean, log_std)
        else:
            s = self.sample_option(state["actor"], obs, key)
        return jnp.concatenate([s.omega, s.d[None]])

    def to_decision(self, params: np.ndarray) -> Decision:
        omega = params[:-1].reshape(self.action_dim, self.config.n_rbf)
        d = float(params[-1])
        return Decision(option_actions(omega, d, self.dt), d, params)

    def random_decision(self, rng: np.random.Generator) -> Decision:
        """Warm-up: omega uniform in the action box, d uniform in (d_min, d_max]."""
        cfg = self.config
        omega = rng.uniform(
            self.action_low[:, None], self.action_high[:, None], (self.action_dim, cfg.n_rbf)
        )
        d = cfg.d_max - (cfg.d_max - cfg.d_min) * rng.uniform()
        return Decision(option_actions(omega, d, self.dt), d, np.append(omega.ravel(), d))

    def replay_row(
        self, observation: np.ndarray, decision: Decision, segment: Segment
    ) -> dict[str, Any]:
        return {
            "obs": observation,
            "omega": decision.params[:-1],
            "d": decision.duration,
            "reward": segment.reward,
            "steps": segment.steps,
            "terminal": float(segment.terminated),
            "next_obs": segment.observation,
        }

    def predict(self, observation: Any, deterministic: bool = True, seed_index: int = 0) -> Option:
        decision = super().predict(observation, deterministic, seed_index)
        omega = decision.params[:-1].reshape(self.action_dim, self.config.n_rbf)
        return Option(omega, decision.duration, decision.actions)
