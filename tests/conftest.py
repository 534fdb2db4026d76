"""Shared test set-up:

- XLA's backend optimisations off (``--xla_backend_optimization_level=0``, added to XLA_FLAGS
  before JAX starts, and so in every subprocess a test starts). The tests' networks are small
  (32 x 32), so most of a test's time was compiling: a two-seed CTCO training of 30 task-seconds
  compiled its programs in 57 s of its 72, 21 s of its 42 with the flag, and the warm run took
  the same time either way (27.0 s and 26.7 s). Not for real runs: the default 256 x 256 CTCO
  trained 1.26 times slower with it. ``CTCO_TESTS_FULL_XLA=1`` keeps XLA's default.
- One JAX compilation cache for the whole run (agents built with the same settings in several
  tests then compile once), shared by pytest-xdist's worker processes.
- The heaviest test files first (`HEAVIEST_FIRST`), so that the two workers finish together.
"""

import os

import pytest

TEST_XLA_FLAG = "--xla_backend_optimization_level=0"
if os.environ.get("CTCO_TESTS_FULL_XLA") != "1" and TEST_XLA_FLAG not in os.environ.get(
    "XLA_FLAGS", ""
):
    os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {TEST_XLA_FLAG}".strip()

from ctco.core.jax_cache import enable_compilation_cache  # noqa: E402 (after XLA_FLAGS)


@pytest.fixture(scope="session", autouse=True)
def _jax_compilation_cache(tmp_path_factory):
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):  # each worker has its own basetemp in a shared one
        base = base.parent
    folder = base / "jax_cache"
    folder.mkdir(exist_ok=True)
    os.environ["CTCO_JAX_CACHE"] = str(folder)  # subprocesses of tests share it
    enable_compilation_cache(folder)


HEAVIEST_FIRST = (
    "test_loop.py",
    "test_sweep.py",
    "test_sweep_interrupts.py",
    "test_decision_cost.py",
    "test_timed_env.py",
    "test_realtime.py",
    "test_learning.py",
    "test_cli.py",
    "test_interruption.py",
    "test_visual_reacher.py",
)
"""The files that take longest (1-4 minutes each on two cores), started first: pytest-xdist
hands out whole files (``--dist loadfile``) in collection order, and alphabetically the sweep
files came last, so one worker ran them while the other had nothing left to do."""


def pytest_collection_modifyitems(items):
    rank = {name: i for i, name in enumerate(HEAVIEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: files keep order
