"""Tests for steertune_ros.core.experiments (ramp 3.4.2.1 and step 3.6.1 state machines)."""

import math

import numpy as np
import pytest

from steertune_ros.core.deadband import Deadband
from steertune_ros.core.experiments import (RECORD_FIELDS, ExperimentError, Phase, RampConfig,
                                            RampExperiment, Record, SafetyConfig, Segment,
                                            StepConfig, StepExperiment, records_from_array,
                                            records_to_array)
from steertune_ros.core.pipeline import identify_plant
from steertune_ros.core.plant import PlantConfig, SteeringPlant

TS = 0.01
SIGMA = 0.002
FAST = dict(K=1.0, tau=0.1, d_pos=0.5, d_neg=0.5, noise_sigma=SIGMA)
THESIS = dict(K=0.145, tau=0.118, delay=0.17, d_pos=0.54, d_neg=0.54, noise_sigma=SIGMA)


def drive(experiment, plant, *, sign=1.0, max_samples=200_000, after=0):
    """Run `experiment` against `plant` one sample at a time, as the node does.

    The plant angle is fed as ``sign * measurement`` (sign -1 models a swapped sensor). After the
    experiment finished, `after` more samples are fed to check the command stays zero.

    Returns a dict of per-sample arrays: ``t``, ``y`` (fed angle), ``true`` and ``rate`` (plant
    state at the sample), ``u`` (returned command), ``phase`` (after the update), ``progress``.
    """
    log = {k: [] for k in ("t", "y", "true", "rate", "u", "phase", "progress")}
    y = plant.measure()
    left = None
    for k in range(max_samples):
        t = k * TS
        u = experiment.update(t, sign * y)
        for key, val in (("t", t), ("y", sign * y), ("true", sign * plant.angle),
                         ("rate", sign * plant.rate), ("u", u), ("phase", experiment.phase),
                         ("progress", experiment.progress())):
            log[key].append(val)
        if experiment.finished and left is None:
            left = after
        if left is not None:
            if left == 0:
                break
            left -= 1
        y = plant.step(u)
    out = {k: np.asarray(v) if k != "phase" else v for k, v in log.items()}
    return out


def make_plant(seed=3, **kw):
    return SteeringPlant(PlantConfig(seed=seed, **kw))


def transitions(log):
    """Return ``[(index, old_phase, new_phase)]`` of the phase changes in a log."""
    ph = log["phase"]
    return [(i, ph[i - 1], ph[i]) for i in range(1, len(ph)) if ph[i] is not ph[i - 1]]


def coast(rate, cfg):
    """Largest angle travel after the valve closes: lag plus delay plus one sample at `rate`."""
    return float(np.max(np.abs(rate))) * (cfg["tau"] + cfg.get("delay", 0.0) + 2 * TS)


# ------------------------------------------------------------------------------ config validation
BAD_RAMP = [
    ("start", math.nan), ("start", math.inf), ("start", -0.1), ("start", 1.5), ("start", "0.3"),
    ("start", None), ("start", True),
    ("slope", 0.0), ("slope", -0.01), ("slope", math.nan), ("slope", math.inf), ("slope", 2.0),
    ("slope", "fast"),
    ("u_end", 0.3), ("u_end", 0.2), ("u_end", 1.5), ("u_end", math.nan),
    ("motion_threshold", 0.0), ("motion_threshold", -0.01), ("motion_threshold", math.nan),
    ("active_travel", 0.0), ("active_travel", math.inf), ("active_travel", -1.0),
    ("rest_rate", 0.0), ("rest_rate", math.nan), ("rest_rate", -1.0),
    ("rest_window", 0.05), ("rest_window", math.nan), ("rest_window", -1.0),
]

BAD_STEP = [
    ("u_step", 0.0), ("u_step", -0.5), ("u_step", 1.5), ("u_step", math.nan), ("u_step", "big"),
    ("duration", 0.0), ("duration", -1.0), ("duration", math.inf),
    ("pre_time", -0.1), ("pre_time", math.nan),
    ("post_time", -0.1), ("post_time", math.nan),
    ("d_pos", -0.1), ("d_pos", 1.0), ("d_pos", math.nan), ("d_pos", math.inf),
    ("d_neg", -0.1), ("d_neg", 0.995), ("d_neg", None),
    ("travel_limit", 0.0), ("travel_limit", -0.1), ("travel_limit", math.nan),
    ("motion_threshold", 0.0), ("motion_threshold", math.inf),
    ("repeats", 0), ("repeats", 11), ("repeats", 2.0), ("repeats", True), ("repeats", None),
    ("u_step_low", 0.8), ("u_step_low", 0.9), ("u_step_low", -0.1), ("u_step_low", math.nan),
    ("wave", 1), ("wave", "yes"), ("wave", None),
    ("lag_rse", 0.0), ("lag_rse", 1.5), ("lag_rse", math.nan),
]

BAD_SAFETY = [
    ("angle_min", math.nan), ("angle_min", math.inf), ("angle_min", "low"),
    ("angle_max", math.nan), ("angle_max", -math.inf),
    ("margin", -0.1), ("margin", math.nan),
    ("max_duration", 0.0), ("max_duration", -5.0), ("max_duration", math.inf),
    ("settle_time", -1.0), ("settle_time", math.nan),
    ("standstill_rate", 0.0), ("standstill_rate", math.nan),
    ("standstill_timeout", 0.5), ("standstill_timeout", math.inf),  # 0.5 < settle_time = 1
    ("return_tol", 0.0), ("return_tol", -0.01),
    ("return_timeout", 0.0), ("return_timeout", math.nan),
    ("return_gain", 0.0), ("return_gain", -2.0),
    ("return_slope", 0.0), ("return_slope", math.inf),
    ("brake_time", -1.0), ("brake_time", math.nan),
]


@pytest.mark.parametrize("name, value", BAD_RAMP)
def test_ramp_config_rejects_bad_field(name, value):
    with pytest.raises(ExperimentError, match=name):
        RampExperiment(RampConfig(**{name: value}))


@pytest.mark.parametrize("name, value", BAD_STEP)
def test_step_config_rejects_bad_field(name, value):
    with pytest.raises(ExperimentError, match=name):
        StepExperiment(StepConfig(**{name: value}))


