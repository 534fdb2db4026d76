"""What a checkpoint holds besides the agent, and the check that a resume keeps its settings:
every seed's task state as arrays (the physics and the random generator, exactly), the running
episodes' totals padded into arrays, and settings compared as canonical JSON."""

from __future__ import annotations

import json
import pathlib
from typing import Any

import numpy as np

from ctco.agents.saving import config_to_json
from ctco.envs import is_control_task
from ctco.training.episodes import EpisodeTally


def padded(lists: list[list[float]]) -> np.ndarray:
    """Lists of different lengths as one array, NaN-padded."""
    out = np.full((len(lists), max([len(x) for x in lists] + [1])), np.nan)
    for i, values in enumerate(lists):
        out[i, : len(values)] = values
    return out


def tally_arrays(tallies: list[EpisodeTally]) -> dict[str, np.ndarray]:
    """The seeds' running episodes as arrays for the checkpoint."""
    return {
        "ep_discounted": np.array([t.discounted for t in tallies]),
        "ep_integral": np.array([t.integral for t in tallies]),
        "ep_steps": np.array([t.steps for t in tallies], dtype=np.int64),
        "ep_durations": padded([t.durations for t in tallies]),
        "ep_interruptions": np.array([t.interruptions for t in tallies], dtype=np.int64),
        "ep_executed_share": np.array([t.executed_share for t in tallies]),
    }


def tallies_from_arrays(a: dict[str, np.ndarray]) -> list[EpisodeTally]:
    """The seeds' running episodes from a checkpoint's `tally_arrays` (one written before
    interruptions were counted has none)."""
    seeds = len(a["ep_steps"])
    interruptions = a.get("ep_interruptions", np.zeros(seeds, np.int64))
    shares = a.get("ep_executed_share", np.zeros(seeds))
    return [
        EpisodeTally(
            float(d),
            float(i),
            int(k),
            [float(x) for x in row if np.isfinite(x)],
            int(n),
            float(share),
        )
        for d, i, k, row, n, share in zip(
            a["ep_discounted"],
            a["ep_integral"],
            a["ep_steps"],
            a["ep_durations"],
            interruptions,
            shares,
            strict=True,
        )
    ]


def env_state_arrays(env: Any) -> dict[str, np.ndarray]:
    """The env's state as arrays for the checkpoint (a `TimedEnv` gives arrays itself)."""
    state = env.get_state()
    if not is_control_task(env):
        return state
    name, key, pos, has_gauss, cached = state["random"]
    assert name == "MT19937"
    arrays = {
        "physics": np.asarray(state["physics"]),
        "random_key": np.asarray(key),
        "random_pos": np.array(pos),
        "random_has_gauss": np.array(has_gauss),
        "random_cached": np.array(cached),
        "steps": np.array(state["steps"]),
        "needs_reset": np.array(state["needs_reset"]),
    }
    if "task" in state:
        arrays["task"] = np.asarray(state["task"])
    return arrays


def env_state_from_arrays(env: Any, a: dict[str, np.ndarray]) -> dict[str, Any]:
    if not is_control_task(env):
        return a
    random = (
        "MT19937",
        a["random_key"],
        int(a["random_pos"]),
        int(a["random_has_gauss"]),
        float(a["random_cached"]),
    )
    state = {
        "physics": a["physics"],
        "random": random,
        "steps": int(a["steps"]),
        "needs_reset": bool(a["needs_reset"]),
    }
    if "task" in a:
        state["task"] = a["task"]
    return state


def budget_to_extend(run_dir: pathlib.Path, saved: dict[str, Any], budget: float) -> float:
    """The budget a checkpoint (its settings ``saved``) was written for, which extending the
    run to ``budget`` may only lengthen."""
    started_with = saved.get("task_seconds")
    if started_with is None:
        raise ValueError(
            f"{run_dir} holds a real-time run, which has no budget to extend; "
            "resume it with --realtime --resume"
        )
    if budget < float(started_with):
        raise ValueError(
            f"{run_dir} was started with task_seconds={float(started_with):g}; extending "
            f"it needs a budget of at least that, not {budget:g}"
        )
    return float(started_with)


def check_same_settings(
    run_dir: pathlib.Path, saved: dict[str, Any], mine: dict[str, Any], config: Any
) -> None:
    """Refuse to resume with settings other than the checkpoint's.

    A setting the library gained after the checkpoint was written counts as its default, so
    that upgrading ctco does not strand half-finished runs.
    """
    defaults = config_to_json(type(config)())
    saved_config = {**defaults, **saved.get("config", {})}
    flat_saved = {**{f"config.{k}": v for k, v in saved_config.items()}, **saved}
    flat_mine = {**{f"config.{k}": v for k, v in mine["config"].items()}, **mine}
    flat_saved.pop("config", None)
    flat_mine.pop("config", None)
    for k in sorted(flat_mine):
        if canonical(flat_mine[k]) != canonical(flat_saved.get(k)):
            longer = k == "task_seconds" and flat_mine[k] > flat_saved.get(k, np.inf)
            hint = " (or extend it to the longer budget: extend=True, --extend)" if longer else ""
            raise ValueError(
                f"{run_dir} was started with {k}={flat_saved.get(k)!r}, not {flat_mine[k]!r}; "
                f"resume with the same settings{hint}"
            )


def canonical(value: Any) -> str:
    """Settings as comparable text, the same whatever their key order."""
    return json.dumps(value, sort_keys=True)
