"""The robot boundary: the safety layer, the simulated arm's 1 kHz loop, the ZeroMQ transport."""

import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

pytest.importorskip("zmq")

from ctco.envs.visual_reacher import JOINT_LIMITS, SAFETY_BOX, START_POSE
from ctco.robot.boundary import ArmState, RobotError, SafetyLayer
from ctco.robot.sim_arm import CONTROL_DT, SimArm, SimArmProcess
from ctco.robot.transport import ZmqRobot

MAX_SPEED = 0.3
# Over a process boundary: an arm process starved of CPU (tests beside other work on 2 cores)
# may answer late or see the agent's commands late; these margins keep such lateness from
# reading as a dead robot or a watchdog stop. The timeouts themselves are tested on their own.
REPLY_TIMEOUT = 10.0
PROCESS_COMMAND_TIMEOUT = 0.5


def tcp(arm: SimArm) -> np.ndarray:
    return arm.physics.data.site_xpos[arm.physics.model.site("tcp").id].copy()


def run_cycle(arm: SimArm, safety: SafetyLayer, command, dt: float) -> np.ndarray:
    """One base step as the real-time task does it: guard, send, let the arm run ``dt``."""
    sent = safety(arm.read(image=False), command)
    arm.set_command(sent)
    for _ in range(round(dt / CONTROL_DT)):
        arm.tick()
    return sent


def test_the_safety_layer_turns_malformed_commands_into_a_stop_and_clips_the_rest():
    safety = SafetyLayer(MAX_SPEED, 0.04)
    state = ArmState(0.0, np.array(START_POSE), np.zeros(7))
    for bad in ([np.nan] * 7, [1.0] * 6, "fast", [np.inf, 0, 0, 0, 0, 0, 0], None):
        assert np.array_equal(safety(state, bad), np.zeros(7))
    assert safety.rejected == 5
    sent = safety(state, np.array([5.0, -5.0, 0.1, 0.0, 0.0, 0.0, 0.0]))
    assert np.max(np.abs(sent)) <= MAX_SPEED + 1e-12
    broken = ArmState(0.0, np.array([np.nan, *START_POSE[1:]]), np.zeros(7))
    assert np.array_equal(safety(broken, np.full(7, 0.3)), np.zeros(7))  # no guard without q
    assert safety.rejected == 6


class NoGuard:
    """The arm side's guard switched off: only the workstation's safety layer protects."""

    def __call__(self, data, velocities):
        return velocities


@pytest.mark.parametrize("arm_guard", [True, False], ids=["both guards", "safety layer alone"])
@pytest.mark.parametrize("hz", [25, 100])
def test_the_safety_box_and_joint_limits_hold_under_random_and_adversarial_commands(hz, arm_guard):
    dt = 1.0 / hz
    arm, safety = SimArm(max_speed=MAX_SPEED), SafetyLayer(MAX_SPEED, dt)
    if not arm_guard:
        arm.tick()  # builds the arm's guard, then replaces it
        arm.task.guard = NoGuard()
    rng = np.random.default_rng(hz)
    low, high = np.array(SAFETY_BOX).T
    commands = [rng.uniform(-1, 1, 7) for _ in range(int(4 * hz))]  # random, 4 s
    for direction in np.eye(7):  # adversarial: every joint pushed to its limit, both ways
        commands += [MAX_SPEED * direction] * int(1.5 * hz) + [-MAX_SPEED * direction] * int(
            1.5 * hz
        )
    joint_low, joint_high = np.array(JOINT_LIMITS).T
    for command in commands:
        sent = run_cycle(arm, safety, command, dt)
        assert np.max(np.abs(sent)) <= MAX_SPEED + 1e-9
        p = tcp(arm)
        assert np.all(p >= low - 0.002) and np.all(p <= high + 0.002), p
        q = arm.physics.data.qpos[:7]
        assert np.all(q >= joint_low - 0.01) and np.all(q <= joint_high + 0.01)