@pytest.mark.parametrize("name, value", BAD_SAFETY)
@pytest.mark.parametrize("kind", ["ramp", "step"])
def test_safety_config_rejects_bad_field(kind, name, value):
    safety = SafetyConfig(**{name: value})
    with pytest.raises(ExperimentError, match=name):
        if kind == "ramp":
            RampExperiment(RampConfig(safety=safety))
        else:
            StepExperiment(StepConfig(safety=safety))


@pytest.mark.parametrize("directions", [(), (2,), (1, 0), (1, -2), None, "ab", (0.5,)])
@pytest.mark.parametrize("cls, exp", [(RampConfig, RampExperiment), (StepConfig, StepExperiment)])
def test_config_rejects_bad_directions(cls, exp, directions):
    with pytest.raises(ExperimentError, match="directions"):
        exp(cls(directions=directions))


@pytest.mark.parametrize("amin, amax, margin", [(0.5, 0.6, 0.1), (-0.1, 0.1, 0.1),
                                                (0.5, -0.5, 0.0)])
def test_empty_angle_window_rejected(amin, amax, margin):
    with pytest.raises(ExperimentError, match="window"):
        RampExperiment(RampConfig(safety=SafetyConfig(angle_min=amin, angle_max=amax,
                                                      margin=margin)))


def test_boundary_values_accepted():
    # Closed bounds are accepted; numpy scalars count as numbers.
    RampExperiment(RampConfig(start=0, slope=1.0, u_end=1.0, directions=[-1], probe=False,
                              safety=SafetyConfig(margin=0.0, settle_time=0.0,
                                                  standstill_timeout=0.0, brake_time=0.0)))
    StepExperiment(StepConfig(u_step=np.float64(1.0), d_pos=0.99, d_neg=np.float32(0.0),
                              pre_time=0, post_time=0))


@pytest.mark.parametrize("name, value", [("directions", 1), ("directions", (1, 1)),
                                         ("directions", (True,)), ("safety", None),
                                         ("ramp_down", "no")])
def test_config_rejects_wrong_types(name, value):
    with pytest.raises(ExperimentError, match=name):
        RampExperiment(RampConfig(**{name: value}))


# ------------------------------------------------------------------------------ ramp on the plant
@pytest.fixture(scope="module")
def ramp_run():
    cfg = RampConfig()
    exp = RampExperiment(cfg)
    log = drive(exp, make_plant(**FAST), after=50)
    return exp, cfg, log


def test_ramp_records_one_up_and_down_segment_per_direction(ramp_run):
    exp, _, _ = ramp_run
    assert [(r.segment, r.direction) for r in exp.records] == [
        (Segment.RAMP_UP, 1), (Segment.RAMP_DOWN, 1), (Segment.RAMP_UP, -1),
        (Segment.RAMP_DOWN, -1)]
    for rec in exp.records:
        assert math.isnan(rec.u_lti)
        t, u, y = rec.arrays()
        assert len(rec) == t.size == u.size == y.size > 50
        np.testing.assert_allclose(np.diff(t), TS, rtol=1e-9)
        assert np.all(np.sign(u) == rec.direction)


def test_ramp_up_command_follows_start_plus_slope_t(ramp_run):
    exp, cfg, log = ramp_run
    for rec in exp.records:
        t, u, _ = rec.arrays()
        if rec.segment is Segment.RAMP_UP:
            # The ramp starts right after the settle phase, at the start command (lowered to
            # probe_backoff below the probe's onset).
            start = exp.ramp_starts[rec.direction]
            assert start == min(cfg.start, exp.probe_onsets[rec.direction] - cfg.probe_backoff)
            expected = rec.direction * (start + cfg.slope * (t - t[0]))
            np.testing.assert_allclose(u, expected, rtol=0, atol=1e-12)
            i0 = int(np.argmin(np.abs(log["t"] - t[0])))
            assert log["phase"][i0 - 1] is Phase.SETTLE and log["phase"][i0] is Phase.RAMP_UP
        else:
            slope = np.diff(u) / np.diff(t)
            np.testing.assert_allclose(slope, -rec.direction * cfg.slope, rtol=1e-9)
    # The commands handed out while ramping up are the recorded ones.
    for i, ph in enumerate(log["phase"]):
        if ph is Phase.RAMP_UP:
            rec = next(r for r in exp.records if r.segment is Segment.RAMP_UP
                       and r.t[0] <= log["t"][i] <= r.t[-1])
            assert log["u"][i] == rec.u_valve[rec.t.index(log["t"][i])]
    probes = [log["t"][i] for i, old, new in transitions(log) if new is Phase.PROBE]
    # the first standstill lasts settle_time, or as much longer as the noise needs
    assert len(probes) == 2 and cfg.safety.settle_time <= probes[0] < cfg.safety.settle_time + 0.1


def test_ramp_detects_start_near_deadband(ramp_run):
    exp, cfg, _ = ramp_run
    for rec in exp.records[::2]:
        t, u, y = rec.arrays()
        # Before the valve passes the true deadband (0.5) the angle stays within the noise.
        flat = np.abs(u) < FAST["d_pos"]
        assert flat.sum() > 1000
        assert np.all(np.abs(y[flat] - np.mean(y[flat])) < 5 * SIGMA)
        # Motion past the threshold plus active travel turned the ramp down.
        assert rec.direction * (y[-1] - y[0]) > cfg.motion_threshold + cfg.active_travel - 6 * SIGMA


def test_ramp_never_exceeds_u_end_and_stays_in_window(ramp_run):
    exp, cfg, log = ramp_run
    ramp = np.array([ph in (Phase.RAMP_UP, Phase.RAMP_DOWN) for ph in log["phase"]])
    assert np.max(np.abs(log["u"][ramp])) <= cfg.u_end and np.max(np.abs(log["u"])) <= 1.0
    low, high = cfg.safety.window
    bound = coast(log["rate"], FAST) + 4 * SIGMA
    assert low - bound <= np.min(log["true"]) and np.max(log["true"]) <= high + bound


