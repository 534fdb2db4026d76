"""An agent's file format: its learned state as flat arrays in one ``.npz`` (`ctco.core.npz_files`
writes and verifies it), its configuration as JSON, and the way back into live learner state."""

from __future__ import annotations

import dataclasses
import pathlib
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import serialization

from ctco.core.npz_files import read_npz


def flatten(tree: Any, prefix: str = "") -> dict[str, np.ndarray]:
    """Nested dicts of arrays -> ``{"a/b/c": array}``."""
    out: dict[str, np.ndarray] = {}
    if isinstance(tree, dict):
        for key, value in tree.items():
            out.update(flatten(value, f"{prefix}{key}/"))
    else:
        out[prefix[:-1]] = np.asarray(tree)
    return out


def unflatten(arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """The inverse of `flatten`."""
    root: dict[str, Any] = {}
    for path, value in arrays.items():
        node = root
        *parents, leaf = path.split("/")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    return root


ADDED_LEAVES = ("beta_h",)
"""Learner-state entries ctco gained after files were written: a file without one keeps the
new state's initial value (for CTCO with a fixed beta_h, that value)."""


def restore_learner_state(current: Any, saved: Any) -> Any:
    """``saved`` (nested arrays as ``state_dict`` wrote them) in the structure of ``current``."""
    template = serialization.to_state_dict(current)
    arrays = flatten(saved)
    for name in ADDED_LEAVES:
        if name in template and name not in arrays:
            arrays[name] = np.asarray(template[name])
    loaded = fill_like(template, arrays)
    return jax.tree.map(jnp.asarray, serialization.from_state_dict(current, loaded))


def fill_like(template: Any, arrays: dict[str, np.ndarray], prefix: str = "") -> Any:
    """``template`` (nested dicts) with every leaf replaced by ``arrays[path]``.

    Unlike `unflatten`, this keeps empty sub-dicts (e.g. optax's empty states), which a flat
    file cannot represent.
    """
    if isinstance(template, dict):
        return {k: fill_like(v, arrays, f"{prefix}{k}/") for k, v in template.items()}
    path = prefix[:-1]
    if path not in arrays:
        raise ValueError(f"the saved state has no entry {path!r}: it was saved by another agent")
    value = arrays[path]
    if np.shape(value) != np.shape(template):
        raise ValueError(
            f"saved {path!r} has shape {np.shape(value)}, expected {np.shape(template)}: "
            "it was saved with other settings or another task"
        )
    return value


def read_saved(path: str | pathlib.Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    path = pathlib.Path(path)
    if not path.exists() and path.with_suffix(".npz").exists():
        path = path.with_suffix(".npz")
    if not path.exists():
        raise ValueError(f"no saved agent at {path}")
    meta, arrays = read_npz(path)
    if any(key.startswith("agent/") for key in arrays):  # a run's checkpoint.npz
        arrays = {k.removeprefix("agent/"): v for k, v in arrays.items() if k.startswith("agent/")}
    if not {"agent", "config", "env", "seeds"} <= set(meta):
        raise ValueError(
            f"{path} is a ctco file but not a saved agent (it says {sorted(meta)}); "
            "load a model.npz or a checkpoint.npz"
        )
    return meta, arrays


def config_to_json(config: Any) -> dict[str, Any]:
    """A config dataclass as JSON-ready values (tuples become lists)."""
    return {
        k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(config).items()
    }


def config_from_json(cls: type, values: dict[str, Any]) -> dict[str, Any]:
    """The inverse of `config_to_json`: keyword arguments for ``cls``."""
    tuples = {f.name for f in dataclasses.fields(cls) if isinstance(f.default, tuple)}
    return {k: tuple(v) if k in tuples else v for k, v in values.items()}
