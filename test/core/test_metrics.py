"""Tests for steertune_ros.core.metrics against closed forms."""

import math

import numpy as np
import pytest

from steertune_ros.core.metrics import (
    NRMSE_MAX, SATURATED, MetricsError, half_period_windows, hfr, hfr_cutoff, nrmse,
    nrmse_per_half_period, validation_metrics)

TS = 0.01


def _sine(n_half, samples_per_half, amp=1.0, phase_samples=0):
    """Sine with crossings exactly on samples; returns t, r."""
    k = np.arange(n_half * samples_per_half + 1 + phase_samples)
    t = k * TS
    r = amp * np.sin(math.pi * (k - phase_samples) / samples_per_half)
    return t, r


def _half_sines(amps, lengths):
    """Concatenated half-sines of given amplitudes and sample lengths (even)."""
    pieces = [np.zeros(1)]
    sign = 1.0
    for a, n in zip(amps, lengths):
        j = np.arange(1, n + 1)
        pieces.append(sign * a * np.sin(math.pi * j / n))
        sign = -sign
    r = np.concatenate(pieces)
    return np.arange(r.size) * TS, r


def test_windows_on_sampled_sine():
    t, r = _sine(6, 50)
    w = half_period_windows(t, r)
    assert w == [(50 * i, 50 * (i + 1)) for i in range(6)]


def test_windows_drop_partial_segments():
    t, r = _sine(4, 40, phase_samples=13)     # starts and ends mid half-period
    r = r[:-7]
    t = t[:-7]
    w = half_period_windows(t, r)
    assert w == [(13 + 40 * i, 13 + 40 * (i + 1)) for i in range(3)]


def test_windows_snap_to_nearest_sample():
    t = np.arange(6) * TS
    r = np.array([1.0, 0.5, 0.1, -0.7, -1.0, 0.2])   # crossings between 2|3 and 4|5
    assert half_period_windows(t, r) == [(2, 5)]


def test_windows_with_zero_runs():
    t = np.arange(12) * TS
    r = np.array([0, 0, 1, 2, 1, 0, 0, 0, -1, -2, 0, 0], dtype=float)
    assert half_period_windows(t, r) == [(1, 5), (7, 10)]


@pytest.mark.parametrize('a', [0.0, 0.1, 0.5, 1.3])
@pytest.mark.parametrize('samples_per_half', [10, 50, 400])
def test_scaled_output_gives_a_over_sqrt2(a, samples_per_half):
    t, r = _sine(5, samples_per_half, amp=0.3)
    y = r * (1.0 - a)
    np.testing.assert_allclose(nrmse_per_half_period(t, r, y), a / math.sqrt(2.0),
                               rtol=1e-12, atol=1e-15)
    assert nrmse(t, r, y) == pytest.approx(a / math.sqrt(2.0), rel=1e-12, abs=1e-15)


def test_constant_offset_normalised_by_local_peak():
    amps = [0.45, 0.2, 0.05, 0.01]
    t, r = _half_sines(amps, [120, 60, 30, 16])
    c = 0.004
    per = nrmse_per_half_period(t, r, r - c)
    np.testing.assert_allclose(per, c / np.array(amps), rtol=1e-12)
    assert nrmse(t, r, r - c) == pytest.approx(np.mean(c / np.array(amps)), rel=1e-12)


def test_nrmse_errors():
    t, r = _sine(2, 20)
    with pytest.raises(MetricsError, match='half-period'):
        nrmse(t[:15], r[:15], r[:15])
    with pytest.raises(MetricsError, match='half-period'):
        nrmse(t, np.ones_like(r), r)
    y = r.copy()
    y[7] = np.nan
    with pytest.raises(MetricsError, match='NaN'):
        nrmse(t, r, y)
    with pytest.raises(MetricsError, match='same length'):
        nrmse(t, r, r[:-1])
    with pytest.raises(MetricsError, match='increasing'):
        nrmse(t[::-1], r, r)
    with pytest.raises(MetricsError, match='1-D'):
        nrmse(t, r, np.vstack([r, r]))


N = 1000   # 10 s at 10 ms: bin spacing 0.1 Hz, so these frequencies are bin-centred
T = np.arange(N) * TS


