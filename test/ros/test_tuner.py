"""The tuner node against a live controller: a good fit is applied atomically and persisted; a
failed fit, a malformed message or a broken disk never overwrite the good tuning; a user
override racing the tuner leaves a consistent parameter set.

The experiment data is the golden fast-plant bag's (test/data/golden_fast). The tuner's
answers are waited for as long as it shows progress (`TunerRig.wait_tuner`), not for a fixed
wall time: its fits and search take longer on a busy computer.
"""

from __future__ import annotations

import os
import threading
from pathlib import Path

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray, String

from steertune_ros.core.experiments import records_from_array
from steertune_ros.nodes import tuner as tuner_module
from steertune_ros.nodes.controller import Controller
from steertune_ros.nodes.experiment_base import records_message
from steertune_ros.nodes.interfaces import (LATCHED_QOS, RAMP_DATA_TOPIC, STEP_DATA_TOPIC,
                                            TUNER_SUMMARY_TOPIC)
from steertune_ros.nodes.tuner import Tuner, write_params_file
from steertune_ros.replay.recording import load_recording
from steertune_ros.topics import TUNER_STATUS_TOPIC

from .conftest import wait_progressing

GOLDEN = Path(__file__).resolve().parents[1] / "data" / "golden_fast"
STALL_SECONDS = 60.0   # wall time without any tuner status or summary: the tuner hangs
TUNED_KEYS = ("order", "b0", "omega_cl", "k_eso", "half_gain", "input_delay", "deadband_pos",
              "deadband_neg", "g")


class TunerRig:
    def __init__(self, ros, params_file: Path):
        self.ros = ros
        self.recording = load_recording(GOLDEN)
        self.controller = ros.node(Controller)
        self.tuner = ros.node(Tuner, params={"params_file": str(params_file)})
        self.params_file = params_file
        n = ros.plain_node("tuner_test")
        self.node = n
        self.summaries = []
        self.statuses = []
        n.create_subscription(String, TUNER_SUMMARY_TOPIC,
                              lambda m: self.summaries.append(yaml.safe_load(m.data)),
                              LATCHED_QOS)
        n.create_subscription(DiagnosticStatus, TUNER_STATUS_TOPIC, self.statuses.append,
                              LATCHED_QOS)
        self.pubs = {RAMP_DATA_TOPIC: n.create_publisher(Float64MultiArray, RAMP_DATA_TOPIC,
                                                         LATCHED_QOS),
                     STEP_DATA_TOPIC: n.create_publisher(Float64MultiArray, STEP_DATA_TOPIC,
                                                         LATCHED_QOS)}
        self.set_client = n.create_client(SetParameters, "/controller/set_parameters")
        ros.spin(self.controller)
        ros.spin(self.tuner)
        ros.spin(n)
        ros.wait_for(lambda: all(p.get_subscription_count() >= 1 for p in self.pubs.values())
                     and self.summaries, "tuner topics to match")

    def wait_tuner(self, predicate, what: str):
        """Wait until `predicate` returns a truthy value (and return it) while the tuner keeps
        reporting (a status or a summary within `STALL_SECONDS` of the last)."""
        return wait_progressing(predicate, lambda: len(self.statuses) + len(self.summaries),
                                f"{what} (from the tuner)", STALL_SECONDS, check=self.ros.check)

    def data(self, name: str) -> np.ndarray:
        return self.recording.experiment(name).data.copy()

    def publish(self, topic: str, data: np.ndarray):
        """Publish experiment data and wait for the tuner's next summary."""
        return self.publish_raw(topic, records_message(records_from_array(data)))

    def publish_raw(self, topic: str, msg):
        """Publish a data message as given and wait for the tuner's next summary."""
        n = len(self.summaries)
        self.pubs[topic].publish(msg)
        return self.wait_tuner(lambda: len(self.summaries) > n and self.summaries[-1],
                               f"the tuner's answer to {topic}")

    def tune(self):
        assert self.publish(RAMP_DATA_TOPIC, self.data("ramp_experiment"))["status"] == "ok"
        self.publish(STEP_DATA_TOPIC, self.data("step_experiment"))
        return self.wait_tuner(lambda: self.summaries[-1]["status"] == "applied" and
                               self.summaries[-1], "the tuning to be applied")

    def controller_values(self) -> dict:
        return {k: self.controller.get_parameter(k).value for k in TUNED_KEYS}


@pytest.fixture
def rig(ros, tmp_path):
    return TunerRig(ros, tmp_path / "controller.yaml")


