"""SAC: one decision per base step (Haarnoja et al. 2018), on ctco's loop and protocol.

The classic-RL baseline of the thesis (5.2). It is the SAC family's update with a decision of
one base step: ``a ~ tanh-Gaussian(s)``, held for ``dt`` seconds; twin critics ``Q_i(s, a)``;

    y = r - 0 + (1 - terminal) * gamma_step * (min_i Qtarget_i(s', a') - alpha log p(a'|s')),

with the same discount in physical time (``gamma_step = exp(-rho dt)``), the same budget in
task seconds and the same ``update_rate`` updates per task second as CTCO, so at 500 Hz it
stores ten times more rows per second than at 50 Hz but does not do more updates.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

import jax
import jax.numpy as jnp
import numpy as np

from ctco.agents.networks import GaussianHeads, TwinQ, tanh_box, tanh_gaussian, to_unit_box
from ctco.agents.replay import Fields
from ctco.agents.soft_actor_critic import SoftActorCritic, SoftActorCriticConfig, SoftValue
from ctco.core.decision import Decision


@dataclass(frozen=True)
class SACConfig(SoftActorCriticConfig):
    """SAC's settings: those of the SAC family (see `SoftActorCriticConfig`)."""


class SAC(SoftActorCritic):
    """SAC with a constant action per base step. ``predict(obs)`` returns ``(action, state)``
    as in Stable-Baselines3."""

    name = "sac"
    config_class = SACConfig
    config: SACConfig
    temperature_names = ("action",)

    @property
    def action_dim(self) -> int:
        return int(self.action_low.size)

    def _bounds(self) -> tuple[jax.Array, jax.Array]:
        return jnp.asarray(self.action_low, jnp.float32), jnp.asarray(self.action_high, jnp.float32)

    def build_networks(self) -> None:
        self.actor_net = self.encoded(GaussianHeads(self.config.hidden, self.action_dim))
        self.critic_net = self.encoded(TwinQ(self.config.hidden))

    def init_networks(self, key: jax.Array) -> tuple[Any, Any]:
        k_actor, k_critic = jax.random.split(key)
        obs = jnp.zeros((1, self.obs_dim))
        actor = self.actor_net.init(k_actor, obs)
        critic = self.critic_net.init(k_critic, obs, jnp.zeros((1, self.action_dim)))
        return actor, critic

    def target_entropies(self) -> jax.Array:
        return jnp.array([-float(self.action_dim)], jnp.float32)

    def heads(self, actor: Any, obs: jax.Array) -> tuple[jax.Array, jax.Array]:
        return cast(tuple[jax.Array, jax.Array], self.actor_net.apply(actor, obs))

    def q_values(self, critic: Any, obs: jax.Array, action: jax.Array) -> jax.Array:
        """Both critics at (s, a), with a scaled to [-1, 1]."""
        return cast(
            jax.Array, self.critic_net.apply(critic, obs, to_unit_box(action, *self._bounds()))
        )

    def soft_value(
        self, actor: Any, critic: Any, temperatures: jax.Array, obs: jax.Array, key: jax.Array
    ) -> SoftValue:
        """``min_i Q_i(s, a) - alpha log p(a|s)``, ``a ~ pi(.|s)``."""
        mean, log_std = self.heads(actor, obs)
        action, log_p = tanh_gaussian(mean, log_std, key, *self._bounds())
        value = self.q_values(critic, obs, action).min(axis=0) - temperatures[0] * log_p
        return SoftValue(value, log_p[None], {})

    def q_stored(self, critic: Any, batch: dict[str, jax.Array]) -> jax.Array:
        return self.q_values(critic, batch["obs"], batch["action"])

    def decision_fields(self) -> Fields:
        return {"action": ((self.action_dim,), np.float32)}

    def decision_row(self, decision: Decision) -> dict[str, Any]:
        return {"action": decision.params}

    def act(self, actor: Any, obs: jax.Array, key: jax.Array, deterministic: bool) -> jax.Array:
        mean, log_std = self.heads(actor, obs)
        if deterministic:
            return tanh_box(mean, *self._bounds())[0]
        return tanh_gaussian(mean, log_std, key, *self._bounds())[0]

    def to_decision(self, params: np.ndarray) -> Decision:
        return Decision(params[None, :], self.dt, params)

    def random_decision(self, rng: np.random.Generator) -> Decision:
        return self.to_decision(rng.uniform(self.action_low, self.action_high))

    def predict_option(
        self, observation: Any, deterministic: bool = True, seed_index: int = 0
    ) -> Any:
        """The action for one observation (held for one base step)."""
        return self._decide_one(observation, deterministic, seed_index).params
