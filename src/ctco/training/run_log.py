"""What a training run logs into its folder (`ctco.training.run_dir`): episode and evaluation
tables (CSV), TensorBoard events, the learning-curve plot, and the final-performance measures
its summary and the reports use."""

from __future__ import annotations

import csv
import pathlib
from collections.abc import Sequence
from typing import Any, TypedDict

import numpy as np

from ctco.core.statistics import mean_and_interval
from ctco.training.run_dir import RunDir

EPISODE_COLUMNS = [
    "seed",
    "episode",
    "task_seconds",
    "discounted_return",
    "integral_return",
    "decisions",
    "decisions_per_second",
    "duration_mean",
    "duration_std",
    "duration_p05",
    "duration_p50",
    "duration_p95",
    "updates",
    "wall_seconds",
]
EVAL_COLUMNS = [
    "seed",
    "task_seconds",
    "episodes",
    "discounted_return_mean",
    "discounted_return_std",
    "integral_return_mean",
    "decisions_per_second",
    "duration_mean",
    "updates",
    "wall_seconds",
]


def episode_row(
    *,
    seed: int,
    episode: int,
    task_seconds: float,
    discounted_return: float,
    integral_return: float,
    durations: np.ndarray,
    episode_seconds: float,
    updates: int,
    wall_seconds: float,
) -> dict[str, Any]:
    """One row of metrics.csv (`EPISODE_COLUMNS`): an episode's returns and decision durations."""
    p05, p50, p95 = np.quantile(durations, [0.05, 0.5, 0.95])
    return {
        "seed": seed,
        "episode": episode,
        "task_seconds": task_seconds,
        "discounted_return": discounted_return,
        "integral_return": integral_return,
        "decisions": int(durations.size),
        "decisions_per_second": float(durations.size / episode_seconds),
        "duration_mean": float(durations.mean()),
        "duration_std": float(durations.std()),
        "duration_p05": float(p05),
        "duration_p50": float(p50),
        "duration_p95": float(p95),
        "updates": updates,
        "wall_seconds": wall_seconds,
    }


class CsvTable:
    """An append-only CSV file that can be cut back to its first ``rows`` rows on resume."""

    def __init__(self, path: pathlib.Path, columns: Sequence[str]) -> None:
        self.path = path
        self.columns = list(columns)
        self.rows = 0
        if path.exists():  # a run resumed: its file's columns (an older version's may differ)
            with path.open(newline="") as f:
                self.columns = next(csv.reader(f), []) or self.columns
        else:
            with path.open("w", newline="") as f:
                csv.writer(f).writerow(self.columns)

    def append(self, row: dict[str, Any]) -> None:
        with self.path.open("a", newline="") as f:
            csv.writer(f).writerow([_cell(row.get(c, float("nan"))) for c in self.columns])
        self.rows += 1

    def truncate(self, rows: int) -> None:
        """Keeps the header and the first ``rows`` rows (what a checkpoint had seen)."""
        with self.path.open(newline="") as f:
            lines = list(csv.reader(f))
        partial = self.path.with_name(self.path.name + ".partial")
        with partial.open("w", newline="") as f:  # a kill midway leaves the old file whole
            csv.writer(f).writerows(lines[: rows + 1])
        partial.replace(self.path)
        self.rows = rows


def read_csv(path: str | pathlib.Path) -> dict[str, np.ndarray]:
    """Columns of a CSV written by `CsvTable`, as float arrays (a last row still being
    written by a running run is left out)."""
    with pathlib.Path(path).open(newline="") as f:
        rows = list(csv.DictReader(f))
    if rows and not _complete(rows[-1]):
        rows.pop()
    if not rows:
        return {}
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def _complete(row: dict[str, Any]) -> bool:
    """Whether every cell of a CSV row is there and reads as a number."""
    return None not in row and all(v is not None and _number([v]) is not None for v in row.values())


def last_task_seconds(path: pathlib.Path) -> float:
    """How far a run has got: the latest ``task_seconds`` in its metrics CSV (0 when it has
    no rows yet; a row still being written is skipped)."""
    return last_task_and_wall_seconds(path)[0]


def last_task_and_wall_seconds(path: pathlib.Path) -> tuple[float, float]:
    """The latest ``task_seconds`` and ``wall_seconds`` in a run's metrics CSV: how far it has
    got and the wall time it took, across resumes (0, 0 when it has no rows yet; a row still
    being written is skipped; wall 0 in files without the column)."""
    try:
        lines = path.read_text().splitlines()
    except FileNotFoundError:
        return 0.0, 0.0
    header = lines[0].split(",") if lines else []
    if "task_seconds" not in header:
        return 0.0, 0.0
    columns = [header.index(name) if name in header else -1 for name in _PROGRESS]
    reached, wall = 0.0, 0.0
    for line in lines[1:]:
        cells = line.split(",")
        task = _number(cells[columns[0] : columns[0] + 1])
        took = _number(cells[columns[1] : columns[1] + 1]) if columns[1] >= 0 else 0.0
        if task is not None and took is not None:
            reached, wall = max(reached, task), max(wall, took)
    return reached, wall


