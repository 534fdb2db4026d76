"""How close a one-step agent at 500 Hz can come to the learner's floor: the parts that set it.

    python benchmarks/one_step_bound.py            # the table, printed
    python benchmarks/one_step_bound.py --write    # also into docs/benchmarks.md

The floor is the time of a run's updates in calls of 64. A one-step agent (SAC, FiGAR-SAC) at
500 Hz with 50 updates per task second owes one update every 10 base steps and runs it before
its next decision, so its learner's calls are of one update. Measured in one process, CPU time,
single-threaded XLA, one seed on point_mass at 500 Hz with the default networks and a replay
of random decisions:

- a call of one update against a 64th of a call of 64, alternated ``--repetitions`` times (the
  ratio per alternation): how far above the floor the learner alone is;
- what a base step costs besides learning: one ``env.step``, the policy's compiled call (and
  its JAX dispatch alone: a program of the same arguments that returns the observation), the
  same forward pass of the actor's layers in numpy, and a whole base step of a run with
  ``update_rate=0.001`` (step_overhead.py's measure: the better of two windows of 3,000 steps,
  after 3 task seconds).

From these: the base-step budget that 1.15x of the floor leaves, ``(1.15 - ratio) x floor / 500``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
from _docs import measured_on, publish
from step_overhead import us_per_base_step

import ctco
from ctco.core.jax_cache import SINGLE_THREADED_XLA
from ctco.experiments.speed import cpu_microseconds, filled_agent, policy_call_parts

HZ = 500.0
UPDATE_RATE = 50.0


def call_ratio(agent_name: str, repetitions: int) -> tuple[float, float, list[float]]:
    """ms of a one-update call, ms per update in a call of 64, and the ratio per alternation."""
    model = filled_agent(agent_name, "point_mass", HZ, 1)
    one, many = np.array([1]), np.array([64])
    model.update(one)
    model.update(many)  # both programs compiled and warm
    ones, manys = [], []
    for _ in range(repetitions):
        start = time.process_time()
        for _ in range(64):
            model.update(one)
        ones.append((time.process_time() - start) / 64 * 1e3)
        start = time.process_time()
        model.update(many)
        manys.append((time.process_time() - start) / 64 * 1e3)
    ratios = [a / b for a, b in zip(ones, manys, strict=True)]
    return statistics.median(ones), statistics.median(manys), ratios


def env_step_us() -> float:
    env = ctco.make("point_mass", hz=HZ)
    env.reset(seed=0)
    action = np.zeros(2)

    def step() -> None:
        if env.step(action)[3]:
            env.reset()

    return cpu_microseconds(step)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repetitions", type=int, default=8)
    parser.add_argument("--note", default="", help="the machine's conditions, for the table")
    parser.add_argument("--write", action="store_true", help="update docs/benchmarks.md")
    args = parser.parse_args()
    os.environ.setdefault("XLA_FLAGS", SINGLE_THREADED_XLA)  # read at JAX's first computation
    rows = []
    for name, label in (("sac", "SAC"), ("figar", "FiGAR-SAC")):
        one, per_update, ratios = call_ratio(name, args.repetitions)
        ratio = statistics.median(ratios)
        floor_ms = UPDATE_RATE * per_update
        budget = max(0.0, 1.15 - ratio) * floor_ms / HZ * 1e3
        rows.append(
            f"| {label} | {one:.2f} | {per_update:.2f} | {ratio:.2f}x "
            f"({min(ratios):.2f}-{max(ratios):.2f}) | {floor_ms:.0f} | {budget:.0f} |"
        )
        print(rows[-1], flush=True)
    step = env_step_us()
    policy = policy_call_parts(ctco.SAC("point_mass", hz=HZ, seed=0))
    base = us_per_base_step("sac", "point_mass", HZ, 6.0)
    note = f", {args.note}" if args.note else ""
    lines = [
        measured_on(
            f"{os.cpu_count()} cores{note}; CPU time, one seed on point_mass at 500 Hz, "
            f"{args.repetitions} alternations. `python benchmarks/one_step_bound.py`"
        ),
        "",
        "| agent | one-update call (ms) | per update in a call of 64 (ms) | ratio (median, range) "
        "| floor per task second (ms) | base-step budget at 1.15x (us) |",
        "|---|---:|---:|---:|---:|---:|",
        *rows,
        "",
        "| SAC's base step without learning | us |",
        "|---|---:|",
        f"| `env.step` (point_mass, 500 Hz) | {step:.1f} |",
        f"| the policy's call in a decision | {policy['call']:.1f} |",
        f"| of which JAX's dispatch of its arguments | {policy['dispatch']:.1f} |",
        f"| the actor's layers in numpy | {policy['numpy_forward']:.1f} |",
        f"| a whole base step of a run, `update_rate=0.001` | {base:.0f} |",
    ]
    publish(lines, "benchmarks.md", "one-step-bound", args.write)


if __name__ == "__main__":
    main()
