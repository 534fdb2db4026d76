"""The progress bar of a run in task seconds (tqdm), quiet where nobody watches."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

MOVE_EVERY = 0.1
"""Wall seconds between two moves of the bar (tqdm draws at most once a second anyway)."""


class ProgressBar:
    def __init__(self, total: float, enabled: bool) -> None:
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(
                total=round(total, 3),
                unit="task s",
                dynamic_ncols=True,
                mininterval=1.0 if sys.stderr.isatty() else 30.0,
                bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} task s "
                "[{elapsed}<{remaining}] {postfix}",
            )
        self.last_postfix = 0.0
        self.last_move = 0.0
        self.done: Callable[[], float] | None = None

    def update(self, done: Callable[[], float], postfix: Callable[[], str]) -> None:
        """Moves the bar to ``done()`` task seconds at most every `MOVE_EVERY` wall seconds,
        ``postfix()`` at most once a second (both are called only where there is a bar and
        then: a run at 500 Hz calls this 500 times a second); `close` moves it to the end."""
        if self.bar is None:
            return
        self.done = done
        now = time.perf_counter()
        if now - self.last_move < MOVE_EVERY:
            return
        self.last_move = now
        if now - self.last_postfix > 1.0:
            self.bar.set_postfix_str(postfix(), refresh=False)
            self.last_postfix = now
        self.bar.update(round(done(), 3) - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            if self.done is not None:
                self.bar.update(round(self.done(), 3) - self.bar.n)
            self.bar.close()
