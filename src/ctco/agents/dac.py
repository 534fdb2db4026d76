"""DAC-PPO: the Double Actor-Critic options architecture (Zhang & Whiteson 2019) with PPO.

The hierarchical-RL baseline of the thesis (5.2). M options (4), each with a Gaussian
intra-option policy ``pi_o(a|s)`` and a learned termination ``beta_o(s)``, a master policy
``pi(o|s)`` and option values ``q(s, o)``. DAC sees them as two augmented MDPs:

- the high MDP, state ``(s_t, o_{t-1})``, action ``o_t``, policy
  ``pi_hat(o | s, o_prev) = (1 - beta_{o_prev}(s)) [o = o_prev] + beta_{o_prev}(s) pi(o|s)``
  (``pi(o|s)`` at the first step of an episode), value ``v_hat = sum_o pi_hat(o) q(s, o)``;
- the low MDP, state ``(s_t, o_t)``, action ``a_t ~ pi_{o_t}(.|s_t)``, value ``q(s_t, o_t)``.

Both are optimized with PPO (clipped ratio, GAE) on the same on-policy rollout, the high one
with an entropy bonus on ``pi_hat``. The published code regresses each MDP's returns on the
*other* MDP's value (``q(s, o)`` for the high MDP, ``sum pi_hat q`` for the low one; its
author confirmed the bug in issue 69 of ShangtongZhang/DeepRL); here each MDP's value loss
uses its own value.

On ctco's protocol: one decision per base step, rewards times dt, discount
``gamma_step = exp(-rho dt)`` and the GAE parameter in physical time
(``lambda_step = exp(-dt / gae_seconds)``, 0.95 per step at 50 Hz). A rollout lasts
``rollout_seconds`` of task time (2048 steps at 50 Hz), and every rollout gets the same number
of minibatch steps (epochs x minibatches of ``minibatch_size``) at every frequency, so the
learner's work per task second does not grow with the frequency. Observations are normalized
with running statistics, frozen during a rollout and updated after it. The intra-option
Gaussians draw in the normalized box [-1, 1] (clipped, then mapped onto the task's box), so
their spread means the same on a box of +-0.29 m as on one of +-1.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, cast

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import struct

from ctco.agents import networks
from ctco.agents.base import Agent, EnvLike, population_keys
from ctco.agents.learner import over_seeds
from ctco.agents.networks import normal_log_prob
from ctco.agents.programs import shared_programs
from ctco.core.config import (
    field,
    fraction,
    layer_sizes,
    non_negative,
    positive,
    positive_int,
    validate,
)
from ctco.core.decision import Decision, Policy
from ctco.core.random_streams import Purpose, stream
from ctco.envs.executor import Segment


@dataclass(frozen=True)
class DACConfig:
    """DAC-PPO's settings; defaults from the paper's continuous-control setting
    (``a_squared_c_ppo_continuous``: 4 options, 64x64 tanh networks, Adam 3e-4 eps 1e-5,
    rollout 2048, minibatch 64, clip 0.2, GAE 0.95, entropy 0.01, gradient clip 0.5)."""

    options: int = field(4, positive_int, "an integer >= 1", "number of options")
    rho: float = field(0.4, non_negative, "a number >= 0 (per second)", "discount rate")
    hidden: tuple[int, ...] = field((64, 64), layer_sizes, "a tuple of integers >= 1", "layers")
    lr: float = field(3e-4, positive, "a number > 0", "Adam learning rate")
    rollout_seconds: float = field(40.96, positive, "a number > 0", "task seconds per rollout")
    epochs: int = field(5, positive_int, "an integer >= 1", "passes per rollout and MDP")
    minibatches: int = field(32, positive_int, "an integer >= 1", "minibatches per epoch")
    minibatch_size: int = field(64, positive_int, "an integer >= 1", "steps per minibatch")
    clip: float = field(0.2, fraction, "a number in (0, 1]", "PPO ratio clip")
    gae_seconds: float = field(
        0.39, positive, "a number > 0 (seconds)", "GAE time constant: lambda 0.95 per step at 50 Hz"
    )
    entropy_weight: float = field(0.01, non_negative, "a number >= 0", "on the high policy")
    max_grad_norm: float = field(0.5, positive, "a number > 0", "gradient clipping")

    def __post_init__(self) -> None:
        validate(self)


def MLP(hidden: Sequence[int], out: int) -> networks.MLP:  # noqa: N802  (a module factory)
    """DAC's networks use tanh hidden layers, as in the paper's continuous-control setting."""
    return networks.MLP(hidden, out, activation=nn.tanh)


@struct.dataclass
class PPOState:
    """The learner's state of one seed (stacked over a population): the network's parameters
    and their optimizer's state (fields in the alphabetical order of the dict it once was, so
    that the leaves' order is unchanged)."""

    opt: Any
    params: Any


