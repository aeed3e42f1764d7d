"""Shared machinery of the experiment nodes: one sample in, one valve command out.

An experiment node runs a state machine from `steertune_ros.core.experiments` on every angle
sample, publishes the command stamped with that sample's stamp, and on success publishes the
recorded data (latched) for the tuner. At each start it publishes its parameters and the stamp
of the sample it starts on (latched ``~/config``), so a recording can be replayed. It starts
only through its ``~/start`` service (the explicit arming), aborts to zero on ``~/abort``, on a
stale or non-finite angle and on any bound, and reports its phase and progress on ``~/status``
and /diagnostics.
"""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String
from std_srvs.srv import Trigger

from .base import SteertuneNode, float_descriptor
from ..core.experiments import (RECORD_FIELDS, ExperimentError, Phase, SafetyConfig,
                                records_to_array)
from .interfaces import (ANGLE_TOPIC, CONFIG_TOPIC, CONTROL_QOS, LATCHED_QOS, NO_QOS_EVENTS_PUB,
                         NO_QOS_EVENTS_SUB, VALVE_ARM_TOPIC, VALVE_CMD_TOPIC, LatestAngle,
                         ValveArm, config_message, diagnostics_message, status_message,
                         valve_command_message)
from .vehicle import ANGLE_TIMEOUT, WINDOW_PARAMS, declare_window, loosened
from ..topics import STATUS_TOPIC

__all__ = ["ExperimentNode", "records_message"]


def records_message(records) -> Float64MultiArray:
    """Pack experiment records into a Float64MultiArray (rows = samples, columns = fields)."""
    data = records_to_array(records)
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label="sample", size=data.shape[0], stride=data.size),
        MultiArrayDimension(label=",".join(RECORD_FIELDS), size=data.shape[1],
                            stride=data.shape[1]),
    ]
    msg.data = data.ravel().tolist()
    return msg


#: name -> (description, min, max) of the safety parameters; the defaults are `SafetyConfig`'s.
SAFETY_PARAMS = {
    "max_duration": ("Hard time limit of the experiment [s]", 1.0, 3600.0),
    "settle_time": ("Zero-valve standstill check before each direction [s]", 0.1, 30.0),
    "standstill_rate": ("Largest drift rate that counts as standstill [rad/s]", 1e-5, 0.1),
    "standstill_timeout": ("Longest wait for standstill [s]", 0.1, 120.0),
    "return_tol": ("Return to the start angle ends within this distance [rad]", 0.001, 0.2),
    "return_timeout": ("Longest return to the start angle [s]", 1.0, 300.0),
    "brake_time": ("Coast time allowed for lag and delay during a return [s]", 0.0, 5.0),
    "max_rate": ("Largest physical angle rate [rad/s]", 0.01, 100.0),
    "jump_margin": ("Noise allowance on max_rate*dt; a larger jump between two samples is a "
                    "sensor fault [rad]", 0.0, 1.0),
}


