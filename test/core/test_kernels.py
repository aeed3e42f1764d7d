"""The compiled loop of batch_closed_loop against the objects that run the same equations."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from steertune_ros.core import kernels, tuning_search
from steertune_ros.core.adrc import AdrcParams, ErrorAdrc
from steertune_ros.core.deadband import Deadband, HysteresisInverse, direction_gain
from steertune_ros.core.plant import PlantConfig, SteeringPlant
from steertune_ros.core.reference import sine_sweep
from steertune_ros.core.simulate import SimulationError, batch_closed_loop, simulate_closed_loop
from steertune_ros.core.tuning_rule import delay_aware_rule

pytestmark = pytest.mark.skipif(not kernels.COMPILED, reason="numba is not installed")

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


@pytest.mark.parametrize("order, K_neg, delay", [(1, None, 0.176), (2, 0.12, 0.176),
                                                  (1, 0.2, 0.0), (2, None, 0.013)])
def test_compiled_column_equals_the_scalar_loop(sweep, order, K_neg, delay):
    """Against the objects themselves: ErrorAdrc, direction gain, HysteresisInverse, plant."""
    cfg = plant(K_neg=K_neg, delay=delay)
    p = AdrcParams(order=order, b0=0.29, omega_cl=5.0 if order == 1 else 3.0, k_eso=2.5,
                   input_delay=17)
    inverse = HysteresisInverse(Deadband(0.55, 0.5, 1.0), Deadband(0.5, 0.45, 1.0), 0.1)
    res = simulate_closed_loop(SteeringPlant(cfg), ErrorAdrc(p), sweep,
                               compensator=lambda u: inverse(direction_gain(u, 1.1, 0.9)))
    out = batch_closed_loop(cfg, dict(order=order, b0=0.29, omega_cl=p.omega_cl, k_eso=2.5,
                                      input_delay=17, d_hat=0.55, d_hat_neg=0.5, d_stop=0.5,
                                      d_stop_neg=0.45, scale_pos=1.1, scale_neg=0.9),
                            sweep, return_signals=True)
    for name in SIGNALS:
        np.testing.assert_array_equal(out[name][:, 0], getattr(res, name), err_msg=name)
    met = res.metrics()
    np.testing.assert_allclose(out["nrmse"][0], met["nrmse"], rtol=1e-12)
    np.testing.assert_allclose(out["hfr"][0], met["hfr"], rtol=1e-9, atol=1e-15)
    assert out["saturation"][0] == met["saturation_fraction"]
    assert np.ptp(res.u_comp) > 0.5 and np.ptp(res.angle) > 0.1     # the loop did move


def test_columns_are_independent_of_their_batch(sweep):
    """Many tunings and per-column plants in one call equal each run alone (the loop's rings,
    coefficient rows and noise rows are per column)."""
    tun = rich_tunings(2, M=6)
    both = batch_closed_loop(plant(), tun, sweep, return_signals=True)
    for m in (0, 3, 5):
        alone = batch_closed_loop(plant(), {k: (v[m] if np.ndim(v) else v)
                                            for k, v in tun.items()}, sweep,
                                  return_signals=True)
        for key in both:
            column = both[key][m] if both[key].ndim == 1 else both[key][:, m]
            if key == "hfr":            # an FFT of several rows rounds apart from one of one
                np.testing.assert_allclose(column, alone[key][0], rtol=1e-12)
            else:
                np.testing.assert_array_equal(column, np.squeeze(alone[key]), err_msg=key)
    plants = [plant(delay=d, seed=s, gamma_max=0.05 if s == 2 else 0.7, K_neg=None)
              for d, s in ((0.0, 1), (0.01, 2), (0.176, 3), (0.3, 1))]
    tun = dict(order=1, b0=0.3, omega_cl=3.0, k_eso=3.0, input_delay=17, d_hat=0.55)
    per_plant = batch_closed_loop(plants, tun, sweep, return_signals=True)
    for m, cfg in enumerate(plants):
        alone = batch_closed_loop(cfg, tun, sweep, return_signals=True)
        np.testing.assert_array_equal(per_plant["angle"][:, m], alone["angle"][:, 0])
    assert np.max(per_plant["angle"][:, 1]) == pytest.approx(0.05)      # the stop was reached


def test_the_plain_python_loop_equals_the_compiled_one(sweep):
    """Without numba the same function runs uncompiled (`kernels.COMPILED` False)."""
    short = sweep[:1500]
    tun = rich_tunings(1, M=3, seed=2)
    compiled = batch_closed_loop(plant(), tun, short, return_signals=True)
    calls = []

    def run_plain(**arrays):
        calls.append(1)
        kernels._columns(**arrays)          # the function itself, uncompiled

    compiled_run = kernels.run_columns
    try:
        kernels.run_columns = run_plain     # what the module does without numba
        uncompiled = batch_closed_loop(plant(), tun, short, return_signals=True)
    finally:
        kernels.run_columns = compiled_run
    assert calls
    for key in compiled:
        np.testing.assert_array_equal(compiled[key], uncompiled[key], err_msg=key)


def test_without_hfr_the_other_metrics_are_unchanged(sweep):
    tun = rich_tunings(1, seed=3)
    full = batch_closed_loop(plant(), tun, sweep)
    lean = batch_closed_loop(plant(), tun, sweep, hfr=False)
    assert set(lean) == {"nrmse", "saturation"}
    for key in lean:
        np.testing.assert_array_equal(lean[key], full[key])


SMALL = tuning_search.SearchConfig(b0_factors=(1.0, 2.0), omega_factors=(0.8, 1.4, 2.2, 3.5),
                                   k_eso=(2.5, 5.0), deadband_scales=(1.0, 1.1), n_robust=4,
                                   sweep_duration=40.0)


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
    out = batch_closed_loop(plant(), tun, sweep, hfr=False, stop_saturated=limit)
    stopped = full["saturation"] >= limit
    assert 0 < stopped.sum() < stopped.size
    assert np.all(np.isinf(out["nrmse"][stopped])) and np.all(out["saturation"][stopped] >= limit)
    assert np.all(out["saturation"][stopped] < limit + 2.0 / sweep.size)
    for key in ("nrmse", "saturation"):          # the others ran to the end, unchanged
        np.testing.assert_array_equal(out[key][~stopped], full[key][~stopped], err_msg=key)
    with pytest.raises(SimulationError, match="stop_saturated"):
        batch_closed_loop(plant(), tun, sweep, stop_saturated=limit)     # with the HFR


def test_stepping_the_equations_does_not_load_numba():
    """The controller node and the simulated vehicle step the equations in plain Python; only
    the batch loop compiles them (numba's import costs seconds and memory)."""
    code = ("import sys; from steertune_ros.nodes import controller, sim_vehicle; "
            "print('numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=Path(__file__).resolve().parents[2])
    assert out.stdout.strip() == "False"
