"""Does today's CTCO compute what an older commit's did? Same seeds, same task, both codes.

    python benchmarks/same_as_commit.py 4f2c660            # the commit of the Table 5.1 runs
    python benchmarks/same_as_commit.py 4f2c660 --write    # docs/results.md

Checks out ``COMMIT`` into a temporary git worktree, trains CTCO (default settings) on
point_mass at 50 Hz for ``--task-seconds`` with that code and with today's, and compares the
replay buffers (every decision's observation, duration and reward) and the critics' parameters.
Commit 4f2c660 derived the network initialisation from the seed's key as
``split(key, 3) -> actor, critic, run``; today's code splits in two steps, so the same seed
starts from other networks. ``--old-key-split`` (the default) gives today's code the old
derivation, so that any remaining difference comes from the computation itself. A control
compares today's code with itself (seed 0 alone and in a population of two): float rounding
that a different batch shape brings, amplified by training, is the size of difference that
means "the same computation".
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def with_fields(state: Any, **fields: Any) -> Any:
    """The learner state with ``fields`` replaced: a dict before 2026-12-18, a typed state after."""
    return {**state, **fields} if isinstance(state, dict) else dataclasses.replace(state, **fields)


def field_of(state: Any, name: str) -> Any:
    return state[name] if isinstance(state, dict) else getattr(state, name)


def train_and_dump(out: str, task_seconds: float, old_key_split: bool, seeds: list[int]) -> None:
    """In a child process: train, then save the replay rows and the critics' parameters."""
    import jax
    import jax.numpy as jnp
    from ctco.loop import train  # the old path, which every commit (and today's alias) has

    from ctco.agents.ctco import CTCO

    if old_key_split:
        new_init_state = CTCO.init_state

        def init_state(self: CTCO, key: jax.Array) -> Any:
            state = new_init_state(self, key)
            k_actor, k_critic, k_run = jax.random.split(key, 3)
            obs = jnp.zeros((1, self.obs_dim))
            actor = self.actor_net.init(k_actor, obs)
            critic = self.critic_net.init(k_critic, obs, jnp.zeros((1, self.omega_dim + 1)))
            return with_fields(
                state,
                actor=actor,
                critic=critic,
                target=jax.tree.map(jnp.copy, critic),
                actor_opt=self._actor_opt().init(actor),
                critic_opt=self._critic_opt().init(critic),
                key=k_run,
            )

        CTCO.init_state = init_state  # type: ignore[method-assign]

    agent = CTCO("point_mass", hz=50, seeds=seeds)
    train(agent, task_seconds, None, eval_every=None, progress=False)
    rows = int(agent.replay.size.min())
    critic = [
        np.asarray(leaf).reshape(len(seeds), -1)
        for leaf in jax.tree.leaves(field_of(agent.state, "critic"))
    ]
    np.savez(
        out,
        **{k: agent.replay.data[k][:, :rows] for k in ("obs", "d", "reward")},
        critic=np.concatenate(critic, axis=1),
        updates=agent.updates,
    )


def run_child(
    out: Path, task_seconds: float, src: Path | None, old_key_split: bool, seeds: str = "0,1"
) -> None:
    env = dict(os.environ)
    if src is not None:
        env["PYTHONPATH"] = str(src)
    split = "--old-key-split" if old_key_split else "--no-old-key-split"
    args = [sys.executable, __file__, "--child", str(out), "--task-seconds", str(task_seconds)]
    subprocess.run([*args, split, "--seeds", seeds], env=env, check=True)


def compare(old: dict, new: dict, task_seconds: float) -> list[str]:
    """A table row per seed: how many decisions are bit-identical, the largest differences."""
    lines = []
    for s in range(old["d"].shape[0]):
        n = min(old["d"].shape[1], new["d"].shape[1])
        gap = np.maximum.reduce(
            [
                np.abs(old["d"][s, :n] - new["d"][s, :n]),
                np.abs(old["obs"][s, :n] - new["obs"][s, :n]).max(axis=1),
                np.abs(old["reward"][s, :n] - new["reward"][s, :n]),
            ]
        )
        identical = int(np.argmax(gap > 0)) if (gap > 0).any() else n
        critic = np.abs(old["critic"][s] - new["critic"][s]).max()
        lines.append(
            f"| {task_seconds:g} | {s} | {n} | {identical} | {gap.max():.1e} | "
            f"{old['updates'][s]} / "
            f"{new['updates'][s]} | {critic:.1e} ({critic / np.abs(old['critic'][s]).max():.1e}) |"
        )
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("commit", nargs="?", default="4f2c660")
    parser.add_argument("--task-seconds", type=float, nargs="+", default=[130.0, 140.0])
    parser.add_argument("--old-key-split", action=argparse.BooleanOptionalAction, default=True)
    parser.add_argument("--write", action="store_true")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("--seeds", default="0,1", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        seeds = [int(s) for s in args.seeds.split(",")]
        train_and_dump(args.child, args.task_seconds[0], args.old_key_split, seeds)
        return
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "old"
        git = ["git", "-C", str(ROOT)]
        subprocess.run([*git, "worktree", "add", "--detach", str(tree), args.commit], check=True)
        try:
            for seconds in args.task_seconds:
                run_child(Path(tmp) / "old.npz", seconds, tree / "src", False)
                run_child(Path(tmp) / "new.npz", seconds, None, args.old_key_split)
                old, new = (dict(np.load(Path(tmp) / f"{n}.npz")) for n in ("old", "new"))
                rows += compare(old, new, seconds)
            alone = Path(tmp) / "alone.npz"
            run_child(alone, args.task_seconds[-1], None, args.old_key_split, seeds="0")
            control = {k: v[:1] for k, v in new.items()}
            rows += [
                row.replace(" | 0 | ", " | 0, control | ", 1)
                for row in compare(dict(np.load(alone)), control, args.task_seconds[-1])
            ]
        finally:
            subprocess.run([*git, "worktree", "remove", "--force", str(tree)], check=True)
    table = [
        f"Measured {datetime.date.today().isoformat()} on {platform.node()}: CTCO defaults, "
        f"point_mass 50 Hz, seeds 0 and 1, commit {args.commit} against today's code"
        + (" with the old key derivation" if args.old_key_split else "")
        + f". `python benchmarks/same_as_commit.py {args.commit}`.",
        "",
        "| task seconds | seed | decisions compared | bit-identical decisions | largest difference "
        "(obs, d, reward) | updates (old / new) | largest critic-parameter difference "
        "(relative) |",
        "|---:|---:|---:|---:|---:|---:|---:|",
        *rows,
        "",
        "The control row is today's code against itself: seed 0 trained alone and in a "
        "population of two (the learner's batched programs round differently), at the last "
        "budget.",
    ]
    from _docs import publish  # not at the top: the child may run an old ctco without it

    publish(table, "results.md", "same-as-commit", args.write)


if __name__ == "__main__":
    main()
