"""Tests for steertune_ros.core.tuning_search (robust closed-loop search on the identified plant).

The searches here use a 40 s sweep and small grids so that they take a second or two; the
default 200 s search is exercised by the pipeline tests and the benchmark.
"""

import dataclasses
import math
import time

import numpy as np
import pytest

from steertune_ros.core.controller_config import tunings_of
from steertune_ros.core.deadband import direction_gain_limits
from steertune_ros.core.plant import PlantConfig
from steertune_ros.core.plant_id import THETA_MAX
from steertune_ros.core.reference import sine_sweep
from steertune_ros.core.simulate import batch_closed_loop
from steertune_ros.core.tuning_rule import AdrcTuning, delay_aware_rule, thesis_rule
from steertune_ros.core.tuning_search import (SearchConfig, SearchError, SearchResult,
                                              Uncertainty, candidate_grid, perturbed_plants,
                                              search_tuning, search_tuning_in_subprocess)

MODEL = PlantConfig(K=0.145, tau=0.11, delay=0.17, d_pos=0.54, d_neg=0.52, noise_sigma=0.002)
SMALL = SearchConfig(b0_factors=(1.0, 2.0), omega_factors=(0.8, 1.4, 2.2), k_eso=(3.0, 5.0),
                     deadband_scales=(1.0, 1.1), n_robust=6, sweep_duration=40.0)


@pytest.fixture(scope="module")
def rule():
    return delay_aware_rule(MODEL.K, MODEL.tau, MODEL.delay)


@pytest.fixture(scope="module")
def result(rule):
    return search_tuning(MODEL, rule, delay_samples=17, config=SMALL)


def rows_of(res: SearchResult):
    t = res.tuning
    return dict(order=t.order, b0=t.b0, omega_cl=t.omega_cl, k_eso=t.k_eso,
                input_delay=t.input_delay, half_gain=t.half_gain, g=0.1,
                d_hat=MODEL.d_pos * res.deadband_scale, d_hat_neg=MODEL.d_neg * res.deadband_scale)


def test_selected_tuning_meets_constraints_on_every_perturbed_plant(result):
    """Independent re-run of the winner on the plants the search claims it works on."""
    _, r = sine_sweep(0.01, duration=40.0)
    plants = perturbed_plants(MODEL, result.uncertainty, SMALL.seed + 1)
    out = batch_closed_loop(plants, rows_of(result), r)
    assert np.all(out["hfr"] <= SMALL.robust_margin * SMALL.hfr_max)
    assert np.all(out["saturation"] < SMALL.robust_margin * SMALL.saturation_max)
    assert result.nrmse == pytest.approx(float(np.mean(out["nrmse"])), rel=1e-12)
    assert result.nrmse_worst == pytest.approx(float(np.max(out["nrmse"])), rel=1e-12)
    assert result.hfr == pytest.approx(float(np.max(out["hfr"])), rel=1e-9)


def test_search_result_counts(result):
    assert not result.from_rule and result.reason == ""
    grid = 1 + 2 * 3 * 2 * 2 * 2          # the rule + b0 x omega x k_eso x delays x scales
    refined = result.n_checked - 7          # 6 best + the rule, then the winner's neighbours
    assert 0 < refined <= 26 and result.n_candidates == grid + refined
    assert result.tuning.rule.startswith("search around delay-aware rule")


def test_search_is_no_worse_than_the_rule():
    """On a delay-free plant the rule qualifies; the search's mean NRMSE is at most the rule's."""
    model = dataclasses.replace(MODEL, delay=0.0, tau=0.05)
    rule = thesis_rule(model.K, model.tau)
    res = search_tuning(model, rule, config=dataclasses.replace(SMALL, hfr_max=0.02))
    assert math.isfinite(res.rule_nrmse)
    assert res.nrmse <= res.rule_nrmse
    assert res.tuning.input_delay == 0


def test_search_is_deterministic(rule, result):
    again = search_tuning(MODEL, rule, delay_samples=17, config=SMALL)
    assert again.tuning == result.tuning
    np.testing.assert_equal(again.as_dict(), result.as_dict())     # NaN-aware


def test_rule_is_kept_when_nothing_qualifies(rule):
    strict = dataclasses.replace(SMALL, hfr_max=1e-6)
    res = search_tuning(MODEL, rule, delay_samples=17, config=strict)
    assert res.from_rule and res.tuning == rule and res.deadband_scale == 1.0
    assert "no candidate met HFR" in res.reason and math.isnan(res.rule_nrmse)


