"""What every agent shares: a population of seeds, each with its own task, and the SB3 surface.

An agent is driven by the one training loop (``ctco.training.loop``) through four calls:

- ``decide(observations, task_seconds, deciding)``: a `Decision` for every seed that decides now;
- ``observe(seed_index, observation, decision, segment)``: what the decision did (one replay row);
- ``updates_owed(task_seconds, until)`` and ``update(counts)``: the gradient updates it owes;
- ``state_dict()`` / ``load_state_dict()``: everything a checkpoint needs.

On top of these, the surface users know from Stable-Baselines3: ``learn``, ``predict``,
``save``, ``load``. Off-policy agents (CTCO, SAC, FiGAR) build on `OffPolicyAgent`, which owns
the replay, the population learner and the update budget of ``update_rate`` gradient updates
per second of task time.
"""

from __future__ import annotations

import dataclasses
import pathlib
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any, ClassVar, TypeAlias

import gymnasium
import jax
import jax.numpy as jnp
import numpy as np

from ctco.agents.saving import (  # noqa: F401  (also importable from here, as before)
    config_from_json,
    config_to_json,
    fill_like,
    flatten,
    read_saved,
    restore_learner_state,
    unflatten,
)
from ctco.core.config import make_config, typed_settings
from ctco.core.decision import Decision, Policy
from ctco.core.npz_files import write_npz
from ctco.core.observations import ObservationLayout
from ctco.core.timing import gamma_step
from ctco.envs import TASKS, is_control_task, make
from ctco.envs.executor import Interruption, Segment
from ctco.envs.timed_env import as_timed, env_name

if TYPE_CHECKING:
    from ctco.envs.control_task import ControlTask

EnvLike: TypeAlias = "ControlTask | gymnasium.Env | str | Callable[[int], Any]"
"""A task name (``ctco tasks``), one env (a `ControlTask` or any gymnasium env with a known
time step, see `TimedEnv`), or a function ``seed -> env`` (one env per seed of a population)."""


def population_envs(env: EnvLike, seeds: Sequence[int], hz: float | None) -> list[Any]:
    """One task per seed: from a task name (+ hz), a factory ``seed -> env``, or one env; a
    gymnasium env that is not a ctco task is wrapped in a `TimedEnv` seeded with its seed."""
    if isinstance(env, gymnasium.Env):
        if len(seeds) != 1:
            raise ValueError(
                f"a population of {len(seeds)} seeds needs one env per seed: pass the task "
                "name (e.g. 'point_mass') or a function seed -> env instead of an env"
            )
        if hz is not None and not is_control_task(env):
            raise ValueError(
                f"hz={hz:g} cannot change an env that is already made ({env_name(env)}); "
                "its rate comes from its dt (wrap it as ctco.TimedEnv(env, dt=...))"
            )
        return [as_timed(env, seeds[0])]
    if isinstance(env, str):
        return [make(env, hz=hz, seed=s) for s in seeds]
    if callable(env):
        return [as_timed(env(s), s) for s in seeds]
    raise TypeError(
        "env must be a task name (see `ctco tasks`), a gymnasium.Env, or a function "
        f"seed -> env, got {env!r}"
    )


def population_keys(seeds: Sequence[int]) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Per seed, from ``PRNGKey(seed)``: the key of its initial parameters, the key of its
    decisions and the key of `predict`'s samples (one compiled call, not a dozen small ones)."""
    return _split_population_keys(jnp.asarray(seeds, dtype=jnp.uint32))


