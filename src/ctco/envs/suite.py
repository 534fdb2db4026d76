"""DeepMind Control Suite tasks used by the thesis (5.1.3): built as (physics, task) pairs.

Each builder loads the suite's own physics and task; `ControlTask` then sets the physics
timestep and steps them at the requested frequency. Nothing of dm_control's ``Environment``
(its control step or time limit) is used.
"""

from __future__ import annotations

from typing import Any

from dm_control import suite
from dm_control.mujoco import Physics
from dm_control.rl import control
from dm_control.suite import cheetah
from dm_control.suite import point_mass as dm_point_mass

CHEETAH_SETTLE_SECONDS = 2.0
"""dm_control lets the cheetah settle for 200 physics steps before an episode: 2 s at its native
0.01 s timestep. At a finer timestep 200 steps would be only 0.4 s and the cheetah would start
still falling; we keep the 2 s."""


class SettledCheetah(cheetah.Cheetah):
    """dm_control's ``cheetah/run`` with the settling time kept at 2 s at any physics timestep."""

    def initialize_episode(self, physics: Physics) -> None:
        super().initialize_episode(physics)  # random joint angles, then 200 physics steps
        remaining = round(CHEETAH_SETTLE_SECONDS / physics.timestep()) - 200
        if remaining > 0:
            physics.step(nstep=remaining)
            physics.data.time = 0.0


def load_suite_task(domain: str, task_name: str, random: Any) -> tuple[Physics, control.Task]:
    """Physics and task of a suite task, with the task's random stream ``random``."""
    env = suite.load(domain, task_name, task_kwargs={"random": random})
    return env.physics, env.task


def point_mass(random: Any) -> tuple[Physics, control.Task]:
    """``point_mass/easy``: a planar mass pushed towards a target at the centre."""
    return load_suite_task("point_mass", "easy", random)


DENSE_REACH_RADIUS = 0.3
"""point_mass_dense's reward rate falls linearly from 1 at the target to 0 at this distance (m)."""


class DensePointMass(dm_point_mass.PointMass):
    """``point_mass/easy`` with a dense reward: ``max(0, 1 - distance / 0.3 m)``.

    A sanity task for tests: dm_control's own reward is non-zero only within about 3 cm of
    the target, so learning it takes tens of task-minutes; this one is learned in a few.
    """

    def get_reward(self, physics: Physics) -> float:
        return max(0.0, 1.0 - float(physics.mass_to_target_dist()) / DENSE_REACH_RADIUS)


def point_mass_dense(random: Any) -> tuple[Physics, control.Task]:
    """``point_mass/easy`` physics with the dense reward of `DensePointMass`."""
    physics, _ = load_suite_task("point_mass", "easy", random)
    return physics, DensePointMass(randomize_gains=False, random=random)


def cheetah_run(random: Any) -> tuple[Physics, control.Task]:
    """``cheetah/run``: a planar cheetah rewarded for running forward at 10 m/s."""
    physics, _ = load_suite_task("cheetah", "run", random)
    return physics, SettledCheetah(random=random)


def ball_in_cup(random: Any) -> tuple[Physics, control.Task]:
    """``ball_in_cup/catch``: swing a ball on a string into a cup; reward 1 while inside."""
    return load_suite_task("ball_in_cup", "catch", random)
