"""The simulated arm process: the visual reacher's arm behind the robot boundary, at 1 kHz.

It plays the thesis' interface node (5.1.2): its own control loop at a fixed 1 kHz, paced by
the wall clock, holds the latest joint-velocity command (checked, clipped and guarded again
here, every millisecond) and answers the task's requests between ticks. A command older
than ``command_timeout`` stops the arm (the watchdog), so the arm halts when the agent's
process dies or hangs. The physics is the visual reacher's (same model, 1 ms steps).

Run it as its own process::

    python -m ctco.robot.sim_arm --address tcp://127.0.0.1:5555

or from Python with `SimArmProcess` (a context manager that starts it on a free port).
"""

from __future__ import annotations

import argparse
import select
import subprocess
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

import ctco.envs  # noqa: F401  (chooses the GL backend before mujoco is imported)
from ctco.envs.visual_reacher import START_POSE, ReacherOptions, visual_reacher
from ctco.robot.boundary import JOINTS, ArmState, check_command, finite_command
from ctco.robot.transport import RequestServer, Server, ZmqRobot, encode_state, require_zmq

CONTROL_DT = 0.001
"""The interface node's control period (s): 1 kHz."""
MAX_CATCH_UP = 100
"""Ticks run at once after a stall; beyond that the simulated time skips (and is counted)."""


class SimArm:
    """The arm's physics and its 1 kHz control law, without the transport."""

    def __init__(
        self, max_speed: float = 0.3, command_timeout: float = 0.1, fovy: float = 58.0
    ) -> None:
        if not command_timeout > 0:
            raise ValueError(f"command_timeout must be > 0 s, got {command_timeout!r}")
        self.physics, self.task = visual_reacher(
            np.random.RandomState(0), max_speed=max_speed, fovy=fovy
        )
        self.physics.model.opt.timestep = CONTROL_DT
        self.task.control_dt = CONTROL_DT
        self.options: ReacherOptions = self.task.options
        self.command_timeout = float(command_timeout)
        self.command = np.zeros(JOINTS)
        self.commanded_at = -np.inf
        self.counters = {
            "ticks": 0,
            "late_ticks": 0,
            "skipped_ticks": 0,
            "watchdog_stops": 0,
            "commands": 0,
            "rejected_commands": 0,
        }
        self.reset(START_POSE)

    @property
    def time(self) -> float:
        return float(self.physics.data.time)

    # ------------------------------------------------------------------------- control law
    def tick(self) -> None:
        """One millisecond: the watchdog, the guarded command, one physics step."""
        if self.command.any() and self.time - self.commanded_at > self.command_timeout:
            self.command = np.zeros(JOINTS)
            self.counters["watchdog_stops"] += 1
        self.task.before_step(self.command, self.physics)
        self.physics.step()
        self.counters["ticks"] += 1

    def set_command(self, velocities: Any) -> np.ndarray:
        if finite_command(velocities) is None:
            self.counters["rejected_commands"] += 1
        checked = check_command(velocities, self.options.max_speed)
        self.command = checked
        self.commanded_at = self.time
        self.counters["commands"] += 1
        return checked

    def read(self, image: bool) -> ArmState:
        data = self.physics.data
        return ArmState(
            self.time,
            data.qpos[:JOINTS].copy(),
            data.qvel[:JOINTS].copy(),
            self.task.current_image(self.physics).copy() if image else None,
        )

    def reset(self, pose: Sequence[float], seed: int | None = None) -> ArmState:
        """Places the bag (from ``seed``) and puts the arm at rest at ``pose``."""
        if len(pose) != JOINTS or not np.isfinite(pose).all():
            raise ValueError(f"a reset pose is {JOINTS} finite joint positions, got {pose!r}")
        if seed is not None:
            self.task.random.seed(seed)
        clock = self.time
        with self.physics.reset_context():
            self.task.initialize_episode(self.physics)
            self.physics.data.qpos[:JOINTS] = pose
        self.physics.data.time = clock  # the robot's clock runs on, as a real arm's does
        self.command = np.zeros(JOINTS)
        return self.read(image=False)

    # ----------------------------------------------------------------------------- requests
    def handle(self, request: dict[str, Any]) -> tuple[dict[str, Any], bytes | None]:
        op = request.get("op")
        if op == "read":
            return encode_state(self.read(bool(request.get("image", True))))
        if op == "command":
            return {"applied": self.set_command(request["velocities"]).tolist()}, None
        if op == "stop":
            self.command = np.zeros(JOINTS)
            return {}, None
        if op == "reset":
            return encode_state(self.reset(request["pose"], request.get("seed")))
        if op == "stats":
            return {**self.counters, "time": self.time}, None
        if op == "shutdown":
            self.command = np.zeros(JOINTS)
            return {}, None
        raise ValueError(f"unknown op {op!r}")


