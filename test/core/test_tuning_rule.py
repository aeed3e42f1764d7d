"""Tests for steertune_ros.core.tuning_rule (thesis Table 3.2)."""

import math

import numpy as np
import pytest

from steertune_ros.core.adrc import AdrcError, AdrcParams, ErrorAdrc
from steertune_ros.core.metrics import hfr, hfr_cutoff, nrmse
from steertune_ros.core.reference import SineSweep, sine_sweep
from steertune_ros.core.tuning_rule import (
    TABLE_3_2, TAU_MAX_CALIBRATED, TAU_SPLIT, AdrcTuning, TuningError, omega_cl_second_order,
    thesis_rule)


@pytest.mark.parametrize('K', [0.1478, 1.0, 25.0])
@pytest.mark.parametrize('tau', [0.001, 0.01, 0.2, 0.45, 0.4999999, TAU_SPLIT])
def test_fast_regime_is_first_order(K, tau):
    t = thesis_rule(K, tau)
    assert (t.order, t.b0, t.omega_cl, t.k_eso, t.half_gain) == (1, K, 2.0, 5.0, True)
    assert 'Table 3.2' in t.rule


@pytest.mark.parametrize('K', [0.5, 1.0, 3.0])
@pytest.mark.parametrize('tau, omega', [
    (0.5000001, 0.77 * 0.25 - 2.21 * 0.5 + 3.23),   # 2.3175
    (0.8, 1.9548), (1.0, 1.79), (1.5, 1.6475), (2.0, 1.89)])
def test_slow_regime_is_second_order(K, tau, omega):
    t = thesis_rule(K, tau)
    assert (t.order, t.k_eso, t.half_gain) == (2, 3.0, True)
    assert t.b0 == pytest.approx(K / tau, rel=1e-15)
    assert t.omega_cl == pytest.approx(omega, rel=1e-6)


def test_polynomial_minimum_and_positivity():
    tau_min = 2.21 / (2 * 0.77)
    assert tau_min == pytest.approx(1.435, abs=1e-3)
    w_min = omega_cl_second_order(tau_min)
    assert w_min == pytest.approx(3.23 - 2.21 ** 2 / (4 * 0.77), rel=1e-12)
    grid = np.linspace(TAU_SPLIT, TAU_MAX_CALIBRATED, 301)
    w = np.array([omega_cl_second_order(x) for x in grid])
    assert w.min() >= w_min - 1e-12 and w.min() > 0
    assert omega_cl_second_order(tau_min - 0.1) > w_min < omega_cl_second_order(tau_min + 0.1)


def test_table_rows_partition_tau():
    assert len(TABLE_3_2) == 2
    for tau in np.linspace(1e-3, TAU_MAX_CALIBRATED, 200):
        assert sum(row.applies(tau) for row in TABLE_3_2) == 1


# Thesis Table 3.3: (K_hat, tau_hat) -> N=1, b0=K, omega_CL=2.000
TABLE_3_3 = [(0.1478, 0.0734), (0.1477, 0.0751), (0.2762, 0.0395), (0.1477, 0.0751),
             (0.1478, 0.0734), (0.1478, 0.0726), (0.1478, 0.0731), (0.2764, 0.0405),
             (0.2765, 0.0362)]


@pytest.mark.parametrize('K, tau', TABLE_3_3)
def test_table_3_3_rows(K, tau):
    t = thesis_rule(K, tau)
    assert t.order == 1
    assert round(t.b0, 4) == K
    assert f'{t.omega_cl:.3f}' == '2.000'
    assert t.k_eso == 5.0


def test_real_vehicle_section_4_3():
    t = thesis_rule(0.145, 0.288)
    assert (t.order, t.b0, t.omega_cl, t.k_eso) == (1, 0.145, 2.0, 5.0)


@pytest.mark.parametrize('K, tau, reason', [
    (0.0, 0.1, 'K'), (-1.0, 0.1, 'K'), (math.nan, 0.1, 'K'), (math.inf, 0.1, 'K'),
    (1.0, 0.0, 'tau'), (1.0, -0.3, 'tau'), (1.0, math.nan, 'tau'), (1.0, math.inf, 'tau'),
    (1.0, 2.0000001, 'calibrated'), (1.0, 5.0, 'calibrated'), ('x', 0.1, 'K'), (None, 0.1, 'K'),
])
def test_invalid_inputs(K, tau, reason):
    with pytest.raises(TuningError, match=reason):
        thesis_rule(K, tau)


def test_to_params():
    t = thesis_rule(1.2, 0.9)
    p = t.to_params(Ts=0.005, u_min=-0.8, u_max=0.9, input_delay=2)
    assert p == AdrcParams(order=2, b0=1.2 / 0.9, omega_cl=t.omega_cl, k_eso=3.0, Ts=0.005,
                           half_gain=True, u_min=-0.8, u_max=0.9, input_delay=2)
    with pytest.raises(AdrcError, match='Ts'):
        t.to_params(Ts=0.0)
    bad = AdrcTuning(order=3, b0=1.0, omega_cl=2.0, k_eso=3.0, half_gain=True, rule='x')
    with pytest.raises(AdrcError, match='order'):
        bad.to_params()


def test_rule_meets_thesis_thresholds_on_v0_like_plant():
    """Closed loop of K/(s(tau s+1)) with sensor noise: NRMSE <= 0.5, HFR <= 0.01 (3.5.2.3)."""
    K, tau, Ts, sigma = 0.1478, 0.0734, 0.01, 0.002
    ctrl = ErrorAdrc(thesis_rule(K, tau).to_params(Ts=Ts))
    t, r = sine_sweep(Ts)
    a = math.exp(-Ts / tau)
    noise = np.random.default_rng(0).normal(scale=sigma, size=t.size)
    y = v = 0.0
    Y, U = np.empty(t.size), np.empty(t.size)
    for k in range(t.size):
        u = ctrl.step(r[k], y + noise[k])
        Y[k], U[k] = y, u
        # exact ZOH of y' = v, tau v' + v = K u
        y, v = y + tau * (1 - a) * v + K * u * (Ts - tau * (1 - a)), a * v + K * (1 - a) * u
    assert nrmse(t, r, Y) <= 0.5
    assert hfr(U, Ts, hfr_cutoff(SineSweep().f_ref_max)) <= 0.01
