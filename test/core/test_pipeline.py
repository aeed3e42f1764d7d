"""Tests for steertune_ros.core.pipeline (ramp/step records -> deadband, plant, ADRC settings).

Tolerances. The plant estimates are checked against the truth within 4 reported standard errors
(and the standard errors are checked to be small, so the check has teeth). The deadband
estimates are checked within 0.005 of V_max: thesis Table 3.1 gives A-pos a bias of +0.001 and a
spread of 0.0014 at low noise for a ramp of 0.002/s; the ramp here is 5x steeper (0.01/s), which
adds a lag bias of about ``slope * (tau + theta)`` (<= 0.003 for the plants below).
"""

import dataclasses
from dataclasses import replace
import math

import numpy as np
import pytest
import yaml

from steertune_ros.core import pipeline, tuning_rule
from steertune_ros.core.deadband import Deadband
from steertune_ros.core.experiments import (RampConfig, RampExperiment, Record, Segment,
                                            StepConfig, StepExperiment)
from steertune_ros.core.deadband_id import FlowLineFit
from steertune_ros.core.pipeline import (RAMP_DEADBAND_SE, RULES, DeadbandResult, PipelineError,
                                         PlantResult, TuningReport, deadband_from_steps,
                                         deadband_from_ramp, identify_offline, identify_plant,
                                         identify_standstill, refine_deadband, run_experiment,
                                         search_model, tune)
from steertune_ros.core.plant import PlantConfig, SteeringPlant
from steertune_ros.core.plant_id import StepFit, fit_step
from steertune_ros.core.tuning_rule import thesis_rule
from steertune_ros.core.tuning_search import SearchConfig, Uncertainty, perturbed_plants

TS = 0.01
SIGMA = 0.002
SEED = 0
D_TOL = 0.005

PLANTS = {
    "fast": PlantConfig(K=1.0, tau=0.1, d_pos=0.5, d_neg=0.5, noise_sigma=SIGMA),
    "slow": PlantConfig(K=0.3, tau=0.8, d_pos=0.4, d_neg=0.4, noise_sigma=SIGMA),
    "asym": PlantConfig(K=1.0, tau=0.1, d_pos=0.45, d_neg=0.35, noise_sigma=SIGMA),
    # Thesis 4.5.2: K and the decomposed lag of the real vehicle plus its 0.17 s delay.
    "thesis": PlantConfig(K=0.145, tau=0.118, delay=0.17, d_pos=0.54, d_neg=0.54,
                          noise_sigma=SIGMA),
    # Hysteresis of thesis 4.5.4: starts at 0.3, stops at 0.2 / 0.25. The ramp starts below the
    # start current, and is steep enough that the ramp down (which keeps the vehicle moving
    # until the stop current) ends before the window edge.
    "hyst": PlantConfig(K=1.0, tau=0.1, d_pos=0.3, d_neg=0.3, d_stop_pos=0.2, d_stop_neg=0.25,
                        noise_sigma=SIGMA),
}
RAMPS = {"hyst": RampConfig(start=0.1, slope=0.03)}

needs_delay_aware = pytest.mark.skipif(not hasattr(tuning_rule, "delay_aware_rule"),
                                       reason="tuning_rule.delay_aware_rule not available yet")

_cache = {}


def offline(name, fit_delay=True):
    """identify_offline with the thesis rule, cached per (plant, fit_delay)."""
    key = (name, fit_delay)
    if key not in _cache:
        _cache[key] = identify_offline(PLANTS[name], ramp=RAMPS.get(name, RampConfig()),
                                       rule="thesis", fit_delay=fit_delay, seed=SEED)
    return _cache[key]


def records(name, kind, seed=SEED, **cfg):
    """Ramp or step records of a plant (step compensated with the true deadband)."""
    key = (name, kind, seed, tuple(sorted(cfg.items())))
    if key not in _cache:
        pc = PLANTS[name]
        plant = SteeringPlant(pc)
        plant.reset(seed=seed)
        if kind == "ramp":
            exp = RampExperiment(RampConfig(**cfg))
        else:
            exp = StepExperiment(StepConfig(**{"d_pos": pc.d_pos, "d_neg": pc.d_neg, **cfg}))
        _cache[key] = run_experiment(plant, exp, Ts=pc.Ts)
    return _cache[key]


def assert_within_se(est, se, truth, n_se=4.0, max_rel_se=0.1):
    assert math.isfinite(se) and 0 < se <= max_rel_se * abs(truth), se
    assert abs(est - truth) <= n_se * se, f"{est} vs {truth}: {abs(est - truth) / se:.1f} SE"


# ------------------------------------------------------------------------- offline, full chain
def test_fast_plant_gives_first_order():
    rep = offline("fast")
    p, cfg = rep.plant, PLANTS["fast"]
    assert_within_se(p.K, p.K_se, cfg.K)
    assert_within_se(p.tau, p.tau_se, cfg.tau)
    assert 0.0 <= p.theta <= 0.02  # no delay in the plant: at most a couple of samples
    assert abs(rep.deadband.start.d_pos - 0.5) <= D_TOL
    assert abs(rep.deadband.start.d_neg - 0.5) <= D_TOL
    t = rep.tuning
    assert (t.order, t.omega_cl, t.k_eso, t.half_gain) == (1, 2.0, 5.0, True)
    assert t.b0 == pytest.approx(p.K)  # (3.9)
    assert rep.rule == "thesis" and rep.warnings == ()


def test_slow_plant_gives_second_order():
    rep = offline("slow")
    p, cfg = rep.plant, PLANTS["slow"]
    assert_within_se(p.K, p.K_se, cfg.K)
    assert_within_se(p.tau, p.tau_se, cfg.tau)
    for d in (rep.deadband.start.d_pos, rep.deadband.start.d_neg):
        assert abs(d - 0.4) <= D_TOL + 0.01 * cfg.tau  # + ramp-slope lag bias
    t = rep.tuning
    assert (t.order, t.k_eso, t.half_gain) == (2, 3.0, True)
    assert t.b0 == pytest.approx(p.K / p.tau)  # (3.8)
    assert t.omega_cl == pytest.approx(0.77 * p.tau ** 2 - 2.21 * p.tau + 3.23)  # (3.15)


def test_asymmetric_deadband_recovered():
    rep = offline("asym")
    assert abs(rep.deadband.start.d_pos - 0.45) <= D_TOL
    assert abs(rep.deadband.start.d_neg - 0.35) <= D_TOL
    p = rep.plant
    assert_within_se(p.K, p.K_se, 1.0)
    assert_within_se(p.tau, p.tau_se, 0.1)
    params = rep.controller_parameters()
    assert params["deadband_pos"] == rep.deadband.start.d_pos
    assert params["deadband_neg"] == rep.deadband.start.d_neg


