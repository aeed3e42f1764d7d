"""Tuner: fits deadband, K, tau and the delay from the experiment data, configures the controller.

It listens to the latched ``/ramp_experiment/data`` and ``/step_experiment/data``. Ramp data gives
the deadband; step data gives the plant, after which the deadband is re-fitted with the
identified delay and the tuning rule produces the ADRC settings. A good result is set on the
controller in one ``set_parameters_atomically`` call (so it never mixes with a concurrent user
override into an inconsistent set), written atomically to a parameter YAML usable with
``--params-file``, and summarised on the latched ``/tuner/summary`` (std_msgs/String holding
YAML). A failed or implausible fit changes nothing: the previous tuning stays, and the summary
says why.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import yaml
from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray, String

from .base import SteertuneNode
from ..core.experiments import ExperimentError, array_from_message, records_from_array
from ..core.pipeline import (RULES, PipelineError, deadband_from_ramp, identify_standstill,
                             tune)
from ..core.tuning_search import SearchConfig, search_tuning_in_subprocess
from .interfaces import (LATCHED_QOS, NO_QOS_EVENTS_PUB, NO_QOS_EVENTS_SUB, RAMP_DATA_TOPIC,
                         STEP_DATA_TOPIC, TUNER_SUMMARY_TOPIC, status_message)
from .spin import spin_node
from ..topics import STATUS_TOPIC, TunerStatus

__all__ = ["Tuner", "TUNING_PARAMETERS", "write_params_file", "main"]

TUNING_PARAMETERS = ("rule", "fit_delay", "search", "g", "Ts")
"""The tuner parameters a result depends on; a tuned summary carries them (for replay)."""


def write_params_file(path: str, node_name: str, params: dict) -> None:
    """Write ``{node_name: {ros__parameters: params}}`` atomically (temp file + rename)."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    text = yaml.safe_dump({node_name: {"ros__parameters": params}}, sort_keys=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o644)     # a run file like the bag's (mkstemp makes it 0600)
        with os.fdopen(fd, "w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


class Tuner(SteertuneNode):
    """Turn experiment data into controller settings (thesis pipeline with delay handling)."""

    def __init__(self, **kwargs):
        super().__init__("tuner", **kwargs)
        self.declare_parameter("rule", "delay_aware", ParameterDescriptor(
            description="Tuning rule: 'delay_aware' (respects and compensates the identified "
                        "delay) or 'thesis' (Table 3.2 on K and tau only)"))
        self.declare_parameter("fit_delay", True, ParameterDescriptor(
            description="Fit the transport delay in the step model (false: thesis fit 3.16)"))
        self.declare_parameter("search", True, ParameterDescriptor(
            description="Refine the rule's tuning by a robust closed-loop search on the "
                        "identified plant (core/tuning_search.py; a few seconds of computing); "
                        "false: the rule alone"))
        self.declare_parameter("g", 0.1, ParameterDescriptor(
            description="Window half-width of the practical deadband inverse (3.5)"))
        self.declare_parameter("Ts", 0.01, ParameterDescriptor(
            description="Controller sample time [s]", read_only=True))
        self.declare_parameter("controller_node", "/controller", ParameterDescriptor(
            description="Node whose parameters receive the tuning ('' = do not apply)"))
        self.declare_parameter("params_file", "", ParameterDescriptor(
            description="Where to write the controller parameter YAML ('' = nowhere)"))
        self._deadband = None
        self._ramp_records = None
        self.report = None      # the last good TuningReport
        self.summary = {"status": TunerStatus.WAITING, "stage": "deadband", "reason": ""}
        self._computing = False
        self._summary_pub = self.create_publisher(String, TUNER_SUMMARY_TOPIC, LATCHED_QOS,
                                                  event_callbacks=NO_QOS_EVENTS_PUB)
        self._status_pub = self.create_publisher(DiagnosticStatus, STATUS_TOPIC, LATCHED_QOS,
                                                 event_callbacks=NO_QOS_EVENTS_PUB)
        self._search_started = None
        self.create_subscription(Float64MultiArray, RAMP_DATA_TOPIC, self._on_ramp, LATCHED_QOS,
                                 event_callbacks=NO_QOS_EVENTS_SUB)
        self.create_subscription(Float64MultiArray, STEP_DATA_TOPIC, self._on_step, LATCHED_QOS,
                                 event_callbacks=NO_QOS_EVENTS_SUB)
        self._client = None
        target = self.get_parameter("controller_node").value
        if target:
            self._client = self.create_client(
                SetParametersAtomically, f"{target.rstrip('/')}/set_parameters_atomically")
        self._publish(self.summary)
        self.built()

    # ------------------------------------------------------------------------------ stages
    def _on_ramp(self, msg: Float64MultiArray) -> None:
        try:
            records = records_from_array(array_from_message(msg))
            deadband = deadband_from_ramp(records)
        except (ExperimentError, PipelineError) as exc:
            self._reject("deadband", str(exc))
            return
        except Exception as exc:  # noqa: BLE001 - a fit must never take the tuner down
            self._reject("deadband", f"unexpected error: {exc!r}")
            return
        self._ramp_records, self._deadband = records, deadband
        self._publish({"status": TunerStatus.OK, "stage": "deadband", "reason": "",
                       "deadband": deadband.as_dict()})

    @property
    def computing(self) -> bool:
        """True while a step record is being identified and tuned (the search included)."""
        return self._computing

    def _on_step(self, msg: Float64MultiArray) -> None:
        self._computing = True
        self._publish_status("identifying", 0.0)
        try:
            self._tune_step(msg)
        finally:
            self._computing = False
            self._publish_status(self.summary.get("status", "done"), 1.0)

    def _tune_step(self, msg: Float64MultiArray) -> None:
        if self._deadband is None:
            self._reject("plant", "step data arrived before a usable ramp")
            return
        p = self.get_parameter
        Ts = float(p("Ts").value)
        rule = p("rule").value
        if rule not in RULES:
            self._reject("tuning", f"unknown rule {rule!r}")
            return
        try:
            records = records_from_array(array_from_message(msg))
            deadband, plant = identify_standstill(self._ramp_records, records,
                                                  fit_delay=bool(p("fit_delay").value), Ts=Ts,
                                                  deadband=self._deadband)
            search = SearchConfig() if p("search").value else None
            report = tune(deadband, plant, rule=rule, g=float(p("g").value), Ts=Ts,
                          search=search, search_runner=self._run_search)
        except (ExperimentError, PipelineError) as exc:
            self._reject(getattr(exc, "stage", "plant"), str(exc))
            return
        except Exception as exc:  # noqa: BLE001 - a fit must never take the tuner down
            self._reject("plant", f"unexpected error: {exc!r}")
            return
        self.report = report
        params = report.controller_parameters()
        path = p("params_file").value
        if path:
            try:
                write_params_file(path, "controller", params)
            except OSError as exc:
                self.get_logger().error(f"cannot write {path}: {exc}")
        summary = {"status": TunerStatus.TUNED, "stage": "tuning", "reason": "", **report.as_dict(),
                   "tuner_parameters": {k: p(k).value for k in TUNING_PARAMETERS}}
        self._publish(summary)
        self._apply(params, summary)

    def _apply(self, params: dict, summary: dict) -> None:
        """Set the tuning on the controller in one atomic call."""
        if self._client is None:
            return
        if not self._client.service_is_ready():
            self._publish({**summary, "status": TunerStatus.TUNED_NOT_APPLIED,
                           "reason": "controller parameter service not available"})
            return
        request = SetParametersAtomically.Request()
        request.parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in
                              params.items()]
        future = self._client.call_async(request)

        def done(fut):
            try:
                result = fut.result().result
            except Exception as exc:  # noqa: BLE001 - report any service failure
                self._publish({**summary, "status": TunerStatus.APPLY_FAILED, "reason": str(exc)})
                return
            if result.successful:
                self._publish({**summary, "status": TunerStatus.APPLIED})
            else:
                self._publish({**summary, "status": TunerStatus.APPLY_FAILED,
                               "reason": result.reason})
        future.add_done_callback(done)

    def _run_search(self, *args, **kwargs):
        """The tuning search, in a process of its own: seconds of computing in this process
        would hold the GIL and delay the 100 Hz nodes that share it (autotune runs the tuner
        with the experiment and controller nodes, replay with the bridge). Its progress goes
        to ``~/status``; it is cancelled when the node's context shuts down."""
        self._search_started = time.monotonic()
        self._publish_status("searching", 0.0)
        return search_tuning_in_subprocess(*args, cancelled=lambda: not self.context.ok(),
                                           progress=self._on_search_progress, **kwargs)

    def _on_search_progress(self, done: int, total: int) -> None:
        # computing time, not node time: the estimate is of how long this computer takes
        elapsed = time.monotonic() - self._search_started
        left = elapsed * (total - done) / done if done else float("nan")
        self._publish_status("searching", done / total, closed_loops=f"{done}/{total}",
                             time_left=f"{left:.1f}")

    # --------------------------------------------------------------------------- reporting
    def _reject(self, stage: str, reason: str) -> None:
        self.get_logger().error(f"tuning rejected at {stage}: {reason}; keeping the previous "
                                "tuning")
        self._publish({"status": TunerStatus.REJECTED, "stage": stage, "reason": reason,
                       "previous": self.report.as_dict() if self.report else None})

    def _publish_status(self, phase: str, progress: float, **values) -> None:
        """``~/status``: what the tuner is doing, for a run's progress display."""
        self._status_pub.publish(status_message(
            f"steertune/{self.get_name()}", DiagnosticStatus.OK, phase,
            {"phase": phase, "progress": f"{progress:.3f}", **values}))

    def _publish(self, summary: dict) -> None:
        self.summary = summary
        self._summary_pub.publish(String(data=yaml.safe_dump(summary, sort_keys=False)))


def main(args=None):
    return spin_node(Tuner, args)


if __name__ == "__main__":
    sys.exit(main())
