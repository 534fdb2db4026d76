"""Every ctco task and wrapper passes gymnasium's env checker, and SB3's where it is installed."""

import warnings

import gymnasium
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env

import ctco

TASKS = ["point_mass", "cheetah", "ball_in_cup", "point_mass_obstacle", "HalfCheetah-v5"]


def made(name):
    if name in ("visual_reacher", "visual_reacher_moving"):
        return ctco.make(name, images=False, seed=0)
    if name == "visual_reacher (images)":  # a Dict observation: a uint8 image and a vector
        return ctco.make("visual_reacher", seed=0)
    return ctco.make(name, hz=100 if name != "HalfCheetah-v5" else 50, seed=0)


def wrappers():
    yield "TimedEnv(Pendulum-v1)", ctco.TimedEnv(gymnasium.make("Pendulum-v1"))
    yield (
        "TimedEnv(Pendulum-v1, 200 Hz)",
        ctco.TimedEnv(
            gymnasium.make("Pendulum-v1"), dt=0.005, episode_seconds=2.0, reward="scaled"
        ),
    )


MADE = [*TASKS, "visual_reacher", "visual_reacher (images)", "visual_reacher_moving"]
CASES = [(name, lambda name=name: made(name)) for name in MADE] + [
    (name, lambda env=env: env) for name, env in wrappers()
]


BENIGN = (
    "minimum value is -infinity",  # unbounded observations, as in gymnasium's MuJoCo tasks
    "maximum value is infinity",
    "different from the unwrapped version",  # it checks the wrapper, which is the point
    "not rescaled",  # SB3: an action box other than [-1, 1] (point_mass_obstacle, reacher)
    "symmetric and normalized",
    "action space has dtype float64",  # SB3's advice: ctco keeps dm_control's float64 actions
)


def problems(check) -> list[str]:
    """What the checker warns about, less the warnings every MuJoCo task of gymnasium gets."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check()
    return [str(w.message) for w in caught if not any(b in str(w.message) for b in BENIGN)]


@pytest.mark.parametrize(("name", "build"), CASES, ids=[c[0] for c in CASES])
def test_gymnasiums_checker_passes(name, build):
    env = build()
    assert problems(lambda: gymnasium_check_env(env, skip_render_check=True)) == []


@pytest.mark.parametrize(("name", "build"), CASES, ids=[c[0] for c in CASES])
def test_stable_baselines3s_checker_passes(name, build):
    sb3_env_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = build()
    assert problems(lambda: sb3_env_checker.check_env(env, warn=True)) == []
