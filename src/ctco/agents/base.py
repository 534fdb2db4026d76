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
from typing import Any, ClassVar

import flax.linen as nn
import gymnasium
import jax
import jax.numpy as jnp
import numpy as np
from flax import serialization

from ctco.agents.learner import CHUNKS, PopulationLearner, chunk_size
from ctco.agents.networks import ImageObservation
from ctco.agents.replay import Fields, Replay
from ctco.core.config import make_config
from ctco.core.decision import Decision, Policy
from ctco.core.npz_files import read_npz, write_npz
from ctco.core.observations import ObservationLayout
from ctco.core.random_streams import Purpose, stream
from ctco.core.timing import gamma_step
from ctco.envs import TASKS, make
from ctco.envs.control_task import ControlTask
from ctco.envs.executor import Segment
from ctco.envs.timed_env import as_timed, env_name

EnvLike = ControlTask | gymnasium.Env | str | Callable[[int], Any]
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
        if hz is not None and not isinstance(env, ControlTask):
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

    @abstractmethod
    def observe(
        self, seed: int, observation: np.ndarray, decision: Decision, segment: Segment
    ) -> None:
        """Learns what ``decision`` did on seed ``seed``'s task."""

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
        out, at an ``episode_start`` (or with ``state=None``), and otherwise returns the
        decision's next action. ``n`` stacked observations (a vectorized env's: an array, or a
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
        if running is not None and not start and running.step < running.decision.steps:
            return running
        policy = running.policy if running is not None and not start else None
        if deterministic:
            policy = policy or self.deterministic_policy(seed_index)
            decision = policy.decide(observation)
        else:
            decision = self._decide_one(observation, False, seed_index)
        return RunningDecision(decision, 0, policy)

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
        if (isinstance(first, ControlTask) and first.name in TASKS) or getattr(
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
        meta = {
            "agent": self.name,
            "config": config_to_json(self.config),
            "env": self.env_spec(),
            "seeds": self.seeds,
        }
        arrays = flatten(self.state_dict(include_replay=include_replay))
        return write_npz(path, arrays, meta, keep_previous=False)

    @classmethod
    def load(
        cls, path: str | pathlib.Path, env: EnvLike | None = None, hz: float | None = None
    ) -> Agent:
        """Rebuilds a saved agent; by default on its own task and rate (``hz`` overrides)."""
        meta, arrays = read_saved(path)
        if meta["agent"] != cls.name:
            raise ValueError(f"{path} holds a {meta['agent']!r} agent, not {cls.name!r}")
        spec = meta["env"]
        if env is None:
            rate = spec["hz"] if hz is None else hz

            def env(seed: int) -> ControlTask:
                return make(
                    spec["task"],
                    hz=rate,
                    seed=seed,
                    physics_timestep=spec["physics_timestep"],
                    **spec["options"],
                )

        agent = cls(env, seeds=meta["seeds"], **config_from_json(cls.config_class, meta["config"]))
        agent.load_state_dict(unflatten(arrays))
        return agent


@dataclasses.dataclass(frozen=True)
class RunningDecision:
    """`Agent.predict`'s state: the decision that runs and which of its steps comes next."""

    decision: Decision
    step: int
    policy: Policy | None = None
    """The deterministic policy that made it (it may remember, as DAC's options do)."""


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


class OffPolicyAgent(Agent):
    """Replay, population learner and update budget shared by CTCO, SAC and FiGAR-SAC.

    Subclasses define the replay ``fields``, the single-seed learner ``init_state``, ``act`` and
    ``update_step`` (pure JAX functions), and how parameters become a `Decision`.
    Randomness is counter-based: decision ``i`` of a seed uses ``fold_in(act_key, i)``, update
    ``u`` uses ``fold_in(update_key, u)`` and replay batch ``u``, so a seed's run does not depend
    on the other seeds of its population nor on how its updates are grouped into calls.
    """

    def __init__(self, env: EnvLike, seed: int = 0, **kwargs: Any) -> None:
        super().__init__(env, seed, **kwargs)
        cfg = self.config
        self.build_networks()
        init_keys, self._act_keys, self._predict_keys = population_keys(self.seeds)
        # one compiled program: op by op, the initialisation costs seconds in a new process
        self.state = jax.jit(jax.vmap(self.init_state))(init_keys)
        frames = ("image", "next_image") if self.image_shape else ()
        capacity = cfg.image_replay_size if self.image_shape else cfg.replay_rows(self.dt)
        self.replay = Replay(self.fields(), capacity, self.population, frames=frames)
        self.learner = PopulationLearner(self._update_from_replay)
        self.decisions = np.zeros(self.population, dtype=np.int64)
        self.learning_since = np.full(self.population, np.nan)
        self._predictions = np.zeros(self.population, dtype=np.int64)
        self._act = jax.jit(jax.vmap(self._act_one, in_axes=(0, 0, 0, 0, None)), static_argnums=4)

    # ---------------------------------------------------------------------- subclass interface
    @abstractmethod
    def build_networks(self) -> None:
        """Creates the flax modules (config, task dimensions and bounds are known by now)."""

    @abstractmethod
    def fields(self) -> Fields: ...

    @abstractmethod
    def init_state(self, key: jax.Array) -> Any: ...

    @abstractmethod
    def act(self, state: Any, obs: jax.Array, key: jax.Array, deterministic: bool) -> jax.Array:
        """Decision parameters (a flat vector) for one seed and one observation."""

    @abstractmethod
    def update_step(
        self, state: Any, batch: dict[str, jax.Array]
    ) -> tuple[Any, dict[str, jax.Array]]: ...

    @abstractmethod
    def to_decision(self, params: np.ndarray) -> Decision: ...

    @abstractmethod
    def random_decision(self, rng: np.random.Generator) -> Decision:
        """A warm-up decision, uniformly random."""

    @abstractmethod
    def replay_row(
        self, observation: np.ndarray, decision: Decision, segment: Segment
    ) -> dict[str, Any]: ...

    # ------------------------------------------------------------------ observations with images
    def observation_fields(self, prefix: str = "") -> Fields:
        """Replay fields of an observation: ``obs`` (float32), or with an image ``image``
        (uint8, stored once in the replay's frame ring) and ``obs`` (the rest, float32)."""
        if self.image_shape is None:
            return {f"{prefix}obs": ((self.obs_dim,), np.float32)}
        rest = self.obs_dim - int(np.prod(self.image_shape))
        return {
            f"{prefix}image": (self.image_shape, np.uint8),
            f"{prefix}obs": ((rest,), np.float32),
        }

    def observation_values(self, observation: np.ndarray, prefix: str = "") -> dict[str, Any]:
        """An observation as the replay stores it (see `observation_fields`)."""
        if self.image_shape is None:
            return {f"{prefix}obs": observation}
        pixels = int(np.prod(self.image_shape))
        image = np.rint(observation[:pixels]).reshape(self.image_shape).astype(np.uint8)
        return {f"{prefix}image": image, f"{prefix}obs": observation[pixels:]}

    def encoded(self, network: nn.Module) -> nn.Module:
        """``network`` on the observation, behind an image encoder when there is an image."""
        if self.image_shape is None:
            return network
        channels, layers = self.config.encoder_channels, self.config.encoder_layers
        return ImageObservation(network, self.image_shape, channels, layers)

    def _update_from_replay(
        self, state: Any, batch: dict[str, jax.Array]
    ) -> tuple[Any, dict[str, jax.Array]]:
        """`update_step` on a replay batch, with images put back in front of the observations."""
        if self.image_shape is not None:
            batch = dict(batch)
            for prefix in ("", "next_"):
                image = batch.pop(f"{prefix}image")
                pixels = image.reshape(image.shape[0], -1).astype(jnp.float32)
                batch[f"{prefix}obs"] = jnp.concatenate([pixels, batch[f"{prefix}obs"]], -1)
        return self.update_step(state, batch)

    # -------------------------------------------------------------------------- loop interface
    def _act_one(
        self, state: Any, obs: jax.Array, key: jax.Array, count: jax.Array, deterministic: bool
    ) -> jax.Array:
        return self.act(state, obs, jax.random.fold_in(key, count), deterministic)

    def _policy_params(
        self,
        observations: np.ndarray,
        deterministic: bool,
        keys: jax.Array | None = None,
        counts: np.ndarray | None = None,
        state: Any = None,
    ) -> np.ndarray:
        """Decision parameters of every seed, float64, shape (S, P); by default from the
        training stream (decision ``i`` of a seed uses ``fold_in(act_key, i)``) and the
        learner's current state."""
        obs = jnp.asarray(observations, jnp.float32)
        keys = self._act_keys if keys is None else keys
        counts = self.decisions if counts is None else counts
        state = self.state if state is None else state
        params = self._act(state, obs, keys, jnp.asarray(counts), deterministic)
        return np.asarray(params, dtype=np.float64)

    def sample_decisions(self, observations: np.ndarray) -> list[Decision]:
        params = self._policy_params(observations, False, self._predict_keys, self._predictions)
        self._predictions += 1
        return [self.to_decision(p) for p in params]

    def decide(
        self,
        observations: np.ndarray,
        task_seconds: np.ndarray,
        deciding: np.ndarray,
        state: Any = None,
    ) -> list[Decision | None]:
        """As `Agent.decide`; ``state`` replaces the learner's state (the real-time actor
        decides with the weights the learner last published, see `ctco.training.realtime`)."""
        warm = deciding & (task_seconds < self.config.warmup_seconds)
        learned = deciding & ~warm
        params = self._policy_params(observations, False, state=state) if learned.any() else None
        out: list[Decision | None] = []
        for s in range(self.population):
            if warm[s]:
                rng = stream(self.seeds[s], Purpose.WARMUP_DECISION, int(self.decisions[s]))
                out.append(self.random_decision(rng))
            elif learned[s] and params is not None:
                out.append(self.to_decision(params[s]))
            else:
                out.append(None)
        self.decisions += deciding
        return out

    def decide_deterministic(self, observations: np.ndarray) -> list[Decision]:
        return [self.to_decision(p) for p in self._policy_params(observations, True)]

    def observe(
        self, seed: int, observation: np.ndarray, decision: Decision, segment: Segment
    ) -> None:
        self.replay.add(seed, self.replay_row(observation, decision, segment))

    def updates_owed(self, task_seconds: np.ndarray, until: float = np.inf) -> np.ndarray:
        """``floor(update_rate * (min(t, until) - t_start)) - updates_done`` once learning has
        started.

        Learning starts for a seed at the first call where the warm-up and ``learning_starts``
        (task seconds) are over and its replay holds a batch; ``t_start`` is that task time
        (not capped at ``until``: so a run extended past its budget counts as one started with
        the longer budget).
        """
        first = max(self.config.warmup_seconds, self.config.learning_starts)
        ready = (task_seconds >= first) & (self.replay.size >= self.config.batch_size)
        start = np.isnan(self.learning_since) & ready
        self.learning_since[start] = task_seconds[start]
        since = np.where(np.isnan(self.learning_since), task_seconds, self.learning_since)
        elapsed = np.minimum(task_seconds, until) - since
        target = np.floor(self.config.update_rate * elapsed + 1e-9).astype(np.int64)
        return np.maximum(target - self.updates, 0)

    def waiting_to_learn(self) -> str:
        """What the seeds that have not started learning wait for ("" when all learn)."""
        waiting = np.isnan(self.learning_since)
        if not waiting.any():
            return ""
        cfg = self.config
        rows = int(self.replay.size[waiting].min())
        first = max(cfg.warmup_seconds, cfg.learning_starts)
        after = f" and {first:g} task-s" if first > 0 else ""
        return f"learning waits for {cfg.batch_size} decisions{after} ({rows} so far)"

    def update(self, counts: np.ndarray) -> dict[str, np.ndarray]:
        """Runs ``chunk_size(min owed)`` updates for every seed that owes any, and only those.

        The loop calls it until nothing is owed; taking the chunk from the smallest positive
        debt means no seed runs more updates than it owes.
        """
        counts = np.asarray(counts, dtype=np.int64)
        members = np.flatnonzero(counts > 0)
        if not len(members):
            return {}
        length = chunk_size(int(counts[members].min()))
        batches = self.replay.sample(
            members, self.seeds, self.updates, length, self.config.batch_size
        )
        self.state, metrics = self.learner.update(self.state, batches, members, self.population)
        self.updates[members] += length
        return metrics

    def compile_now(self, max_chunk: int = CHUNKS[0]) -> None:
        """Compiles the acting function and the learner's whole-population programs (one
        per chunk length up to ``max_chunk``) on zero inputs, changing nothing: a real-time
        run does it before its clock starts."""
        self._policy_params(np.zeros((self.population, self.obs_dim)), False)
        shape = (self.population, self.config.batch_size)
        for length in (c for c in CHUNKS if c <= max_chunk):
            batches = {
                name: np.zeros((length, *shape, *array.shape[2:]), array.dtype)
                for name, array in self.replay.data.items()
            }
            for name in self.replay.frame_fields:
                batches[name] = np.zeros((length, *shape, *self.replay.frames.shape[2:]), np.uint8)
            copy = jax.tree.map(jnp.copy, self.state)
            self.learner.update(copy, batches, np.arange(self.population), self.population)

    # ---------------------------------------------------------------------------- checkpoints
    def state_dict(self, include_replay: bool = True) -> dict[str, Any]:
        out: dict[str, Any] = {
            "learner": jax.tree.map(np.asarray, serialization.to_state_dict(self.state)),
            "act_keys": np.asarray(self._act_keys),
            "decisions": self.decisions.copy(),
            "updates": self.updates.copy(),
            "learning_since": self.learning_since.copy(),
        }
        if include_replay:
            out["replay"] = self.replay.state()
        return out

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.state = restore_learner_state(self.state, state["learner"])
        self._act_keys = jnp.asarray(state["act_keys"])
        self.decisions = np.asarray(state["decisions"]).copy()
        self.updates = np.asarray(state["updates"]).copy()
        self.learning_since = np.asarray(state["learning_since"], dtype=np.float64).copy()
        if "replay" in state:
            self.replay.load_state(state["replay"])


# --------------------------------------------------------------------------------- file format
def flatten(tree: Any, prefix: str = "") -> dict[str, np.ndarray]:
    """Nested dicts of arrays -> ``{"a/b/c": array}``."""
    out: dict[str, np.ndarray] = {}
    if isinstance(tree, dict):
        for key, value in tree.items():
            out.update(flatten(value, f"{prefix}{key}/"))
    else:
        out[prefix[:-1]] = np.asarray(tree)
    return out


def unflatten(arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """The inverse of `flatten`."""
    root: dict[str, Any] = {}
    for path, value in arrays.items():
        node = root
        *parents, leaf = path.split("/")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    return root


def restore_learner_state(current: Any, saved: Any) -> Any:
    """``saved`` (nested arrays as ``state_dict`` wrote them) in the structure of ``current``."""
    loaded = fill_like(serialization.to_state_dict(current), flatten(saved))
    return jax.tree.map(jnp.asarray, serialization.from_state_dict(current, loaded))


def fill_like(template: Any, arrays: dict[str, np.ndarray], prefix: str = "") -> Any:
    """``template`` (nested dicts) with every leaf replaced by ``arrays[path]``.

    Unlike `unflatten`, this keeps empty sub-dicts (e.g. optax's empty states), which a flat
    file cannot represent.
    """
    if isinstance(template, dict):
        return {k: fill_like(v, arrays, f"{prefix}{k}/") for k, v in template.items()}
    path = prefix[:-1]
    if path not in arrays:
        raise ValueError(f"the saved state has no entry {path!r}: it was saved by another agent")
    value = arrays[path]
    if np.shape(value) != np.shape(template):
        raise ValueError(
            f"saved {path!r} has shape {np.shape(value)}, expected {np.shape(template)}: "
            "it was saved with other settings or another task"
        )
    return value


def read_saved(path: str | pathlib.Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    path = pathlib.Path(path)
    if not path.exists() and path.with_suffix(".npz").exists():
        path = path.with_suffix(".npz")
    if not path.exists():
        raise ValueError(f"no saved agent at {path}")
    meta, arrays = read_npz(path)
    if any(key.startswith("agent/") for key in arrays):  # a run's checkpoint.npz
        arrays = {k.removeprefix("agent/"): v for k, v in arrays.items() if k.startswith("agent/")}
    if not {"agent", "config", "env", "seeds"} <= set(meta):
        raise ValueError(
            f"{path} is a ctco file but not a saved agent (it says {sorted(meta)}); "
            "load a model.npz or a checkpoint.npz"
        )
    return meta, arrays


def config_to_json(config: Any) -> dict[str, Any]:
    """A config dataclass as JSON-ready values (tuples become lists)."""
    return {
        k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(config).items()
    }


def config_from_json(cls: type, values: dict[str, Any]) -> dict[str, Any]:
    """The inverse of `config_to_json`: keyword arguments for ``cls``."""
    tuples = {f.name for f in dataclasses.fields(cls) if isinstance(f.default, tuple)}
    return {k: tuple(v) if k in tuples else v for k, v in values.items()}