class DACNetwork(nn.Module):
    """Intra-option means and log-stds, master logits, terminations and option values."""

    hidden: Sequence[int]
    options: int
    action_dim: int

    @nn.compact
    def __call__(self, obs: jax.Array) -> dict[str, jax.Array]:
        m, a = self.options, self.action_dim
        mean = MLP(self.hidden, m * a)(obs).reshape(*obs.shape[:-1], m, a)
        log_std = self.param("log_std", nn.initializers.zeros, (m, a))
        return {
            "mean": mean,
            "log_std": jnp.broadcast_to(log_std, mean.shape),
            "logits": MLP(self.hidden, m)(obs),
            "beta": jax.nn.sigmoid(MLP(self.hidden, m)(obs)),
            "q": MLP(self.hidden, m)(obs),
        }


def pi_hat(out: dict[str, jax.Array], prev_option: jax.Array, initial: jax.Array) -> jax.Array:
    """The high policy over options: keep the previous option unless it terminates."""
    pi = jax.nn.softmax(out["logits"], axis=-1)
    keep = jax.nn.one_hot(prev_option, pi.shape[-1])
    beta = jnp.take_along_axis(out["beta"], prev_option[..., None], axis=-1)
    mixed = (1.0 - beta) * keep + beta * pi
    return jnp.where(initial[..., None], pi, mixed)


