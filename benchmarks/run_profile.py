"""Where a training run's wall time goes, part by part, against the learner's floor.

    python benchmarks/run_profile.py                      # the table, printed
    python benchmarks/run_profile.py --write              # docs/benchmarks.md, block run-profile
    python benchmarks/run_profile.py --only ctco:cheetah:500 --seconds 30

Each configuration (agent, task, rate, seeds) trains in a fresh process with a run folder
(metrics, TensorBoard, one evaluation episode and one checkpoint per ``--seconds`` task seconds:
the default 3 episodes every 300 s, a checkpoint 6 times as often as by default; so
that those parts are in the profile too). After ``--skip`` task seconds of learning (the
warm-up, the first programs' compilation) the clock and every part's counter start; the run
then trains ``--seconds`` more task seconds. Each part is the time spent inside the calls
named below, exclusive of the parts nested in it; compilation (JAX's tracing, lowering and XLA
compilation, from `jax.monitoring`) is taken out of the part that triggered it.

- learner: the compiled update calls (`PopulationLearner.update`, results read back);
- sampling: drawing the replay's batches (`Replay.sample`, `batch_extras`);
- acting: the policy's decisions (`Agent.decide`);
- executor: running decisions in the task (`ctco.envs.executor.execute`: physics, reward);
- replay store: `Agent.observe`;
- logging: `RunLogger` (csv, TensorBoard), the progress bar;
- evaluation, checkpoints: `_Loop._evaluate`, `_Loop._checkpoint`;
- loop: the rest (the schedule, episode tallies, resets).

The floor is the learner's time alone: a run "at the learner's floor" spends no time on
anything else, so wall / learner is the overhead factor. The learner's own calls run 1-64
updates (what the seeds owe after each decision); "floor" is the time the run's updates take in
calls of 64 for every seed, measured in the same process after the run, so wall / floor also
counts what small calls cost (the speed issue's goal: <= 1.15).
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import json
import os
import platform
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
from _commits import sources

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = [
    (agent, task, hz, 1)
    for agent in ("ctco", "sac", "figar")
    for task in ("point_mass", "cheetah")
    for hz in (50.0, 500.0)
] + [("figar", "point_mass", 500.0, 4), ("ctco", "point_mass", 500.0, 4)]
PARTS = (
    "learner",
    "sampling",
    "acting",
    "executor",
    "replay store",
    "logging",
    "evaluation",
    "checkpoints",
    "compilation",
    "loop",
)


class Profile:
    """Exclusive seconds per part: a stack of open parts, each charged its own time only."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.stack: list[list[Any]] = []  # [part, start, seconds of nested parts]
        self.counting = False

    def wrap(self, owner: Any, name: str, part: str) -> None:
        inner = getattr(owner, name)

        def timed(*args: Any, **kwargs: Any) -> Any:
            self.stack.append([part, time.perf_counter(), 0.0])
            try:
                return inner(*args, **kwargs)
            finally:
                _, start, nested = self.stack.pop()
                spent = time.perf_counter() - start
                self.charge(part, spent - nested)
                if self.stack:
                    self.stack[-1][2] += spent

        setattr(owner, name, timed)

    def charge(self, part: str, seconds: float) -> None:
        if self.counting:
            self.seconds[part] += seconds

    def compiled(self, event: str, seconds: float, **_: Any) -> None:
        if not event.startswith("/jax/core/compile/"):
            return
        self.charge("compilation", seconds)
        if self.stack:  # taken out of the part that triggered it
            self.charge(self.stack[-1][0], -seconds)

    def start(self) -> None:
        self.seconds.clear()
        self.counting = True


def child(agent_name: str, task: str, hz: float, seeds: int, skip: float, seconds: float) -> None:
    import tempfile

    import jax

    from ctco.agents import AGENTS
    from ctco.agents.learner import PopulationLearner
    from ctco.agents.replay import Replay
    from ctco.training import logger, loop, progress_bar

    profile = Profile()
    jax.monitoring.register_event_duration_secs_listener(profile.compiled)
    profile.wrap(PopulationLearner, "update", "learner")
    profile.wrap(Replay, "sample", "sampling")
    profile.wrap(loop, "execute", "executor")
    profile.wrap(loop._Loop, "_evaluate", "evaluation")
    profile.wrap(loop._Loop, "_checkpoint", "checkpoints")
    for method in ("updates", "episode", "evaluation", "flush"):
        profile.wrap(logger.RunLogger, method, "logging")
    profile.wrap(progress_bar.ProgressBar, "update", "logging")
    cls = AGENTS[agent_name]
    for method, part in (("decide", "acting"), ("observe", "replay store")):
        profile.wrap(cls, method, part)
    if hasattr(cls, "batch_extras"):
        profile.wrap(cls, "batch_extras", "sampling")

    model = cls(task, hz=hz, seeds=list(range(seeds)))
    marks: dict[str, float] = {}
    reached = dict.fromkeys(model.seeds, 0.0)

    def callback(event: dict[str, Any]) -> bool:
        if event["kind"] != "decision":
            return True
        reached[event["row"]["seed"]] = event["row"]["task_seconds"]
        seconds_now = min(reached.values())
        learning = model.learning_since
        if "start" not in marks and not any(t != t for t in learning):  # every seed learns
            if seconds_now >= max(learning) + skip:
                profile.start()
                marks.update(start=time.perf_counter(), at=seconds_now, updates=model.updates.sum())
        elif "start" in marks and seconds_now >= marks["at"] + seconds:
            profile.counting = False
            marks.update(wall=time.perf_counter() - marks["start"])
            marks.update(updates=model.updates.sum() - marks["updates"])
            return False
        return True

    with tempfile.TemporaryDirectory() as folder:
        model.learn(
            1e6,
            run_dir=Path(folder) / "run",
            eval_every=seconds,
            eval_episodes=1,
            checkpoint_every=seconds,
            progress=False,
            callback=callback,
        )
    wall = marks["wall"]
    profile.seconds["loop"] += wall - sum(profile.seconds.values())
    result = {"wall": wall, "updates": int(marks["updates"]), "parts": profile.seconds}
    print(json.dumps({**result, "floor_rate": floor_rate(model)}))