def test_ramp_turns_down_at_u_end_when_travel_is_not_reached():
    # Motion starts at 0.5 but 0.08 rad of travel needs far more than 0.52 of V_max.
    cfg = RampConfig(u_end=0.52, slope=0.02, probe=False)
    exp = RampExperiment(cfg)
    log = drive(exp, make_plant(**FAST))
    assert exp.done, exp.reason
    # u_end bounds the ramp; the return drives with its own base + proportional command.
    ramp = np.array([ph in (Phase.RAMP_UP, Phase.RAMP_DOWN) for ph in log["phase"]])
    assert np.max(np.abs(log["u"][ramp])) <= cfg.u_end + 1e-12
    assert np.max(np.abs(log["u"])) <= 1.0
    up = [r for r in exp.records if r.segment is Segment.RAMP_UP]
    for rec in up:
        assert max(abs(v) for v in rec.u_valve) == pytest.approx(cfg.u_end, abs=cfg.slope * TS)


def test_ramp_finishes_done_with_full_progress(ramp_run):
    exp, _, log = ramp_run
    assert exp.phase is Phase.DONE and exp.done and exp.finished and exp.reason == ""
    assert exp.progress() == 1.0 and exp.direction == 0
    p = log["progress"]
    assert np.all(np.diff(p) >= 0) and p[0] < 0.1 and np.all((0 <= p) & (p <= 1))
    assert np.all(p[:-51] < 1.0)
    assert exp.warnings == []


def test_ramp_returns_to_start_angle_after_each_direction(ramp_run):
    exp, cfg, log = ramp_run
    s = cfg.safety
    # The start angle is the baseline of the first settle phase (mean of its samples).
    home = exp._home
    assert home == pytest.approx(np.mean(log["y"][:int(s.settle_time / TS) + 1]), abs=SIGMA / 5)
    ends = [i for i, old, new in transitions(log) if old is Phase.RETURN]
    assert len(ends) == 2 and log["phase"][ends[-1]] is Phase.DONE
    for i in ends:
        assert abs(log["y"][i] - home) <= s.return_tol
    # After the valve closes the plant coasts for about lag + delay; the next settle phase (or
    # the time after DONE) shows where it came to rest.
    allowance = coast(log["rate"][ends], FAST) + 4 * SIGMA
    nxt = [i for i, old, new in transitions(log) if new is Phase.RAMP_UP][1]
    assert abs(log["true"][nxt] - home) <= s.return_tol + allowance
    assert abs(log["true"][-1] - home) <= s.return_tol + allowance


def test_ramp_valve_is_zero_after_finishing(ramp_run):
    exp, _, log = ramp_run
    done = log["phase"].index(Phase.DONE)
    assert np.all(log["u"][done:] == 0.0) and len(log["u"]) - done == 51
    assert all(ph is Phase.DONE for ph in log["phase"][done:])
    assert exp.command == 0.0
    assert exp.update(1e6, 0.3) == 0.0 and exp.phase is Phase.DONE
    exp.abort("late")  # aborting a finished experiment changes nothing
    assert exp.phase is Phase.DONE and exp.reason == ""


@pytest.mark.parametrize("plant_cfg", [FAST, THESIS], ids=["fast", "thesis_delay"])
def test_ramp_window_edge_respected(plant_cfg):
    safety = SafetyConfig(angle_min=-0.3, angle_max=0.3, margin=0.1)
    cfg = RampConfig(active_travel=0.5, safety=safety)  # the window ends the ramp, not travel
    exp = RampExperiment(cfg)
    log = drive(exp, make_plant(**plant_cfg))
    assert exp.done, exp.reason
    assert [r.segment for r in exp.records] == [Segment.RAMP_UP, Segment.RAMP_UP]
    low, high = safety.window
    # No command pushes further out once the measured angle is at the edge.
    y, u = log["y"], log["u"]
    assert np.all(u[y >= high] <= 0.0) and np.all(u[y <= low] >= 0.0)
    bound = coast(log["rate"], plant_cfg) + 4 * SIGMA
    assert np.max(log["true"]) <= high + bound and np.min(log["true"]) >= low - bound
    assert np.max(log["true"]) > high - 4 * SIGMA  # the edge was actually reached


# a slow, noisy vehicle whose valve holds on far below its start current: its rate near the stop
# is below `rest_rate` several hundredths of V_max above it, and a one-second slope over noise
# of this size reads zero long before
SLOW_DEEP_HYSTERESIS = dict(K=0.06, K_neg=0.066, tau=0.4, delay=0.2, d_pos=0.6, d_neg=0.62,
                            d_stop_pos=0.33, d_stop_neg=0.34, noise_sigma=0.008)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_ramp_down_passes_the_stop_current_of_a_slow_noisy_vehicle(seed):
    exp = RampExperiment(RampConfig())
    plant = make_plant(seed=seed, **SLOW_DEEP_HYSTERESIS)
    drive(exp, plant)
    assert exp.done, exp.reason
    downs = {r.direction: r for r in exp.records if r.segment is Segment.RAMP_DOWN}
    assert set(downs) == {1, -1}
    for sign, stop in ((1, plant.config.d_stop_pos), (-1, plant.config.d_stop_neg)):
        _, u, _ = downs[sign].arrays()
        # A-pos needs the flat part below the stop: at least a rest window of ramp past it
        assert np.min(np.abs(u)) <= stop - RampConfig().slope * RampConfig().rest_window


def test_ramp_record_at_window_edge_holds_the_command_sent():
    safety = SafetyConfig(angle_min=-0.3, angle_max=0.3, margin=0.1)
    exp = RampExperiment(RampConfig(active_travel=0.5, safety=safety))
    log = drive(exp, make_plant(**FAST))
    sent = dict(zip(np.round(log["t"], 6), log["u"]))
    for rec in exp.records:
        for t, u in zip(rec.t, rec.u_valve):
            assert u == sent[round(t, 6)], f"recorded {u} at t={t}, sent {sent[round(t, 6)]}"


def test_ramp_record_at_turn_down_holds_the_command_sent(ramp_run):
    exp, _, log = ramp_run
    sent = dict(zip(np.round(log["t"], 6), log["u"]))
    for rec in exp.records:
        for t, u in zip(rec.t, rec.u_valve):
            assert u == sent[round(t, 6)], f"recorded {u} at t={t}, sent {sent[round(t, 6)]}"


