"""Base steps per second through ``ctco.make`` next to raw ``mujoco.mj_step`` on the same model.

    python benchmarks/task_speed.py            # prints the table
    python benchmarks/task_speed.py --write    # also writes it into docs/tasks.md

Raw rate: ``mj_step(model, data, nstep)`` in one call, with the same physics timestep and a
constant control, i.e. the physics alone. Wrapper rate: ``env.step(action)`` with precomputed
random actions, i.e. physics + the task's reward and observation + our bookkeeping. At 50 Hz a
base step is 10 physics steps, at 500 Hz one, so the overhead ratio grows with the frequency.
Fast path: ``env.step_open_loop(actions)`` on whole segments (the executor's path for open-loop
options), for segments of 0.5 s (a typical CTCO option) and of one base step (SAC's decisions).
"""

from __future__ import annotations

import argparse
import datetime
import platform
import time

import mujoco
import numpy as np
from _docs import replace_block

import ctco

TASKS = ["point_mass", "cheetah", "ball_in_cup", "point_mass_obstacle"]
RATES = [50, 500]
ROUNDS = 5


def best_of(repeats: int, fn) -> float:
    return min(fn() for _ in range(repeats))


def raw_physics_steps_per_second(env: ctco.ControlTask, steps: int) -> float:
    model = env.physics.model.ptr
    data = mujoco.MjData(model)
    data.qpos[:] = env.physics.data.qpos
    data.ctrl[:] = 0.5 * (env.action_space.low + env.action_space.high)

    def run() -> float:
        start = time.perf_counter()
        mujoco.mj_step(model, data, nstep=steps)
        return time.perf_counter() - start

    return steps / best_of(1, run)


def wrapper_base_steps_per_second(env: ctco.ControlTask, steps: int) -> float:
    rng = np.random.default_rng(0)
    actions = rng.uniform(env.action_space.low, env.action_space.high, (steps, env.action_dim))
    hold_position = env.name == "point_mass_obstacle"  # desired positions within 4 cm execute

    def run() -> float:
        env.reset(seed=0)
        start = time.perf_counter()
        for a in actions:
            if env.step(env.physics.data.qpos[:2] if hold_position else a)[3]:
                env.reset()
        return time.perf_counter() - start

    return steps / best_of(1, run)


def fast_path_base_steps_per_second(env: ctco.ControlTask, steps: int, segment: int) -> float:
    rng = np.random.default_rng(0)
    actions = rng.uniform(env.action_space.low, env.action_space.high, (steps, env.action_dim))

    def run() -> float:
        env.reset(seed=0)
        start = time.perf_counter()
        for i in range(0, steps, segment):
            if env.step_open_loop(actions[i : i + segment])[3]:
                env.reset()
        return time.perf_counter() - start

    return steps / best_of(1, run)


def measure(base_steps: int) -> list[dict[str, float]]:
    rows = []
    for name in TASKS:
        for hz in RATES:
            env = ctco.make(name, hz=hz, seed=0)
            half_second = max(1, round(0.5 / env.dt))
            raw = wrapped = fast = one = 0.0
            for _ in range(ROUNDS):  # interleaved, so that a busy moment hits every path alike
                raw = max(raw, raw_physics_steps_per_second(env, 20000))
                wrapped = max(wrapped, wrapper_base_steps_per_second(env, base_steps))
                if env.has_fast_path:
                    fast = max(fast, fast_path_base_steps_per_second(env, base_steps, half_second))
                    one = max(one, fast_path_base_steps_per_second(env, base_steps // 4, 1))
            if not env.has_fast_path:
                fast = one = float("nan")
            raw_base = raw / env.n_sub_steps
            rows.append(
                {
                    "task": name,
                    "hz": hz,
                    "sub": env.n_sub_steps,
                    "raw_physics": raw,
                    "raw_base": raw_base,
                    "wrapped": wrapped,
                    "ratio": raw_base / wrapped,
                    "realtime": wrapped * env.dt,
                    "fast": fast,
                    "fast_ratio": raw_base / fast,
                    "one": one,
                    "fast_realtime": fast * env.dt,
                }
            )
            print(
                f"{name:<20} {hz:>4} Hz  raw {raw_base:>9.0f} base/s  ctco.make {wrapped:>8.0f} "
                f"base/s  overhead x{raw_base / wrapped:5.2f}  fast path {fast:>8.0f} base/s "
                f"(x{raw_base / fast:5.2f}), one-step segments {one:>8.0f} base/s",
                flush=True,
            )
    return rows


def markdown(rows: list[dict[str, float]]) -> str:
    lines = [
        f"Measured {datetime.date.today().isoformat()} on {platform.node() or 'this machine'}: "
        f"{platform.processor() or platform.machine()}, Python {platform.python_version()}, "
        f"mujoco {mujoco.__version__}; one process, best of {ROUNDS} interleaved rounds. "
        "`python benchmarks/task_speed.py`.",
        "",
        "| task | Hz | physics steps per base step | raw mj_step, base steps/s | "
        "env.step, base steps/s | raw / env.step | fast path, 0.5 s segments, base steps/s "
        "| raw / fast path | fast path, 1-step segments | task s per wall s, step / fast |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        if np.isfinite(r["fast"]):
            fast = f"{r['fast']:,.0f} | {r['fast_ratio']:.2f}x | {r['one']:,.0f}"
            realtime = f"{r['realtime']:,.0f} / {r['fast_realtime']:,.0f}"
        else:
            fast, realtime = "no fast path (state-dependent control) | | ", f"{r['realtime']:,.0f}"
        lines.append(
            f"| {r['task']} | {r['hz']} | {r['sub']} | {r['raw_base']:,.0f} | {r['wrapped']:,.0f} "
            f"| {r['ratio']:.2f}x | {fast} | {realtime} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000, help="base steps per measurement")
    parser.add_argument("--write", action="store_true", help="update docs/tasks.md")
    args = parser.parse_args()
    table = markdown(measure(args.steps))
    print()
    print(table)
    if args.write:
        print(f"\nwrote {replace_block('tasks.md', 'task-speed', table)}")


if __name__ == "__main__":
    main()