def floor_rate(model: Any, calls: int = 4) -> float:
    """Seed-updates per second of the learner alone, in chunks of 64 for every seed, in the
    same process right after the run (the rate a run at the learner's floor would reach)."""
    owed = np.full(model.population, 64)
    model.update(owed)  # compiles the whole-population program if the run never met it
    start = time.perf_counter()
    for _ in range(calls):
        model.update(owed)
    return calls * int(owed.sum()) / (time.perf_counter() - start)


def measure(
    config: tuple[str, str, float, int], skip: float, seconds: float, src: Path
) -> dict[str, Any]:
    xla = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"  # as a sweep's
    env = {**os.environ, "PYTHONPATH": str(src), "XLA_FLAGS": xla}
    args = [sys.executable, __file__, "--child", json.dumps([*config, skip, seconds])]
    out = subprocess.run(args, env=env, capture_output=True, text=True, cwd="/")
    if out.returncode != 0:
        raise RuntimeError(f"{config} failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def row(
    config: tuple[str, str, float, int], code: str, seconds: float, result: dict[str, Any]
) -> str:
    agent, task, hz, seeds = config
    wall, parts = result["wall"], result["parts"]
    per_task_s = wall / seconds / seeds
    share = " | ".join(f"{100 * parts.get(p, 0.0) / wall:.0f}" for p in PARTS)
    ratio = wall / max(parts.get("learner", 0.0), 1e-9)
    floor = wall / (result["updates"] / result["floor_rate"])
    return (
        f"| {agent} | {task} | {hz:g} | {seeds} | {code} | {per_task_s:.3f} | "
        f"{result['updates']:,} | {share} | {ratio:.2f}x | {floor:.2f}x |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="task seconds profiled")
    parser.add_argument("--skip", type=float, default=20.0, help="task s of learning skipped")
    parser.add_argument("--only", nargs="*", help="AGENT:TASK:HZ[:SEEDS] configurations")
    parser.add_argument("--note", default="", help="the machine's conditions, for the table")
    parser.add_argument("--before", help="also profile this commit's code, interleaved")
    parser.add_argument("--write", action="store_true")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        agent, task, hz, seeds, skip, seconds = json.loads(args.child)
        child(agent, task, float(hz), int(seeds), float(skip), float(seconds))
        return
    configs = CONFIGS
    if args.only:
        configs = []
        for text in args.only:
            agent, task, hz, *seeds = text.split(":")
            configs.append((agent, task, float(hz), int(seeds[0]) if seeds else 1))
    header = (
        "| agent | task | Hz | seeds | code | wall s per task-s per seed | updates | "
        + " | ".join(f"{p} %" for p in PARTS)
        + " | wall / learner | wall / floor |"
    )
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT
    ).stdout.strip()
    rows = []
    with contextlib.ExitStack() as stack:
        codes = [(commit, ROOT / "src")]
        if args.before:
            old_src, _, _ = stack.enter_context(sources(args.before, None))
            codes.insert(0, (args.before, old_src))
        for config in configs:
            for code, src in codes:
                result = measure(config, args.skip, args.seconds, src)
                rows.append(row(config, code, args.seconds, result))
                print(rows[-1], flush=True)
    lines = [
        f"Measured {datetime.date.today().isoformat()} on {platform.node()} "
        f"({os.cpu_count()} cores{', ' + args.note if args.note else ''}), "
        f"{args.seconds:g} task seconds per seed after {args.skip:g} s of learning. "
        "`python benchmarks/run_profile.py`.",
        "",
        header,
        "|" + "---|" * 5 + "---:|" * (4 + len(PARTS)),
        *rows,
    ]
    from _docs import publish

    publish(lines, "benchmarks.md", "run-profile", args.write)


if __name__ == "__main__":
    main()