def test_hysteresis_stop_currents_recovered():
    rep = offline("hyst")
    db = rep.deadband
    assert abs(db.start.d_pos - 0.3) <= D_TOL and abs(db.start.d_neg - 0.3) <= D_TOL
    assert db.stop is not None and db.hysteresis
    assert set(db.fits) == {"start_pos", "start_neg", "stop_pos", "stop_neg"}
    # The vehicle coasts ~tau after the valve closes, so the stop reads up to
    # slope * tau = 0.003 low; plus the A-pos spread.
    assert abs(db.stop.d_pos - 0.2) <= 2 * D_TOL
    assert abs(db.stop.d_neg - 0.25) <= 2 * D_TOL
    params = rep.controller_parameters()
    assert params["deadband_stop_pos"] == db.stop.d_pos
    assert params["deadband_stop_neg"] == db.stop.d_neg


def test_thesis_delay_plant_identified():
    rep = offline("thesis")
    p, cfg = rep.plant, PLANTS["thesis"]
    assert abs(p.theta - cfg.delay) <= 0.03
    assert abs(p.tau - cfg.tau) <= 0.25 * cfg.tau
    assert abs(p.K - cfg.K) <= 0.03 * cfg.K
    # The tolerances are not tighter than what the data resolve, and the errors are consistent
    # with the reported uncertainty.
    assert_within_se(p.theta, p.theta_se, cfg.delay, max_rel_se=0.1)
    assert_within_se(p.tau, p.tau_se, cfg.tau, max_rel_se=0.15)
    # theta and tau trade off against each other; their sum (the thesis's folded lag) is tighter.
    assert abs(p.theta + p.tau - (cfg.delay + cfg.tau)) <= 0.02
    # The ramp was re-fitted with the command shifted by the identified delay, through the lag.
    assert p.split_resolved
    assert rep.deadband.delay_shift == int(round(p.theta / TS)) > 10
    assert rep.deadband.lag_samples == pytest.approx(p.tau / TS)
    # Low gain: the angle curves away from the flat part 6.5x more slowly than on the fast
    # plant (a2 = K / (2 slope (1 - d))), which widens the A-pos spread by ~sqrt(6.5).
    assert abs(rep.deadband.start.d_pos - 0.54) <= 2 * D_TOL
    assert abs(rep.deadband.start.d_neg - 0.54) <= 2 * D_TOL
    assert any("ignores the identified delay" in w for w in rep.warnings)
    assert rep.tuning.order == 1


def test_thesis_delay_folded_into_tau_without_delay_fit():
    rep = offline("thesis", fit_delay=False)
    p, cfg = rep.plant, PLANTS["thesis"]
    assert p.theta == 0.0 and math.isnan(p.theta_se)
    # Like the thesis's 0.288 s: the delay ends up in tau (well above the true 0.118 s).
    assert 0.2 < p.tau < 0.45 and p.tau > cfg.tau + 0.5 * cfg.delay
    assert abs(p.K - cfg.K) <= 0.05 * cfg.K
    assert rep.deadband.delay_shift == int(round(p.tau / TS)) and rep.warnings == ()
    # The thesis rule then picks the 1st-order ADRC with b0 = K, as on the vehicle (4.2).
    assert rep.tuning.order == 1 and rep.tuning.b0 == pytest.approx(p.K)


def test_identify_offline_deterministic():
    again = identify_offline(PLANTS["fast"], rule="thesis", seed=SEED)
    assert again.as_dict() == offline("fast").as_dict()


def test_identify_offline_drives_a_plant_object_it_is_given():
    """A plant object is driven as it is (here one that counts its steps), with the same result
    as its configuration gives."""
    class Counting(SteeringPlant):
        steps = 0

        def step(self, u):
            self.steps += 1
            return super().step(u)

    plant = Counting(PLANTS["fast"])
    rep = identify_offline(plant, rule="thesis", seed=SEED)
    assert rep.as_dict() == offline("fast").as_dict()
    assert plant.steps > 1000


def test_identify_offline_rejects_unnormalised_valve():
    with pytest.raises(PipelineError, match="v_max") as info:
        identify_offline(PlantConfig(v_max=550.0, d_pos=270.0, d_neg=270.0), rule="thesis")
    assert info.value.stage == "experiment"


# ---------------------------------------------------------------------------------- deadband
def test_deadband_delay_shift_moves_estimate_by_slope_theta():
    slope = RampConfig().slope
    for m in (5, 17, 30):
        moved = []
        for seed in (0, 1, 2):
            recs = records("thesis", "ramp", seed=seed)
            base = deadband_from_ramp(recs)
            assert base.delay_shift == 0
            shifted = deadband_from_ramp(recs, delay_samples=m)
            assert shifted.delay_shift == m
            moved += [(base.start.d_pos - shifted.start.d_pos) / (slope * TS),
                      (base.start.d_neg - shifted.start.d_neg) / (slope * TS)]
        # The ramp is linear in time, so pairing the angle with the command m samples earlier
        # lowers the breakpoint current by slope * m * Ts (to the current resolution slope*Ts);
        # where the A-pos objective has two near-equal minima the pairing can tip it to the
        # other one (seed 0, m = 30, negative side: 47 samples), so one of six may stray.
        assert np.median(moved) == pytest.approx(m, abs=1.0), moved
        assert sum(abs(x - m) <= 2.0 for x in moved) >= 5, moved


def test_deadband_fit_keys_and_dict():
    db = deadband_from_ramp(records("asym", "ramp"))
    assert set(db.fits) == {"start_pos", "start_neg", "stop_pos", "stop_neg"}
    assert db.fits["start_pos"].direction == 1 and db.fits["start_neg"].direction == -1
    assert db.start.d_pos == db.fits["start_pos"].d_hat
    assert db.start.d_neg == db.fits["start_neg"].d_hat
    # The stop deadband is clamped to the start deadband.
    assert db.stop.d_pos <= db.start.d_pos and db.stop.d_neg <= db.start.d_neg
    d = db.as_dict()
    assert {"d_pos", "d_neg", "d_stop_pos", "d_stop_neg", "delay_shift_samples", "fits"} <= set(d)
    yaml.safe_dump(d)


def test_deadband_single_direction_is_symmetric():
    db = deadband_from_ramp(records("asym", "ramp", directions=(1,), ramp_down=False))
    assert set(db.fits) == {"start_pos"}
    assert db.start.d_neg == db.start.d_pos and abs(db.start.d_pos - 0.45) <= D_TOL
    assert db.stop is None and not db.hysteresis


