"""End-to-end: `autotune` through the whole node stack on the multibody hydraulic vehicle V0.

The simulated vehicle is MuJoCo's bodies and the package's hydraulic circuit (thesis Appendix
A), not a model of the structure the pipeline identifies: the same nodes, bag and report as on
the synthetic plants, in lockstep on simulated time. The identification must agree with the
same pipeline run offline on the same vehicle, and with the thesis's Table 3.3 for V0.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from steertune_ros.autotune import Autotune, build_parser
from steertune_ros.bag.reader import BagReader
from steertune_ros.config_paths import config_file
from steertune_ros.core.pipeline import identify_offline
from steertune_ros.multibody.vehicle import TABLE_3_3, MultibodyVehicle
from steertune_ros.nodes.sim_vehicle import load_plant_config

from .conftest import GOLDEN_SEED, assert_tunes_as_recorded

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs")
    path = str(config_file("vehicles/v0.yaml"))
    args = build_parser().parse_args(["--vehicle-config", path, "--output-dir", str(out),
                                      "--seed", str(GOLDEN_SEED), "--validation-duration", "60",
                                      "--quiet"])
    return Autotune(args).run(), load_plant_config(path)


def test_v0_is_tuned_and_validated_through_the_node_stack(run):
    result, _ = run
    assert result.ok and result.validated, (result.reason, result.validation)
    v = result.validation
    assert v["nrmse"] <= 0.5 and v["hfr"] <= 0.01 and v["saturation"] < 0.02, v


def test_the_node_stack_identifies_v0_as_the_offline_pipeline_and_the_thesis_do(run):
    result, config = run
    s = result.summary
    offline = identify_offline(MultibodyVehicle(config), seed=GOLDEN_SEED)
    d_thesis, K_thesis = TABLE_3_3["V0"][:2]
    p, d = s["plant"], s["deadband"]
    for side in ("d_pos", "d_neg"):
        assert d[side] == pytest.approx(d_thesis, rel=0.1)
        assert d[side] == pytest.approx(getattr(offline.deadband.start, side), abs=0.005)
    assert p["K"] == pytest.approx(K_thesis, rel=0.1)
    assert p["K"] == pytest.approx(offline.plant.K, rel=0.01)
    # The spool's second-order lag reads as delay plus a short lag; their sum is well defined.
    lag = p["theta"] + p["tau"]
    assert lag == pytest.approx(offline.plant.theta + offline.plant.tau, abs=0.005)


def test_v0_tunes_as_its_recorded_run(run):
    """The same vehicle and seed tune as the golden bag's run (to rounding), made without the
    sweep."""
    result, _ = run
    assert_tunes_as_recorded(result.summary, "golden_multibody")


def test_the_bag_and_report_hold_the_run(run):
    from steertune_ros.report.data import load_report_data
    result, _ = run
    counts = BagReader(result.bag).message_counts
    for topic in ("/steering/angle", "/can/rx", "/can/tx", "/ramp_experiment/data",
                  "/step_experiment/data", "/tuner/summary", "/controller/output"):
        assert counts.get(topic, 0) > 0, (topic, counts)
    assert Path(result.report).is_file()
    data = load_report_data(result.bag)
    assert data.vehicle == f"simulated (v0.yaml, seed {GOLDEN_SEED})"
    assert data.verdict.kind == "validated"
