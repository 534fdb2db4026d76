"""How ctco sets XLA's threading before JAX starts (`ctco.core.jax_cache`)."""

import os

import pytest

from ctco.core.jax_cache import SINGLE_THREADED_XLA, use_single_threaded_xla


@pytest.mark.parametrize(
    ("before", "after"),
    [
        (None, SINGLE_THREADED_XLA),
        ("--xla_dump_to=/tmp/x", f"--xla_dump_to=/tmp/x {SINGLE_THREADED_XLA}"),
        ("--xla_cpu_multi_thread_eigen=true", "--xla_cpu_multi_thread_eigen=true"),
        ("intra_op_parallelism_threads=2", "intra_op_parallelism_threads=2"),
    ],
)
def test_single_threaded_xla_keeps_the_users_flags_and_their_choice_of_threads(
    before, after, monkeypatch
):
    if before is None:
        monkeypatch.delenv("XLA_FLAGS", raising=False)
    else:
        monkeypatch.setenv("XLA_FLAGS", before)
    use_single_threaded_xla()
    assert os.environ["XLA_FLAGS"] == after
