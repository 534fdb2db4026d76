"""Which runs a sweep trains, in which parts and in which order, and the checks that a sweep
folder holds this sweep (`sweep.json`) and that no two runs share a folder."""

from __future__ import annotations

import json
import pathlib
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

from ctco.experiments.run_status import RunStatus, can_extend, resumes
from ctco.experiments.specs import RunSpec, split_seeds


def plan_runs(
    runs: Sequence[RunSpec],
    root: pathlib.Path,
    seeds_per_run: int | None = None,
    extend: bool = False,
) -> list[RunSpec]:
    """The runs to train for ``runs`` in the sweep folder ``root``: each configuration as the
    folder already holds it, whole (its folder exists) or in parts (listed in ``sweep.json``;
    with ``extend``, parts of a shorter budget too, now with the longer one), so that no seed
    is trained twice; any other whole, or in parts of ``seeds_per_run`` seeds (`split_seeds`)."""
    stored_path = root / "sweep.json"
    stored = json.loads(stored_path.read_text()) if stored_path.exists() else {}
    held = [RunSpec.from_dict(d) for d in stored.values()]
    planned: list[RunSpec] = []
    for run in runs:
        parts = [
            replace(h, minutes=run.minutes)
            for h in held
            if h.part
            and h.configuration == run.configuration
            and _same_budget(h, run, extend)
            and set(h.seeds) <= set(run.seeds)
        ]
        whole_held = (root / run.folder).exists()
        if whole_held or not (parts or seeds_per_run):
            planned.append(run)
            continue
        covered = {s for h in parts for s in h.seeds}
        rest = tuple(s for s in run.seeds if s not in covered)
        planned += parts
        if rest:
            new = split_seeds(replace(run, seeds=rest), seeds_per_run or len(rest))
            planned += [replace(r, part=True) for r in new] if parts else new
    return planned


def _longer(stored: dict[str, Any], spec: dict[str, Any]) -> bool:
    """Whether ``spec`` is the run ``stored`` with a longer budget."""
    try:
        old, new = RunSpec.from_dict(stored), RunSpec.from_dict(spec)
    except (KeyError, TypeError, ValueError):
        return False
    return old.minutes < new.minutes and replace(old, minutes=new.minutes) == new


def in_start_order(todo: Sequence[RunStatus]) -> list[RunStatus]:
    """The runs to train with those that resume from a checkpoint (``partial``, ``shorter``,
    and a ``failed`` one that left a checkpoint, for ``--retry-failed``) first, the rest after
    them, each group in the plan's order: a sweep started again first finishes what it had
    begun, so a stop costs the fewest unfinished runs."""
    return sorted(todo, key=lambda status: not resumes(status))


def seeds_first(runs: Sequence[RunSpec]) -> list[RunSpec]:
    """The runs with every configuration's first seed before any second seed, and so on (a
    stable sort by a run's first seed): a sweep of one-seed parts stopped midway has then
    trained each configuration about as far as the others."""
    return sorted(runs, key=lambda run: min(run.seeds))


def check_own_folders(runs: Sequence[RunSpec]) -> None:
    """Two runs of one sweep must never train into one folder."""
    seen: dict[str, RunSpec] = {}
    for run in runs:
        if run.folder in seen:
            raise ValueError(
                f"two runs of the sweep would train into {run.folder} ({seen[run.folder].label!r} "
                f"and {run.label!r}): does a --set fix a setting that the experiment varies?"
            )
        seen[run.folder] = run


def _same_budget(held: RunSpec, run: RunSpec, extend: bool) -> bool:
    """Whether ``held`` is ``run``'s budget, or, extending, a shorter one."""
    return held.minutes == run.minutes or (extend and held.minutes < run.minutes)


def check_same_sweep(
    root: pathlib.Path, runs: Sequence[RunSpec], extend: bool = False, suggest_extend: bool = True
) -> None:
    """``sweep.json`` records the runs; a folder holds one sweep (more runs may be added;
    extending, a run recorded with a shorter budget is recorded again with the longer one
    where its folder can be extended, and stays as it was where it cannot)."""
    path = root / "sweep.json"
    mine = {r.folder: r.as_dict() for r in runs}
    if path.exists():
        stored = json.loads(path.read_text())
        for name, spec in list(mine.items()):
            if name not in stored or stored[name] == spec:
                continue
            longer = _longer(stored[name], spec)
            if extend and longer:
                if not can_extend(root / name, RunSpec.from_dict(spec)):
                    mine[name] = stored[name]  # it stays the shorter run (skipped as foreign)
                continue
            hint = " or extend it to this budget (--extend)" if suggest_extend and longer else ""
            raise ValueError(
                f"{root} already holds run {name} with other settings ({stored[name]}); "
                f"use another folder for a sweep with another budget or seeds{hint}"
            )
        split = [r for r in runs if r.part]
        for name, spec in list(stored.items()):  # a run never started, now trained in parts
            whole = RunSpec.from_dict(spec)
            planned = any(
                whole.configuration == r.configuration and _same_budget(whole, r, extend)
                for r in split
            )
            if planned and not whole.part and not (root / name).exists():
                del stored[name]
        mine = {**stored, **mine}
    partial = path.with_name("sweep.json.partial")  # a kill midway leaves the old file whole
    partial.write_text(json.dumps(mine, indent=2))
    partial.replace(path)
