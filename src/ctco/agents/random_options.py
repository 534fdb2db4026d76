"""A random-option policy: uniform RBF parameters in the action box and a uniform duration.

It is the reference "no learning" baseline of the continuous-time protocol: its decisions are
drawn in task time, so at the same seed it makes the same choices at 50 Hz and at 500 Hz.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np

from ctco.core.decision import Decision
from ctco.core.options import option_actions
from ctco.core.timing import check_positive


class RandomOptions:
    """Draws ``omega ~ U(low, high)`` per action dimension and RBF, and ``d ~ U(0, d_max]``."""

    def __init__(
        self,
        action_space: gymnasium.spaces.Box,
        dt: float,
        n_rbf: int = 3,
        d_max: float = 1.0,
        seed: int | None = None,
    ) -> None:
        self.low = np.asarray(action_space.low, dtype=np.float64)
        self.high = np.asarray(action_space.high, dtype=np.float64)
        self.dt = check_positive("dt", dt)
        self.n_rbf = int(n_rbf)
        self.d_max = check_positive("d_max", d_max)
        self.rng = np.random.default_rng(seed)

    def reset(self) -> None:
        """No memory: nothing to forget."""

    def decide(self, observation: Any) -> Decision:
        """A random option; ``observation`` is ignored."""
        omega = self.rng.uniform(self.low[:, None], self.high[:, None], (self.low.size, self.n_rbf))
        duration = self.d_max * (1.0 - self.rng.uniform())  # in (0, d_max]
        actions = option_actions(omega, duration, self.dt)
        return Decision(actions=actions, duration=duration, params=omega.ravel())
