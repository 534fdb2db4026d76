"""The ``ctco`` command line. Frequencies are given in Hz here; everything inside is in seconds.

The agents (JAX), the tasks' physics (dm_control) and SciPy load inside the commands that use
them: `ctco --help`, `ctco report` and `ctco sweep --dry-run` start without them.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from ctco.cli.parser import build_parser, parse_seeds
from ctco.cli.train import parse_task_options

POSITIONALS = ("name", "sweep", "dest")
"""The commands' positional arguments: one text each."""


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    for name in POSITIONALS:  # argparse gives [] for a lone `--` where the argument should be
        if getattr(args, name, None) == []:
            parser.error(f"the argument {name.upper()} is missing (a `--` is not one)")
    if getattr(args, "realtime", False) or args.command == "bench":
        from ctco.core.jax_cache import use_single_threaded_xla

        # before JAX's first computation; bench: every library on one thread (torch too)
        use_single_threaded_xla()
    if args.command in ("train", "eval", "bench", "demo"):  # a sweep's runs: in their processes
        from ctco.core.jax_cache import configure_jax

        configure_jax()
    try:
        return int(args.func(args))
    except ValueError as error:
        print(f"ctco: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ctco: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # whoever read the output left (`ctco sweep ... --dry-run | head`)
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no error again at exit
        return 1


__all__ = ["build_parser", "main", "parse_seeds", "parse_task_options"]
