"""ctco: reinforcement learning with continuous-time continuous options (CTCO)."""

from ctco.envs import TASKS, ControlTask, make, task_names

__version__ = "0.1.0"

__all__ = ["TASKS", "ControlTask", "__version__", "make", "task_names"]
