"""Does a change leave some runs bit for bit as they were? Same seed, same task, both codes.

    python benchmarks/same_seed_before_after.py 1a63dab --tasks point_mass cheetah ball_in_cup
    python benchmarks/same_seed_before_after.py 1a63dab 5e1f0aa --write    # docs/results.md

Checks out ``OLD`` (and ``NEW``, by default the working tree) into temporary git worktrees and
trains each agent (default settings, one seed or ``--seeds N``) on each task for
``--task-seconds`` with both codes, each in a child process, then compares every training
episode's discounted return and every leaf of the learner's state (networks, optimizers,
temperatures). "identical" means equal bit for bit.
Made for the entropy-target fix: on tasks whose action box is [-1, 1] the normalized box is the
task's own, so nothing may change there.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np
from _commits import sources

ROOT = Path(__file__).resolve().parent.parent


def train_and_dump(
    out: str, agent_name: str, task: str, hz: float, task_seconds: float, seeds: int
) -> None:
    """In a child process: train, then save the episode returns and the learner's state."""
    import jax
    from ctco.loop import train  # the old path, which every commit (and today's alias) has

    from ctco.agents import AGENTS

    agent = AGENTS[agent_name](task, hz=hz, seeds=list(range(seeds)))
    result = train(agent, task_seconds, None, eval_every=None, progress=False)
    named = jax.tree_util.tree_flatten_with_path(agent.state)[0]
    leaves = {f"leaf:{leaf_name(path)}": np.asarray(leaf) for path, leaf in named}
    if "discounted_return" not in result.episodes:
        raise SystemExit(
            f"{task}: no episode ended within --task-seconds {task_seconds:g}; give at least "
            "one episode's length (20 s for point_mass and ball_in_cup, 10 s for cheetah)"
        )
    returns = np.asarray(result.episodes["discounted_return"], dtype=np.float64)
    updates = np.asarray(agent.updates).sum()
    np.savez(
        out,
        returns=returns,
        updates=updates,
        **leaves,
    )


def seeds_text(seeds: int) -> str:
    return "seed 0" if seeds == 1 else f"a population of seeds 0-{seeds - 1}"


def leaf_name(path: tuple) -> str:
    """A leaf's path as names (``actor.params.Dense_0.kernel``), the same whether the state is
    a dict (before 2026-12-18) or a typed state (after)."""
    parts = []
    for key in path:
        for attribute in ("key", "name", "idx"):
            if hasattr(key, attribute):
                parts.append(str(getattr(key, attribute)))
                break
    return ".".join(parts)


def run_child(
    out: Path, src: Path | None, agent: str, task: str, hz: float, seconds: float, seeds: int
) -> None:
    env = dict(os.environ)
    if src is not None:
        env["PYTHONPATH"] = str(src)
    args = [sys.executable, __file__, "--child", str(out), "--agents", agent, "--tasks", task]
    args += ["--hz", str(hz), "--task-seconds", str(seconds), "--seeds", str(seeds)]
    subprocess.run(args, env=env, check=True)


def compare(old: dict, new: dict) -> tuple[str, str]:
    """(leaves identical / compared and the largest difference, returns identical or not and
    the gradient updates done)."""
    leaves = sorted(k for k in old if k.startswith("leaf") and k in new)
    same = sum(
        old[k].shape == new[k].shape and np.array_equal(old[k], new[k], equal_nan=True)
        for k in leaves
    )
    gap = max(
        (float(np.abs(old[k] - new[k]).max()) for k in leaves if old[k].shape == new[k].shape),
        default=float("nan"),
    )
    returns = "identical" if np.array_equal(old["returns"], new["returns"], True) else "differ"
    added = sorted(k.removeprefix("leaf:") for k in new if k.startswith("leaf") and k not in old)
    gone = sorted(k.removeprefix("leaf:") for k in old if k.startswith("leaf") and k not in new)
    extra = (f"; new: {', '.join(added)}" if added else "") + (
        f"; gone: {', '.join(gone)}" if gone else ""
    )
    return f"{same} / {len(leaves)} (largest difference {gap:.1e}{extra})", (
        f"{returns} | {int(old['updates'])} / {int(new['updates'])}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("commit", nargs="?", help="the commit before the change")
    parser.add_argument("new", nargs="?", help="a commit (default: the working tree)")
    parser.add_argument("--agents", nargs="+", default=["ctco", "sac", "figar", "dac"])
    parser.add_argument("--tasks", nargs="+", default=["point_mass", "cheetah", "ball_in_cup"])
    parser.add_argument("--hz", type=float, default=50.0)
    parser.add_argument("--task-seconds", type=float, default=60.0)
    parser.add_argument(
        "--seeds", type=int, default=1, help="a population of seeds 0..N-1 (default: seed 0)"
    )
    parser.add_argument("--write", action="store_true")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        train_and_dump(
            args.child, args.agents[0], args.tasks[0], args.hz, args.task_seconds, args.seeds
        )
        return
    if args.commit is None:
        parser.error("name the commit to compare with")
    if args.seeds < 1:
        parser.error(f"--seeds must be 1 or more, got {args.seeds}")
    rows = []
    with sources(args.commit, args.new) as (old_src, new_src, tmp):
        for task in args.tasks:
            for agent in args.agents:
                old, new = tmp / "old.npz", tmp / "new.npz"
                for out, src in ((old, old_src), (new, new_src)):
                    run_child(out, src, agent, task, args.hz, args.task_seconds, args.seeds)
                leaves, returns = compare(dict(np.load(old)), dict(np.load(new)))
                rows.append(f"| {task} | {agent} | {leaves} | {returns} |")
                print(rows[-1], flush=True)
    table = [
        f"Measured {datetime.date.today().isoformat()} on {platform.node()}: default settings, "
        f"{seeds_text(args.seeds)}, {args.hz:g} Hz, {args.task_seconds:g} task-seconds, "
        f"commit {args.commit} "
        f"against {args.new or 'the working tree'}. "
        f"`python benchmarks/same_seed_before_after.py {args.commit}"
        f"{f' {args.new}' if args.new else ''}"
        f"{f' --seeds {args.seeds}' if args.seeds > 1 else ''}`.",
        "",
        "| task | agent | learner-state leaves bit-identical (by name) "
        "| training episodes' returns | gradient updates (before / after) |",
        "|---|---|---|---|---:|",
        *rows,
    ]
    from _docs import publish  # not at the top: the child may run an old ctco without it

    publish(table, "results.md", "same-seed-before-after", args.write)


if __name__ == "__main__":
    main()
