"""Tests for steertune_ros.core.adrc against independent derivations."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.linalg import expm

from steertune_ros.core.adrc import (
    ESO_COEFFICIENTS, AdrcError, AdrcParams, ErrorAdrc, batch_coefficients, continuous_model,
    controller_gains, discrete_model, eso_coefficients, eso_matrices, observer_gains,
    params_from_arrays)

TS = 0.01


def _hand_continuous(order, b0):
    """Augmented error model (2.7) typed out by hand."""
    if order == 2:
        A = np.array([[0., 1., 0.], [0., 0., 1.], [0., 0., 0.]])
        b = np.array([0., b0, 0.])
    else:
        A = np.array([[0., 1.], [0., 0.]])
        b = np.array([b0, 0.])
    return A, b


def _zoh(A, b, Ts):
    """ZOH (Ad, bd) by the block-matrix exponential."""
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A
    M[:n, n] = b
    E = expm(M * Ts)
    return E[:n, :n], E[:n, n]


def _plant_step(order, b0, state, u, d, Ts):
    """Exact ZOH step of y^(N) = b0 u + d; state = [y] or [y, v]."""
    a = b0 * u + d
    if order == 1:
        return [state[0] + Ts * a]
    y, v = state
    return [y + Ts * v + 0.5 * Ts * Ts * a, v + Ts * a]


# ---------------------------------------------------------------- model

@pytest.mark.parametrize('order', [1, 2])
@pytest.mark.parametrize('b0, Ts', [(1.0, 0.01), (0.1478, 0.01), (13.7, 0.002), (2.0, 0.25)])
def test_discrete_model_matches_expm(order, b0, Ts):
    A, b = _hand_continuous(order, b0)
    Ad_ref, bd_ref = _zoh(A, b, Ts)
    Ad, bd, c = discrete_model(order, b0, Ts)
    np.testing.assert_allclose(Ad, Ad_ref, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(bd, bd_ref, rtol=1e-13, atol=1e-15)
    np.testing.assert_array_equal(c, np.eye(order + 1)[0])
    Ac, bc, cc = continuous_model(order, b0)
    np.testing.assert_array_equal(Ac, A)
    np.testing.assert_array_equal(bc, b)
    np.testing.assert_array_equal(cc, c)


@pytest.mark.parametrize('b0, Ts', [(1.0, 0.01), (0.5, 0.02), (7.0, 0.001)])
def test_eso_matrices_equal_explicit_form(b0, Ts):
    l1, l2, l3 = observer_gains(2, 25.0, Ts)
    A_eso, b_eso = eso_matrices(2, b0, [l1, l2, l3], Ts)
    A_ref = np.array([  # (2.34)
        [1 - l1, Ts * (1 - l1), 0.5 * Ts ** 2 * (1 - l1)],
        [-l2, 1 - l2 * Ts, Ts - 0.5 * l2 * Ts ** 2],
        [-l3, -l3 * Ts, 1 - 0.5 * l3 * Ts ** 2]])
    b_ref = np.array([  # (2.35)
        0.5 * b0 * Ts ** 2 * (1 - l1),
        b0 * Ts - 0.5 * l2 * b0 * Ts ** 2,
        -0.5 * l3 * b0 * Ts ** 2])
    np.testing.assert_allclose(A_eso, A_ref, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(b_eso, b_ref, rtol=1e-13, atol=1e-18)


def test_gains_match_thesis_formulas():
    z = math.exp(-3.0 * TS)
    np.testing.assert_allclose(controller_gains(2, 3.0, TS),
                               [(1 - z) ** 2 / TS ** 2, (4 - (1 + z) ** 2) / (2 * TS)], rtol=1e-12)
    np.testing.assert_allclose(controller_gains(1, 3.0, TS), [(1 - z) / TS], rtol=1e-12)
    zo = math.exp(-15.0 * TS)
    np.testing.assert_allclose(
        observer_gains(2, 15.0, TS),
        [1 - zo ** 3, 1.5 / TS * (1 - zo) ** 2 * (1 + zo), (1 - zo) ** 3 / TS ** 2], rtol=1e-12)
    np.testing.assert_allclose(observer_gains(1, 15.0, TS), [1 - zo ** 2, (1 - zo) ** 2 / TS],
                               rtol=1e-12)


@pytest.mark.parametrize('order', [1, 2])
@pytest.mark.parametrize('omega_o', [0.5, 6.0, 30.0, 150.0])
def test_observer_poles_at_z_eso(order, omega_o):
    l_d = observer_gains(order, omega_o, TS)
    A, b = _hand_continuous(order, 1.0)
    Ad, _ = _zoh(A, b, TS)
    c = np.eye(order + 1)[0]
    A_eso = Ad - np.outer(l_d, c @ Ad)     # independent of eso_matrices
    z = math.exp(-omega_o * TS)
    np.testing.assert_allclose(np.poly(A_eso), np.poly([z] * (order + 1)), atol=1e-10)
    np.testing.assert_allclose(np.poly(eso_matrices(order, 3.0, l_d, TS)[0]),
                               np.poly([z] * (order + 1)), atol=1e-10)


@pytest.mark.parametrize('order', [1, 2])
@pytest.mark.parametrize('omega_cl', [0.1, 2.0, 20.0, 150.0])
def test_controller_poles_at_z_cl(order, omega_cl):
    k = controller_gains(order, omega_cl, TS)
    # discretised unit-gain integrator chain e^(N) = -u0 (2.11), by expm
    A = np.eye(order, k=1)
    b = np.zeros(order)
    b[-1] = 1.0
    Ad, bd = _zoh(A, b, TS)
    A_cl = Ad - np.outer(bd, k)
    z = math.exp(-omega_cl * TS)
    np.testing.assert_allclose(np.poly(A_cl), np.poly([z] * order), atol=1e-10)


def _loop_matrix(ctrl, order, b0):
    """Linear map of (plant state, x_hat(k-1), u(k-1)) over one sample, r = 0."""
    n = order + (order + 1) + 1
    cols = []
    for j in range(n):
        s = np.zeros(n)
        s[j] = 1.0
        plant = list(s[:order])
        ctrl.reset(x0=s[order:2 * order + 1], u0=s[-1])
        u = ctrl.step(0.0, plant[0])
        cols.append(np.concatenate([_plant_step(order, b0, plant, u, 0.0, TS),
                                    ctrl.state, [u]]))
    return np.array(cols).T


@pytest.mark.parametrize('order', [1, 2])
@pytest.mark.parametrize('omega_cl, k_eso', [(2.0, 3.0), (5.0, 5.0), (1.0, 10.0)])
def test_closed_loop_poles_separate(order, omega_cl, k_eso):
    """On a b0-matched plant the loop poles are z_CL^N, z_ESO^(N+1) and one at 0."""
    b0 = 0.7
    p = AdrcParams(order=order, b0=b0, omega_cl=omega_cl, k_eso=k_eso, Ts=TS,
                   half_gain=False, u_min=-math.inf, u_max=math.inf)
    M = _loop_matrix(ErrorAdrc(p), order, b0)
    zc, zo = math.exp(-omega_cl * TS), math.exp(-k_eso * omega_cl * TS)
    expected = np.poly([zc] * order + [zo] * (order + 1) + [0.0])
    np.testing.assert_allclose(np.poly(M), expected, atol=1e-9)


# ---------------------------------------------------------------- behaviour

@pytest.mark.parametrize('order', [1, 2])
@pytest.mark.parametrize('half_gain', [True, False])
def test_step_tracking_and_constant_disturbance_rejection(order, half_gain):
    b0, d, r = 0.8, -0.3, 0.25
    p = AdrcParams(order=order, b0=b0, omega_cl=4.0, k_eso=5.0, Ts=TS,
                   half_gain=half_gain, u_min=-10.0, u_max=10.0)
    ctrl = ErrorAdrc(p)
    plant = [0.0] * order
    for k in range(3000):
        u = ctrl.step(r, plant[0])
        plant = _plant_step(order, b0, plant, u, d if k >= 1000 else 0.0, TS)
    assert abs(r - plant[0]) < 1e-9
    np.testing.assert_allclose(u, -d / b0, rtol=1e-8)
    # f* = r^(N) - y^(N) + b0 u = -d for the b0-matched plant
    np.testing.assert_allclose(ctrl.state[-1], -d, rtol=1e-7)
    np.testing.assert_allclose(ctrl.state[0], r - plant[0], atol=1e-9)


def _windup_reference(ctrl, r, order, b0, steps):
    """Same controller but observer fed the unsaturated u (what 2.36 avoids)."""
    A, b, l, k = ctrl.A_eso, ctrl.b_eso, ctrl.l_d, ctrl.k_d
    x = np.zeros(order + 1)
    u_raw = 0.0
    plant = [0.0] * order
    Y, X = [], []
    for _ in range(steps):
        x = A @ x - b * u_raw + l * (r - plant[0])
        u_raw = (k @ x[:order] + x[order]) / b0
        Y.append(plant[0])
        X.append(np.abs(x).max())
        plant = _plant_step(order, b0, plant, min(1.0, max(-1.0, u_raw)), 0.0, TS)
    return np.array(Y), max(X)


def test_anti_windup_on_saturated_step():
    order, b0, r = 2, 1.0, 2.0
    p = AdrcParams(order=order, b0=b0, omega_cl=2.0, k_eso=5.0, Ts=TS)
    ctrl = ErrorAdrc(p)
    plant = [0.0] * order
    Y, U, X = [], [], []
    for _ in range(3000):
        u = ctrl.step(r, plant[0])
        Y.append(plant[0])
        U.append(u)
        X.append(np.abs(ctrl.state).max())
        plant = _plant_step(order, b0, plant, u, 0.0, TS)
    Y, U = np.array(Y), np.array(U)
    assert np.all(np.abs(U) <= 1.0)
    assert np.count_nonzero(U == 1.0) > 100, 'test must drive the command into saturation'
    first_cross = np.flatnonzero(Y >= r)[0]
    last_sat = np.flatnonzero(U == 1.0)[-1]
    assert last_sat < first_cross, 'command must leave the limit before the output reaches r'
    assert Y.max() - r < 0.05 * r
    assert abs(r - Y[-1]) < 1e-9
    Yw, Xw = _windup_reference(ctrl, r, order, b0, 3000)
    assert Yw.max() - r > 10 * (Y.max() - r), 'windup reference should overshoot far more'
    assert max(X) < 0.1 * Xw


@pytest.mark.parametrize('order', [1, 2])
@pytest.mark.parametrize('delay', [0, 3])
def test_step_implements_eq_2_30_with_delayed_input(order, delay):
    p = AdrcParams(order=order, b0=1.3, omega_cl=3.0, k_eso=4.0, Ts=TS,
                   u_min=-0.5, u_max=0.7, input_delay=delay)
    ctrl = ErrorAdrc(p)
    rng = np.random.default_rng(1)
    r = rng.normal(size=200)
    y = rng.normal(size=200)
    A, b, l, k = ctrl.A_eso, ctrl.b_eso, ctrl.l_d, ctrl.k_d
    x = np.zeros(order + 1)
    u_hist = []
    for i in range(200):
        uf = u_hist[i - 1 - delay] if i - 1 - delay >= 0 else 0.0
        x = A @ x - b * uf + l * (r[i] - y[i])
        u_ref = float(np.clip((k @ x[:order] + x[order]) / p.b0, p.u_min, p.u_max))
        u_hist.append(u_ref)
        assert ctrl.step(r[i], y[i]) == pytest.approx(u_ref, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(ctrl.state, x, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize('order', [1, 2])
def test_input_delay_makes_observer_error_autonomous_on_delayed_plant(order):
    """With the plant delay matched, eps = x - x_hat obeys eps(k+1) = A_ESO eps(k)."""
    delay, b0 = 4, 1.0
    residual = {}
    for n in (0, delay):
        p = AdrcParams(order=order, b0=b0, omega_cl=2.0, k_eso=5.0, Ts=TS,
                       half_gain=False, u_min=-5.0, u_max=5.0, input_delay=n)
        ctrl = ErrorAdrc(p)
        A_eso = ctrl.A_eso
        plant = [0.5, 0.2][:order]
        u_buf = [0.0] * delay
        eps, us = [], []
        for _ in range(400):
            u = ctrl.step(0.0, plant[0])
            # r = 0 and matched b0: true augmented error state is (-y, -v, 0)
            eps.append(np.concatenate([-np.array(plant), [0.0]]) - ctrl.state)
            us.append(u)
            u_buf.append(u)
            plant = _plant_step(order, b0, plant, u_buf.pop(0), 0.0, TS)
        assert np.ptp(us) > 0.1, 'loop must be excited'
        eps = np.array(eps)
        residual[n] = np.abs(eps[1:] - eps[:-1] @ A_eso.T).max()
    assert residual[delay] < 1e-12
    assert residual[0] > 1e-4


def test_half_gain_halves_gains_exactly():
    for order in (1, 2):
        full = ErrorAdrc(AdrcParams(order=order, b0=2.0, omega_cl=3.0, k_eso=4.0, half_gain=False))
        half = ErrorAdrc(AdrcParams(order=order, b0=2.0, omega_cl=3.0, k_eso=4.0, half_gain=True))
        np.testing.assert_array_equal(half.k_d, 0.5 * full.k_d)
        np.testing.assert_array_equal(half.l_d, 0.5 * full.l_d)
        np.testing.assert_array_equal(full.k_d, controller_gains(order, 3.0, TS))
        np.testing.assert_array_equal(full.l_d, observer_gains(order, 12.0, TS))


# ---------------------------------------------------------------- retune

def _fixed_point(order, b0, u):
    return [0.0] * order + [b0 * u]


BASE = dict(b0=1.2, omega_cl=2.0, k_eso=5.0, Ts=TS)


@pytest.mark.parametrize('order', [1, 2])
@pytest.mark.parametrize('change', [dict(omega_cl=3.5), dict(k_eso=3.0), dict(b0=0.4),
                                    dict(b0=2.5, omega_cl=1.1, k_eso=8.0)])
def test_retune_bumpless_at_steady_state(order, change):
    u_ss, r = 0.37, 0.1
    p = AdrcParams(order=order, **BASE)
    ctrl = ErrorAdrc(p)
    ctrl.reset(x0=_fixed_point(order, p.b0, u_ss), u0=u_ss)
    before = [ctrl.step(r, r) for _ in range(3)]
    np.testing.assert_allclose(before, u_ss, rtol=1e-12)
    ctrl.retune(dataclasses.replace(p, **change))
    after = [ctrl.step(r, r) for _ in range(3)]
    np.testing.assert_allclose(after, before[-1], rtol=1e-12)


@pytest.mark.parametrize('old_order, new_order', [(1, 1), (2, 2), (1, 2), (2, 1)])
def test_retune_law_reproduces_last_output_mid_transient(old_order, new_order):
    p = AdrcParams(order=old_order, **BASE)
    ctrl = ErrorAdrc(p)
    plant = [0.0] * 2
    for k in range(150):
        u = ctrl.step(0.3, plant[0])
        plant = _plant_step(2, 1.0, plant, u, 0.05, TS)
    new = AdrcParams(order=new_order, b0=0.6, omega_cl=3.0, k_eso=4.0, Ts=TS)
    old_x = ctrl.state
    ctrl.retune(new)
    x = ctrl.state
    assert x.shape == (new_order + 1,)
    assert x[0] == old_x[0]
    if old_order == new_order == 2:
        assert x[1] == old_x[1]
    elif (old_order, new_order) == (1, 2):
        # e-dot from the first-order model e' = f* - b0 u
        assert x[1] == pytest.approx(old_x[1] - p.b0 * u, rel=1e-15)
    law = (ctrl.k_d @ x[:new_order] + x[new_order]) / new.b0
    assert law == pytest.approx(u, rel=1e-12)
    assert ctrl.params == new
    # from here on it is a fresh controller with the new settings and this state
    fresh = ErrorAdrc(new)
    fresh.reset(x0=x, u0=u)
    for _ in range(20):
        u = ctrl.step(0.3, plant[0])
        assert fresh.step(0.3, plant[0]) == pytest.approx(u, rel=1e-12, abs=1e-15)
        plant = _plant_step(2, 1.0, plant, u, 0.05, TS)


@pytest.mark.parametrize('order', [1, 2])
def test_retune_order_change_bumpless_at_steady_state(order):
    u_ss, r = -0.2, 0.0
    p = AdrcParams(order=order, **BASE)
    ctrl = ErrorAdrc(p)
    ctrl.reset(x0=_fixed_point(order, p.b0, u_ss), u0=u_ss)
    ctrl.step(r, r)
    ctrl.retune(dataclasses.replace(p, order=3 - order, b0=0.9))
    np.testing.assert_allclose([ctrl.step(r, r) for _ in range(3)], u_ss, rtol=1e-12)


def test_retune_input_delay_keeps_recent_history():
    p = AdrcParams(order=1, input_delay=2, **BASE)
    ctrl = ErrorAdrc(p)
    us = [ctrl.step(0.5, 0.1 * i) for i in range(6)]
    ctrl.retune(dataclasses.replace(p, input_delay=0))
    ref = ErrorAdrc(dataclasses.replace(p, input_delay=0))
    ref.reset(x0=ctrl.state, u0=us[-1])
    assert ctrl.step(0.5, 0.7) == pytest.approx(ref.step(0.5, 0.7), rel=1e-14)
    # growing the delay pads the history with the oldest known command
    ctrl.retune(dataclasses.replace(p, input_delay=3))
    ref = ErrorAdrc(dataclasses.replace(p, input_delay=3))
    ref.reset(x0=ctrl.state, u0=ctrl.last_output)
    for i in range(6):
        assert ctrl.step(0.5, 0.1 * i) == pytest.approx(ref.step(0.5, 0.1 * i), rel=1e-14)


# ---------------------------------------------------------------- batch

def _param_sets(order):
    return [
        AdrcParams(order=order, b0=1.0, omega_cl=2.0, k_eso=5.0),
        AdrcParams(order=order, b0=0.15, omega_cl=0.7, k_eso=3.0, half_gain=False),
        AdrcParams(order=order, b0=4.0, omega_cl=6.0, k_eso=10.0, u_min=-0.3, u_max=0.5),
        AdrcParams(order=order, b0=2.0, omega_cl=1.5, k_eso=4.0, Ts=0.005, input_delay=3),
        AdrcParams(order=order, b0=0.5, omega_cl=3.0, k_eso=3.0, input_delay=1,
                   u_min=-math.inf, u_max=math.inf),
    ]


@pytest.mark.parametrize('order', [1, 2])
def test_batch_coefficients_are_each_controllers_own(order):
    """The rows of the compiled loop are the coefficients each ErrorAdrc steps with, in the
    layout the step equations unpack: A_ESO, b_ESO, l_d, k_d, b0 and the limits."""
    sets = _param_sets(order)
    rows = batch_coefficients(sets + sets[:2])
    assert rows.shape == (len(sets) + 2, ESO_COEFFICIENTS)
    for p, row in zip(sets + sets[:2], rows):
        c = ErrorAdrc(p)
        n = order + 1
        expected = np.concatenate([c.A_eso.ravel(), c.b_eso, c.l_d, c.k_d,
                                   [p.b0, p.u_min, p.u_max]])
        assert eso_coefficients(p) == tuple(expected)
        np.testing.assert_array_equal(row[:expected.size], expected)
        assert not row[expected.size:].any() and expected.size == n * n + 3 * n + 2


def test_params_from_arrays_and_errors():
    params = params_from_arrays(2, b0=[1.0, 2.0, 3.0], omega_cl=2.0, k_eso=[3.0, 4.0, 5.0])
    assert len(params) == 3
    assert params[1] == AdrcParams(order=2, b0=2.0, omega_cl=2.0, k_eso=4.0)
    with pytest.raises(AdrcError, match='same order'):
        batch_coefficients([AdrcParams(order=1, **BASE), AdrcParams(order=2, **BASE)])
    with pytest.raises(AdrcError, match='at least one'):
        batch_coefficients([])
    with pytest.raises(AdrcError, match='broadcast'):
        params_from_arrays(1, b0=[1.0, 2.0], omega_cl=[1.0, 2.0, 3.0], k_eso=3.0)
    with pytest.raises(AdrcError, match='b0'):
        params_from_arrays(1, b0=[1.0, -1.0], omega_cl=2.0, k_eso=3.0)


# ---------------------------------------------------------------- validation

@pytest.mark.parametrize('field, value, reason', [
    ('order', 3, 'order'), ('order', 0, 'order'), ('order', 2.0, 'order'), ('order', True, 'order'),
    ('b0', 0.0, 'b0'), ('b0', -1.0, 'b0'), ('b0', math.nan, 'b0'), ('b0', math.inf, 'b0'),
    ('omega_cl', 0.0, 'omega_cl'), ('omega_cl', -2.0, 'omega_cl'),
    ('omega_cl', math.nan, 'omega_cl'),
    ('k_eso', 0.0, 'k_eso'), ('k_eso', math.inf, 'k_eso'),
    ('Ts', 0.0, 'Ts'), ('Ts', -0.01, 'Ts'), ('Ts', math.nan, 'Ts'),
    ('u_min', 1.0, 'u_min'), ('u_max', -1.0, 'u_min'), ('u_min', math.nan, 'u_min'),
    ('half_gain', 1, 'half_gain'),
    ('input_delay', -1, 'input_delay'), ('input_delay', 1.5, 'input_delay'),
    ('omega_cl', 1e-16, 'z_CL'), ('k_eso', 1e5, 'z_ESO'),
])
def test_invalid_params_raise_with_reason(field, value, reason):
    kw = dict(order=2, b0=1.0, omega_cl=2.0, k_eso=5.0)
    kw[field] = value
    with pytest.raises(AdrcError, match=reason):
        AdrcParams(**kw)


def test_step_rejects_non_finite_input_without_touching_state():
    ctrl = ErrorAdrc(AdrcParams(order=2, **BASE))
    ctrl.step(0.1, 0.0)
    x, u = ctrl.state, ctrl.last_output
    for bad in [(math.nan, 0.0), (0.0, math.inf), (None, 0.0), ('a', 0.0)]:
        with pytest.raises(AdrcError):
            ctrl.step(*bad)
    np.testing.assert_array_equal(ctrl.state, x)
    assert ctrl.last_output == u


def test_reset_and_function_argument_checks():
    ctrl = ErrorAdrc(AdrcParams(order=1, **BASE))
    with pytest.raises(AdrcError, match='shape'):
        ctrl.reset(x0=[0.0, 0.0, 0.0])
    with pytest.raises(AdrcError, match='outside'):
        ctrl.reset(u0=2.0)
    with pytest.raises(AdrcError, match='params'):
        ErrorAdrc(dict(order=1))
    with pytest.raises(AdrcError, match='l_d'):
        eso_matrices(2, 1.0, [1.0, 2.0], TS)
    with pytest.raises(AdrcError, match='omega_cl'):
        controller_gains(2, math.nan, TS)
