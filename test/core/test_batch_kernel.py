"""The compiled engine of batch_closed_loop against the vectorised one and the scalar loop."""

import dataclasses

import numpy as np
import pytest

from steertune_ros.core import batch_kernel, simulate, tuning_search
from steertune_ros.core.adrc import AdrcParams, ErrorAdrc
from steertune_ros.core.deadband import Deadband, HysteresisInverse, direction_gain
from steertune_ros.core.plant import PlantConfig, SteeringPlant
from steertune_ros.core.reference import sine_sweep
from steertune_ros.core.simulate import SimulationError, batch_closed_loop, simulate_closed_loop
from steertune_ros.core.tuning_rule import delay_aware_rule

pytestmark = pytest.mark.skipif(not batch_kernel.AVAILABLE, reason="numba is not installed")

TS = 0.01
SIGNALS = ("y", "angle", "u_comp", "u_valve")


@pytest.fixture(scope="module")
def sweep():
    return sine_sweep(TS, duration=40.0, f0=0.05, f1=0.3)[1]


def plant(**kw):
    cfg = dict(K=0.145, K_neg=0.12, tau=0.11, delay=0.176, d_pos=0.54, d_neg=0.5,
               d_stop_pos=0.5, d_stop_neg=0.45, noise_sigma=0.002, seed=5)
    cfg.update(kw)
    return PlantConfig(**cfg)


def rich_tunings(order, M=12, seed=0):
    """Random tunings that reach every branch: delays 0..18, stop bands, direction scaling."""
    rng = np.random.default_rng(seed)
    d_hat = rng.uniform(0.45, 0.6, M)
    return dict(order=order, b0=rng.uniform(0.1, 2.0, M), omega_cl=rng.uniform(0.5, 8.0, M),
                k_eso=rng.uniform(2.0, 6.0, M), input_delay=rng.integers(0, 19, M),
                half_gain=rng.random(M) < 0.7, d_hat=d_hat, d_hat_neg=0.5,
                d_stop=d_hat - 0.05, d_stop_neg=0.45, g=rng.uniform(0.05, 0.2, M),
                scale_pos=1.1, scale_neg=0.9)


@pytest.mark.parametrize("order", [1, 2])
def test_engines_agree_bit_for_bit(sweep, order):
    tun = rich_tunings(order)
    a = batch_closed_loop(plant(), tun, sweep, return_signals=True, engine="numba")
    b = batch_closed_loop(plant(), tun, sweep, return_signals=True, engine="numpy")
    assert set(a) == set(b)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert np.ptp(a["saturation"]) > 0 and np.all(np.isfinite(a["nrmse"]))


def test_engines_agree_on_one_plant_per_column(sweep):
    """Per-column plants: other delays (other ring lengths), gains, noise draws and stops."""
    plants = [plant(delay=d, seed=s, gamma_max=0.05 if s == 2 else 0.7, K_neg=None)
              for d, s in ((0.0, 1), (0.01, 2), (0.176, 3), (0.3, 1))]
    tun = dict(order=1, b0=0.3, omega_cl=3.0, k_eso=3.0, input_delay=17, d_hat=0.55)
    a = batch_closed_loop(plants, tun, sweep, return_signals=True, engine="numba")
    b = batch_closed_loop(plants, tun, sweep, return_signals=True, engine="numpy")
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert np.max(a["angle"][:, 1]) == pytest.approx(0.05)      # the stop was reached


def test_compiled_column_equals_the_scalar_loop(sweep):
    """Against the objects themselves: ErrorAdrc, direction gain, HysteresisInverse, plant."""
    cfg = plant(K_neg=None)
    p = AdrcParams(order=1, b0=0.29, omega_cl=5.0, k_eso=2.5, input_delay=17)
    inverse = HysteresisInverse(Deadband(0.55, 0.5, 1.0), Deadband(0.5, 0.45, 1.0), 0.1)
    res = simulate_closed_loop(SteeringPlant(cfg), ErrorAdrc(p), sweep,
                               compensator=lambda u: inverse(direction_gain(u, 1.1, 0.9)))
    out = batch_closed_loop(cfg, dict(order=1, b0=0.29, omega_cl=5.0, k_eso=2.5,
                                      input_delay=17, d_hat=0.55, d_hat_neg=0.5, d_stop=0.5,
                                      d_stop_neg=0.45, scale_pos=1.1, scale_neg=0.9),
                            sweep, return_signals=True, engine="numba")
    for name in SIGNALS:
        np.testing.assert_array_equal(out[name][:, 0], getattr(res, name), err_msg=name)
    met = res.metrics()
    np.testing.assert_allclose(out["nrmse"][0], met["nrmse"], rtol=1e-12)
    np.testing.assert_allclose(out["hfr"][0], met["hfr"], rtol=1e-9, atol=1e-15)
    assert out["saturation"][0] == met["saturation_fraction"]