def test_deadband_missing_stop_side_takes_the_other_sides_ratio():
    full = records("hyst", "ramp", **vars(RAMPS["hyst"]))
    recs = [r for r in full if not (r.segment is Segment.RAMP_DOWN and r.direction < 0)]
    db = deadband_from_ramp(recs)
    assert "stop_neg" not in db.fits and "stop_pos" in db.fits
    ratio = db.stop.d_pos / db.start.d_pos
    assert db.stop.d_neg == pytest.approx(db.start.d_neg * ratio, rel=1e-12)
    assert db.hysteresis


def test_deadband_no_ramp_records():
    for recs in ([], records("asym", "step"),
                 [r for r in records("asym", "ramp") if r.segment is Segment.RAMP_DOWN]):
        with pytest.raises(PipelineError, match="no ramp-up record") as info:
            deadband_from_ramp(recs)
        assert info.value.stage == "deadband"


def test_deadband_ramp_starting_past_the_deadband():
    plant = SteeringPlant(PLANTS["fast"])
    recs = run_experiment(plant, RampExperiment(RampConfig(start=0.6, probe=False)))
    with pytest.raises(PipelineError) as info:
        deadband_from_ramp(recs)
    err = info.value
    assert err.stage == "deadband" and "direction +1" in err.reason
    assert "start below the deadband" in err.reason
    assert str(err) == f"deadband: {err.reason}"


def test_probe_lowers_the_ramp_start_below_a_small_deadband():
    """A deadband below the default start (0.3): the probe finds the onset, the slow ramp starts
    below it, and the deadband is identified, the delay-shifted re-fit included."""
    cfg = PlantConfig(K=0.4, tau=0.05, delay=0.2, d_pos=0.12, d_neg=0.18, noise_sigma=0.006)
    for seed in range(3):
        exp = RampExperiment(RampConfig())
        plant = SteeringPlant(cfg)
        plant.reset(seed=seed)
        recs = run_experiment(plant, exp)
        assert exp.ramp_starts[1] < cfg.d_pos and exp.ramp_starts[-1] < cfg.d_neg
        db = deadband_from_ramp(recs, delay_samples=25)
        assert db.start.d_pos == pytest.approx(cfg.d_pos, abs=0.01)
        assert db.start.d_neg == pytest.approx(cfg.d_neg, abs=0.01)


def test_polarity_is_not_decided_on_noise():
    """Three times the default noise at a ramp start just below the deadband: no false
    'moved against the command' (the decision averages a window against the noise measured at
    standstill)."""
    cfg = PlantConfig(K=0.4, tau=0.03, delay=0.25, d_pos=0.2, d_neg=0.2, noise_sigma=0.006)
    for seed in range(10):
        plant = SteeringPlant(cfg)
        plant.reset(seed=seed)
        exp = RampExperiment(RampConfig())
        run_experiment(plant, exp)
        assert exp.noise_sigma == pytest.approx(0.006, rel=0.25)


def test_fit_without_standard_error_is_left_out():
    """A step fit at a bound (NaN standard errors) does not poison the combination."""
    recs = records("thesis", "step")
    good = identify_plant(recs)
    broken = dict(good.fits)
    key = next(iter(broken))
    notes = []
    steps = {k: (k, None, None, None) for k in broken}
    broken[key] = replace(broken[key], K_se=float("nan"), tau_se=float("nan"))
    kept = pipeline._usable_fits(broken, steps, notes)
    assert key not in kept and len(kept) == len(broken) - 1
    assert len(notes) == 1 and "left out of the combination" in notes[0]
    K, K_se = pipeline._combine_fits(kept.values(), "K")
    assert math.isfinite(K) and math.isfinite(K_se)
    assert K == pytest.approx(good.K, rel=0.05)


def test_deadband_shift_too_large():
    with pytest.raises(PipelineError, match="too few ramp samples") as info:
        deadband_from_ramp(records("asym", "ramp"), delay_samples=100_000)
    assert info.value.stage == "deadband"


@pytest.mark.parametrize("name", ["fast", "slow"])
def test_no_hysteresis_reported_for_plant_without_it(name):
    # The lag makes the angle trail the ramp by tau: start reads high and stop low by slope*tau
    # unless the command is shifted by the response lag, as the pipeline does.
    cfg = PLANTS[name]
    db = deadband_from_ramp(records(name, "ramp"),
                           delay_samples=int(round((cfg.delay + cfg.tau) / TS)))
    assert not db.hysteresis, (db.start, db.stop)
    assert abs(db.start.d_pos - cfg.d_pos) <= 0.005 and abs(db.stop.d_pos - cfg.d_pos) <= 0.005


# ------------------------------------------------------------------------------------- plant
def test_plant_unresolved_short_split_uses_the_lag_only_fit():
    """K = 0.145, tau = 0.025 s, no delay, noisy: even four steps per direction together
    cannot split 0.025 s into lag and delay; the pipeline describes the response by the lag
    alone. (More rounds of steps, or the square wave, would resolve it: `repeats_max` keeps
    them to four, and ``wave=False`` leaves the wave out.)"""
    rep = identify_offline(PlantConfig(K=0.145, tau=0.025, d_pos=0.54, d_neg=0.54,
                                       noise_sigma=4 * SIGMA, seed=1), seed=1, rule="thesis",
                           step=StepConfig(repeats_max=StepConfig.repeats, wave=False))
    assert rep.plant.notes and all("not separable" in n for n in rep.plant.notes)
    assert {f.model for f in rep.plant.fits.values()} == {"lag"}
    assert rep.plant.theta == 0.0 and abs(rep.plant.tau - 0.025) < 0.01
    assert abs(rep.plant.K - 0.145) < 0.003
    assert set(rep.plant.notes) <= set(rep.warnings)


def split_unresolved_steps(seed):
    """Step records of a slow, noisy plant with a short lag behind a long delay: the steps pin
    delay plus lag, not its split (K 0.06, lag 0.05 s, delay 0.2 s, noise 0.006 rad)."""
    cfg = PlantConfig(K=0.06, tau=0.05, delay=0.2, d_pos=0.3, d_neg=0.3, noise_sigma=0.006,
                      seed=seed)
    plant = SteeringPlant(cfg)
    plant.reset(seed=seed)
    return cfg, run_experiment(plant, StepExperiment(StepConfig(d_pos=0.3, d_neg=0.3,
                                                                wave=False)))


@pytest.fixture(scope="module")
def unresolved_split_fits():
    """The plant of `split_unresolved_steps` identified on six noise seeds."""
    return [(seed, *split_unresolved_steps(seed)) for seed in range(6)]


