"""A decision: what an agent chose at one decision point, and the base-step actions it implies."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Decision:
    """One decision of an agent.

    Attributes:
        actions: the open-loop action sequence, shape ``(k, action_dim)``: one row per base step.
            The executor runs them in order and stops early if the episode ends.
        duration: the chosen duration in seconds (for SAC-like agents, one base step ``dt``).
        params: the decision's parameters as the learner stores them (e.g. CTCO's flat
            ``omega``; FiGAR's action); agent-specific, never read by the executor.
    """

    actions: NDArray[np.float64]
    duration: float
    params: NDArray[np.float64]

    @property
    def steps(self) -> int:
        """Base steps the decision asks for (``k``)."""
        return int(self.actions.shape[0])


class Policy(Protocol):
    """Anything that decides from an observation, episode by episode: `run_episode` calls
    ``reset()`` at every episode's start, where a policy with memory (DAC's options) forgets
    it and one without does nothing."""

    def reset(self) -> None: ...

    def decide(self, observation: Any) -> Decision: ...
