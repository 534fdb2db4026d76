"""The visual reacher on a robot process: what `ctco train --task visual_reacher --realtime` drives.

``address`` None or ``"sim"`` starts the simulated arm in a process of its own (1 kHz, over
ZeroMQ) and closes it at the end; any other address connects to an arm's interface node that
is already running there.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

from ctco.robot.reacher import RobotReacher
from ctco.robot.sim_arm import SimArmProcess
from ctco.robot.transport import ZmqRobot


@contextlib.contextmanager
def reacher_on_robot(
    address: str | None, hz: float, options: dict[str, Any]
) -> Iterator[RobotReacher]:
    """The reacher task at ``hz`` on the robot at ``address``, with the task ``options``
    (``max_speed`` in rad/s, ``rho_threshold``) that apply to a robot."""
    if options.get("images") is False:
        raise ValueError(
            "on a robot the reward comes from the wrist camera: images=False is for in-process "
            "runs only"
        )
    speed = float(options.get("max_speed", 0.3))
    arm = None
    if address in (None, "sim"):
        arm = SimArmProcess(max_speed=speed)
        robot: Any = arm.connect()
    else:
        robot = ZmqRobot(address)
    task = RobotReacher(robot, hz, speed, float(options.get("rho_threshold", 0.0125)))
    try:
        yield task
    finally:
        if arm is not None:
            robot.disconnect()
            arm.close()
