"""End-to-end: `autotune` through the whole node stack against simulated vehicles.

Every run goes through real rclpy nodes on one executor pair, a python-can virtual bus, the DBC,
simulated time in lockstep and a real MCAP bag. Tolerances are a few standard errors of the
identification at the simulated noise (sigma = 0.002 rad), see test/core/test_pipeline.py. The
fast vehicle's run takes the default experiments (it must tune as its golden bag); the slow and
the delayed vehicle's runs take `QUICK_EXPERIMENTS` (a steeper ramp, two steps per direction),
which the same tolerances hold for.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from steertune_ros.autotune import Autotune, build_parser
from steertune_ros.bag.reader import BagReader
from steertune_ros.config_paths import config_file
from steertune_ros.core.tuning_rule import thesis_rule
from steertune_ros.core.tuning_search import SearchConfig
from steertune_ros.nodes.sim_vehicle import load_plant_config

from .conftest import GOLDEN_SEED, assert_tunes_as_recorded, quick_params_file

pytestmark = [pytest.mark.ros, pytest.mark.slow]

_RUNS = {}
FAST = ("sim_fast", "--seed", str(GOLDEN_SEED), "--validation-duration", "200")
"""The fast vehicle's run: the seed of its golden bag, with the 200 s thesis sweep the golden
bag leaves out."""


def autotune(tmp_path_factory, vehicle: str, *extra: str):
    """Run autotune once per argument set (module cache) and return (result, plant config)."""
    key = (vehicle, extra)
    if key not in _RUNS:
        out = tmp_path_factory.mktemp("runs")
        path = str(config_file(f"{vehicle}.yaml"))
        args = build_parser().parse_args(["--vehicle-config", path, "--output-dir", str(out),
                                          "--quiet", *extra])
        _RUNS[key] = (Autotune(args).run(), load_plant_config(path))
    return _RUNS[key]


def quick(tmp_path_factory) -> tuple:
    """The arguments that run `QUICK_EXPERIMENTS` (one params file for the whole session)."""
    path = quick_params_file(tmp_path_factory.getbasetemp())
    return ("--params-file", str(path))


def assert_search_configured(summary: dict) -> None:
    """The controller runs the search's choice: the rule's, or one it checked on 7 plants."""
    c, search, d = summary["controller"], summary["search"], summary["deadband"]
    if search["from_rule"]:
        assert {k: c[k] for k in search["rule"]} == search["rule"], search["reason"]
        assert search["deadband_scale"] == 1.0
    else:
        cfg = SearchConfig()
        m = cfg.robust_margin
        assert search["hfr"] <= m * cfg.hfr_max and search["saturation"] < m * cfg.saturation_max
        assert search["nrmse"] <= search["rule_nrmse"] or math.isnan(search["rule_nrmse"])
    assert c["deadband_pos"] == pytest.approx(search["deadband_scale"] * d["d_pos"])
    assert c["deadband_neg"] == pytest.approx(search["deadband_scale"] * d["d_neg"])


def test_fast_plant_order_1_meets_thesis_thresholds(tmp_path_factory):
    result, plant = autotune(tmp_path_factory, *FAST)
    assert result.ok, result.reason
    s = result.summary
    d = s["deadband"]
    # Low gain (K = 0.148) makes the ramp's onset flat: the breakpoint's spread is ~0.005 here.
    assert abs(d["d_pos"] - plant.d_pos) < 0.015 and abs(d["d_neg"] - plant.d_neg) < 0.015
    p = s["plant"]
    assert abs(p["K"] - plant.K) < 0.03 * plant.K
    assert abs(p["tau"] - plant.tau) < max(4 * p["tau_se"], 0.02)
    assert p["theta"] < 0.03
    c, rule = s["controller"], s["search"]["rule"]
    expected = thesis_rule(p["K"], p["tau"])
    assert rule["order"] == c["order"] == 1 and rule["b0"] == pytest.approx(p["K"])
    # The delay-aware rule on a (nearly) delay-free plant stays at the thesis's bandwidth.
    assert rule["omega_cl"] == pytest.approx(expected.omega_cl, rel=0.05)
    assert_search_configured(s)
    v = result.validation
    assert v["nrmse"] <= 0.5 and v["hfr"] <= 0.01, v
    assert v["saturation"] < 0.02
    params = yaml.safe_load(open(result.params_file))["controller"]["ros__parameters"]
    assert params == c


def test_slow_plant_order_2(tmp_path_factory):
    result, plant = autotune(tmp_path_factory, "sim_slow", "--validation-duration", "60",
                             *quick(tmp_path_factory))
    assert result.ok, result.reason
    p, c, v = result.summary["plant"], result.summary["controller"], result.validation
    assert abs(p["K"] - plant.K) < 0.05 * plant.K
    assert abs(p["tau"] - plant.tau) < 0.15 * plant.tau
    rule = result.summary["search"]["rule"]
    assert rule["order"] == c["order"] == 2 and rule["b0"] == pytest.approx(p["K"] / p["tau"])
    assert rule["omega_cl"] == pytest.approx(0.77 * p["tau"] ** 2 - 2.21 * p["tau"] + 3.23,
                                             rel=1e-9)
    assert_search_configured(result.summary)
    # The thesis gives up NRMSE on slow plants (Appendix C.2); we report it. Table 3.2 alone
    # misses HFR <= 0.01 here (about 0.02 with this project's sweep amplitude law, also
    # offline: docs/delay_aware_tuning.md); the tuning search keeps it.
    assert v["hfr"] <= 0.01, v
    assert math.isfinite(v["nrmse"]) and v["saturation"] < 0.02
    print(f"order-2 plant: NRMSE {v['nrmse']:.3f}, HFR {v['hfr']:.4f}")


def test_delayed_vehicle_delay_aware_tracks_where_thesis_rule_fails(tmp_path_factory):
    new, plant = autotune(tmp_path_factory, "sim_vehicle", "--validation-duration", "60",
                          *quick(tmp_path_factory))
    # the thesis's pipeline on the same experiments: Table 3.2 as it is, no search
    old, _ = autotune(tmp_path_factory, "sim_vehicle", "--validation-duration", "60",
                      "--rule", "thesis", "--no-search", *quick(tmp_path_factory))
    assert new.ok and old.ok, (new.reason, old.reason)
    p = new.summary["plant"]
    assert abs(p["theta"] - plant.delay) < 0.03
    assert abs(p["tau"] - plant.tau) < 0.3 * plant.tau
    d = new.summary["deadband"]
    assert abs(d["d_pos"] - plant.d_pos) < 0.01
    assert abs(d["d_stop_pos"] - plant.d_stop_pos) < 0.02      # hysteresis measured
    assert new.summary["controller"]["deadband_stop_pos"] < new.summary["controller"][
        "deadband_pos"]
    assert new.validation["hfr"] <= 0.01 and new.validation["saturation"] < 0.02, \
        new.validation
    # Thesis Chapter 4: the delay-blind rule saturates and chatters on the same vehicle.
    assert old.validation["saturation"] > 0.1 and old.validation["hfr"] > 0.1, old.validation
    assert new.validation["nrmse"] < old.validation["nrmse"]


def test_same_seed_same_tuning_as_the_recorded_run(tmp_path_factory):
    """The same vehicle and seed tune as the golden bag's run (to rounding), made without the
    sweep."""
    result, _ = autotune(tmp_path_factory, *FAST)
    assert_tunes_as_recorded(result.summary, "golden_fast")


def test_bag_holds_the_run(tmp_path_factory):
    result, _ = autotune(tmp_path_factory, *FAST)
    reader = BagReader(result.bag)
    counts = reader.message_counts
    for topic in ("/steering/angle", "/steering/valve_cmd", "/can/rx", "/can/tx",
                  "/ramp_experiment/data", "/step_experiment/data", "/tuner/summary",
                  "/controller/output", "/diagnostics"):
        assert counts.get(topic, 0) > 0, (topic, counts)
    assert counts["/can/rx"] >= counts["/steering/angle"] > 10000


def test_the_run_leaves_its_report(tmp_path_factory):
    """report.html beside the bag, from the bag alone: the sweep the controller scored."""
    from steertune_ros.report.data import load_report_data
    from steertune_ros.report.render import FIGURES, SECTIONS
    result, _ = autotune(tmp_path_factory, *FAST)
    assert result.report and Path(result.report) == Path(result.bag) / "report.html"
    page = Path(result.report).read_text()
    for section in SECTIONS:
        assert f'<section id="{section}">' in page
    # ramp, steps, sweep, search, latency
    assert page.count('src="data:image/png;base64,') == len(FIGURES) == 5
    data = load_report_data(result.bag)
    # every armed control step of the experiments and the 200 s sweep, in the bridge's histogram
    assert data.latency.total > result.validation["samples"]
    assert data.vehicle == f"simulated (sim_fast.yaml, seed {GOLDEN_SEED})"
    assert data.verdict.kind == ("validated" if result.validated else "not_validated")
    assert data.sweep.t.size == result.validation["samples"]
    assert data.sweep.t[-1] == pytest.approx(200.0, abs=0.05)
