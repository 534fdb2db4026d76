"""`ctco bench`: speed and memory, side by side with the libraries users would pick instead.

Every number of one table is measured in the same run on the same machine, so the ratios mean
something even on a shared, noisy machine:

- gradient updates per second of the SAC learner: ctco vs Stable-Baselines3 (PyTorch) vs SBX
  (JAX), with the same networks (two 256x256 critics, 256x256 actor), batch 256 and the same
  algorithm (twin critics, learned temperature, Polyak targets);
- ctco's own learners (CTCO and SAC) for populations of S seeds, and their floating-point rate
  as a fraction of the machine's float32 matrix-multiply rate on the networks' layer shape;
- wall seconds per task-minute of training on cheetah at 50 and 500 Hz, once learning runs
  (ctco SAC, ctco CTCO, SB3 SAC; 50 gradient updates per task second for all three);
- peak memory of a 400-task-minute run at 500 Hz (a shortened run, extrapolated by the formula
  shown with it);
- decision latency: one ``predict_option`` on a single observation, p50 and p99, against the cycle
  times of 500 Hz (2 ms) and 100 Hz (10 ms).

SB3 and SBX come with the ``bench`` extra (``pip install "ctco[bench]"``); without them their
columns say "not installed". ``--quick`` runs short versions of everything (under two minutes).
The measurements themselves are in `ctco.experiments.speed`.
"""

from __future__ import annotations

import datetime
import os
import platform
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ctco.experiments.speed import (
    CYCLE_TIMES,
    WALL_TASK,
    backend,
    ctco_updates_per_second,
    ctco_wall_per_task_minute,
    filled_agent,
    flops_per_update,
    image_actor_latency,
    installed,
    library_updates_per_second,
    matmul_rate,
    memory_of_long_run,
    predict_latency,
    sb3_wall_per_task_minute,
)


@dataclass(frozen=True)
class Scale:
    """How long each measurement runs: ``quick`` for a look, ``full`` for docs/benchmarks.md."""

    sac_updates: int
    seeds: tuple[int, ...]
    population_agents: tuple[str, ...]
    wall_seconds: float
    memory_seconds: float
    latency_calls: int

    @staticmethod
    def of(quick: bool) -> Scale:
        if quick:
            return Scale(
                sac_updates=100,
                seeds=(1,),
                population_agents=("ctco",),
                wall_seconds=5.0,
                memory_seconds=2.0,
                latency_calls=200,
            )
        return Scale(
            sac_updates=600,
            population_agents=("ctco", "sac"),
            seeds=(1, 8, 30),
            wall_seconds=60.0,
            memory_seconds=60.0,
            latency_calls=2000,
        )


# ------------------------------------------------------------------------------------ report
def run(quick: bool, say: Callable[[str], None] = print) -> str:
    """Measures everything and returns the markdown report (tables with their context)."""

    scale = Scale.of(quick)
    if installed("torch"):  # one thread, as XLA's: two threads beside other work stall
        import torch  # (SB3 measured 1 update/s beside a sweep on this 2-core VM)

        torch.set_num_threads(1)
    sections = [_header(quick)]

    rate = matmul_rate()
    say(f"matmul rate: {rate / 1e9:.1f} GFLOP/s")
    sections.append(_sac_table(scale, rate, say))
    sections.append(_population_table(scale, rate, say))
    sections.append(_wall_table(scale, say))
    sections.append(_memory_table(scale, say))
    sections.append(_latency_table(scale, say))
    if backend() == "cpu":
        sections.append(
            "No GPU was at hand for this run: the population table on a GPU (S = 30) is "
            "measured only where one is (`ctco bench --write` on a machine whose JAX sees a "
            "GPU runs every learner there and writes its own table)."
        )
    return "\n\n".join(sections)