@jax.jit
def _split_population_keys(seeds: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    keys = jax.vmap(jax.random.PRNGKey)(seeds)
    init, act = jax.vmap(lambda k: tuple(jax.random.split(k)))(keys)
    predict = jax.vmap(lambda k: jax.random.split(k)[1])(act)
    return init, act, predict


MAX_SEED = 2**32 - 1
"""``PRNGKey`` reads 32 bits of a seed: a larger one would repeat a smaller one's stream."""


def check_seeds(seeds: Sequence[int]) -> list[int]:
    out = [int(s) for s in seeds]
    if not out or any(not 0 <= s <= MAX_SEED for s in out) or len(set(out)) != len(out):
        raise ValueError(f"seeds must be distinct integers in [0, {MAX_SEED}], got {list(seeds)!r}")
    return out


class Agent(ABC):
    """A population of ``len(seeds)`` independent learners, one task each."""

    name: ClassVar[str]
    config_class: ClassVar[type]
    config: Any

    def __init__(
        self,
        env: EnvLike,
        seed: int = 0,
        *,
        seeds: Sequence[int] | None = None,
        hz: float | None = None,
        **config: Any,
    ) -> None:
        self.config = make_config(self.config_class, config)  # validates every field
        self.seeds = check_seeds([seed] if seeds is None else seeds)
        self.envs = population_envs(env, self.seeds, hz)
        self._env_factory: Callable[[int], Any] | None = (
            env if callable(env) and not isinstance(env, gymnasium.Env | str) else None
        )
        first = self.envs[0]
        self.layout = ObservationLayout.of(first.observation_space, first.name)
        """How observations (a Box or a Dict) become the flat vectors the agent reads."""
        for other in self.envs[1:]:
            if (other.name, other.dt, ObservationLayout.of(other.observation_space)) != (
                first.name,
                first.dt,
                self.layout,
            ):
                raise ValueError("every seed of a population must run the same task at one rate")
        self.dt = first.dt
        self.obs_dim = self.layout.size
        self.image_shape: tuple[int, ...] | None = self.layout.image_shape
        """(H, W, C) when the observation has an image (its pixels lead the flat vector)."""
        self.action_low = np.asarray(first.action_space.low, dtype=np.float64)
        self.action_high = np.asarray(first.action_space.high, dtype=np.float64)
        self.updates = np.zeros(self.population, dtype=np.int64)
        """Gradient updates each seed has done."""

    @property
    def population(self) -> int:
        return len(self.seeds)

    @property
    def rho(self) -> float:
        """The discount rate per task second (every agent's configuration has one)."""
        return float(self.config.rho)

    @property
    def gamma_step(self) -> float:
        """The discount of one base step, ``exp(-rho dt)``: `ctco.core.timing.gamma_step`, the
        one place it is computed."""
        return gamma_step(self.dt, self.rho)

    # ------------------------------------------------------------------------- the loop's calls
    @abstractmethod
    def decide(
        self, observations: np.ndarray, task_seconds: np.ndarray, deciding: np.ndarray
    ) -> list[Decision | None]:
        """A decision for each seed ``s`` with ``deciding[s]``; None for the others."""

    @abstractmethod
    def decide_deterministic(self, observations: np.ndarray) -> list[Decision]:
        """The deterministic (evaluation) decision of every seed; consumes no randomness."""

    @abstractmethod
    def sample_decisions(self, observations: np.ndarray) -> list[Decision]:
        """Stochastic decisions of every seed from a stream of their own: sampling them (for
        `predict`) leaves the training run's random streams untouched."""

    @property
    def interrupts(self) -> bool:
        """Whether `interruption` gives checks (then metrics.csv counts the interruptions)."""
        return False

    def interruption(self, seed: int, decision: Decision) -> Interruption | None:
        """The check that may end seed ``seed``'s running ``decision`` early (`execute`'s
        ``check``); None (never, the default of every agent): the decision runs to its end."""
        return None

    @abstractmethod
    def observe(
        self, seed: int, observation: np.ndarray, decision: Decision, segment: Segment
    ) -> None:
        """Learns what ``decision`` did on seed ``seed``'s task."""

    def episode_extras(self, s: int) -> dict[str, float]:
        """Columns of seed index ``s``'s rows in ``metrics.csv`` beyond the loop's own, at the
        end of an episode (CTCO with a learned beta_h: ``beta_h``); none by default."""
        return {}

    @abstractmethod
    def updates_owed(self, task_seconds: np.ndarray, until: float = np.inf) -> np.ndarray:
        """Gradient updates each seed owes at these task times, none for task time past
        ``until`` (the end of the budget)."""

    @abstractmethod
    def update(self, counts: np.ndarray) -> dict[str, np.ndarray]:
        """Runs ``counts[s]`` updates of seed ``s`` (possibly fewer, see `OffPolicyAgent`)."""

    @abstractmethod
    def state_dict(self, include_replay: bool = True) -> dict[str, Any]: ...

    @abstractmethod
    def load_state_dict(self, state: dict[str, Any]) -> None: ...

    def waiting_to_learn(self) -> str:
        """What the seeds that have not started learning wait for, for the progress display
        ("" when every seed learns)."""
        return ""

    # ------------------------------------------------------------------------ the user surface
    def learn(
        self, task_seconds: float, run_dir: str | pathlib.Path | None = None, **kwargs: Any
    ) -> Any:
        """Trains for ``task_seconds`` of task time per seed; see `ctco.training.loop.train`."""
        from ctco.training.loop import train

        return train(self, task_seconds, run_dir=run_dir, **kwargs)

    def predict_option(
        self, observation: Any, deterministic: bool = True, seed_index: int = 0
    ) -> Any:
        """The decision of seed ``seed_index`` for one observation: for CTCO an `Option`
        (omega, duration, actions), for the baselines what their decision is (see each)."""
        return self._decide_one(observation, deterministic, seed_index)

    def observation_batch(self, observation: Any) -> np.ndarray:
        """One observation (a Box's array or a Dict's dict) as every seed's flat row."""
        try:
            flat = self.layout.flatten(observation)
        except (ValueError, TypeError) as error:
            raise ValueError(f"{self.envs[0].name}: {error}") from None
        bad = np.flatnonzero(~np.isfinite(flat))
        if bad.size:
            raise ValueError(
                f"{self.envs[0].name}: the observation must be finite, got {flat[bad[0]]} at "
                f"entry {bad[0]}"
                + (f" ({bad.size} entries are not finite)" if bad.size > 1 else "")
            )
        return np.broadcast_to(flat, (self.population, self.obs_dim))

    def _decide_one(self, observation: Any, deterministic: bool, seed_index: int) -> Decision:
        batch = self.observation_batch(observation)
        if deterministic:
            return self.decide_deterministic(batch)[seed_index]
        return self.sample_decisions(batch)[seed_index]

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = False,
        seed_index: int = 0,
    ) -> tuple[np.ndarray, Any]:
        """Stable-Baselines3's call, one base step at a time: ``(action, state)``.

        For a control loop of one's own at the task's rate. ``state`` carries the running
        decision (a CTCO option's remaining actions): the agent decides anew when it has run
        out, at an ``episode_start`` (or with ``state=None``), or where CTCO's check
        (``interrupt_every``) ends it as in training, and otherwise returns the decision's next
        action. ``n`` stacked observations (a vectorized env's: an array, or a
        dict of arrays, with a leading ``n``) give ``n`` actions, each with its own running
        decision. `predict_option` gives the whole
        decision at once.
        """
        n = self.layout.batch_size(observation)
        batched = n is not None
        rows = (
            self.layout.flatten_batch(observation, n)
            if n is not None
            else self.observation_batch(observation)[:1]
        )
        states = list(state) if batched and state is not None else [state] * len(rows)
        if episode_start is None:
            starts = np.array([s is None for s in states])
        else:
            starts = np.broadcast_to(np.asarray(episode_start, dtype=bool), (len(rows),))
        actions, out = [], []
        for row, running, start in zip(rows, states, starts, strict=True):
            running = self._next_running(row, running, bool(start), deterministic, seed_index)
            actions.append(running.decision.actions[running.step])
            out.append(replace(running, step=running.step + 1))
        if batched:
            return np.stack(actions), out
        return actions[0], out[0]

    def _next_running(
        self,
        observation: np.ndarray,
        running: RunningDecision | None,
        start: bool,
        deterministic: bool,
        seed_index: int,
    ) -> RunningDecision:
        if (
            running is not None
            and not start
            and running.step < running.decision.steps
            and not running.checked_and_ended(observation)
        ):
            return running
        policy = running.policy if running is not None and not start else None
        if deterministic:
            policy = policy or self.deterministic_policy(seed_index)
            decision = policy.decide(observation)
        else:
            decision = self._decide_one(observation, False, seed_index)
        return RunningDecision(decision, 0, policy, self.interruption(seed_index, decision))

    def deterministic_policy(self, seed_index: int) -> Policy:
        """Seed ``seed_index``'s deterministic policy, with ``decide(observation)``."""
        return DeterministicPolicy(self, seed_index)

    def env_spec(self) -> dict[str, Any]:
        env = self.envs[0]
        return {
            "task": env.name,
            "hz": env.hz,
            "physics_timestep": env.physics_timestep,
            "options": env.options,
        }

    def new_env(self, seed: int) -> Any:
        """A fresh env of the agent's task for ``seed`` (evaluations run on their own): from
        the registry for ctco's tasks, from the function the agent was made with for others,
        else a deep copy of its one env."""
        if self._env_factory is not None:
            return as_timed(self._env_factory(seed), seed)
        first = self.envs[0]
        if (is_control_task(first) and first.name in TASKS) or getattr(
            first, "from_registry", False
        ):
            spec = self.env_spec()
            return make(
                spec["task"],
                hz=spec["hz"],
                seed=seed,
                physics_timestep=spec["physics_timestep"],
                **spec["options"],
            )
        try:
            return first.copy_for(seed)
        except Exception as error:
            raise ValueError(
                f"evaluations need an env of their own and {first.name} cannot be copied "
                f"({error}); make the agent with a function seed -> env, or pass "
                "eval_every=None"
            ) from None

    def save(self, path: str | pathlib.Path, include_replay: bool = False) -> pathlib.Path:
        """Writes config, task, seeds and learned state to one ``.npz`` file."""
        path = pathlib.Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = flatten(self.state_dict(include_replay=include_replay))
        return write_npz(path, arrays, self.identity(), keep_previous=False)

    def identity(self) -> dict[str, Any]:
        """What a saved file says of the agent: its name, config, task and seeds."""
        return {
            "agent": self.name,
            "config": config_to_json(self.config),
            "env": self.env_spec(),
            "seeds": self.seeds,
        }

    acting_settings: tuple[str, ...] = ()
    """Settings that change how a trained agent acts but not what it learned (no network
    shape): `load` may override them (CTCO: ``interrupt_every``, ``interrupt_margin``)."""

    @classmethod
    def acting_config(
        cls, saved: dict[str, Any], settings: dict[str, Any] | None
    ) -> dict[str, Any]:
        """The saved settings with ``settings`` (only `acting_settings`) in their place."""
        given = typed_settings(cls.config_class, settings or {})
        for key in given:
            if key not in cls.acting_settings:
                allowed = ", ".join(cls.acting_settings) or "none"
                raise ValueError(
                    f"{cls.name}: a loaded agent's {key!r} cannot change (its networks learned "
                    f"with it); the settings that may: {allowed}"
                )
        return {**saved, **given}

    @classmethod
    def load(
        cls,
        path: str | pathlib.Path,
        env: EnvLike | None = None,
        hz: float | None = None,
        options: dict[str, Any] | None = None,
        settings: dict[str, Any] | None = None,
    ) -> Agent:
        """Rebuilds a saved agent; by default on its own task and rate (``hz`` overrides,
        ``options`` overrides task options, e.g. ``{"jump_every": 4.0}``; ``settings`` those
        of `acting_settings`)."""
        meta, arrays = read_saved(path)
        if meta["agent"] != cls.name:
            raise ValueError(f"{path} holds a {meta['agent']!r} agent, not {cls.name!r}")
        spec = meta["env"]
        if env is not None and (hz is not None or options):
            raise ValueError("load: give env, or hz and options for the saved task, not both")
        if env is None:
            env = _saved_task(spec, hz, options or {})
        config = cls.acting_config(config_from_json(cls.config_class, meta["config"]), settings)
        agent = cls(env, seeds=meta["seeds"], **config)
        agent.load_state_dict(unflatten(arrays))
        return agent


