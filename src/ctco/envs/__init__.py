"""Task registry: ``ctco.make(name, hz=..., seed=..., **options)`` returns a gymnasium env.

Every task runs at any ``hz`` whose base step ``1 / hz`` is a whole multiple of its physics
timestep (0.002 s by default, an option), returns rewards multiplied by ``dt`` and truncates
after the same number of seconds at every frequency.

The registry itself is light: a task's builder (and with it dm_control and MuJoCo) is imported
when the task is first made, so ``ctco --help`` and ``task_names()`` need neither.
"""

from __future__ import annotations

import ctypes.util
import importlib
import logging
import os
import sys


def _choose_gl_backend() -> None:
    """Without a screen, dm_control would pick GLFW (and warn): prefer EGL, then OSMesa (both
    render in software where there is no GPU), else no rendering."""
    if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
        found = [lib for lib in ("EGL", "OSMesa") if ctypes.util.find_library(lib)]
        os.environ["MUJOCO_GL"] = found[0].lower() if found else "disable"


_choose_gl_backend()

# ruff: noqa: E402  (dm_control reads MUJOCO_GL when it is first imported)
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypeGuard

import numpy as np

from ctco.core.timing import check_positive
from ctco.envs.gymnasium_tasks import GYMNASIUM_TASKS

if TYPE_CHECKING:
    from ctco.envs.control_task import ControlTask
    from ctco.envs.open_loop import RewardRate, RewardRates, StateObservation

DEFAULT_PHYSICS_TIMESTEP = 0.002


def _deferred(module: str, name: str) -> Callable[..., Any]:
    """``ctco.envs.<module>.<name>``, imported on its first call."""

    def call(*args: Any, **kwargs: Any) -> Any:
        return getattr(importlib.import_module(f"ctco.envs.{module}"), name)(*args, **kwargs)

    call.__name__ = call.__qualname__ = name
    return call


@dataclass(frozen=True)
class TaskSpec:
    """What the registry knows about a task.

    ``build(random, **options)`` returns a ``(physics, task)`` pair; ``options`` names the extra
    keyword options the builder accepts, with a one-line description each.
    """

    name: str
    summary: str
    native_hz: float
    """The interaction frequency of the original task (dm_control's control step)."""
    episode_seconds: float
    build: Callable[..., Any]
    options: dict[str, str] = field(default_factory=dict)
    rates: Callable[[Any], RewardRates] | None = None
    """Builds the task's vectorized reward for the open-loop fast path; None: no fast path."""
    rate: Callable[[Any], RewardRate] | None = None
    """Builds the task's reward of the current state for `ControlTask.step` (with ``rates``:
    a task with a fast path steps its physics lean too); None: dm_control's ``get_reward``."""
    observation: Callable[[Any], StateObservation] | None = None
    """Builds the task's flat observation of the current state for the lean `ControlTask.step`
    and the fast path; None: dm_control's ``get_observation``, flattened."""