def gae(
    rewards: np.ndarray,
    values: np.ndarray,
    next_values: np.ndarray,
    terminal: np.ndarray,
    episode_end: np.ndarray,
    gamma: float,
    lam: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Generalized advantage estimates and returns along one rollout (Schulman et al. 2016).

    ``next_values[t]`` is the value of the state after step t (the episode's last observation
    when the episode was truncated there); ``terminal`` cuts the bootstrap, ``episode_end``
    cuts the advantage recursion.
    """
    advantages = np.zeros_like(values)
    following = 0.0
    for t in reversed(range(len(rewards))):
        delta = rewards[t] + gamma * (1.0 - terminal[t]) * next_values[t] - values[t]
        following = delta + gamma * lam * (1.0 - episode_end[t]) * following
        advantages[t] = following
    return advantages, advantages + values


def ppo_policy_loss(
    log_p: jax.Array, log_p_old: jax.Array, advantages: jax.Array, clip: float
) -> jax.Array:
    """``-mean min(ratio A, clip(ratio, 1 - clip, 1 + clip) A)``."""
    ratio = jnp.exp(log_p - log_p_old)
    clipped = jnp.clip(ratio, 1.0 - clip, 1.0 + clip)
    return -jnp.mean(jnp.minimum(ratio * advantages, clipped * advantages))


# What a DAC decision carries for the learner, in Decision.params after the raw action.
EXTRA = ("option", "prev_option", "initial", "log_p_hat", "log_p_bar", "v_hat", "v_bar")


@dataclass(frozen=True)
class Programs:
    """DAC-PPO's jit-compiled functions (shared by the agents of one configuration,
    `ctco.agents.programs`)."""

    init: Callable[[jax.Array], PPOState]
    act: Callable[..., jax.Array]
    value: Callable[..., jax.Array]
    update: Callable[..., Any]


def _programs(owner: DAC) -> Programs:
    act = jax.vmap(owner._act_one, in_axes=(0, 0, 0, 0, 0, 0, 0, 0, None))
    return Programs(
        init=jax.jit(jax.vmap(owner._init_state)),
        act=jax.jit(act, static_argnums=8),
        value=jax.jit(jax.vmap(jax.vmap(owner._value_one, in_axes=(None, None, None, 0, 0)))),
        update=jax.jit(over_seeds(owner._update_one), donate_argnums=0),
    )


class DAC(Agent):
    """DAC-PPO. ``predict(obs)`` returns the action of an episode's first step."""

    name = "dac"
    config_class = DACConfig
    config: DACConfig

    def __init__(self, env: EnvLike, seed: int = 0, **kwargs: Any) -> None:
        super().__init__(env, seed, **kwargs)
        if self.image_shape is not None:
            raise ValueError(
                f"dac does not learn from images ({self.envs[0].name} observes a "
                f"{'x'.join(map(str, self.image_shape))} image); use ctco, sac or figar"
            )
        cfg = self.config
        S = self.population
        self.action_dim = int(self.action_low.size)
        self.net = DACNetwork(cfg.hidden, cfg.options, self.action_dim)
        self.optimizer = optax.chain(
            optax.clip_by_global_norm(cfg.max_grad_norm), optax.adam(cfg.lr, eps=1e-5)
        )
        self.rollout_steps = max(1, round(cfg.rollout_seconds / self.dt))
        self.gamma = self.gamma_step
        self.lam = math.exp(-self.dt / cfg.gae_seconds)
        programs = shared_programs(self, _programs)
        self._act, self._value, self._update = programs.act, programs.value, programs.update
        init_keys, self._act_keys, self._predict_keys = population_keys(self.seeds)
        self.state = programs.init(init_keys)
        self.norm_count = np.full(S, 1e-4)
        self.norm_mean = np.zeros((S, self.obs_dim))
        self.norm_var = np.ones((S, self.obs_dim))
        self.prev_option = np.zeros(S, dtype=np.int64)
        self.initial = np.ones(S, dtype=bool)
        self.decisions = np.zeros(S, dtype=np.int64)
        self.rollouts = np.zeros(S, dtype=np.int64)
        self._predictions = np.zeros(S, dtype=np.int64)
        n = self.rollout_steps
        self.buffer = {
            "obs": np.zeros((S, n, self.obs_dim), np.float32),
            "next_obs": np.zeros((S, n, self.obs_dim), np.float32),
            "action": np.zeros((S, n, self.action_dim), np.float32),
            **{k: np.zeros((S, n), np.float32) for k in EXTRA},
            "reward": np.zeros((S, n), np.float32),
            "terminal": np.zeros((S, n), np.float32),
            "episode_end": np.zeros((S, n), np.float32),
        }
        self.filled = np.zeros(S, dtype=np.int64)

    # ------------------------------------------------------------------------------ networks
    def _init_state(self, key: jax.Array) -> PPOState:
        params = self.net.init(key, jnp.zeros((1, self.obs_dim)))
        return PPOState(opt=self.optimizer.init(params), params=params)

    @staticmethod
    def _normalize(obs: jax.Array, mean: jax.Array, var: jax.Array) -> jax.Array:
        return jnp.clip((obs - mean) / jnp.sqrt(var + 1e-8), -10.0, 10.0)

    def _forward(self, params: Any, obs: jax.Array) -> dict[str, jax.Array]:
        return cast(dict[str, jax.Array], self.net.apply(params, obs))

    def _act_one(
        self,
        params: Any,
        mean: jax.Array,
        var: jax.Array,
        obs: jax.Array,
        prev_option: jax.Array,
        initial: jax.Array,
        key: jax.Array,
        count: jax.Array,
        deterministic: bool,
    ) -> jax.Array:
        """The decision's action and what the learner needs of it (see ``EXTRA``)."""
        out = self._forward(params, self._normalize(obs, mean, var))
        high = pi_hat(out, prev_option, initial)
        k_option, k_action = jax.random.split(jax.random.fold_in(key, count))
        if deterministic:
            option = jnp.argmax(high)
        else:
            option = jax.random.categorical(k_option, jnp.log(jnp.maximum(high, 1e-12)))
        mu, log_std = out["mean"][option], out["log_std"][option]
        noise = jax.random.normal(k_action, mu.shape)
        action = mu if deterministic else mu + jnp.exp(log_std) * noise
        extra = jnp.stack(
            [
                option.astype(jnp.float32),
                prev_option.astype(jnp.float32),
                initial.astype(jnp.float32),
                jnp.log(jnp.maximum(high[option], 1e-12)),
                normal_log_prob(action, mu, log_std).sum(),
                jnp.sum(high * out["q"]),
                out["q"][option],
            ]
        )
        return jnp.concatenate([action, extra])

    def _value_one(
        self, params: Any, mean: jax.Array, var: jax.Array, obs: jax.Array, prev_option: jax.Array
    ) -> jax.Array:
        """``sum_o pi_hat(o | s, o_prev) q(s, o)``, the value of a state the rollout ends in."""
        out = self._forward(params, self._normalize(obs, mean, var))
        return jnp.sum(pi_hat(out, prev_option, jnp.array(False)) * out["q"])

    def values_after(self, obs: np.ndarray, options: np.ndarray) -> np.ndarray:
        """(S, N) values of observations (S, N, obs_dim) that follow the given options."""
        return np.asarray(
            self._value(
                self.state.params,
                np.asarray(self.norm_mean, np.float32),
                np.asarray(self.norm_var, np.float32),
                np.asarray(obs, np.float32),
                np.asarray(options, np.int32),
            ),
            dtype=np.float64,
        )

    # ------------------------------------------------------------------------- the decisions
    def _policy_params(
        self,
        observations: np.ndarray,
        deterministic: bool,
        prev: np.ndarray,
        initial: np.ndarray,
        keys: jax.Array | None = None,
        counts: np.ndarray | None = None,
    ) -> np.ndarray:
        out = self._act(
            self.state.params,
            np.asarray(self.norm_mean, np.float32),  # numpy into jit: no op-by-op dispatch
            np.asarray(self.norm_var, np.float32),
            np.asarray(observations, np.float32),
            np.asarray(prev),
            np.asarray(initial),
            self._act_keys if keys is None else keys,
            np.asarray(self.decisions if counts is None else counts),
            deterministic,
        )
        return np.asarray(out, dtype=np.float64)

    def to_decision(self, params: np.ndarray) -> Decision:
        """One base step of the action: the intra-option Gaussian's draw ``x`` lives in the
        normalized box, clipped to [-1, 1] and mapped onto the task's, ``centre + scale * x``
        (so its initial standard deviation of 1 spans the box whatever its size); the learner
        keeps the unclipped draw."""
        x = np.clip(params[: self.action_dim], -1.0, 1.0)
        centre = 0.5 * (self.action_high + self.action_low)
        action = centre + 0.5 * (self.action_high - self.action_low) * x
        return Decision(action[None, :], self.dt, params)

    def decide(
        self, observations: np.ndarray, task_seconds: np.ndarray, deciding: np.ndarray
    ) -> list[Decision | None]:
        params = self._policy_params(observations, False, self.prev_option, self.initial)
        out: list[Decision | None] = []
        for s in range(self.population):
            if deciding[s]:
                out.append(self.to_decision(params[s]))
                self.prev_option[s] = round(params[s, self.action_dim])
                self.initial[s] = False
            else:
                out.append(None)
        self.decisions += deciding
        return out

    def waiting_to_learn(self) -> str:
        if (self.rollouts > 0).all():
            return ""
        return f"learning waits for the first rollout ({self.config.rollout_seconds:g} task-s)"

    def decide_deterministic(self, observations: np.ndarray) -> list[Decision]:
        """The deterministic first step of an episode; `deterministic_policy` keeps options."""
        S = self.population
        params = self._policy_params(observations, True, np.zeros(S, np.int64), np.ones(S, bool))
        return [self.to_decision(p) for p in params]

    def sample_decisions(self, observations: np.ndarray) -> list[Decision]:
        """Stochastic first steps of an episode, from a stream apart from training's."""
        S = self.population
        params = self._policy_params(
            observations,
            False,
            np.zeros(S, np.int64),
            np.ones(S, bool),
            self._predict_keys,
            self._predictions,
        )
        self._predictions += 1
        return [self.to_decision(p) for p in params]

    def deterministic_policy(self, seed_index: int) -> Policy:
        return DACPolicy(self, seed_index)

    # -------------------------------------------------------------------------- the rollouts
    def observe(
        self, seed: int, observation: np.ndarray, decision: Decision, segment: Segment
    ) -> None:
        t = self.filled[seed]
        row = {
            "obs": observation,
            "next_obs": segment.observation,
            "action": decision.params[: self.action_dim],
            **dict(zip(EXTRA, decision.params[self.action_dim :], strict=True)),
            "reward": segment.reward,
            "terminal": float(segment.terminated),
            "episode_end": float(segment.episode_over),
        }
        for name, value in row.items():
            self.buffer[name][seed, t] = value
        self.filled[seed] += 1
        if segment.episode_over:
            self.initial[seed] = True

    def updates_owed(self, task_seconds: np.ndarray, until: float = np.inf) -> np.ndarray:
        """One PPO update (both MDPs) for every seed whose rollout is complete."""
        return (self.filled >= self.rollout_steps).astype(np.int64)

    def update(self, counts: np.ndarray) -> dict[str, np.ndarray]:
        ready = np.asarray(counts) > 0
        if not ready.any():
            return {}
        batch = {k: jnp.asarray(v) for k, v in self.rollout_batch().items()}
        self.state, metrics = self._update(self.state, batch, jnp.asarray(ready))
        for s in np.flatnonzero(ready):
            self._update_normalizer(int(s), self.buffer["obs"][s])
        self.filled[ready] = 0
        self.rollouts += ready
        self.updates += ready * 2 * self.config.epochs * self.config.minibatches
        return {k: np.where(ready, np.asarray(v), np.nan) for k, v in metrics.items()}

    def rollout_batch(self) -> dict[str, np.ndarray]:
        """The rollouts with both MDPs' advantages and returns, and the minibatch indices."""
        b = self.buffer
        # the value after each step: the next step's value within an episode; after the
        # rollout's last step or an episode's truncation, sum_o pi_hat(o | s', o_t) q(s', o)
        after = self.values_after(b["next_obs"], b["option"].astype(np.int64))
        cut = b["episode_end"].astype(bool)
        cut[:, -1] = True
        out = {k: b[k] for k in ("obs", "action", "option", "prev_option", "initial")}
        out.update(log_p_hat=b["log_p_hat"], log_p_bar=b["log_p_bar"])
        for mdp in ("hat", "bar"):
            values = b[f"v_{mdp}"].astype(np.float64)
            following = np.where(cut, after, np.roll(values, -1, axis=1))
            adv = np.zeros_like(values)
            ret = np.zeros_like(values)
            for s in range(self.population):
                adv[s], ret[s] = gae(
                    b["reward"][s],
                    values[s],
                    following[s],
                    b["terminal"][s],
                    b["episode_end"][s],
                    self.gamma,
                    self.lam,
                )
            std = adv.std(axis=1, keepdims=True) + 1e-8
            out[f"adv_{mdp}"] = ((adv - adv.mean(axis=1, keepdims=True)) / std).astype(np.float32)
            out[f"ret_{mdp}"] = ret.astype(np.float32)
        out["index"] = np.stack([self._minibatch_index(s) for s in range(self.population)])
        out["norm_mean"] = self.norm_mean.astype(np.float32)
        out["norm_var"] = self.norm_var.astype(np.float32)
        return out

    def _minibatch_index(self, s: int) -> np.ndarray:
        """Per epoch, ``minibatches x minibatch_size`` distinct steps of the rollout (all of
        them at the rollout length the defaults assume; a random subset at higher rates)."""
        cfg = self.config
        n = self.rollout_steps
        rng = stream(self.seeds[s], Purpose.PPO_MINIBATCHES, int(self.rollouts[s]))
        want = cfg.minibatches * cfg.minibatch_size
        out = np.empty((cfg.epochs, cfg.minibatches, cfg.minibatch_size), dtype=np.int32)
        for e in range(cfg.epochs):
            picks = rng.permutation(n)
            if want > n:
                picks = np.concatenate([picks, rng.integers(0, n, want - n)])
            out[e] = picks[:want].reshape(cfg.minibatches, cfg.minibatch_size)
        return out

    def _update_normalizer(self, s: int, obs: np.ndarray) -> None:
        """Running mean and variance over every observation so far (Chan et al.'s merge)."""
        count, mean, var = self.norm_count[s], self.norm_mean[s], self.norm_var[s]
        n = obs.shape[0]
        total = count + n
        delta = obs.mean(axis=0) - mean
        self.norm_mean[s] = mean + delta * n / total
        self.norm_var[s] = (
            var * count + obs.var(axis=0) * n + delta**2 * count * n / total
        ) / total
        self.norm_count[s] = total

    # ------------------------------------------------------------------------------- learner
    def loss(
        self, params: Any, batch: dict[str, jax.Array], mdp: str
    ) -> tuple[jax.Array, dict[str, jax.Array]]:
        """PPO's loss on a minibatch of one MDP, with that MDP's own value (issue 69 fixed)."""
        cfg = self.config
        out = self._forward(
            params, self._normalize(batch["obs"], batch["norm_mean"], batch["norm_var"])
        )
        option = batch["option"].astype(jnp.int32)
        if mdp == "hat":
            high = pi_hat(out, batch["prev_option"].astype(jnp.int32), batch["initial"] > 0.5)
            log_high = jnp.log(jnp.maximum(high, 1e-12))
            log_p = jnp.take_along_axis(log_high, option[:, None], -1)[:, 0]
            entropy = -jnp.sum(high * log_high, axis=-1).mean()
            value = jnp.sum(high * out["q"], axis=-1)
            policy = ppo_policy_loss(log_p, batch["log_p_hat"], batch["adv_hat"], cfg.clip)
            policy = policy - cfg.entropy_weight * entropy
        else:
            take = option[:, None, None]
            mu = jnp.take_along_axis(out["mean"], take, 1)[:, 0]
            log_std = jnp.take_along_axis(out["log_std"], take, 1)[:, 0]
            log_p = normal_log_prob(batch["action"], mu, log_std).sum(-1)
            value = jnp.take_along_axis(out["q"], option[:, None], -1)[:, 0]
            policy = ppo_policy_loss(log_p, batch["log_p_bar"], batch["adv_bar"], cfg.clip)
        value_loss = 0.5 * jnp.mean((batch[f"ret_{mdp}"] - value) ** 2)
        return policy + value_loss, {f"policy_loss_{mdp}": policy, f"value_loss_{mdp}": value_loss}

    def _update_one(
        self, state: PPOState, batch: dict[str, jax.Array], ready: jax.Array
    ) -> tuple[PPOState, dict[str, jax.Array]]:
        """``epochs x minibatches`` PPO steps on the high MDP, then as many on the low MDP."""
        per_step = (
            "obs",
            "action",
            "option",
            "prev_option",
            "initial",
            "log_p_hat",
            "log_p_bar",
            "adv_hat",
            "ret_hat",
            "adv_bar",
            "ret_bar",
        )
        index = batch["index"].reshape(-1, batch["index"].shape[-1])
        metrics: dict[str, jax.Array] = {}
        new = state
        for mdp in ("hat", "bar"):

            def step(
                carry: PPOState, rows: jax.Array, mdp: str = mdp
            ) -> tuple[PPOState, dict[str, jax.Array]]:
                mini = {k: batch[k][rows] for k in per_step}
                mini["norm_mean"], mini["norm_var"] = batch["norm_mean"], batch["norm_var"]
                grads, info = jax.grad(self.loss, has_aux=True)(carry.params, mini, mdp)
                updates, opt = self.optimizer.update(grads, carry.opt, carry.params)
                return PPOState(opt=opt, params=optax.apply_updates(carry.params, updates)), info

            new, info = jax.lax.scan(step, new, index)
            metrics.update({k: v.mean() for k, v in info.items()})
        keep = jax.tree.map(lambda n, o: jnp.where(ready, n, o), new, state)
        return keep, metrics

    # ---------------------------------------------------------------------------- checkpoints
    def state_dict(self, include_replay: bool = True) -> dict[str, Any]:
        from flax import serialization

        out: dict[str, Any] = {
            "learner": jax.tree.map(np.asarray, serialization.to_state_dict(self.state)),
            "act_keys": np.asarray(self._act_keys),
            "norm": {"count": self.norm_count, "mean": self.norm_mean, "var": self.norm_var},
            "counters": {
                "decisions": self.decisions,
                "updates": self.updates,
                "rollouts": self.rollouts,
                "prev_option": self.prev_option,
                "initial": self.initial,
                "filled": self.filled,
            },
        }
        if include_replay:
            out["rollout"] = {k: v.copy() for k, v in self.buffer.items()}
        return out

    def load_state_dict(self, state: dict[str, Any]) -> None:
        from ctco.agents.saving import restore_learner_state

        self.state = restore_learner_state(self.state, state["learner"])
        self._act_keys = jnp.asarray(state["act_keys"])
        self.norm_count = np.asarray(state["norm"]["count"], np.float64).copy()
        self.norm_mean = np.asarray(state["norm"]["mean"], np.float64).copy()
        self.norm_var = np.asarray(state["norm"]["var"], np.float64).copy()
        for name in ("decisions", "updates", "rollouts", "prev_option", "filled"):
            setattr(self, name, np.asarray(state["counters"][name], np.int64).copy())
        self.initial = np.asarray(state["counters"]["initial"], bool).copy()
        if "rollout" in state:
            for k, v in state["rollout"].items():
                self.buffer[k][...] = v


class DACPolicy:
    """Seed ``index``'s deterministic DAC policy for whole episodes: it remembers its option."""

    def __init__(self, agent: DAC, index: int) -> None:
        self.agent = agent
        self.index = index
        self.reset()

    def reset(self) -> None:
        self.option = np.zeros(self.agent.population, np.int64)
        self.initial = np.ones(self.agent.population, bool)

    def decide(self, observation: Any) -> Decision:
        agent = self.agent
        obs = agent.observation_batch(observation)
        params = agent._policy_params(obs, True, self.option, self.initial)[self.index]
        self.option[:] = round(params[agent.action_dim])
        self.initial[:] = False
        return agent.to_decision(params)
