"""FiGAR-SAC: an action and how many base steps to repeat it (Sharma et al. 2017, on SAC).

The action-repetition baseline of the thesis (5.2). The policy gives a tanh-Gaussian action
``a`` and, from a categorical head on the same torso, a repetition count ``k`` in {1..K}; the
action is held for exactly ``k`` base steps (counted in steps, not in rounded seconds). Each
critic outputs ``Q_i(s, a, k)`` for every k at once, so the discrete part is handled exactly:

    V(s) = sum_k pi(k|s) [min_i Q_i(s, a, k) - alpha_k log pi(k|s)] - alpha_a log p(a|s),
    a ~ pi(a|s) (reparameterized),

is both the bootstrap of the SMDP target ``y = R + (1 - terminal) gamma_step^k_exec V(s')``
and, with the current critics, the actor's objective: the gradient reaches the repetition
probabilities of every row of a batch, with their own entropy term and temperature.

None of the published implementation's bugs: the repetition gradient is not limited to the
first row of a batch, k is an integer number of base steps (no float32 rounding of k * dt),
and the target is discounted by ``gamma_step ** k_exec``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, cast

import jax
import jax.numpy as jnp
import numpy as np

from ctco.agents.networks import (
    GaussianCategoricalHeads,
    TwinQ,
    tanh_box,
    tanh_gaussian,
    to_unit_box,
)
from ctco.agents.replay import Fields
from ctco.agents.soft_actor_critic import SoftActorCritic, SoftActorCriticConfig, SoftValue
from ctco.core.config import field, fraction, positive_int
from ctco.core.decision import Decision


@dataclass(frozen=True)
class FiGARConfig(SoftActorCriticConfig):
    """FiGAR-SAC's settings: the SAC family's and the repetition's."""

    max_repeats: int = field(
        10, positive_int, "an integer >= 1", "K: repetitions 1..K (thesis: 10)"
    )
    repeat_entropy: float = field(
        0.5,
        fraction,
        "a number in (0, 1]",
        "target entropy of the repetition count, as a fraction of its maximum log K",
    )


def figar_soft_value(
    q: jax.Array, logits: jax.Array, log_p_action: jax.Array, temperatures: jax.Array
) -> tuple[jax.Array, jax.Array]:
    """The soft value with the exact expectation over k, and ``sum_k pi log pi`` (= -entropy).

    ``q``: (B, K) min over critics at the sampled action; ``logits``: (B, K).
    """
    log_pi = jax.nn.log_softmax(logits, axis=-1)
    pi = jnp.exp(log_pi)
    neg_entropy = jnp.sum(pi * log_pi, axis=-1)
    value = (
        jnp.sum(pi * q, axis=-1) - temperatures[1] * neg_entropy - temperatures[0] * log_p_action
    )
    return value, neg_entropy


class FiGAR(SoftActorCritic):
    """FiGAR-SAC. ``predict(obs)`` returns ``(action, repeats)``."""

    name = "figar"
    config_class = FiGARConfig
    config: FiGARConfig
    temperature_names = ("action", "repeats")

    @property
    def action_dim(self) -> int:
        return int(self.action_low.size)

    def _bounds(self) -> tuple[jax.Array, jax.Array]:
        return jnp.asarray(self.action_low, jnp.float32), jnp.asarray(self.action_high, jnp.float32)

    def build_networks(self) -> None:
        cfg = self.config
        self.actor_net = self.encoded(
            GaussianCategoricalHeads(cfg.hidden, self.action_dim, cfg.max_repeats)
        )
        self.critic_net = self.encoded(TwinQ(cfg.hidden, outputs=cfg.max_repeats))

    def init_networks(self, key: jax.Array) -> tuple[Any, Any]:
        k_actor, k_critic = jax.random.split(key)
        obs = jnp.zeros((1, self.obs_dim))
        actor = self.actor_net.init(k_actor, obs)
        critic = self.critic_net.init(k_critic, obs, jnp.zeros((1, self.action_dim)))
        return actor, critic

    def target_entropies(self) -> jax.Array:
        repeats = self.config.repeat_entropy * math.log(self.config.max_repeats)
        return jnp.array([-float(self.action_dim), repeats], jnp.float32)

    def heads(self, actor: Any, obs: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
        return cast(tuple[jax.Array, jax.Array, jax.Array], self.actor_net.apply(actor, obs))

    def q_values(self, critic: Any, obs: jax.Array, action: jax.Array) -> jax.Array:
        """(2, ..., K): both critics at (s, a) for every repetition count."""
        return cast(
            jax.Array, self.critic_net.apply(critic, obs, to_unit_box(action, *self._bounds()))
        )

    def soft_value(
        self, actor: Any, critic: Any, temperatures: jax.Array, obs: jax.Array, key: jax.Array
    ) -> SoftValue:
        mean, log_std, logits = self.heads(actor, obs)
        action, log_p = tanh_gaussian(mean, log_std, key, *self._bounds())
        q = self.q_values(critic, obs, action).min(axis=0)
        value, neg_entropy = figar_soft_value(q, logits, log_p, temperatures)
        mean_k = jnp.sum(jax.nn.softmax(logits) * jnp.arange(1, self.config.max_repeats + 1), -1)
        return SoftValue(value, jnp.stack([log_p, neg_entropy]), {"repeats": mean_k.mean()})

    def q_stored(self, critic: Any, batch: dict[str, jax.Array]) -> jax.Array:
        q = self.q_values(critic, batch["obs"], batch["action"])
        k = batch["repeats"].astype(jnp.int32) - 1
        return jnp.take_along_axis(q, k[None, :, None], axis=-1)[..., 0]

    def decision_fields(self) -> Fields:
        return {"action": ((self.action_dim,), np.float32), "repeats": ((), np.int32)}

    def decision_row(self, decision: Decision) -> dict[str, Any]:
        return {"action": decision.params[:-1], "repeats": int(decision.params[-1])}

    def act(self, actor: Any, obs: jax.Array, key: jax.Array, deterministic: bool) -> jax.Array:
        mean, log_std, logits = self.heads(actor, obs)
        if deterministic:
            action = tanh_box(mean, *self._bounds())[0]
            k = jnp.argmax(logits)
        else:
            k_action, k_repeat = jax.random.split(key)
            action = tanh_gaussian(mean, log_std, k_action, *self._bounds())[0]
            k = jax.random.categorical(k_repeat, logits)
        return jnp.concatenate([action, (k + 1).astype(action.dtype)[None]])

    def to_decision(self, params: np.ndarray) -> Decision:
        """Holds the action for exactly ``k`` base steps."""
        action, k = params[:-1], round(params[-1])
        if not 1 <= k <= self.config.max_repeats:
            raise ValueError(f"repetitions must be in 1..{self.config.max_repeats}, got {k}")
        return Decision(np.tile(action, (k, 1)), k * self.dt, params)

    def random_decision(self, rng: np.random.Generator) -> Decision:
        action = rng.uniform(self.action_low, self.action_high)
        k = int(rng.integers(1, self.config.max_repeats + 1))
        return self.to_decision(np.append(action, k))

    def predict_option(
        self, observation: Any, deterministic: bool = True, seed_index: int = 0
    ) -> Any:
        """``(action, repeats)`` for one observation."""
        params = self._decide_one(observation, deterministic, seed_index).params
        return params[:-1], round(params[-1])
