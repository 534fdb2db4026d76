"""Tiny sweeps shared by the sweep tests: configurations of one network shape, so that they
share compiled programs, and a run folder's episodes in a comparable order."""

import numpy as np

from ctco.experiments import RunSpec
from ctco.run_log import EPISODE_COLUMNS, read_csv

SECONDS = 0.5  # task-minutes per run: a 30-second run of point_mass_dense, learning included


COMPARED = [c for c in EPISODE_COLUMNS if c != "wall_seconds"]


def tiny(beta_h, n_rbf=1, seeds=(0, 1)):
    """Configurations of the same network shapes, so that they share compiled programs."""
    options = (("beta_h", beta_h), ("n_rbf", n_rbf), ("batch_size", 16), ("hidden", (32, 32)))
    return RunSpec("ctco", "point_mass_dense", 50.0, seeds, SECONDS, options, f"beta_h {beta_h}")


def episodes(folder):
    m = read_csv(folder / "metrics.csv")
    order = np.lexsort((m["episode"], m["seed"]))
    return {c: m[c][order] for c in COMPARED}