_PROGRESS = ("task_seconds", "wall_seconds")


def _number(cells: list[str]) -> float | None:
    try:
        return float(cells[0])
    except (IndexError, ValueError):
        return None


def _cell(value: Any) -> Any:
    if isinstance(value, float | np.floating):
        return repr(float(value))
    if isinstance(value, np.integer):
        return int(value)
    return value


class TensorBoard:
    """One event-file writer per seed; steps are task milliseconds."""

    def __init__(self, root: pathlib.Path, seeds: Sequence[int], purge_ms: Any) -> None:
        try:
            from tensorboardX import SummaryWriter
        except ImportError:  # pragma: no cover - tensorboardX is a dependency
            self.writers: dict[int, Any] = {}
            return
        self.writers = {
            s: SummaryWriter(
                str(root / f"seed_{s}"),
                purge_step=None if purge_ms is None else int(purge_ms[i]) + 1,
                flush_secs=30,
            )
            for i, s in enumerate(seeds)
        }

    def scalars(
        self, seed: Any, task_seconds: float, values: dict[str, float], prefix: str
    ) -> None:
        writer = self.writers.get(int(seed))
        if writer is None:
            return
        step = round(task_seconds * 1000)
        for key, value in values.items():
            if value is not None and np.isfinite(value):
                writer.add_scalar(f"{prefix}/{key}", float(value), step)

    def histogram(self, seed: Any, task_seconds: float, values: np.ndarray, tag: str) -> None:
        writer = self.writers.get(int(seed))
        if writer is not None and values.size:
            writer.add_histogram(tag, values, round(task_seconds * 1000))

    def close(self) -> None:
        for w in self.writers.values():
            w.close()


class FinalPerformance(TypedDict):
    """A final-performance measure per seed (keys are the seeds as text) and over seeds."""

    per_seed: dict[str, float | None]
    mean: float | None
    ci95: float | None
    """Half-width of the 95% t interval of the mean over seeds (None with fewer than 2)."""
    window_seconds: float


FINAL_FRACTION = 0.1
"""Final performance is over the training episodes of the last 10% of the budget."""


def final_window(
    task_seconds: np.ndarray, budget: float, fraction: float = FINAL_FRACTION
) -> np.ndarray:
    """Which episodes end in the final ``fraction`` of the budget: after ``(1 - fraction) *
    budget`` (an episode ending exactly there ran before it) and by ``budget`` (a longer run
    read at a shorter budget is read where that budget ends)."""
    eps = 1e-9 * max(budget, 1.0)
    return (task_seconds > (1 - fraction) * budget + eps) & (task_seconds <= budget + eps)


def by_budget(episodes: dict[str, np.ndarray], seed: int, budget: float) -> np.ndarray:
    """Which episodes are the seed's and end by ``budget``."""
    end = episodes["task_seconds"] <= budget + 1e-9 * max(budget, 1.0)
    return (episodes["seed"] == seed) & end


def final_episodes(
    episodes: dict[str, np.ndarray], seed: int, budget: float, fraction: float = FINAL_FRACTION
) -> np.ndarray:
    """Which of the seed's episodes its final performance counts: those in `final_window`, or
    its last one by the budget where none is (budgets of a few episodes)."""
    mine = by_budget(episodes, seed, budget)
    late = mine & final_window(episodes["task_seconds"], budget, fraction)
    if mine.any() and not late.any():
        late = mine & (episodes["task_seconds"] == episodes["task_seconds"][mine].max())
    return late


def final_performance(
    episodes: dict[str, np.ndarray],
    seeds: Sequence[int],
    budget: float,
    fraction: float = FINAL_FRACTION,
) -> FinalPerformance:
    """Mean discounted return of the training episodes ending in the final ``fraction`` of the
    budget (`final_window`; at least each seed's last episode by the budget, for budgets of a
    few episodes), per seed and over seeds (mean and 95% t interval across seeds)."""
    per_seed: dict[str, float | None] = {}
    for s in seeds:
        if not episodes:
            per_seed[str(s)] = None
            continue
        values = episodes["discounted_return"][final_episodes(episodes, s, budget, fraction)]
        per_seed[str(s)] = float(values.mean()) if values.size else None
    return _over_seeds(per_seed, fraction * budget)