# ------------------------------------------------------------------------------------ aborts
def assert_aborted(exp, text, t_next):
    assert exp.phase is Phase.ABORTED and exp.finished and not exp.done
    assert text in exp.reason, exp.reason
    reason = exp.reason
    for k in range(5):
        assert exp.update(t_next + k * TS, 0.0) == 0.0
    assert exp.command == 0.0 and exp.reason == reason and exp.direction == 0


def run_until_ramping(exp, plant, u_min=0.35):
    """Drive until the ramp command exceeds `u_min`; return next time, measurement, last time."""
    y = plant.measure()
    for k in range(100_000):
        u = exp.update(k * TS, y)
        y = plant.step(u)
        if exp.phase is Phase.RAMP_UP and abs(u) > u_min:
            return (k + 1) * TS, y, k * TS
    raise AssertionError("ramp never reached u_min")


@pytest.mark.parametrize("bad, text", [(math.nan, "non-finite angle"),
                                       (math.inf, "non-finite angle"),
                                       (-math.inf, "non-finite angle"),
                                       (0.75, "mechanical range"), (-0.71, "mechanical range")])
def test_abort_on_bad_angle_mid_ramp(bad, text):
    exp = RampExperiment()
    t, _, _ = run_until_ramping(exp, make_plant(**FAST))
    assert abs(exp.command) > 0.35
    assert exp.update(t, bad) == 0.0
    assert_aborted(exp, text, t + TS)


def test_jump_limit_is_sized_by_the_measured_noise():
    """Noise of 0.01 rad: two samples differ by more than the 0.05 rad margin about once in
    2000 pairs, so a fixed margin would abort a long experiment as a sensor fault; the limit
    grows with the noise measured at standstill, and a real jump still aborts."""
    noisy = dict(FAST, noise_sigma=0.01)
    exp = RampExperiment()
    t, y, _ = run_until_ramping(exp, make_plant(**noisy))
    limit = exp._jump_limit(TS)
    assert limit > 5.5 * math.sqrt(2.0) * 0.009 > exp._safety.jump_margin
    assert exp.update(t, y + 0.5 * limit) != 0.0 and not exp.finished
    assert exp.update(t + TS, y + 0.5 * limit + 1.05 * limit) == 0.0
    assert_aborted(exp, "implausible angle jump", t + 2 * TS)
    quiet = RampExperiment()
    run_until_ramping(quiet, make_plant(**FAST))
    assert quiet._jump_limit(TS) == pytest.approx(quiet._safety.max_rate * TS
                                                  + quiet._safety.jump_margin)


@pytest.mark.parametrize("bad_t, text", [(math.nan, "non-finite sample time"),
                                         (math.inf, "non-finite sample time"),
                                         ("1.0", "non-finite sample time"),
                                         (None, "non-finite sample time")])
def test_abort_on_bad_time(bad_t, text):
    exp = RampExperiment()
    t, y, _ = run_until_ramping(exp, make_plant(**FAST))
    assert exp.update(bad_t, y) == 0.0
    assert_aborted(exp, text, t + TS)


@pytest.mark.parametrize("dt", [-TS, 0.0, -100.0])
def test_abort_when_time_goes_backwards(dt):
    exp = RampExperiment()
    t, y, t_last = run_until_ramping(exp, make_plant(**FAST))
    assert exp.update(t_last + dt, y) == 0.0
    assert_aborted(exp, "went backwards", t + 1.0)


@pytest.mark.parametrize("t, angle", [(np.int64(0), 0.0), (np.float32(0.0), 0.0),
                                      (0.0, "0.1"), (0.0, None)])
def test_update_handles_numpy_time_and_rejects_non_numeric_angle(t, angle):
    exp = RampExperiment()
    if isinstance(angle, float):
        assert exp.update(t, angle) == 0.0 and exp.phase is Phase.SETTLE
    else:
        try:
            exp.update(t, angle)
        except ExperimentError:
            return
        assert exp.phase is Phase.ABORTED


def test_abort_when_not_at_standstill():
    s = SafetyConfig(standstill_timeout=3.0)
    exp = RampExperiment(RampConfig(safety=s))
    us = []
    for k in range(1000):
        us.append(exp.update(k * TS, 0.02 + 0.01 * k * TS))  # drifting at 0.01 rad/s
        if exp.finished:
            break
    assert np.all(np.asarray(us) == 0.0)
    assert k * TS == pytest.approx(s.standstill_timeout, abs=2 * TS)
    assert_aborted(exp, "not at standstill", (k + 1) * TS)
    assert "0.0100 rad/s" in exp.reason and exp.records == []


def test_slow_drift_below_standstill_rate_starts_the_ramp():
    exp = RampExperiment(RampConfig(probe=False))
    for k in range(int(1.5 / TS)):
        u = exp.update(k * TS, 0.0005 * k * TS)  # 0.0005 rad/s < standstill_rate 0.002
    assert exp.phase is Phase.RAMP_UP
    assert u == pytest.approx(0.3 + RampConfig().slope * (1.5 - TS - 1.0))


@pytest.mark.parametrize("plant_kw, ramp_kw, text", [
    (dict(FAST, d_pos=0.95, d_neg=0.95), dict(u_end=0.9, slope=0.05), "reached 0.900"),
    (dict(FAST, K=1e-4), dict(slope=0.05), "reached 1.000"),
], ids=["deadband_above_u_end", "tiny_gain"])
def test_abort_no_motion(plant_kw, ramp_kw, text):
    cfg = RampConfig(**ramp_kw)
    exp = RampExperiment(cfg)
    log = drive(exp, make_plant(**plant_kw))
    assert_aborted(exp, "no motion", log["t"][-1] + TS)
    assert text in exp.reason and "+1" in exp.reason
    assert np.max(np.abs(log["u"])) <= cfg.u_end and log["u"][-1] == 0.0
    # It aborted the first time the probe would pass u_end.
    t_probe = next(log["t"][i] for i, _, new in transitions(log) if new is Phase.PROBE)
    t_end = t_probe + cfg.u_end / cfg.probe_slope
    assert log["t"][-1] == pytest.approx(t_end, abs=2 * TS)


def test_abort_when_angle_moves_against_the_command():
    exp = RampExperiment()
    log = drive(exp, make_plant(**FAST), sign=-1.0)  # swapped sensor sign
    assert_aborted(exp, "against the command", log["t"][-1] + TS)
    assert "+1" in exp.reason and "polarity" in exp.reason
    assert abs(log["y"][-1]) < 0.05  # caught within a few motion thresholds


