"""`ctco bench`'s arithmetic: the memory extrapolation and the peak-memory reader."""

import numpy as np
import pytest

from ctco.experiments.bench import _limit_text
from ctco.experiments.speed import _peak_rss_bytes, extrapolate_peak


def probe(rows, capacity):
    return {
        "rss_end": 5e8,
        "rows": rows,
        "bytes_per_row": 200.0,
        "capacity": capacity,
        "seconds": 10.0,
    }


def test_memory_grows_with_the_rows_still_to_come():
    # 100 rows in 10 s -> 240,000 rows in 400 minutes, 199,900 more of 200 bytes
    long = extrapolate_peak(probe(100.0, 1e6), minutes=400.0)
    assert long["rows_long"] == pytest.approx(240_000)
    assert long["peak_long"] == pytest.approx(5e8 + 200.0 * (240_000 - 100))


def test_a_full_replay_stops_the_growth():
    long = extrapolate_peak(probe(5_000.0, 1e6), minutes=400.0)  # 12 M rows wanted, 1 M kept
    assert long["rows_long"] == 1e6
    assert long["peak_long"] == pytest.approx(5e8 + 200.0 * (1e6 - 5_000))


def test_peak_memory_sees_a_new_allocation():
    before = _peak_rss_bytes()
    block = np.ones(int(before) + 50_000_000, dtype=np.uint8)  # more than the peak so far, touched
    assert _peak_rss_bytes() >= before + 40e6
    del block


def test_the_machine_limit_is_the_matmul_rate_over_the_flops_of_an_update():
    # 500 MFLOP per update at 100 GFLOP/s: at most 200 updates/s; ctco at 150 is 75% of it;
    # three times SB3's 80 updates/s would need 120 GFLOP/s, 1.2x the matmul rate
    text = _limit_text(5e8, 1e11, [("ctco SAC (JAX)", 150.0), ("SB3 SAC (PyTorch)", 80.0)])
    assert "take 5.0 ms: about **200 updates/s**" in text and "at 75% of that" in text
    assert "would need 120 GFLOP/s (1.2x the matmul rate)" in text


def test_the_numpy_actor_of_the_speed_bound_gives_the_compiled_policys_actions():
    """`numpy_sac_actor` (what benchmarks/one_step_bound.py times as "a numpy actor") computes
    SAC's deterministic actions as the compiled policy does; `policy_call_parts` times it beside
    the compiled call."""
    import ctco
    from ctco.experiments.speed import cpu_microseconds, numpy_sac_actor, policy_call_parts

    agent = ctco.SAC("cheetah", hz=50, seed=0, hidden=(32, 32), batch_size=32)
    obs = np.random.default_rng(0).normal(size=(5, agent.obs_dim))
    actor = numpy_sac_actor(agent)
    compiled = [agent._policy_params(o[None], True)[0] for o in obs]
    np.testing.assert_allclose([actor(o) for o in obs], compiled, rtol=1e-5, atol=1e-6)
    assert np.ptp(compiled, axis=0).min() > 1e-3  # the observations give different actions
    parts = policy_call_parts(agent)
    assert set(parts) == {"call", "dispatch", "numpy_forward"}
    assert all(0 < us < 1e5 for us in parts.values())
    calls = []
    assert cpu_microseconds(lambda: calls.append(1), calls=10, windows=3) >= 0
    assert len(calls) == 31  # one warm-up call, then 3 windows of 10
