"""The command line's arguments: every command, its options and their checks."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ctco.cli.commands import (
    cmd_archive,
    cmd_bench,
    cmd_demo,
    cmd_eval,
    cmd_random,
    cmd_report,
    cmd_settings,
    cmd_sweep,
    cmd_tasks,
)
from ctco.cli.train import cmd_train
from ctco.envs import task_names
from ctco.experiments.specs import AGENT_NAMES, EXPERIMENTS

if TYPE_CHECKING:
    pass


def _checked(
    convert: Callable[[str], Any], what: str, allowed: str, ok: Callable[[Any], bool]
) -> Callable[[str], Any]:
    """An argparse type: ``convert`` the text, then require ``ok``, naming the bad text."""

    def parse(text: str) -> Any:
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if not ok(value):
            raise argparse.ArgumentTypeError(f"expected {allowed}, got {text!r}")
        return value

    return parse


_positive_float = _checked(float, "a number", "a number > 0", lambda v: np.isfinite(v) and v > 0)
_positive_int = _checked(int, "an integer", "an integer >= 1", lambda v: v >= 1)
_task_seconds_or_zero = _checked(
    float, "task seconds", "task seconds >= 0 (0: never)", lambda v: np.isfinite(v) and v >= 0
)


def parse_seeds(text: str) -> list[int]:
    """``"0-4"`` -> [0, 1, 2, 3, 4]; ``"0,3,7"``; ``"5"``."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            first, sep, last = part.partition("-")
            if sep and int(last) < int(first):
                raise argparse.ArgumentTypeError(
                    f"the seed range {part} runs backwards; write {last}-{first}"
                )
            seeds.extend(range(int(first), int(last) + 1) if sep else [int(first)])
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected seeds like 0-4 or 0,2,5, got {text!r}"
        ) from None
    if not seeds or min(seeds) < 0 or len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(f"expected distinct seeds >= 0, got {text!r}")
    return seeds


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ctco",
        description="Continuous-time continuous options: RL that adapts its decision frequency.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("tasks", help="list the tasks")
    p.set_defaults(func=cmd_tasks)

    p = sub.add_parser(
        "demo",
        help="CTCO at 50 and 500 Hz side by side on point_mass_dense (about two minutes)",
        description="Trains CTCO with the same settings and budget at each rate and prints "
        "returns and decisions per task second side by side: frequency invariance in a table.",
    )
    p.add_argument("--hz", nargs="+", type=_positive_float, default=[50.0, 500.0])
    p.add_argument("--minutes", type=_positive_float, default=4.0, help="task minutes per rate")
    p.add_argument("--out", default="runs/demo", help="folder of the runs and the figure")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("random", help="returns of a random-option policy at several frequencies")
    p.add_argument("--task", nargs="+", choices=task_names(), help="tasks (default: all)")
    p.add_argument(
        "--hz",
        nargs="+",
        type=_positive_float,
        default=[50.0, 500.0],
        help="interaction frequencies, side by side (default: 50 500)",
    )
    p.add_argument(
        "--episodes", type=_positive_int, default=10, help="per task and rate (default: 10)"
    )
    p.add_argument(
        "--seed", type=int, default=0, help="of the options and the start states (default: 0)"
    )
    p.add_argument(
        "--n-rbf", type=_positive_int, default=3, help="RBFs per random option (default: 3)"
    )
    p.add_argument(
        "--d-max",
        type=_positive_float,
        default=1.0,
        help="longest option, seconds: durations are uniform in (0, d_max] (default: 1)",
    )
    p.set_defaults(func=cmd_random)

    p = sub.add_parser("train", help="train an agent; budget in task minutes")
    p.add_argument("--agent", choices=AGENT_NAMES, default="ctco", help="(default: ctco)")
    p.add_argument("--task", choices=task_names(), default="point_mass")
    p.add_argument(
        "--hz", type=_positive_float, default=50.0, help="interaction frequency (default: 50)"
    )
    p.add_argument("--minutes", type=_positive_float, help="task minutes per seed (default: 20)")
    p.add_argument("--seeds", type=parse_seeds, default=[0], help="e.g. 0-4 or 0,2,5 (default: 0)")
    p.add_argument("--out", help="run folder (default runs/<agent>_<task>_<hz>hz_<time>)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="a setting (repeatable)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out")
    p.add_argument(
        "--extend",
        action="store_true",
        help="train the run in --out (finished or not) on to a longer --minutes",
    )
    p.add_argument("--overwrite", action="store_true", help="replace a finished run in --out")
    p.add_argument(
        "--eval-every",
        type=_task_seconds_or_zero,
        default=300.0,
        help="task seconds between evaluations (0: never; default 300)",
    )
    p.add_argument(
        "--eval-episodes", type=_positive_int, default=3, help="per evaluation (default: 3)"
    )
    p.add_argument(
        "--checkpoint-every",
        type=_task_seconds_or_zero,
        default=600.0,
        help="task seconds between checkpoints (0: at the end and on Ctrl-C only; default 600)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--option",
        action="append",
        metavar="KEY=VALUE",
        help="a task option, e.g. images=false (repeatable; see `ctco tasks`)",
    )
    p.add_argument(
        "--realtime",
        action="store_true",
        help="act at the cycle time on the wall clock, learn in parallel",
    )
    p.add_argument(
        "--robot",
        help="with --realtime on visual_reacher: 'sim' (default: starts "
        "the simulated arm process) or a robot's ZeroMQ address, tcp://HOST:PORT",
    )
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("eval", help="evaluate a trained run at any frequency")
    p.add_argument("--run", required=True, help="run folder (or its model.npz)")
    p.add_argument("--hz", type=_positive_float, help="frequency (default: the training one)")
    p.add_argument("--episodes", type=_positive_int, default=10)
    p.add_argument(
        "--option",
        action="append",
        metavar="KEY=VALUE",
        help="a task option other than the training one, e.g. jump_every=4 (repeatable)",
    )
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="an acting setting other than the training one, e.g. interrupt_every=0.02 "
        "(repeatable; CTCO: interrupt_every, interrupt_margin)",
    )
    p.set_defaults(func=cmd_eval)

    p = sub.add_parser("sweep", help="run a named experiment of the thesis (see --dry-run)")
    p.add_argument("name", help=", ".join(EXPERIMENTS))
    p.add_argument(
        "--seeds",
        type=parse_seeds,
        help="e.g. 0-4 (default: the experiment's; the thesis' 30 for its tables and figures)",
    )
    p.add_argument(
        "--minutes",
        type=_positive_float,
        help="task minutes (default: the experiment's; 400 for the thesis' tables and figures)",
    )
    p.add_argument("--hz", type=_positive_float, nargs="+", help="a subset of the frequencies")
    p.add_argument("--tasks", nargs="+", help="a subset of the tasks")
    p.add_argument("--agents", nargs="+", help="a subset of the agents (ctco, sac, figar, dac)")
    p.add_argument(
        "--configs",
        nargs="+",
        metavar="LABEL",
        help="a subset of the configurations by label, e.g. 'ctco beta_h=0.005 N_RBF=3' figar",
    )
    p.add_argument(
        "--set", action="append", metavar="KEY=VALUE", help="a setting for every run (repeatable)"
    )
    p.add_argument("--out", help="sweep folder (default runs/sweeps/<name>; fig5_5 uses fig5_4's)")
    p.add_argument(
        "--seeds-per-run",
        type=_positive_int,
        metavar="K",
        help="train each configuration's seeds as runs of K seeds (the report joins them; "
        "a configuration the folder holds already stays as it is there)",
    )
    p.add_argument(
        "--order",
        choices=["configs", "seeds"],
        default="configs",
        help="train a configuration's seeds one after another (configs), or every "
        "configuration's first seed before any second (seeds; with --seeds-per-run 1)",
    )
    p.add_argument("--backend", choices=["local", "ray"], default="local")
    p.add_argument("--workers", type=_positive_int, help="local runs at once (default: cores)")
    p.add_argument("--address", help="Ray cluster address (default: a local Ray instance)")
    p.add_argument("--retry-failed", action="store_true", help="retry runs that raised")
    p.add_argument(
        "--extend",
        action="store_true",
        help="train runs the folder holds for a shorter budget on to --minutes, from their "
        "checkpoints (without it a longer --minutes than the folder's is refused)",
    )
    p.add_argument(
        "--checkpoint-every",
        type=_task_seconds_or_zero,
        default=600.0,
        help="task seconds between each run's checkpoints: what a killed sweep can lose "
        "(0: at a run's end and when stopped only; default 600)",
    )
    p.add_argument("--dry-run", action="store_true", help="list the runs and their state")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("report", help="a sweep's tables and figures, next to the thesis'")
    p.add_argument("sweep", help="the sweep folder (as ctco sweep wrote it)")
    p.add_argument(
        "--write",
        metavar="PAGE",
        help="also put the report into the page's report-<sweep folder> block, figures in "
        "images/ beside it (docs/results.md does)",
    )
    p.add_argument(
        "--against",
        nargs="+",
        metavar="SWEEP",
        help="other sweep folders: the runs with a learned beta_h beside their CTCO runs with "
        "a fixed beta_h of the same task, rate, budget and N_RBF",
    )
    p.set_defaults(func=cmd_report)

    p = sub.add_parser(
        "archive",
        help="copy a sweep's finished runs without checkpoints (what ctco report reads; copied "
        "back into a sweep folder they count as done)",
    )
    p.add_argument("sweep", help="the sweep folder (as ctco sweep wrote it)")
    p.add_argument("dest", help="where to copy them (a sweep folder of its own)")
    p.add_argument("--models", action="store_true", help="keep each run's model.npz too")
    p.set_defaults(func=cmd_archive)

    p = sub.add_parser("bench", help="speed and memory, side by side with SB3 and SBX")
    p.add_argument(
        "--quick",
        action="store_true",
        help="short measurements (84 s measured on a quiet machine, 496 s beside other work)",
    )
    p.add_argument(
        "--write",
        nargs="?",
        const="docs/benchmarks.md",
        metavar="PAGE",
        help="write the report into the page's ctco-bench block (default docs/benchmarks.md)",
    )
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("settings", help="list an agent's settings")
    p.add_argument("--agent", choices=AGENT_NAMES, default="ctco", help="(default: ctco)")
    p.set_defaults(func=cmd_settings)
    return parser
