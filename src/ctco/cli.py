"""The ``ctco`` command line. Frequencies are given in Hz here; everything inside is in seconds."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

import numpy as np

from ctco.agents import RandomOptions
from ctco.envs import TASKS, make, task_names
from ctco.evaluate import mean_and_interval, run_episode


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not np.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return value


def cmd_tasks(args: argparse.Namespace) -> int:
    """Lists the tasks with their spaces, native rates and episode lengths."""
    header = f"{'task':<20} {'action':<22} {'obs':>4} {'native Hz':>9} {'episode s':>9}  summary"
    print(header)
    print("-" * len(header))
    for name, spec in TASKS.items():
        env = make(name, seed=0)
        low, high = env.action_space.low, env.action_space.high
        bounds = f"[{low.min():g}, {high.max():g}]^{env.action_dim}"
        print(
            f"{name:<20} {bounds:<22} {env.observation_space.shape[0]:>4} "
            f"{spec.native_hz:>9g} {spec.episode_seconds:>9g}  {spec.summary}"
        )
        for option, text in spec.options.items():
            print(f"{'':<20} option {option}: {text}")
    print(
        "\nEvery task runs at any hz whose step 1/hz is a whole multiple of its physics timestep "
        "(0.002 s by default: 500, 250, 100, 50, 25 ... Hz); rewards are rates times dt."
    )
    return 0


def cmd_random(args: argparse.Namespace) -> int:
    """Continuous-time returns of a random-option policy at several frequencies, side by side."""
    tasks = args.task or task_names()
    columns = [f"{hz:g} Hz" for hz in args.hz]
    print(
        f"Random options (N_RBF={args.n_rbf}, d ~ U(0, {args.d_max:g}] s), {args.episodes} "
        f"episodes per cell, seed {args.seed}.\nDiscounted return J = sum_t exp(-0.4 t) r_t dt "
        "(thesis eq. 5.1), mean +- 95% interval; decisions per second of task time.\n"
    )
    print(f"{'task':<20} " + " ".join(f"{c:>30}" for c in columns))
    for name in tasks:
        cells = []
        for hz in args.hz:
            env = make(name, hz=hz, seed=args.seed)
            policy = RandomOptions(
                env.action_space, env.dt, n_rbf=args.n_rbf, d_max=args.d_max, seed=args.seed
            )
            start = time.perf_counter()
            results = [run_episode(env, policy) for _ in range(args.episodes)]
            wall = time.perf_counter() - start
            mean, half = mean_and_interval([r.discounted_return for r in results])
            rate = np.mean([r.decisions_per_second for r in results])
            cells.append(f"J={mean:7.4f} +-{half:6.4f} {rate:4.1f}/s {wall:4.1f}s")
        print(f"{name:<20} " + " ".join(f"{c:>30}" for c in cells), flush=True)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ctco",
        description="Continuous-time continuous options: RL that adapts its decision frequency.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("tasks", help="list the tasks")
    p.set_defaults(func=cmd_tasks)

    p = sub.add_parser("random", help="returns of a random-option policy at several frequencies")
    p.add_argument("--task", nargs="+", choices=task_names(), help="tasks (default: all)")
    p.add_argument("--hz", nargs="+", type=_positive_float, default=[50.0, 500.0])
    p.add_argument("--episodes", type=_positive_int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-rbf", type=_positive_int, default=3)
    p.add_argument("--d-max", type=_positive_float, default=1.0, help="longest option, seconds")
    p.set_defaults(func=cmd_random)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except ValueError as error:
        print(f"ctco: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ctco: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