def serve(arm: SimArm, server: RequestServer) -> None:
    """The 1 kHz loop: as many ticks as the wall clock says are due, requests in between."""
    start = time.perf_counter()
    done = 0
    while not server.closed:
        due = int((time.perf_counter() - start) / CONTROL_DT) - done
        if due > 0:
            arm.counters["late_ticks"] += max(0, due - 1)
            run = min(due, MAX_CATCH_UP)
            for _ in range(run):
                arm.tick()
            arm.counters["skipped_ticks"] += due - run
            done += due
        server.serve_pending(arm.handle, timeout_ms=0 if due > 1 else 1)


def first_line(process: subprocess.Popen[str], timeout: float) -> str:
    """The first line a child process prints, or "" if none comes within ``timeout`` s."""
    assert process.stdout is not None
    ready, _, _ = select.select([process.stdout], [], [], timeout)
    return process.stdout.readline().strip() if ready else ""


class SimArmProcess:
    """Starts the simulated arm as its own process on a free localhost port.

    ``with SimArmProcess() as arm: robot = arm.connect()``; ``kill()`` ends it abruptly (for
    fault tests); leaving the block shuts it down.
    """

    def __init__(
        self, max_speed: float = 0.3, command_timeout: float = 0.1, start_timeout: float = 120.0
    ) -> None:
        try:
            require_zmq()  # both ends need it: say so here, not as a silent child
        except ImportError as missing:
            raise ValueError(str(missing)) from None
        self.process = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "ctco.robot.sim_arm",
                "--max-speed",
                str(max_speed),
                "--command-timeout",
                str(command_timeout),
            ],
            stdout=subprocess.PIPE,
            text=True,
        )
        line = first_line(self.process, start_timeout)
        if not line.startswith("ready "):
            self.process.kill()
            raise RuntimeError(
                f"the simulated arm did not start within {start_timeout:g} s (it said {line!r})"
            )
        self.endpoint = line.split()[1]

    def connect(self, timeout: float = 0.5) -> ZmqRobot:
        return ZmqRobot(self.endpoint, timeout=timeout)

    def kill(self) -> None:
        self.process.kill()
        self.process.wait()

    def close(self) -> None:
        if self.process.poll() is None:
            robot = self.connect(timeout=2.0)
            try:
                robot.shutdown()
            except Exception:
                self.process.kill()
            finally:
                robot.disconnect()
            self.process.wait(timeout=10)

    def __enter__(self) -> SimArmProcess:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--address",
        default="tcp://127.0.0.1:*",
        help="ZeroMQ address to bind (a * port picks a free one)",
    )
    parser.add_argument("--max-speed", type=float, default=0.3, help="joint speed limit, rad/s")
    parser.add_argument(
        "--command-timeout",
        type=float,
        default=0.1,
        help="seconds without a command before the arm stops",
    )
    args = parser.parse_args(argv)
    arm = SimArm(max_speed=args.max_speed, command_timeout=args.command_timeout)
    server = Server(args.address)
    print(f"ready {server.endpoint}", flush=True)
    try:
        serve(arm, server)
    finally:
        server.close()


if __name__ == "__main__":
    main()
