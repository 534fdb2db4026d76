"""One run from its `RunSpec`: the agent it names, trained into a folder. `ctco train` and every
run of a sweep go through these two functions, so that a run of a sweep is the `ctco train` of
the same settings, bit for bit."""

from __future__ import annotations

import pathlib
from collections.abc import Callable
from typing import Any

from ctco.agents.base import Agent
from ctco.core.config import typed_settings
from ctco.experiments.specs import RunSpec
from ctco.training.loop import TrainResult


def agent_for(spec: RunSpec, env: Any = None) -> Agent:
    """The agent of ``spec`` (its settings in the config's own types) on ``spec.task`` with its
    ``task_options``, or on ``env`` (anything the agents take as a task)."""
    from ctco.agents import AGENTS

    cls = AGENTS[spec.agent]
    settings = typed_settings(cls.config_class, dict(spec.settings))
    task = env if env is not None else _task_of(spec) if spec.task_options else spec.task
    return cls(task, hz=spec.hz, seeds=list(spec.seeds), **settings)


def _task_of(spec: RunSpec) -> Callable[[int], Any]:
    """``spec``'s task with its options, as a function of the seed (how the agents take a
    task with options)."""
    from ctco.envs import make

    options = dict(spec.task_options)
    return lambda seed: make(spec.task, hz=spec.hz, seed=seed, **options)


def train_spec(
    spec: RunSpec,
    run_dir: str | pathlib.Path,
    *,
    env: Any = None,
    resume: bool = False,
    extend: bool = False,
    checkpoint_every: float | None = 600.0,
    eval_every: float | None = 300.0,
    eval_episodes: int = 3,
    progress: bool = False,
) -> TrainResult:
    """Trains ``spec``'s agent for ``spec.minutes`` task minutes into ``run_dir`` (the
    options are `ctco.training.loop.train`'s)."""
    return agent_for(spec, env).learn(
        spec.minutes * 60.0,
        run_dir=run_dir,
        resume=resume,
        extend=extend,
        checkpoint_every=checkpoint_every,
        eval_every=eval_every,
        eval_episodes=eval_episodes,
        progress=progress,
    )
