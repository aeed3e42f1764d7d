"""Tests for steertune_ros.core.plant (synthetic steering plants)."""

import math

import numpy as np
import pytest

from steertune_ros.core.plant import PlantConfig, PlantError, SteeringPlant, zoh_delay_matrices


def closed_form_phi_gamma(K, tau, h):
    """Exact transition and input vectors of K/(s(tau s+1)) over a hold of length h."""
    e = math.exp(-h / tau)
    Phi = np.array([[1.0, tau * (1.0 - e)], [0.0, e]])
    Gamma = K * np.array([h - tau * (1.0 - e), 1.0 - e])
    return Phi, Gamma


def fine_reference(K, tau, Ts, delay, u_lti, n_sub=1000):
    """Propagate the continuous plant on a grid of Ts/n_sub with the delayed input held exactly.

    `delay` must be a multiple of Ts/n_sub so every fine interval sees one input value.
    """
    h = Ts / n_sub
    d_sub = int(round(delay / h))
    assert abs(d_sub * h - delay) < 1e-12
    Phi, Gamma = closed_form_phi_gamma(K, tau, h)
    x = np.zeros(2)
    out = np.empty(len(u_lti))
    for k in range(len(u_lti)):
        for j in range(n_sub):
            i = k * n_sub + j - d_sub  # fine index of the delayed input
            src = i // n_sub
            uj = u_lti[src] if i >= 0 else 0.0
            x = Phi @ x + Gamma * uj
        out[k] = x[0]
    return out


