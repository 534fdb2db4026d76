"""Any gymnasium environment on ctco's protocol: a time step in seconds, rewards as rate x dt.

ctco's agents and loop need of a task what `ControlTask` gives: ``dt`` (seconds per base step),
rewards that are reward rates times ``dt`` (thesis 5.1.3, so that returns mean the same at
every frequency), a time limit in seconds, and a state that a checkpoint can restore.
`TimedEnv` wraps a user's ``gymnasium.Env`` to give the same:

- ``dt`` from the argument, else ``env.dt`` or ``env.unwrapped.dt`` (gymnasium's MuJoCo and
  classic-control tasks define it); without either it refuses, saying what to pass;
- ``reward="rate"`` (default): the env's per-step reward is a rate, as in most tasks written at
  one frequency (Pendulum's cost, HalfCheetah's velocity), and is multiplied by ``dt``;
  ``reward="scaled"``: it is already a rate times ``dt`` and passes through;
- ``episode_seconds``: a time limit in task seconds (truncation; the env's own termination and
  truncation still end an episode, and a truncated one still bootstraps);
- observations pass through as the env gives them: a Box of any shape, or a Dict of Boxes
  with at most one uint8 image (see `ctco.core.observations`);
- ``seed``: the first ``reset()`` uses it, so a run is reproducible without ``reset(seed=)``;
- ``get_state``/``set_state`` for checkpoints: exact for MuJoCo-based envs (the integration
  state) and for envs that keep their state in a numpy array ``unwrapped.state`` (gymnasium's
  classic control), together with the env's random generator; other envs can be trained and
  checkpointed, but a resume refuses them with a clear message.
"""

from __future__ import annotations

import copy
import json
import math
from typing import Any, Literal

import gymnasium
import numpy as np
from numpy.typing import NDArray

from ctco.core.observations import ObservationLayout
from ctco.core.timing import check_positive, whole_steps

Observation = Any
"""What the wrapped env observes (a Box's array or a Dict's dict), passed through as it is."""
RewardKind = Literal["rate", "scaled"]


def find_dt(env: gymnasium.Env) -> float | None:
    """``env.dt`` or ``env.unwrapped.dt``, if either is a positive finite number."""
    for holder in (env, env.unwrapped):
        value = getattr(holder, "dt", None)
        if isinstance(value, int | float | np.floating) and math.isfinite(value) and value > 0:
            return float(value)
    return None


def env_name(env: gymnasium.Env) -> str:
    """The env's registered id, else its class name."""
    spec = getattr(env, "spec", None)
    if spec is not None and getattr(spec, "id", None):
        return str(spec.id)
    return type(env.unwrapped).__name__


