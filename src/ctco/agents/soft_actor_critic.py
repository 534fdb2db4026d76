"""The soft actor-critic update that CTCO, SAC and FiGAR-SAC share (thesis 4.2; Haarnoja et al.).

An agent's decision ``x`` is CTCO's option (omega, d), SAC's action a, or FiGAR's (a, k). The
agent defines two functions of its networks:

- ``soft_value(actor, critic, temperatures, obs, key)``: an estimate of the soft value
  ``V(s) = E_{x ~ pi(.|s)} [min_i Q_i(s, x) - sum_j alpha_j log p_j(x | s)]`` that is
  differentiable in the actor's parameters (reparameterized samples, or exact sums over a
  discrete part), with the log-probability of each part that has its own temperature;
- ``q_stored(critic, batch)``: both critics at the decisions stored in the replay.

Everything else is here, once:

    y = R - penalty + (1 - terminal) * exp(-rho * dt * k_exec) * V_target(s')      (eq. 4.11)
    critic loss      = 0.5 * sum_i mean (Q_i(s, x) - y)^2
    actor loss       = -mean V(s)                                                  (eq. 4.18)
    temperature loss = -mean sum_j log alpha_j * (log p_j + target_entropy_j)   (stop-gradient)

``exp(-rho * dt * k_exec)`` is ``gamma_step ** k_exec``, the discount of the base steps the
decision really ran; ``penalty`` is CTCO's beta_h per decision (0 for the others); truncated
episodes bootstrap, terminated ones do not. One update: critic step, actor and temperature
step against the updated critics, Polyak step of the target critics.
"""

from __future__ import annotations

import math
from abc import abstractmethod
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import struct

from ctco.agents.networks import polyak
from ctco.agents.off_policy import OffPolicyAgent
from ctco.agents.replay import Fields
from ctco.core.config import (
    field,
    fraction,
    layer_sizes,
    non_negative,
    positive,
    positive_int,
    validate,
)
from ctco.core.decision import Decision
from ctco.envs.executor import Segment


@struct.dataclass
class SoftActorCriticState:
    """The learner's state of one seed (a population's: every leaf stacked over seeds).

    The fields are in alphabetical order, the order in which JAX flattened the dict this state
    was before it had a type: the leaves' order, and so every compiled program, is unchanged.
    """

    actor: Any
    actor_opt: Any
    alpha_opt: Any
    beta_h: jax.Array
    """CTCO's cost per decision when it is learned (``beta_h="auto"``,
    `ctco.agents.decision_cost`); otherwise the fixed value, or 0 for SAC and FiGAR-SAC, and
    unused."""
    critic: Any
    """The twin critics' parameters."""
    critic_opt: Any
    key: jax.Array
    """The run's random key; update ``n`` uses ``fold_in(key, n)``."""
    log_alpha: jax.Array
    """One log-temperature per part of the decision that has its own entropy target."""
    target: Any
    """The target critics' parameters (Polyak averages of ``critic``)."""
    updates: jax.Array


@dataclass(frozen=True)
class SoftActorCriticConfig:
    """Settings every SAC-family agent has. Defaults are the usual SAC ones (Haarnoja et al.;
    SB3 and CleanRL), which the thesis builds on without publishing its own."""

    rho: float = field(0.4, non_negative, "a number >= 0 (per second)", "discount rate")
    hidden: tuple[int, ...] = field((256, 256), layer_sizes, "a tuple of integers >= 1", "layers")
    actor_lr: float = field(3e-4, positive, "a number > 0", "actor Adam learning rate")
    critic_lr: float = field(3e-4, positive, "a number > 0", "critic Adam learning rate")
    temperature_lr: float = field(3e-4, positive, "a number > 0", "temperature learning rate")
    init_temperature: float = field(0.1, positive, "a number > 0", "initial temperatures")
    fixed_temperature: float | None = field(
        None,
        lambda x: x is None or non_negative(x),
        "None or a number >= 0",
        "one fixed temperature (beta_E) instead of learned ones",
    )
    batch_size: int = field(256, positive_int, "an integer >= 1", "rows per gradient update")
    replay_seconds: float = field(
        3600.0,
        positive,
        "a number > 0 (task seconds)",
        "task time of one-step decisions kept: ceil(replay_seconds / dt) rows at every rate",
    )
    replay_size: int | None = field(
        None,
        lambda x: x is None or positive_int(x),
        "None or an integer >= 1",
        "decisions kept, in place of replay_seconds",
    )
    image_replay_size: int = field(
        100_000,
        positive_int,
        "an integer >= 1",
        "decisions kept when observations hold images (14.6 kB each at 80x60)",
    )
    tau: float = field(0.005, fraction, "a number in (0, 1]", "Polyak rate of the targets")
    update_rate: float = field(50.0, positive, "a number > 0", "updates per task second")
    warmup_seconds: float = field(0.0, non_negative, "a number >= 0", "random decisions first")
    learning_starts: float = field(
        0.0,
        non_negative,
        "a number >= 0 (task seconds)",
        "no gradient update before this task time (nor before batch_size decisions)",
    )
    encoder_channels: int = field(
        32, positive_int, "an integer >= 1", "image encoder: channels per convolution"
    )
    encoder_layers: int = field(
        4, positive_int, "an integer >= 1", "image encoder: 3x3 convolutions (tasks with images)"
    )

    def __post_init__(self) -> None:
        validate(self)

    def replay_rows(self, dt: float) -> int:
        """Rows per seed of a replay without images: ``replay_size`` if set, else the decisions
        of one base step that ``replay_seconds`` of task time hold (so the replay spans the
        same task time at every rate; decisions of several steps span longer)."""
        if self.replay_size is not None:
            return self.replay_size
        return math.ceil(self.replay_seconds / dt - 1e-9)


