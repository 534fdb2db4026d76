"""ctco: reinforcement learning with continuous-time continuous options (CTCO).

``import ctco`` loads the task registry only; the agents (and with them JAX) load when one is
first asked for, so the command line and ``ctco.make`` start without JAX's import time.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ctco import _moved
from ctco.envs import TASKS, make, task_names

_moved.install()  # `import ctco.loop` and the other flat paths of before 2026-12 still work

if TYPE_CHECKING:
    from ctco.agents import CTCO, DAC, SAC, CTCOConfig, FiGAR, Option
    from ctco.envs import ControlTask
    from ctco.envs.timed_env import TimedEnv
    from ctco.training.callbacks import Callback, CallbackList, StopOnEvaluationReturn

__version__ = "0.1.0"

_LAZY = {
    "CTCO": "ctco.agents",
    "DAC": "ctco.agents",
    "SAC": "ctco.agents",
    "CTCOConfig": "ctco.agents",
    "FiGAR": "ctco.agents",
    "Option": "ctco.agents",
    "ControlTask": "ctco.envs",
    "TimedEnv": "ctco.envs.timed_env",
    "Callback": "ctco.training.callbacks",
    "CallbackList": "ctco.training.callbacks",
    "StopOnEvaluationReturn": "ctco.training.callbacks",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'ctco' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)


__all__ = [
    "CTCO",
    "DAC",
    "SAC",
    "TASKS",
    "CTCOConfig",
    "Callback",
    "CallbackList",
    "ControlTask",
    "FiGAR",
    "Option",
    "StopOnEvaluationReturn",
    "TimedEnv",
    "__version__",
    "make",
    "task_names",
]
