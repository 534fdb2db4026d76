"""Start-up time: seconds until a fresh interpreter has run each command (median of a few).

    python benchmarks/startup.py            # prints the table
    python benchmarks/startup.py --write    # also writes it into docs/benchmarks.md
    python benchmarks/startup.py --realtime --write   # the real-time visual reacher's start

The command line and ``import ctco`` load the task registry only; JAX (the agents) and
dm_control (the tasks' physics) load when a command or a call needs them. The rows show what
each step costs on this machine, in fresh processes, so the operating system's file cache is
warm but nothing is imported yet.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import pathlib
import platform
import statistics
import subprocess
import sys
import tempfile
import time

from _docs import publish

ROWS = [
    ("`ctco --help`", ["-m", "ctco.cli", "--help"]),
    ("`import ctco`", ["-c", "import ctco"]),
    (
        "`ctco.make('point_mass')` (dm_control, MuJoCo)",
        ["-c", "import ctco; ctco.make('point_mass')"],
    ),
    ("`ctco.CTCO` (JAX, flax, optax)", ["-c", "import ctco; ctco.CTCO"]),
    (
        "`ctco.CTCO('point_mass', hz=500)` (an agent, its task, compiled programs from the cache)",
        ["-c", "import ctco; ctco.CTCO('point_mass', hz=500)"],
    ),
]


def seconds(arguments: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, *arguments], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


REALTIME = [
    "-m",
    "ctco.cli",
    "train",
    "--task",
    "visual_reacher",
    "--realtime",
    "--minutes",
    "0.05",
]
"""A 3-second real-time run of the visual reacher against the simulated arm, default settings."""


def realtime_start(cache: pathlib.Path, out: pathlib.Path) -> float:
    """Wall seconds from starting `ctco train --realtime` to its first cycle: the process's
    wall time less the paced run's own (``wall_seconds`` of its summary), so the start-up plus
    the few seconds of closing the run (its last checkpoint, the arm process)."""
    env = {**os.environ, "CTCO_JAX_CACHE": str(cache)}
    start = time.perf_counter()
    command = [sys.executable, *REALTIME, "--out", str(out), "--no-progress", "--overwrite"]
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, env=env)
    total = time.perf_counter() - start
    return total - json.loads((out / "summary.json").read_text())["wall_seconds"]


def realtime_rows(repeats: int) -> list[str]:
    with tempfile.TemporaryDirectory() as folder:
        root = pathlib.Path(folder)
        cold = [realtime_start(root / f"cold{i}", root / "run") for i in range(repeats)]
        warm = [realtime_start(root / "cold0", root / "run") for _ in range(repeats)]
    return [
        f"Measured {datetime.date.today()} on {platform.node()} ({os.cpu_count()} cores), "
        f"{repeats} fresh processes each: `ctco train --task visual_reacher --realtime` "
        "(default settings, the simulated arm) from its start to its first cycle, plus closing "
        "the run (seconds):",
        "",
        "| compilation cache | median | min | max |",
        "|---|---:|---:|---:|",
        *(
            f"| {name} | {statistics.median(v):.1f} | {min(v):.1f} | {max(v):.1f} |"
            for name, v in (("cold (an empty cache folder)", cold), ("warm", warm))
        ),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--write", action="store_true", help="write into docs/benchmarks.md")
    parser.add_argument("--realtime", action="store_true", help="the real-time run's start")
    args = parser.parse_args()
    if args.realtime:
        publish(
            realtime_rows(min(args.repeats, 3)), "benchmarks.md", "startup-realtime", args.write
        )
        return
    for _, arguments in ROWS:  # once each, to warm the file cache
        seconds(arguments)
    lines = [
        f"Measured {datetime.date.today()} on {platform.node()} ({os.cpu_count()} cores, "
        f"Python {platform.python_version()}), median of {args.repeats} fresh processes:",
        "",
        "| command | seconds |",
        "|---|---:|",
    ]
    for name, arguments in ROWS:
        median = statistics.median(seconds(arguments) for _ in range(args.repeats))
        lines.append(f"| {name} | {median:.2f} |")
    publish(lines, "benchmarks.md", "startup", args.write)


if __name__ == "__main__":
    main()