def test_abort_on_time_limit():
    cfg = RampConfig(safety=SafetyConfig(max_duration=5.0))
    exp = RampExperiment(cfg)
    log = drive(exp, make_plant(**FAST))
    assert_aborted(exp, "time limit of 5.0 s", log["t"][-1] + TS)
    assert log["t"][-1] == pytest.approx(5.0 + TS, abs=1e-9) and log["u"][-1] == 0.0
    assert abs(log["u"][-2]) > 0.3


def test_external_abort():
    exp = RampExperiment()
    t, _, _ = run_until_ramping(exp, make_plant(**FAST))
    assert exp.abort("operator stop") == 0.0
    assert_aborted(exp, "operator stop", t)
    exp.abort("second")  # the first reason is kept
    assert exp.reason == "operator stop"


# ---------------------------------------------------------------------------------------- step
ASYM = dict(K=1.0, tau=0.1, d_pos=0.45, d_neg=0.35, noise_sigma=SIGMA)


@pytest.fixture(scope="module")
def step_run():
    cfg = StepConfig(d_pos=0.45, d_neg=0.35)
    exp = StepExperiment(cfg)
    log = drive(exp, make_plant(**ASYM), after=20)
    return exp, cfg, log


def test_step_valve_is_ideal_inverse(step_run):
    exp, cfg, log = step_run
    assert exp.done, exp.reason
    inv = Deadband(0.45, 0.35, 1.0)
    for u_step in (cfg.u_step, cfg.u_step_low):
        for direction, d in ((1, 0.45), (-1, 0.35)):
            expected = direction * (d + u_step * (1.0 - d))
            assert exp.valve_for(direction, u_step) == pytest.approx(expected, abs=1e-15)
            assert exp.valve_for(direction, u_step) == pytest.approx(
                inv.ideal_inverse(direction * u_step))
    # repeats = 4: the directions in turn, four times, the first at the low amplitude
    assert exp.amplitudes() == [0.4] * 2 + [0.8] * 6
    assert [(r.segment, r.direction, r.u_lti) for r in exp.records] == [
        (Segment.STEP, 1, 0.4), (Segment.STEP, -1, -0.4)] + [
        (Segment.STEP, 1, 0.8), (Segment.STEP, -1, -0.8)] * 3
    for rec in exp.records:
        t, u, _ = rec.arrays()
        close = rec.close_time()
        on = (t > 0) & (t < close)
        np.testing.assert_array_equal(u[on], exp.valve_for(rec.direction, abs(rec.u_lti)))
        # The hold after the close ends the record: zero command, at least post_time long,
        # one sample per period with no gap.
        coast = t >= close
        assert np.all(u[coast] == 0.0) and t[-1] - close >= cfg.post_time - 1e-9
        np.testing.assert_allclose(np.diff(t[t > 0]), np.median(np.diff(t)), atol=1e-9)
    # Outside the returns every command sent is 0 or one of the four valve values.
    sent = [u for u, ph in zip(log["u"], log["phase"]) if ph is not Phase.RETURN]
    assert set(sent) == {0.0} | {exp.valve_for(d, a) for d in (1, -1)
                                 for a in (cfg.u_step, cfg.u_step_low)}


@pytest.mark.parametrize("repeats, low, expected", [
    (4, 0.4, [0.4, 0.8, 0.8, 0.8]), (2, 0.3, [0.3, 0.8]), (1, 0.4, [0.8]),
    (3, 0.0, [0.8, 0.8, 0.8])])
def test_step_amplitude_schedule(repeats, low, expected):
    exp = StepExperiment(StepConfig(directions=(1,), repeats=repeats, u_step_low=low))
    assert exp.amplitudes() == expected


def test_step_low_amplitude_lasts_for_the_same_travel():
    """K = 0.1 keeps every step inside the travel limit: each lasts duration * u_step / u."""
    cfg = StepConfig(directions=(1,), repeats=2, repeats_max=2, d_pos=0.45, d_neg=0.35)
    exp = StepExperiment(cfg)
    drive(exp, make_plant(**dict(ASYM, K=0.1)))
    assert exp.done, exp.reason
    closes = [rec.close_time() for rec in exp.records]
    assert closes == pytest.approx([cfg.duration * 0.8 / 0.4, cfg.duration])


def test_step_repeats_start_each_step_from_the_start_angle(step_run):
    exp, cfg, log = step_run
    home = log["y"][0]
    starts = [np.mean(rec.arrays()[2][rec.arrays()[0] <= 0]) for rec in exp.records]
    assert len(starts) == 2 * cfg.repeats
    # every step, the repeats too, begins back at the start angle (within the return tolerance)
    assert np.all(np.abs(np.array(starts) - home) < cfg.safety.return_tol + 4 * SIGMA)


@pytest.mark.parametrize("repeats", [1, 2])
def test_step_repeats_count(repeats):
    cfg = StepConfig(d_pos=0.45, d_neg=0.35, repeats=repeats, repeats_max=repeats,
                     wave=False)
    exp = StepExperiment(cfg)
    drive(exp, make_plant(**ASYM))
    assert exp.done, exp.reason
    assert [r.direction for r in exp.records] == [1, -1] * repeats


def test_step_pre_onset_samples(step_run):
    exp, cfg, _ = step_run
    n_pre = int(round(cfg.pre_time / TS)) + 1
    for rec in exp.records:
        t, u, y = rec.arrays()
        pre = t <= 0
        assert pre.sum() == n_pre and np.all(pre[:n_pre])
        np.testing.assert_allclose(t[:n_pre], np.arange(-n_pre + 1, 1) * TS, atol=1e-9)
        assert np.all(u[pre] == 0.0)
        np.testing.assert_allclose(t[n_pre:], np.arange(1, t.size - n_pre + 1) * TS, atol=1e-9)
        # The angle before the onset is at rest.
        assert np.ptp(y[pre]) < 8 * SIGMA


