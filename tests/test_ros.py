"""The ROS 1 transport on loopback: a rosmaster, the simulated arm as a node, the task's side.

Skipped where rospy or rosmaster is missing (Debian: apt install python3-rospy python3-rosmaster
python3-std-msgs python3-sensor-msgs; `.ci/run` installs them)."""

import shutil
import time

import numpy as np
import pytest

from ctco.envs.visual_reacher import START_POSE
from ctco.robot.boundary import RobotError

try:
    from ctco.robot.ros import LoopbackRos, RosRobot, import_rospy

    import_rospy()
    HAVE_ROS = shutil.which("rosmaster") is not None
except ImportError:
    HAVE_ROS = False

pytestmark = pytest.mark.skipif(not HAVE_ROS, reason="needs rospy and rosmaster (Debian)")
WRIST = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.2])  # turns the camera: the TCP stays


def wait_until(condition, seconds: float) -> bool:
    """Whether ``condition`` holds within ``seconds``; a read that finds the state stale (the
    arm's node starved of CPU on a loaded machine: seen beside two training runs) is "not yet"."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            if condition():
                return True
        except RobotError:
            pass
        time.sleep(0.02)
    return False


@pytest.fixture(scope="module")
def ros():
    with LoopbackRos() as loopback:
        robot = RosRobot(timeout=1.0)
        robot.wait_for_arm()
        yield robot, loopback


def test_state_commands_and_resets_travel_over_ros(ros):
    robot, _ = ros
    state = robot.reset(START_POSE, seed=2)
    np.testing.assert_allclose(state.positions, START_POSE, atol=1e-9)
    for _ in range(30):
        robot.command(WRIST)
        time.sleep(0.01)
    state = robot.read(image=True)
    np.testing.assert_allclose(state.velocities, WRIST, atol=0.02)
    assert state.image.shape == (60, 80, 3) and state.image.dtype == np.uint8
    robot.stop()
    assert wait_until(lambda: np.abs(robot.read(False).velocities).max() < 0.01, 2.0)
    stats = robot.stats()
    # a latest-wins topic drops a command the node has not read yet: more on a loaded machine
    assert stats["commands"] >= 20 and robot.round_trips


def test_the_arm_node_refuses_nan_and_stops_on_its_watchdog(ros):
    robot, _ = ros
    robot.reset(START_POSE)
    before = robot.stats()
    robot.command(np.full(7, np.nan))
    time.sleep(0.05)  # the command topic keeps only the latest message
    robot.command(WRIST)  # one command, then silence
    time.sleep(0.4)  # > the 0.1 s command timeout
    after = robot.stats()
    assert after["rejected_commands"] == before["rejected_commands"] + 1
    assert after["watchdog_stops"] == before["watchdog_stops"] + 1
    assert np.abs(robot.read(False).velocities).max() < 0.01


def test_a_dead_arm_node_is_a_clear_error_within_the_timeout(ros):
    robot, loopback = ros
    robot.read(image=False)
    loopback.kill_node()
    time.sleep(0.6)  # the last state is older than max_age (0.25 s)
    with pytest.raises(RobotError, match=r"no joint state .* for 0\.25 s"):
        robot.read(image=False)
    start = time.perf_counter()
    with pytest.raises(RobotError, match="did not answer 'stop' within 1 s"):
        robot.stop()
    assert time.perf_counter() - start < 2.0