def _saved_task(
    spec: dict[str, Any], hz: float | None, options: dict[str, Any]
) -> Callable[[int], ControlTask]:
    """The env builder of a saved agent's task, at another rate or with other task options
    only where those keep its observations and actions (the networks' shapes)."""
    rate = spec["hz"] if hz is None else hz

    def build(seed: int, **changed: Any) -> ControlTask:
        return make(
            spec["task"],
            hz=rate,
            seed=seed,
            physics_timestep=spec["physics_timestep"],
            **{**spec["options"], **changed},
        )

    if options:
        saved, changed = build(0), build(0, **options)
        same = (saved.observation_space, saved.action_space) == (
            changed.observation_space,
            changed.action_space,
        )
        if not same:
            raise ValueError(
                f"load: the task options {options} change {spec['task']}'s observations or "
                "actions, which the saved networks were built for"
            )
    return lambda seed: build(seed, **options)


@dataclasses.dataclass(frozen=True)
class RunningDecision:
    """`Agent.predict`'s state: the decision that runs and which of its steps comes next."""

    decision: Decision
    step: int
    policy: Policy | None = None
    """The deterministic policy that made it (it may remember, as DAC's options do)."""
    check: Interruption | None = None
    """The agent's check on it (CTCO's ``interrupt_every``), as the executor asks it."""

    def checked_and_ended(self, observation: Any) -> bool:
        """Whether a check is due after the steps run so far and ends the decision."""
        check = self.check
        return (
            check is not None
            and 0 < self.step < self.decision.steps
            and self.step % check.every_steps == 0
            and check.stop(observation, self.step)
        )


class DeterministicPolicy:
    """The deterministic policy of one seed of a population (a `ctco.core.decision.Policy`)."""

    def __init__(self, agent: Agent, index: int) -> None:
        self.agent = agent
        self.index = index

    def reset(self) -> None:
        """No memory: nothing to forget."""

    def decide(self, observation: Any) -> Decision:
        return self.agent.decide_deterministic(self.agent.observation_batch(observation))[
            self.index
        ]

    def interruption(self, decision: Decision) -> Interruption | None:
        return self.agent.interruption(self.index, decision)


def __getattr__(name: str) -> Any:
    if name == "OffPolicyAgent":  # it lived here until 2026-12; now in `ctco.agents.off_policy`
        from ctco.agents.off_policy import OffPolicyAgent

        return OffPolicyAgent
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
