"""Tests for steertune_ros.core.lag_response: the response to any sampled input."""

import numpy as np
import pytest

from steertune_ros.core.lag_response import input_response, side_inputs, switches
from steertune_ros.core.plant_id import step_response


def staircase(seed, n=1500):
    """Sample times with jitter and a held input of random levels and hold lengths, zero at
    first and at the end."""
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.007, 0.013, n)) - 0.5
    u = np.zeros(n)
    k = int(np.searchsorted(t, 0.0))
    while k < n - 200:
        hold = int(rng.integers(5, 80))
        u[k:k + hold] = rng.choice([-0.8, -0.4, 0.0, 0.3, 0.8])
        k += hold
    return t, u


def superposed(t, u, tau, theta):
    """The same response summed directly: a `step_response` per change of the input."""
    out = np.zeros(t.size)
    for tk, du in zip(*switches(t, u)):
        out += step_response(t - tk, 1.0, tau, du, theta)
    return out


@pytest.mark.parametrize("seed, tau, theta", [(0, 0.13, 0.071), (1, 0.02, 0.0),
                                              (2, 1.2, 0.29), (3, 0.004, 0.013)])
def test_response_is_the_sum_of_shifted_step_responses(seed, tau, theta):
    t, u = staircase(seed)
    R, _, _ = input_response(t, *switches(t, u), tau, theta)
    np.testing.assert_allclose(R, superposed(t, u, tau, theta), rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed, tau, theta", [(4, 0.13, 0.071), (5, 0.6, 0.2)])
def test_derivatives_match_central_differences(seed, tau, theta):
    t, u = staircase(seed)
    sw = switches(t, u)
    _, R_tau, R_theta = input_response(t, *sw, tau, theta)
    h = 1e-6
    for k, analytic in ((0, R_tau), (1, R_theta)):
        step = np.array([h, 0.0]) if k == 0 else np.array([0.0, h])
        plus = superposed(t, u, *(np.array([tau, theta]) + step))
        minus = superposed(t, u, *(np.array([tau, theta]) - step))
        np.testing.assert_allclose(analytic, (plus - minus) / (2 * h), rtol=0, atol=2e-6)


def test_one_pulse_is_the_step_response_with_its_close():
    t = np.arange(-50, 600) * 0.01
    u = np.where((t >= 0.0) & (t < 2.0), 0.8, 0.0)
    R, _, _ = input_response(t, *switches(t, u), 0.2, 0.1)
    np.testing.assert_allclose(R, step_response(t, 1.0, 0.2, 0.8, 0.1, t_close=2.0),
                               rtol=0, atol=1e-12)


def test_switches_and_sides():
    t = np.arange(6) * 0.01
    u = np.array([0.5, 0.5, -0.5, -0.5, 0.0, 0.0])
    ts, du = switches(t, u)
    np.testing.assert_array_equal(ts, [0.0, 0.02, 0.04])
    np.testing.assert_array_equal(du, [0.5, -1.0, 0.5])
    pos, neg = side_inputs(u)
    np.testing.assert_array_equal(pos, [0.5, 0.5, 0, 0, 0, 0])
    np.testing.assert_array_equal(neg, [0, 0, -0.5, -0.5, 0, 0])
    assert switches(t, np.zeros(6))[0].size == 0
    R, R_tau, R_theta = input_response(t, *switches(t, np.zeros(6)), 0.1, 0.0)
    assert not (R.any() or R_tau.any() or R_theta.any())
