"""CTCO: Continuous-Time Continuous-Option actor-critic (thesis chapter 4, Algorithm 3).

The policy maps a state to an option: RBF parameters ``omega`` (|A| x N_RBF numbers) and a
duration ``d`` in seconds, conditionally independent given the state (4.2):

    omega = scale * tanh(u) + centre,  u ~ N(mu_u(s), sigma_u(s))   (4.7, squashed into the box)
    d = d_min + (d_max - d_min) * sigmoid(v),  v ~ N(mu_v(s), sigma_v(s))  (4.8)

The option runs ``k = max(1, ceil(d / dt))`` base steps with actions ``phi(j dt / d) @ omega``
(4.5) and earns ``R = sum_{j < k_exec} gamma_step^j r_j`` (4.3). One replay row per decision.
Twin critics ``Q_i(s, omega, d)`` (omega scaled to [-1, 1], d to [0, 1] by d_max) learn towards
the target of eq. 4.11 (`soft_actor_critic.critic_target`),

    y = R - beta_h + (1 - terminal) * gamma_step^k_exec
                    * (min_i Qtarget_i(s', omega', d')
                       - a_omega log p(omega'|s') - a_d log p(d'|s')),

with ``(omega', d')`` drawn from the current policy and the discount of the steps the option
really ran; a truncated episode bootstraps, a terminated one does not. The actor follows the
reparameterized gradient of eq. 4.18; the two temperatures are learned towards entropies
``-dim(omega)`` and ``-1`` (or one fixed temperature, the thesis' beta_E, weights both),
measured in the normalized box: omega scaled to [-1, 1], d to (0, 1) (`ctco.agents.networks`),
so that the targets mean the same spread whatever the size of the task's action box.
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass
from typing import Any, NamedTuple, cast

import jax
import jax.numpy as jnp
import numpy as np

from ctco.agents.decision_cost import RateMeter, ShortEpisodes, dual_step, largest_error
from ctco.agents.networks import (
    GaussianHeads,
    TwinQ,
    normal_log_prob,
    sigmoid_interval,
    tanh_box,
)
from ctco.agents.replay import Fields
from ctco.agents.soft_actor_critic import SoftActorCritic, SoftActorCriticConfig, SoftValue
from ctco.core.config import field, non_negative, positive, positive_int
from ctco.core.decision import Decision
from ctco.core.options import option_actions, remaining_option
from ctco.envs.executor import Interruption


@dataclass(frozen=True)
class CTCOConfig(SoftActorCriticConfig):
    """CTCO's settings: the SAC family's, and the option's.

    n_rbf 3 and beta_h 0.005 are the middle setting of Tables 5.1-5.3 (Fig. 5.3's caption
    says 0.05); rho 0.4 /s is the thesis' value, d_max 1 s the authors' code's (the thesis
    gives none). See docs/ctco.md.
    """

    n_rbf: int = field(3, positive_int, "an integer >= 1", "RBFs per action dimension (N_RBF)")
    beta_h: float | str = field(
        0.005,
        lambda x: x == "auto" or non_negative(x),
        "a number >= 0 or 'auto'",
        "penalty per decision (eq. 4.9); 'auto': learned towards target_decision_rate",
    )
    target_decision_rate: float | None = field(
        None,
        lambda x: x is None or positive(x),
        "None or a number > 0 (decisions per task second)",
        "with beta_h='auto': the decision rate beta_h is tuned to",
    )
    beta_h_lr: float = field(
        1e-3,
        positive,
        "a number > 0",
        "with beta_h='auto': the step of log beta_h per update, per unit of log(rate / target)",
    )
    beta_h_init: float = field(
        0.005, positive, "a number > 0", "with beta_h='auto': beta_h at the start"
    )
    d_min: float = field(0.0, non_negative, "a number >= 0 (seconds)", "shortest duration")
    d_max: float = field(1.0, positive, "a number > 0 (seconds)", "longest duration")
    interrupt_every: float | None = field(
        None,
        lambda x: x is None or positive(x),
        "None or a number > 0 (task seconds)",
        "options that react: a running option is checked this often and ended where deciding "
        "anew is worth more than beta_h (docs/ctco.md); None: never (the thesis' method)",
    )
    interrupt_margin: float = field(
        0.0,
        non_negative,
        "a number >= 0 (the critic's units: task return)",
        "with interrupt_every: what deciding anew must gain beyond beta_h to end an option, "
        "a margin for the critic's error on the rest of an option (docs/ctco.md)",
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.beta_h == "auto" and self.target_decision_rate is None:
            raise ValueError(
                "beta_h='auto' learns beta_h towards a decision rate: give target_decision_rate "
                "(decisions per task second, e.g. target_decision_rate=2)"
            )
        if self.beta_h != "auto" and self.target_decision_rate is not None:
            raise ValueError(
                f"target_decision_rate={self.target_decision_rate:g} is the target of a learned "
                f"beta_h: set beta_h='auto' (beta_h is fixed at {self.beta_h:g})"
            )
        target = self.target_decision_rate
        if target is not None and target * self.d_max <= 1.0 + 1e-9:
            raise ValueError(
                f"target_decision_rate={target:g} is not above 1 / d_max = {1 / self.d_max:g} "
                "decisions per second, the rate of the longest options: no policy could meet "
                "it, and beta_h would grow without end"
            )
        if self.d_min >= self.d_max:
            raise ValueError(f"d_min must be < d_max, got d_min={self.d_min}, d_max={self.d_max}")
        if self.interrupt_margin > 0 and self.interrupt_every is None:
            raise ValueError(
                f"interrupt_margin={self.interrupt_margin:g} is a margin of interruption: set "
                "interrupt_every too (task seconds between checks, e.g. interrupt_every=0.02)"
            )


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
    minus the log-Jacobian of its squashing into the normalized box (omega in [-1, 1], d in
    (0, 1)): the task-unit densities are these minus ``sum log(scale)`` and
    ``log(d_max - d_min)``. ``low``/``high`` have omega's length.
    """
    m = low.shape[-1]
    omega, log_det_omega = tanh_box(z[..., :m], low, high)
    d, log_det_d = sigmoid_interval(z[..., m], d_min, d_max)
    log_n = normal_log_prob(z, mean, log_std)
    return OptionSample(omega, d, log_n[..., :m].sum(-1) - log_det_omega, log_n[..., m] - log_det_d)