def test_unresolved_split_errors_are_as_large_as_their_standard_errors(unresolved_split_fits):
    """Over six seeds the sum's and the delay's errors in units of their own standard errors
    stay inside 3.5 and have an RMS near 1 (the standard errors are honest)."""
    z_sum, z_theta = [], []
    for _, cfg, recs in unresolved_split_fits:
        res = identify_plant(recs)
        z_sum.append((res.theta + res.tau - (cfg.delay + cfg.tau)) / res.lag_sum_se)
        z_theta.append((res.theta - cfg.delay) / res.theta_se)
    assert max(map(abs, z_sum + z_theta)) < 3.5, (z_sum, z_theta)
    assert np.sqrt(np.mean(np.square(z_sum))) < 2.0 and np.sqrt(np.mean(np.square(z_theta))) < 2.0


@pytest.mark.parametrize("seed", [0, 1])
def test_plant_unresolved_split_is_reported_and_its_range_checked(seed, unresolved_split_fits):
    """The sum is resolved and the split is not: the plant is accepted with the split marked
    unresolved, and the search's corners spanning the truth; the rule alone refuses it."""
    _, cfg, recs = unresolved_split_fits[seed]
    res = identify_plant(recs)
    assert not res.split_resolved and "not separated" in res.notes[-1]
    assert res.tau_se > 0.25 * res.tau
    unc = Uncertainty.from_fit(res.K, res.K_se, res.theta_se, lag_sum_se=res.lag_sum_se)
    model = PlantConfig(K=res.K, tau=res.tau, delay=res.theta, d_pos=0.3, d_neg=0.3)
    corners = perturbed_plants(model, unc, seed=0)
    assert min(p.delay for p in corners) <= cfg.delay <= max(p.delay for p in corners)
    db = DeadbandResult(Deadband(0.3, 0.3, 1.0), Deadband(0.3, 0.3, 1.0))
    with pytest.raises(PipelineError, match="split of delay plus lag .* unresolved") as info:
        tune(db, res)
    assert info.value.stage == "tuning"


def test_plant_unresolved_sum_is_rejected_by_name():
    """A plant whose delay plus lag is not resolved either is rejected, naming the sum: the
    same steps read by a sensor twenty times as noisy."""
    _, recs = split_unresolved_steps(0)
    rng = np.random.default_rng(0)
    for rec in recs:
        rec.angle[:] = list(np.asarray(rec.angle) + rng.normal(0.0, 0.12, len(rec.angle)))
    with pytest.raises(PipelineError, match=r"theta \+ tau = .* too uncertain over \d+ steps"):
        identify_plant(recs)


def test_plant_rejects_uncertain_fit():
    with pytest.raises(PipelineError, match="too uncertain") as info:
        identify_plant(records("thesis", "step"), max_rel_se=1e-4)
    assert info.value.stage == "plant"
    assert "more than the 10 steps per direction" in info.value.reason
    # The default limit accepts the same data.
    identify_plant(records("thesis", "step"))


def test_an_uncertain_plant_is_told_the_repeats_that_resolve_it():
    """A limit a little below the gain's standard error of four steps per direction: the
    reason names the repeats that would meet it, and with them the same plant passes."""
    res = identify_plant(records("thesis", "step"))
    limit = res.K_se / res.K / math.sqrt(1.4)
    with pytest.raises(PipelineError, match=r"K = .* too uncertain over 8 steps") as info:
        identify_plant(records("thesis", "step"), max_rel_se=limit)
    assert "step_experiment repeats 6 (steps per direction, now 4)" in info.value.reason
    more = identify_plant(records("thesis", "step", repeats=6), max_rel_se=limit)
    assert more.K_se / more.K <= limit


def test_plant_no_step_records():
    for recs in ([], records("asym", "ramp")):
        with pytest.raises(PipelineError, match="no step record") as info:
            identify_plant(recs)
        assert info.value.stage == "plant"


def test_plant_step_without_motion():
    rng = np.random.default_rng(1)
    rec = Record(Segment.STEP, 1, 0.8)
    for k in range(-50, 200):
        rec.append(k * TS, 0.0 if k <= 0 else 0.9, SIGMA * rng.standard_normal())
    with pytest.raises(PipelineError, match="no_motion") as info:
        identify_plant([rec])
    assert info.value.stage == "plant" and "direction +1" in info.value.reason


def two_noise_levels():
    """A +1 step on a quiet plant and a -1 step on a noisy one: unequal weights."""
    out = []
    for direction, sigma in ((1, 0.001), (-1, 0.004)):
        pc = PlantConfig(K=0.145, tau=0.118, delay=0.17, d_pos=0.54, d_neg=0.54,
                         noise_sigma=sigma, seed=5)
        exp = StepExperiment(StepConfig(directions=(direction,), repeats=1, repeats_max=1,
                                        d_pos=0.54, d_neg=0.54))
        out += run_experiment(SteeringPlant(pc), exp)
    return out


def assert_shared_fit(res):
    """Every step carries the plant's one lag and delay; `res.K` is the inverse-variance
    combination of the steps' gains. Return the steps' gains and standard errors."""
    for f in res.fits.values():
        assert (f.tau, f.theta, f.tau_se, f.theta_se) == (res.tau, res.theta, res.tau_se,
                                                          res.theta_se)
    v = np.array([f.K for f in res.fits.values()])
    se = np.array([f.K_se for f in res.fits.values()])
    w = 1.0 / se ** 2
    np.testing.assert_allclose(res.K, np.sum(w * v) / np.sum(w), rtol=1e-12)
    return v, se


def test_plant_inverse_variance_combination():
    res = identify_plant(two_noise_levels(), max_rel_se=0.5)  # the noisy side is loose
    assert set(res.fits) == {"pos", "neg"}
    v, se = assert_shared_fit(res)
    # The combined gain leans toward the quieter (+1) direction and is tighter than either.
    assert abs(res.K - v[0]) < abs(res.K - v[1])
    assert res.K_se < se.min()
    assert res.fits["pos"].K_se < res.fits["neg"].K_se


def test_plant_combined_gain_error_counts_the_shared_lag():
    """The steps' gains share one lag, so their errors are correlated: the combined gain's
    standard error is that of the weighted mean under the joint covariance, at least the
    independent-errors value here (the lag moves every gain the same way)."""
    res = identify_plant(records("thesis", "step"))
    _, se = assert_shared_fit(res)
    independent = math.sqrt(1.0 / np.sum(1.0 / se ** 2))
    assert res.K_se >= independent


