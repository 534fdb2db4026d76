"""The continuous-time protocol: discounts, step counts and returns (thesis 5.1)."""

import math

import numpy as np
import pytest

from ctco.core import timing


def test_gamma_step_is_exp_minus_rho_dt():
    # thesis 5.1.1: dt = 0.05 s and rho = 0.4 give gamma = 0.98
    assert timing.gamma_step(0.05) == pytest.approx(0.98, abs=2e-4)
    assert timing.gamma_step(0.002, rho=0.4) == math.exp(-0.0008)
    assert timing.gamma_step(0.02, rho=0.0) == 1.0


def test_discount_of_k_steps_is_gamma_to_the_k():
    gamma = timing.gamma_step(0.01)
    np.testing.assert_allclose(timing.discount([0, 1, 7], 0.01), [1.0, gamma, gamma**7], rtol=1e-14)
    # the same physical time is discounted the same at any frequency
    assert timing.discount(500, 0.002) == pytest.approx(timing.discount(50, 0.02), rel=1e-12)


@pytest.mark.parametrize(
    ("d", "dt", "k"),
    [
        (0.06, 0.02, 3),  # 0.06 / 0.02 = 2.9999999999999996 in floating point
        (0.3, 0.1, 3),  # 0.3 / 0.1 = 2.9999999999999996
        (0.07, 0.01, 7),  # 0.07 / 0.01 = 7.000000000000001
        (0.061, 0.02, 4),
        (0.0201, 0.02, 2),
        (1.0, 0.002, 500),
        (1e-6, 0.02, 1),
        (0.0, 0.02, 1),
    ],
)
def test_option_steps_is_ceil_with_at_least_one(d, dt, k):
    assert int(timing.option_steps(d, dt)) == k


def test_option_steps_vectorized():
    np.testing.assert_array_equal(
        timing.option_steps([0.01, 0.02, 0.021, 0.5], 0.02), [1, 1, 2, 25]
    )


def test_whole_steps_and_its_errors():
    assert timing.whole_steps(20.0, 0.002) == 10000
    assert timing.whole_steps(1 / 250, 0.002) == 2
    with pytest.raises(ValueError, match=r"0\.003 s is not a whole number of base steps of 0\.002"):
        timing.whole_steps(0.003, 0.002)
    with pytest.raises(ValueError, match="must be a finite number > 0"):
        timing.whole_steps(-1.0, 0.002)


@pytest.mark.parametrize("bad", [0.0, -50.0, float("nan"), float("inf")])
def test_dt_from_hz_rejects_bad_frequencies(bad):
    with pytest.raises(ValueError, match=r"hz must be a finite number > 0, got"):
        timing.dt_from_hz(bad)


def test_discounted_return_matches_hand_computation():
    dt = 0.1
    rewards = np.array([1.0, 0.0, 2.0, -1.0]) * dt
    g = math.exp(-0.4 * dt)
    expected = (1.0 + 0.0 * g + 2.0 * g**2 - 1.0 * g**3) * dt
    assert timing.discounted_return(rewards, dt) == pytest.approx(expected, rel=1e-14)
    assert timing.integral_return(rewards) == pytest.approx(0.2, rel=1e-14)


@pytest.mark.parametrize("hz", [50, 100, 250, 500])
def test_returns_approximate_the_continuous_integrals(hz):
    """A reward rate of 1 for 20 s: J -> (1 - exp(-0.4*20)) / 0.4 as dt -> 0 (eq. 5.1)."""
    dt = 1.0 / hz
    rewards = np.full(round(20 * hz), 1.0 * dt)
    exact = (1.0 - math.exp(-8.0)) / 0.4
    # a left Riemann sum of exp(-rho t) over-estimates by about rho * dt / 2 (relative)
    assert timing.discounted_return(rewards, dt) == pytest.approx(exact, rel=0.4 * dt)
    assert timing.integral_return(rewards) == pytest.approx(20.0, rel=1e-12)
