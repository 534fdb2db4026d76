"""Stopping a run cleanly: Ctrl-C, and the signal a sweep's runs get when the sweep dies, become
one stop request (the run stops at its next round and checkpoints); a second Ctrl-C aborts."""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from typing import Any

STOP_SIGNAL = signal.SIGUSR1
"""Asks a run to stop after this round and checkpoint, however often it arrives: unlike a
second Ctrl-C it never aborts. A sweep's runs get it when the sweep's process dies (Linux
sends the parent-death signal once per thread of the dead parent, so a Ctrl-C there would
arrive twice and abort)."""


class _Flag:
    """A flag that signal handlers set. Not `threading.Event`, whose ``set`` takes a lock: a
    handler can run again inside itself (the parent-death signal comes once per thread of the
    dead sweep), and the inner one would wait forever on the lock the outer one holds."""

    def __init__(self) -> None:
        self.value = False

    def set(self) -> None:
        self.value = True

    def is_set(self) -> bool:
        return self.value

    def clear(self) -> None:
        self.value = False


_stop_signalled = _Flag()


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

    # Both handlers ask for the stop before they print: a signal that comes again while the
    # message is written finds the stop asked for, and says nothing.
    def _interrupt(self, signum: int, frame: Any) -> None:
        if self.owner.stop_requested:  # a second Ctrl-C stops at once
            raise KeyboardInterrupt
        self.owner.stop_requested = True
        _say(f"\nctco: {self.message} (Ctrl-C again to abort)...")

    def _stop(self, signum: int, frame: Any) -> None:
        _stop_signalled.set()
        if self.owner.stop_requested:
            return
        self.owner.stop_requested = True
        _say(f"\nctco: asked to stop: {self.message}...")

    def __exit__(self, *exc: object) -> None:
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)


def _say(message: str) -> None:
    """Prints from a signal handler. If the handler interrupted a write to stderr, that stream
    refuses a second writer (RuntimeError) and the message is dropped: the stop must not be."""
    with contextlib.suppress(RuntimeError, OSError):
        print(message, file=sys.stderr)
