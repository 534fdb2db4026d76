"""Shared test set-up: one JAX compilation cache for the whole run (agents built with the same
settings in several tests then compile once), shared by pytest-xdist's worker processes."""

import os

import pytest

from ctco.core.jax_cache import enable_compilation_cache


@pytest.fixture(scope="session", autouse=True)
def _jax_compilation_cache(tmp_path_factory):
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):  # each worker has its own basetemp in a shared one
        base = base.parent
    folder = base / "jax_cache"
    folder.mkdir(exist_ok=True)
    os.environ["CTCO_JAX_CACHE"] = str(folder)  # subprocesses of tests share it
    enable_compilation_cache(folder)
