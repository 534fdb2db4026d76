"""`ctco train`: one run of an agent on a task, simulated or in real time."""

from __future__ import annotations

import argparse
import contextlib
import pathlib
import sys
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from ctco.core.config import parse_settings
from ctco.core.markdown import count
from ctco.envs import make, task_spec
from ctco.training.run_dir import RunDir

if TYPE_CHECKING:
    from ctco.training.run_log import FinalPerformance

DEFAULT_MINUTES = 20.0


def cmd_train(args: argparse.Namespace) -> int:
    """Trains an agent on a task for a budget of task minutes and writes the run folder."""
    from ctco.agents import AGENTS
    from ctco.experiments.specs import RunSpec
    from ctco.experiments.train_spec import agent_for, train_spec

    settings = parse_settings(AGENTS[args.agent].config_class, args.set or [])
    _check_extend_arguments(args)
    _check_run_folder(args)
    args.minutes = DEFAULT_MINUTES if args.minutes is None else args.minutes
    if args.resume and _finished(args.out, args.minutes):
        print(
            f"ctco: {args.out} is already finished ({count(args.minutes, 'task-minute')}): "
            "nothing to resume; --extend --minutes M trains it on to a longer budget",
            file=sys.stderr,
        )
        return 0
    if args.out is None:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        args.out = f"runs/{args.agent}_{args.task}_{args.hz:g}hz_{stamp}"
    if args.overwrite and not args.resume:
        RunDir(args.out).remove_run()
    options = parse_task_options(args.task, args.option or [])
    spec = RunSpec(
        args.agent,
        args.task,
        args.hz,
        tuple(args.seeds),
        args.minutes,
        tuple(settings.items()),
        task_options=tuple(options.items()),
    )
    if args.realtime:
        return train_realtime(args, agent_for(spec), options)
    episode = task_spec(args.task).episode_seconds
    if episode is not None and args.minutes * 60.0 < episode:
        print(
            f"ctco: a budget of {args.minutes * 60.0:g} task seconds ends before the first "
            f"episode of {args.task} ({episode:g} s) does: there will be no final performance "
            f"(it needs --minutes {episode / 60.0:.2g} or more)",
            file=sys.stderr,
        )
    result = train_spec(
        spec,
        args.out,
        eval_every=None if args.eval_every == 0 else args.eval_every,
        eval_episodes=args.eval_episodes,
        checkpoint_every=None if args.checkpoint_every == 0 else args.checkpoint_every,
        resume=args.resume,
        extend=args.extend,
        progress=not args.no_progress,
    )
    summary = result.summary
    final = summary["final_performance"]
    print(
        f"\n{args.agent} on {args.task} at {args.hz:g} Hz, {count(args.minutes, 'task-minute')}, "
        f"seeds {args.seeds}"
    )
    moving = summary["final_performance_moving_average"]
    print(
        "final performance (mean discounted return of the training episodes): in the last 10% "
        "of the budget | moving average of the last 2 one-minute bins (the thesis' code)"
    )
    for seed, value in final["per_seed"].items():
        print(f"  seed {seed}: {_number(value)} | {_number(moving['per_seed'][seed])}")
    if final["mean"] is not None:
        print(f"  mean: {_mean_text(final)} | {_mean_text(moving)}")
    if "decisions_per_second" in summary:
        print(
            f"decisions per task second {summary['decisions_per_second']:.2f}, mean executed "
            f"duration {summary['duration_mean']:.3f} s"
        )
    if "beta_h" in summary:
        target = dict(spec.settings).get("target_decision_rate")
        learned = ", ".join(f"{b:.4g}" for b in summary["beta_h"])
        print(f"learned beta_h (per seed) {learned}, towards {target:g} decisions per task second")
    if "interruptions_per_second" in summary:
        print(
            f"interruptions per task second {summary['interruptions_per_second']:.2f}, "
            f"executed fraction of the chosen steps {summary['executed_fraction']:.2f}"
        )
    for name, value in summary.get("task_measures", {}).items():
        if value is not None:
            print(f"{name} (the task's own measure, final window) {value:.3f}")
    state = "done" if summary["completed"] else "stopped early (resume with --resume)"
    print(f"wall time {summary['wall_seconds']:.0f} s, {state}")
    print(f"run folder: {result.run_dir}  (learning curve: {summary.get('plot')})")
    return 0


def _number(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.4f}"


def _mean_text(final: FinalPerformance) -> str:
    """``mean +- half-width (95% over seeds)`` of a final-performance dict."""
    ci = "" if final["ci95"] is None else f" +- {final['ci95']:.4f} (95% over seeds)"
    return f"{_number(final['mean'])}{ci}"