def test_plant_single_direction_is_that_fit():
    recs = [r for r in records("thesis", "step", repeats=1, repeats_max=1) if r.direction < 0]
    res = identify_plant(recs)
    (fit,) = res.fits.values()
    assert set(res.fits) == {"neg"}
    assert (res.K, res.tau, res.theta) == (fit.K, fit.tau, fit.theta)
    assert (res.K_se, res.tau_se, res.theta_se) == (fit.K_se, fit.tau_se, fit.theta_se)


def test_plant_repeated_steps_combine_every_step():
    """Four steps per direction (the default): eight steps in one fit, keyed by direction and
    repeat, whose delay is tighter than that of one step per direction."""
    res = identify_plant(records("thesis", "step", wave=False))
    assert list(res.fits) == ["pos", "neg", "pos_2", "neg_2", "pos_3", "neg_3", "pos_4", "neg_4"]
    assert_shared_fit(res)
    single = identify_plant(records("thesis", "step", repeats=1, repeats_max=1, wave=False))
    assert res.theta_se < 0.7 * single.theta_se


def test_plant_combined_uncertainty_rejects_the_plant():
    with pytest.raises(PipelineError, match="too uncertain over 8 steps"):
        identify_plant(records("thesis", "step"), max_rel_se=1e-4)


def test_plant_split_no_step_resolves_alone_is_resolved_by_all():
    """A short total lag whose split only some steps resolve alone: one lag and one delay
    fitted to all steps together resolve it."""
    pc = PlantConfig(K=0.145, tau=0.05, d_pos=0.54, d_neg=0.54, noise_sigma=SIGMA, seed=2)
    plant = SteeringPlant(pc)
    plant.reset(seed=2)
    recs = run_experiment(plant, StepExperiment(StepConfig(d_pos=0.54, d_neg=0.54, wave=False)))
    alone = [fit_step(*rec.arrays()[::2], rec.u_lti, fit_delay=True, Ts=TS,
                      t_close=rec.close_time()) for rec in recs]
    resolved = [f.tau_se <= max(0.25 * f.tau, 2 * TS) for f in alone]
    assert 0 < resolved.count(False) < len(resolved)   # this seed: some steps do not split
    res = identify_plant(recs)
    assert {f.model for f in res.fits.values()} == {"lag_delay"} and res.split_resolved
    assert abs(res.theta + res.tau - 0.05) < 3 * res.lag_sum_se
    assert not res.notes


def thesis_steps_with_wrong_deadband(d_hat=0.53, seed=4):
    """Step records of the 4.5.2 plant compensated with a half-width 0.01 too small."""
    plant = SteeringPlant(PLANTS["thesis"])
    plant.reset(seed=seed)
    return run_experiment(plant, StepExperiment(StepConfig(d_pos=d_hat, d_neg=d_hat)))


def test_flow_line_recovers_the_deadband_the_steps_were_compensated_without():
    recs = thesis_steps_with_wrong_deadband()
    plant = identify_plant(recs)
    lines = deadband_from_steps(recs, plant)
    assert set(lines) == {"pos", "neg"}
    for line in lines.values():
        assert line.n_levels == 2 and line.d_se < 0.0015
        assert abs(line.d_hat - 0.54) < 3 * line.d_se
        assert line.K == pytest.approx(0.145, rel=0.01)
    # the step fits' gain assumed the 0.53 half-width: off by ~1 % at the low amplitude
    assert abs(plant.fits["pos_4"].K / 0.145 - 1) > abs(lines["pos"].K / 0.145 - 1)


def test_flow_line_needs_two_amplitudes():
    plant = SteeringPlant(PLANTS["thesis"])
    plant.reset(seed=4)
    recs = run_experiment(plant, StepExperiment(StepConfig(d_pos=0.54, d_neg=0.54,
                                                           u_step_low=0.0)))
    assert deadband_from_steps(recs, identify_plant(recs)) == {}


def line(d, d_se=0.0008, K=0.145):
    return FlowLineFit(d_hat=d, d_se=d_se, K=K, K_se=1e-4, n_levels=2)


def ramp_result(start, stop=None):
    return DeadbandResult(Deadband(start, start, 1.0),
                          None if stop is None else Deadband(stop, stop, 1.0))


def test_refine_fuses_by_inverse_variance_without_hysteresis():
    plant = plant_result(K=0.146, k_pos=0.146, k_neg=0.146)
    db, pl = refine_deadband(ramp_result(0.535, 0.534), plant,
                             {"pos": line(0.541), "neg": line(0.541, d_se=RAMP_DEADBAND_SE)})
    w = 1 / RAMP_DEADBAND_SE ** 2, 1 / 0.0008 ** 2
    assert db.start.d_pos == pytest.approx((w[0] * 0.535 + w[1] * 0.541) / sum(w), rel=1e-12)
    assert db.start.d_neg == pytest.approx(0.538, rel=1e-12)           # equal weights: halfway
    assert (db.stop.d_pos, db.stop.d_neg) == (db.start.d_pos, db.start.d_neg)
    assert not db.hysteresis and set(db.flow_lines) == {"pos", "neg"}
    assert pl.K == pytest.approx(0.145) and pl.notes == ()
    assert db.as_dict()["flow_lines"]["pos"]["d_hat"] == 0.541


def test_refine_with_hysteresis_moves_only_the_stop():
    plant = plant_result(K=1.0, k_pos=1.0, k_neg=1.0)
    ramp = DeadbandResult(Deadband(0.30, 0.30, 1.0), Deadband(0.20, 0.295, 1.0))
    db, _ = refine_deadband(ramp, plant, {"pos": line(0.205, 1e-4, 1.0),
                                          "neg": line(0.31, 1e-4, 1.0)})
    assert (db.start.d_pos, db.start.d_neg) == (0.30, 0.30)
    assert db.stop.d_pos == pytest.approx(0.205, abs=1e-4)
    assert db.hysteresis_on("pos") and db.hysteresis
    # negative side: the ramp's 0.005 of hysteresis is within its errors, so the line (0.31)
    # is held against the start half-width, 3.03 standard errors above it: kept the ramp's
    assert not db.hysteresis_on("neg") and db.effective_stop.d_neg == 0.30
    assert set(db.flow_lines) == {"pos"}


def test_refine_reads_a_line_below_the_start_as_hysteresis():
    """The ramp back down missed the hysteresis; the steps' flow line, significantly below the
    start half-width, is the stop half-width (and K comes from the lines, not the hysteresis-
    biased step fits)."""
    plant = plant_result(K=0.17, k_pos=0.17, k_neg=0.17)
    db, pl = refine_deadband(ramp_result(0.54, 0.54), plant,
                             {"pos": line(0.40), "neg": line(0.45)})
    assert (db.start.d_pos, db.start.d_neg) == (0.54, 0.54)
    assert (db.stop.d_pos, db.stop.d_neg) == (0.40, 0.45)
    assert db.hysteresis_on("pos") and db.hysteresis_on("neg")
    assert pl.K == pytest.approx(0.145) and len(pl.notes) == 2
    assert all("hysteresis" in n for n in pl.notes)


