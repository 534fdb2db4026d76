"""The machinery CTCO, SAC and FiGAR-SAC share: decision replay, the population learner and the
update budget in task time (``update_rate`` updates per task second, after a warm-up)."""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
from flax import serialization

from ctco.agents.base import Agent, EnvLike, population_keys
from ctco.agents.learner import (
    BUFFERS,
    MAX_UPDATES_PER_CALL,
    PopulationLearner,
    buffer_length,
    updates_per_call,
)
from ctco.agents.networks import ImageObservation
from ctco.agents.programs import shared_programs
from ctco.agents.replay import Fields, Replay
from ctco.agents.saving import restore_learner_state
from ctco.core.decision import Decision
from ctco.core.random_streams import Purpose, stream
from ctco.envs.executor import Segment


@dataclass(frozen=True)
class Programs:
    """An off-policy agent's jit-compiled functions: initialisation (one program: op by op it
    costs seconds in a new process), acting and the population learner."""

    init: Callable[[jax.Array], Any]
    act: Callable[..., jax.Array]
    learner: PopulationLearner


def _programs(owner: OffPolicyAgent) -> Programs:
    return Programs(
        init=jax.jit(jax.vmap(owner.init_state)),
        act=jax.jit(jax.vmap(owner._act_one, in_axes=(0, 0, 0, 0, None)), static_argnums=4),
        learner=PopulationLearner(owner._update_from_replay),
    )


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
        programs = shared_programs(self, _programs)
        self.learner, self._act = programs.learner, programs.act
        init_keys, self._act_keys, self._predict_keys = population_keys(self.seeds)
        self.state = programs.init(init_keys)
        frames = ("image", "next_image") if self.image_shape else ()
        capacity = cfg.image_replay_size if self.image_shape else cfg.replay_rows(self.dt)
        self.replay = Replay(self.fields(), capacity, self.population, frames=frames)
        self.decisions = np.zeros(self.population, dtype=np.int64)
        self.learning_since = np.full(self.population, np.nan)
        self._predictions = np.zeros(self.population, dtype=np.int64)

    # ---------------------------------------------------------------------- subclass interface
    @abstractmethod
    def build_networks(self) -> None:
        """Creates the flax modules (config, task dimensions and bounds are known by now)."""

    @abstractmethod
    def fields(self) -> Fields: ...

    @abstractmethod
    def init_state(self, key: jax.Array) -> Any: ...

    @abstractmethod
    def act(self, actor: Any, obs: jax.Array, key: jax.Array, deterministic: bool) -> jax.Array:
        """Decision parameters (a flat vector) for one seed and one observation, from the
        actor's parameters alone (a decision passes only them to the compiled call: the whole
        learner state's 75 leaves cost more to hand over than the actor's forward pass)."""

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
        self, actor: Any, obs: jax.Array, key: jax.Array, count: jax.Array, deterministic: bool
    ) -> jax.Array:
        return self.act(actor, obs, jax.random.fold_in(key, count), deterministic)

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
        obs = np.asarray(observations, np.float32)  # numpy into jit: no op-by-op dispatch
        keys = self._act_keys if keys is None else keys
        counts = self.decisions if counts is None else counts
        state = self.state if state is None else state
        params = self._act(state.actor, obs, keys, np.asarray(counts), deterministic)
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
        warmup = self.config.warmup_seconds
        params = None
        out: list[Decision | None] = []
        for s, (decides, seconds) in enumerate(
            zip(deciding.tolist(), task_seconds.tolist(), strict=True)
        ):
            if not decides:
                out.append(None)
            elif seconds < warmup:
                rng = stream(self.seeds[s], Purpose.WARMUP_DECISION, int(self.decisions[s]))
                out.append(self.random_decision(rng))
            else:
                if params is None:  # one policy call for every seed, the first time it is needed
                    params = self._policy_params(observations, False, state=state)
                out.append(self.to_decision(params[s]))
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
        since = self.learning_since
        if np.isnan(since).any():  # some seed has not started (once every seed learns: skipped)
            first = max(self.config.warmup_seconds, self.config.learning_starts)
            ready = (task_seconds >= first) & (self.replay.size >= self.config.batch_size)
            start = np.isnan(since) & ready
            since[start] = task_seconds[start]
            since = np.where(np.isnan(since), task_seconds, since)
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
        """Runs ``updates_per_call(min owed)`` updates for every seed that owes any, and only
        those.

        The loop calls it until nothing is owed; taking the count from the smallest positive
        debt means no seed runs more updates than it owes.
        """
        counts = np.asarray(counts, dtype=np.int64)
        members = np.flatnonzero(counts > 0)
        if not len(members):
            return {}
        length = updates_per_call(int(counts[members].min()))
        batches = self.replay.sample(
            members, self.seeds, self.updates, length, self.config.batch_size
        )
        batches.update(self.batch_extras(members, length))
        self.state, metrics = self.learner.update(self.state, batches, members, self.population)
        self.updates[members] += length
        return metrics

    def batch_extras(self, members: np.ndarray, length: int) -> dict[str, np.ndarray]:
        """Per-seed inputs of ``length`` updates beside the replay's batch, shaped
        ``(length, len(members))`` (CTCO with a learned beta_h: its measured decision rate)."""
        return {}

    def compile_now(self, max_updates: int = MAX_UPDATES_PER_CALL) -> None:
        """Compiles the acting function and the learner's whole-population programs (one
        per buffer that calls of up to ``max_updates`` updates use), changing nothing: a
        real-time run does it before its clock starts. The updates are compiled ahead of time
        from their shapes, not run (one update of the full-size image learner takes minutes on
        a CPU)."""
        self._policy_params(np.zeros((self.population, self.obs_dim)), False)
        shape = (self.population, self.config.batch_size)
        members = np.arange(self.population)
        for length in (b for b in BUFFERS if b <= buffer_length(max_updates)):
            batches: dict[str, Any] = {
                name: jax.ShapeDtypeStruct((length, *shape, *array.shape[2:]), array.dtype)
                for name, array in self.replay.data.items()
            }
            for name in self.replay.frame_fields:
                frame = self.replay.frames.shape[2:]
                batches[name] = jax.ShapeDtypeStruct((length, *shape, *frame), np.uint8)
            batches.update(self.batch_extras(members, length))
            self.learner.compile_all(self.state, batches)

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
