"""The thesis' experiments: named run specs (`specs`), the thesis' numbers (`thesis`), sweeps on
this machine or a Ray cluster (`sweep`), reports (`report`) and speed benchmarks (`bench`).

The names of `specs` are importable from here, as they were when this was one module.
"""

from ctco.experiments.specs import (
    AGENT_NAMES,
    EXPERIMENTS,
    THESIS_FREQUENCIES,
    THESIS_MINUTES,
    THESIS_SEEDS,
    Experiment,
    RunSpec,
    experiment,
    seeds_text,
    setting_text,
    split_seeds,
)

__all__ = [
    "AGENT_NAMES",
    "EXPERIMENTS",
    "THESIS_FREQUENCIES",
    "THESIS_MINUTES",
    "THESIS_SEEDS",
    "Experiment",
    "RunSpec",
    "experiment",
    "seeds_text",
    "setting_text",
    "split_seeds",
]