def test_hysteresis_needs_significance_against_the_fits_errors():
    """The same 0.01 of hysteresis is significant with precise half-widths, not with noisy ones."""
    precise = replace(ramp_result(0.50, 0.49), se={k: 0.001 for k in
                                                  ("start_pos", "start_neg", "stop_pos",
                                                   "stop_neg")})
    noisy = replace(precise, se={k: 0.01 for k in precise.se})
    assert precise.hysteresis and not noisy.hysteresis
    assert noisy.effective_stop == noisy.start


def test_refine_keeps_the_ramp_when_the_line_disagrees():
    plant = plant_result(K=0.145, k_pos=0.145, k_neg=0.145)
    db, pl = refine_deadband(ramp_result(0.54), plant, {"pos": line(0.60), "neg": line(0.541)})
    assert db.start.d_pos == 0.54 and set(db.flow_lines) == {"neg"}
    assert len(pl.notes) == 1 and "pos side" in pl.notes[0] and "kept the ramp's" in pl.notes[0]
    assert pl.K == 0.145                             # not every side refined: K stays


def test_identify_standstill_refines_only_with_the_delay_fit():
    ramp = records("thesis", "ramp")
    steps = records("thesis", "step")
    db, plant = identify_standstill(ramp, steps)
    assert set(db.flow_lines) == {"pos", "neg"}
    assert abs(db.start.d_pos - 0.54) < 0.003 and abs(plant.K - 0.145) < 0.002
    db0, plant0 = identify_standstill(ramp, steps, fit_delay=False)
    assert db0.flow_lines == {} and plant0.theta == 0.0


def test_plant_without_delay_fit():
    res = identify_plant(records("thesis", "step"), fit_delay=False)
    assert res.theta == 0.0 and math.isnan(res.theta_se)
    assert all(f.model == "lag" for f in res.fits.values())
    assert yaml.safe_load(yaml.safe_dump(res.as_dict()))["K"] == res.K


# ------------------------------------------------------------------------------------ tuning
def fit(K, tau=0.1, theta=0.0):
    return StepFit(K=K, tau=tau, theta=theta, K_se=0.01 * K, tau_se=0.01, theta_se=0.005,
                   rmse=0.002, r2=0.999, n_samples=200, nfev=10, model="lag_delay")


def plant_result(K=1.0, tau=0.1, theta=0.0, k_pos=None, k_neg=None):
    fits = {}
    if k_pos is not None:
        fits["pos"] = fit(k_pos, tau, theta)
    if k_neg is not None:
        fits["neg"] = fit(k_neg, tau, theta)
    return PlantResult(K, tau, theta, 0.01, 0.01, 0.005, fits)


DB = DeadbandResult(Deadband(0.45, 0.35, 1.0), None)


def test_tune_unknown_rule():
    with pytest.raises(PipelineError, match="unknown rule") as info:
        tune(DB, plant_result(), rule="ziegler")
    assert info.value.stage == "tuning"
    assert RULES == ("thesis", "delay_aware")


def test_tune_rule_domain_error_is_a_pipeline_error():
    with pytest.raises(PipelineError, match="calibrated range") as info:
        tune(DB, plant_result(tau=3.0), rule="thesis")
    assert info.value.stage == "tuning"


@pytest.mark.parametrize("K, tau", [(1.0, 0.1), (0.3, 0.8), (0.145, 0.5)])
def test_tune_thesis_rule_matches_table_3_2(K, tau):
    rep = tune(DB, plant_result(K=K, tau=tau), rule="thesis")
    assert rep.tuning == thesis_rule(K, tau)
    order = 1 if tau <= 0.5 else 2
    assert rep.tuning.order == order
    assert rep.tuning.b0 == pytest.approx(K if order == 1 else K / tau)


@pytest.mark.parametrize("theta, warned", [(0.0, False), (0.02, False), (0.021, True),
                                           (0.17, True)])
def test_tune_thesis_rule_warns_about_delay(theta, warned):
    rep = tune(DB, plant_result(theta=theta), rule="thesis", Ts=TS)
    assert any("ignores the identified delay" in w for w in rep.warnings) is warned


# the fits' standard errors are 1 % of K: a difference counts beyond 5 % of K (K = 1 here)
@pytest.mark.parametrize("k_pos, k_neg, warned", [(1.0, 0.6, True), (0.6, 1.0, True),
                                                  (1.0, 0.97, False), (1.0, 0.93, True),
                                                  (1.0, None, False)])
def test_tune_direction_gain_warning(k_pos, k_neg, warned):
    rep = tune(DB, plant_result(k_pos=k_pos, k_neg=k_neg), rule="thesis")
    assert any("gain differs by direction" in w for w in rep.warnings) is warned


def test_tune_direction_gain_warning_combines_the_repeats():
    """The repeats of a direction are combined before the directions are compared."""
    plant = plant_result(k_pos=1.0, k_neg=0.9)
    fits = {**plant.fits, "pos_2": fit(1.0), "neg_2": fit(0.5), "neg_3": fit(0.5)}
    rep = tune(DB, dataclasses.replace(plant, fits=fits), rule="thesis")
    assert any("gain differs by direction" in w for w in rep.warnings)


PARAM_TYPES = {"order": int, "b0": float, "omega_cl": float, "k_eso": float, "half_gain": bool,
               "input_delay": int, "deadband_pos": float, "deadband_neg": float,
               "deadband_stop_pos": float, "deadband_stop_neg": float, "g": float,
               "gain_scale_pos": float, "gain_scale_neg": float}
"""The tuned controller parameters: never the output limits ``u_min``/``u_max``, which are the
user's (a tuning applied to a running controller must not widen them)."""


@pytest.mark.parametrize("name, fit_delay", [("thesis", True), ("thesis", False), ("hyst", True)])
def test_controller_parameters_keys_types_and_yaml(name, fit_delay):
    rep = offline(name, fit_delay)
    params = rep.controller_parameters()
    assert set(params) == set(PARAM_TYPES)
    for key, typ in PARAM_TYPES.items():
        assert type(params[key]) is typ, (key, type(params[key]))
    assert params["order"] == rep.tuning.order and params["b0"] == rep.tuning.b0
    assert params["g"] == rep.g == 0.1 and params["input_delay"] == 0
    stop = rep.deadband.stop or rep.deadband.start
    assert params["deadband_stop_pos"] == stop.d_pos
    d = rep.as_dict()
    assert set(d) == {"rule", "deadband", "plant", "controller", "warnings"}
    text = yaml.safe_dump(d)
    back = yaml.safe_load(text)
    assert back["controller"] == params and back["rule"] == "thesis"
    assert back["warnings"] == list(rep.warnings)
    np.testing.assert_equal(back["plant"], rep.plant.as_dict())  # NaN-aware for theta_se


