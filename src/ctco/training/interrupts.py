"""Stopping a run cleanly: Ctrl-C, and the signal a sweep's runs get when the sweep dies, become
one stop request (the run stops at its next round and checkpoints); a second Ctrl-C aborts."""

from __future__ import annotations

import signal
import sys
import threading
from typing import Any

STOP_SIGNAL = signal.SIGUSR1
"""Asks a run to stop after this round and checkpoint, however often it arrives: unlike a
second Ctrl-C it never aborts. A sweep's runs get it when the sweep's process dies (Linux
sends the parent-death signal once per thread of the dead parent, so a Ctrl-C there would
arrive twice and abort)."""

_stop_signalled = threading.Event()


def _remember_stop(signum: int, frame: Any) -> None:
    _stop_signalled.set()


def listen_for_stop_signal() -> None:
    """Remembers `STOP_SIGNAL` from now on (its default action would end the process): a run
    that gets it before its loop starts stops at the loop's first round."""
    signal.signal(STOP_SIGNAL, _remember_stop)


def remember_ctrl_c() -> None:
    """Ctrl-C, until a loop listens, becomes a stop request that the loop's first round obeys:
    a KeyboardInterrupt raised while JAX imports or compiles can be lost (one that lands in a
    garbage-collection callback is ignored)."""
    signal.signal(signal.SIGINT, _remember_stop)


class StopOnInterrupt:
    """Turns Ctrl-C, and `STOP_SIGNAL` however often, into ``owner.stop_requested = True``
    (the owner stops at its next round and checkpoints); a second Ctrl-C raises
    KeyboardInterrupt at once."""

    def __init__(self, owner: Any, message: str = "stopping after this round") -> None:
        self.owner = owner
        self.message = message
        self.previous: dict[int, Any] = {}

    def __enter__(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        for signum, handler in ((signal.SIGINT, self._interrupt), (STOP_SIGNAL, self._stop)):
            self.previous[signum] = signal.getsignal(signum)
            signal.signal(signum, handler)
        if _stop_signalled.is_set():
            self._stop(STOP_SIGNAL, None)

    def _interrupt(self, signum: int, frame: Any) -> None:
        if self.owner.stop_requested:  # a second Ctrl-C stops at once
            raise KeyboardInterrupt
        print(f"\nctco: {self.message} (Ctrl-C again to abort)...", file=sys.stderr)
        self.owner.stop_requested = True

    def _stop(self, signum: int, frame: Any) -> None:
        _stop_signalled.set()
        if not self.owner.stop_requested:
            print(f"\nctco: asked to stop: {self.message}...", file=sys.stderr)
        self.owner.stop_requested = True

    def __exit__(self, *exc: object) -> None:
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)
