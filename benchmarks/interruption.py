"""What interruption sees and what it buys, for trained CTCO runs on a task that moves.

    python benchmarks/interruption.py RUN [RUN ...]            # print
    python benchmarks/interruption.py RUN [RUN ...] --write    # docs/ctco.md
    python benchmarks/interruption.py RUN ... --pool --page results.md \
        --name moving-target-static --write    # a sweep's one-seed parts, a row per configuration

Each RUN is a run folder (its model.npz; every seed of a population is measured) of a task
in `MOVING`: point_mass_moving (the moving task: jumps every 4 s on average; static:
jump_every=inf) or visual_reacher_moving (the bag glides at 0.05 m/s; static: bag_speed=0),
whatever the task options it was trained with. With ``--store DIR`` each run's measurements
are kept as ``DIR/RUN_NAME.npz`` and read from there the next time (the same episodes,
margins and check interval, and the same run: its config.json, and its model.npz while it
has one; a run trained on since is measured again): the tables can be written again after
the runs are archived, which keeps no model. Two tables:

1. **The gain at the checks** (block ``NAME-gain``): the deterministic policy runs its
   options to the end on the moving task while, every ``--check-every`` task seconds (0.02;
   a whole number of base steps), the interruption gain ``min Q(s, mean option) - min Q(s,
   rest)`` (docs/ctco.md) is computed and not acted on. The checks are split by whether the
   target (the bag) moved while the running option ran (the world changed under it) or
   not; per split, the quantiles of the gain less beta_h, its median in the first and the
   last fifth of an option, and the share of checks at which interruption with each margin
   would end the option (each seed's beta_h). Beneath it, where some checks saw motion and
   some did not, how well the gain tells the two apart (`separation_table`): against the
   option's elapsed fraction alone, and with its drift along the option taken out.
2. **Evaluation** (block ``NAME-eval``): the deterministic policy with and without
   interruption (checks at that interval, margins 0 and the ones given) on the moving task
   and on its static variant: the discounted return J and, paired by seed, J less the same
   task's without checks and a moving row's less the static task's with the same checks
   (what the motion costs), the return in the second after a jump (point_mass_moving),
   decisions and interruptions per task second.
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
import json
import math
import pathlib
import platform
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from _docs import measured_on, publish, require_blocks

from ctco.agents.base import DeterministicPolicy
from ctco.agents.ctco import CTCO
from ctco.core.statistics import finite_mean, mean_and_interval
from ctco.core.timing import dt_from_hz, whole_steps
from ctco.training.evaluate import run_episode
from ctco.training.run_dir import RunDir

CHECK_EVERY = 0.02
JUMP_EVERY = 4.0
EVAL_SEED = 50_000


@dataclass(frozen=True)
class Moving:
    """A task that moves: the task option that sets how (``option``), its value on the moving
    task and on its static variant, and what moves (``where``: an array that changes when
    it does)."""

    option: str
    moving: float
    static: float
    where: Callable[[Any], np.ndarray]

    def options(self, task: str) -> dict[str, float]:
        """The task options of ``task`` ("moving" or "static")."""
        return {self.option: self.moving if task == "moving" else self.static}


MOVING = {
    "point_mass_moving": Moving("jump_every", JUMP_EVERY, np.inf, lambda env: env.task.target),
    "visual_reacher_moving": Moving("bag_speed", 0.05, 0.0, lambda env: env.physics.data.mocap_pos),
}
"""The moving tasks this script measures: the target jumps every 4 s on average, or the bag
glides at 0.05 m/s (the tasks' defaults), against the same task standing still."""

TASKS = ("moving", "static")


def env_of(run: pathlib.Path) -> dict[str, Any]:
    """The ``env`` entry of ``run``'s config.json (task, hz, options; empty without one)."""
    config = json.loads(RunDir(run).config.read_text()) if RunDir(run).config.exists() else {}
    return dict(config.get("env", {}))


def task_of(run: pathlib.Path) -> str | None:
    return env_of(run).get("task")


def check_interval(run: pathlib.Path, asked: float | None = None) -> float:
    """The checks' interval for ``run``: ``asked`` where it is a whole number of the run's base
    steps (else a SystemExit naming the nearest that is); without it `CHECK_EVERY` where that
    is one, else the shortest whole number of base steps longer than it (40 ms at 25 Hz)."""
    hz = env_of(run).get("hz")
    if hz is None:
        return CHECK_EVERY if asked is None else asked
    dt = dt_from_hz(hz)
    interval = CHECK_EVERY if asked is None else asked
    try:
        whole_steps(interval, dt, "check_every")
        return interval  # as given: the stores compare it exactly
    except ValueError:
        if asked is None:
            return max(1, math.ceil(CHECK_EVERY / dt)) * dt
        nearest = max(1, round(asked / dt)) * dt
        raise SystemExit(
            f"{run}: --check-every {asked:g} is not a whole number of its base steps of "
            f"{dt:g} s ({hz:g} Hz); the nearest is {nearest:g}"
        ) from None


def moving_of(run: pathlib.Path) -> Moving:
    """The moving task ``run`` was made for (its config.json's task), or a SystemExit naming
    the ones this script knows."""
    task = task_of(run)
    if task not in MOVING:
        raise SystemExit(f"{run}: task {task!r}; this script measures {', '.join(MOVING)}")
    return MOVING[task]


def gains(
    agent: CTCO, index: int, episodes: int, moving: Moving, check_every: float = CHECK_EVERY
) -> np.ndarray:
    """Rows ``(the target moved under the running option, gain - beta_h, elapsed fraction)``
    at every check (every ``check_every`` of task time) inside an option."""
    env = agent.envs[index]
    policy = DeterministicPolicy(agent, index)
    every = whole_steps(check_every, env.dt, "check_every")
    beta_h = agent.beta_h_of(index)
    rows = []
    for episode in range(episodes):
        obs, _ = env.reset(seed=EVAL_SEED + episode)
        over = False
        while not over:
            decision = policy.decide(obs)
            omega = decision.params[:-1].reshape(agent.action_dim, agent.config.n_rbf)
            target = moving.where(env).copy()
            for k, action in enumerate(decision.actions):
                obs, _, terminated, truncated, _ = env.step(action)
                over = terminated or truncated
                elapsed = (k + 1) * env.dt
                if over or elapsed >= decision.duration - 1e-9:
                    break
                if (k + 1) % every:
                    continue
                jumped = not np.array_equal(moving.where(env), target)
                gain = agent.interruption_gain(index, obs, omega, decision.duration, elapsed)
                rows.append((jumped, gain - beta_h, elapsed / decision.duration))
    return np.array(rows)


def grouped(runs: list[pathlib.Path], pool: bool) -> list[tuple[str, list[pathlib.Path]]]:
    """Each run alone, or with ``pool`` the one-seed parts of a configuration together (their
    folder names without the ``_seedN`` a sweep's parts end with)."""
    if not pool:
        return [(run.name, [run]) for run in runs]
    groups: dict[str, list[pathlib.Path]] = {}
    for run in runs:
        groups.setdefault(re.sub(r"_seeds?[0-9+-]+$", "", run.name), []).append(run)
    return list(groups.items())


def load(run: pathlib.Path, options: dict[str, float], every: float | None, margin: float) -> CTCO:
    settings = {"interrupt_every": every, "interrupt_margin": margin if every else 0.0}
    agent = CTCO.load(RunDir(run).model, options=options, settings=settings)
    assert isinstance(agent, CTCO)
    return agent


FIELDS = ("discounted_return", "seconds", "decisions", "interruptions", "return_after_jump")
"""What the evaluation keeps of each episode: all that its table is computed from."""


def cases(
    margins: list[float], check_every: float = CHECK_EVERY
) -> list[tuple[str, float | None, float]]:
    """(label, interrupt_every, interrupt_margin) of each evaluation column."""
    every = f"every {1000 * check_every:g} ms"
    checked = [(f"{every}, margin {m:g}", check_every, m) for m in [0.0, *margins]]
    return [("none", None, 0.0), *checked]


def made_from(run: pathlib.Path, check_every: float = CHECK_EVERY) -> dict[str, Any]:
    """What a run's measurements depend on beside episodes and margins: the SHA-256 of its
    config.json and of its model.npz ("" where there is none any more: an archived run), and
    this script's constants; and when and where they were measured."""

    def sha(path: pathlib.Path) -> str:
        return hashlib.sha256(path.read_bytes()).hexdigest() if path.exists() else ""

    moving = MOVING.get(task_of(run) or "")
    return {
        "measured": measured_on_today(),
        "config": sha(RunDir(run).config),
        "model": sha(RunDir(run).model),
        "check_every": check_every,
        **({moving.option: moving.moving} if moving else {}),
        "eval_seed": EVAL_SEED,
        "fields": list(FIELDS),
    }


def same_source(kept: dict[str, Any], now: dict[str, Any]) -> bool:
    """Whether stored measurements (``kept``, from `made_from` when they were made) are of the
    run as it is ``now``: the same constants and config, and the same model unless the run has
    none any more (then the stored ones are all there is). Measurements stored without a
    record count as the run's only while it has no model."""
    if not kept:
        return not now["model"]
    same_model = kept["model"] == now["model"] or not now["model"]
    rest = {"config", "check_every", "eval_seed", "fields"} | set(now) - {"measured", "model"}
    return same_model and all(kept.get(key) == now[key] for key in rest)


@dataclass(frozen=True)
class Measured:
    """One run's measurements: each seed's check rows (`gains`) and each seed's evaluation
    episodes as an array (seed, task, case, episode, FIELDS), for these `margins`, and what
    they were made from (`made_from`)."""

    gains: list[np.ndarray]
    episodes: np.ndarray
    margins: np.ndarray
    source: dict[str, Any] = field(default_factory=dict)

    def save(self, path: pathlib.Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {f"gains_{i}": g.astype(np.float64) for i, g in enumerate(self.gains)}
        source = np.array(json.dumps(self.source))
        np.savez_compressed(
            path, episodes=self.episodes, margins=self.margins, source=source, **arrays
        )

    @classmethod
    def read(cls, path: pathlib.Path) -> Measured:
        with np.load(path) as data:
            seeds = data["episodes"].shape[0]
            gains = [data[f"gains_{i}"].astype(np.float64) for i in range(seeds)]
            source = json.loads(str(data["source"])) if "source" in data else {}
            return cls(gains, data["episodes"], data["margins"], source)


def measure(
    run: pathlib.Path, episodes: int, margins: list[float], check_every: float | None = None
) -> Measured:
    """Runs the checks and the evaluations of one run folder from its model.npz."""
    check_every = check_interval(run, check_every)
    moving = moving_of(run)
    agent = load(run, moving.options("moving"), None, 0.0)
    gain_rows = [gains(agent, i, episodes, moving, check_every) for i in range(agent.population)]
    columns = cases(margins, check_every)
    table = np.zeros((agent.population, len(TASKS), len(columns), episodes, len(FIELDS)))
    for t, task in enumerate(TASKS):
        for c, (_, every, margin) in enumerate(columns):
            case_agent = load(run, moving.options(task), every, margin)
            for i in range(case_agent.population):
                policy = DeterministicPolicy(case_agent, i)
                for j in range(episodes):
                    r = run_episode(case_agent.envs[i], policy, seed=EVAL_SEED + j)
                    table[i, t, c, j] = (
                        r.discounted_return,
                        r.seconds,
                        r.decisions,
                        r.interruptions,
                        r.measures.get("return_after_jump", np.nan),
                    )
    source = made_from(run, check_every)
    return Measured(gain_rows, table, np.array(margins, dtype=float), source)


def measured(
    run: pathlib.Path,
    episodes: int,
    margins: list[float],
    store: pathlib.Path | None,
    check_every: float | None = None,
) -> Measured:
    """From ``store`` where it holds this run as it is now (`same_source`) with these
    settings, else from the run's model (and then kept in ``store``): so a sweep's parts can be
    archived, models left out, and their tables written again; a run trained on since it was
    measured is measured again. ``check_every``: `check_interval`'s."""
    check_every = check_interval(run, check_every)
    kept = store / f"{run.name}.npz" if store else None
    if kept and kept.exists():
        found = Measured.read(kept)
        settings = found.episodes.shape[3] == episodes and np.array_equal(found.margins, margins)
        if settings and same_source(found.source, made_from(run, check_every)):
            return found
    if not RunDir(run).model.exists():
        raise SystemExit(
            f"{run}: no model.npz, and no measurements of it with {episodes} episodes and "
            f"margins {margins}, checks every {check_every:g} s, in "
            f"{store or 'a --store folder'} (or they are of another run of the same name: "
            "another config.json)"
        )
    found = measure(run, episodes, margins, check_every)
    if kept:
        found.save(kept)
    return found


def measured_line(groups: list[tuple[str, list[Measured]]], episodes: int) -> str:
    """The block's first line: when and where its measurements were made (stored ones keep
    theirs; "before dates were stored" for the earliest stores)."""
    found = sorted({m.source.get("measured", "") for _, ms in groups for m in ms})
    when = "; ".join(w or "before dates were stored" for w in found)
    what = f"{episodes} episodes per seed at the training rate"
    line = measured_on(what) if found == [measured_on_today()] else f"Measured {when}, {what}."
    return line + " `python benchmarks/interruption.py RUN ...`."


def measured_on_today() -> str:
    return f"{datetime.date.today().isoformat()} on {platform.node()}"


def gain_table(groups: list[tuple[str, list[Measured]]], margins: list[float]) -> list[str]:
    fire = " | ".join(f"fires, margin {m:g}" for m in [0.0, *margins])
    lines = [
        "| run | seeds | checks | target moved under the option | gain - beta_h p10 / p50 / p90 "
        "| p50 in the first / last fifth of an option | " + fire + " |",
        "|---|---:|---:|---|---|---|" + "---:|" * (len(margins) + 1),
    ]
    for name, runs in groups:
        rows = np.concatenate([g for run in runs for g in run.gains])
        seeds = sum(len(run.gains) for run in runs)
        for jumped, label in ((0.0, "no"), (1.0, "yes")):
            part = rows[rows[:, 0] == jumped]
            if not part.size:  # a bag that glides moves under every option
                continue
            g, fraction = part[:, 1], part[:, 2]
            p10, p50, p90 = np.quantile(g, [0.1, 0.5, 0.9])
            early, late = np.median(g[fraction < 0.2]), np.median(g[fraction >= 0.8])
            shares = " | ".join(f"{np.mean(g > m):.2f}" for m in [0.0, *margins])
            lines.append(
                f"| {name} | {seeds} | {g.size:,} | {label} | "
                f"{' / '.join(_number(x) for x in (p10, p50, p90))} "
                f"| {_number(early)} / {_number(late)} | {shares} |"
            )
    return lines


def separation_table(groups: list[tuple[str, list[Measured]]]) -> list[str]:
    """Does the gain see the motion, or the time the option has run? Per run, the area under
    the ROC curve of "the target moved under the running option" (the chance that a check with
    motion scores above one without; 0.5: no separation) for three scores: the gain; the
    elapsed fraction of the option alone (the longer an option has run, the likelier a jump
    fell in it); and the gain less the median gain of the checks without motion in the same
    tenth of the option (those medians taken from these checks). Runs whose every check saw
    motion (a bag that glides) have no row."""
    lines = [
        "| run | checks with / without motion | AUC of the gain | of the elapsed fraction "
        "alone | of the gain less its median without motion at that tenth of the option |",
        "|---|---:|---:|---:|---:|",
    ]
    for name, runs in groups:
        rows = np.concatenate([g for run in runs for g in run.gains])
        moved, gain, fraction = rows[:, 0] == 1.0, rows[:, 1], rows[:, 2]
        if moved.all() or not moved.any():
            continue
        tenth = np.minimum((fraction * 10).astype(int), 9)
        medians = np.full(10, np.nan)
        for t in np.unique(tenth[~moved]):
            medians[t] = np.median(gain[~moved & (tenth == t)])
        less = gain - medians[tenth]
        scores = [
            auc(score[np.isfinite(score)], moved[np.isfinite(score)])
            for score in (gain, fraction, less)
        ]
        lines.append(
            f"| {name} | {moved.sum():,} / {(~moved).sum():,} | "
            + " | ".join(f"{a:.2f}" for a in scores)
            + " |"
        )
    return lines if len(lines) > 2 else []


def auc(score: np.ndarray, positive: np.ndarray) -> float:
    """The area under the ROC curve of ``score`` for the ``positive`` rows: the chance that a
    positive row scores above a negative one, ties counting one half (Mann-Whitney)."""
    from scipy.stats import rankdata

    n_pos, n_neg = int(positive.sum()), int((~positive).sum())
    if n_pos == 0 or n_neg == 0:
        return math.nan
    ranks = rankdata(score)
    return float((ranks[positive].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))


def eval_table(groups: list[tuple[str, list[Measured]]], margins: list[float]) -> list[str]:
    """J is the mean discounted return over seeds (+- its 95% interval over seeds where a
    row has more than one seed); the two differences are paired by seed (each seed's mean
    over the same evaluation seeds, the interval over seeds): the row minus the same task
    without checks, and a moving row minus the static task's row with the same checks. The
    rest are pooled over every episode of the row."""
    lines = [
        "| run | seeds | task | interruption | J | minus no checks | moving minus static "
        "| return in the second after a jump | decisions / task s | interruptions / task s |",
        "|---|---:|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    field = {name: k for k, name in enumerate(FIELDS)}
    static = TASKS.index("static")
    for name, runs in groups:
        table = np.concatenate([run.episodes for run in runs])
        per_seed = table[..., field["discounted_return"]].mean(axis=-1)  # (seed, task, case)
        every = runs[0].source.get("check_every", CHECK_EVERY)
        for t, task in enumerate(TASKS):
            for c, (label, _, _) in enumerate(cases(margins, every)):
                episodes = table[:, t, c]
                seconds = episodes[..., field["seconds"]].sum()
                after_jump = finite_mean(list(episodes[..., field["return_after_jump"]].ravel()))
                no_checks = _paired(per_seed[:, t, c], per_seed[:, t, 0]) if c else ""
                jumps = _paired(per_seed[:, t, c], per_seed[:, static, c]) if t != static else ""
                lines.append(
                    f"| {name} | {len(per_seed)} | {task} | {label} "
                    f"| {_mean_cell(per_seed[:, t, c])} | {no_checks} | {jumps} "
                    f"| {_number(after_jump)} "
                    f"| {episodes[..., field['decisions']].sum() / seconds:.2f} "
                    f"| {episodes[..., field['interruptions']].sum() / seconds:.2f} |"
                )
    return lines


def _mean_cell(per_seed: np.ndarray, sign: str = "") -> str:
    """The mean over seeds, +- its 95% interval where there is more than one seed."""
    mean, half = mean_and_interval(list(per_seed))
    return _number(mean, sign) + ("" if np.isnan(half) else f" +- {half:.3f}")


def _number(x: float, sign: str = "") -> str:
    """Three decimals, never "-0.000"; empty for NaN (nothing to measure)."""
    if np.isnan(x):
        return ""
    return f"{0.0 if round(x, 3) == 0 else x:{sign}.3f}"


def _paired(a: np.ndarray, b: np.ndarray) -> str:
    """Seed by seed ``a - b``: its mean +- 95% interval over seeds."""
    return _mean_cell(a - b, "+")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+", type=pathlib.Path)
    parser.add_argument("--episodes", type=int, default=10, help="per seed (default 10)")
    parser.add_argument("--margins", type=float, nargs="*", default=[0.1, 0.2, 0.3])
    parser.add_argument("--write", action="store_true")
    parser.add_argument(
        "--pool", action="store_true", help="a configuration's one-seed parts as one row"
    )
    parser.add_argument("--page", default="ctco.md", help="the docs page to write (ctco.md)")
    parser.add_argument(
        "--name", default="interruption", help="its blocks: NAME-gain and NAME-eval"
    )
    parser.add_argument(
        "--check-every",
        type=float,
        help="task seconds between checks, a whole number of base steps (default 0.02, or one "
        "base step where that is longer: 0.04 at 25 Hz)",
    )
    parser.add_argument(
        "--store",
        type=pathlib.Path,
        help="keep each run's measurements here (RUN_NAME.npz) and read them back while they "
        "are of the run as it is (its config.json, and its model.npz while it has one)",
    )
    args = parser.parse_args()
    if args.write:
        require_blocks(args.page, [f"{args.name}-gain", f"{args.name}-eval"])
    groups = [
        (
            name,
            [
                measured(run, args.episodes, args.margins, args.store, every)
                for run in runs
                for every in [check_interval(run, args.check_every)]
            ],
        )
        for name, runs in grouped(args.runs, args.pool)
    ]
    header = [measured_line(groups, args.episodes), ""]
    separation = separation_table(groups)
    gain = gain_table(groups, args.margins) + (["", *separation] if separation else [])
    publish(header + gain, args.page, f"{args.name}-gain", args.write)
    publish(header + eval_table(groups, args.margins), args.page, f"{args.name}-eval", args.write)


if __name__ == "__main__":
    main()