def _over_seeds(per_seed: dict[str, float | None], window_seconds: float) -> FinalPerformance:
    """The per-seed values, their mean and its 95% t half-width (None where undefined)."""
    finite = np.array([v for v in per_seed.values() if v is not None])
    mean = float(finite.mean()) if finite.size else None
    half = mean_and_interval(finite)[1] if finite.size > 1 else None
    return {"per_seed": per_seed, "mean": mean, "ci95": half, "window_seconds": window_seconds}


MOVING_AVERAGE_MINUTES = 2
"""The authors' measure: the moving average of the last 2 one-minute bins (their ``--w=2``)."""


def moving_average_performance(
    episodes: dict[str, np.ndarray],
    seeds: Sequence[int],
    budget: float,
    minutes: int = MOVING_AVERAGE_MINUTES,
) -> FinalPerformance:
    """The final performance as the thesis' original code reads it: per seed, the training
    episodes' discounted returns binned by the task time at their end into one-minute bins
    ending at the budget (``(budget - 60 (j + 1), budget - 60 j]``), the mean of each bin, and
    the average of the last ``minutes`` bin means (empty bins skipped; at least the seed's last
    episode by the budget); then mean and 95% t interval across seeds."""
    per_seed: dict[str, float | None] = {}
    for s in seeds:
        mine = by_budget(episodes, s, budget) if episodes else np.zeros(0, bool)
        if not mine.any():
            per_seed[str(s)] = None
            continue
        t, returns = episodes["task_seconds"][mine], episodes["discounted_return"][mine]
        eps = 1e-9 * max(budget, 1.0)
        means = []
        for j in range(minutes):
            in_bin = (t > budget - 60.0 * (j + 1) + eps) & (t <= budget - 60.0 * j + eps)
            if in_bin.any():
                means.append(float(returns[in_bin].mean()))
        per_seed[str(s)] = float(np.mean(means)) if means else float(returns[np.argmax(t)])
    return _over_seeds(per_seed, 60.0 * minutes)


def plot_learning_curve(run_dir: RunDir, title: str) -> pathlib.Path | None:
    """Discounted return of training episodes (per seed and binned mean) and of evaluations,
    and the mean executed decision duration, against task minutes."""
    episodes = read_csv(run_dir.metrics) if run_dir.metrics.exists() else {}
    if not episodes:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax_d) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True, height_ratios=(3, 1.4))
    minutes = episodes["task_seconds"] / 60.0
    seeds = np.unique(episodes["seed"]).astype(int)
    for s in seeds:
        mine = episodes["seed"] == s
        label = f"seed {s}" if len(seeds) <= 5 else None
        ax.plot(minutes[mine], episodes["discounted_return"][mine], lw=0.8, alpha=0.35, label=label)
        ax_d.plot(minutes[mine], episodes["duration_mean"][mine], lw=0.8, alpha=0.35)
    window = max(float(minutes.max()) / 20.0, 1e-9)
    times, means = trailing_mean(minutes, episodes["discounted_return"], window)
    seeds_text = f"{len(seeds)} seed" + ("s" if len(seeds) != 1 else "")
    ax.plot(times, means, color="k", lw=2, label=f"mean of {seeds_text}, last {window:.2g} min")
    ev = read_csv(run_dir.evaluations) if run_dir.evaluations.exists() else {}
    if ev:
        ax.plot(
            ev["task_seconds"] / 60.0,
            ev["discounted_return_mean"],
            "o",
            ms=3,
            color="tab:red",
            label="evaluation (deterministic), per seed",
        )
    return save_learning_figure(fig, title, "best", run_dir.learning_curve, dpi=110)


def save_learning_figure(fig: Any, title: str, legend: str, path: pathlib.Path, dpi: int) -> Any:
    """Labels a figure of two panels (discounted return above, option durations below) against
    task minutes, writes it to ``path`` and closes it."""
    import matplotlib.pyplot as plt

    ax, ax_d = fig.axes[:2]
    ax.set_ylabel("discounted return (eq. 5.1)")
    ax.set_title(title)
    ax.legend(loc=legend, fontsize=8)
    ax.grid(alpha=0.3)
    ax_d.set_ylabel("mean executed\nduration (s)")
    ax_d.set_xlabel("task time (minutes)")
    ax_d.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def trailing_mean(x: np.ndarray, y: np.ndarray, window: float) -> tuple[np.ndarray, np.ndarray]:
    """The mean of ``y`` over the trailing ``window`` of ``x`` at every point, in ``x``'s order:
    a curve that starts at the first point and ends at the last (no bin past the data)."""
    order = np.argsort(x, kind="stable")
    x, y = x[order], y[order]
    sums = np.concatenate([[0.0], np.cumsum(y)])
    first = np.searchsorted(x, x - window, side="right")
    last = np.arange(1, x.size + 1)
    return x, (sums[last] - sums[first]) / (last - first)
