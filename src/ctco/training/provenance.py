"""What a run ran on: the package versions and the machine, kept in its ``config.json``.

A run's numbers depend on more than its settings: MuJoCo's and JAX's versions can move the
last bits of the physics and of the learner, and the machine sets the wall times. The loop
records both when a run starts and again whenever it is resumed with other software or on
another machine (``provenance``: a list of records, each from the task second it applies
to), so that a report can say which parts of an experiment ran on what.
"""

from __future__ import annotations

import functools
import hashlib
import os
import pathlib
import platform
from importlib import metadata
from typing import Any

PACKAGES = (
    "ctco",
    "jax",
    "jaxlib",
    "flax",
    "optax",
    "numpy",
    "mujoco",
    "dm_control",
    "gymnasium",
)
"""The packages whose versions a record names (those installed)."""


UNRECORDED: dict[str, Any] = {"from_task_seconds": 0.0, "software": {}, "machine": {}}
"""The first record of a run started before ctco recorded provenance (resumed since)."""


def software() -> dict[str, str]:
    """Python's version, those of `PACKAGES` by name, and ``ctco_source``: a digest of ctco's
    own source files (its version number does not move with every commit)."""
    versions = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    versions["ctco_source"] = source_digest()
    return versions


@functools.cache
def source_digest() -> str:
    """The first 12 hex digits of the SHA-256 of ctco's ``.py`` files (paths and contents)."""
    root = pathlib.Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:12]


def machine() -> dict[str, Any]:
    """The processor, the CPUs this process may use, and the operating system."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cpus = os.cpu_count() or 0
    return {"processor": _processor(), "cpus": cpus, "system": platform.platform()}


def _processor() -> str:
    cpuinfo = pathlib.Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text(errors="replace").splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def record(from_task_seconds: float) -> dict[str, Any]:
    """One record: the software and the machine, from ``from_task_seconds`` on."""
    return {
        "from_task_seconds": float(from_task_seconds),
        "software": software(),
        "machine": machine(),
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
    }


def extended(records: list[dict[str, Any]], from_task_seconds: float) -> list[dict[str, Any]]:
    """``records`` with this process's record appended where it differs from the last one
    (in software, machine or XLA flags): what a resumed run keeps."""
    now = record(from_task_seconds)
    if not records and from_task_seconds > 0:  # started before ctco recorded it
        records = [UNRECORDED]
    if records and _same(records[-1], now):
        return list(records)
    return [*records, now]


def _same(a: dict[str, Any], b: dict[str, Any]) -> bool:
    keys = ("software", "machine", "xla_flags")
    return all(a.get(k) == b.get(k) for k in keys)