def test_the_arm_tracks_a_command_and_its_watchdog_stops_it_when_commands_stop():
    arm = SimArm(max_speed=MAX_SPEED, command_timeout=0.1)
    command = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.2])  # the wrist turns: the TCP stays
    arm.set_command(command)
    for _ in range(90):
        arm.tick()
    np.testing.assert_allclose(arm.read(image=False).velocities, command, atol=0.01)
    for _ in range(60):  # 150 ms after the last command
        arm.tick()
    assert arm.counters["watchdog_stops"] == 1
    assert np.max(np.abs(arm.read(image=False).velocities)) < 0.01


def test_nan_and_out_of_range_commands_never_reach_the_actuators():
    arm = SimArm(max_speed=MAX_SPEED)
    arm.set_command([np.nan, 0, 0, 0, 0, 0, 0])
    arm.tick()
    assert np.array_equal(arm.physics.data.ctrl[:7], np.zeros(7))
    assert arm.counters["rejected_commands"] == 1
    arm.set_command([0, 0, 0, 0, 0, 0, 50.0])
    arm.tick()
    assert np.max(np.abs(arm.physics.data.ctrl[:7])) <= MAX_SPEED + 1e-12


@pytest.fixture(scope="module")
def arm_process():
    with SimArmProcess(max_speed=MAX_SPEED, command_timeout=PROCESS_COMMAND_TIMEOUT) as process:
        yield process


def test_the_transport_carries_state_commands_and_resets(arm_process):
    with arm_process.connect(timeout=REPLY_TIMEOUT) as robot:
        state = robot.reset(START_POSE, seed=1)
        np.testing.assert_allclose(state.positions, START_POSE)
        command = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.2])
        for _ in range(20):
            robot.command(command)
            time.sleep(0.01)
        state = robot.read(image=False)
        assert state.image is None
        np.testing.assert_allclose(state.velocities, command, atol=0.02)
        assert robot.stats()["commands"] >= 20
        assert len(robot.round_trips) >= 22


def test_the_arm_stops_when_the_agent_process_dies(arm_process):
    agent = textwrap.dedent(
        f"""
        import os, signal, time
        from ctco.robot.transport import ZmqRobot
        robot = ZmqRobot({arm_process.endpoint!r}, timeout={REPLY_TIMEOUT})  # a busy machine
        for _ in range(30):
            robot.command([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.25])
            time.sleep(0.01)
        os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    with arm_process.connect(timeout=REPLY_TIMEOUT) as robot:
        robot.reset(START_POSE)
        stops = robot.stats()["watchdog_stops"]
        done = subprocess.run([sys.executable, "-c", agent], capture_output=True, timeout=60)
        assert done.returncode == -9, done.stderr
        time.sleep(PROCESS_COMMAND_TIMEOUT + 0.5)  # longer than the watchdog's timeout
        assert np.max(np.abs(robot.read(image=False).velocities)) < 0.01
        assert robot.stats()["watchdog_stops"] >= stops + 1


def test_a_dead_robot_is_a_clear_error_within_the_timeout():
    process = SimArmProcess()
    robot = process.connect(timeout=REPLY_TIMEOUT)
    robot.read(image=False)
    process.kill()
    robot.timeout = 0.3
    start = time.perf_counter()
    with pytest.raises(RobotError, match=r"did not answer 'read' within 0\.3 s"):
        robot.read(image=False)
    assert time.perf_counter() - start < 1.0
    with pytest.raises(RobotError):  # and again: the link recovered its socket
        robot.command(np.zeros(7))
    robot.disconnect()


def test_the_robot_side_refuses_a_bad_request_with_its_reason(arm_process):
    robot = ZmqRobot(arm_process.endpoint, timeout=REPLY_TIMEOUT)
    with pytest.raises(RobotError, match=r"refused 'reset'.*7 finite joint positions"):
        robot.reset([0.0, 1.0])
    robot.read(image=False)  # still serving
    robot.disconnect()