class CTCO(SoftActorCritic):
    """The CTCO agent. ``CTCO("point_mass", hz=100, seeds=range(5), beta_h=0.005)``.

    ``predict(obs, state)`` returns ``(action, state)`` one base step at a time, as in
    Stable-Baselines3, and ``predict_option(obs)`` an `Option` (omega, duration, actions);
    ``learn(task_seconds=...)`` trains; ``save``/``load`` as in Stable-Baselines3. See
    `CTCOConfig` for the settings.
    """

    name = "ctco"
    config_class = CTCOConfig
    config: CTCOConfig
    temperature_names = ("omega", "d")
    acting_settings = ("interrupt_every", "interrupt_margin")

    @classmethod
    def acting_config(
        cls, saved: dict[str, Any], settings: dict[str, Any] | None
    ) -> dict[str, Any]:
        """As `Agent.acting_config`; turning the checks off (``interrupt_every=None``) drops
        a saved margin unless one is given."""
        config = super().acting_config(saved, settings)
        if config.get("interrupt_every") is None and "interrupt_margin" not in (settings or {}):
            config["interrupt_margin"] = 0.0
        return config

    def build_networks(self) -> None:
        self.actor_net = self.encoded(GaussianHeads(self.config.hidden, self.omega_dim + 1))
        self.critic_net = self.encoded(TwinQ(self.config.hidden))

    @property
    def action_dim(self) -> int:
        return int(self.action_low.size)

    @property
    def omega_dim(self) -> int:
        return self.action_dim * self.config.n_rbf

    def __init__(self, env: Any, seed: int = 0, **kwargs: Any) -> None:
        super().__init__(env, seed, **kwargs)
        self.rate_meter = RateMeter(self.population)
        self._check_interval_fits()
        target = self.config.target_decision_rate
        if target is not None and target > 1.0 / self.dt * (1 + 1e-9):
            raise ValueError(
                f"target_decision_rate={target:g} is above the base rate of {1.0 / self.dt:g} Hz: "
                "an agent decides at most once per base step"
            )
        fewest = self.fewest_decisions_per_second = self._fewest_decisions_per_second()
        self.largest_rate_error = np.inf if target is None else largest_error(target, fewest)
        """The dual step's bound on ``|log(r / r*)|`` (`largest_error`)."""
        self.short_episodes = ShortEpisodes(self.population, self._longest_option(), target or 0)
        if target is not None and target <= fewest * (1 + 1e-9):
            seconds = getattr(self.envs[0], "episode_seconds", None)
            episodes = f"episodes of {seconds:g} s allow" if seconds else "a policy can make"
            raise ValueError(
                f"target_decision_rate={target:g} is not above {fewest:g} decisions per second, "
                f"the fewest that {episodes} with options of at most d_max = "
                f"{self.config.d_max:g} s: no policy could meet it, and beta_h would grow "
                "without end"
            )

    def _longest_option(self) -> float:
        """d_max in whole base steps (seconds)."""
        return float(np.ceil(self.config.d_max / self.dt - 1e-9) * self.dt)

    def _fewest_decisions_per_second(self) -> float:
        """The rate of a policy that always chooses d_max, over a whole episode where the task
        has a time limit (the longest option's rate where it has none)."""
        longest = self._longest_option()
        seconds = getattr(self.envs[0], "episode_seconds", None)
        if not seconds:
            return float(1.0 / longest)
        return float(np.ceil(seconds / longest - 1e-9) / seconds)

    def episode_extras(self, s: int) -> dict[str, float]:
        if not self.learns_beta_h:
            return {}
        return {"beta_h": float(np.asarray(self.state.beta_h)[s])}

    @property
    def learns_beta_h(self) -> bool:
        return self.config.beta_h == "auto"

    @property
    def penalty(self) -> float:
        return 0.0 if self.learns_beta_h else float(self.config.beta_h)

    def penalty_of(self, state: Any) -> float | jax.Array:
        return state.beta_h if self.learns_beta_h else self.penalty

    def initial_beta_h(self) -> float:
        return self.config.beta_h_init if self.learns_beta_h else self.penalty

    def next_beta_h(
        self, beta_h: jax.Array, batch: dict[str, jax.Array]
    ) -> tuple[jax.Array, dict[str, jax.Array]]:
        """The dual step of `ctco.agents.decision_cost` on the seed's measured decision rate
        (``batch["decision_rate"]``, `batch_extras`)."""
        if not self.learns_beta_h:
            return beta_h, {}
        cfg = self.config
        assert cfg.target_decision_rate is not None
        rate = batch["decision_rate"]
        bound = batch["largest_rate_error"]
        new = dual_step(beta_h, rate, cfg.target_decision_rate, cfg.beta_h_lr, bound)
        return new, {"beta_h": new, "decision_rate": rate}

    def observe(self, seed: int, observation: Any, decision: Decision, segment: Any) -> None:
        super().observe(seed, observation, decision, segment)
        if self.learns_beta_h:  # the only reader of the measured rate
            executed = segment.steps * self.dt
            self.rate_meter.add(seed, executed)
            told = self.short_episodes.add(seed, executed, segment.episode_over)
            if told:
                warnings.warn(f"CTCO seed {self.seeds[seed]}: {told}", RuntimeWarning, stacklevel=2)

    def batch_extras(self, members: np.ndarray, length: int) -> dict[str, np.ndarray]:
        if not self.learns_beta_h:
            return {}
        rate = self.rate_meter.rate()[members].astype(np.float32)
        shape = (length, len(members))
        return {
            "decision_rate": np.broadcast_to(rate, shape).copy(),
            "largest_rate_error": np.full(shape, self.largest_rate_error, np.float32),
        }

    def state_dict(self, include_replay: bool = True) -> dict[str, Any]:
        return {**super().state_dict(include_replay), "rate_meter": self.rate_meter.state()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        if "rate_meter" in state:  # files written before ctco measured it have none
            self.rate_meter.load_state(state["rate_meter"])

    def target_entropies(self) -> jax.Array:
        return jnp.array([-float(self.omega_dim), -1.0], jnp.float32)

    # --------------------------------------------------------------------------- the policy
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
        s = self._squash(jnp.concatenate([u, v[..., None]], axis=-1), mean, log_std)
        return s.log_p_omega, s.log_p_d

    def q_values(self, critic: Any, obs: jax.Array, omega: jax.Array, d: jax.Array) -> jax.Array:
        """Both critics at (s, omega, d), with omega scaled to [-1, 1] and d to [0, 1]."""
        low, high = self._omega_bounds()
        omega01 = (omega - 0.5 * (high + low)) / (0.5 * (high - low))
        x = jnp.concatenate([omega01, (d / self.config.d_max)[..., None]], axis=-1)
        return cast(jax.Array, self.critic_net.apply(critic, obs, x))

    # --------------------------------------------------------------------------- the learner
    def init_networks(self, key: jax.Array) -> tuple[Any, Any]:
        k_actor, k_critic = jax.random.split(key)
        obs = jnp.zeros((1, self.obs_dim))
        actor = self.actor_net.init(k_actor, obs)
        critic = self.critic_net.init(k_critic, obs, jnp.zeros((1, self.omega_dim + 1)))
        return actor, critic

    def soft_value(
        self, actor: Any, critic: Any, temperatures: jax.Array, obs: jax.Array, key: jax.Array
    ) -> SoftValue:
        """``min_i Q_i(s, omega, d) - a_omega log p(omega|s) - a_d log p(d|s)``, (omega, d) ~ pi."""
        s = self.sample_option(actor, obs, key)
        q = self.q_values(critic, obs, s.omega, s.d).min(axis=0)
        log_probs = jnp.stack([s.log_p_omega, s.log_p_d])
        value = q - temperatures @ log_probs
        return SoftValue(value, log_probs, {"d": s.d.mean()})

    def q_stored(self, critic: Any, batch: dict[str, jax.Array]) -> jax.Array:
        return self.q_values(critic, batch["obs"], batch["omega"], batch["d"])

    def decision_fields(self) -> Fields:
        return {"omega": ((self.omega_dim,), np.float32), "d": ((), np.float32)}

    # ------------------------------------------------------------------------- the decisions
    def act(self, actor: Any, obs: jax.Array, key: jax.Array, deterministic: bool) -> jax.Array:
        if deterministic:
            mean, log_std = self.heads(actor, obs)
            s = self._squash(mean, mean, log_std)
        else:
            s = self.sample_option(actor, obs, key)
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

    def decision_row(self, decision: Decision) -> dict[str, Any]:
        return {"omega": decision.params[:-1], "d": decision.duration}

    # ------------------------------------------------------------------ options that react
    @property
    def interrupts(self) -> bool:
        return self.config.interrupt_every is not None

    def interruption(self, seed: int, decision: Decision) -> Interruption | None:
        """With ``interrupt_every``: every that many task seconds the running option is ended
        if deciding anew is worth more than continuing by more than the cost of a decision and
        the margin, ``interruption_gain > beta_h + interrupt_margin`` (docs/ctco.md). No
        check before the seed's first update (its critic would be the random initial one),
        nor where the rest of the option would be shorter than ``d_min``."""
        if self.config.interrupt_every is None or self.updates[seed] == 0:
            return None  # before the seed's first update its critic knows nothing
        omega = decision.params[:-1].reshape(self.action_dim, self.config.n_rbf)

        def stop(observation: Any, elapsed_steps: int) -> bool:
            elapsed = elapsed_steps * self.dt
            if elapsed >= decision.duration or decision.duration - elapsed < self.config.d_min:
                return False  # no rest of the option that the critic could value
            gain = self.interruption_gain(seed, observation, omega, decision.duration, elapsed)
            return gain > self.beta_h_of(seed) + self.config.interrupt_margin

        return Interruption(self.check_steps, stop)

    @functools.cached_property
    def check_steps(self) -> int:
        """Base steps between two checks of a running option (``interrupt_every / dt``, a whole
        number by construction: `_check_interval_fits`)."""
        assert self.config.interrupt_every is not None
        return max(1, round(self.config.interrupt_every / self.dt))

    def _check_interval_fits(self) -> None:
        """``interrupt_every`` must be a whole number of base steps, so that the checks fall at
        the same task times at every frequency that allows them."""
        every = self.config.interrupt_every
        if every is None:
            return
        steps = every / self.dt
        if steps < 1.0 - 1e-9 or abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
            hz = 1.0 / self.dt
            raise ValueError(
                f"interrupt_every={every:g} s is not a whole number of base steps at {hz:g} Hz "
                f"(dt = {self.dt:g} s, {steps:.4g} steps): use a multiple of {self.dt:g} s, "
                f"e.g. {max(1, round(steps)) * self.dt:g}"
            )

    def interruption_gain(
        self, seed: int, observation: Any, omega: np.ndarray, duration: float, elapsed: float
    ) -> float:
        """``min_i Q_i(s, pi_mean(s)) - min_i Q_i(s, rest)``: what deciding anew (the policy's
        mean option) is worth over continuing with the rest of ``(omega, duration)`` after
        ``elapsed`` seconds (`remaining_option`), both under seed ``seed``'s critics. Both Q
        values count one decision cost; continuing pays none, hence the comparison with
        beta_h."""
        rest, d_rest = remaining_option(omega, duration, elapsed)
        obs = np.asarray(self.layout.flatten(observation), np.float32)
        gain = self._gain(
            self.state.actor,
            self.state.critic,
            np.int32(seed),
            obs,
            rest.ravel().astype(np.float32),
            np.float32(d_rest),
        )
        return float(gain)

    def beta_h_of(self, seed: int) -> float:
        """The decision cost of seed ``seed`` now (learned or fixed)."""
        if self.learns_beta_h:
            return float(np.asarray(self.state.beta_h)[seed])
        return self.penalty

    @functools.cached_property
    def _gain(self) -> Any:
        def gain(
            actor: Any, critic: Any, s: jax.Array, obs: jax.Array, rest: jax.Array, d: jax.Array
        ) -> jax.Array:
            actor_s, critic_s = (jax.tree.map(lambda x: x[s], p) for p in (actor, critic))
            mean, log_std = self.heads(actor_s, obs[None])
            new = self._squash(mean, mean, log_std)
            q_new = self.q_values(critic_s, obs[None], new.omega, new.d).min(axis=0)
            q_rest = self.q_values(critic_s, obs[None], rest[None], d[None]).min(axis=0)
            return (q_new - q_rest)[0]

        return jax.jit(gain)

    def predict_option(
        self, observation: Any, deterministic: bool = True, seed_index: int = 0
    ) -> Option:
        """The option for one observation: omega, the duration (s) and its base-step actions."""
        decision = self._decide_one(observation, deterministic, seed_index)
        omega = decision.params[:-1].reshape(self.action_dim, self.config.n_rbf)
        return Option(omega, decision.duration, decision.actions)