def test_where_the_best_nominal_candidates_fail_the_perturbed_plants_the_next_are_checked(rule):
    """With one candidate checked at a time and a tight robust margin, the best nominal
    candidate (and the rule) fail on a perturbed plant: the search goes on down the nominal
    order until a candidate qualifies, instead of keeping the rule that failed too."""
    tight = dataclasses.replace(SMALL, n_robust=1, robust_margin=0.7, refine=False)
    res = search_tuning(MODEL, rule, delay_samples=17, config=tight)
    assert not res.from_rule and res.reason == "", res.reason
    qualified = [c[5] for c in res.checked]
    assert len(qualified) > 2 and qualified == [False] * (len(qualified) - 1) + [True]
    # an independent re-run of the winner on the plants it was checked on
    _, r = sine_sweep(0.01, duration=tight.sweep_duration)
    out = batch_closed_loop(perturbed_plants(MODEL, res.uncertainty, tight.seed + 1),
                            rows_of(res), r)
    assert np.all(out["hfr"] <= tight.robust_margin * tight.hfr_max)
    assert np.all(out["saturation"] < tight.robust_margin * tight.saturation_max)
    assert res.nrmse == pytest.approx(float(np.mean(out["nrmse"])), rel=1e-12)


def test_a_valve_scaled_by_direction_saturates_where_the_controller_does():
    """A valve weaker to the right is scaled up there (`deadband.direction_gain`): the
    controller's output is limited where the scaled command reaches the full valve, so every
    sample at full valve counts as saturated (the observer is fed what the valve applies), and
    the search runs that controller."""
    model = dataclasses.replace(MODEL, K=0.12, K_neg=0.16, delay=0.0, tau=0.05, d_pos=0.2,
                                d_neg=0.2)
    scales = (0.14 / 0.12, 0.14 / 0.16)
    rule = thesis_rule(0.14, model.tau)
    values = dict(order=rule.order, b0=rule.b0, omega_cl=3.0 * rule.omega_cl,
                  k_eso=rule.k_eso, half_gain=rule.half_gain, input_delay=0, g=0.1,
                  deadband_pos=0.2, deadband_neg=0.2, gain_scale_pos=scales[0],
                  gain_scale_neg=scales[1], hysteresis_compensation=False)
    _, u_max = direction_gain_limits(*scales)
    _, r = sine_sweep(0.01, duration=40.0)
    run = batch_closed_loop(model, tunings_of(values), 2.0 * r, return_signals=True)
    full = run["u_valve"][:, 0] >= 1.0 - 1e-12
    counted = run["u_comp"][:, 0] >= u_max * (1.0 - 1e-3)   # `saturation_fraction`
    assert full.mean() > 0.01 and np.all(counted[full])
    assert run["saturation"][0] >= full.mean()
    res = search_tuning(model, rule, config=SMALL, gain_scales=scales, reference=2.0 * r)
    best = dict(values, b0=res.tuning.b0, omega_cl=res.tuning.omega_cl, k_eso=res.tuning.k_eso,
                input_delay=res.tuning.input_delay,
                deadband_pos=0.2 * res.deadband_scale, deadband_neg=0.2 * res.deadband_scale)
    again = batch_closed_loop(model, tunings_of(best), 2.0 * r, seed=SMALL.seed + 1)
    assert again["nrmse"][0] == res.nrmse_nominal     # the search ran the limited controller


def test_result_dict_is_plain(result):
    d = result.as_dict()
    assert set(d) >= {"deadband_scale", "nrmse", "nrmse_worst", "hfr", "saturation",
                      "rule_nrmse", "from_rule", "uncertainty"}
    assert d["uncertainty"] == dataclasses.asdict(result.uncertainty)


def test_candidate_grid_starts_with_the_rule_and_offers_both_delays(rule):
    rows = candidate_grid(rule, MODEL.K, MODEL.tau, 17, SMALL)
    assert rows[0] == (rule.order, rule.b0, rule.omega_cl, rule.k_eso, rule.input_delay, 1.0)
    assert {row[4] for row in rows[1:]} == {0, 17}
    omega_t = thesis_rule(MODEL.K, MODEL.tau).omega_cl
    assert {round(row[2] / omega_t, 12) for row in rows[1:]} == set(SMALL.omega_factors)
    assert {row[1] / rule.b0 for row in rows[1:]} == set(SMALL.b0_factors)
    no_delay = candidate_grid(rule, MODEL.K, MODEL.tau, 0, SMALL)
    assert {row[4] for row in no_delay[1:]} == {0} and len(no_delay) == 1 + len(rows[1:]) // 2


