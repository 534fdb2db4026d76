"""Normalized RBF options (thesis eq. 4.5 and 4.6)."""

import math

import numpy as np
import pytest

from ctco.core import options


def gaussian(x, c, h):
    return math.exp(-((x - c) ** 2) / (2 * h))


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8])
def test_features_are_positive_and_rows_sum_to_one(n):
    x = np.linspace(-0.5, 1.5, 101)
    phi = options.rbf_features(x, n)
    assert phi.shape == (101, n)
    assert np.all(phi > 0)
    np.testing.assert_allclose(phi.sum(axis=1), 1.0, rtol=1e-14)


def test_default_centres_and_widths():
    np.testing.assert_allclose(options.rbf_centres(3), [-1 / 6, 0.5, 7 / 6])
    np.testing.assert_allclose(options.rbf_centres(2), [-0.25, 1.25])
    assert options.rbf_std(3) == pytest.approx((1 + 1 / 3) / (3 * math.sqrt(2)))
    assert options.rbf_std(3) == pytest.approx(0.3142696805, rel=1e-9)


@pytest.mark.parametrize(("x", "n"), [(0.0, 3), (0.3, 3), (0.77, 3), (0.5, 2), (0.9, 4)])
def test_features_match_equation_4_6_by_hand(x, n):
    c = [-0.5 / n + j * (1 + 1 / n) / (n - 1) for j in range(n)]
    h = ((1 + 1 / n) / (n * math.sqrt(2))) ** 2
    b = [gaussian(x, cj, h) for cj in c]
    expected = [bj / sum(b) for bj in b]
    np.testing.assert_allclose(options.rbf_features(x, n), expected, rtol=1e-12)


def test_one_rbf_is_a_constant_action():
    omega = np.array([[0.3], [-0.7]])
    a = options.action_at(omega, np.linspace(0, 0.5, 11), duration=0.5)
    np.testing.assert_allclose(a, np.tile([0.3, -0.7], (11, 1)), rtol=0, atol=0)


def test_actions_stay_within_the_bounds_of_omega():
    rng = np.random.default_rng(0)
    for _ in range(50):
        omega = rng.uniform(-1, 1, (3, 4))
        a = options.action_at(omega, np.linspace(0, 2.0, 200), duration=rng.uniform(0.05, 1.0))
        assert np.all(a <= omega.max(axis=1) + 1e-12)
        assert np.all(a >= omega.min(axis=1) - 1e-12)


def test_action_at_is_equation_4_5():
    omega = np.array([[1.0, -1.0, 0.5], [0.0, 0.2, -0.4]])
    t, d = np.array([0.0, 0.13, 0.4]), 0.4
    phi = options.rbf_features(t / d, 3)
    np.testing.assert_allclose(options.action_at(omega, t, d), phi @ omega.T, rtol=1e-14)
    # at the start the first RBF dominates, at the end the last one
    a0, a1 = options.action_at(omega, [0.0, d], d)
    assert a0[0] > 0.5 and a1[0] < 0.5


@pytest.mark.parametrize(("d", "dt", "k"), [(0.5, 0.02, 25), (0.5, 0.002, 250), (0.051, 0.01, 6)])
def test_option_actions_runs_ceil_d_over_dt_steps_at_times_j_dt(d, dt, k):
    omega = np.array([[1.0, -1.0, 0.5]])
    a = options.option_actions(omega, d, dt)
    assert a.shape == (k, 1)
    np.testing.assert_allclose(a, options.action_at(omega, np.arange(k) * dt, d))


def test_zero_duration_is_one_step_at_the_start():
    omega = np.array([[1.0, -1.0, 0.5]])
    np.testing.assert_allclose(
        options.option_actions(omega, 0.0, 0.02), options.action_at(omega, [0.0], 1.0)
    )


def test_flat_omega_is_row_major_per_action_dimension():
    w = options.as_omega(np.arange(6.0), action_dim=2)
    np.testing.assert_array_equal(w, [[0, 1, 2], [3, 4, 5]])
    with pytest.raises(ValueError, match="multiple of action_dim=2"):
        options.as_omega(np.arange(5.0), action_dim=2)


@pytest.mark.parametrize("bad", [0, -1, 2.5, True])
def test_bad_number_of_rbfs(bad):
    with pytest.raises(ValueError, match="n_rbf must be an integer >= 1"):
        options.rbf_features(0.5, bad)
