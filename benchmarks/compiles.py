"""How many programs XLA compiles in a run, and what they cost: this code against another commit.

    python benchmarks/compiles.py OLD                        # populations of 8 on point_mass
    python benchmarks/compiles.py OLD NEW --write            # docs/benchmarks.md

Trains each configuration (agent, rate, seeds, task seconds) in a fresh child process with
the compilation cache off, once with ``OLD``'s code (a temporary git worktree) and once with
the working tree's, and counts the programs JAX compiles (its "Finished XLA compilation" log
records) and the seconds they took, next to the run's wall time.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

from _commits import sources

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = [("ctco", 50.0, 8, 120.0), ("figar", 500.0, 8, 40.0), ("sac", 500.0, 1, 40.0)]


def child(agent: str, hz: float, seeds: int, seconds: float) -> None:
    """Trains one configuration and prints the compile count, compile seconds and wall."""
    import logging
    import re
    import time

    import jax

    jax.config.update("jax_log_compiles", True)
    compiles: list[float] = []

    class Count(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            text = record.getMessage()
            found = re.search(r"Finished XLA compilation of .* in ([0-9.e-]+) sec", text)
            if found:
                compiles.append(float(found.group(1)))

    logging.getLogger("jax").addHandler(Count())
    logging.getLogger("jax").setLevel(logging.DEBUG)
    from ctco.agents import AGENTS

    start = time.perf_counter()  # the agent's construction compiles too
    model = AGENTS[agent]("point_mass", hz=hz, seeds=list(range(seeds)))
    model.learn(seconds, eval_every=None, checkpoint_every=None, progress=False)
    wall = time.perf_counter() - start
    print(json.dumps({"programs": len(compiles), "compile_s": sum(compiles), "wall_s": wall}))


def run(src: Path, config: tuple[str, float, int, float]) -> dict[str, float]:
    env = {**os.environ, "PYTHONPATH": str(src), "CTCO_JAX_CACHE": "0"}
    env.pop("XLA_FLAGS", None)
    args = [sys.executable, __file__, "--child", json.dumps(config)]
    out = subprocess.run(args, env=env, capture_output=True, text=True, cwd="/")
    if out.returncode != 0:
        raise RuntimeError(f"{config} with {src} failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("commit", nargs="?", help="the commit to compare with")
    parser.add_argument("new", nargs="?", help="a commit (default: the working tree)")
    parser.add_argument("--write", action="store_true")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        agent, hz, seeds, seconds = json.loads(args.child)
        child(agent, hz, int(seeds), seconds)
        return
    if args.commit is None:
        parser.error("name the commit to compare with")
    rows = []
    with sources(args.commit, args.new) as (old_src, new_src, _):
        for config in CONFIGS:
            old, new = run(old_src, config), run(new_src or ROOT / "src", config)
            agent, hz, seeds, seconds = config
            rows.append(
                f"| {agent} | {hz:g} Hz | {seeds} | {seconds:g} | {old['programs']} / "
                f"{new['programs']} | {old['compile_s']:.1f} / {new['compile_s']:.1f} | "
                f"{old['wall_s']:.0f} / {new['wall_s']:.0f} |"
            )
            print(rows[-1], flush=True)
    lines = [
        f"Measured {datetime.date.today().isoformat()} on {platform.node()} "
        f"({os.cpu_count()} cores, beside other work; compilation cache off), point_mass, "
        f"commit {args.commit} / {args.new or 'the working tree'}. "
        f"`python benchmarks/compiles.py {args.commit} {args.new or ''}`.",
        "",
        "| agent | rate | seeds | task seconds | programs compiled | compile s | wall s |",
        "|---|---|---:|---:|---:|---:|---:|",
        *rows,
    ]
    from _docs import publish

    publish(lines, "benchmarks.md", "compiles", args.write)


if __name__ == "__main__":
    main()
