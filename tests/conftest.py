"""Shared test set-up: one JAX compilation cache for the session (agents built with the same
settings in several tests then compile once)."""

import os

import pytest

from ctco.jax_cache import enable_compilation_cache


@pytest.fixture(scope="session", autouse=True)
def _jax_compilation_cache(tmp_path_factory):
    folder = tmp_path_factory.mktemp("jax_cache")
    os.environ["CTCO_JAX_CACHE"] = str(folder)  # subprocesses of tests share it
    enable_compilation_cache(folder)