class ExperimentNode(SteertuneNode):
    """Base class of the ramp and step experiment nodes."""

    #: name -> (description, min, max) of the experiment-specific float parameters, fields of
    #: `CONFIG`, whose defaults they take
    EXPERIMENT_PARAMS: dict = {}
    #: The core experiment's configuration dataclass
    CONFIG: type = SafetyConfig
    DATA_TOPIC = ""

    def __init__(self, name: str, **kwargs):
        super().__init__(name, **kwargs)
        declare_window(self)
        for config, table in ((SafetyConfig, SAFETY_PARAMS),
                              (self.CONFIG, self.EXPERIMENT_PARAMS)):
            for pname, (desc, lo, hi) in table.items():
                self.declare_parameter(pname, float(getattr(config, pname)),
                                       float_descriptor(desc, lo, hi))
        self.declare_parameter("directions", [1, -1], ParameterDescriptor(
            description="Directions run in order, each 1 or -1"))
        self.declare_parameter("angle_timeout", ANGLE_TIMEOUT, float_descriptor(
            "An angle older than this aborts the experiment [s]; may only be lowered at run time",
            0.005, 5.0))
        self._declare_extra()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._experiment = None
        self._angle = LatestAngle()
        self._status = ("idle", "", 0.0)
        self._cmd_pub = self.create_publisher(JointState, VALVE_CMD_TOPIC, CONTROL_QOS,
                                              event_callbacks=NO_QOS_EVENTS_PUB)
        self._data_pub = self.create_publisher(Float64MultiArray, self.DATA_TOPIC, LATCHED_QOS,
                                               event_callbacks=NO_QOS_EVENTS_PUB)
        self._status_pub = self.create_publisher(DiagnosticStatus, STATUS_TOPIC, LATCHED_QOS,
                                                 event_callbacks=NO_QOS_EVENTS_PUB)
        self._config_pub = self.create_publisher(String, CONFIG_TOPIC, LATCHED_QOS,
                                                 event_callbacks=NO_QOS_EVENTS_PUB)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10,
                                               event_callbacks=NO_QOS_EVENTS_PUB)
        self.create_subscription(JointState, ANGLE_TOPIC, self._on_angle, CONTROL_QOS,
                                 event_callbacks=NO_QOS_EVENTS_SUB)
        self._valve_arm = ValveArm(self, self._cmd_pub)
        self.create_subscription(String, VALVE_ARM_TOPIC, self._on_valve_arm, LATCHED_QOS,
                                 event_callbacks=NO_QOS_EVENTS_SUB)
        self.create_service(Trigger, "~/start", self._on_start)
        self.create_service(Trigger, "~/abort", self._on_abort)
        self.create_timer(0.02, self._watchdog)
        self.create_timer(1.0, self._publish_diagnostics)
        self.create_timer(0.5, lambda: self.running and self._publish_status())
        self._publish_status()
        self.built()

    # -- to override ----------------------------------------------------------------------
    def _declare_extra(self) -> None:
        """Declare parameters beyond the float ones."""

    def _make_experiment(self):
        """Build the experiment from the current parameters (raises ExperimentError)."""
        raise NotImplementedError

    # -- parameters -------------------------------------------------------------------------
    def _safety(self) -> SafetyConfig:
        return SafetyConfig(**{k: self.get_parameter(k).value
                               for k in (*WINDOW_PARAMS, *SAFETY_PARAMS)})

    def _directions(self) -> tuple:
        return tuple(int(d) for d in self.get_parameter("directions").value)

    def _on_set_parameters(self, params):
        for param in params:
            if param.type_ == Parameter.Type.DOUBLE and not math.isfinite(param.value):
                return SetParametersResult(successful=False,
                                           reason=f"{param.name} must be finite")
            if param.name == "directions" and (not list(param.value) or any(
                    d not in (1, -1) for d in param.value)):
                return SetParametersResult(successful=False,
                                           reason="directions must be a list of 1 and -1")
        problem = loosened(self, params, ("angle_timeout",))
        if problem:
            return SetParametersResult(successful=False, reason=problem)
        if self.running:
            return SetParametersResult(successful=False,
                                       reason="cannot change parameters while running")
        return SetParametersResult(successful=True)

    # -- state ------------------------------------------------------------------------------
    @property
    def running(self) -> bool:
        """True while an experiment commands the valve."""
        return self._experiment is not None and not self._experiment.finished

    @property
    def has_angle(self) -> bool:
        """True once an angle sample arrived."""
        return self._angle.sample is not None

    @property
    def angle_time(self):
        """Stamp of the newest angle sample [s], or None before the first one."""
        sample = self._angle.sample
        return None if sample is None else sample[1]

    @property
    def experiment(self):
        """The current (or last) experiment state machine, or None."""
        return self._experiment

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # -- services ---------------------------------------------------------------------------
    def _on_start(self, request, response):
        response.success, response.message = self.start()
        return response

    def start(self):
        """Arm and start the experiment; returns (success, message)."""
        if self.running:
            return False, "already running"
        problem = self._angle.problem(self._now(), self.get_parameter("angle_timeout").value)
        if problem:
            return False, problem
        try:
            self._experiment = self._make_experiment()
        except ExperimentError as exc:
            return False, f"invalid configuration: {exc}"
        self.get_logger().info(f"started {self.get_name()}")
        # What the bag needs to run this experiment again identically (see replay).
        self._config_pub.publish(config_message(self, start_stamp=self._angle.sample[1]))
        self._valve_arm.claim(self._angle.sample[0])
        # Answer the newest sample at once: in lockstep simulation the vehicle waits for it.
        self._step(*self._angle.sample)
        return True, "started"

    def _on_abort(self, request, response):
        was_running = self.running
        self.abort("aborted on request")
        response.success = True
        response.message = "aborted" if was_running else "was not running"
        return response

    def abort(self, reason: str) -> None:
        """Stop commanding now; the valve goes to zero."""
        if self.running:
            self._experiment.abort(reason)
            sample = self._angle.sample
            stamp = sample[0] if sample else self.get_clock().now().to_msg()
            self._cmd_pub.publish(valve_command_message(stamp, 0.0))
            self._valve_arm.release(stamp)
            self.get_logger().warning(f"{self.get_name()} aborted: {reason}")
            self._publish_status()

    # -- the loop ---------------------------------------------------------------------------
    def _on_angle(self, msg: JointState) -> None:
        sample = self._angle.update(msg)
        if sample is not None and self.running:
            self._step(*sample)

    def _on_valve_arm(self, msg: String) -> None:
        reason = self._valve_arm.lost(msg)
        if reason and self.running:
            self.abort(reason)

    def _step(self, stamp, t, angle) -> None:
        exp = self._experiment
        u = exp.update(t, angle)
        self._cmd_pub.publish(valve_command_message(stamp, u))
        if exp.finished:
            self._valve_arm.release(stamp)
            if exp.done:
                self._data_pub.publish(records_message(exp.records))
                self.get_logger().info(f"{self.get_name()} finished; data published")
            else:
                self.get_logger().warning(f"{self.get_name()} aborted: {exp.reason}")
            self._publish_status()
        elif (exp.phase.value, exp.direction) != self._status[:2]:
            self._publish_status()

    def _watchdog(self) -> None:
        age = self._angle.age(self._now())
        if self.running and age is not None:
            if age > self.get_parameter("angle_timeout").value:
                self.abort(f"angle stale for {age:.3f} s")

    # -- reporting --------------------------------------------------------------------------
    def status(self) -> dict:
        """Return phase, progress, direction, command and reason of the experiment."""
        exp = self._experiment
        if exp is None:
            return {"phase": "idle", "progress": 0.0, "direction": 0, "command": 0.0,
                    "reason": "", "warnings": ""}
        return {"phase": exp.phase.value, "progress": exp.progress(),
                "direction": exp.direction, "command": exp.command, "reason": exp.reason,
                "warnings": "; ".join(exp.warnings)}

    def _status_message(self):
        s = self.status()
        level = DiagnosticStatus.OK
        if s["phase"] == Phase.ABORTED.value:
            level = DiagnosticStatus.ERROR
        elif s["warnings"]:
            level = DiagnosticStatus.WARN
        text = s["reason"] or s["phase"]
        if self._angle.sample is not None:
            s["angle"] = f"{self._angle.sample[2]:.5f}"
        return status_message(f"steertune/{self.get_name()}", level, text, s)

    def _publish_status(self) -> None:
        s = self.status()
        self._status = (s["phase"], s["direction"], s["progress"])
        self._status_pub.publish(self._status_message())

    def _publish_diagnostics(self) -> None:
        self._diag_pub.publish(diagnostics_message(self, self._status_message()))

    def teardown(self) -> None:
        self.abort("node shutting down")
