"""Tests for the delay-aware tuning rule and the loop analysis in steertune_ros.core.tuning_rule."""

import math

import numpy as np
import pytest

from steertune_ros.core.adrc import AdrcParams, ErrorAdrc
from steertune_ros.core.plant import PlantConfig
from steertune_ros.core.reference import sine_sweep
from steertune_ros.core.simulate import batch_closed_loop
from steertune_ros.core.tuning_rule import (
    PM_DESIGN_COMPENSATED, PM_DESIGN_UNCOMPENSATED, AdrcTuning, TuningError, closed_loop_matrix,
    delay_aware_rule, frequency_grid, loop_frequency_response, loop_margins, phase_margin,
    thesis_rule)

TS = 0.01
INF = math.inf


# ----------------------------------------------------------------- independent loop response
def controller_response(params: AdrcParams, omega, n_samples=2000):
    """C(e^{jwTs}) from the ErrorAdrc itself: response to the error e = delta(k) - delta(k-1).

    That input turns the integrating controller into one with a decaying response h, so
    C = H / (1 - e^{-jwTs}) with H the DTFT of h.
    """
    p = AdrcParams(order=params.order, b0=params.b0, omega_cl=params.omega_cl,
                   k_eso=params.k_eso, Ts=params.Ts, half_gain=params.half_gain, u_min=-INF,
                   u_max=INF, input_delay=params.input_delay)
    ctrl = ErrorAdrc(p)
    e = np.zeros(n_samples)
    e[0], e[1] = 1.0, -1.0
    h = np.array([ctrl.step(ek, 0.0) for ek in e])
    assert abs(h[-1]) < 1e-9 * np.max(np.abs(h))          # the response has died out
    k = np.arange(n_samples)
    zinv = np.exp(-1j * np.outer(omega, k) * p.Ts)
    return (zinv @ h) / (1.0 - np.exp(-1j * omega * p.Ts))


def plant_response(K, tau, theta, omega, Ts=TS, n_samples=2000):
    """P(e^{jwTs}) of the ZOH-sampled K e^{-theta s}/(s(tau s+1)) from its step response.

    P(z) = (1 - z^-1) Y_step(z); the second difference q of the sampled step response decays,
    so P = Q / (1 - e^{-jwTs}).
    """
    t = np.arange(n_samples) * Ts
    ts = np.maximum(t - theta, 0.0)
    y = K * (ts - tau * (1.0 - np.exp(-ts / tau)))
    q = y - 2 * np.concatenate(([0.0], y[:-1])) + np.concatenate(([0.0, 0.0], y[:-2]))
    assert abs(q[-1]) < 1e-7 * np.max(np.abs(q))     # (rounding floor of the difference)
    k = np.arange(n_samples)
    zinv = np.exp(-1j * np.outer(omega, k) * Ts)
    return (zinv @ q) / (1.0 - np.exp(-1j * omega * Ts))


def margin_of(L, omega):
    """Smallest 180 + phase at the gain crossovers, phase unwrapped from near -180 deg."""
    ph = np.degrees(np.unwrap(np.angle(L)))
    ph -= 360.0 * np.floor((ph[0] + 270.0) / 360.0)
    mag = np.abs(L)
    out = []
    for i in np.flatnonzero((mag[:-1] - 1.0) * (mag[1:] - 1.0) < 0.0):
        a = math.log(mag[i]) / (math.log(mag[i]) - math.log(mag[i + 1]))
        out.append(180.0 + ph[i] + a * (ph[i + 1] - ph[i]))
    return min(out)


def simulate_linear_loop(K, tau, theta, params: AdrcParams, seconds=60.0, angle0=0.05):
    """Closed loop r = 0 with an initial angle; delay a whole number of samples."""
    m = int(round(theta / TS))
    assert abs(m * TS - theta) < 1e-12
    p = AdrcParams(order=params.order, b0=params.b0, omega_cl=params.omega_cl,
                   k_eso=params.k_eso, Ts=TS, half_gain=params.half_gain, u_min=-INF, u_max=INF,
                   input_delay=params.input_delay)
    ctrl = ErrorAdrc(p)
    a = math.exp(-TS / tau)
    x, v = angle0, 0.0
    buf = [0.0] * m
    out = []
    for _ in range(int(seconds / TS)):
        u = ctrl.step(0.0, x)
        buf.append(u)
        ud = buf.pop(0)
        x, v = x + tau * (1 - a) * v + K * ud * (TS - tau * (1 - a)), a * v + K * (1 - a) * ud
        out.append(x)
    return np.array(out)