def test_controller_parameters_without_stop_use_start():
    rep = tune(DB, plant_result(), rule="thesis", g=0.2)
    p = rep.controller_parameters()
    assert (p["deadband_stop_pos"], p["deadband_stop_neg"]) == (0.45, 0.35)
    assert p["g"] == 0.2 and isinstance(rep, TuningReport)


@needs_delay_aware
def test_tune_delay_aware_rule():
    rep = offline("thesis")
    out = tune(rep.deadband, rep.plant, rule="delay_aware")
    params = out.controller_parameters()
    for key, typ in PARAM_TYPES.items():
        assert type(params[key]) is typ, key
    assert out.rule == "delay_aware"
    assert not any("ignores the identified delay" in w for w in out.warnings)
    assert params["input_delay"] >= 0
    yaml.safe_dump(out.as_dict())


# -------------------------------------------------------------------------------- experiment
def test_run_experiment_carries_abort_reason():
    plant = SteeringPlant(PlantConfig(K=1.0, tau=0.1, d_pos=0.95, d_neg=0.95, noise_sigma=SIGMA))
    exp = RampExperiment(RampConfig(u_end=0.9, slope=0.05))
    with pytest.raises(PipelineError) as info:
        run_experiment(plant, exp)
    err = info.value
    assert err.stage == "experiment" and exp.reason.startswith("no motion")
    assert err.reason == exp.reason and str(err) == f"experiment: {exp.reason}"


def test_run_experiment_did_not_finish():
    plant = SteeringPlant(PLANTS["fast"])
    with pytest.raises(PipelineError, match="did not finish") as info:
        run_experiment(plant, RampExperiment(), max_samples=50)
    assert info.value.stage == "experiment"


def test_run_experiment_returns_records():
    recs = records("asym", "step")
    assert [(r.segment, r.direction) for r in recs] == [(Segment.STEP, 1), (Segment.STEP, -1)] * 4


# ------------------------------------------------------------------------------ tuning search
SMALL_SEARCH = SearchConfig(b0_factors=(1.0, 2.0), omega_factors=(0.8, 1.4), k_eso=(5.0,),
                            deadband_scales=(1.0, 1.1), n_robust=4, sweep_duration=40.0)


def test_search_model_is_the_identified_plant():
    db = DeadbandResult(Deadband(0.5, 0.48, 1.0), Deadband(0.44, 0.47, 1.0))
    plant = plant_result(K=0.145, tau=0.11, theta=0.17, k_pos=0.145, k_neg=0.145)
    model = search_model(db, plant, TS)
    assert (model.K, model.tau, model.delay) == (0.145, 0.11, 0.17)
    # the negative side's 0.01 lies within three standard errors (0.0033 each): no hysteresis
    assert (model.d_pos, model.d_neg, model.d_stop_pos, model.d_stop_neg) == (0.5, 0.48, 0.44,
                                                                             0.48)
    assert model.noise_sigma == pytest.approx(plant.fits["pos"].rmse)
    # no significant hysteresis: no stop half-widths; an insignificant delay: none
    flat = search_model(DeadbandResult(Deadband(0.5, 0.5, 1.0), Deadband(0.499, 0.5, 1.0)),
                        plant_result(K=0.145, tau=0.11, theta=0.004), TS, noise_sigma=0.003)
    assert flat.d_stop_pos is None and flat.delay == 0.0 and flat.noise_sigma == 0.003


def test_tune_with_search_sets_the_searched_controller():
    db = DeadbandResult(Deadband(0.54, 0.52, 1.0), None)
    plant = plant_result(K=0.145, tau=0.11, theta=0.17, k_pos=0.145, k_neg=0.145)
    rep = tune(db, plant, rule="delay_aware", search=SMALL_SEARCH)
    assert rep.search is not None and rep.tuning == rep.search.tuning
    params = rep.controller_parameters()
    assert params["b0"] == rep.search.tuning.b0
    assert params["input_delay"] == rep.search.tuning.input_delay
    assert params["deadband_pos"] == pytest.approx(0.54 * rep.deadband_scale)
    assert params["deadband_stop_neg"] == pytest.approx(0.52 * rep.deadband_scale)
    d = yaml.safe_load(yaml.safe_dump(rep.as_dict()))
    assert d["search"]["rule"]["b0"] == pytest.approx(0.145)
    assert d["search"]["deadband_scale"] == rep.deadband_scale
    plain = tune(db, plant, rule="delay_aware")
    assert plain.search is None and plain.deadband_scale == 1.0
    assert "search" not in plain.as_dict()


def test_gain_by_direction_is_identified_and_compensated():
    """K_neg = 1.3 K: both gains identified, the command scaled so both sides have gain K."""
    cfg = PlantConfig(K=0.15, K_neg=0.195, tau=0.1, delay=0.05, d_pos=0.4, d_neg=0.4,
                      noise_sigma=0.002)
    rep = identify_offline(cfg, seed=SEED)
    sides = rep.plant.K_by_side
    assert sides["pos"][0] == pytest.approx(cfg.K, rel=0.05)
    assert sides["neg"][0] == pytest.approx(cfg.K_neg, rel=0.05)
    s_pos, s_neg = rep.plant.gain_scales
    assert (s_pos * sides["pos"][0], s_neg * sides["neg"][0]) == pytest.approx(
        (rep.plant.K, rep.plant.K))
    params = rep.controller_parameters()
    assert (params["gain_scale_pos"], params["gain_scale_neg"]) == (s_pos, s_neg)
    assert any("gain differs by direction" in w for w in rep.warnings)
    model = search_model(rep.deadband, rep.plant, TS)
    assert model.K_neg / model.K == pytest.approx(sides["neg"][0] / sides["pos"][0])


def test_equal_gains_are_not_scaled():
    rep = offline("fast")
    assert rep.plant.gain_scales == (1.0, 1.0)
    assert search_model(rep.deadband, rep.plant, TS).K_neg is None


