"""The ``ctco`` command line. Frequencies are given in Hz here; everything inside is in seconds."""

from __future__ import annotations

import argparse
import math
import pathlib
import sys
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ctco.core.config import describe, make_config, parse_settings
from ctco.core.markdown import count
from ctco.core.observations import ObservationLayout
from ctco.envs import TASKS, make, task_names, task_spec
from ctco.envs.gymnasium_tasks import GYMNASIUM_TASKS
from ctco.experiments.specs import AGENT_NAMES, EXPERIMENTS, RunSpec
from ctco.training.run_dir import RunDir

if TYPE_CHECKING:
    from ctco.envs import ControlTask

# The agents (JAX), the tasks' physics (dm_control) and SciPy load inside the commands that
# use them: `ctco --help`, `ctco report` and `ctco sweep --dry-run` start without them.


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


def _task_seconds_or_zero(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected task seconds, got {text!r}") from None
    if not (value >= 0 and np.isfinite(value)):
        raise argparse.ArgumentTypeError(f"expected task seconds >= 0 (0: never), got {text!r}")
    return value


def cmd_tasks(args: argparse.Namespace) -> int:
    """Lists the tasks with their spaces, native rates and episode lengths."""
    header = f"{'task':<20} {'action':<22} {'obs':>10} {'native Hz':>9} {'episode s':>9}  summary"
    print(header)
    print("-" * len(header))
    for name, spec in TASKS.items():
        print(_task_row(name, spec.native_hz, spec.episode_seconds, spec.summary))
        for option, text in spec.options.items():
            print(f"{'':<20} option {option}: {text}")
    print("\ngymnasium's MuJoCo tasks (native Hz: their own control step):")
    for name, task in GYMNASIUM_TASKS.items():
        summary = f"{task.summary} (own timestep {task.timestep:g} s)"
        print(_task_row(name, task.native_hz, task.episode_seconds, summary))
    print(
        "\nEvery task runs at any hz whose step 1/hz is a whole multiple of its physics timestep "
        "(0.002 s by default: 500, 250, 100, 50, 25 ... Hz); rewards are rates times dt. Any "
        "other gymnasium env: ctco.CTCO(env) or ctco.TimedEnv(env, dt=...), see docs/your_task.md."
    )
    return 0


def _task_row(name: str, native_hz: float, episode_seconds: float, summary: str) -> str:
    """One line of `ctco tasks`: the task's action box, observation size, rate and episode."""
    env = make(name, seed=0)
    low, high = env.action_space.low, env.action_space.high
    bounds = f"[{low.min():g}, {high.max():g}]^{env.action_dim}"
    observed = ObservationLayout.of(env.observation_space, name)
    size = (
        f"{observed.size}"
        if observed.image_shape is None
        else "image+" + str(observed.size - math.prod(observed.image_shape))
    )
    return f"{name:<20} {bounds:<22} {size:>10} {native_hz:>9g} {episode_seconds:>9g}  {summary}"


def cmd_random(args: argparse.Namespace) -> int:
    """Continuous-time returns of a random-option policy at several frequencies, side by side."""
    from ctco.agents import RandomOptions
    from ctco.core.statistics import mean_and_interval
    from ctco.training.evaluate import run_episode

    tasks = args.task or list(TASKS)
    columns = [f"{hz:g} Hz" for hz in args.hz]
    print(
        f"Random options (N_RBF={args.n_rbf}, d ~ U(0, {args.d_max:g}] s), "
        f"{count(args.episodes, 'episode')} per cell, seed {args.seed}.\n"
        "Discounted return J = sum_t exp(-0.4 t) r_t dt "
        "(thesis eq. 5.1), mean +- 95% interval; decisions per second of task time; wall "
        "seconds of the cell.\n"
    )
    print(f"{'task':<20} " + " ".join(f"{c:>35}" for c in columns))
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
            cells.append(f"J={mean:7.4f} +-{half:6.4f} {rate:4.1f}/s wall {wall:4.1f}s")
        print(f"{name:<20} " + " ".join(f"{c:>35}" for c in cells), flush=True)
    return 0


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


DEFAULT_MINUTES = 20.0
"""`ctco train`'s budget when --minutes is not given."""


def cmd_train(args: argparse.Namespace) -> int:
    """Trains an agent on a task for a budget of task minutes and writes the run folder."""
    from ctco.agents import AGENTS

    cls = AGENTS[args.agent]
    settings = parse_settings(cls.config_class, args.set or [])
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
    env: Any = args.task
    if options:

        def env(seed: int) -> ControlTask:
            return make(args.task, hz=args.hz, seed=seed, **options)

    agent = cls(env, seeds=args.seeds, hz=args.hz, **settings)
    if args.realtime:
        return train_realtime(args, agent, options)
    episode = agent.envs[0].episode_seconds
    if episode is not None and args.minutes * 60.0 < episode:
        print(
            f"ctco: a budget of {args.minutes * 60.0:g} task seconds ends before the first "
            f"episode of {args.task} ({episode:g} s) does: there will be no final performance "
            f"(it needs --minutes {episode / 60.0:.2g} or more)",
            file=sys.stderr,
        )
    result = agent.learn(
        args.minutes * 60.0,
        run_dir=args.out,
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
    state = "done" if summary["completed"] else "stopped early (resume with --resume)"
    print(f"wall time {summary['wall_seconds']:.0f} s, {state}")
    print(f"run folder: {result.run_dir}  (learning curve: {summary.get('plot')})")
    return 0


def _number(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.4f}"


def _mean_text(final: dict[str, Any]) -> str:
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
            out[key] = text
    return out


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
    arm = None
    if args.task == "visual_reacher":
        from ctco.robot.reacher import RobotReacher
        from ctco.robot.sim_arm import SimArmProcess
        from ctco.robot.transport import ZmqRobot

        if options.get("images") is False:
            raise ValueError(
                "on a robot the reward comes from the wrist camera: images=False "
                "is for in-process runs only"
            )
        speed = float(options.get("max_speed", 0.3))
        if args.robot in (None, "sim"):
            arm = SimArmProcess(max_speed=speed)
            robot = arm.connect()
        else:
            robot = ZmqRobot(args.robot)
        task: Any = RobotReacher(robot, args.hz, speed, float(options.get("rho_threshold", 0.0125)))
    else:
        task = PacedTask(make(args.task, hz=args.hz, seed=args.seeds[0], **options))
    try:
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
    finally:
        if arm is not None:
            task.robot.disconnect()
            arm.close()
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


def cmd_eval(args: argparse.Namespace) -> int:
    """Evaluates a trained run's deterministic policy at any frequency."""
    from ctco.agents import AGENTS
    from ctco.agents.base import read_saved
    from ctco.core.statistics import mean_and_interval
    from ctco.training.evaluate import run_episode
    from ctco.training.loop import EVAL_SEED_OFFSET

    run = pathlib.Path(args.run)
    path = RunDir(run).model if run.is_dir() else run
    meta, _ = read_saved(path)
    cls = AGENTS[meta["agent"]]
    hz = args.hz if args.hz is not None else meta["env"]["hz"]
    agent = cls.load(path, hz=hz)
    print(
        f"{meta['agent']} trained on {meta['env']['task']} at {meta['env']['hz']:g} Hz, evaluated "
        f"at {hz:g} Hz, {count(args.episodes, 'episode')} per seed (deterministic policy)"
    )
    everything = []
    for i, seed in enumerate(agent.seeds):
        env = agent.envs[i]
        policy = agent.deterministic_policy(i)
        results = [
            run_episode(env, policy, seed=seed + EVAL_SEED_OFFSET + 10_000 + j)
            for j in range(args.episodes)
        ]
        returns = [r.discounted_return for r in results]
        everything += returns
        mean, half = mean_and_interval(returns)
        rate = np.mean([r.decisions_per_second for r in results])
        print(f"  seed {seed}: J = {mean:.4f} +- {half:.4f}  ({rate:.2f} decisions/s)")
    mean, half = mean_and_interval(everything)
    over = count(len(everything), "episode")
    print(f"  all: J = {mean:.4f} +- {half:.4f} (95% interval over {over})")
    return 0


def cmd_settings(args: argparse.Namespace) -> int:
    """Lists an agent's settings with defaults and allowed values."""
    from ctco.agents import AGENTS

    cls = AGENTS[args.agent]
    print(f"settings of {args.agent} (ctco train --set key=value):")
    for name, default, allowed, doc in describe(cls.config_class):
        print(f"  {name:<18} {default!s:<12} {doc} [{allowed}]")
    return 0


def with_settings(runs: list[RunSpec], pairs: list[str]) -> list[RunSpec]:
    """Every run with the ``key=value`` settings (replacing its own value of a key it sets),
    each checked against the run's agent first."""
    if not pairs:
        return runs
    from ctco.agents import AGENTS

    out = []
    for run in runs:
        cls = AGENTS[run.agent].config_class
        given = parse_settings(cls, list(pairs))  # names a bad key or value
        make_config(cls, {**dict(run.settings), **given})  # names a value out of range
        out.append(run.with_settings(given))
    return out


def cmd_sweep(args: argparse.Namespace) -> int:
    """Runs (or lists) an experiment's runs; finished runs are kept, half-finished resumed."""
    from ctco.experiments.specs import experiment
    from ctco.experiments.sweep import (
        check_own_folders,
        in_start_order,
        plan_runs,
        run_sweep,
        seeds_first,
        status_of,
    )

    spec = experiment(args.name)
    if args.extend and args.minutes is None:
        raise ValueError("--extend needs --minutes: the longer budget to train the runs on to")
    runs = spec.runs(
        seeds=args.seeds,
        minutes=args.minutes,
        hz=args.hz,
        tasks=args.tasks,
        agents=args.agents,
        labels=args.configs,
    )
    runs = with_settings(runs, args.set or [])
    check_own_folders(runs)
    out = pathlib.Path(args.out or spec.default_folder)
    runs = plan_runs(runs, out, args.seeds_per_run, args.extend)
    if args.order == "seeds":
        runs = seeds_first(runs)
    if args.dry_run:
        print(f"{spec.title}: {count(len(runs), 'run')} in {out}, in the order a sweep starts them")
        for status in in_start_order([status_of(run, out, args.extend) for run in runs]):
            run = status.spec
            print(
                f"  {run.folder:<48} {run.label:<28} seeds {list(run.seeds)}, "
                f"{run.minutes:g} task-min  [{status.state}]"
            )
        return 0
    if not runs:
        from ctco.experiments.plots import plot_rbf_basis

        out.mkdir(parents=True, exist_ok=True)
        figures = plot_rbf_basis(out) if spec.name == "fig4_2" else []
        print(f"{spec.title}: nothing to train; drew {', '.join(map(str, figures)) or 'nothing'}")
        return 0
    result = run_sweep(
        runs,
        out,
        backend=args.backend,
        workers=args.workers,
        address=args.address,
        retry_failed=args.retry_failed,
        extend=args.extend,
        checkpoint_every=None if args.checkpoint_every == 0 else args.checkpoint_every,
    )
    print(f"{len(result.done)} of {len(runs)} runs done in {out}")
    for name, error in result.failed.items():
        print(f"  failed: {name}: {error} (see {out / name / 'error.txt'})")
    return 1 if result.failed or result.skipped_failed else 0


def cmd_report(args: argparse.Namespace) -> int:
    """Turns a sweep folder into the thesis' tables and figures (report.md, PNG, PDF)."""
    from ctco.experiments.report import publish_report, write_report

    page = publish_report(args.sweep, args.write) if args.write else None
    path = pathlib.Path(args.sweep) / "report.md" if page else write_report(args.sweep)
    print(path.read_text())
    print(f"wrote {path} and its figures")
    if page:
        print(f"wrote {page} (block report-{path.parent.name}, figures in its images/)")
    return 0


def cmd_archive(args: argparse.Namespace) -> int:
    """Copies a sweep's finished runs without their checkpoints, to keep in version control."""
    from ctco.experiments.sweep import archive_sweep

    copied = archive_sweep(args.sweep, args.dest, models=args.models)
    print(f"copied {len(copied)} finished runs of {args.sweep} to {args.dest}")
    for name in copied:
        print(f"  {name}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from ctco.core.markdown import replace_block
    from ctco.experiments import bench

    report = bench.run(args.quick, say=lambda line: print(line, flush=True))
    print()
    print(report)
    if args.write:  # a GPU run goes to its own table, next to the CPU one
        block = "ctco-bench" if bench.backend() == "cpu" else "ctco-bench-gpu"
        print(f"\nwrote {replace_block(args.write, block, report)}")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """CTCO at 50 and 500 Hz side by side in about two minutes (see `ctco.demo`)."""
    from ctco import demo

    out = pathlib.Path(args.out)
    results = demo.run_demo(out, tuple(args.hz), args.minutes, progress=not args.no_progress)
    print()
    print(demo.table(results, args.minutes))
    print(f"\nlearning curves: {demo.plot(results, out)}; run folders: {out}/<rate>hz")
    return 0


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
    p.set_defaults(func=cmd_eval)

    p = sub.add_parser("sweep", help="run a named experiment of the thesis (see --dry-run)")
    p.add_argument("name", help=", ".join(EXPERIMENTS))
    p.add_argument("--seeds", type=parse_seeds, help="e.g. 0-4 (default: the thesis' 30)")
    p.add_argument("--minutes", type=_positive_float, help="task minutes (default: 400)")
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


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if getattr(args, "realtime", False):
        import os

        from ctco.core.jax_cache import SINGLE_THREADED_XLA

        os.environ.setdefault("XLA_FLAGS", SINGLE_THREADED_XLA)  # before JAX's first computation
    if args.command in ("train", "eval", "bench", "demo"):  # a sweep's runs: in their processes
        from ctco.core.jax_cache import enable_compilation_cache

        enable_compilation_cache()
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


if __name__ == "__main__":
    sys.exit(main())