def _header(quick: bool) -> str:
    import jax
    import mujoco

    versions = [f"jax {jax.__version__}", f"mujoco {mujoco.__version__}"]
    for module in ("stable_baselines3", "sbx", "torch"):
        if installed(module):
            versions.append(f"{module} {__import__(module).__version__}")
    threads = (
        f"XLA_FLAGS={os.environ['XLA_FLAGS']!r}"
        if "XLA_FLAGS" in os.environ
        else ("XLA with its default threads")
    )
    if installed("torch"):
        import torch

        threads += f", torch with {torch.get_num_threads()} thread(s)"
    return (
        f"Measured {datetime.date.today().isoformat()} on {platform.node() or 'this machine'} "
        f"({os.cpu_count()} cores, {platform.machine()}, Python {platform.python_version()}; "
        f"{', '.join(versions)}); JAX backend {backend()} ({jax.devices()[0].device_kind}); "
        f"{threads}. `ctco bench{' --quick' if quick else ''}`."
    )


def _sac_table(scale: Scale, matmul: float, say: Callable[[str], None]) -> str:
    model = filled_agent("sac", WALL_TASK, 50, 1)
    flops = flops_per_update(model)
    ours = ctco_updates_per_second(model, scale.sac_updates)
    say(f"ctco SAC: {ours:.0f} updates/s")
    rows = [("ctco SAC (JAX)", ours)]
    for library, module, label in (
        ("sb3", "stable_baselines3", "SB3 SAC (PyTorch)"),
        ("sbx", "sbx", "SBX SAC (JAX)"),
    ):
        if not installed(module):
            rows.append((label, float("nan")))
            continue
        rate = library_updates_per_second(library, scale.sac_updates)
        say(f"{label}: {rate:.0f} updates/s")
        rows.append((label, rate))
    lines = [
        "### SAC gradient updates per second (batch 256, 256x256 actor and twin critics)",
        "",
        "| learner | updates/s | ctco's rate / this |",
        "|---|---:|---:|",
    ]
    for label, rate in rows:
        shown = "not installed" if np.isnan(rate) else f"{rate:,.0f}"
        ratio = "" if np.isnan(rate) else f"{ours / rate:.2f}x"
        lines.append(f"| {label} | {shown} | {ratio} |")
    lines += ["", _limit_text(flops, matmul, rows)]
    return "\n".join(lines)


def _limit_text(flops: float, rate: float, rows: list[tuple[str, float]]) -> str:
    """What the machine allows: the update's FLOPs at the matmul rate of the layer shape."""
    text = (
        f"One update is {flops / 1e6:,.0f} MFLOP (XLA's count for ctco's compiled update; the "
        f"algorithm and networks are the same in all three). At the float32 matmul rate of the "
        f"layer shape measured in this run, {rate / 1e9:.1f} GFLOP/s, its matrix products alone "
        f"take {1e3 * flops / rate:.1f} ms: about **{rate / flops:,.0f} updates/s** for any "
        f"implementation; ctco runs at {100 * rows[0][1] * flops / rate:.0f}% of that."
    )
    sb3 = dict(rows).get("SB3 SAC (PyTorch)", float("nan"))
    if not np.isnan(sb3):
        text += (
            f" Three times SB3's rate would need {3 * sb3 * flops / 1e9:.0f} GFLOP/s "
            f"({3 * sb3 * flops / rate:.2g}x the matmul rate)."
        )
    return text


