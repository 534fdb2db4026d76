"""The robot boundary over ZeroMQ: a request-reply link between the task and the arm's process.

Each request is one JSON frame (``{"op": ..., ...}``); each reply a JSON frame, followed by
the raw bytes of the wrist image when the request asked for one. ``op`` is one of ``read``,
``command``, ``stop``, ``reset``, ``stats``, ``shutdown``; a reply with ``"error"`` carries
the robot side's refusal. The client (`ZmqRobot`) waits at most ``timeout`` seconds for any
reply and raises `RobotError` after that, so a dead or hung robot is noticed within a bounded
time; the arm's own watchdog stops it when commands stop arriving.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np

from ctco.robot.boundary import ArmState, Robot, RobotError

Handler = Callable[[dict[str, Any]], tuple[dict[str, Any], bytes | None]]


def require_zmq() -> Any:
    try:
        import zmq
    except ImportError as error:
        raise ImportError(
            "the robot transport (the simulated arm's process, a real robot) needs pyzmq: "
            'pip install "ctco[robot]" (or ".[robot]" in a checkout)'
        ) from error
    return zmq


def encode_state(state: ArmState) -> tuple[dict[str, Any], bytes | None]:
    header = {
        "time": state.time,
        "positions": state.positions.tolist(),
        "velocities": state.velocities.tolist(),
        "image_shape": None if state.image is None else list(state.image.shape),
    }
    return header, None if state.image is None else state.image.tobytes()


def decode_state(header: dict[str, Any], frames: Sequence[bytes]) -> ArmState:
    image = None
    if header.get("image_shape") is not None:
        image = np.frombuffer(frames[0], np.uint8).reshape(header["image_shape"])
    return ArmState(
        float(header["time"]),
        np.asarray(header["positions"], dtype=np.float64),
        np.asarray(header["velocities"], dtype=np.float64),
        image,
    )


class RequestServer(Protocol):
    """What the arm's loop serves requests through (ZeroMQ's `Server`, ROS's `RosServer`)."""

    closed: bool

    def serve_pending(self, handler: Handler, timeout_ms: int) -> int: ...


class Server:
    """The robot side: a REP socket on ``address`` (``*`` as the port picks a free one)."""

    def __init__(self, address: str = "tcp://127.0.0.1:*") -> None:
        zmq = require_zmq()
        self._zmq = zmq
        self.context = zmq.Context()
        self.socket = self.context.socket(zmq.REP)
        self.socket.setsockopt(zmq.LINGER, 0)
        self.socket.bind(address)
        self.endpoint: str = self.socket.getsockopt_string(zmq.LAST_ENDPOINT)
        self.closed = False

    def serve_pending(self, handler: Handler, timeout_ms: int) -> int:
        """Answers every request that arrives within ``timeout_ms`` (then without waiting);
        returns how many were answered."""
        served = 0
        while self.socket.poll(timeout_ms if served == 0 else 0):
            frames = self.socket.recv_multipart()
            request: dict[str, Any] = {}
            try:
                request = json.loads(frames[0])
                if not isinstance(request, dict):
                    raise ValueError(f"a request is a JSON object, got {request!r}")
                reply, payload = handler(request)
            except Exception as error:  # the robot refuses; it keeps serving
                reply, payload = {"error": f"{type(error).__name__}: {error}"}, None
            if isinstance(request, dict) and request.get("op") == "shutdown":
                self.closed = True
            header = json.dumps(reply).encode()
            self.socket.send_multipart([header] if payload is None else [header, payload])
            served += 1
        return served

    def close(self) -> None:
        self.socket.close()
        self.context.term()


class ZmqRobot(Robot):
    """A `Robot` whose arm is in another process, reached over ZeroMQ at ``endpoint``.

    Records the round-trip time of every request in ``round_trips`` (s).
    """

    def __init__(self, endpoint: str, timeout: float = 0.5) -> None:
        if not timeout > 0:
            raise ValueError(f"timeout must be > 0 s, got {timeout!r}")
        self._zmq = require_zmq()
        self.endpoint = endpoint
        self.timeout = float(timeout)
        self.context = self._zmq.Context.instance()  # shared: never terminated on its own
        self.socket = self._connect()
        self.round_trips: list[float] = []

    def _connect(self) -> Any:
        socket = self.context.socket(self._zmq.REQ)
        socket.setsockopt(self._zmq.LINGER, 0)
        socket.connect(self.endpoint)
        return socket

    def call(self, request: dict[str, Any]) -> tuple[dict[str, Any], list[bytes]]:
        """One request and its reply; `RobotError` when none comes within ``timeout``."""
        start = time.perf_counter()
        self.socket.send(json.dumps(request).encode())
        if not self.socket.poll(int(np.ceil(self.timeout * 1000))):
            self.socket.close()  # a REQ socket without its reply cannot send again
            self.socket = self._connect()
            raise RobotError(
                f"the robot at {self.endpoint} did not answer {request['op']!r} within "
                f"{self.timeout:g} s: is its process running?"
            )
        frames = self.socket.recv_multipart()
        self.round_trips.append(time.perf_counter() - start)
        reply = json.loads(frames[0])
        if "error" in reply:
            raise RobotError(
                f"the robot at {self.endpoint} refused {request['op']!r}: {reply['error']}"
            )
        return reply, frames[1:]

    def read(self, image: bool = True) -> ArmState:
        return decode_state(*self.call({"op": "read", "image": image}))

    def command(self, velocities: np.ndarray) -> None:
        self.call({"op": "command", "velocities": np.asarray(velocities, float).tolist()})

    def stop(self) -> None:
        self.call({"op": "stop"})

    def reset(self, pose: Sequence[float], seed: int | None = None) -> ArmState:
        return decode_state(*self.call({"op": "reset", "pose": list(pose), "seed": seed}))

    def stats(self) -> dict[str, Any]:
        """The robot side's counters (control ticks, late ticks, watchdog stops, ...)."""
        return self.call({"op": "stats"})[0]

    def shutdown(self) -> None:
        """Ends the robot's process (a simulated arm's; a real driver may refuse)."""
        self.call({"op": "shutdown"})

    def disconnect(self) -> None:
        """Closes the connection without a last request."""
        self.socket.close()

    def close(self) -> None:
        """Stops the arm (if it still answers) and disconnects."""
        try:
            self.stop()
        except RobotError:
            pass
        finally:
            self.disconnect()
