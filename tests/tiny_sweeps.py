"""Tiny sweeps shared by the sweep tests: configurations of one network shape, so that they
share compiled programs, and a run folder's episodes in a comparable order."""

import numpy as np

from ctco.experiments.specs import RunSpec
from ctco.training.run_log import EPISODE_COLUMNS, read_csv

SECONDS = 0.5  # task-minutes per run: a 30-second run of point_mass_dense, learning included


COMPARED = [c for c in EPISODE_COLUMNS if c != "wall_seconds"]


def tiny(warmup_seconds, n_rbf=1, seeds=(0, 1)):
    """Configurations that differ only in a setting the loop reads (seconds of random
    decisions first), not the compiled programs, so that they share one set of programs."""
    options = (
        ("beta_h", 0.0),
        ("n_rbf", n_rbf),
        ("batch_size", 16),
        ("hidden", (32, 32)),
        ("warmup_seconds", float(warmup_seconds)),
    )
    label = f"warmup {warmup_seconds}"
    return RunSpec("ctco", "point_mass_dense", 50.0, seeds, SECONDS, options, label)


def episodes(folder):
    m = read_csv(folder / "metrics.csv")
    order = np.lexsort((m["episode"], m["seed"]))
    return {c: m[c][order] for c in COMPARED}