def test_good_fit_is_applied_and_persisted(rig):
    summary = rig.tune()
    applied = summary["controller"]
    assert rig.controller_values() == {k: applied[k] for k in TUNED_KEYS}
    persisted = yaml.safe_load(rig.params_file.read_text())["controller"]["ros__parameters"]
    assert {k: persisted[k] for k in TUNED_KEYS} == {k: applied[k] for k in TUNED_KEYS}
    # the ADRC takes them at the next sample boundary (bumpless retune)
    assert rig.controller._pending
    pending = rig.controller._controller_from({})[0]
    assert (pending.order, pending.b0, pending.omega_cl, pending.k_eso, pending.input_delay) \
        == tuple(applied[k] for k in ("order", "b0", "omega_cl", "k_eso", "input_delay"))


@pytest.mark.parametrize("fault", ["no_motion", "nan_angle", "wrong_layout", "fit_raises"])
def test_failed_fit_never_overwrites_the_good_tuning(rig, fault, monkeypatch):
    good = rig.tune()
    before = rig.controller_values()
    persisted = rig.params_file.read_bytes()
    mtime = rig.params_file.stat().st_mtime_ns
    step = rig.data("step_experiment")
    if fault == "no_motion":
        step[:, 2] = step[0, 2]                         # the angle never moved
        summary = rig.publish(STEP_DATA_TOPIC, step)
    elif fault == "nan_angle":
        msg = records_message(records_from_array(step))
        data = list(msg.data)
        data[(len(step) // 2) * step.shape[1] + 2] = float("nan")   # one angle sample
        msg.data = data
        summary = rig.publish_raw(STEP_DATA_TOPIC, msg)
    elif fault == "wrong_layout":
        msg = records_message(records_from_array(step))
        msg.layout.dim[1].label = "t,u,angle"
        summary = rig.publish_raw(STEP_DATA_TOPIC, msg)
    else:
        def broken(*args, **kwargs):
            raise FloatingPointError("injected numerical failure")
        monkeypatch.setattr(tuner_module, "identify_standstill", broken)
        summary = rig.publish(STEP_DATA_TOPIC, step)
    assert summary["status"] == "rejected" and summary["reason"], summary
    assert summary["previous"]["controller"] == good["controller"]   # says what is kept
    assert rig.controller_values() == before
    assert rig.params_file.read_bytes() == persisted
    assert rig.params_file.stat().st_mtime_ns == mtime


def test_a_broken_disk_keeps_the_old_yaml_whole(rig, monkeypatch):
    rig.tune()
    persisted = rig.params_file.read_bytes()

    def failing_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", failing_replace)
    with pytest.raises(OSError):
        write_params_file(str(rig.params_file), "controller", {"omega_cl": 9.0})
    assert rig.params_file.read_bytes() == persisted               # old file intact
    assert [p.name for p in rig.params_file.parent.iterdir()] == [rig.params_file.name]


def test_user_override_racing_the_tuner_leaves_a_consistent_set(rig):
    """The tuner sets everything in one atomic call; a concurrent `ros2 param set omega_cl`
    lands before or after it, never in between: the declared parameters are either all the
    tuner's or the tuner's with the user's omega_cl, and the ADRC takes exactly those."""
    assert rig.publish(RAMP_DATA_TOPIC, rig.data("ramp_experiment"))["status"] == "ok"
    user = Parameter("omega_cl", value=0.7).to_parameter_msg()
    rig.ros.wait_for(lambda: rig.set_client.service_is_ready(), "set_parameters")
    go = threading.Event()

    def override():
        go.wait()
        rig.set_client.call_async(SetParameters.Request(parameters=[user]))

    thread = threading.Thread(target=override)
    thread.start()
    rig.pubs[STEP_DATA_TOPIC].publish(records_message(records_from_array(
        rig.data("step_experiment"))))
    go.set()
    thread.join()
    summary = rig.wait_tuner(lambda: rig.summaries[-1]["status"] == "applied" and
                             rig.summaries[-1], "the tuning to be applied")
    rig.ros.wait_for(lambda: rig.controller.get_parameter("omega_cl").value in
                     (0.7, summary["controller"]["omega_cl"]), "both changes")
    values = rig.controller_values()
    tuned = summary["controller"]
    assert {k: v for k, v in values.items() if k != "omega_cl"} == \
        {k: tuned[k] for k in TUNED_KEYS if k != "omega_cl"}
    assert values["omega_cl"] in (0.7, tuned["omega_cl"])
    pending = rig.controller._controller_from({})[0]      # what the next sample boundary applies
    assert (pending.omega_cl, pending.b0, pending.k_eso) == \
        (values["omega_cl"], values["b0"], values["k_eso"])