def test_step_stops_at_travel_limit(step_run):
    exp, cfg, log = step_run
    onsets = [i for i, old, new in transitions(log) if new is Phase.STEP]
    holds = [i for i, old, new in transitions(log) if new is Phase.HOLD]
    assert len(holds) == len(onsets) == 2 * cfg.repeats
    for i0, i, rec in zip(onsets, holds, exp.records):
        t, _, y = rec.arrays()
        y0 = np.mean(y[t <= 0])
        close = rec.close_time()
        on = t < close
        assert np.all(rec.direction * (y[on] - y0) < cfg.travel_limit) and close < cfg.duration
        if abs(rec.u_lti) < cfg.u_step:
            # the first step of a direction closes early: its coast is still unknown (the
            # prior brake_time of 1 s at its rate would pass the window)
            continue
        # The sample after the last one with the valve open reached the limit and began the
        # zero hold; the record goes on with it (the coast).
        assert log["t"][i] - log["t"][i0] == pytest.approx(close) == t[on][-1] + TS
        assert rec.direction * (log["y"][i] - y0) >= cfg.travel_limit
        assert y[np.flatnonzero(~on)[0]] == log["y"][i]
        assert log["u"][i] == 0.0
        n_hold = int(round(cfg.post_time / TS))
        assert np.all(log["u"][i:i + n_hold] == 0.0)
        assert log["phase"][i + n_hold] in (Phase.HOLD, Phase.RETURN)


def test_step_stops_at_duration():
    cfg = StepConfig(d_pos=0.45, d_neg=0.35)
    exp = StepExperiment(cfg)
    drive(exp, make_plant(**dict(ASYM, K=0.1)))  # 0.1*0.8*2.5 = 0.2 rad < travel_limit 0.3
    assert exp.done, exp.reason
    for rec in (r for r in exp.records if r.segment is Segment.STEP):
        t, _, y = rec.arrays()
        close = rec.close_time()
        assert close == pytest.approx(cfg.duration * cfg.u_step / abs(rec.u_lti))
        assert rec.direction * (y[t < close][-1] - y[0]) < cfg.travel_limit


def test_step_no_motion_abort_on_dead_plant():
    exp = StepExperiment(StepConfig(d_pos=0.45, d_neg=0.35))
    log = drive(exp, make_plant(**dict(ASYM, d_pos=0.95, d_neg=0.95)))
    assert_aborted(exp, "no motion", log["t"][-1] + TS)
    # the first step runs at u_step_low, for duration * u_step / u_step_low = 5 s
    assert "direction +1" in exp.reason and "in 5 s" in exp.reason
    t_step = next(log["t"][i] for i, _, new in transitions(log) if new is Phase.STEP)
    assert log["t"][-1] == pytest.approx(t_step + 5.0, abs=1e-9)


def test_step_window_edge_respected():
    safety = SafetyConfig(angle_min=-0.3, angle_max=0.3, margin=0.1)
    cfg = StepConfig(d_pos=0.45, d_neg=0.35, travel_limit=0.5, safety=safety)
    exp = StepExperiment(cfg)
    log = drive(exp, make_plant(**ASYM))
    assert exp.done, exp.reason
    low, high = safety.window
    for rec in exp.records:
        y = np.asarray(rec.angle)
        assert np.all(low < y) and np.all(y < high)  # recorded samples are inside
    # the steps close where their coast would reach the window edge
    bound = coast(log["rate"], ASYM) + 4 * SIGMA
    assert np.max(log["true"]) <= high + bound and np.min(log["true"]) >= low - bound
    y, u = log["y"], log["u"]
    assert np.all(u[y >= high] <= 0.0) and np.all(u[y <= low] >= 0.0)


def test_step_finishes_and_returns(step_run):
    exp, cfg, log = step_run
    assert exp.progress() == 1.0 and np.all(np.diff(log["progress"]) >= 0)
    ends = [i for i, old, new in transitions(log) if old is Phase.RETURN]
    assert len(ends) == 2 * cfg.repeats
    home = log["y"][0]  # the step returns to the first angle it saw
    for i in ends:
        assert abs(log["y"][i] - home) <= cfg.safety.return_tol
    assert abs(log["true"][-1] - home) <= cfg.safety.return_tol + coast(log["rate"][ends], ASYM) \
        + 4 * SIGMA
    assert np.all(log["u"][log["phase"].index(Phase.DONE):] == 0.0)


# --------------------------------------------------------------------------------- data arrays
def test_records_round_trip_exact(ramp_run, step_run):
    records = ramp_run[0].records + step_run[0].records
    data = records_to_array(records)
    assert data.shape == (sum(len(r) for r in records), len(RECORD_FIELDS))
    assert RECORD_FIELDS == ("t", "u_valve", "angle", "segment", "direction", "u_lti")
    back = records_from_array(data)
    assert len(back) == len(records)
    for a, b in zip(records, back):
        assert (a.segment, a.direction) == (b.segment, b.direction)
        assert isinstance(b.segment, Segment)
        np.testing.assert_array_equal(a.u_lti, b.u_lti)  # NaN == NaN for ramps
        for x, y in zip(a.arrays(), b.arrays()):
            np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(records_to_array(back), data)


def test_records_empty():
    data = records_to_array([])
    assert data.shape == (0, 6)
    assert records_from_array(data) == []


def good_array():
    rec = Record(Segment.STEP, -1, -0.8)
    for k in range(5):
        rec.append(k * TS, -0.9, -0.01 * k)
    return records_to_array([rec])


@pytest.mark.parametrize("mutate, text", [
    (lambda a: a[:, :5], "shape"),
    (lambda a: a[:, 0], "shape"),
    (lambda a: a[None], "shape"),
    (lambda a: np.c_[a, a[:, :1]], "shape"),
    (lambda a: a.__setitem__((2, 0), np.nan) or a, "non-finite"),
    (lambda a: a.__setitem__((2, 1), np.inf) or a, "non-finite"),
    (lambda a: a.__setitem__((2, 2), np.nan) or a, "non-finite"),
    (lambda a: a.__setitem__((2, 3), np.nan) or a, "non-finite"),
    (lambda a: a.__setitem__((2, 4), np.nan) or a, "non-finite"),
    (lambda a: a.__setitem__((0, 3), 7.0) or a, "unknown segment code 7"),
    (lambda a: a.__setitem__((3, 3), -1.0) or a, "unknown segment code -1"),
    (lambda a: a.__setitem__((0, 4), 0.0) or a, "direction"),
    (lambda a: a.__setitem__((4, 4), 2.0) or a, "direction"),
])
def test_records_from_bad_array(mutate, text):
    with pytest.raises(ExperimentError, match=text):
        records_from_array(mutate(good_array()))