def _population_table(scale: Scale, rate: float, say: Callable[[str], None]) -> str:
    lines = [
        "### ctco learners: populations of S seeds in one process (vmap)",
        "",
        f"float32 matmul rate of the layer shape (256x256, batch 256): {rate / 1e9:.1f} GFLOP/s.",
        "",
        "| agent | S | seed-updates/s | per seed | MFLOP per update | GFLOP/s | of matmul rate |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for agent in scale.population_agents:
        for seeds in scale.seeds:
            model = filled_agent(agent, "point_mass", 50, seeds)
            flops = flops_per_update(model)
            ups = ctco_updates_per_second(model, max(64, scale.sac_updates // seeds))
            say(f"{agent} S={seeds}: {ups:.0f} seed-updates/s")
            lines.append(
                f"| {agent} | {seeds} | {ups:,.0f} | {ups / seeds:,.0f} | {flops / 1e6:,.0f} "
                f"| {ups * flops / 1e9:.1f} | {100 * ups * flops / rate:.0f}% |"
            )
    return "\n".join(lines)


def _wall_table(scale: Scale, say: Callable[[str], None]) -> str:
    lines = [
        f"### Wall seconds per task-minute on {WALL_TASK}, learning at 50 updates per task second",
        "",
        f"Measured over {scale.wall_seconds:g} task seconds once learning runs.",
        "",
        "| learner | 50 Hz | 500 Hz | 500 Hz / 50 Hz |",
        "|---|---:|---:|---:|",
    ]
    learners: list[tuple[str, Callable[[float], float]]] = [
        ("ctco CTCO", lambda hz: ctco_wall_per_task_minute("ctco", hz, scale.wall_seconds)),
        ("ctco SAC", lambda hz: ctco_wall_per_task_minute("sac", hz, scale.wall_seconds)),
    ]
    if installed("stable_baselines3"):
        learners.append(("SB3 SAC", lambda hz: sb3_wall_per_task_minute(hz, scale.wall_seconds)))
    for label, measure in learners:
        low, high = measure(50.0), measure(500.0)
        say(f"{label}: {low:.1f} s / task-min at 50 Hz, {high:.1f} at 500 Hz")
        lines.append(f"| {label} | {low:.1f} | {high:.1f} | {high / low:.2f}x |")
    return "\n".join(lines)


def _memory_table(scale: Scale, say: Callable[[str], None]) -> str:
    lines = [
        "### Peak memory of a 400-task-minute run at 500 Hz (cheetah, one seed)",
        "",
        "`peak(400 min) = peak(t) + bytes_per_row * (min(rows(400 min), replay_size) - rows(t))`,"
        f" from a {scale.memory_seconds:g}-task-second run (peak RSS of its process).",
        "",
        "| agent | rows after t | bytes per row | rows at 400 min (capped) | peak at t | "
        "peak at 400 min |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for agent in ("ctco", "sac"):
        m = memory_of_long_run(agent, 500.0, scale.memory_seconds)
        say(f"{agent}: {m['peak_long'] / 2**30:.2f} GiB at 400 task-minutes")
        lines.append(
            f"| {agent} | {m['rows']:,.0f} | {m['bytes_per_row']:,.0f} | {m['rows_long']:,.0f} "
            f"| {m['rss_end'] / 2**20:,.0f} MiB | {m['peak_long'] / 2**30:.2f} GiB |"
        )
    return "\n".join(lines)


def _latency_table(scale: Scale, say: Callable[[str], None]) -> str:
    lines = [
        "### Decision latency: one decision on one observation",
        "",
        "| what | p50 (ms) | p99 (ms) | p99 / 2 ms (500 Hz) | p99 / 10 ms (100 Hz) |",
        "|---|---:|---:|---:|---:|",
    ]
    measured = [
        (f"{agent} `predict_option`, state", predict_latency(agent, scale.latency_calls))
        for agent in ("ctco", "sac")
    ]
    measured.append(
        ("image policy forward, 60x80 RGB + 14 joints", image_actor_latency(scale.latency_calls))
    )
    for label, (p50, p99) in measured:
        say(f"{label}: p50 {1e3 * p50:.2f} ms, p99 {1e3 * p99:.2f} ms")
        lines.append(
            f"| {label} | {1e3 * p50:.2f} | {1e3 * p99:.2f} | "
            f"{p99 / CYCLE_TIMES['500 Hz']:.2f} | {p99 / CYCLE_TIMES['100 Hz']:.2f} |"
        )
    lines.append("")
    lines.append(
        "The image row is the forward pass of the visual reacher's planned policy (`ImageEncoder` "
        "and Gaussian heads, new image each call); the agents that use it come with that task."
    )
    return "\n".join(lines)
