"""ctco: reinforcement learning with continuous-time continuous options (CTCO)."""

from ctco.envs import TASKS, ControlTask, make, task_names  # noqa: I001  (tasks first)
from ctco.agents import CTCO, CTCOConfig, Option

__version__ = "0.1.0"

__all__ = [
    "CTCO",
    "TASKS",
    "CTCOConfig",
    "ControlTask",
    "Option",
    "__version__",
    "make",
    "task_names",
]