TASKS: dict[str, TaskSpec] = {
    "point_mass": TaskSpec(
        "point_mass",
        "dm_control point_mass/easy: push a planar mass to the target (reward near it only)",
        native_hz=50.0,
        episode_seconds=20.0,
        build=_deferred("suite", "point_mass"),
        rates=_deferred("suite", "point_mass_rates"),
        rate=_deferred("suite", "point_mass_rate"),
        observation=_deferred("suite", "position_velocity_observation"),
    ),
    "point_mass_dense": TaskSpec(
        "point_mass_dense",
        "point_mass with a dense reward, 1 - distance / 0.3 m: a sanity task learned in minutes",
        native_hz=50.0,
        episode_seconds=20.0,
        build=_deferred("suite", "point_mass_dense"),
        rates=_deferred("suite", "point_mass_dense_rates"),
        rate=_deferred("suite", "point_mass_dense_rate"),
        observation=_deferred("suite", "position_velocity_observation"),
    ),
    "cheetah": TaskSpec(
        "cheetah",
        "dm_control cheetah/run: run forward; reward rises linearly to 1 at 10 m/s",
        native_hz=100.0,
        episode_seconds=10.0,
        build=_deferred("suite", "cheetah_run"),
        rates=_deferred("suite", "cheetah_rates"),
        rate=_deferred("suite", "cheetah_rate"),
        observation=_deferred("suite", "cheetah_observation"),
    ),
    "ball_in_cup": TaskSpec(
        "ball_in_cup",
        "dm_control ball_in_cup/catch: swing the ball into the cup; reward 1 while inside",
        native_hz=50.0,
        episode_seconds=20.0,
        build=_deferred("suite", "ball_in_cup"),
        rates=_deferred("suite", "ball_in_cup_rates"),
        rate=_deferred("suite", "ball_in_cup_rate"),
        observation=_deferred("suite", "position_velocity_observation"),
    ),
    "point_mass_obstacle": TaskSpec(
        "point_mass_obstacle",
        "point mass behind a wall; actions are desired positions (PID), sparse goal reward, "
        "a rate of -0.2 for desired positions > 4 cm from the mass",
        native_hz=50.0,
        episode_seconds=20.0,
        build=_deferred("point_mass_obstacle", "point_mass_obstacle"),
        options={"gains": "PID gains (kp, ki, kd); default (10, 0, 1)"},
    ),
    "point_mass_moving": TaskSpec(
        "point_mass_moving",
        "point_mass_dense whose target starts at a random place and jumps to a new one at "
        "random times (4 s apart on average); the target's position is observed",
        native_hz=50.0,
        episode_seconds=20.0,
        build=_deferred("suite", "point_mass_moving"),
        options={
            "jump_every": "mean seconds between the target's jumps (exponential intervals); "
            "inf: it never jumps (default 4)"
        },
    ),
    "visual_reacher": TaskSpec(
        "visual_reacher",
        "Panda-like 7-DoF arm, joint velocities; reward 1 while the red bag is large and central "
        "in the 80x60 wrist image",
        native_hz=25.0,
        episode_seconds=8.0,
        build=_deferred("visual_reacher", "visual_reacher"),
        options={
            "images": "render the wrist image into the observation (default True; False: "
            "no rendering, the reward from the bag's projected outline)",
            "max_speed": "joint speed limit of the action, rad/s (default 0.3)",
            "rho_threshold": "rho at which the reward is 1 (default 0.0125)",
            "fovy": "wrist camera's vertical field of view, degrees (default 58)",
        },
    ),
    "visual_reacher_moving": TaskSpec(
        "visual_reacher_moving",
        "visual_reacher whose bag glides over the table during the episode (0.05 m/s, "
        "bouncing off the edges of its area)",
        native_hz=25.0,
        episode_seconds=8.0,
        build=_deferred("visual_reacher", "visual_reacher_moving"),
        options={
            "bag_speed": "the bag's speed, m/s, in [0, 0.5] (default 0.05; 0: it stays put)",
            "images": "as visual_reacher (default True)",
            "max_speed": "as visual_reacher (default 0.3)",
            "rho_threshold": "as visual_reacher (default 0.0125)",
            "fovy": "as visual_reacher (default 58)",
        },
    ),
}


def task_names() -> list[str]:
    """Names of the registered tasks: ctco's own, then gymnasium's MuJoCo tasks."""
    return list(TASKS) + list(GYMNASIUM_TASKS)


def task_spec(name: str) -> TaskSpec:
    """The registry entry of ``name``, or a ValueError listing the known tasks."""
    if name in GYMNASIUM_TASKS:
        task = GYMNASIUM_TASKS[name]
        return TaskSpec(
            name, task.summary, task.native_hz, task.episode_seconds, _deferred("", name)
        )
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; known tasks: {', '.join(task_names())}")
    return TASKS[name]


