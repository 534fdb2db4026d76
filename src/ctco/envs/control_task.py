"""A MuJoCo task at any interaction frequency, as a gymnasium environment.

`ControlTask` runs a dm_control ``Task`` on its ``Physics`` directly, without dm_control's
``Environment``: it owns the step count and the time limit. (dm_control's ``Environment``
counts its limit in steps of its construction-time control step and silently restarts the
episode on the step after it; at a changed control step that teleports the body in the
middle of what the learner believes is one episode. See docs/design.md, Calibration.)

Per base step of ``dt`` seconds it does exactly what dm_control does per control step:
``task.before_step``, ``physics.step(n_sub_steps)``, ``task.after_step``, then the reward and
observation of the new state. A task with an open-loop fast path (whose ``before_step`` only
sets the controls and ``after_step`` does nothing) makes the same MuJoCo calls without
dm_control's Python wrappers, and its reward comes from its ``reward_rate``, the same
arithmetic as its ``get_reward`` (`ctco.envs.suite`; tests/test_step_path.py compares both
paths step by step). The physics timestep is fixed per task (0.002 s by default) so
that the interaction frequency is the only thing that changes between 50 and 500 Hz.

Rewards are reward rates times ``dt`` (thesis 5.1.3); ``info["task_reward"]`` holds the rate.
Episodes last ``episode_seconds`` at every frequency and end by truncation.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.rl import control
from dm_control.suite import base as suite_base
from numpy.typing import NDArray

from ctco.core.timing import dt_from_hz, whole_steps
from ctco.envs.open_loop import OpenLoopPhysics, RewardRate, RewardRates, StateObservation
from ctco.envs.timed_env import checked_action

Observation = NDArray[np.float64] | dict[str, NDArray[Any]]
"""A flat vector, or for a task with an image ``{"image": uint8 (H, W, C), "proprio": float32}``."""

IMAGE_KEY, PROPRIO_KEY = "image", "proprio"


def _steps_plainly(task: control.Task) -> bool:
    """Whether the task's ``before_step`` only sets the controls and its ``after_step`` does
    nothing (dm_control's own, without ``visualize_reward``): what the lean `step` skips."""
    kind = type(task)
    return (
        kind.before_step is suite_base.Task.before_step
        and kind.after_step is suite_base.Task.after_step
        and not getattr(task, "visualize_reward", False)
    )


def _may_terminate(task: control.Task) -> bool:
    """Whether the task can end an episode (dm_control's own `get_termination` never does)."""
    return type(task).get_termination is not control.Task.get_termination


def task_observation(task: control.Task, physics: dm_mujoco.Physics) -> Observation:
    """The task's observation dict flattened in its own key order (as dm_control flattens it);
    for a task with an image (``task.image_shape`` set), a gymnasium Dict observation: the
    uint8 image under ``"image"``, every other entry flattened under ``"proprio"`` (float32)."""
    values = dict(task.get_observation(physics))
    if getattr(task, "image_shape", None) is None:
        return np.concatenate([np.asarray(v, dtype=np.float64).ravel() for v in values.values()])
    image = np.asarray(values.pop(IMAGE_KEY), dtype=np.uint8)
    rest = np.concatenate([np.asarray(v, dtype=np.float32).ravel() for v in values.values()])
    return {IMAGE_KEY: image, PROPRIO_KEY: rest}


def space_of(observation: Observation) -> gymnasium.spaces.Space:
    """The space of observations like ``observation`` (unbounded vectors, 0-255 images)."""
    if not isinstance(observation, dict):
        return gymnasium.spaces.Box(-np.inf, np.inf, shape=observation.shape, dtype=np.float64)
    image, rest = observation[IMAGE_KEY], observation[PROPRIO_KEY]
    return gymnasium.spaces.Dict(
        {
            IMAGE_KEY: gymnasium.spaces.Box(0, 255, shape=image.shape, dtype=np.uint8),
            PROPRIO_KEY: gymnasium.spaces.Box(-np.inf, np.inf, shape=rest.shape, dtype=np.float32),
        }
    )


class ControlTask(gymnasium.Env[Observation, NDArray[np.float64]]):
    """A dm_control-style task stepped at ``hz`` with rewards scaled by ``dt``.

    Attributes:
        name: registry name of the task.
        hz: interaction frequency (Hz); ``dt = 1 / hz`` seconds per base step.
        physics_timestep: MuJoCo timestep (seconds); ``dt`` is a whole multiple of it.
        n_sub_steps: physics steps per base step.
        episode_seconds: episode length in task time; ``episode_steps`` in base steps.
        physics, task: the underlying dm_control objects (read them, do not step them).
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012  (gymnasium's convention)
    action_space: gymnasium.spaces.Box  # type: ignore[assignment]

    def __init__(
        self,
        name: str,
        physics: dm_mujoco.Physics,
        task: control.Task,
        *,
        hz: float,
        episode_seconds: float,
        physics_timestep: float,
        seed: int | None = None,
        options: dict[str, Any] | None = None,
        reward_rates: RewardRates | None = None,
        reward_rate: RewardRate | None = None,
        state_observation: StateObservation | None = None,
    ) -> None:
        if reward_rates is not None and _may_terminate(task):
            raise ValueError(
                f"{name}: its task defines get_termination, which the open-loop fast path cannot "
                "check within a sequence; register the task without reward rates"
            )
        self.name = name
        self.options = dict(options or {})
        self.physics = physics
        self.task = task
        self.hz = float(hz)
        self.dt = dt_from_hz(hz)
        self.physics_timestep = float(physics_timestep)
        self.n_sub_steps = _sub_steps(name, self.dt, self.physics_timestep)
        self.episode_seconds = float(episode_seconds)
        self.episode_steps = whole_steps(
            self.episode_seconds, self.dt, what=f"the episode of task {name!r}"
        )
        physics.model.opt.timestep = self.physics_timestep
        if hasattr(task, "control_dt"):  # a task whose guards look one base step ahead
            task.control_dt = self.dt

        spec = task.action_spec(physics)
        self.action_space = gymnasium.spaces.Box(
            low=np.asarray(spec.minimum, dtype=np.float64) * np.ones(spec.shape),
            high=np.asarray(spec.maximum, dtype=np.float64) * np.ones(spec.shape),
            dtype=np.float64,
        )
        self.observation_space = space_of(self._start_episode())  # its shapes only
        self._seed_task(seed)  # so that the first reset() starts where reset(seed=seed) does
        self._steps = 0
        self._needs_reset = True
        self._reward_rates = reward_rates
        self._open_loop = (
            OpenLoopPhysics(physics.model.ptr, physics.data.ptr, self.n_sub_steps)
            if reward_rates is not None
            else None
        )
        self._reward_rate = reward_rate
        self._state_observation = state_observation
        self.lean_step = (
            self._open_loop is not None and reward_rate is not None and _steps_plainly(task)
        )
        """Whether `step` makes MuJoCo's calls itself and uses ``reward_rate`` (set it False
        for dm_control's own path, the reference the tests compare it with)."""

    # ----------------------------------------------------------------------------- gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Observation, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            self._seed_task(seed)
        obs = self._start_episode()
        self._steps = 0
        self._needs_reset = False
        return obs, {"task_time": 0.0}

    def step(
        self, action: NDArray[np.float64]
    ) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        if self._needs_reset:
            raise RuntimeError(f"{self.name}: call reset() before step() (the episode has ended)")
        a = self.check_action(action)
        if self.lean_step:
            return self._lean_step_with(a)
        self.task.before_step(a, self.physics)
        self.physics.step(self.n_sub_steps)
        self.task.after_step(self.physics)
        rate = float(self.task.get_reward(self.physics))
        obs = task_observation(self.task, self.physics)
        self._steps += 1
        discount = self.task.get_termination(self.physics)
        terminated = discount is not None and float(discount) == 0.0
        truncated = not terminated and (self._steps >= self.episode_steps or discount is not None)
        self._needs_reset = terminated or truncated
        info = {"task_reward": rate, "task_time": self._steps * self.dt}
        return obs, rate * self.dt, terminated, truncated, info

    def _lean_step_with(
        self, action: NDArray[np.float64]
    ) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        """`step` of a task with a fast path: one that never terminates (checked at
        construction), whose ``before_step`` sets the controls and ``after_step`` is empty."""
        assert self._open_loop is not None and self._reward_rate is not None
        self._open_loop.step(action)
        rate = self._reward_rate()
        self._steps += 1
        truncated = self._steps >= self.episode_steps
        self._needs_reset = truncated
        info = {"task_reward": rate, "task_time": self._steps * self.dt}
        return self._observation(), rate * self.dt, False, truncated, info

    def _observation(self) -> Observation:
        """The observation now: the task's `StateObservation` where it has one (the same
        numbers), else dm_control's `get_observation` flattened (`task_observation`)."""
        if self._state_observation is not None:
            return self._state_observation()
        return task_observation(self.task, self.physics)

    @property
    def has_fast_path(self) -> bool:
        """Whether `step_open_loop` can run a whole action sequence in one call to MuJoCo."""
        return self._open_loop is not None

    def step_open_loop(
        self, actions: NDArray[np.float64]
    ) -> tuple[Observation, NDArray[np.float64], bool, bool, dict[str, Any]]:
        """Runs one base step per row of ``actions`` (``(k, action_dim)``) in one call to MuJoCo.

        The same as ``k`` calls of `step`, stopping at the end of the episode, but without a
        Python step per base step (see `ctco.envs.open_loop`). Returns the observation after
        the last executed step, the rewards (rates times ``dt``) of each executed step,
        ``terminated``, ``truncated`` and the last step's ``info``. Tasks whose control depends
        on the state within a step (point_mass_obstacle's 4 cm rule) or that can end an episode
        (a `get_termination` of their own: the fast path would not see where) have none.
        """
        if self._open_loop is None or self._reward_rates is None:
            raise NotImplementedError(
                f"{self.name} has no open-loop fast path (its control is decided from the state "
                "at every step, or it can end an episode within a sequence); use step()"
            )
        if self._needs_reset:
            raise RuntimeError(f"{self.name}: call reset() before step() (the episode has ended)")
        a = self.check_actions(actions)
        a = a[: self.episode_steps - self._steps]
        trajectory = self._open_loop.run(a)
        rates = self._reward_rates(trajectory)
        self._steps += a.shape[0]
        truncated = self._steps >= self.episode_steps
        self._needs_reset = truncated
        info = {"task_reward": float(rates[-1]), "task_time": self._steps * self.dt}
        return self._observation(), rates * self.dt, False, truncated, info

    # ---------------------------------------------------------------------------------- helpers
    @property
    def action_dim(self) -> int:
        return int(self.action_space.shape[0])

    @property
    def task_time(self) -> float:
        """Seconds of task time since the episode started."""
        return self._steps * self.dt

    def check_action(self, action: Any) -> NDArray[np.float64]:
        """The action as a float array clipped to the bounds; a clear error for a bad one."""
        return checked_action(self.name, action, self.action_space)

    def check_actions(self, actions: Any) -> NDArray[np.float64]:
        """Rows of actions as a ``(k, action_dim)`` float array clipped to the bounds."""
        a = np.asarray(actions, dtype=np.float64)
        if a.ndim != 2 or a.shape[1:] != self.action_space.shape or a.shape[0] == 0:
            raise ValueError(
                f"{self.name}: actions must have shape (k >= 1, {self.action_dim}), got {a.shape}"
            )
        bad = ~np.isfinite(a).all(axis=1)
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise ValueError(f"{self.name}: action {row} must be finite, got {a[row].tolist()}")
        return np.minimum(np.maximum(a, self.action_space.low), self.action_space.high)

    def get_state(self) -> dict[str, Any]:
        """Everything needed to continue this episode exactly: physics, task randomness, clock."""
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        model, data = self.physics.model.ptr, self.physics.data.ptr
        physics = np.empty(mujoco.mj_stateSize(model, spec))
        mujoco.mj_getState(model, data, physics, spec)
        state = {
            "physics": physics,
            "random": self.task.random.get_state(),
            "steps": self._steps,
            "needs_reset": self._needs_reset,
        }
        if hasattr(self.task, "extra_state"):  # a task's own state beyond the physics
            state["task"] = np.asarray(self.task.extra_state(), dtype=np.float64)
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        """Restores a state from ``get_state`` (of an env made with the same arguments)."""
        model, data = self.physics.model.ptr, self.physics.data.ptr
        mujoco.mj_setState(
            model, data, np.asarray(state["physics"]), mujoco.mjtState.mjSTATE_INTEGRATION
        )
        mujoco.mj_forward(model, data)
        self.task.random.set_state(state["random"])
        if hasattr(self.task, "extra_state"):  # a state saved before the task had one: empty
            self.task.set_extra_state(self.physics, np.asarray(state.get("task", ())))
        self._steps = int(state["steps"])
        self._needs_reset = bool(state["needs_reset"])

    @property
    def episode_measure_names(self) -> tuple[str, ...]:
        """What the task measures of each episode beyond the return (`episode_measures`)."""
        return tuple(getattr(self.task, "EPISODE_MEASURES", ()))

    def episode_measures(self) -> dict[str, float]:
        """The task's own measures of the episode so far (point_mass_moving: the return in the
        second after a jump); empty for most tasks."""
        if not self.episode_measure_names:
            return {}
        return dict(self.task.episode_measures())

    def observation(self) -> Observation:
        """The current observation (as the last reset or step returned it)."""
        return task_observation(self.task, self.physics)

    def _seed_task(self, seed: int | None) -> None:
        self.task.random.seed(seed)

    def _start_episode(self) -> Observation:
        with self.physics.reset_context():
            self.task.initialize_episode(self.physics)
        return task_observation(self.task, self.physics)

    def __repr__(self) -> str:
        return f"ControlTask({self.name!r}, hz={self.hz:g}, seconds={self.episode_seconds:g})"


def _sub_steps(name: str, dt: float, physics_timestep: float) -> int:
    try:
        return whole_steps(dt, physics_timestep, what="the base step")
    except ValueError:
        raise ValueError(
            f"task {name!r}: the base step of {dt:.6g} s (hz={1.0 / dt:g}) is not a whole multiple "
            f"of the physics timestep {physics_timestep:g} s; choose hz = "
            f"{1.0 / physics_timestep:g} / n for a whole number n (e.g. 50, 100, 250, 500 Hz "
            f"for 0.002 s), or pass physics_timestep=..."
        ) from None