def test_one_step_that_cannot_be_fitted_does_not_sink_the_run():
    recs = [Record(r.segment, r.direction, r.u_lti, list(r.t), list(r.u_valve), list(r.angle))
            for r in records("thesis", "step")]
    short = recs[2]                     # the second step in direction +1
    n = sum(1 for t in short.t if t <= 0) + 10
    del short.t[n:], short.u_valve[n:], short.angle[n:]
    plant = identify_plant(recs)
    assert "pos_2" not in plant.fits and len(plant.fits) == len(recs) - 1
    assert any("left out the step in direction +1 (repeat 2) (too_short)" in n
               for n in plant.notes)
    assert plant.K == pytest.approx(identify_plant(records("thesis", "step")).K, rel=0.02)
    # every step of a direction unusable: the plant is rejected with that step's reason
    for rec in recs:
        if rec.direction > 0:
            m = sum(1 for t in rec.t if t <= 0) + 10
            del rec.t[m:], rec.u_valve[m:], rec.angle[m:]
    with pytest.raises(PipelineError, match=r"direction \+1.*too_short"):
        identify_plant(recs)


def test_slow_plant_with_a_small_delay_is_not_biased_low():
    """A long lag keeps the vehicle creeping after each return; a creep at the onset reads as
    an early response (delay biased low by several standard errors) unless the step waits for
    a drift small against its rate."""
    cfg = PlantConfig(K=0.1, tau=0.9, delay=0.08, d_pos=0.35, d_neg=0.35, noise_sigma=0.002)
    for seed in range(3):
        plant = identify_offline(cfg, seed=seed).plant
        assert abs(plant.theta - cfg.delay) <= 3 * plant.theta_se, (seed, plant.theta)


@pytest.mark.parametrize("seed", [0, 1])
def test_long_lag_quiet_sensor_delay_is_not_biased_by_creep(seed):
    """A lag of 1.3 s and a quiet sensor: the delay's standard error is ~2 ms, and a drift of
    1 % of the step rate left at the onset would shift it by ~13 ms; the fit takes the creep
    in (`plant_id.fit_steps`)."""
    cfg = PlantConfig(K=0.12, tau=1.3, delay=0.09, d_pos=0.2, d_neg=0.2, noise_sigma=0.0007)
    plant = identify_offline(cfg, seed=seed).plant
    assert plant.theta_se < 0.004
    assert abs(plant.theta - cfg.delay) <= 2 * plant.theta_se, (plant.theta, plant.theta_se)


@pytest.mark.parametrize("seed", [0, 1])
def test_deadband_at_the_default_ramp_start_is_identified(seed):
    """An asymmetric deadband whose positive half-width sits at the default start (0.3)."""
    cfg = PlantConfig(K=0.35, tau=0.04, delay=0.05, d_pos=0.3, d_neg=0.5, noise_sigma=0.002)
    rep = identify_offline(cfg, seed=seed)
    assert rep.deadband.start.d_pos == pytest.approx(0.3, abs=0.01)
    assert rep.deadband.start.d_neg == pytest.approx(0.5, abs=0.01)
    assert not rep.deadband.hysteresis


def test_creep_threshold_waits_only_as_long_as_the_noise_allows():
    """Low gain and high noise: 1 % of the step rate cannot be told from zero within the
    standstill timeout; the step waits for what the noise can resolve instead of aborting."""
    cfg = PlantConfig(K=0.06, tau=0.3, delay=0.1, d_pos=0.3, d_neg=0.3, noise_sigma=0.009)
    plant = identify_offline(cfg, seed=0).plant
    assert plant.K == pytest.approx(cfg.K, rel=0.05)


def _slow_family(n, seed):
    """Slow plants (lag 0.6-1.5 s) drawn at random, with or without start/stop hysteresis."""
    rng = np.random.default_rng(seed)
    plants = []
    for i in range(n):
        d_pos, d_neg = rng.uniform(0.12, 0.6, size=2)
        stop = ({"d_stop_pos": 0.75 * d_pos, "d_stop_neg": 0.75 * d_neg} if i % 2 else {})
        plants.append(PlantConfig(K=float(rng.uniform(0.1, 0.4)), tau=float(rng.uniform(0.6, 1.5)),
                                  delay=float(rng.uniform(0.0, 0.2)), d_pos=float(d_pos),
                                  d_neg=float(d_neg), noise_sigma=float(rng.uniform(0.001, 0.003)),
                                  **stop))
    return plants


def test_slow_plants_start_half_widths_are_not_biased_by_the_lag():
    """The bare A-pos hinge on a command shifted by delay plus lag reads a slow plant's start
    half-width low by a fraction of slope x tau (about -0.006 on this family); fitted through
    the lag it is unbiased and within its own standard errors."""
    errors = []
    for i, cfg in enumerate(_slow_family(4, seed=2026)):
        db, _ = pipeline.identify_standstill_offline(cfg, seed=i)
        assert db.lag_samples == pytest.approx(cfg.tau / TS, rel=0.1)
        for side, truth in (("pos", cfg.d_pos), ("neg", cfg.d_neg)):
            d = getattr(db.start, f"d_{side}")
            se = db.standard_error(f"start_{side}")
            assert abs(d - truth) <= 4 * se + 0.002, (i, side, d, truth, se)
            errors.append(d - truth)
    assert abs(np.mean(errors)) <= 0.002, errors


def test_slow_noisy_plants_stop_half_widths_are_within_their_standard_errors():
    """Slow, noisy plants with a deep start/stop hysteresis, drawn at random: the ramp back down
    goes on past the stop current (its rate falls below `rest_rate` well above it), so A-pos
    sees the flat part and the stop half-width is within its own standard errors; a ramp that
    ended at the first noisy zero of a one-second slope read it 0.05 high at SE 0.004."""
    rng = np.random.default_rng(4242)
    for i in range(3):
        d_pos, d_neg = rng.uniform(0.45, 0.65, size=2)
        ratio = float(rng.uniform(0.5, 0.6))
        cfg = PlantConfig(K=float(rng.uniform(0.05, 0.08)), tau=float(rng.uniform(0.2, 0.6)),
                          delay=float(rng.uniform(0.1, 0.25)), d_pos=float(d_pos),
                          d_neg=float(d_neg), d_stop_pos=ratio * float(d_pos),
                          d_stop_neg=ratio * float(d_neg),
                          noise_sigma=float(rng.uniform(0.005, 0.009)))
        db, _ = pipeline.identify_standstill_offline(cfg, seed=i)
        assert db.hysteresis, i
        for side, truth in (("pos", cfg.stop_pos), ("neg", cfg.stop_neg)):
            d = getattr(db.stop, f"d_{side}")
            se = db.standard_error(f"stop_{side}")
            assert abs(d - truth) <= 3 * se + 0.002, (i, side, d, truth, se)
