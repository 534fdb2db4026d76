"""Where a run's rows go: one small logger in front of every sink.

The training loop hands it each training episode's row, each evaluation's row and the learner's
per-update metrics; the logger keeps the rows in memory (what `train` returns), appends them to
``metrics.csv`` and ``eval.csv``, and writes TensorBoard scalars (steps in task milliseconds)
with the mean of the learner's metrics over each seed's episode. Without a run folder it only
keeps the rows.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ctco.training.run_dir import RunDir
from ctco.training.run_log import EPISODE_COLUMNS, EVAL_COLUMNS, CsvTable, TensorBoard, read_csv

EPISODE_SCALARS = (
    "discounted_return",
    "integral_return",
    "decisions_per_second",
    "duration_mean",
    "duration_std",
)
"""The columns of a training episode's row that TensorBoard shows (under ``episode/``)."""


class RunLogger:
    """The episodes and evaluations of a run, in memory and in its folder (if any)."""

    def __init__(
        self,
        run_dir: RunDir | None,
        seeds: Sequence[int],
        extra_columns: Sequence[str] = (),
        eval_extra_columns: Sequence[str] = (),
    ) -> None:
        self.dir = run_dir
        self.seeds = list(seeds)
        self.columns = EPISODE_COLUMNS + list(extra_columns)
        """metrics.csv's columns: the loop's, then the agent's extras (shown in TensorBoard)."""
        self.eval_columns = EVAL_COLUMNS + list(eval_extra_columns)
        """eval.csv's columns: the loop's, then interruptions per task second (an agent that
        interrupts) and the task's own measures."""
        self.episodes: list[dict[str, Any]] = []
        self.evaluations: list[dict[str, Any]] = []
        self.update_sums: dict[str, np.ndarray] = {}
        self.update_counts = np.zeros(len(self.seeds))
        self.metrics: CsvTable | None = None
        self.evals: CsvTable | None = None
        self.tb: TensorBoard | None = None

    def open(self, purge_ms: np.ndarray | None = None) -> None:
        """Opens the folder's sinks; ``purge_ms`` (per seed, on resume) drops TensorBoard
        events written after the checkpoint."""
        if self.dir is None:
            return
        self.metrics = CsvTable(self.dir.metrics, self.columns)
        self.evals = CsvTable(self.dir.evaluations, self.eval_columns)
        self.columns, self.eval_columns = self.metrics.columns, self.evals.columns
        self.tb = TensorBoard(self.dir.tensorboard, self.seeds, purge_ms)

    def rows_written(self) -> tuple[int, int]:
        """How many rows ``metrics.csv`` and ``eval.csv`` hold (for the checkpoint)."""
        return (
            self.metrics.rows if self.metrics else 0,
            self.evals.rows if self.evals else 0,
        )

    def restore(self, metric_rows: int, eval_rows: int, purge_ms: np.ndarray) -> None:
        """Back to a checkpoint's rows: the tables cut to them, and read back into memory."""
        self.open(purge_ms)
        assert self.metrics is not None and self.evals is not None
        self.metrics.truncate(metric_rows)
        self.evals.truncate(eval_rows)
        self.episodes = _rows(read_csv(self.metrics.path))
        self.evaluations = _rows(read_csv(self.evals.path))

    def updates(self, metrics: dict[str, np.ndarray], applied: np.ndarray) -> None:
        """Adds one learner call's metrics of the seeds it updated (``applied``)."""
        for name, values in metrics.items():
            sums = self.update_sums.setdefault(name, np.zeros(len(self.seeds)))
            sums[applied] += np.nan_to_num(values[applied])
        self.update_counts[applied] += 1

    def episode(self, s: int, row: dict[str, Any], durations: np.ndarray) -> None:
        """A training episode of seed index ``s`` ended: its row, its decisions' durations and
        the mean learner metrics since the seed's previous episode."""
        self.episodes.append(row)
        if self.metrics is not None:
            self.metrics.append(row)
        if self.tb is not None:
            seed, t = row["seed"], row["task_seconds"]
            shown = [*EPISODE_SCALARS, *self.columns[len(EPISODE_COLUMNS) :]]
            self.tb.scalars(seed, t, {k: row[k] for k in shown}, "episode")
            self.tb.histogram(seed, t, durations, "episode/durations")
            if self.update_counts[s] > 0:
                means = {k: v[s] / self.update_counts[s] for k, v in self.update_sums.items()}
                self.tb.scalars(seed, t, means, "train")
                self.tb.scalars(seed, t, {"updates": row["updates"]}, "train")
        for v in self.update_sums.values():
            v[s] = 0.0
        self.update_counts[s] = 0

    def evaluation(self, row: dict[str, Any]) -> None:
        self.evaluations.append(row)
        if self.evals is not None:
            self.evals.append(row)
        if self.tb is not None:
            scalars = {
                "discounted_return": row["discounted_return_mean"],
                "decisions_per_second": row["decisions_per_second"],
            }
            self.tb.scalars(row["seed"], row["task_seconds"], scalars, "eval")

    def tables(self) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """The episode and evaluation rows as columns (empty dicts when there are none)."""
        return (
            _columns(self.episodes, self.columns),
            _columns(self.evaluations, self.eval_columns),
        )

    def flush(self) -> None:
        if self.tb is not None:
            for w in self.tb.writers.values():
                w.flush()

    def close(self) -> None:
        if self.tb is not None:
            self.tb.close()


def _columns(rows: list[dict[str, Any]], columns: list[str]) -> dict[str, np.ndarray]:
    if not rows:
        return {}
    return {c: np.array([r.get(c, np.nan) for r in rows], dtype=np.float64) for c in columns}


def _rows(table: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    if not table:
        return []
    n = len(next(iter(table.values())))
    return [{k: v[i] for k, v in table.items()} for i in range(n)]
