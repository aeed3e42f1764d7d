"""Tests for steertune_ros.core.reference."""

import math

import numpy as np
import pytest

from steertune_ros.core.metrics import half_period_windows, nrmse
from steertune_ros.core.reference import (
    ReferenceSignalError, SineSweep, ramp, sine_sweep, step_and_return)


def test_frequency_law_and_instantaneous_frequency():
    s = SineSweep()
    t = np.linspace(0.0, s.duration, 200_001)
    f = s.frequency(t)
    assert f[0] == pytest.approx(s.f0, rel=1e-15)
    assert f[-1] == pytest.approx(s.f1, rel=1e-12)
    np.testing.assert_allclose(np.diff(np.log(f)), math.log(s.f1 / s.f0) / (t.size - 1), rtol=1e-6)
    f_num = np.gradient(s.phase(t), t, edge_order=2) / (2 * math.pi)
    np.testing.assert_allclose(f_num, f, rtol=1e-7)


def test_sweep_starts_at_zero_and_respects_cap():
    t, r = sine_sweep(0.01)
    assert r[0] == 0.0
    assert np.max(np.abs(r)) <= SineSweep().amp_max
    assert np.max(np.abs(r)) > 0.99 * SineSweep().amp_max


def test_peak_rate_end_points():
    s = SineSweep()
    rad = math.radians
    # at f0 the 0.45 rad cap binds: 0.45 * 2 pi * 0.02 rad/s (3.24 deg/s) < 10 deg/s
    assert s.amplitude(0.0) == s.amp_max
    assert s.peak_rate(0.0) == pytest.approx(s.amp_max * 2 * math.pi * s.f0, rel=1e-14)
    assert s.peak_rate(s.duration) == pytest.approx(rad(s.rate1_deg), rel=1e-12)
    assert s.amplitude(s.duration) == pytest.approx(rad(1.5) / (2 * math.pi * 0.3), rel=1e-12)
    assert np.max(s.peak_rate(np.linspace(0, s.duration, 2001))) <= rad(s.rate0_deg)
    uncapped = SineSweep(amp_max=10.0)
    assert uncapped.peak_rate(0.0) == pytest.approx(rad(10.0), rel=1e-14)


def test_peak_rate_log_linear_in_frequency():
    s = SineSweep(amp_max=10.0)
    t = np.linspace(0.0, s.duration, 101)
    slope = np.diff(np.log(s.peak_rate(t))) / np.diff(np.log(s.frequency(t)))
    np.testing.assert_allclose(slope, math.log(1.5 / 10.0) / math.log(0.3 / 0.02), rtol=1e-9)


def test_measured_rate_at_the_end_of_the_sweep():
    s = SineSweep()
    t, r = sine_sweep(0.001)
    last = t > s.duration - 1.0 / s.f1
    rate = np.abs(np.gradient(r, t))[last]
    assert np.max(rate) == pytest.approx(math.radians(1.5), rel=0.03)


def test_sweep_has_half_periods_for_nrmse():
    s = SineSweep()
    t, r = sine_sweep(0.01)
    w = half_period_windows(t, r)
    assert len(w) == math.floor(s.phase(s.duration) / math.pi)
    assert w[0][0] == 0
    # amplitude changes slowly within a half-period, so NRMSE of (1-a) r is ~ a / sqrt 2
    assert nrmse(t, r, 0.9 * r) == pytest.approx(0.1 / math.sqrt(2), rel=0.02)


def test_sine_sweep_grid():
    t, r = sine_sweep(0.01, duration=20.0, f0=0.1, f1=0.5)
    assert t.size == 2001 and t[-1] == 20.0 and r.shape == t.shape
    np.testing.assert_allclose(np.diff(t), 0.01, rtol=1e-9)


@pytest.mark.parametrize('kw', [dict(f0=0.0), dict(f1=0.01), dict(f1=0.02), dict(duration=-1.0),
                                dict(rate0_deg=math.nan), dict(amp_max=0.0), dict(f0='a')])
def test_invalid_sweep(kw):
    with pytest.raises(ReferenceSignalError):
        SineSweep(**kw)


def test_sweep_rejects_times_outside_run():
    s = SineSweep()
    for bad in (-0.01, s.duration + 0.01, math.nan):
        with pytest.raises(ReferenceSignalError, match='t '):
            s(bad)
    with pytest.raises(ReferenceSignalError, match='Ts'):
        sine_sweep(0.0)


def test_ramp_and_step():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    np.testing.assert_allclose(ramp(t, 1.0, 0.5, 3.0), [0.0, 0.0, 0.5, 1.0, 1.0, 1.0])
    np.testing.assert_allclose(step_and_return(t, 0.7, 1.0, 3.0), [0, 0.7, 0.7, 0, 0, 0])
    with pytest.raises(ReferenceSignalError, match='stop'):
        ramp(t, 2.0, 1.0, 1.0)
    with pytest.raises(ReferenceSignalError, match='t_off'):
        step_and_return(t, 1.0, 2.0, 2.0)
    with pytest.raises(ReferenceSignalError, match='slope'):
        ramp(t, 0.0, math.inf, 1.0)
    with pytest.raises(ReferenceSignalError, match='NaN'):
        step_and_return([0.0, math.nan], 1.0, 0.0, 1.0)