# ----------------------------------------------------------------------------------- tests
@pytest.mark.parametrize('compensate', [True, False])
@pytest.mark.parametrize('K, tau', [(0.145, 0.05), (0.145, 0.118), (1.0, 0.5), (1.0, 0.8),
                                    (0.3, 2.0)])
def test_theta_zero_is_thesis_rule(K, tau, compensate):
    assert delay_aware_rule(K, tau, 0.0, compensate_delay=compensate) == thesis_rule(K, tau)
    assert delay_aware_rule(K, tau, 0, compensate_delay=compensate).input_delay == 0


@pytest.mark.parametrize('tau, compensate, ks', [
    (0.118, True, range(0, 31, 5)), (0.118, False, range(0, 31, 3)), (0.3, True, range(0, 26, 5)),
    (0.8, False, range(0, 26, 8))])
def test_bandwidth_non_increasing_in_theta(tau, compensate, ks):
    w = [delay_aware_rule(0.145, tau, k * TS, compensate_delay=compensate).omega_cl for k in ks]
    assert w[0] == thesis_rule(0.145, tau).omega_cl
    assert np.all(np.diff(w) <= 0.0), w
    assert all(x > 0 for x in w)


def test_small_delay_is_continuous():
    w_t = thesis_rule(0.145, 0.118).omega_cl
    for compensate in (True, False):
        t = delay_aware_rule(0.145, 0.118, 0.001, compensate_delay=compensate)
        assert t.omega_cl == pytest.approx(w_t, rel=0.03)


def test_phase_margin_of_integrator_with_delay():
    """L = k e^{-s theta}/s has |L| = 1 at w = k and PM = 90 deg - k theta (rad -> deg)."""
    k, theta = 2.0, 0.3
    w = np.geomspace(1e-2, 1e2, 20001)
    L = k * np.exp(-1j * w * theta) / (1j * w)
    assert phase_margin(L, w) == pytest.approx(90.0 - math.degrees(k * theta), abs=1e-3)
    # type-2: L = w0^2 (1 + s/a) / s^2, PM = atan(w_c / a)
    a, w0 = 1.0, 2.0
    s = 1j * w
    L2 = w0 ** 2 * (1 + s / a) / s ** 2
    mag = np.abs(L2)
    wc = w[np.argmin(np.abs(mag - 1.0))]
    assert phase_margin(L2, w) == pytest.approx(math.degrees(math.atan(wc / a)), abs=0.05)
    assert phase_margin(0.5 / (1 + s), w) == math.inf
    with pytest.raises(TuningError):
        phase_margin(L, w[:-1])


CASES = [(0.145, 0.118, 0.17, True), (0.145, 0.118, 0.17, False), (1.0, 0.3, 0.1, True),
         (1.0, 1.0, 0.2, False)]


@pytest.mark.parametrize('K, tau, theta, compensate', CASES)
def test_delay_aware_loop_keeps_design_margin(K, tau, theta, compensate):
    """Independent loop response (controller and plant impulse responses): margin met, stable."""
    t = delay_aware_rule(K, tau, theta, compensate_delay=compensate)
    assert t.input_delay == (round(theta / TS) if compensate and t.input_delay else 0)
    base = thesis_rule(K, tau)
    w = np.geomspace(0.05, math.pi / TS * 0.99, 1200)
    p = t.to_params()
    L = controller_response(p, w) * plant_response(K, tau, theta, w)
    C, P = loop_frequency_response(K, tau, theta, p, w)
    np.testing.assert_allclose(C * P, L, rtol=1e-6)
    pm0 = margin_of(controller_response(base.to_params(), w) * plant_response(K, tau, 0.0, w), w)
    design = PM_DESIGN_COMPENSATED if t.input_delay else PM_DESIGN_UNCOMPENSATED
    assert margin_of(L, w) >= min(design, pm0) - 0.1
    y = simulate_linear_loop(K, tau, theta, p)
    assert np.max(np.abs(y[-1000:])) < 1e-3 * 0.05                # decays: the loop is stable
    assert loop_margins(K, tau, theta, t)[1] < 1.0