def make(
    name: str,
    hz: float | None = None,
    seed: int | None = None,
    *,
    physics_timestep: float = DEFAULT_PHYSICS_TIMESTEP,
    **options: Any,
) -> Any:
    """Creates task ``name`` at interaction frequency ``hz`` (default: the task's native rate).

    Args:
        name: one of ``task_names()``: ctco's tasks (a `ControlTask`) or gymnasium's MuJoCo
            tasks such as ``"HalfCheetah-v5"`` (a `TimedEnv`, see `ctco.envs.gymnasium_tasks`).
        hz: interaction frequency; ``1 / hz`` must be a whole multiple of ``physics_timestep``.
        seed: seed of the task's random stream (start states); ``reset(seed=...)`` reseeds it.
        physics_timestep: MuJoCo timestep in seconds, the same at every frequency.
        **options: task-specific options, see ``ctco tasks``.
    """
    spec = task_spec(name)
    hz = spec.native_hz if hz is None else check_positive("hz", hz)
    check_positive("physics_timestep", physics_timestep)
    if name in GYMNASIUM_TASKS:
        if options:
            raise ValueError(
                f"task {name!r} has no option {sorted(options)[0]!r}; its options: none"
            )
        _check_seed(seed)
        from ctco.envs.gymnasium_tasks import make_gymnasium_task

        return make_gymnasium_task(name, hz, seed, physics_timestep)
    unknown = sorted(set(options) - set(spec.options))
    if unknown:
        allowed = ", ".join(spec.options) or "none"
        raise ValueError(f"task {name!r} has no option {unknown[0]!r}; its options: {allowed}")
    _check_seed(seed)
    from ctco.envs.control_task import ControlTask

    with _quiet_model_compiler():
        physics, task = spec.build(seed, **options)
    return ControlTask(
        name,
        physics,
        task,
        hz=hz,
        episode_seconds=spec.episode_seconds,
        physics_timestep=physics_timestep,
        seed=seed,
        options=options,
        reward_rates=spec.rates(physics) if spec.rates else None,
        reward_rate=spec.rate(physics) if spec.rate else None,
        state_observation=spec.observation(physics) if spec.observation else None,
    )


def _check_seed(seed: Any) -> None:
    if seed is not None and (
        isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not 0 <= seed < 2**32
    ):
        raise ValueError(f"seed must be an integer in [0, 2**32) or None, got {seed!r}")


class _quiet_model_compiler:  # noqa: N801  (used as a context manager)
    """Silences MuJoCo's deprecation notice about dm_control's cheetah model while it loads."""

    def __enter__(self) -> None:
        self._logger = logging.getLogger("absl")
        self._level = self._logger.level
        self._logger.setLevel(logging.ERROR)

    def __exit__(self, *exc: object) -> None:
        self._logger.setLevel(self._level)


__all__ = ["TASKS", "ControlTask", "TaskSpec", "make", "task_names", "task_spec"]


def __getattr__(name: str) -> Any:
    """``ctco.envs.ControlTask`` imports dm_control only when it is asked for."""
    if name == "ControlTask":
        from ctco.envs.control_task import ControlTask

        return ControlTask
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def is_control_task(env: Any) -> TypeGuard[ControlTask]:
    """Whether ``env`` is a `ControlTask`, without importing dm_control to find out (an env
    can only be one if its module was imported): so that the agents and the loop run on a
    machine without MuJoCo, on gymnasium envs of their own (a GPU machine's learner check)."""
    module = sys.modules.get("ctco.envs.control_task")
    return module is not None and isinstance(env, module.ControlTask)


def _register_with_gymnasium() -> None:
    """Makes ``gymnasium.make("ctco/<task>-v0", hz=...)`` work for SB3-style code."""
    import functools

    import gymnasium

    for name in TASKS:
        env_id = f"ctco/{name}-v0"
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id, entry_point=functools.partial(make, name))


_register_with_gymnasium()
