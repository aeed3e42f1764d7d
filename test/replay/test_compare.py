"""Comparison of replayed and recorded tunings (pure Python, no rclpy)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, example, given, strategies as st

from steertune_ros.core.deadband import Deadband
from steertune_ros.core.pipeline import DeadbandResult, PlantResult, tune
from steertune_ros.replay.compare import (TOLERANCES, Tolerance, compare_data,
                                          compare_summaries, parse_tolerance)

SUMMARY = {"rule": "delay_aware",
           "deadband": {"d_pos": 0.54, "d_neg": 0.53, "delay_shift_samples": 29},
           "plant": {"K": 0.148, "tau": 0.113, "theta": 0.176},
           "controller": {"order": 1, "b0": 0.148, "omega_cl": 2.0, "k_eso": 5.0,
                          "half_gain": True, "input_delay": 18, "g": 0.1}}


def _with(path, value):
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in SUMMARY.items()}
    *section, key = path.split(".")
    (out[section[0]] if section else out)[key] = value
    return out


def test_identical_summaries_pass_every_compared_value():
    devs = compare_summaries(SUMMARY, SUMMARY)
    assert devs and all(d.ok for d in devs)
    names = {d.name for d in devs}
    assert {"plant.K", "plant.tau", "plant.theta", "controller.omega_cl", "rule"} <= names
    assert "deadband.d_stop_pos" not in names      # not in the recording: skipped


@pytest.mark.parametrize("path, value, ok", [
    ("plant.K", 0.148 * 1.009, True), ("plant.K", 0.148 * 1.011, False),
    ("plant.tau", 0.113 * 1.019, True), ("plant.tau", 0.113 * 0.979, False),
    ("plant.theta", 0.180, True), ("plant.theta", 0.182, False),
    ("deadband.d_pos", 0.5419, True), ("deadband.d_pos", 0.5421, False),
    ("controller.order", 2, False), ("controller.input_delay", 19, False),
    ("controller.half_gain", False, False), ("rule", "thesis", False),
])
def test_each_tolerance_is_where_it_says(path, value, ok):
    (dev,) = [d for d in compare_summaries(SUMMARY, _with(path, value)) if d.name == path]
    assert dev.ok is ok
    if not ok:
        assert dev.describe().startswith("MOVED")


def test_a_value_missing_from_the_replay_is_a_deviation():
    replayed = {k: v for k, v in SUMMARY.items() if k != "plant"}
    moved = [d for d in compare_summaries(SUMMARY, replayed) if not d.ok]
    assert {d.name for d in moved} == {"plant.K", "plant.tau", "plant.theta"}
    assert "missing" in moved[0].describe()


def test_describe_says_how_far_a_value_moved():
    (dev,) = [d for d in compare_summaries(SUMMARY, _with("controller.omega_cl", 2.2))
              if d.name == "controller.omega_cl"]
    text = dev.describe()
    assert "moved by +0.2" in text and "+10.00%" in text and "tolerance 1%" in text


def test_data_comparison_treats_matching_nans_as_equal_and_a_single_nan_as_moved():
    rec = np.array([[0.0, 0.3, 0.01, 1, 1, np.nan], [0.01, 0.31, 0.02, 1, 1, np.nan]])
    assert all(d.ok for d in compare_data("ramp", rec, rec.copy()))
    other = rec.copy()
    other[1, 5] = 0.5
    bad = [d for d in compare_data("ramp", rec, other) if not d.ok]
    assert [d.name for d in bad] == ["ramp.u_lti (max |diff|)"]
    other = rec.copy()
    other[0, 1] += 1e-6
    assert [d.name for d in compare_data("ramp", rec, other) if not d.ok] == \
        ["ramp.u_valve (max |diff|)"]


def test_data_of_another_length_or_missing_is_a_deviation():
    rec = np.zeros((3, 6))
    (dev,) = compare_data("step", rec, np.zeros((2, 6)))
    assert not dev.ok and dev.recorded == 3 and dev.replayed == 2
    (dev,) = compare_data("step", rec, None)
    assert not dev.ok


def test_parse_tolerance():
    assert parse_tolerance("plant.K=2%") == ("plant.K", Tolerance(rel=0.02))
    assert parse_tolerance("plant.theta=0.01") == ("plant.theta", Tolerance(abs=0.01))
    for bad in ("plant.K", "nope=1", "plant.K=x", "plant.K=-1", "plant.K=nan%", "plant.K=inf"):
        with pytest.raises(ValueError):
            parse_tolerance(bad)


def test_every_default_tolerance_is_finite_and_non_negative():
    for name, tol in TOLERANCES.items():
        assert math.isfinite(tol.abs) and math.isfinite(tol.rel), name
        assert tol.abs >= 0 and tol.rel >= 0, name


@given(st.floats(-1e6, 1e6), st.floats(0, 1), st.floats(0, 1))
@example(13.0, 0.0, 2.220446049250313e-16)   # a width of 1.6 ulp, where rounding can break symmetry
def test_tolerance_is_symmetric_around_the_recorded_value(old, a, r):
    tol = Tolerance(abs=a, rel=r)
    width = a + r * abs(old)
    # old + 0.999 width must be a float within the width: not so for widths of a few ulps of old
    # (old = 13, width 2.9e-15 rounds to old + 3.6e-15), where the test would check rounding
    assume(width == 0 or width >= 1e4 * math.ulp(old))
    assert tol.allows(old, old)
    assert tol.allows(old, old + 0.999 * width) and tol.allows(old, old - 0.999 * width)
    if width > 0:
        assert not tol.allows(old, old + 1.001 * width + 1e-9)


def test_replay_compares_every_controller_parameter_the_tuner_sets():
    """A controller value the tuner sets but replay does not compare could move unnoticed."""
    deadband = DeadbandResult(Deadband(0.4, 0.35, 1.0), Deadband(0.4, 0.35, 1.0),
                              se={k: 1e-4 for k in ("start_pos", "start_neg", "stop_pos",
                                                    "stop_neg")})
    plant = PlantResult(0.2, 0.1, 0.05, 1e-4, 1e-4, 1e-3,
                        side_gains={"pos": (0.16, 1e-4), "neg": (0.24, 1e-4)})
    params = tune(deadband, plant).controller_parameters()
    assert params["gain_scale_pos"] > 1.0      # the gains differ by direction: a scaled side
    compared = {name.split(".", 1)[1] for name in TOLERANCES if name.startswith("controller.")}
    assert set(params) <= compared, set(params) - compared