class TimedEnv(
    gymnasium.Wrapper[Observation, NDArray[np.float64], Any, Any],
    gymnasium.utils.RecordConstructorArgs,
):
    """A gymnasium env with ctco's protocol (see the module's docstring).

    ``TimedEnv(gymnasium.make("Pendulum-v1"))`` takes Pendulum's own ``dt`` (0.05 s);
    ``TimedEnv(robot_env, dt=0.01, episode_seconds=8.0)`` supplies what an env lacks.
    """

    action_space: gymnasium.spaces.Box  # type: ignore[override]

    def __init__(
        self,
        env: gymnasium.Env,
        dt: float | None = None,
        episode_seconds: float | None = None,
        reward: RewardKind = "rate",
        *,
        seed: int | None = None,
        name: str | None = None,
    ) -> None:
        if not isinstance(env, gymnasium.Env):
            raise TypeError(f"TimedEnv wraps a gymnasium.Env, got {env!r}")
        gymnasium.utils.RecordConstructorArgs.__init__(
            self, dt=dt, episode_seconds=episode_seconds, reward=reward, seed=seed, name=name
        )
        gymnasium.Wrapper.__init__(self, env)
        self.name = name or env_name(env)
        self.dt = check_positive("dt", dt) if dt is not None else _required_dt(env, self.name)
        self.hz = 1.0 / self.dt
        if reward not in ("rate", "scaled"):
            raise ValueError(
                f"reward must be 'rate' (the env's rewards are rates: ctco multiplies them by "
                f"dt) or 'scaled' (already rate x dt), got {reward!r}"
            )
        self.reward_kind: RewardKind = reward
        self.episode_seconds = (
            None if episode_seconds is None else check_positive("episode_seconds", episode_seconds)
        )
        self.episode_steps = (
            None
            if self.episode_seconds is None
            else whole_steps(self.episode_seconds, self.dt, what=f"the episode of {self.name}")
        )
        self.action_space = _bounded_box(env.action_space, self.name)
        self.observation_space = _readable(env.observation_space, self.name)
        self.seed = seed
        self.options: dict[str, Any] = {}
        self.from_registry = False
        """Whether `ctco.make` built it (then ``ctco.make(name, ...)`` builds it again)."""
        self.physics_timestep = _physics_timestep(env)
        self._steps = 0
        self._needs_reset = True
        self._seeded = False

    # ----------------------------------------------------------------------------- gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Observation, dict[str, Any]]:
        if seed is None and not self._seeded:
            seed = self.seed
        self._seeded = True
        obs, info = self.env.reset(seed=seed, options=options)
        self._steps = 0
        self._needs_reset = False
        return obs, {**info, "task_time": 0.0}

    def step(
        self, action: NDArray[np.float64]
    ) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        if self._needs_reset:
            raise RuntimeError(f"{self.name}: call reset() before step() (the episode has ended)")
        obs, reward, terminated, truncated, info = self.env.step(self.check_action(action))
        self._steps += 1
        if self.reward_kind == "rate":
            rate, scaled = float(reward), float(reward) * self.dt
        else:
            rate, scaled = float(reward) / self.dt, float(reward)
        over_time = self.episode_steps is not None and self._steps >= self.episode_steps
        truncated = bool(truncated) or (over_time and not terminated)
        self._needs_reset = bool(terminated) or truncated
        info = {**info, "task_reward": rate, "task_time": self._steps * self.dt}
        return obs, scaled, bool(terminated), truncated, info

    # ---------------------------------------------------------------------------------- helpers
    @property
    def action_dim(self) -> int:
        return int(self.action_space.shape[0])

    @property
    def task_time(self) -> float:
        """Seconds of task time since the episode started."""
        return self._steps * self.dt

    @property
    def has_fast_path(self) -> bool:
        return False

    def copy_for(self, seed: int) -> TimedEnv:
        """A deep copy whose next reset starts the stream of ``seed`` (an evaluation env)."""
        env = copy.deepcopy(self)
        env.seed, env._seeded = seed, False
        return env

    def seed_if_unset(self, seed: int) -> None:
        """Gives the env the population's seed unless it was made with one."""
        if self.seed is None:
            self.seed = seed

    def check_action(self, action: Any) -> NDArray[np.float64]:
        """The action as a float array clipped to the bounds; a clear error for a bad one."""
        return checked_action(self.name, action, self.action_space)

    def get_state(self) -> dict[str, np.ndarray]:
        """What a checkpoint keeps, as arrays: the clock, the random generator of the env and
        the counters of gymnasium's wrappers (in ``meta``, as JSON) and, where it can be read,
        the env's physical state (``meta["restorable"]`` says whether `set_state` can restore
        it)."""
        inner: Any = self.env.unwrapped
        meta: dict[str, Any] = {
            "steps": self._steps,
            "needs_reset": self._needs_reset,
            "seeded": self._seeded,
            "wrappers": {
                f"{i}.{name}": getattr(w, name)
                for i, w in enumerate(_wrappers(self.env))
                for name in _WRAPPER_COUNTERS
                if hasattr(w, name)
            },
        }
        generator = getattr(inner, "_np_random", None)
        if generator is not None:
            meta["random"] = generator.bit_generator.state
        arrays: dict[str, np.ndarray] = {}
        physics = _mujoco_state(inner)
        if physics is not None:
            arrays["physics"] = physics
        elif isinstance(getattr(inner, "state", None), np.ndarray):
            arrays["array_state"] = np.array(inner.state)
        meta["restorable"] = bool(arrays)
        return {"meta": np.array(json.dumps(meta)), **arrays}

    def set_state(self, state: dict[str, Any]) -> None:
        """Restores `get_state`'s state into an env made with the same arguments."""
        meta = json.loads(str(state["meta"]))
        if not meta["restorable"]:
            raise ValueError(
                f"{self.name}: its state cannot be restored (not a MuJoCo env, no numpy "
                "`state` attribute), so a run on it cannot resume from a checkpoint; train it "
                "without resume, or give the env get_state()/set_state() of its own"
            )
        inner: Any = self.env.unwrapped
        self.env.reset(seed=0)  # sets every wrapper's flags; what they count is replaced below
        if "random" in meta:
            inner._np_random.bit_generator.state = meta["random"]
        for i, w in enumerate(_wrappers(self.env)):
            for name in _WRAPPER_COUNTERS:
                if f"{i}.{name}" in meta["wrappers"]:
                    setattr(w, name, meta["wrappers"][f"{i}.{name}"])
        if "physics" in state:
            _set_mujoco_state(inner, np.asarray(state["physics"]))
        else:
            inner.state = np.array(state["array_state"])
        self._steps = int(meta["steps"])
        self._needs_reset = bool(meta["needs_reset"])
        self._seeded = bool(meta["seeded"])

    def __repr__(self) -> str:
        seconds = self.episode_seconds
        limit = "" if seconds is None else f", episode_seconds={seconds:g}"
        return f"TimedEnv({self.name!r}, dt={self.dt:g}{limit}, reward={self.reward_kind!r})"