def parse_task_options(task: str, pairs: list[str]) -> dict[str, Any]:
    """``key=value`` task options (``--option images=false``), checked against the task's."""
    import ast

    known = task_spec(task).options
    out: dict[str, Any] = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or key not in known:
            listed = ", ".join(sorted(known)) or "none"
            raise ValueError(
                f"--option expects key=value with a key of {task}'s options "
                f"({listed}), got {pair!r}"
            )
        text = text.strip()
        lowered = {"true": "True", "false": "False"}.get(text.lower(), text)
        try:
            out[key] = ast.literal_eval(lowered)
        except (ValueError, SyntaxError):
            out[key] = _number_or_text(text)
    return out


def _number_or_text(text: str) -> float | str:
    """``inf``, ``-inf`` and ``nan`` as floats (what a sweep's options hold), the rest as
    given."""
    try:
        return float(text)
    except ValueError:
        return text


def _check_run_folder(args: argparse.Namespace) -> None:
    """``--resume`` needs the run's folder; a folder that holds a run needs a word of what to
    do with it."""
    if args.resume and args.out is None:
        raise ValueError("--resume continues an existing run: name its folder with --out")
    out = None if args.out is None else pathlib.Path(args.out)
    if (
        out is not None
        and RunDir(out).holds_run()
        and not (args.resume or args.extend or args.overwrite)
    ):
        raise ValueError(
            f"{out} already holds a run: --resume continues it, --overwrite replaces it, or "
            "choose another --out"
        )


def _finished(out: str | None, minutes: float) -> bool:
    """Whether the run in ``out`` has finished a budget of ``minutes``."""
    return out is not None and RunDir(out).completed(minutes * 60.0)


def _check_extend_arguments(args: argparse.Namespace) -> None:
    if not args.extend:
        return
    if args.minutes is None:
        raise ValueError("--extend needs --minutes: the longer budget to train the run on to")
    if args.out is None:
        raise ValueError("--extend trains an existing run on: name its folder with --out")
    if args.overwrite:
        raise ValueError("--extend keeps the run in --out; --overwrite would delete it")
    if args.realtime:
        raise ValueError("--extend is for simulated runs; a real-time run resumes with --resume")


def train_realtime(args: argparse.Namespace, agent: Any, options: dict[str, Any]) -> int:
    """``ctco train --realtime``: acts on the task paced by the wall clock, the learner beside
    it; the visual reacher runs against a robot process (the simulated arm by default)."""
    from ctco.training.realtime import PacedTask, RealTimeRunner

    if len(args.seeds) != 1:
        raise ValueError(f"a real-time run has one seed, got --seeds {args.seeds}")
    if args.robot is not None and args.task != "visual_reacher":
        raise ValueError(f"--robot drives the visual_reacher task, not {args.task!r}")
    with contextlib.ExitStack() as stack:
        if args.task == "visual_reacher":
            from ctco.robot.connect import reacher_on_robot

            task: Any = stack.enter_context(reacher_on_robot(args.robot, args.hz, options))
        else:
            task = PacedTask(make(args.task, hz=args.hz, seed=args.seeds[0], **options))
        runner = RealTimeRunner(
            agent,
            task,
            args.out,
            resume=args.resume,
            checkpoint_every=None if args.checkpoint_every == 0 else args.checkpoint_every,
            seed=args.seeds[0],
        )
        print(f"compiling, then {args.minutes:g} minutes in real time at {args.hz:g} Hz ...")
        result = runner.run(args.minutes * 60.0)
    print_realtime_summary(args, result.summary, result.episodes)
    print(f"run folder: {result.run_dir}")
    return 0


def print_realtime_summary(
    args: argparse.Namespace, s: dict[str, Any], episodes: list[dict[str, Any]]
) -> None:
    print(
        f"\n{args.agent} on {args.task} in real time at {s['hz']:g} Hz: "
        f"{s['task_seconds']:.1f} s, {count(s['episodes'], 'episode')}"
    )
    if episodes:
        last = episodes[-max(1, len(episodes) // 10) :]
        mean = float(np.mean([e["discounted_return"] for e in last]))
        print(f"discounted return, last {count(len(last), 'episode')}: {mean:.4f}")
    print(
        f"cycles {s['cycles']}, missed deadlines {s['missed_deadlines']} "
        f"({s['missed_per_1000_cycles']:.1f} per 1000)"
    )
    print(
        f"action lateness p50 {s['lateness_p50_ms']:.2f} ms, p99 {s['lateness_p99_ms']:.2f} ms;"
        f" inference p50 {s['inference_p50_ms']:.2f} ms, p99 {s['inference_p99_ms']:.2f} ms"
    )
    print(f"gradient updates {s['updates']} ({s['updates_per_second']:.1f} per second)")
    if "round_trip_p50_ms" in s:
        print(
            f"robot round trip p50 {s['round_trip_p50_ms']:.2f} ms, "
            f"p99 {s['round_trip_p99_ms']:.2f} ms"
        )
    if s["learner_error"]:
        print(f"the learner failed: {s['learner_error']} (acting went on with its last weights)")
