"""Tests for steertune_ros.core.simulate (closed-loop simulation, scalar and batch)."""

import math

import numpy as np
import pytest

from steertune_ros.core.adrc import AdrcError, AdrcParams, ErrorAdrc
from steertune_ros.core.deadband import Deadband, HysteresisInverse
from steertune_ros.core.metrics import hfr, hfr_cutoff, nrmse
from steertune_ros.core.plant import PlantConfig, SteeringPlant
from steertune_ros.core.reference import sine_sweep
from steertune_ros.core.simulate import (
    ClosedLoopResult, SimulationError, batch_closed_loop, saturation_fraction,
    simulate_closed_loop)
from steertune_ros.core.tuning_rule import thesis_rule

TS = 0.01


@pytest.fixture(scope='module')
def short_sweep():
    return sine_sweep(TS, duration=30.0, f0=0.05, f1=0.3)


def delayed_config(**kw):
    cfg = dict(K=0.145, tau=0.118, delay=0.17, d_pos=0.54, d_neg=0.5, noise_sigma=0.002,
               seed=7, d_stop_pos=0.5)
    cfg.update(kw)
    return PlantConfig(**cfg)


def test_matches_hand_written_loop(short_sweep):
    """The documented per-sample order: measure, control, compensate, step."""
    _, r = short_sweep
    cfg = delayed_config()
    params = AdrcParams(order=1, b0=0.145, omega_cl=1.2, k_eso=5.0, input_delay=17)
    db = Deadband.symmetric(0.545, 1.0)
    res = simulate_closed_loop(SteeringPlant(cfg), ErrorAdrc(params), r,
                               compensator=lambda u: db.practical_inverse(u, 0.1))
    plant, ctrl = SteeringPlant(cfg), ErrorAdrc(params)
    y = plant.measure()
    Y, A, U, V = [], [], [], []
    for rk in r:
        Y.append(y)
        A.append(plant.angle)
        u = ctrl.step(rk, y)
        v = db.practical_inverse(u, 0.1)
        U.append(u)
        V.append(v)
        y = plant.step(v)
    for name, ref in (('y', Y), ('angle', A), ('u_comp', U), ('u_valve', V)):
        np.testing.assert_array_equal(getattr(res, name), np.array(ref), err_msg=name)
    np.testing.assert_allclose(res.t, np.arange(r.size) * TS, rtol=0, atol=1e-12)
    assert res.u_min == -1.0 and res.u_max == 1.0


