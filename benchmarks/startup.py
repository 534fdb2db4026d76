"""Start-up time: seconds until a fresh interpreter has run each command (median of a few).

    python benchmarks/startup.py            # prints the table
    python benchmarks/startup.py --write    # also writes it into docs/benchmarks.md

The command line and ``import ctco`` load the task registry only; JAX (the agents) and
dm_control (the tasks' physics) load when a command or a call needs them. The rows show what
each step costs on this machine, in fresh processes, so the operating system's file cache is
warm but nothing is imported yet.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import subprocess
import sys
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--write", action="store_true", help="write into docs/benchmarks.md")
    args = parser.parse_args()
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