@pytest.mark.parametrize("delay, offered", [(17.0, {0, 17}), (17.5, {0, 17, 18}),
                                            (17.2, {0, 17, 18}), (0.0, {0})])
def test_candidate_grid_offers_both_lattice_neighbours_of_a_fractional_delay(rule, delay,
                                                                            offered):
    rows = candidate_grid(rule, MODEL.K, MODEL.tau, delay, SMALL)
    assert {row[4] for row in rows[1:]} == offered


def test_perturbed_plants_move_split_against_sum():
    unc = Uncertainty(K_rel=0.05, theta=0.02, lag_sum=0.01, deadband_rel=0.01,
                      hysteresis_rel=0.02)
    model = dataclasses.replace(MODEL, d_stop_pos=0.5, d_stop_neg=0.5)
    plants = perturbed_plants(model, unc, seed=10)
    assert len(plants) == 7 and [p.seed for p in plants] == list(range(10, 17))
    nominal, again, slow, fast, small_db, big_db, hyst = plants
    assert dataclasses.replace(nominal, seed=0) == dataclasses.replace(model, seed=0)
    assert dataclasses.replace(again, seed=0) == dataclasses.replace(model, seed=0)
    lag = model.tau + model.delay
    assert slow.delay == pytest.approx(model.delay + 0.03)
    assert slow.K == pytest.approx(0.95 * model.K)
    assert slow.tau + slow.delay == pytest.approx(lag + 0.01)
    assert fast.tau + fast.delay == pytest.approx(lag - 0.01) and fast.K > model.K
    assert small_db.d_pos == pytest.approx(0.99 * model.d_pos)
    assert small_db.d_stop_pos == pytest.approx(0.99 * 0.5)
    assert big_db.d_neg == pytest.approx(1.01 * model.d_neg)
    assert hyst.d_stop_pos == pytest.approx(0.5 - 0.02 * model.d_pos)
    assert hyst.d_stop_neg == pytest.approx(0.5 - 0.02 * model.d_neg)
    assert hyst.d_pos == model.d_pos
    # without delay the split has nothing to move; the sum error goes to the delay
    free = perturbed_plants(dataclasses.replace(MODEL, delay=0.0), unc, seed=0)
    assert free[2].tau == MODEL.tau and free[2].delay == pytest.approx(0.01)
    assert free[3].delay == 0.0


def test_uncertainty_from_fit_uses_three_standard_errors_with_floor():
    u = Uncertainty.from_fit(K=0.145, K_se=0.0002, theta_se=0.009)
    assert u.theta == pytest.approx(0.027) and u.K_rel == Uncertainty().K_rel
    assert u.lag_sum == Uncertainty().lag_sum
    u = Uncertainty.from_fit(K=0.145, K_se=0.01, theta_se=float("nan"), lag_sum_se=0.005)
    assert u.K_rel == pytest.approx(0.03 / 0.145) and u.theta == Uncertainty().theta
    assert u.lag_sum == pytest.approx(0.015)
    assert Uncertainty.from_fit(K=0.145, K_se=0.0, theta_se=3.0).theta == THETA_MAX


def test_perturbed_plants_move_a_wide_split_as_far_as_the_plant_allows():
    """A split error larger than the lag and than the delay: toward more delay the lag keeps a
    fifth of itself; toward more lag the delay goes to zero, the sum kept short by lag_sum."""
    model = dataclasses.replace(MODEL, tau=0.05, delay=0.1)
    unc = Uncertainty(theta=0.3, lag_sum=0.01)
    _, _, slow, fast, *_ = perturbed_plants(model, unc, seed=0)
    assert slow.tau == pytest.approx(0.2 * 0.05) and slow.delay == pytest.approx(0.1 + 0.04 + 0.01)
    assert fast.delay == 0.0 and fast.tau == pytest.approx(0.05 + 0.1)


@pytest.mark.parametrize("kwargs, match", [
    (dict(b0_factors=()), "b0_factors"),
    (dict(k_eso=(3.0, float("nan"))), "k_eso"),
    (dict(omega_factors=[1.0]), "omega_factors"),
    (dict(hfr_max=0.0), "hfr_max"),
    (dict(robust_margin=1.5), "robust_margin"),
    (dict(n_robust=0), "n_robust"),
    (dict(refine=1), "refine"),
    (dict(seed=-1), "seed"),
    (dict(sweep_duration=5.0), "sweep_duration"),
])
def test_config_rejects_bad_values(kwargs, match):
    with pytest.raises(SearchError, match=match):
        SearchConfig(**kwargs)


