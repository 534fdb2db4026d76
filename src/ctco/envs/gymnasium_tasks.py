"""Gymnasium's MuJoCo tasks at any interaction frequency.

``ctco.make("HalfCheetah-v5", hz=500)`` builds gymnasium's own env with one physics timestep
at every rate (0.002 s by default: it divides 1/50, 1/100, 1/250 and 1/500 s and every native
control step below; the env's own, e.g. HalfCheetah's 0.01 s, does not divide 1/500 s),
``frame_skip = dt / timestep``, the time limit in seconds (the env's ``max_episode_steps`` at
its native rate), and rewards as rates times ``dt`` (`TimedEnv`): gymnasium's MuJoCo rewards
are rates (velocities, per-step health bonuses and control costs that do not scale with the
step). With ``physics_timestep`` the env's own and ``hz`` its native rate, observations equal
gymnasium's env and rewards are its rewards times ``dt``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ctco.core.timing import dt_from_hz, whole_steps


@dataclass(frozen=True)
class GymnasiumTask:
    """A gymnasium MuJoCo task as its registration defines it."""

    timestep: float
    """The model's own physics timestep (seconds)."""
    frame_skip: int
    episode_steps: int
    """``max_episode_steps`` of the registration, at the native rate."""
    summary: str

    @property
    def native_dt(self) -> float:
        return self.timestep * self.frame_skip

    @property
    def native_hz(self) -> float:
        return 1.0 / self.native_dt

    @property
    def episode_seconds(self) -> float:
        return self.episode_steps * self.native_dt


GYMNASIUM_TASKS: dict[str, GymnasiumTask] = {
    "HalfCheetah-v5": GymnasiumTask(0.01, 5, 1000, "gymnasium: run forward, 2-D cheetah"),
    "Hopper-v5": GymnasiumTask(0.002, 4, 1000, "gymnasium: hop forward; ends when unhealthy"),
    "Walker2d-v5": GymnasiumTask(0.002, 4, 1000, "gymnasium: walk forward; ends when unhealthy"),
    "Ant-v5": GymnasiumTask(0.01, 5, 1000, "gymnasium: 3-D quadruped; ends when unhealthy"),
    "Reacher-v5": GymnasiumTask(0.01, 2, 50, "gymnasium: 2-joint arm reaches a target"),
    "InvertedPendulum-v5": GymnasiumTask(
        0.02, 2, 1000, "gymnasium: balance a pole on a cart; ends when it falls"
    ),
}


def make_gymnasium_task(
    name: str, hz: float | None, seed: int | None, physics_timestep: float
) -> Any:
    """Gymnasium's ``name`` at ``hz`` (default: its native rate) on ``physics_timestep``."""
    import gymnasium

    from ctco.envs.timed_env import TimedEnv

    task = GYMNASIUM_TASKS[name]
    dt = task.native_dt if hz is None else dt_from_hz(hz)
    try:
        frame_skip = whole_steps(dt, physics_timestep, what="the base step")
    except ValueError:
        raise ValueError(
            f"task {name!r}: the base step of {dt:.6g} s (hz={1.0 / dt:g}) is not a whole multiple "
            f"of the physics timestep {physics_timestep:g} s; choose hz = "
            f"{1.0 / physics_timestep:g} / n for a whole number n, or pass physics_timestep=..."
        ) from None
    try:
        env: Any = gymnasium.make(name, frame_skip=frame_skip).unwrapped  # no step limit
    except (ImportError, gymnasium.error.DependencyNotInstalled) as error:
        raise ValueError(
            f"task {name!r} needs gymnasium's MuJoCo extra: pip install 'gymnasium[mujoco]' "
            f"({error})"
        ) from None
    env.model.opt.timestep = physics_timestep
    env.metadata = {**env.metadata, "render_fps": round(1.0 / dt)}
    timed = TimedEnv(env, dt=dt, episode_seconds=task.episode_seconds, seed=seed, name=name)
    timed.from_registry = True  # so that agents make its evaluation envs with ctco.make
    return timed
