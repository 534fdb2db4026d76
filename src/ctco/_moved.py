"""Old import paths of modules that moved into the layer packages, kept working.

Until December 2026 every module sat flat in ``ctco/`` (``ctco.loop``, ``ctco.timing``, ...).
They now live in ``core``, ``envs``, ``agents``, ``training`` and ``experiments``; an import of
an old path returns the module at its new home (the same object, so patching either name patches
both).
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import types
from collections.abc import Sequence

MOVED = {
    "ctco.timing": "ctco.core.timing",
    "ctco.options": "ctco.core.options",
    "ctco.decision": "ctco.core.decision",
    "ctco.config": "ctco.core.config",
    "ctco.random_streams": "ctco.core.random_streams",
    "ctco.observations": "ctco.core.observations",
    "ctco.npz_files": "ctco.core.npz_files",
    "ctco.jax_cache": "ctco.core.jax_cache",
    "ctco.statistics": "ctco.core.statistics",
    "ctco.markdown": "ctco.core.markdown",
    "ctco.executor": "ctco.envs.executor",
    "ctco.learner": "ctco.agents.learner",
    "ctco.replay": "ctco.agents.replay",
    "ctco.loop": "ctco.training.loop",
    "ctco.evaluate": "ctco.training.evaluate",
    "ctco.callbacks": "ctco.training.callbacks",
    "ctco.run_log": "ctco.training.run_log",
    "ctco.realtime": "ctco.training.realtime",
    "ctco.thesis": "ctco.experiments.thesis",
    "ctco.sweep": "ctco.experiments.sweep",
    "ctco.report": "ctco.experiments.report",
    "ctco.bench": "ctco.experiments.bench",
}
"""Old module path -> new module path."""


class _Alias(importlib.abc.Loader):
    def __init__(self, target: str) -> None:
        self.target = target

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        return importlib.import_module(self.target)

    def exec_module(self, module: types.ModuleType) -> None:
        pass  # the module at its new home has run already


class _MovedModules(importlib.abc.MetaPathFinder):
    def find_spec(
        self,
        fullname: str,
        path: Sequence[str] | None,
        target: types.ModuleType | None = None,
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname not in MOVED:
            return None
        return importlib.machinery.ModuleSpec(fullname, _Alias(MOVED[fullname]))


def install() -> None:
    if not any(isinstance(finder, _MovedModules) for finder in sys.meta_path):
        sys.meta_path.append(_MovedModules())
