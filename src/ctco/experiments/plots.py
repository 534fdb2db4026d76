"""The report's figures: final performance against F, learning curves, the sensitivity grid,
Figure 5.5's trajectories and Figure 4.2's RBF basis (PNG and PDF)."""

from __future__ import annotations

import pathlib
import warnings
from collections.abc import Sequence
from typing import Any, cast

import numpy as np

from ctco.core.statistics import half_width
from ctco.experiments.results import RunResult
from ctco.experiments.tables import Cell, budget_note, learned_beta_h, sensitivity_cells
from ctco.experiments.thesis import SENSITIVITY_TABLES, TABLE_NUMBERS
from ctco.training.run_dir import RunDir


def plot_final_vs_frequency(results: Sequence[RunResult], out: pathlib.Path) -> list[pathlib.Path]:
    """Final performance against F (log axis) per configuration, one panel per task; each
    configuration's points sit a little aside of the others' so that the intervals show."""
    plt = _pyplot()
    tasks = sorted({r.spec.task_name for r in results})
    fig, axes = plt.subplots(1, len(tasks), figsize=(4.5 * len(tasks) + 2.0, 3.8), squeeze=False)
    styles = _styles(results)
    for ax, task in zip(axes[0], tasks, strict=True):
        mine = [r for r in results if r.spec.task_name == task]
        labels = list(dict.fromkeys(r.name for r in mine))
        for i, label in enumerate(labels):
            points = sorted((r.spec.hz, r.mean, r.ci) for r in mine if r.name == label)
            f, m, c = (np.array(v) for v in zip(*points, strict=True))
            aside = 10 ** (0.012 * (i - (len(labels) - 1) / 2))  # in decades of the log axis
            ax.errorbar(
                f * aside,
                m,
                yerr=np.nan_to_num(c),
                marker="o",
                capsize=3,
                label=label,
                **styles[label],
            )
        _frequency_axis(ax, sorted({r.spec.hz for r in mine}))
        ax.set_ylabel("final performance (eq. 5.1)")
        ax.set_title(task)
        ax.grid(alpha=0.3)
    _one_legend(axes[0], fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    return _save(fig, out / "final_vs_frequency")


def _styles(results: Sequence[RunResult]) -> dict[str, dict[str, str]]:
    """One colour and line style per configuration, the same in every panel of a figure
    (matplotlib's cycle would colour each panel's first line alike, whatever configuration it
    is); past ten configurations the colours repeat with another line style."""
    names = dict.fromkeys(r.name for r in results)
    return {
        name: {"color": f"C{i % 10}", "linestyle": ("-", "--", ":", "-.")[i // 10 % 4]}
        for i, name in enumerate(names)
    }


def _one_legend(axes: Sequence[Any], **style: Any) -> None:
    """One legend on the last panel naming every configuration drawn in any panel (panels of
    task variants show different configurations)."""
    shown: dict[str, Any] = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            shown.setdefault(label, handle)
    axes[-1].legend(list(shown.values()), list(shown), **style)


def _frequency_axis(ax: Any, frequencies: Sequence[float]) -> None:
    """A log axis of interaction frequencies labelled at the measured ones only (a log
    axis' own minor labels, 2x10^2 and the like, would land on top of them)."""
    ax.set_xscale("log")
    ax.set_xticks(list(frequencies), [f"{f:g}" for f in frequencies])
    ax.set_xticks([], minor=True)
    ax.set_xlabel("interaction frequency (Hz)")


def sensitivity_grid(
    cells: dict[Cell, RunResult], task: str, hz: float
) -> tuple[list[float], list[int], np.ndarray, np.ndarray]:
    """The grid of one task and frequency: beta_h (rows), N_RBF (columns), and per cell our
    ``[mean, 95% half-width]`` (``ours[i, j]``) and the thesis' (``thesis[i, j]``); NaN where
    a cell has not run or the thesis has no number."""
    table = SENSITIVITY_TABLES.get(task, {})
    beta_hs = sorted({k[0] for k in (*cells, *table)})
    n_rbfs = sorted({k[1] for k in (*cells, *table)})
    ours = np.full((len(beta_hs), len(n_rbfs), 2), np.nan)
    thesis = np.full_like(ours, np.nan)
    for i, beta_h in enumerate(beta_hs):
        for j, n_rbf in enumerate(n_rbfs):
            r = cells.get((beta_h, n_rbf, hz))
            if r is not None:
                ours[i, j] = (r.mean, r.ci)
            if (beta_h, n_rbf, hz) in table:
                thesis[i, j] = table[(beta_h, n_rbf, hz)]
    return beta_hs, n_rbfs, ours, thesis


def plot_sensitivity_grid(results: Sequence[RunResult], out: pathlib.Path) -> list[pathlib.Path]:
    """Tables 5.1-5.3 as pictures: per task, a beta_h x N_RBF grid per frequency, ours above
    the thesis', in one colour scale; each cell says its mean and 95% half-width."""
    paths: list[pathlib.Path] = []
    plt = _pyplot()
    for task, cells in sensitivity_cells(results).items():
        hz = sorted({k[2] for k in cells})
        grids = [sensitivity_grid(cells, task, f) for f in hz]
        values = np.concatenate([np.ravel(grid[..., 0]) for g in grids for grid in g[2:]])
        low, high = np.nanmin(values), np.nanmax(values)
        fig, axes = plt.subplots(
            2,
            len(hz),
            figsize=(1.5 + 3.0 * len(hz), 6.0),
            squeeze=False,
            sharex=True,
            sharey=True,
            layout="constrained",
        )
        for column, (f, (beta_hs, n_rbfs, ours, thesis)) in enumerate(zip(hz, grids, strict=True)):
            for row, (grid, whose) in enumerate(((ours, "ours"), (thesis, "thesis"))):
                ax = axes[row][column]
                image = ax.imshow(grid[..., 0], vmin=low, vmax=high, cmap="viridis")
                for (i, j), mean in np.ndenumerate(grid[..., 0]):
                    if np.isfinite(mean):
                        ci = "" if np.isnan(grid[i, j, 1]) else f"\n+- {grid[i, j, 1]:.2f}"
                        ax.text(
                            j,
                            i,
                            f"{mean:.2f}{ci}",
                            ha="center",
                            va="center",
                            fontsize=8,
                            color="white" if mean < (low + high) / 2 else "black",
                        )
                    else:
                        ax.text(j, i, "not run", ha="center", va="center", fontsize=7)
                ax.set_xticks(range(len(n_rbfs)), [str(n) for n in n_rbfs])
                ax.set_yticks(range(len(beta_hs)), [f"{b:g}" for b in beta_hs])
                ax.set_title(f"{f:g} Hz, {whose}", fontsize=9)
                if row == 1:
                    ax.set_xlabel("N_RBF")
                if column == 0:
                    ax.set_ylabel("beta_h")
        fig.colorbar(image, ax=axes, shrink=0.8, label="final performance (eq. 5.1)")
        fig.suptitle(
            f"Table {TABLE_NUMBERS[task]}, {task}: mean +- 95% interval\n({budget_note(cells)})",
            fontsize=10,
        )
        paths += _save(fig, out / f"sensitivity_grid_{task}", tight=False)
    return paths


def plot_learning_curves(results: Sequence[RunResult], out: pathlib.Path) -> list[pathlib.Path]:
    """Discounted return of training episodes against task minutes: mean over seeds in 1-minute
    bins with a 95% band, one panel per task and frequency."""
    plt = _pyplot()
    panels = sorted({(r.spec.task_name, r.spec.hz) for r in results})
    fig, axes = plt.subplots(1, len(panels), figsize=(4.5 * len(panels) + 2.0, 3.8), squeeze=False)
    styles = _styles(results)
    for ax, (task, hz) in zip(axes[0], panels, strict=True):
        for r in (r for r in results if (r.spec.task_name, r.spec.hz) == (task, hz)):
            minutes, mean, half = binned_curve(r.episodes)
            style = styles[r.name]
            ax.plot(minutes, mean, label=r.name, **style)
            ax.fill_between(minutes, mean - half, mean + half, alpha=0.2, color=style["color"])
        ax.set_title(f"{task}, {hz:g} Hz")
        ax.set_xlabel("task time (minutes)")
        ax.set_ylabel("discounted return (eq. 5.1)")
        ax.grid(alpha=0.3)
    _one_legend(axes[0], fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    return _save(fig, out / "learning_curves")


def plot_learned_beta_h(results: Sequence[RunResult], out: pathlib.Path) -> list[pathlib.Path]:
    """The runs with a learned beta_h, one column per task and frequency: beta_h at the end of
    each training episode against task minutes, one line per seed (top, log scale), and the
    decisions per task second of those episodes against the target (bottom). Nothing is drawn
    if no run learns beta_h."""
    learned = [r for r in results if learned_beta_h(r)]
    if not learned:
        return []
    plt = _pyplot()
    panels = sorted({(r.spec.task_name, r.spec.hz) for r in learned})
    fig, axes = plt.subplots(
        2, len(panels), figsize=(4.5 * len(panels), 6.5), squeeze=False, sharex="col"
    )
    for column, (task, hz) in enumerate(panels):
        cost, rate = axes[0][column], axes[1][column]
        for r in (r for r in learned if (r.spec.task_name, r.spec.hz) == (task, hz)):
            e = r.episodes
            for seed in r.seeds_with_values:
                mine = e["seed"] == seed
                minutes = e["task_seconds"][mine] / 60.0
                cost.plot(minutes, e["beta_h"][mine], lw=1, label=f"seed {seed}")
                rate.plot(minutes, e["decisions_per_second"][mine], lw=0.8, alpha=0.8)
            target = float(dict(r.spec.settings)["target_decision_rate"])
            rate.axhline(target, color="k", ls="--", lw=1, label=f"target {target:g}/s")
        cost.set_yscale("log")
        cost.set_title(f"{task}, {hz:g} Hz")
        cost.set_ylabel("learned beta_h")
        rate.set_ylabel("decisions per task second")
        rate.set_xlabel("task time (minutes)")
        for ax in (cost, rate):
            ax.grid(alpha=0.3)
        rate.legend(fontsize=7)
    axes[0][-1].legend(fontsize=7)
    return _save(fig, out / "learned_beta_h")


def _model(result: RunResult, root: pathlib.Path) -> pathlib.Path | None:
    """The saved model of the configuration's first run (its first seed) that has one."""
    models = (RunDir(root / f).model for f in result.folders or (result.spec.folder,))
    return next((m for m in models if m.exists()), None)


TRAJECTORY_LABELS = ("figar", "ctco beta_h=0.005 N_RBF=2", "ctco beta_h=0.005 N_RBF=3")
"""The trained agents whose action trajectories Figure 5.5 shows (point_mass_obstacle)."""


def plot_trajectories(
    results: Sequence[RunResult], root: pathlib.Path, out: pathlib.Path
) -> list[pathlib.Path]:
    """Figure 5.5: one evaluation episode of each trained FiGAR-SAC and CTCO (N_RBF 2, 3) run
    on point_mass_obstacle (its first seed, from ``model.npz``): the desired positions it
    commanded and the path of the mass in the plane (top), and the commands against time with
    a tick at every decision (bottom). Nothing is drawn if no such run has a saved model."""
    from ctco.agents import AGENTS
    from ctco.envs import point_mass_obstacle as pmo
    from ctco.training.evaluate import record_episode
    from ctco.training.loop import EVAL_SEED_OFFSET

    runs = [
        r
        for label in TRAJECTORY_LABELS
        for r in results
        if r.spec.task == "point_mass_obstacle" and r.name == label and _model(r, root) is not None
    ]
    if not runs:
        return []
    plt = _pyplot()
    fig, axes = plt.subplots(2, len(runs), figsize=(4.2 * len(runs), 7.0), squeeze=False)
    for column, run in enumerate(runs):
        agent = AGENTS[run.spec.agent].load(cast(pathlib.Path, _model(run, root)))
        env = agent.envs[0]
        path = record_episode(
            env, agent.deterministic_policy(0), seed=run.spec.seeds[0] + EVAL_SEED_OFFSET
        )
        plane, timeline = axes[0][column], axes[1][column]
        (ox, oy), (hx, hy) = pmo.OBSTACLE_CENTRE, pmo.OBSTACLE_HALF_SIZE
        plane.add_patch(plt.Rectangle((ox - hx, oy - hy), 2 * hx, 2 * hy, color="0.4"))
        plane.add_patch(plt.Circle(pmo.GOAL, pmo.GOAL_RADIUS, color="tab:green", alpha=0.4))
        plane.plot(*path.observations[:, :2].T, color="tab:blue", lw=1.5, label="mass")
        plane.scatter(*path.actions.T, s=3, color="tab:orange", label="desired position")
        plane.set_xlim(-pmo.ARENA_HALF_WIDTH, pmo.ARENA_HALF_WIDTH)
        plane.set_ylim(-pmo.ARENA_HALF_WIDTH, pmo.ARENA_HALF_WIDTH)
        plane.set_aspect("equal")
        plane.set_title(f"{run.name}, {run.spec.hz:g} Hz")
        for axis, name in enumerate("xy"):
            timeline.step(path.times, path.actions[:, axis], where="post", label=f"desired {name}")
        for start in path.times[path.decision_starts]:
            timeline.axvline(start, color="0.8", lw=0.5, zorder=0)
        timeline.set_xlabel(f"task time (s); {path.decision_starts.size} decisions")
        timeline.set_ylabel("desired position (m)")
    axes[0][0].legend(fontsize=7)
    axes[1][0].legend(fontsize=7)
    return _save(fig, out / "fig5_5_trajectories")


def binned_curve(
    episodes: dict[str, np.ndarray], minutes_per_bin: float = 1.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(bin end in minutes, mean over seeds, 95% half-width) of per-seed means in bins of
    ``minutes_per_bin`` task-minutes."""
    bins = np.floor(episodes["task_seconds"] / (60.0 * minutes_per_bin) - 1e-9).astype(int)
    seeds = np.unique(episodes["seed"])
    table = np.full((seeds.size, bins.max() + 1), np.nan)
    for i, s in enumerate(seeds):
        for b in np.unique(bins[episodes["seed"] == s]):
            pick = (episodes["seed"] == s) & (bins == b)
            table[i, b] = episodes["discounted_return"][pick].mean()
    count = np.sum(np.isfinite(table), axis=0)
    with warnings.catch_warnings():  # a bin that only one seed reached has no spread
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(table, axis=0)
        std = np.where(count > 1, np.nanstd(table, axis=0, ddof=1), 0.0)
    ends = minutes_per_bin * np.arange(1, table.shape[1] + 1)
    return ends, mean, np.nan_to_num(half_width(std, count))


def plot_rbf_basis(out: pathlib.Path, n_rbf: int = 3, seed: int = 0) -> list[pathlib.Path]:
    """Figure 4.2: the normalized RBF basis of eq. 4.6 over normalized time, and three options
    with random weights in [-1, 1] and durations in (0, 1 s], sampled at 50 Hz (eq. 4.5)."""
    from ctco.core.options import option_actions, rbf_centres, rbf_features

    plt = _pyplot()
    fig, (basis, options) = plt.subplots(1, 2, figsize=(10, 3.6))
    x = np.linspace(0.0, 1.0, 201)
    for j, column in enumerate(rbf_features(x, n_rbf).T):
        basis.plot(x, column, label=f"phi_{j + 1} (centre {rbf_centres(n_rbf)[j]:.2f})")
    basis.set_xlabel("normalized time t / d")
    basis.set_title(f"normalized RBF basis, N_RBF = {n_rbf}")
    basis.legend(fontsize=7)
    rng = np.random.default_rng(seed)
    for _ in range(3):
        omega, d = rng.uniform(-1.0, 1.0, (1, n_rbf)), rng.uniform(0.2, 1.0)
        actions = option_actions(omega, d, 0.02)
        options.step(
            np.arange(len(actions)) * 0.02,
            actions[:, 0],
            where="post",
            label=f"d = {d:.2f} s, omega = {np.round(omega[0], 2).tolist()}",
        )
    options.set_xlabel("time since the decision (s)")
    options.set_ylabel("action")
    options.set_title("sampled options at 50 Hz")
    options.legend(fontsize=7)
    for ax in (basis, options):
        ax.grid(alpha=0.3)
    return _save(fig, out / "fig4_2_rbf_basis")


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, stem: pathlib.Path, tight: bool = True) -> list[pathlib.Path]:
    if tight:  # a figure with a colour bar over several panels lays itself out
        fig.tight_layout()
    paths = [stem.with_suffix(".png"), stem.with_suffix(".pdf")]
    for p in paths:
        fig.savefig(p, dpi=110)
    _pyplot().close(fig)
    return paths
