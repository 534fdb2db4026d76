"""`ctco bench`'s arithmetic: the memory extrapolation and the peak-memory reader."""

import numpy as np
import pytest

from ctco.bench import _peak_rss_bytes, extrapolate_peak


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