def test_without_hfr_the_other_metrics_are_unchanged(sweep):
    tun = rich_tunings(1, seed=3)
    full = batch_closed_loop(plant(), tun, sweep, engine="numba")
    lean = batch_closed_loop(plant(), tun, sweep, engine="numba", hfr=False)
    assert set(lean) == {"nrmse", "saturation"}
    for key in lean:
        np.testing.assert_array_equal(lean[key], full[key])


def test_engine_is_validated(sweep):
    with pytest.raises(SimulationError, match="engine"):
        batch_closed_loop(plant(), dict(order=1, b0=1.0, omega_cl=2.0, k_eso=3.0), sweep,
                          engine="fortran")
    assert simulate.default_engine() == "numba"


SMALL = tuning_search.SearchConfig(b0_factors=(1.0, 2.0), omega_factors=(0.8, 1.4, 2.2, 3.5),
                                   k_eso=(2.5, 5.0), deadband_scales=(1.0, 1.1), n_robust=4,
                                   sweep_duration=40.0)


def test_search_selects_the_same_with_either_engine(monkeypatch):
    """The search asks for the HFR of the best candidates only, in NRMSE order; with the
    vectorised engine it selects the same tuning, to the bit."""
    model = plant(K_neg=None)
    rule = delay_aware_rule(model.K, model.tau, model.delay)
    results = {}
    for engine in simulate.ENGINES:
        monkeypatch.setattr(tuning_search, "batch_closed_loop",
                            lambda *a, engine=engine, **k: batch_closed_loop(*a, engine=engine,
                                                                              **k))
        results[engine] = tuning_search.search_tuning(model, rule, delay_samples=18,
                                                      config=SMALL)
    a, b = (dataclasses.asdict(results[e]) for e in ("numba", "numpy"))
    rule_a, rule_b = a.pop("rule_nrmse"), b.pop("rule_nrmse")    # NaN: the rule failed
    assert rule_a == rule_b or (np.isnan(rule_a) and np.isnan(rule_b))
    assert a == b
    assert not results["numba"].from_rule


def test_search_reports_progress_up_to_done():
    model = plant(K_neg=None)
    rule = delay_aware_rule(model.K, model.tau, model.delay)
    calls = []
    res = tuning_search.search_tuning(model, rule, delay_samples=18, config=SMALL,
                                      progress=lambda done, total: calls.append((done, total)))
    done = [d for d, _ in calls]
    assert done == sorted(done) and len(calls) >= 4
    assert all(0 < d <= t for d, t in calls)
    assert calls[-1][0] == calls[-1][1]
    assert calls[-1][0] >= res.n_candidates


def test_a_column_stops_where_its_saturation_disqualifies_it(sweep):
    tun = rich_tunings(1, M=16, seed=4)
    full = batch_closed_loop(plant(), tun, sweep, hfr=False)
    limit = float(np.median(full["saturation"][full["saturation"] > 0]))
    runs = {engine: batch_closed_loop(plant(), tun, sweep, hfr=False, stop_saturated=limit,
                                      engine=engine) for engine in simulate.ENGINES}
    for key in ("nrmse", "saturation"):
        np.testing.assert_array_equal(runs["numba"][key], runs["numpy"][key], err_msg=key)
    out = runs["numba"]
    stopped = full["saturation"] >= limit
    assert 0 < stopped.sum() < stopped.size
    assert np.all(np.isinf(out["nrmse"][stopped])) and np.all(out["saturation"][stopped] >= limit)
    assert np.all(out["saturation"][stopped] < limit + 2.0 / sweep.size)
    for key in ("nrmse", "saturation"):          # the others ran to the end, unchanged
        np.testing.assert_array_equal(out[key][~stopped], full[key][~stopped], err_msg=key)
    with pytest.raises(SimulationError, match="stop_saturated"):
        batch_closed_loop(plant(), tun, sweep, stop_saturated=limit)     # with the HFR