@pytest.mark.parametrize("tau", [1e-4, 1e-3, 0.05, 0.3, 2.0])
@pytest.mark.parametrize("K", [0.145, 1.0])
def test_zoh_matrices_match_closed_form(K, tau):
    Ts = 0.01
    Phi, G0, G1, m, f = zoh_delay_matrices(K, tau, Ts, 0.0)
    Phi_ref, G_ref = closed_form_phi_gamma(K, tau, Ts)
    np.testing.assert_allclose(Phi, Phi_ref, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(G0, G_ref, rtol=1e-9, atol=1e-14)
    np.testing.assert_array_equal(G1, 0.0)
    assert (m, f) == (0, 0.0)


@pytest.mark.parametrize("delay, m, f", [(0.0, 0, 0.0), (0.17, 17, 0.0), (0.013, 1, 0.3),
                                         (0.0075, 0, 0.75)])
def test_delay_split_matrices(delay, m, f):
    K, tau, Ts = 0.8, 0.12, 0.01
    Phi, G0, G1, m_, f_ = zoh_delay_matrices(K, tau, Ts, delay)
    assert m_ == m
    assert f_ == pytest.approx(f, abs=1e-9)
    Phi_late, G_late = closed_form_phi_gamma(K, tau, (1 - f) * Ts)
    if f > 0:
        _, G_early = closed_form_phi_gamma(K, tau, f * Ts)
        np.testing.assert_allclose(G1, Phi_late @ G_early, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(G0, G_late, rtol=1e-10, atol=1e-15)
    # The two parts together hold one input over the whole sample.
    _, G_full = closed_form_phi_gamma(K, tau, Ts)
    np.testing.assert_allclose(G0 + G1, G_full, rtol=1e-10)


@pytest.mark.parametrize("delay", [0.0, 0.03, 0.017, 0.0042, 0.17])
def test_simulate_matches_fine_step_reference(delay):
    K, tau, Ts = 0.7, 0.06, 0.01
    rng = np.random.default_rng(1)
    u = np.r_[np.zeros(3), rng.uniform(-1, 1, 37)]
    plant = SteeringPlant(PlantConfig(K=K, tau=tau, delay=delay, Ts=Ts, gamma_min=-5,
                                      gamma_max=5))
    y = plant.simulate(u)
    np.testing.assert_allclose(y, fine_reference(K, tau, Ts, delay, u), rtol=1e-9, atol=1e-12)


def test_zoh_matrices_reject_bad_arguments():
    with pytest.raises(PlantError, match="tau"):
        zoh_delay_matrices(1.0, 0.0, 0.01)
    with pytest.raises(PlantError, match="delay"):
        zoh_delay_matrices(1.0, 0.1, 0.01, -0.01)


def deadband_33(u, d_pos, d_neg, v_max):
    """Thesis (3.3) generalised to asymmetric half-widths, written out independently."""
    u = np.clip(u, -v_max, v_max)
    return np.where(u > d_pos, (u - d_pos) / (v_max - d_pos),
                    np.where(u < -d_neg, (u + d_neg) / (v_max - d_neg), 0.0))


@pytest.mark.parametrize("d_pos, d_neg, v_max", [(0.0, 0.0, 1.0), (0.5, 0.5, 1.0),
                                                 (298.5, 250.0, 550.0), (0.2, 0.6, 1.0)])
def test_deadband_without_hysteresis_is_eq_3_3(d_pos, d_neg, v_max):
    plant = SteeringPlant(PlantConfig(v_max=v_max, d_pos=d_pos, d_neg=d_neg, gamma_min=-1e3,
                                      gamma_max=1e3))
    u = np.linspace(-1.3 * v_max, 1.3 * v_max, 301)
    u = np.r_[u, u[::-1], [d_pos, -d_neg, v_max, -v_max]]
    got = []
    for uk in u:
        plant.step(uk)
        got.append(plant.u_lti)
    np.testing.assert_allclose(got, deadband_33(u, d_pos, d_neg, v_max), rtol=1e-12, atol=1e-15)


def test_hysteresis_start_and_stop_thresholds():
    v_max, d_pos, s_pos, d_neg, s_neg = 550.0, 320.0, 200.0, 300.0, 260.0
    plant = SteeringPlant(PlantConfig(v_max=v_max, d_pos=d_pos, d_stop_pos=s_pos, d_neg=d_neg,
                                      d_stop_neg=s_neg, gamma_min=-1e3, gamma_max=1e3))

    def apply(u):
        plant.step(u)
        return plant.u_lti

    # Rising: closed up to and including the start current.
    for u in (0.0, 150.0, 250.0, 319.0, 320.0):
        assert apply(u) == 0.0
        assert plant.valve_open == (False, False)
    # Just above start: jumps to (d_start - d_stop)/(v_max - d_stop) (the start bump).
    np.testing.assert_allclose(apply(321.0), (321.0 - s_pos) / (v_max - s_pos))
    assert apply(321.0) > (d_pos - s_pos) / (v_max - s_pos)
    # Falling: stays open below the start current, down to the stop current.
    for u in (300.0, 250.0, 201.0):
        np.testing.assert_allclose(apply(u), (u - s_pos) / (v_max - s_pos))
        assert plant.valve_open == (True, False)
    assert apply(200.0) == 0.0
    assert plant.valve_open == (False, False)
    # Reopening needs the start current again.
    assert apply(300.0) == 0.0
    # Negative side has its own thresholds.
    assert apply(-300.0) == 0.0
    np.testing.assert_allclose(apply(-301.0), (-301.0 + s_neg) / (v_max - s_neg))
    np.testing.assert_allclose(apply(-261.0), (-261.0 + s_neg) / (v_max - s_neg))
    assert apply(-260.0) == 0.0
    # A jump from open-positive straight to the negative side closes the positive side.
    apply(400.0)
    np.testing.assert_allclose(apply(-500.0), (-500.0 + s_neg) / (v_max - s_neg))
    assert plant.valve_open == (False, True)


def test_hysteresis_is_continuous_at_the_stop_threshold():
    plant = SteeringPlant(PlantConfig(d_pos=0.5, d_stop_pos=0.3, gamma_max=100.0))
    plant.step(0.9)
    plant.step(0.3 + 1e-9)
    assert 0.0 < plant.u_lti < 1e-8


def test_deadband_blocks_motion_and_hysteresis_keeps_it_moving():
    cfg = PlantConfig(K=1.0, tau=0.05, d_pos=0.5, d_stop_pos=0.2, d_neg=0.5, gamma_max=100.0)
    plant = SteeringPlant(cfg)
    plant.simulate(np.full(50, 0.45))
    assert plant.angle == 0.0
    plant.simulate(np.full(10, 0.6))
    a = plant.angle
    assert a > 0
    plant.simulate(np.full(50, 0.3))  # below start, above stop: still moving
    assert plant.angle - a > 0.02
    rate = plant.rate
    plant.simulate(np.full(1, 0.19))  # below stop: no more input, the rate decays as e^{-t/tau}
    np.testing.assert_allclose(plant.rate, rate * math.exp(-cfg.Ts / cfg.tau), rtol=1e-12)
    plant.simulate(np.full(200, 0.19))
    b = plant.angle
    plant.simulate(np.full(10, 0.19))
    assert plant.angle == pytest.approx(b, abs=1e-12)


def test_valve_command_is_clipped():
    cfg = PlantConfig(K=1.0, tau=0.1, v_max=550.0, d_pos=300.0, d_neg=300.0, gamma_max=100.0)
    a, b = SteeringPlant(cfg), SteeringPlant(cfg)
    np.testing.assert_array_equal(a.simulate(np.full(20, 900.0)), b.simulate(np.full(20, 550.0)))
    assert a.u_lti == 1.0


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_mechanical_stop_clamps_and_releases(sign):
    cfg = PlantConfig(K=1.0, tau=0.1, gamma_min=-0.3, gamma_max=0.2)
    stop = cfg.gamma_max if sign > 0 else cfg.gamma_min
    plant = SteeringPlant(cfg)
    y = plant.simulate(np.full(200, sign))
    assert plant.angle == stop
    assert plant.rate == 0.0
    k_hit = int(np.flatnonzero(y == stop)[0])
    np.testing.assert_array_equal(y[k_hit:], stop)
    assert np.all(np.abs(y) <= abs(stop))
    y_back = plant.simulate(np.full(5, -sign))
    assert np.all(np.diff(np.r_[stop, y_back]) * sign < 0)  # driven away: leaves immediately
    assert abs(plant.rate) > 0


def test_noise_is_reproducible_per_seed():
    cfg = PlantConfig(K=0.5, tau=0.1, noise_sigma=0.01, seed=7)
    u = np.full(300, 0.4)
    a, b = SteeringPlant(cfg), SteeringPlant(cfg)
    ya, yb = a.simulate(u), b.simulate(u)
    np.testing.assert_array_equal(ya, yb)
    a.reset()
    np.testing.assert_array_equal(a.simulate(u), ya)
    a.reset(seed=8)
    assert not np.array_equal(a.simulate(u), ya)
    # Noise is exactly sigma times the PCG64 standard-normal stream, drawn in call order.
    clean = SteeringPlant(PlantConfig(K=0.5, tau=0.1, noise_sigma=0.0, seed=7))
    z = np.random.Generator(np.random.PCG64(7)).standard_normal(301)
    assert SteeringPlant(cfg).measure() == pytest.approx(0.01 * z[0], abs=1e-15)
    c = SteeringPlant(cfg)
    c.measure()
    np.testing.assert_allclose(c.simulate(u) - clean.simulate(u), 0.01 * z[1:], atol=1e-15)
    assert np.std(ya - SteeringPlant(cfg.__class__(**{**cfg.to_dict(), "noise_sigma": 0.0}))
                  .simulate(u)) == pytest.approx(0.01, rel=0.15)


def test_simulate_equals_step_loop():
    cfg = PlantConfig(K=1.3, tau=0.08, delay=0.047, v_max=550.0, d_pos=300.0, d_stop_pos=200.0,
                      d_neg=280.0, d_stop_neg=250.0, gamma_min=-0.3, gamma_max=0.25,
                      noise_sigma=0.003, seed=3)
    rng = np.random.default_rng(5)
    u = 600.0 * np.sin(np.arange(400) * 0.05) + rng.normal(0, 80, 400)
    a, b = SteeringPlant(cfg, angle0=0.1), SteeringPlant(cfg, angle0=0.1)
    y0a, y0b = a.measure(), b.measure()
    ya = a.simulate(u[:150])
    ya = np.r_[ya, a.simulate(u[150:])]
    yb = np.array([b.step(float(uk)) for uk in u])
    assert y0a == y0b
    np.testing.assert_array_equal(ya, yb)
    assert (a.angle, a.rate, a.valve_open) == (b.angle, b.rate, b.valve_open)
    assert np.any(ya != ya[0])


def test_small_tau_is_robust():
    for tau in (1e-3, 1e-5):
        plant = SteeringPlant(PlantConfig(K=2.0, tau=tau, gamma_max=10.0))
        y = plant.simulate(np.ones(100))
        assert np.all(np.isfinite(y))
        np.testing.assert_allclose(y[-1], 2.0 * (1.0 - tau), rtol=1e-9)


def test_config_round_trip_and_validation():
    cfg = PlantConfig(K=0.145, tau=0.118, delay=0.17, v_max=550, d_pos=298.5, d_neg=290,
                      d_stop_pos=200.0, seed=4)
    assert PlantConfig.from_dict(cfg.to_dict()) == cfg
    assert PlantConfig.from_dict({"K": 2, "Ts": 0.02}).K == 2.0
    assert cfg.stop_pos == 200.0 and cfg.stop_neg == 290.0
    with pytest.raises(PlantError, match="unknown plant config keys"):
        PlantConfig.from_dict({"K": 1.0, "tua": 0.1})
    with pytest.raises(PlantError, match="mapping"):
        PlantConfig.from_dict([("K", 1.0)])
    assert issubclass(PlantError, ValueError)


@pytest.mark.parametrize("kwargs, match", [
    ({"K": 0.0}, "K"), ({"tau": -0.1}, "tau"), ({"tau": float("nan")}, "tau"),
    ({"delay": -0.01}, "delay"), ({"v_max": 0.0}, "v_max"), ({"d_pos": 1.0}, "d_pos"),
    ({"d_neg": -0.1}, "d_neg"), ({"d_pos": 0.3, "d_stop_pos": 0.4}, "d_stop_pos"),
    ({"d_stop_neg": -0.1}, "d_stop_neg"), ({"gamma_min": 0.5, "gamma_max": 0.5}, "gamma_min"),
    ({"noise_sigma": -1.0}, "noise_sigma"), ({"Ts": 0.0}, "Ts"), ({"seed": -1}, "seed"),
    ({"seed": 1.5}, "seed"), ({"K": True}, "K"), ({"K": "1"}, "K"),
])
def test_config_rejects_bad_values(kwargs, match):
    with pytest.raises(PlantError, match=match):
        PlantConfig(**kwargs)


def test_plant_rejects_bad_input():
    plant = SteeringPlant(PlantConfig())
    with pytest.raises(PlantError, match="NaN"):
        plant.simulate([0.0, np.nan])
    with pytest.raises(PlantError, match="1-D"):
        plant.simulate(np.zeros((2, 2)))
    with pytest.raises(PlantError, match="u_valve"):
        plant.step(float("inf"))
    with pytest.raises(PlantError, match="angle0"):
        SteeringPlant(PlantConfig(gamma_max=0.5), angle0=0.6)
    with pytest.raises(PlantError, match="PlantConfig"):
        SteeringPlant({"K": 1.0})


def test_gain_by_direction_is_the_steady_rate_of_each_side():
    """A valve open at u_LTI on each side: the steady rates are K u and K_neg u (3.1)."""
    cfg = PlantConfig(K=0.2, K_neg=0.3, tau=0.05, d_pos=0.2, d_neg=0.2, Ts=0.01,
                      gamma_min=-50.0, gamma_max=50.0)
    for v, gain in ((0.6, cfg.K), (-0.6, cfg.K_neg)):
        plant = SteeringPlant(cfg)
        plant.simulate(np.full(300, v))
        u_lti = (abs(v) - 0.2) / 0.8
        assert plant.rate == pytest.approx(math.copysign(gain * u_lti, v), rel=1e-9)
    assert cfg.neg_gain_ratio == pytest.approx(1.5)
    assert PlantConfig(K=0.2).neg_gain_ratio == 1.0
    with pytest.raises(PlantError, match="K_neg"):
        PlantConfig(K=0.2, K_neg=0.0)
    assert PlantConfig.from_dict(cfg.to_dict()) == cfg
