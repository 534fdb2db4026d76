"""The other commands: `ctco tasks`, `random`, `eval`, `settings`, `sweep`, `report`, `archive`,
`bench`, `demo`."""

from __future__ import annotations

import argparse
import math
import pathlib
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from ctco.core.config import describe, make_config, parse_settings
from ctco.core.markdown import count
from ctco.core.observations import ObservationLayout
from ctco.envs import TASKS, make
from ctco.envs.gymnasium_tasks import GYMNASIUM_TASKS
from ctco.experiments.specs import RunSpec
from ctco.training.run_dir import RunDir

if TYPE_CHECKING:
    pass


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


def cmd_eval(args: argparse.Namespace) -> int:
    """Evaluates a trained run's deterministic policy at any frequency."""
    from ctco.agents import AGENTS
    from ctco.agents.saving import read_saved
    from ctco.cli.train import parse_task_options
    from ctco.core.statistics import mean_and_interval
    from ctco.training.evaluate import run_episode
    from ctco.training.loop import EVAL_SEED_OFFSET

    run = pathlib.Path(args.run)
    path = RunDir(run).model if run.is_dir() else run
    meta, _ = read_saved(path)
    cls = AGENTS[meta["agent"]]
    hz = args.hz if args.hz is not None else meta["env"]["hz"]
    task = meta["env"]["task"]
    options = parse_task_options(task, args.option or [])
    settings = parse_settings(cls.config_class, args.set or [])
    agent = cls.load(path, hz=hz, options=options, settings=settings)
    changed = ", ".join(f"{k}={v}" for k, v in {**options, **settings}.items())
    print(
        f"{meta['agent']} trained on {task} at {meta['env']['hz']:g} Hz, evaluated "
        f"at {hz:g} Hz{' with ' + changed if changed else ''}, "
        f"{count(args.episodes, 'episode')} per seed (deterministic policy)"
    )
    everything, every_result = [], []
    for i, seed in enumerate(agent.seeds):
        env = agent.envs[i]
        policy = agent.deterministic_policy(i)
        results = [
            run_episode(env, policy, seed=seed + EVAL_SEED_OFFSET + 10_000 + j)
            for j in range(args.episodes)
        ]
        returns = [r.discounted_return for r in results]
        everything += returns
        every_result += results
        mean, half = mean_and_interval(returns)
        print(f"  seed {seed}: J = {mean:.4f} +- {half:.4f}  ({_pooled_text(results, agent)})")
    mean, half = mean_and_interval(everything)
    over = count(len(everything), "episode")
    print(
        f"  all: J = {mean:.4f} +- {half:.4f} (95% interval over {over}; "
        f"{_pooled_text(every_result, agent)})"
    )
    return 0


def _pooled_text(results: list[Any], agent: Any) -> str:
    """Decisions (and interruptions) per task second and the task's own measures."""
    from ctco.training.evaluate import Pooled

    pooled = Pooled.of(results)
    parts = [f"{pooled.decisions_per_second:.2f} decisions/s"]
    if agent.interrupts:
        parts.append(f"{pooled.interruptions_per_second:.2f} interruptions/s")
    parts += [f"{name} {value:.3f}" for name, value in pooled.measures.items()]
    return ", ".join(parts)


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

    against = args.against or []
    page = publish_report(args.sweep, args.write, against) if args.write else None
    path = pathlib.Path(args.sweep) / "report.md" if page else write_report(args.sweep, against)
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
