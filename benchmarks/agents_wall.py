"""Wall time per task-minute of every agent at 50 and 500 Hz, one seed, default settings.

    python benchmarks/agents_wall.py             # point_mass, 30 task seconds of learning each
    python benchmarks/agents_wall.py --write     # docs/results.md
    python benchmarks/agents_wall.py --task HalfCheetah-v5 --agents ctco sac --page your_task.md

Measured from the first decision after learning has started (DAC: after its first rollout)
until ``--seconds`` of task time later, one agent after the other in this process, with
single-threaded XLA: the cost of one seed on one core, the setting of the sweeps.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform

os.environ.setdefault(
    "XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
)

from _docs import publish, require_blocks

from ctco.core.jax_cache import enable_compilation_cache
from ctco.experiments.speed import ctco_wall_per_task_minute

AGENTS = ("ctco", "sac", "figar", "dac")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="point_mass")
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--agents", nargs="+", default=list(AGENTS), choices=AGENTS)
    parser.add_argument("--page", default="results.md", help="the docs page to --write")
    parser.add_argument("--write", action="store_true")
    args = parser.parse_args()
    block = "agents-wall" if args.task == "point_mass" else f"agents-wall-{args.task}"
    if args.write:
        require_blocks(args.page, [block])
    enable_compilation_cache()
    lines = [
        f"Measured {datetime.date.today().isoformat()} on {platform.node()} "
        f"({platform.machine()}), one seed, default settings, single-threaded XLA, over "
        f"{args.seconds:g} task seconds once learning runs, on {args.task}. "
        f"`python benchmarks/agents_wall.py --task {args.task}`.",
        "",
        "| agent | wall s per task-minute, 50 Hz | 500 Hz | 500 Hz / 50 Hz |",
        "|---|---:|---:|---:|",
    ]
    for agent in args.agents:
        low, high = (
            ctco_wall_per_task_minute(agent, hz, args.seconds, args.task, settings={})
            for hz in (50.0, 500.0)
        )
        lines.append(f"| {agent} | {low:.1f} | {high:.1f} | {high / low:.2f}x |")
        print(lines[-1], flush=True)
    publish(lines, args.page, block, args.write)


if __name__ == "__main__":
    main()