def test_records_from_array_allows_nan_u_lti():
    data = good_array()
    data[:, 5] = np.nan
    (rec,) = records_from_array(data)
    assert math.isnan(rec.u_lti) and len(rec) == 5


def test_records_of_the_same_kind_back_to_back_stay_apart():
    # one direction, three repeats: three step records of the same kind in a row
    exp = StepExperiment(StepConfig(directions=(1,), repeats=3, d_pos=0.45, d_neg=0.35))
    drive(exp, make_plant(**ASYM))
    assert exp.done and len(exp.records) == 3
    back = records_from_array(records_to_array(exp.records))
    assert len(back) == 3
    for rec, orig in zip(back, exp.records):
        for a, b in zip(rec.arrays(), orig.arrays()):
            assert np.array_equal(a, b)


# -------------------------------------------------------------------------------- determinism
@pytest.mark.parametrize("kind", ["ramp", "step"])
def test_same_seed_same_records(kind):
    def run(seed):
        exp = RampExperiment(RampConfig(slope=0.03)) if kind == "ramp" else \
            StepExperiment(StepConfig(d_pos=0.5, d_neg=0.5))
        drive(exp, make_plant(seed=seed, **FAST))
        assert exp.done, exp.reason
        return records_to_array(exp.records)

    a, b, c = run(11), run(11), run(12)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_a_slow_vehicle_coasts_no_step_or_return_past_the_window():
    """A 1.4 s lag, a hysteresis that keeps the valve open past the deadband, and more gain
    to the left: the first step to the left, judged by the prior brake time, coasted into the
    mechanical range, and each return overshot the start angle by its coast. The coast the
    steps to the right showed now bounds the first step to the left and every return."""
    cfg = dict(K=0.35, K_neg=0.45, tau=1.4, delay=0.2, d_pos=0.5, d_neg=0.55, d_stop_pos=0.35,
               d_stop_neg=0.4, noise_sigma=0.001)
    exp = StepExperiment(StepConfig(d_pos=0.5, d_neg=0.55))
    log = drive(exp, make_plant(**cfg))
    assert exp.done, exp.reason
    low, high = exp.config.safety.window
    assert low - 0.05 <= log["true"].min() and log["true"].max() <= high + 0.05
    # every step starts near the start angle: no return overshot it by a coast
    onsets = [i for i, old, new in transitions(log) if new is Phase.STEP]
    assert len(onsets) == 8
    assert np.all(np.abs(log["true"][onsets]) <= 0.05), log["true"][onsets]


NOISY = dict(K=0.08, tau=0.3, delay=0.12, d_pos=0.3, d_neg=0.3, noise_sigma=0.005)


def test_step_rounds_are_added_until_the_predicted_delay_error_is_reached():
    """A small gain on a noisy sensor: the first rounds leave the delay's standard error
    above `delay_se`; rounds follow until the steps predict it, and the fit of them gets
    there (the prediction is the fit's own bound)."""
    cfg = StepConfig(d_pos=0.3, d_neg=0.3, repeats=2, delay_se=0.012, wave=False)
    exp = StepExperiment(cfg)
    drive(exp, make_plant(**NOISY))
    assert exp.done and not exp.warnings, (exp.reason, exp.warnings)
    rounds = len(exp.records) // 2
    assert [r.direction for r in exp.records] == [1, -1] * rounds
    assert cfg.repeats < rounds < cfg.repeats_max
    assert [abs(r.u_lti) for r in exp.records[2:]] == [cfg.u_step] * (2 * rounds - 2)
    assert exp.predicted_delay_se() <= cfg.delay_se
    fit = identify_plant(exp.records)
    assert fit.theta_se <= 1.25 * cfg.delay_se
    assert abs(fit.theta - NOISY["delay"]) < 3 * fit.theta_se


def test_step_rounds_on_a_quiet_sensor_are_the_fewest():
    exp = StepExperiment(StepConfig(d_pos=0.3, d_neg=0.3, repeats=2))
    drive(exp, make_plant(**dict(NOISY, K=0.3, noise_sigma=0.0005)))
    assert exp.done and len(exp.records) == 4 and not exp.warnings
    assert 0 < exp.predicted_delay_se() < exp.config.delay_se


@pytest.mark.parametrize("limit, why", [
    (dict(repeats_max=3), "repeats_max = 3"),
    (dict(safety=SafetyConfig(max_duration=150.0)), "max_duration = 150 s leaves no time")])
def test_step_rounds_stop_at_their_bounds_and_say_so(limit, why):
    """A delay error out of reach: the rounds end at `repeats_max`, or where another would not
    end within `max_duration` (the experiment completes, it does not hit the limit)."""
    exp = StepExperiment(StepConfig(d_pos=0.3, d_neg=0.3, repeats=2, delay_se=0.002, wave=False,
                                    **limit))
    log = drive(exp, make_plant(**NOISY))
    assert exp.done, exp.reason
    assert log["t"][-1] < exp.config.safety.max_duration
    if "repeats_max" in limit:
        assert len(exp.records) == 6
    (warning,) = exp.warnings
    assert why in warning and "above delay_se = 2 ms" in warning


@pytest.mark.parametrize("bad, match", [
    (dict(repeats=4, repeats_max=3), "repeats_max must be an integer in"),
    (dict(repeats_max=11), "repeats_max must be an integer in"),
    (dict(repeats_max=2.0), "repeats_max must be an integer in"),
    (dict(delay_se=0.0), "delay_se"), (dict(delay_se=math.nan), "delay_se")])
def test_step_rounds_config_is_checked(bad, match):
    with pytest.raises(ExperimentError, match=match):
        StepExperiment(StepConfig(**bad))


# ---------------------------------------------------------------------------- the square wave
@pytest.fixture(scope="module")
def wave_run():
    """The noisy plant of the rounds tests with the default steps: four steps per direction
    leave the delay's error above `delay_se`, and the square wave follows them."""
    cfg = StepConfig(d_pos=0.3, d_neg=0.3)
    exp = StepExperiment(cfg)
    log = drive(exp, make_plant(**NOISY), after=50)
    return cfg, exp, log