def test_search_rejects_bad_input(rule):
    with pytest.raises(SearchError, match="PlantConfig"):
        search_tuning({"K": 1.0}, rule)
    with pytest.raises(SearchError, match="normalised valve"):
        search_tuning(dataclasses.replace(MODEL, v_max=550.0), rule)
    with pytest.raises(SearchError, match="AdrcTuning"):
        search_tuning(MODEL, "rule")
    with pytest.raises(SearchError, match="delay_samples"):
        search_tuning(MODEL, rule, delay_samples=-1)
    with pytest.raises(SearchError, match="theta"):
        Uncertainty(theta=-0.01)
    assert isinstance(rule, AdrcTuning)


def test_without_refinement_the_winner_is_a_grid_row(rule):
    res = search_tuning(MODEL, rule, delay_samples=17,
                        config=dataclasses.replace(SMALL, refine=False))
    assert res.n_checked == 7 and res.n_candidates == 49
    t = res.tuning
    row = (t.order, t.b0, t.omega_cl, t.k_eso, t.input_delay, res.deadband_scale)
    assert row in candidate_grid(rule, MODEL.K, MODEL.tau, 17, SMALL)


def test_subprocess_search_returns_the_same_result(rule, result):
    """The tuner's isolated search (a spawned process) gives exactly the in-process result."""
    out = search_tuning_in_subprocess(MODEL, rule, delay_samples=17, config=SMALL)
    assert out.tuning == result.tuning
    np.testing.assert_equal(out.as_dict(), result.as_dict())


def test_subprocess_search_reports_errors_and_cancellation(rule):
    with pytest.raises(SearchError, match="delay_samples must be"):
        search_tuning_in_subprocess(MODEL, rule, delay_samples=-1, config=SMALL)
    t0 = time.monotonic()
    with pytest.raises(SearchError, match="cancelled"):
        search_tuning_in_subprocess(MODEL, rule, delay_samples=17, cancelled=lambda: True)
    assert time.monotonic() - t0 < 5.0      # the default 200 s search would take ~10 s


def test_result_records_the_landscape_and_the_checked_tunings(rule, result):
    land = result.landscape
    assert len(land["omega_cl"]) == len(SMALL.omega_factors)
    assert land["k_eso"] == [float(k) for k in SMALL.k_eso]
    assert np.shape(land["nrmse"]) == (len(SMALL.k_eso), len(SMALL.omega_factors))
    values = [v for row in land["nrmse"] for v in row if v is not None]
    assert values and all(0.0 < v < 10.0 for v in values)
    assert land["omega_cl"] == sorted(land["omega_cl"])
    checked = result.checked
    assert len(checked) == result.n_checked
    assert checked[0][:2] == [rule.omega_cl, rule.k_eso]          # the rule's first
    chosen = [c for c in checked if c[:2] == [result.tuning.omega_cl, result.tuning.k_eso]]
    assert chosen and any(c[5] for c in chosen)
    # the mean over the plants is the objective; the worst bounds it from above
    assert all(c[4] >= c[3] - 1e-12 for c in checked)
    assert min(c[3] for c in checked if c[5]) == pytest.approx(result.nrmse)


def test_the_search_simulates_the_compensator_the_controller_runs():
    """On a deadband narrower than the window the controller runs (3.5) with the window
    narrowed to it (`controller_config.compensator`); the search scores that compensator, so
    its nominal NRMSE (on the checked plants, the first of which is the nominal one at seed
    + 1) is the one of the controller the tuning becomes."""
    model = dataclasses.replace(MODEL, d_pos=0.04, d_neg=0.06)
    res = search_tuning(model, delay_aware_rule(model.K, model.tau, model.delay),
                        delay_samples=17, config=SMALL)
    t = res.tuning
    values = dict(order=t.order, b0=t.b0, omega_cl=t.omega_cl, k_eso=t.k_eso,
                  input_delay=t.input_delay, half_gain=t.half_gain, g=0.1,
                  deadband_pos=model.d_pos * res.deadband_scale,
                  deadband_neg=model.d_neg * res.deadband_scale, hysteresis_compensation=False)
    r = sine_sweep(model.Ts, duration=SMALL.sweep_duration)[1]
    run = batch_closed_loop(model, tunings_of(values), r, seed=SMALL.seed + 1)
    assert run["nrmse"][0] == res.nrmse_nominal
    wide = batch_closed_loop(model, {**rows_of(res), "d_hat": values["deadband_pos"],
                                     "d_hat_neg": values["deadband_neg"]}, r, seed=SMALL.seed + 1)
    assert wide["nrmse"][0] != res.nrmse_nominal        # the 0.1 window is another compensator
