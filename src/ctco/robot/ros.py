"""The robot boundary over ROS 1, as the thesis' robot spoke it (optional: needs rospy).

Topics, under a namespace (``/ctco_arm`` by default):

- ``command`` (std_msgs/Float64MultiArray, 7 joint velocities): the task's commands, as a
  ros_control ``JointGroupVelocityController`` takes them;
- ``joint_states`` (sensor_msgs/JointState): the arm's state, published by the arm's node
  every ``state_period`` (2 ms);
- ``wrist/image_raw`` (sensor_msgs/Image, rgb8, 80 x 60): the wrist camera, every
  ``image_period`` (10 ms: a 100 Hz camera);
- ``request`` / ``reply`` (std_msgs/String, JSON with an ``id``): ``stop``, ``reset`` and
  ``stats``, answered by the arm's node (ROS 1 services would need generated service types).

`RosArmNode` puts the simulated arm (`ctco.robot.sim_arm.SimArm`) on these topics with the
same 1 kHz loop and watchdog as the ZeroMQ process (``python -m ctco.robot.ros --node``);
`RosRobot` is the task's side. A real arm's ROS driver that publishes and subscribes the same
topics works with `RosRobot` unchanged.

rospy comes from Debian's packages (``apt install python3-rospy python3-rosmaster
python3-std-msgs python3-sensor-msgs``), which install for the system's Python 3; when rospy
is not importable, Debian's package folder is added to the path (same Python minor version).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import queue
import sys
import threading
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from ctco.robot.boundary import ArmState, Robot, RobotError

DEBIAN_PACKAGES = "/usr/lib/python3/dist-packages"
"""Where Debian's python3-* packages install (rospy and the message packages)."""
JOINT_NAMES = [f"joint{i}" for i in range(1, 8)]


def import_rospy() -> Any:
    """rospy, from this environment or from Debian's packages; ImportError with the fix."""
    try:
        import rospy
    except ImportError:
        if DEBIAN_PACKAGES not in sys.path:
            sys.path.append(DEBIAN_PACKAGES)
        try:
            import rospy
        except ImportError as error:
            raise ImportError(
                "the ROS 1 transport needs rospy: apt install python3-rospy python3-rosmaster "
                "python3-std-msgs python3-sensor-msgs"
            ) from error
    return rospy


def _messages() -> tuple[Any, Any, Any, Any]:
    import_rospy()
    from sensor_msgs.msg import Image, JointState
    from std_msgs.msg import Float64MultiArray, String

    return Float64MultiArray, String, JointState, Image


class RosServer:
    """The arm's side: turns the topics into requests for `ctco.robot.sim_arm.serve`'s loop
    (rospy's callbacks only queue them; the loop's thread runs them between ticks) and
    publishes the state and the image when they are due."""

    def __init__(
        self, namespace: str = "/ctco_arm", state_period: float = 0.002, image_period: float = 0.01
    ) -> None:
        rospy = import_rospy()
        self.rospy = rospy
        floats, string, joint_state, image = _messages()
        self._joint_state, self._image, self._string = joint_state, image, string
        self.requests: queue.Queue[dict[str, Any]] = queue.Queue()
        self.state = rospy.Publisher(f"{namespace}/joint_states", joint_state, queue_size=1)
        self.camera = rospy.Publisher(f"{namespace}/wrist/image_raw", image, queue_size=1)
        self.replies = rospy.Publisher(f"{namespace}/reply", string, queue_size=10)
        rospy.Subscriber(
            f"{namespace}/command",
            floats,
            lambda m: self.requests.put({"op": "command", "velocities": list(m.data)}),
            queue_size=1,
        )
        rospy.Subscriber(
            f"{namespace}/request", string, lambda m: self.requests.put(json.loads(m.data))
        )
        self.state_period, self.image_period = state_period, image_period
        self._next_state = self._next_image = 0.0
        self.closed = False

    def serve_pending(self, handler: Any, timeout_ms: int) -> int:
        now = time.perf_counter()
        if now >= self._next_state:
            image = now >= self._next_image
            self._publish(*handler({"op": "read", "image": image}))
            self._next_state = now + self.state_period
            if image:
                self._next_image = now + self.image_period
        served = 0
        try:
            request = self.requests.get(timeout=timeout_ms / 1000)
            while True:
                try:
                    reply, _ = handler(request)
                except Exception as error:  # the arm refuses; its loop and watchdog go on
                    reply = {"error": f"{type(error).__name__}: {error}"}
                if "id" in request:
                    self.replies.publish(self._string(json.dumps({**reply, "id": request["id"]})))
                if request.get("op") == "shutdown":
                    self.closed = True
                served += 1
                request = self.requests.get_nowait()
        except queue.Empty:
            pass
        if self.rospy.is_shutdown():
            self.closed = True
        return served

    def _publish(self, header: dict[str, Any], payload: bytes | None) -> None:
        state = self._joint_state()
        state.header.stamp = self.rospy.Time.from_sec(header["time"])
        state.name = JOINT_NAMES
        state.position, state.velocity = header["positions"], header["velocities"]
        self.state.publish(state)
        if payload is not None:
            height, width, _ = header["image_shape"]
            image = self._image(height=height, width=width, encoding="rgb8", step=3 * width)
            image.header.stamp = state.header.stamp
            image.data = payload
            self.camera.publish(image)

    def close(self) -> None:
        self.closed = True