def wave_samples(log):
    return np.array([p is Phase.WAVE for p in log["phase"]])


def test_the_square_wave_follows_the_fewest_steps(wave_run):
    cfg, exp, log = wave_run
    assert exp.done, exp.reason
    kinds = [r.segment for r in exp.records]
    assert kinds == [Segment.STEP] * (2 * cfg.repeats) + [Segment.WAVE]
    steps_end = max(i for i, p in enumerate(log["phase"]) if p is Phase.STEP)
    on = np.flatnonzero(wave_samples(log))
    assert on[0] > steps_end and Phase.SETTLE in log["phase"][steps_end:on[0]]
    assert log["t"][-1] < cfg.safety.max_duration


def test_the_square_wave_drives_u_step_either_way_within_the_travel_limit(wave_run):
    cfg, exp, log = wave_run
    on = wave_samples(log)
    u = log["u"][on]
    levels = {exp.valve_for(1, cfg.u_step), exp.valve_for(-1, cfg.u_step)}
    assert set(np.unique(u)) == levels
    home = exp._home
    assert np.max(np.abs(log["true"][on] - home)) < cfg.travel_limit
    # each reversal on the mean of the last samples past the threshold, one way then the other
    w = exp._wave
    flips = np.flatnonzero(np.diff(np.sign(u))) + 1
    assert len(flips) >= 2 * 4
    idx = np.flatnonzero(on)
    for k in flips:
        i = idx[k]
        mean = np.mean(log["y"][i - 2:i + 1])
        assert np.sign(u[k - 1]) * (mean - w.centre) >= w.threshold
    # the valve closes at the end and the vehicle is brought back
    end = idx[-1] + 1
    back = end + log["phase"][end:].index(Phase.RETURN)
    assert log["phase"][end] is Phase.HOLD and np.all(log["u"][end:back] == 0.0)
    assert log["u"][-1] == 0.0
    assert abs(log["true"][-1] - home) < cfg.safety.return_tol + 4 * NOISY["noise_sigma"]


def test_the_square_wave_record_is_what_was_sent(wave_run):
    _, exp, log = wave_run
    rec = exp.records[-1]
    t, u, y = rec.arrays()
    on = np.flatnonzero(wave_samples(log))
    onset = log["t"][on[0]]
    np.testing.assert_allclose(t[t >= 0][:on.size], log["t"][on] - onset, atol=1e-9)
    np.testing.assert_array_equal(u[t >= 0][:on.size], log["u"][on])
    np.testing.assert_array_equal(y[t >= 0][:on.size], log["y"][on])
    assert np.all(u[t < 0] == 0.0) and u[-1] == 0.0 and np.all(np.diff(t) > 0)
    assert records_from_array(records_to_array(exp.records))[-1] == rec


def test_the_square_wave_narrows_the_fit(wave_run):
    """The fit of the steps with the wave reaches `delay_se` where the steps alone (rounds
    to the time limit) did not, and the truth is within its errors."""
    cfg, exp, _ = wave_run
    fit = identify_plant(exp.records)
    assert any("square wave" in n for n in fit.notes)
    rounds = StepExperiment(StepConfig(d_pos=0.3, d_neg=0.3, wave=False))
    drive(rounds, make_plant(**NOISY))
    alone = identify_plant(rounds.records)
    assert fit.theta_se < 0.7 * alone.theta_se and fit.tau_se < 0.7 * alone.tau_se
    assert fit.theta_se <= 1.25 * cfg.delay_se
    assert abs(fit.theta - NOISY["delay"]) < 3 * fit.theta_se
    assert abs(fit.tau - NOISY["tau"]) < 3 * fit.tau_se


class OneWayDies:
    """A plant whose negative direction stops answering once the square wave has begun."""

    def __init__(self, plant, experiment):
        self.plant, self.exp = plant, experiment

    def __getattr__(self, name):
        return getattr(self.plant, name)

    def step(self, u):
        if self.exp.phase is Phase.WAVE and u < 0:
            u = 0.0
        return self.plant.step(u)


def test_a_direction_that_stops_answering_ends_the_wave():
    exp = StepExperiment(StepConfig(d_pos=0.3, d_neg=0.3))
    plant = make_plant(**NOISY)
    log = drive(exp, OneWayDies(plant, exp))
    assert exp.done, exp.reason
    assert any("half-period of the square wave in direction -1" in w for w in exp.warnings)
    on = wave_samples(log)
    assert np.max(np.abs(log["true"][on] - exp._home)) < exp.config.travel_limit


def test_no_wave_where_the_travel_limit_leaves_no_room():
    """A coast longer than the travel limit allows: rounds of steps instead, and a warning."""
    exp = StepExperiment(StepConfig(d_pos=0.3, d_neg=0.3, travel_limit=0.05, repeats=2,
                                    repeats_max=3))
    drive(exp, make_plant(**NOISY))
    assert exp.done, exp.reason
    assert all(r.segment is Segment.STEP for r in exp.records) and len(exp.records) == 6
    assert any("no room for the square wave" in w for w in exp.warnings)


@pytest.mark.parametrize("lag_rse", [1.0, 0.002])
def test_the_square_wave_runs_on_until_the_lag_is_known_too(lag_rse):
    """A loose lag target: the wave ends once the delay's is met; one out of reach: it runs to
    the reserve of `max_duration` and says which target it missed."""
    exp = StepExperiment(StepConfig(d_pos=0.3, d_neg=0.3, lag_rse=lag_rse))
    drive(exp, make_plant(**NOISY))
    assert exp.done, exp.reason
    lag_rse_now, delay_se_now = exp.predicted_errors()
    seconds = exp._wave.seconds
    if lag_rse == 1.0:
        assert delay_se_now <= exp.config.delay_se and not exp.warnings
        assert seconds < 0.5 * exp.config.safety.max_duration
    else:
        (warning,) = exp.warnings
        assert "above lag_rse = 0.2 %" in warning and "delay_se" not in warning
        assert lag_rse_now > lag_rse and delay_se_now < exp.config.delay_se
        assert seconds > 0.5 * exp.config.safety.max_duration