def test_delay_free_loop_matches_closed_form_plant(short_sweep):
    """No deadband, no delay: the angle follows the exact ZOH of K/(s(tau s+1)) written out."""
    _, r = short_sweep
    K, tau = 0.8, 0.2
    cfg = PlantConfig(K=K, tau=tau, noise_sigma=0.0)
    params = AdrcParams(order=2, b0=K / tau, omega_cl=1.9, k_eso=3.0)
    res = simulate_closed_loop(SteeringPlant(cfg), ErrorAdrc(params), r)
    ctrl = ErrorAdrc(params)
    a = math.exp(-TS / tau)
    y = v = 0.0
    Y = np.empty(r.size)
    for k in range(r.size):
        Y[k] = y
        u = ctrl.step(r[k], y)
        y, v = y + tau * (1 - a) * v + K * u * (TS - tau * (1 - a)), a * v + K * (1 - a) * u
    np.testing.assert_allclose(res.angle, Y, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(res.u_valve, res.u_comp)   # v_max = 1, no compensator


def test_no_compensator_scales_to_valve_units(short_sweep):
    _, r = short_sweep
    cfg = PlantConfig(K=300.0, tau=0.1, v_max=550.0, noise_sigma=0.0)
    res = simulate_closed_loop(SteeringPlant(cfg), ErrorAdrc(AdrcParams(1, 300.0, 2.0, 5.0)),
                               r[:500])
    np.testing.assert_allclose(res.u_valve, 550.0 * res.u_comp, rtol=1e-15)


@pytest.fixture(scope='module')
def batch_case(short_sweep):
    _, r = short_sweep
    tun = dict(order=np.array([1, 1, 2, 1]), b0=np.array([0.145, 0.2, 1.2, 0.145]),
               omega_cl=np.array([2.0, 1.3, 1.8, 0.9]), k_eso=np.array([5.0, 4.0, 3.0, 6.0]),
               half_gain=np.array([True, True, True, False]),
               input_delay=np.array([0, 17, 5, 0]), d_hat=np.array([0.54, 0.55, 0.5, 0.52]),
               g=np.array([0.1, 0.1, 0.15, 0.1]))
    cfg = delayed_config()
    return cfg, tun, r, batch_closed_loop(cfg, tun, r, seed=11, return_signals=True, chunk=2)


def test_batch_equals_scalar_runs_exactly(batch_case):
    cfg, tun, r, out = batch_case
    cfg_seed = PlantConfig(**{**cfg.to_dict(), 'seed': 11})
    for m in range(4):
        p = AdrcParams(order=int(tun['order'][m]), b0=tun['b0'][m], omega_cl=tun['omega_cl'][m],
                       k_eso=tun['k_eso'][m], half_gain=bool(tun['half_gain'][m]),
                       input_delay=int(tun['input_delay'][m]))
        db = Deadband.symmetric(tun['d_hat'][m], 1.0)
        g = tun['g'][m]
        res = simulate_closed_loop(SteeringPlant(cfg_seed), ErrorAdrc(p), r,
                                   compensator=lambda u, db=db, g=g: db.practical_inverse(u, g))
        for name in ('y', 'angle', 'u_comp', 'u_valve'):
            np.testing.assert_array_equal(out[name][:, m], getattr(res, name),
                                          err_msg=f'{name}, tuning {m}')
        met = res.metrics()
        np.testing.assert_allclose(out['nrmse'][m], met['nrmse'], rtol=1e-12)
        np.testing.assert_allclose(out['hfr'][m], met['hfr'], rtol=1e-9, atol=1e-15)
        assert out['saturation'][m] == met['saturation_fraction']


def test_batch_without_signals_and_chunking_agree(batch_case):
    cfg, tun, r, out = batch_case
    again = batch_closed_loop(cfg, tun, r, seed=11, chunk=3)
    np.testing.assert_array_equal(again['saturation'], out['saturation'])
    for key in ('nrmse', 'hfr'):      # FFT blocks of another width round differently
        np.testing.assert_allclose(again[key], out[key], rtol=1e-12, atol=1e-16)
    other = batch_closed_loop(cfg, tun, r, seed=12)
    assert not np.array_equal(other['nrmse'], out['nrmse'])     # the seed matters


def test_batch_without_compensator_matches_scalar(short_sweep):
    _, r = short_sweep
    cfg = PlantConfig(K=1.0, tau=0.3, delay=0.05, noise_sigma=0.002, seed=3)
    tun = dict(order=1, b0=1.0, omega_cl=np.array([1.0, 2.0]), k_eso=5.0)
    out = batch_closed_loop(cfg, tun, r, return_signals=True)
    res = simulate_closed_loop(SteeringPlant(cfg), ErrorAdrc(AdrcParams(1, 1.0, 2.0, 5.0)), r)
    np.testing.assert_array_equal(out['angle'][:, 1], res.angle)
    np.testing.assert_array_equal(out['u_valve'][:, 1], res.u_comp)


def test_saturation_fraction():
    u = np.array([1.0, 0.9995, 0.998, -1.0, -0.999, 0.0, 0.5, -0.9])
    assert saturation_fraction(u) == pytest.approx(4 / 8)
    assert saturation_fraction(u, -0.9, 1.0) == pytest.approx(5 / 8)
    assert saturation_fraction(u, -math.inf, math.inf) == 0.0
    U = np.column_stack([u, np.ones(8)])
    np.testing.assert_allclose(saturation_fraction(U), [0.5, 1.0])
    with pytest.raises(SimulationError):
        saturation_fraction(np.zeros((2, 2, 2)))


def test_result_metrics_are_the_thesis_metrics(short_sweep):
    t, r = short_sweep
    rng = np.random.default_rng(0)
    y = r + 0.01 * rng.standard_normal(r.size)
    u = np.clip(3 * rng.standard_normal(r.size), -1, 1)
    res = ClosedLoopResult(t=t, r=r, y=y + 0.002, angle=y, u_comp=u, u_valve=u)
    m = res.metrics()
    assert m['nrmse'] == nrmse(t, r, y)
    assert m['hfr'] == hfr(u, TS, hfr_cutoff(0.3))
    assert m['saturation_fraction'] == np.mean(np.abs(u) >= 0.999)
    assert res.metrics(f_ref_max=0.1)['hfr'] == hfr(u, TS, 0.2)


def test_thesis_rule_on_delay_free_plant_meets_thesis_thresholds():
    """K=1, tau=0.1, sigma=0.002: Table 3.2 reaches NRMSE <= 0.5 and HFR <= 0.01 (3.5.2.3)."""
    _, r = sine_sweep(TS)
    cfg = PlantConfig(K=1.0, tau=0.1, noise_sigma=0.002, seed=5)
    res = simulate_closed_loop(SteeringPlant(cfg), ErrorAdrc(thesis_rule(1.0, 0.1).to_params()),
                               r)
    m = res.metrics()
    assert m['nrmse'] <= 0.5
    assert m['hfr'] <= 0.01
    assert m['saturation_fraction'] == 0.0


@pytest.mark.parametrize('bad, match', [
    (np.array([0.0, np.nan, 1.0]), 'NaN'), (np.zeros((3, 2)), '1-D'), (np.zeros(1), 'at least'),
])
def test_bad_reference(bad, match):
    cfg = PlantConfig()
    with pytest.raises(SimulationError, match=match):
        simulate_closed_loop(SteeringPlant(cfg), ErrorAdrc(AdrcParams(1, 1.0, 2.0, 5.0)), bad)
    with pytest.raises(SimulationError, match=match):
        batch_closed_loop(cfg, dict(order=1, b0=1.0, omega_cl=2.0, k_eso=5.0), bad)


def test_bad_arguments(short_sweep):
    _, r = short_sweep
    cfg = PlantConfig()
    ctrl = ErrorAdrc(AdrcParams(1, 1.0, 2.0, 5.0))
    with pytest.raises(SimulationError, match='Ts'):
        simulate_closed_loop(SteeringPlant(cfg), ctrl, r, Ts=0.02)
    with pytest.raises(SimulationError, match='controller'):
        simulate_closed_loop(SteeringPlant(cfg), ErrorAdrc(AdrcParams(1, 1.0, 2.0, 5.0,
                                                                      Ts=0.02)), r)
    with pytest.raises(SimulationError, match='SteeringPlant'):
        simulate_closed_loop(cfg, ctrl, r)
    with pytest.raises(SimulationError, match='compensator'):
        simulate_closed_loop(SteeringPlant(cfg), ctrl, r, compensator=lambda u: math.nan)
    base = dict(order=1, b0=1.0, omega_cl=2.0, k_eso=5.0)
    for tun, match in (({**base, 'gain': 1.0}, 'unknown'), ({'order': 1, 'b0': 1.0}, 'missing'),
                       ({**base, 'd_hat': 1.0}, 'd_hat'), ({**base, 'g': 0.1}, 'd_hat'),
                       ({**base, 'b0': [1.0, 2.0], 'k_eso': [1.0, 2.0, 3.0]}, 'broadcast'),
                       ({**base, 'input_delay': 1.5}, 'integer'),
                       ({**base, 'omega_cl': math.inf}, 'NaN or inf'),
                       ({**base, 'd_hat': 0.5, 'g': 1.0}, 'g must')):
        with pytest.raises(SimulationError, match=match):
            batch_closed_loop(cfg, tun, r[:1500])
    with pytest.raises(AdrcError):
        batch_closed_loop(cfg, {**base, 'b0': -1.0}, r[:1500])
    with pytest.raises(SimulationError, match='seed'):
        batch_closed_loop(cfg, base, r[:1500], seed=-1)
    with pytest.raises(SimulationError, match='half-period'):
        batch_closed_loop(cfg, base, np.ones(100))


def test_batch_direction_aware_compensator_equals_scalar_runs(short_sweep):
    """Asymmetric and hysteresis compensators agree bit for bit with Deadband/HysteresisInverse."""
    _, r = short_sweep
    cfg = PlantConfig(K=0.145, tau=0.118, delay=0.17, d_pos=0.5, d_neg=0.42, d_stop_pos=0.44,
                      d_stop_neg=0.36, noise_sigma=0.002, seed=5)
    tun = dict(order=1, b0=np.array([0.145, 0.3, 0.2]), omega_cl=np.array([2.0, 2.5, 1.5]),
               k_eso=5.0, input_delay=np.array([0, 17, 17]), d_hat=np.array([0.5, 0.52, 0.48]),
               d_hat_neg=np.array([0.42, 0.45, 0.4]), d_stop=np.array([0.44, 0.5, 0.48]),
               d_stop_neg=np.array([0.36, 0.45, 0.3]), g=0.1)
    out = batch_closed_loop(cfg, tun, r, return_signals=True)
    for m in range(3):
        p = AdrcParams(order=1, b0=tun['b0'][m], omega_cl=tun['omega_cl'][m], k_eso=5.0,
                       input_delay=int(tun['input_delay'][m]))
        comp = HysteresisInverse(Deadband(tun['d_hat'][m], tun['d_hat_neg'][m], 1.0),
                                 Deadband(tun['d_stop'][m], tun['d_stop_neg'][m], 1.0), 0.1)
        res = simulate_closed_loop(SteeringPlant(cfg), ErrorAdrc(p), r, compensator=comp)
        for name in ('angle', 'u_comp', 'u_valve'):
            np.testing.assert_array_equal(out[name][:, m], getattr(res, name),
                                          err_msg=f'{name}, tuning {m}')
    # asymmetric without hysteresis: the plain (3.5) with two half-widths
    asym = {k: v for k, v in tun.items() if k not in ('d_stop', 'd_stop_neg')}
    out = batch_closed_loop(cfg, asym, r, return_signals=True)
    db = Deadband(0.52, 0.45, 1.0)
    res = simulate_closed_loop(SteeringPlant(cfg), ErrorAdrc(AdrcParams(1, 0.3, 2.5, 5.0,
                                                                        input_delay=17)), r,
                               compensator=lambda u: db.practical_inverse(u, 0.1))
    np.testing.assert_array_equal(out['u_valve'][:, 1], res.u_valve)


def test_batch_rejects_stop_above_start(short_sweep):
    _, r = short_sweep
    with pytest.raises(SimulationError, match='must not exceed'):
        batch_closed_loop(PlantConfig(), dict(order=1, b0=1.0, omega_cl=2.0, k_eso=5.0,
                                              d_hat=0.3, d_stop=0.4), r)
    with pytest.raises(SimulationError, match="no 'd_hat'"):
        batch_closed_loop(PlantConfig(), dict(order=1, b0=1.0, omega_cl=2.0, k_eso=5.0,
                                              d_stop=0.2), r)


def test_batch_over_plants_equals_scalar_runs(short_sweep):
    """One tuning per plant (different K, tau, delay, deadband, noise, seed) matches each plant."""
    _, r = short_sweep
    plants = [PlantConfig(K=0.145, tau=0.118, delay=0.17, d_pos=0.54, d_neg=0.54,
                          noise_sigma=0.002, seed=1),
              PlantConfig(K=0.16, tau=0.09, delay=0.152, d_pos=0.5, d_neg=0.55, d_stop_pos=0.45,
                          noise_sigma=0.003, seed=2),
              PlantConfig(K=0.13, tau=0.14, delay=0.0, d_pos=0.52, d_neg=0.52, noise_sigma=0.0,
                          seed=1)]
    tun = dict(order=1, b0=0.2, omega_cl=np.array([2.0, 2.2, 1.8]), k_eso=4.0, input_delay=17,
               d_hat=0.53)
    out = batch_closed_loop(plants, tun, r, return_signals=True)
    db = Deadband.symmetric(0.53, 1.0)
    for m, cfg in enumerate(plants):
        p = AdrcParams(1, 0.2, float(tun['omega_cl'][m]), 4.0, input_delay=17)
        res = simulate_closed_loop(SteeringPlant(cfg), ErrorAdrc(p), r,
                                   compensator=lambda u: db.practical_inverse(u, 0.1))
        np.testing.assert_array_equal(out['angle'][:, m], res.angle, err_msg=f'plant {m}')
        np.testing.assert_array_equal(out['y'][:, m], res.y, err_msg=f'plant {m}')
    one = batch_closed_loop(plants, {**tun, 'omega_cl': 2.0}, r)     # one tuning on each plant
    assert one['nrmse'].shape == (3,)
    assert one['nrmse'][0] == out['nrmse'][0]
    with pytest.raises(SimulationError, match='3 plants for 2 tunings'):
        batch_closed_loop(plants, {**tun, 'omega_cl': np.array([1.0, 2.0])}, r)
    with pytest.raises(SimulationError, match='share Ts'):
        batch_closed_loop([plants[0], PlantConfig(Ts=0.02)], {**tun, 'omega_cl': 2.0}, r)
