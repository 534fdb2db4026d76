"""Compiled programs shared by the agents of one configuration in a process.

An agent's jitted functions (initialisation, acting, updates) are bound to the agent, and JAX
caches what it traced per function object: every new agent traced, lowered and loaded from the
compilation cache its own programs again, 3-4 s for a small CTCO, before a 20-task-second run's
second of learning. The agents of one configuration (`program_key`) now share one set: a later
agent (a resumed run, an evaluation, `ctco report`'s trained agents, a test, a notebook) starts
at once. The programs are traced on a copy of the first agent made before its state, replay
and tasks exist, so the copy holds none of them (a traced function that read one would fail,
not go stale) and keeps no large array alive.
"""

from __future__ import annotations

import copy
from collections import OrderedDict
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeVar

if TYPE_CHECKING:
    from ctco.agents.base import Agent

AgentT = TypeVar("AgentT", bound="Agent")
ProgramsT = TypeVar("ProgramsT")

KEPT = 16
"""How many configurations' programs a process keeps (the least recently used goes)."""

_shared: OrderedDict[tuple[Any, ...], Any] = OrderedDict()


def program_key(agent: Agent) -> tuple[Any, ...]:
    """What an agent's programs are made of: its class and settings, and its task's rate,
    observation layout and action box (an agent builds its networks, optimisers and bounds
    from these alone before it makes its programs)."""
    bounds = (agent.action_low.shape, agent.action_low.tobytes(), agent.action_high.tobytes())
    return (type(agent), repr(agent.config), float(agent.dt), repr(agent.layout), bounds)


def shared_programs(agent: AgentT, build: Callable[[AgentT], ProgramsT]) -> ProgramsT:
    """``build(owner)``'s programs for ``agent``'s configuration: built for the first agent of
    it in this process (``owner``, a copy of it without its tasks) and returned to the later
    ones."""
    key = program_key(agent)
    if key in _shared:
        _shared.move_to_end(key)
        return _shared[key]
    owner = copy.copy(agent)
    del owner.envs, owner._env_factory
    programs = build(owner)
    _shared[key] = programs
    while len(_shared) > KEPT:
        _shared.popitem(last=False)
    return programs
