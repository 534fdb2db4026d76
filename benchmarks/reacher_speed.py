"""Speed of the visual reacher with and without images, and what its calibration achieves.

    python benchmarks/reacher_speed.py            # print
    python benchmarks/reacher_speed.py --write    # docs/tasks.md

At 25, 50 and 100 Hz: base steps per second and wall seconds per 8-second episode under random
commands, with the wrist image in the observation and without it (``images=False``: nothing is
rendered, the reward comes from the bag's projected outline); and the scripted visual servo's
success (first reward within the episode) against random motion's, over ``--episodes``
episodes. Single-threaded, one process.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _docs import measured_on, publish

import ctco
from ctco.envs import visual_reacher as vr


def episode_cost(hz: float, images: bool, episodes: int) -> tuple[float, float]:
    """(base steps per second, wall seconds per episode) under random commands."""
    env = ctco.make("visual_reacher", hz=hz, seed=0, images=images)
    rng = np.random.default_rng(0)
    steps, start = 0, time.perf_counter()
    for episode in range(episodes):
        env.reset(seed=episode)
        over = False
        while not over:
            *_, terminated, truncated, _ = env.step(rng.uniform(-0.3, 0.3, 7))
            steps += 1
            over = terminated or truncated
    wall = time.perf_counter() - start
    return steps / wall, wall / episodes


def first_rewards(hz: float, episodes: int, scripted: bool) -> list[float]:
    """Task seconds to the first reward in each episode (inf: none)."""
    env = ctco.make("visual_reacher", hz=hz, seed=0)
    rng = np.random.default_rng(1)
    firsts = []
    for episode in range(episodes):
        obs, _ = env.reset(seed=1000 + episode)
        servo = vr.VisualServo(env)
        first, step, over = np.inf, 0, False
        while not over:
            action = servo.decide(obs).actions[0] if scripted else rng.uniform(-0.3, 0.3, 7)
            obs, reward, terminated, truncated, _ = env.step(action)
            step += 1
            if reward > 0 and first == np.inf:
                first = step * env.dt
            over = terminated or truncated
        firsts.append(first)
    return firsts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--write", action="store_true")
    args = parser.parse_args()
    lines = [
        measured_on(f"one process, {args.episodes} episodes per cell")
        + " `python benchmarks/reacher_speed.py`.",
        "",
        "| F | steps/s, images | s per 8-s episode, images | steps/s, no images "
        "| s per episode, no images | servo: success, first reward (s) | random: success |",
        "|---:|---:|---:|---:|---:|---|---:|",
    ]
    for hz in (25.0, 50.0, 100.0):
        rate_img, episode_img = episode_cost(hz, True, args.episodes)
        rate, episode = episode_cost(hz, False, args.episodes)
        servo = np.array(first_rewards(hz, args.episodes, scripted=True))
        random = np.array(first_rewards(hz, args.episodes, scripted=False))
        hit = servo[np.isfinite(servo)]
        timing = f"{hit.min():.1f}-{hit.max():.1f}" if hit.size else "-"
        lines.append(
            f"| {hz:g} Hz | {rate_img:,.0f} | {episode_img:.2f} | {rate:,.0f} | {episode:.2f} "
            f"| {hit.size}/{servo.size}, {timing} | {np.isfinite(random).sum()}/{random.size} |"
        )
        print(lines[-1], flush=True)
    publish(lines, "tasks.md", "reacher-speed", args.write)


if __name__ == "__main__":
    main()
