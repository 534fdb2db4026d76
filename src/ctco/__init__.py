"""ctco: reinforcement learning with continuous-time continuous options (CTCO)."""

from ctco.envs import TASKS, ControlTask, make, task_names  # noqa: I001  (tasks first)
from ctco.agents import CTCO, DAC, SAC, CTCOConfig, FiGAR, Option

__version__ = "0.1.0"

__all__ = [
    "CTCO",
    "DAC",
    "SAC",
    "TASKS",
    "CTCOConfig",
    "ControlTask",
    "FiGAR",
    "Option",
    "__version__",
    "make",
    "task_names",
]
