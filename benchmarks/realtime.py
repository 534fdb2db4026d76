"""Real-time learning on the visual reacher against the simulated arm process.

    python benchmarks/realtime.py                 # print
    python benchmarks/realtime.py --write         # docs/realtime.md

At 25, 50 and 100 Hz, CTCO and SAC learn from images in real time (`ctco.training.realtime`) while
the arm runs in its own process at 1 kHz behind the ZeroMQ boundary. Per run: inference
latency, the action's lateness after the cycle's start (it includes reading the arm and its
image), missed deadlines (an action sent after its cycle ended) per thousand cycles,
gradient updates per second achieved while acting, and the transport's round trip. The
"learner off" rows (SAC with no update owed) are the actor alone: the difference is what
learning in a thread beside it costs the actor.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform

from _docs import publish

from ctco.core.jax_cache import SINGLE_THREADED_XLA

os.environ.setdefault(
    "XLA_FLAGS", SINGLE_THREADED_XLA
)  # as `ctco train --realtime`; before JAX runs

import ctco
from ctco.robot.reacher import RobotReacher
from ctco.robot.sim_arm import SimArmProcess
from ctco.training.realtime import RealTimeRunner

SETTINGS = {"encoder_channels": 8, "encoder_layers": 2, "batch_size": 64}
"""The reduced encoder of the reduced fig5_6 (the default one costs 5 s an update on one core)."""


def measure(arm: SimArmProcess, agent_name: str, hz: float, seconds: float, learn: bool) -> dict:
    cls = {"ctco": ctco.CTCO, "sac": ctco.SAC}[agent_name]
    settings = dict(SETTINGS)
    if not learn:
        settings["update_rate"] = 1e-9
    agent = cls("visual_reacher", hz=hz, seed=0, **settings)
    robot = arm.connect()
    try:
        result = RealTimeRunner(agent, RobotReacher(robot, hz)).run(seconds)
    finally:
        robot.disconnect()
    return result.summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="real seconds per run")
    parser.add_argument("--hz", type=float, nargs="+", default=[25.0, 50.0, 100.0])
    parser.add_argument(
        "--agents", nargs="+", default=["ctco:on", "sac:on", "sac:off"], help="agent:learner pairs"
    )
    parser.add_argument(
        "--ros", action="store_true", help="only the ROS 1 transport's round trip (needs rosmaster)"
    )
    parser.add_argument("--write", action="store_true")
    args = parser.parse_args()
    if args.ros:
        trips = ros_round_trips()
        line = (
            f"ROS 1 transport on loopback ({datetime.date.today().isoformat()}, "
            f"{platform.node()}): request/reply round trip p50 {trips['p50']:.2f} ms, "
            f"p99 {trips['p99']:.2f} ms over 300 `stats` requests. "
            "`python benchmarks/realtime.py --ros`."
        )
        publish([line], "realtime.md", "realtime-ros", args.write)
        return
    runs = [(a.split(":")[0], a.split(":")[1] == "on") for a in args.agents]
    lines = [
        f"Measured {datetime.date.today().isoformat()} on {platform.node()} "
        f"({platform.machine()}, {_cores()} cores), {args.seconds:g} s per run, images on, "
        f"settings {SETTINGS}, XLA_FLAGS={os.environ['XLA_FLAGS'] or '(none)'!r}. "
        "`python benchmarks/realtime.py`.",
        "",
        "| F | agent | learner | inference p50 / p99 (ms) | lateness p50 / p99 (ms) "
        "| missed per 1000 | updates/s | learner busy | round trip p50 / p99 (ms) |",
        "|---:|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    jitter = sleep_jitter()
    with SimArmProcess() as arm:
        for hz in args.hz:
            for agent_name, learn in runs:
                s = measure(arm, agent_name, hz, args.seconds, learn)
                lines.append(
                    f"| {hz:g} Hz | {agent_name} | {'on' if learn else 'off'} "
                    f"| {s['inference_p50_ms']:.2f} / {s['inference_p99_ms']:.2f} "
                    f"| {s['lateness_p50_ms']:.2f} / {s['lateness_p99_ms']:.2f} "
                    f"| {s['missed_per_1000_cycles']:.1f} | {s['updates_per_second']:.1f} "
                    f"| {s['learner_busy_fraction']:.0%} "
                    f"| {s['round_trip_p50_ms']:.2f} / {s['round_trip_p99_ms']:.2f} |"
                )
                print(lines[-1], flush=True)
        with arm.connect() as robot:
            stats = robot.stats()
    lines += [
        "",
        f"The machine itself: a bare 20 ms `time.sleep` wakes up late by {jitter[0]:.1f} ms at "
        f"p99 and {jitter[1]:.1f} ms at most (measured before the runs, nothing else running).",
        f"The arm process over all runs: {stats['ticks']:,} control ticks, "
        f"{stats['late_ticks']:,} run late (caught up within its loop), "
        f"{stats['skipped_ticks']:,} skipped, {stats['watchdog_stops']} watchdog stops.",
    ]
    publish(lines, "realtime.md", "realtime-numbers", args.write)


def ros_round_trips(calls: int = 300) -> dict[str, float]:
    """Round trips over the ROS 1 transport on loopback: a rosmaster, the arm node, `RosRobot`
    (request/reply of ``stats``; the state arrives on its own topic every 2 ms)."""
    import time

    import numpy as np

    from ctco.robot.ros import LoopbackRos, RosRobot

    with LoopbackRos():
        robot = RosRobot(timeout=2.0)
        robot.wait_for_arm()
        for _ in range(calls):
            robot.stats()
            time.sleep(0.005)
        trips = np.array(robot.round_trips) * 1000
        return {"p50": float(np.quantile(trips, 0.5)), "p99": float(np.quantile(trips, 0.99))}


def sleep_jitter(cycles: int = 500, period: float = 0.02) -> tuple[float, float]:
    """How late a bare ``time.sleep`` wakes up on this machine: p99 and max (ms)."""
    import time

    import numpy as np

    late = []
    for _ in range(cycles):
        start = time.perf_counter()
        time.sleep(period)
        late.append(time.perf_counter() - start - period)
    return float(np.quantile(late, 0.99) * 1000), float(np.max(late) * 1000)


def _cores() -> int:
    import os

    return len(os.sched_getaffinity(0))


if __name__ == "__main__":
    main()