def test_thesis_tuning_on_delayed_plant_is_unstable():
    """Table 3.2 on the folded fit, on the 4.5.2 plant: negative margin, growing oscillation."""
    folded = thesis_rule(0.145, 0.288)
    pm, rho, _ = loop_margins(0.145, 0.118, 0.17, folded)
    assert pm < 0.0 and rho > 1.0
    eig = np.max(np.abs(np.linalg.eigvals(closed_loop_matrix(0.145, 0.118, 0.17, folded))))
    assert eig == rho
    y = simulate_linear_loop(0.145, 0.118, 0.17, folded.to_params(), seconds=30.0)
    assert np.max(np.abs(y[-500:])) > 10 * 0.05


def test_frequency_grid_resolves_the_delay():
    w = frequency_grid(1.0, TS, 100)
    assert w[0] == pytest.approx(1e-3) and w[-1] < math.pi / TS
    assert np.max(np.diff(w) * (1.0 + 102 * TS)) <= math.pi / 4 + 1e-9


def test_input_delay_rounding_and_passthrough():
    for theta, n in ((0.17, 17), (0.174, 17), (0.176, 18), (0.2049, 20)):
        t = delay_aware_rule(0.145, 0.118, theta)
        assert t.input_delay == n
        assert t.to_params().input_delay == n
        assert t.to_params(input_delay=3).input_delay == 3
        assert delay_aware_rule(0.145, 0.118, theta, compensate_delay=False).input_delay == 0
    t2 = delay_aware_rule(0.145, 0.118, 0.134, Ts=0.02)
    assert t2.input_delay == 7 and t2.to_params(Ts=0.02).input_delay == 7
    plain = AdrcTuning(order=1, b0=1.0, omega_cl=2.0, k_eso=5.0, half_gain=True, rule='x')
    assert plain.input_delay == 0 and plain.to_params().input_delay == 0


@pytest.mark.parametrize('kw, match', [
    (dict(theta=math.nan), 'theta'), (dict(theta=-0.01), 'theta'), (dict(theta=math.inf), 'theta'),
    (dict(theta='x'), 'theta'), (dict(theta=True), 'theta'), (dict(K=0.0), 'K'),
    (dict(tau=math.nan), 'tau'), (dict(tau=3.0), 'calibrated'),
    (dict(phase_margin_deg=-1.0), 'phase_margin'), (dict(phase_margin_deg=90.0), 'phase_margin'),
    (dict(phase_margin_deg=math.nan), 'phase_margin'), (dict(Ts=0.0), 'Ts'),
    (dict(Ts=math.nan), 'Ts'), (dict(compensate_delay='yes'), 'compensate_delay'),
    (dict(theta=200.0), 'samples'),
])
def test_invalid_inputs(kw, match):
    args = dict(K=0.145, tau=0.118, theta=0.17)
    args.update(kw)
    K, tau, theta = args.pop('K'), args.pop('tau'), args.pop('theta')
    with pytest.raises(TuningError, match=match):
        delay_aware_rule(K, tau, theta, **args)


def test_closed_loop_on_452_plant_short_sweep():
    """60 s sweep: the delay-aware tunings stay smooth and unsaturated, the thesis one does not."""
    _, r = sine_sweep(TS, duration=60.0)
    cfg = PlantConfig(K=0.145, tau=0.118, delay=0.17, d_pos=0.54, d_neg=0.54, noise_sigma=0.002,
                      seed=1)
    tunings = [thesis_rule(0.145, 0.288), delay_aware_rule(0.145, 0.118, 0.17),
               delay_aware_rule(0.145, 0.118, 0.17, compensate_delay=False)]
    res = batch_closed_loop(cfg, dict(
        order=1, b0=[t.b0 for t in tunings], omega_cl=[t.omega_cl for t in tunings],
        k_eso=[t.k_eso for t in tunings], input_delay=[t.input_delay for t in tunings],
        d_hat=[0.54, 0.5454, 0.5454]), r)
    assert res['hfr'][0] > 0.01 or res['saturation'][0] >= 0.02
    assert res['saturation'][0] > 0.1
    for m in (1, 2):
        assert res['hfr'][m] <= 0.01
        assert res['saturation'][m] < 0.02
        assert res['nrmse'][m] < res['nrmse'][0]
