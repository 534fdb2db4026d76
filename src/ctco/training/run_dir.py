"""A run's folder: the one place that names its files and says whether the run is done.

config.json              agent, settings, task, seeds, budget (written at the start), and
                         what the run ran on (`ctco.training.provenance`)
metrics.csv              one row per training episode per seed
eval.csv                 one row per evaluation (deterministic policy) per seed
tb/seed_<s>/             TensorBoard events (episode metrics, losses, temperatures)
checkpoint.npz           the latest checkpoint (its predecessor as checkpoint.previous.npz
                         until the new one is verified; a damaged one kept aside as
                         checkpoint.damaged.npz)
realtime.json            where a real-time run stood at its checkpoint (runs of ctco before
                         the real-time runner kept it in checkpoint.npz)
summary.json             final performance and wall time (written at the end)
model.npz                the trained agent (`Agent.load`, `ctco eval`)
learning_curve.png       the discounted return against task minutes
error.txt                why a sweep's run failed
"""

from __future__ import annotations

import json
import pathlib
import shutil
from typing import Any

from ctco.core.npz_files import damaged_of, json_default, previous_of


class RunDir:
    """The folder of one run (one agent, one task, one rate, its seeds, one budget)."""

    def __init__(self, path: str | pathlib.Path) -> None:
        self.path = pathlib.Path(path)
        self.config = self.path / "config.json"
        self.metrics = self.path / "metrics.csv"
        self.evaluations = self.path / "eval.csv"
        self.tensorboard = self.path / "tb"
        self.checkpoint = self.path / "checkpoint.npz"
        self.realtime_state = self.path / "realtime.json"
        self.summary = self.path / "summary.json"
        self.model = self.path / "model.npz"
        self.learning_curve = self.path / "learning_curve.png"
        self.error = self.path / "error.txt"

    def __repr__(self) -> str:
        return f"RunDir({str(self.path)!r})"

    def __str__(self) -> str:
        return str(self.path)

    def own_files(self) -> list[pathlib.Path]:
        """Every file a run writes here (the checkpoint's kept predecessors included)."""
        return [
            self.config,
            self.metrics,
            self.evaluations,
            self.checkpoint,
            previous_of(self.checkpoint),
            damaged_of(self.checkpoint),
            self.realtime_state,
            self.summary,
            self.model,
            self.learning_curve,
        ]

    def archived_files(self, models: bool = False) -> list[pathlib.Path]:
        """What `ctco archive` keeps of a finished run: all that `ctco report` reads for its
        tables and curves, and with ``models`` the trained agent (figures drawn from policies)."""
        kept = [self.config, self.metrics, self.evaluations, self.summary]
        return [*kept, self.model] if models else kept

    # ------------------------------------------------------------------------- reading
    def holds_run(self) -> bool:
        """Whether a run has checkpointed here (and may be resumed or extended)."""
        return self.checkpoint.exists()

    def read_config(self) -> dict[str, Any]:
        """``config.json`` ({} before a run has started here); ValueError if it is cut short."""
        return read_json(self.config)

    def read_summary(self) -> dict[str, Any]:
        """``summary.json`` ({} before the run has ended); ValueError if it is cut short."""
        return read_json(self.summary)

    def completed(self, budget_seconds: float) -> bool:
        """The one rule of "done": the summary says the run completed, of this budget (a
        summary that names no budget, as hand-made ones may, is taken to be of it). Raises
        ValueError for a summary cut short."""
        summary = self.read_summary()
        budget = float(summary.get("task_seconds", budget_seconds))
        return bool(summary.get("completed")) and abs(budget - budget_seconds) <= 1e-9 * max(
            1.0, budget_seconds
        )

    def last_error(self) -> str | None:
        """The last line of ``error.txt`` ("" when it is empty); None without one."""
        if not self.error.exists():
            return None
        lines = self.error.read_text().strip().splitlines()
        return lines[-1] if lines else ""

    # ------------------------------------------------------------------------- writing
    def write_config(self, config: dict[str, Any]) -> None:
        write_json(self.config, config)

    def write_summary(self, summary: dict[str, Any]) -> None:
        write_json(self.summary, summary)

    def write_error(self, text: str) -> None:
        self.path.mkdir(parents=True, exist_ok=True)
        self.error.write_text(text if text.endswith("\n") else text + "\n")

    def remove_run(self) -> None:
        """Deletes what a run wrote here (ctco's own files only)."""
        for path in self.own_files():
            path.unlink(missing_ok=True)
        shutil.rmtree(self.tensorboard, ignore_errors=True)


def read_json(path: pathlib.Path) -> dict[str, Any]:
    """A JSON file's object ({} if there is no file)."""
    return json.loads(path.read_text()) if path.exists() else {}


def write_json(path: pathlib.Path, data: dict[str, Any]) -> None:
    """Writes ``data`` whole or not at all (a temporary file, then a rename)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, default=json_default) + "\n")
    tmp.replace(path)