class SoftValue(NamedTuple):
    value: jax.Array
    """(B,) estimate of V(s)."""
    log_probs: jax.Array
    """(T, B) log-probability of each part with its own temperature (or minus its exact entropy)."""
    info: dict[str, jax.Array]


def critic_target(
    reward: jax.Array,
    steps: jax.Array,
    terminal: jax.Array,
    next_value: jax.Array,
    penalty: float | jax.Array,
    rho: float,
    dt: float,
) -> jax.Array:
    """eq. 4.11: ``R - penalty + (1 - terminal) * exp(-rho * dt * steps) * V(s')``."""
    return reward - penalty + (1.0 - terminal) * jnp.exp(-rho * dt * steps) * next_value


class SoftActorCritic(OffPolicyAgent):
    """Critic, actor and temperature updates of the SAC family, on top of `OffPolicyAgent`."""

    config: SoftActorCriticConfig

    # ---------------------------------------------------------------------- subclass interface
    @abstractmethod
    def init_networks(self, key: jax.Array) -> tuple[Any, Any]:
        """Initial (actor, critic) parameters."""

    @abstractmethod
    def soft_value(
        self, actor: Any, critic: Any, temperatures: jax.Array, obs: jax.Array, key: jax.Array
    ) -> SoftValue: ...

    @abstractmethod
    def q_stored(self, critic: Any, batch: dict[str, jax.Array]) -> jax.Array:
        """(2, B): both critics at the stored decisions."""

    @abstractmethod
    def target_entropies(self) -> jax.Array:
        """(T,) one target entropy per temperature."""

    @property
    @abstractmethod
    def temperature_names(self) -> tuple[str, ...]:
        """(T,) what each temperature weighs, for the logs."""

    @abstractmethod
    def decision_fields(self) -> Fields:
        """Replay fields of the decision itself (besides obs, reward, steps, terminal, next_obs)."""

    @abstractmethod
    def decision_row(self, decision: Decision) -> dict[str, Any]:
        """The decision's values for `decision_fields`."""

    def fields(self) -> Fields:
        return {
            **self.observation_fields(),
            **self.decision_fields(),
            "reward": ((), np.float32),
            "steps": ((), np.int32),
            "terminal": ((), np.float32),
            **self.observation_fields("next_"),
        }

    def replay_row(
        self, observation: np.ndarray, decision: Decision, segment: Segment
    ) -> dict[str, Any]:
        """One row per decision: ``(s, x, R, k_exec, terminal, s')``; truncation is not terminal."""
        return {
            **self.observation_values(observation),
            **self.decision_row(decision),
            "reward": segment.reward,
            "steps": segment.steps,
            "terminal": float(segment.terminated),
            **self.observation_values(segment.observation, "next_"),
        }

    @property
    def penalty(self) -> float:
        """Subtracted from every decision's reward in the critic target (CTCO's beta_h)."""
        return 0.0

    def penalty_of(self, state: SoftActorCriticState) -> float | jax.Array:
        """The penalty of this update: `penalty`, or the learned one in ``state``."""
        return self.penalty

    def initial_beta_h(self) -> float:
        """``state.beta_h`` at the start (see `SoftActorCriticState`)."""
        return 0.0

    def next_beta_h(
        self, beta_h: jax.Array, batch: dict[str, jax.Array]
    ) -> tuple[jax.Array, dict[str, jax.Array]]:
        """``state.beta_h`` after an update, and what to log of it: unchanged by default."""
        return beta_h, {}

    # ------------------------------------------------------------------------------ learner
    def init_state(self, key: jax.Array) -> SoftActorCriticState:
        k_networks, k_run = jax.random.split(key)
        actor, critic = self.init_networks(k_networks)
        log_alpha = jnp.full(
            self.target_entropies().shape, jnp.log(self.config.init_temperature), jnp.float32
        )
        return SoftActorCriticState(
            actor=actor,
            actor_opt=self._actor_opt().init(actor),
            alpha_opt=self._alpha_opt().init(log_alpha),
            beta_h=jnp.asarray(self.initial_beta_h(), jnp.float32),
            critic=critic,
            critic_opt=self._critic_opt().init(critic),
            key=k_run,
            log_alpha=log_alpha,
            target=jax.tree.map(jnp.copy, critic),
            updates=jnp.zeros((), jnp.int32),
        )

    def _actor_opt(self) -> optax.GradientTransformation:
        return optax.adam(self.config.actor_lr)

    def _critic_opt(self) -> optax.GradientTransformation:
        return optax.adam(self.config.critic_lr)

    def _alpha_opt(self) -> optax.GradientTransformation:
        return optax.adam(self.config.temperature_lr)

    def temperatures(self, log_alpha: jax.Array) -> jax.Array:
        if self.config.fixed_temperature is not None:
            return jnp.full(log_alpha.shape, self.config.fixed_temperature, jnp.float32)
        return jnp.exp(log_alpha)

    def critic_loss(
        self, critic: Any, state: SoftActorCriticState, batch: dict[str, jax.Array], key: jax.Array
    ) -> tuple[jax.Array, dict[str, jax.Array]]:
        """``0.5 * sum_i mean (Q_i(s, x) - y)^2`` with the target of eq. 4.11."""
        cfg = self.config
        temps = self.temperatures(state.log_alpha)
        following = self.soft_value(state.actor, state.target, temps, batch["next_obs"], key)
        y = critic_target(
            batch["reward"],
            batch["steps"],
            batch["terminal"],
            following.value,
            self.penalty_of(state),
            cfg.rho,
            self.dt,
        )
        q = self.q_stored(critic, batch)
        loss = 0.5 * jnp.sum(jnp.mean((q - jax.lax.stop_gradient(y)) ** 2, axis=-1))
        return loss, {"critic_loss": loss, "q": q.mean(), "target": y.mean()}

    def actor_loss(
        self, actor: Any, state: SoftActorCriticState, obs: jax.Array, key: jax.Array
    ) -> tuple[jax.Array, SoftValue]:
        """``-mean V(s)`` under the current critics (eq. 4.18)."""
        temps = jax.lax.stop_gradient(self.temperatures(state.log_alpha))
        soft = self.soft_value(actor, state.critic, temps, obs, key)
        return -jnp.mean(soft.value), soft

    def temperature_loss(self, log_alpha: jax.Array, log_probs: jax.Array) -> jax.Array:
        """SAC's temperature loss for each part, towards its target entropy."""
        gap = jax.lax.stop_gradient(log_probs + self.target_entropies()[:, None])
        return -jnp.mean(jnp.sum(log_alpha[:, None] * gap, axis=0))

    def update_step(
        self, state: SoftActorCriticState, batch: dict[str, jax.Array]
    ) -> tuple[SoftActorCriticState, dict[str, jax.Array]]:
        """One gradient update: critics, then actor and temperatures, then the targets."""
        key = jax.random.fold_in(state.key, state.updates)
        k_critic, k_actor = jax.random.split(key)
        (_, critic_info), grads = jax.value_and_grad(self.critic_loss, has_aux=True)(
            state.critic, state, batch, k_critic
        )
        updates, critic_opt = self._critic_opt().update(grads, state.critic_opt)
        critic = optax.apply_updates(state.critic, updates)
        state = replace(state, critic=critic, critic_opt=critic_opt)

        (actor_loss, soft), grads = jax.value_and_grad(self.actor_loss, has_aux=True)(
            state.actor, state, batch["obs"], k_actor
        )
        updates, actor_opt = self._actor_opt().update(grads, state.actor_opt)
        actor = optax.apply_updates(state.actor, updates)

        log_alpha, alpha_opt = state.log_alpha, state.alpha_opt
        if self.config.fixed_temperature is None:
            grads = jax.grad(self.temperature_loss)(log_alpha, soft.log_probs)
            updates, alpha_opt = self._alpha_opt().update(grads, alpha_opt)
            log_alpha = optax.apply_updates(log_alpha, updates)
        beta_h, cost_info = self.next_beta_h(state.beta_h, batch)
        temps = self.temperatures(log_alpha)
        info = {**critic_info, **soft.info, **cost_info, "actor_loss": actor_loss}
        for j, name in enumerate(self.temperature_names):
            info[f"temperature_{name}"] = temps[j]
            info[f"entropy_{name}"] = -soft.log_probs[j].mean()
        new_state = replace(
            state,
            actor=actor,
            actor_opt=actor_opt,
            log_alpha=log_alpha,
            alpha_opt=alpha_opt,
            beta_h=beta_h,
            target=polyak(state.target, critic, self.config.tau),
            updates=state.updates + 1,
        )
        return new_state, info