class RosRobot(Robot):
    """A `Robot` on ROS 1 topics (see the module's docs); the latest state and image are kept
    as they arrive, and a read raises `RobotError` when they are older than ``max_age`` (the
    arm publishes them every 2 and 10 ms); a request waits at most ``timeout`` for its reply."""

    def __init__(
        self,
        namespace: str = "/ctco_arm",
        timeout: float = 0.5,
        max_age: float = 0.25,
        node_name: str = "ctco_task",
    ) -> None:
        rospy = import_rospy()
        self.rospy = rospy
        floats, string, joint_state, image = _messages()
        if not rospy.core.is_initialized():
            rospy.init_node(node_name, anonymous=True, disable_signals=True)
        self.namespace, self.timeout, self.max_age = namespace, float(timeout), float(max_age)
        self._floats, self._string = floats, string
        self._lock = threading.Lock()
        self._state: tuple[float, ArmState] | None = None
        self._frame: tuple[float, np.ndarray, float] | None = None
        """(arrival, image, the robot's stamp)"""
        self._replies: dict[int, dict[str, Any]] = {}
        self._reply_ready = threading.Condition(self._lock)
        self._next_id = 0
        self.commands = rospy.Publisher(f"{namespace}/command", floats, queue_size=1)
        self.requests = rospy.Publisher(f"{namespace}/request", string, queue_size=10)
        self._subscribers = [
            rospy.Subscriber(
                f"{namespace}/joint_states", joint_state, self._on_state, queue_size=1
            ),
            rospy.Subscriber(f"{namespace}/wrist/image_raw", image, self._on_image, queue_size=1),
            rospy.Subscriber(f"{namespace}/reply", string, self._on_reply),
        ]
        self.round_trips: list[float] = []

    def wait_for_arm(self, timeout: float = 30.0) -> None:
        """Blocks until the arm's node is connected both ways (ROS connects lazily)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if (
                self._state is not None
                and self.requests.get_num_connections() > 0
                and self.commands.get_num_connections() > 0
            ):
                return
            time.sleep(0.05)
        raise RobotError(f"no arm on {self.namespace} within {timeout:g} s: is its node running?")

    # ----------------------------------------------------------------------------- callbacks
    def _on_state(self, m: Any) -> None:
        names = list(m.name)
        if names and names != JOINT_NAMES:  # a driver's order (or extra joints, e.g. fingers)
            if not set(JOINT_NAMES) <= set(names):
                return  # not this arm's state: the read times out with its message
            order = [names.index(n) for n in JOINT_NAMES]
            position, velocity = np.array(m.position)[order], np.array(m.velocity)[order]
        elif len(m.position) == len(JOINT_NAMES):
            position, velocity = np.array(m.position), np.array(m.velocity)
        else:
            return
        state = ArmState(m.header.stamp.to_sec(), position, velocity)
        with self._lock:
            self._state = (time.monotonic(), state)

    def _on_image(self, m: Any) -> None:
        frame = np.frombuffer(m.data, np.uint8).reshape(m.height, m.width, 3)
        with self._lock:
            self._frame = (time.monotonic(), frame, m.header.stamp.to_sec())

    def _on_reply(self, m: Any) -> None:
        reply = json.loads(m.data)
        with self._reply_ready:
            self._replies[int(reply.pop("id"))] = reply
            self._reply_ready.notify_all()

    # ---------------------------------------------------------------------------- the calls
    def read(self, image: bool = True) -> ArmState:
        with self._lock:
            state, frame = self._state, self._frame
        now = time.monotonic()
        if state is None or now - state[0] > self.max_age:
            raise RobotError(
                f"no joint state on {self.namespace}/joint_states for "
                f"{self.max_age:g} s: is the arm's node running?"
            )
        if not image:
            return state[1]
        if frame is None or now - frame[0] > self.max_age:
            raise RobotError(f"no image on {self.namespace}/wrist/image_raw for {self.max_age:g} s")
        s = state[1]
        return ArmState(s.time, s.positions, s.velocities, frame[1])

    def command(self, velocities: np.ndarray) -> None:
        self.commands.publish(self._floats(data=np.asarray(velocities, float).tolist()))

    def call(self, request: dict[str, Any]) -> dict[str, Any]:
        """A request on ``request`` and its reply on ``reply``; `RobotError` after ``timeout``."""
        start = time.perf_counter()
        with self._reply_ready:
            self._next_id += 1
            ident = self._next_id
        self.requests.publish(self._string(json.dumps({**request, "id": ident})))
        with self._reply_ready:
            answered = self._reply_ready.wait_for(lambda: ident in self._replies, self.timeout)
            if not answered:
                raise RobotError(
                    f"the arm on {self.namespace} did not answer {request['op']!r} "
                    f"within {self.timeout:g} s: is its node running?"
                )
            reply = self._replies.pop(ident)
        self.round_trips.append(time.perf_counter() - start)
        if "error" in reply:
            raise RobotError(
                f"the arm on {self.namespace} refused {request['op']!r}: {reply['error']}"
            )
        return reply

    def stop(self) -> None:
        self.call({"op": "stop"})

    def reset(self, pose: Sequence[float], seed: int | None = None) -> ArmState:
        reset_at = float(self.call({"op": "reset", "pose": list(pose), "seed": seed})["time"])
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:  # the first state and image stamped after the reset
            with self._lock:
                state, frame = self._state, self._frame
            if state and frame and state[1].time >= reset_at and frame[2] >= reset_at:
                return state[1]
            time.sleep(0.001)
        raise RobotError(
            f"no state from {self.namespace} after the reset within {self.timeout:g} s"
        )

    def stats(self) -> dict[str, Any]:
        return self.call({"op": "stats"})

    def close(self) -> None:
        with contextlib.suppress(RobotError):
            self.stop()
        for subscriber in self._subscribers:
            subscriber.unregister()
        self.commands.unregister()
        self.requests.unregister()


class LoopbackRos:
    """A rosmaster on a free localhost port and the simulated arm's node, for trying the ROS
    transport on one machine (and for the tests): ``with LoopbackRos() as ros: RosRobot()``.

    Points this process's ``ROS_MASTER_URI`` at the new master; ``kill_node()`` ends the
    arm's node abruptly (fault tests)."""

    def __init__(self, start_timeout: float = 120.0) -> None:
        import os
        import socket
        import subprocess

        from ctco.robot.sim_arm import first_line

        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        os.environ.update(
            ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_IP="127.0.0.1", ROS_HOSTNAME="127.0.0.1"
        )
        self.master = subprocess.Popen(
            ["rosmaster", "--core", "-p", str(port)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        self.node = subprocess.Popen(
            [sys.executable, "-m", "ctco.robot.ros", "--node"], stdout=subprocess.PIPE, text=True
        )
        if not first_line(self.node, start_timeout).startswith("ready"):
            self.close()
            raise RuntimeError(f"the simulated arm's ROS node did not start in {start_timeout:g} s")

    def kill_node(self) -> None:
        self.node.kill()
        self.node.wait()

    def close(self) -> None:
        for process in (self.node, self.master):
            process.kill()
            process.wait()

    def __enter__(self) -> LoopbackRos:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def main(argv: Sequence[str] | None = None) -> None:
    """``python -m ctco.robot.ros --node``: the simulated arm as a ROS 1 node."""
    from ctco.robot.sim_arm import SimArm, serve

    parser = argparse.ArgumentParser(description="the simulated arm as a ROS 1 node")
    parser.add_argument("--node", action="store_true", required=True)
    parser.add_argument("--namespace", default="/ctco_arm")
    parser.add_argument("--max-speed", type=float, default=0.3)
    parser.add_argument("--command-timeout", type=float, default=0.1)
    args = parser.parse_args(argv)
    rospy = import_rospy()
    rospy.init_node("ctco_arm", disable_signals=True)
    arm = SimArm(max_speed=args.max_speed, command_timeout=args.command_timeout)
    server = RosServer(args.namespace)
    print(f"ready {args.namespace}", flush=True)
    serve(arm, server)
    rospy.signal_shutdown("done")


if __name__ == "__main__":
    main()
