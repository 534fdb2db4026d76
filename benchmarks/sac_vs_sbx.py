"""ctco's SAC against SBX's, interleaved: gradient updates per second, median of repetitions.

    python benchmarks/sac_vs_sbx.py                 # the table, printed
    python benchmarks/sac_vs_sbx.py --write         # docs/benchmarks.md, block sac-vs-sbx

The same algorithm, networks (256x256 actor and twin critics) and batch (256) on a replay of
random cheetah transitions, in one process with single-threaded XLA (as a sweep's runs). Per
call of ``n`` updates: ctco's agent ``update`` with ``n`` owed (replay sampling included), SBX's
``model.train(gradient_steps=n)`` (its own sampling included). ``n = 64`` is a learner that
catches up a debt in one call (SBX's compiled loop over gradient steps against ctco's scan);
``n = 1`` is what a run at 500 Hz with 50 updates per task second does between decisions. The
two alternate within each repetition, so that the machine's noise falls on both alike; the
ratio is taken per repetition and its median is reported.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics

from ctco.core.jax_cache import SINGLE_THREADED_XLA

os.environ.setdefault("XLA_FLAGS", SINGLE_THREADED_XLA)  # before JAX starts

from ctco.experiments.speed import (
    WALL_TASK,
    ctco_updates_per_second,
    filled_agent,
    filled_library_sac,
    library_train_rate,
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repetitions", type=int, default=5)
    parser.add_argument("--updates", type=int, default=256, help="updates per measurement")
    parser.add_argument("--note", default="", help="the machine's conditions, for the table")
    parser.add_argument("--write", action="store_true")
    args = parser.parse_args()
    ours = filled_agent("sac", WALL_TASK, 50, 1)
    sbx = filled_library_sac("sbx")
    rows = []
    for per_call in (64, 1):
        rates: dict[str, list[float]] = {"ctco": [], "sbx": []}
        for _ in range(args.repetitions):
            rates["ctco"].append(ctco_updates_per_second(ours, args.updates, per_call))
            rates["sbx"].append(library_train_rate(sbx, args.updates, per_call))
        ratios = [c / s for c, s in zip(rates["ctco"], rates["sbx"], strict=True)]
        row = (
            f"| {per_call} | {statistics.median(rates['ctco']):.0f} | "
            f"{statistics.median(rates['sbx']):.0f} | {statistics.median(ratios):.2f}x | "
            f"{min(ratios):.2f}-{max(ratios):.2f}x |"
        )
        rows.append(row)
        print(row, flush=True)
    import jax
    import sbx as sbx_module

    lines = [
        f"Measured {datetime.date.today().isoformat()} on {platform.node()} ({os.cpu_count()} "
        f"cores{', ' + args.note if args.note else ''}), jax {jax.__version__}, sbx "
        f"{sbx_module.__version__}, XLA_FLAGS={os.environ['XLA_FLAGS']!r}; {args.repetitions} "
        f"interleaved repetitions of {args.updates} updates each. "
        "`python benchmarks/sac_vs_sbx.py`.",
        "",
        "| updates per call | ctco SAC updates/s | SBX SAC updates/s | ctco / SBX (median) | "
        "range |",
        "|---:|---:|---:|---:|---:|",
        *rows,
    ]
    from _docs import publish

    publish(lines, "benchmarks.md", "sac-vs-sbx", args.write)


if __name__ == "__main__":
    main()
