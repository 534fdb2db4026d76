"""What a run costs per base step besides learning: CPU microseconds, this code against another.

    python benchmarks/step_overhead.py --before c501c5e             # the table, printed
    python benchmarks/step_overhead.py --before c501c5e --write     # docs/benchmarks.md

Each configuration (agent, task, rate) trains one seed in a fresh process with
``update_rate=0.001`` (almost no gradient updates), no evaluation and no run folder: what is
left is deciding, executing, storing and the loop's bookkeeping. After 3 task seconds, two
windows of ``--seconds`` task seconds are timed in CPU time (the process's, so that a busy
machine moves it less than wall time) and the better one is kept, divided by the base steps.
With ``--before``, that commit's code (a temporary git worktree) runs each configuration
right before today's, ``--rounds`` times, and the ratio is taken per round.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from _commits import sources

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ["sac:point_mass:500", "sac:cheetah:500", "figar:point_mass:500", "sac:point_mass:50"]


def us_per_base_step(agent_name: str, task: str, hz: float, seconds: float) -> float:
    """CPU microseconds per base step of one seed learning almost nothing
    (``update_rate=0.001``): the better of two windows of ``seconds`` task seconds after 3."""
    import ctco

    agents = {"sac": ctco.SAC, "figar": ctco.FiGAR, "ctco": ctco.CTCO, "dac": ctco.DAC}
    agent = agents[agent_name](task, hz=hz, seed=0, update_rate=0.001)
    agent.learn(3.0, progress=False, eval_every=None)
    best = float("inf")
    for _ in range(2):
        start = time.process_time()
        agent.learn(seconds, progress=False, eval_every=None)  # ``seconds`` more
        best = min(best, time.process_time() - start)
    return best / (seconds * hz) * 1e6


def child(agent_name: str, task: str, hz: float, seconds: float) -> None:
    print(json.dumps({"us_per_step": us_per_base_step(agent_name, task, hz, seconds)}))


def measure(config: str, seconds: float, src: Path) -> float:
    xla = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"  # as a sweep's
    env = {**os.environ, "PYTHONPATH": str(src), "XLA_FLAGS": xla}
    args = [sys.executable, __file__, "--child", json.dumps([config, seconds])]
    out = subprocess.run(args, env=env, capture_output=True, text=True, cwd="/")
    if out.returncode != 0:
        raise RuntimeError(f"{config} failed:\n{out.stderr[-3000:]}")
    return float(json.loads(out.stdout.strip().splitlines()[-1])["us_per_step"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", help="AGENT:TASK:HZ configurations")
    parser.add_argument("--seconds", type=float, default=8.0, help="task seconds per window")
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--before", help="the commit to compare with")
    parser.add_argument("--note", default="", help="the machine's conditions, for the table")
    parser.add_argument("--write", action="store_true")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        config, seconds = json.loads(args.child)
        agent, task, hz = config.split(":")
        child(agent, task, float(hz), float(seconds))
        return
    configs = args.only or CONFIGS
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT
    ).stdout.strip()
    rows = []
    with sources(args.before, None) if args.before else _no_old() as (old_src, _, _):
        for config in configs:
            new, old = [], []
            for _ in range(args.rounds):
                if old_src is not None:
                    old.append(measure(config, args.seconds, old_src))
                new.append(measure(config, args.seconds, ROOT / "src"))
            rows.append(_row(config, old, new))
            print(rows[-1], flush=True)
    from _docs import measured_on, publish

    note = f", {args.note}" if args.note else ""
    lines = [
        measured_on(
            f"{os.cpu_count()} cores{note}; CPU us per base step without learning, best of two "
            f"{args.seconds:g}-task-second windows, {args.rounds} rounds; "
            f"{args.before or '-'} against {commit}. "
            f"`python benchmarks/step_overhead.py --before {args.before}`"
        ),
        "",
        f"| agent | task | Hz | {args.before or 'before'} | {commit} | "
        "after / before per round (median, range) |",
        "|---|---|---:|---:|---:|---:|",
        *rows,
    ]
    publish(lines, "benchmarks.md", "step-overhead", args.write)


def _row(config: str, old: list[float], new: list[float]) -> str:
    agent, task, hz = config.split(":")
    span = lambda values: f"{min(values):.0f}-{max(values):.0f}"  # noqa: E731
    if not old:
        return f"| {agent} | {task} | {hz} | | {span(new)} | |"
    ratios = [n / o for n, o in zip(new, old, strict=True)]
    return (
        f"| {agent} | {task} | {hz} | {span(old)} | {span(new)} | "
        f"{statistics.median(ratios):.2f} ({min(ratios):.2f}-{max(ratios):.2f}) |"
    )


class _no_old:  # noqa: N801  (a context manager standing in for `sources`)
    def __enter__(self) -> tuple[None, None, None]:
        return None, None, None

    def __exit__(self, *exc: object) -> None:
        return None


if __name__ == "__main__":
    main()