@pytest.mark.parametrize('f, expected',
                         [(0.3, 0.0), (0.5, 0.0), (0.7, 1.0), (2.0, 1.0), (31.4, 1.0)])
def test_hfr_pure_sine(f, expected):
    u = 0.8 * np.sin(2 * math.pi * f * T + 0.3)
    assert hfr(u, TS, 0.6) == pytest.approx(expected, abs=1e-12)


def test_hfr_bin_at_cutoff_is_not_high_frequency():
    u = np.sin(2 * math.pi * 0.6 * T)
    assert hfr(u, TS, 0.6) == pytest.approx(0.0, abs=1e-12)
    assert hfr(u, TS, 0.59) == pytest.approx(1.0, abs=1e-12)


def test_hfr_mix_with_known_energies():
    c, a1, a2 = 0.5, 1.0, 0.2
    u = c + a1 * np.sin(2 * math.pi * 0.3 * T) + a2 * np.cos(2 * math.pi * 2.0 * T)
    expected = (a2 ** 2 / 2) / (c ** 2 + a1 ** 2 / 2 + a2 ** 2 / 2)
    assert hfr(u, TS, hfr_cutoff(0.3)) == pytest.approx(expected, rel=1e-12)


def test_hfr_nyquist_bin_weight():
    c, b = 0.3, 0.1
    u = c + b * (-1.0) ** np.arange(N)
    assert hfr(u, TS, 0.6) == pytest.approx(b ** 2 / (c ** 2 + b ** 2), rel=1e-12)


@pytest.mark.parametrize('n', [999, 1000])
def test_hfr_parseval_weighting(n):
    u = np.random.default_rng(3).normal(loc=0.2, size=n)
    # every bin but 0 Hz lies above a tiny cutoff; 0 Hz holds (sum u)^2 / n of sum u^2
    expected = 1.0 - u.sum() ** 2 / (n * np.sum(u ** 2))
    assert hfr(u, TS, 1e-6) == pytest.approx(expected, rel=1e-12)


def test_hfr_zero_signal_and_errors():
    assert hfr(np.zeros(100), TS, 0.6) == 0.0
    assert hfr_cutoff(0.3) == pytest.approx(0.6)
    with pytest.raises(MetricsError, match='f_c'):
        hfr(np.ones(100), TS, 50.0)
    with pytest.raises(MetricsError, match='f_c'):
        hfr(np.ones(100), TS, 0.0)
    with pytest.raises(MetricsError, match='Ts'):
        hfr(np.ones(100), math.nan, 0.6)
    with pytest.raises(MetricsError, match='NaN'):
        hfr(np.array([1.0, math.nan, 0.0]), TS, 0.6)
    with pytest.raises(MetricsError, match='at least'):
        hfr(np.array([1.0]), TS, 0.6)
    for bad in (0.0, -0.3, math.inf, 'x'):
        with pytest.raises(MetricsError, match='f_ref_max'):
            hfr_cutoff(bad)


def test_validation_metrics_of_a_sweep():
    t = np.arange(0.0, 20.0, 0.01)
    r = 0.3 * np.sin(2 * np.pi * 0.2 * t)
    y = np.roll(r, 10)  # 0.1 s late
    u = np.sin(2 * np.pi * 0.2 * t)  # no content above the cut
    u_valve = np.clip(1.2 * u, -1.0, 1.0)
    out = validation_metrics(np.column_stack([t, r, y, u, u_valve]), f_ref_max=0.3)
    assert out['nrmse'] == pytest.approx(nrmse(t, r, y))
    assert out['hfr'] == pytest.approx(hfr(u, 0.01, hfr_cutoff(0.3)))
    assert out['saturation'] == pytest.approx(np.mean(np.abs(u_valve) >= SATURATED))
    assert 0.1 < out['saturation'] < 0.5
    assert out['nrmse_ok'] == (out['nrmse'] <= NRMSE_MAX) and out['hfr_ok']
    assert out['samples'] == t.size


def test_validation_metrics_needs_a_sweep():
    with pytest.raises(MetricsError, match='too few'):
        validation_metrics(np.zeros((5, 5)), f_ref_max=0.3)