def checked_action(name: str, action: Any, space: gymnasium.spaces.Box) -> NDArray[np.float64]:
    """``action`` as a float array clipped to the box; a clear error for a wrong shape or a
    value that is not finite (what every ctco task's ``check_action`` does)."""
    a = np.asarray(action, dtype=np.float64)
    if a.shape != space.shape:
        raise ValueError(f"{name}: action must have shape {space.shape}, got {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name}: action must be finite, got {a.tolist()}")
    return np.minimum(np.maximum(a, space.low), space.high)


def as_timed(env: Any, seed: int | None = None) -> Any:
    """A ctco task as it is (`ControlTask`, `TimedEnv`), any other gymnasium env wrapped in a
    `TimedEnv` (which finds its dt or refuses); ``seed`` for the first reset if it has none."""
    from ctco.envs import is_control_task

    if is_control_task(env):
        return env
    if not isinstance(env, TimedEnv):
        if not isinstance(env, gymnasium.Env):
            raise TypeError(
                "env must be a task name (see `ctco tasks`), a gymnasium.Env, or a function "
                f"seed -> env, got {env!r}"
            )
        env = TimedEnv(env)
    if seed is not None:
        env.seed_if_unset(seed)
    return env


_WRAPPER_COUNTERS = ("_elapsed_steps", "_has_reset")
"""What gymnasium's own wrappers count (TimeLimit's steps, OrderEnforcing's reset flag)."""


def _wrappers(env: gymnasium.Env) -> list[gymnasium.Env]:
    """``env`` and every env it wraps, outermost first, down to (not including) the base env."""
    out: list[gymnasium.Env] = []
    while isinstance(env, gymnasium.Wrapper):
        out.append(env)
        env = env.env
    return out


def _required_dt(env: gymnasium.Env, name: str) -> float:
    dt = find_dt(env)
    if dt is None:
        raise ValueError(
            f"{name} does not say its time step (no env.dt or env.unwrapped.dt): wrap it as "
            "ctco.TimedEnv(env, dt=SECONDS_PER_STEP), e.g. dt=0.01 for a 100 Hz control loop"
        )
    return dt


def _bounded_box(space: gymnasium.Space, name: str) -> gymnasium.spaces.Box:
    if not isinstance(space, gymnasium.spaces.Box) or len(space.shape) != 1:
        raise ValueError(
            f"{name}: ctco's agents need a 1-D Box action space (continuous actions), got {space}"
        )
    low, high = np.asarray(space.low, np.float64), np.asarray(space.high, np.float64)
    if not (np.isfinite(low).all() and np.isfinite(high).all() and (low < high).all()):
        raise ValueError(
            f"{name}: ctco's agents squash actions into their box, so its bounds must be finite "
            f"with low < high, got low={low.tolist()}, high={high.tolist()}; wrap the env in "
            "gymnasium.wrappers.RescaleAction or ClipAction first"
        )
    return gymnasium.spaces.Box(low, high, dtype=np.float64)


def _readable(space: gymnasium.Space, name: str) -> gymnasium.Space:
    ObservationLayout.of(space, name)  # refuses, by name, what the agents cannot read
    return space


def _physics_timestep(env: gymnasium.Env) -> float | None:
    model = getattr(env.unwrapped, "model", None)
    opt = getattr(model, "opt", None)
    timestep = getattr(opt, "timestep", None)
    return float(timestep) if timestep is not None else None


def _mujoco_state(inner: Any) -> np.ndarray | None:
    model, data = getattr(inner, "model", None), getattr(inner, "data", None)
    try:
        import mujoco

        if not isinstance(model, mujoco.MjModel) or not isinstance(data, mujoco.MjData):
            return None
    except ImportError:
        return None
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    out = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, out, spec)
    return out


def _set_mujoco_state(inner: Any, physics: np.ndarray) -> None:
    import mujoco

    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    mujoco.mj_setState(inner.model, inner.data, physics, spec)
    mujoco.mj_forward(inner.model, inner.data)
