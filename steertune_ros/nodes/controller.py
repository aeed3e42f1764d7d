"""100 Hz steering controller: discrete error-based ADRC with deadband compensation.

The control step runs on each angle sample (sensor-triggered), not on a free-running timer: a
100 Hz timer beating against a 100 Hz sensor would add a variable delay of up to one sample and
skip or double samples. A timer on the node clock is only the watchdog that ends commanding when
the angle goes stale.

Every tuning parameter can be changed while running (``ros2 param set``). Values are checked by
their descriptors (type, range) and by an on-set callback across parameters (a candidate
`AdrcParams` must validate, stop deadbands must not exceed start deadbands); a rejected change
keeps the old value and says why. Accepted changes are applied at the next sample boundary by a
bumpless retune, so the valve command does not jump.
"""

from __future__ import annotations

import math
import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
import numpy as np
import yaml
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension, String
from std_srvs.srv import SetBool

from .base import SteertuneNode, float_descriptor
from ..core.adrc import AdrcError, AdrcParams, ErrorAdrc
from ..core.controller_config import controller_from_parameters
from ..core.deadband import PRACTICAL_G, DeadbandError
from ..core.metrics import MetricsError, validation_metrics
from ..core.reference import ReferenceSignalError, SineSweep
from .interfaces import (ANGLE_TOPIC, CONTROL_QOS, CONTROLLER_OUTPUT_TOPIC, LATCHED_QOS,
                         NO_QOS_EVENTS_PUB, NO_QOS_EVENTS_SUB, REFERENCE_QOS, REFERENCE_TOPIC,
                         VALIDATION_TOPIC, VALVE_ARM_TOPIC, VALVE_CMD_TOPIC, LatestAngle,
                         ValveArm, diagnostics_message, status_message, valve_command_message)
from .spin import spin_node
from ..topics import STATUS_TOPIC
from .vehicle import ANGLE_TIMEOUT, declare_window, loosened, window_of

__all__ = ["Controller", "OUTPUT_FIELDS", "VALIDATION_TOPIC", "main"]

OUTPUT_FIELDS = ("t", "reference", "angle", "u_comp", "u_valve")
"""Columns of each /controller/output sample."""

SWEEP_BLEND = 2.0  # s: the sweep starts from the angle at arming and blends to zero this fast
TUNING = {
    "b0": (0.145, "ADRC critical gain b0 (rule: K for order 1, K/tau for order 2; the tuning "
           "search scales it)", 1e-4, 1e4),
    "omega_cl": (2.0, "Closed-loop bandwidth omega_CL [rad/s]", 0.01, 50.0),
    "k_eso": (5.0, "Observer bandwidth ratio k_ESO", 1.0, 50.0),
    "deadband_pos": (0.0, "Compensated start half-width, positive side [normalised] (the "
                     "identified deadband, times the tuning search's scale)", 0.0, 0.99),
    "deadband_neg": (0.0, "Compensated start half-width, negative side [normalised]", 0.0, 0.99),
    "deadband_stop_pos": (0.0, "Deadband stop half-width, positive side [normalised]; 0 = "
                          "same as the start half-width", 0.0, 0.99),
    "deadband_stop_neg": (0.0, "Deadband stop half-width, negative side [normalised]; 0 = "
                          "same as the start half-width", 0.0, 0.99),
    "g": (PRACTICAL_G, "Window half-width of the practical inverse (3.5)", 0.001, 0.99),
    "gain_scale_pos": (1.0, "Command scale on the positive side before the inverse (K / K+ "
                       "of a valve whose gain differs by direction)", 0.25, 4.0),
    "gain_scale_neg": (1.0, "Command scale on the negative side before the inverse (K / K-)",
                       0.25, 4.0),
    "u_min": (AdrcParams.u_min, "Lower limit of the controller output (the tuner never sets "
              "it; a negative side scaled up is held to -1/gain_scale_neg as well)", -1.0, 0.0),
    "u_max": (AdrcParams.u_max, "Upper limit of the controller output (the tuner never sets "
              "it; a positive side scaled up is held to 1/gain_scale_pos as well)", 0.0, 1.0),
    "reference_min": (-0.45, "Lowest reference passed to the controller [rad]", -3.2, 0.0),
    "reference_max": (0.45, "Highest reference passed to the controller [rad]", 0.0, 3.2),
}
SWEEP = {   # sweep_<field> of `SineSweep`, whose defaults they take
    "sweep_duration": (SineSweep.duration, "Validation sweep length [s]", 1.0, 3600.0),
    "sweep_f0": (SineSweep.f0, "Sweep start frequency [Hz]", 1e-3, 10.0),
    "sweep_f1": (SineSweep.f1, "Sweep end frequency [Hz]", 1e-3, 10.0),
    "sweep_amp_max": (SineSweep.amp_max, "Sweep amplitude cap [rad]", 1e-3, 1.5),
    "sweep_rate0_deg": (SineSweep.rate0_deg, "Sweep peak rate at f0 [deg/s]", 0.01, 100.0),
    "sweep_rate1_deg": (SineSweep.rate1_deg, "Sweep peak rate at f1 [deg/s]", 0.01, 100.0),
}


class Controller(SteertuneNode):
    """Sensor-triggered discrete error-based ADRC with deadband compensation and anti-windup."""

    def __init__(self, **kwargs):
        super().__init__("controller", **kwargs)
        self.declare_parameter("order", 1, ParameterDescriptor(
            description="ADRC order N (1 or 2)",
            integer_range=[IntegerRange(from_value=1, to_value=2, step=1)]))
        self.declare_parameter("half_gain", AdrcParams.half_gain, ParameterDescriptor(
            description="Halve the discrete controller and observer gains (2.20)"))
        self.declare_parameter("input_delay", AdrcParams.input_delay, ParameterDescriptor(
            description="Samples by which the ESO input is delayed (transport delay)",
            integer_range=[IntegerRange(from_value=0, to_value=200, step=1)]))
        self.declare_parameter("hysteresis_compensation", True, ParameterDescriptor(
            description="Use the stop deadband while the command shrinks (direction-aware "
                        "inverse); false: the thesis's single deadband"))
        self.declare_parameter("Ts", AdrcParams.Ts, float_descriptor(
            "Controller sample time [s] (the sensor frame period)", 1e-4, 0.1, read_only=True))
        self.declare_parameter("angle_timeout", ANGLE_TIMEOUT, float_descriptor(
            "Angle older than this: stop commanding and disarm [s]; may only be lowered at run "
            "time", 0.005, 5.0))
        self.declare_parameter("reference_mode", "topic", ParameterDescriptor(
            description="'topic': follow /steering/reference; 'sweep': run the validation "
                        "sine sweep once from arming, then disarm"))
        for name, (default, desc, lo, hi) in {**TUNING, **SWEEP}.items():
            self.declare_parameter(name, default, float_descriptor(desc, lo, hi))
        declare_window(self)
        self._window = window_of(self)
        problem = self._reference_limits_problem({})
        if problem:
            raise ValueError(problem)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._accepted)

        self._pending = False
        self._armed = False
        self._reference = 0.0
        self._angle = LatestAngle()
        self._sweep = None
        self._sweep_t0 = 0.0
        self._sweep_offset = 0.0
        self._sweep_samples = []
        self.validation = None
        self._status = ("disarmed", "")
        params, self._compensator = self._controller_from({})
        self._adrc = ErrorAdrc(params)
        self._cmd_pub = self.create_publisher(JointState, VALVE_CMD_TOPIC, CONTROL_QOS,
                                              event_callbacks=NO_QOS_EVENTS_PUB)
        self._out_pub = self.create_publisher(Float64MultiArray, CONTROLLER_OUTPUT_TOPIC,
                                              CONTROL_QOS, event_callbacks=NO_QOS_EVENTS_PUB)
        self._status_pub = self.create_publisher(DiagnosticStatus, STATUS_TOPIC, LATCHED_QOS,
                                                 event_callbacks=NO_QOS_EVENTS_PUB)
        self._validation_pub = self.create_publisher(String, VALIDATION_TOPIC, LATCHED_QOS,
                                                     event_callbacks=NO_QOS_EVENTS_PUB)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10,
                                               event_callbacks=NO_QOS_EVENTS_PUB)
        self.create_subscription(JointState, ANGLE_TOPIC, self._on_angle, CONTROL_QOS,
                                 event_callbacks=NO_QOS_EVENTS_SUB)
        self.create_subscription(Float64, REFERENCE_TOPIC, self._on_reference, REFERENCE_QOS,
                                 event_callbacks=NO_QOS_EVENTS_SUB)
        self._valve_arm = ValveArm(self, self._cmd_pub)
        self.create_subscription(String, VALVE_ARM_TOPIC, self._on_valve_arm, LATCHED_QOS,
                                 event_callbacks=NO_QOS_EVENTS_SUB)
        self.create_service(SetBool, "~/arm", self._on_arm)
        self.create_timer(0.02, self._watchdog)
        self.create_timer(1.0, self._publish_diagnostics)
        self._publish_status("disarmed")
        self.built()

    # ---------------------------------------------------------------------------- parameters
    def _value(self, name, overrides):
        return overrides[name] if name in overrides else self.get_parameter(name).value

    def _values(self, overrides) -> dict:
        """Every parameter value, `overrides` (a change being validated) in place."""
        names = self.list_parameters([], 0).names
        return {n: self._value(n, overrides) for n in names}

    def _controller_from(self, overrides):
        """``(AdrcParams, compensator)`` of the parameters with `overrides` in place."""
        return controller_from_parameters(self._values(overrides))

    def _validate(self, params) -> SetParametersResult:
        overrides = {}
        for param in params:
            if param.type_ == Parameter.Type.DOUBLE and not math.isfinite(param.value):
                return SetParametersResult(successful=False,
                                           reason=f"{param.name} must be finite, got "
                                                  f"{param.value}")
            overrides[param.name] = param.value
        if "reference_mode" in overrides and overrides["reference_mode"] not in ("topic",
                                                                                  "sweep"):
            return SetParametersResult(successful=False,
                                       reason="reference_mode must be 'topic' or 'sweep'")
        problem = loosened(self, params, ("angle_timeout",)) or \
            self._reference_limits_problem(overrides)
        if problem:
            return SetParametersResult(successful=False, reason=problem)
        for a, b in (("deadband_stop_pos", "deadband_pos"), ("deadband_stop_neg",
                                                              "deadband_neg")):
            if float(self._value(a, overrides)) > float(self._value(b, overrides)):
                return SetParametersResult(successful=False,
                                           reason=f"{a} must not exceed {b}")
        try:
            self._controller_from(overrides)
            if any(k.startswith("sweep_") for k in overrides):
                self._sweep_from(overrides)
        except (AdrcError, DeadbandError, ReferenceSignalError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _reference_limits_problem(self, overrides) -> str:
        """Why the reference limits leave the articulation window less its margin ('' if not)."""
        lo, hi = self._window.inner
        r_min = float(self._value("reference_min", overrides))
        r_max = float(self._value("reference_max", overrides))
        if r_min < lo - 1e-12 or r_max > hi + 1e-12:
            return (f"reference limits [{r_min}, {r_max}] leave the articulation window "
                    f"[{lo:.4g}, {hi:.4g}] rad (angle_min/angle_max less margin)")
        return ""

    def _accepted(self, params) -> None:
        """Mark the new values for the next sample boundary (bumpless retune there)."""
        self._pending = True

    def _apply_pending(self) -> None:
        if self._pending:
            self._pending = False
            params, self._compensator = self._controller_from({})
            self._adrc.retune(params)

    def _sweep_from(self, overrides) -> SineSweep:
        return SineSweep(**{name[len("sweep_"):]: float(self._value(name, overrides))
                            for name in SWEEP})

    # ---------------------------------------------------------------------------------- arming
    @property
    def armed(self) -> bool:
        """True while the controller commands the valve."""
        return self._armed

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_arm(self, request, response):
        response.success, response.message = self.arm() if request.data else self.disarm(
            "disarmed on request")
        return response

    def arm(self):
        """Start commanding from a reset state; returns (success, message)."""
        if self._armed:
            return True, "already armed"
        problem = self._angle.problem(self._now(), self.get_parameter("angle_timeout").value)
        if problem:
            return False, problem
        self._apply_pending()
        if hasattr(self._compensator, "reset"):
            self._compensator.reset()
        stamp, t, angle = self._angle.sample
        if self.get_parameter("reference_mode").value == "sweep":
            self._sweep = self._sweep_from({})
            self._sweep_t0 = t
            self._sweep_offset = angle
            self._sweep_samples = []
        else:
            self._sweep = None
        # Start the observer on the measured error so that arming does not kick the ESO.
        x0 = [0.0] * (self._adrc.order + 1)
        x0[0] = self._reference_at(t) - angle
        self._adrc.reset(x0=x0)
        self._armed = True
        self._valve_arm.claim(stamp)
        self._publish_status("armed")
        self._control(stamp, t, angle)  # answer the newest sample at once (lockstep)
        return True, "armed"

    def disarm(self, reason: str):
        """Stop commanding; the valve goes to zero. Returns (success, message)."""
        if not self._armed:
            return True, "was not armed"
        self._armed = False
        sample = self._angle.sample
        stamp = sample[0] if sample else self.get_clock().now().to_msg()
        self._cmd_pub.publish(valve_command_message(stamp, 0.0))
        self._valve_arm.release(stamp)
        self._publish_status("disarmed", reason)
        self.get_logger().info(f"controller disarmed: {reason}")
        return True, reason

    # ------------------------------------------------------------------------------------ loop
    def _on_reference(self, msg: Float64) -> None:
        if math.isfinite(msg.data):
            self._reference = msg.data

    def _on_angle(self, msg: JointState) -> None:
        sample = self._angle.update(msg)
        if sample is not None and self._armed:
            self._control(*sample)

    def _on_valve_arm(self, msg: String) -> None:
        reason = self._valve_arm.lost(msg)
        if reason and self._armed:
            self.disarm(reason)

    def _control(self, stamp, t, angle) -> None:
        if not math.isfinite(angle):
            self.disarm(f"non-finite angle {angle}")
            return
        if not self._window.lower <= angle <= self._window.upper:
            self.disarm(f"implausible angle {angle:.6g} rad outside the articulation range "
                        f"[{self._window.lower}, {self._window.upper}]")
            return
        self._apply_pending()
        if self._sweep is not None and t - self._sweep_t0 > self._sweep.duration:
            self._finish_sweep()
            self.disarm("sweep complete")
            return
        r = self._reference_at(t)
        try:
            u = self._adrc.step(r, angle)
            u_valve = float(self._compensator(u))
        except (AdrcError, DeadbandError, ArithmeticError, ValueError) as exc:
            self.disarm(f"control step failed: {exc}")
            return
        self._cmd_pub.publish(valve_command_message(stamp, u_valve))
        out = Float64MultiArray()
        out.layout.dim = [MultiArrayDimension(label=",".join(OUTPUT_FIELDS),
                                              size=len(OUTPUT_FIELDS), stride=len(OUTPUT_FIELDS))]
        out.data = [t, r, angle, u, u_valve]
        self._out_pub.publish(out)
        if self._sweep is not None:
            self._sweep_samples.append(out.data)

    def _reference_at(self, t: float) -> float:
        """Reference for the sample at `t`, limited to [reference_min, reference_max].

        The validation sweep starts from the angle at arming and blends into the sweep around
        zero with time constant SWEEP_BLEND, so the loop starts without a step in the error.
        """
        if self._sweep is not None:
            elapsed = max(0.0, t - self._sweep_t0)
            r = float(self._sweep(min(elapsed, self._sweep.duration))) + \
                self._sweep_offset * math.exp(-elapsed / SWEEP_BLEND)
        else:
            r = self._reference
        lo, hi = self._window.inner
        return min(max(r, self.get_parameter("reference_min").value, lo),
                   self.get_parameter("reference_max").value, hi)

    def _finish_sweep(self) -> None:
        """Score the validation sweep and publish the result (latched)."""
        try:
            result = validation_metrics(self._sweep_samples, self._sweep.f_ref_max)
        except MetricsError as exc:
            result = {"error": str(exc)}
        result["duration"] = float(self._sweep.duration)
        result["f_ref_max"] = float(self._sweep.f_ref_max)
        self.validation = result
        self._validation_pub.publish(String(data=yaml.safe_dump(result, sort_keys=False)))

    def _watchdog(self) -> None:
        age = self._angle.age(self._now())
        if self._armed and age is not None:
            if age > self.get_parameter("angle_timeout").value:
                self.disarm(f"angle stale for {age:.3f} s")

    # ------------------------------------------------------------------------------- reporting
    def _status_message(self):
        state, reason = self._status
        p = self._adrc.params
        values = {"state": state, "reason": reason, "order": p.order, "b0": p.b0,
                  "omega_cl": p.omega_cl, "k_eso": p.k_eso, "input_delay": p.input_delay,
                  "mode": self.get_parameter("reference_mode").value}
        if self._armed and self._sweep is not None and self._sweep_samples:
            # the sweep so far: how far, where the vehicle is, how well it tracks
            t, r, angle, _, u_valve = self._sweep_samples[-1]
            error = np.asarray(self._sweep_samples)[:, 1:3]
            values.update(
                progress=f"{min(1.0, (t - self._sweep_t0) / self._sweep.duration):.3f}",
                angle=f"{angle:.5f}", command=f"{u_valve:.4f}",
                tracking_rms=f"{float(np.sqrt(np.mean(np.diff(error, axis=1) ** 2))):.5f}")
        level = DiagnosticStatus.ERROR if any(word in reason for word in (
            "stale", "non-finite", "implausible", "failed", "valve arm")) else DiagnosticStatus.OK
        return status_message("steertune/controller", level, reason or state, values)

    def _publish_status(self, state: str, reason: str = "") -> None:
        self._status = (state, reason)
        self._status_pub.publish(self._status_message())

    def _publish_diagnostics(self) -> None:
        status = self._status_message()
        self._diag_pub.publish(diagnostics_message(self, status))
        if self._armed and self._sweep is not None:
            self._status_pub.publish(status)      # the sweep's progress, once a second

    def teardown(self) -> None:
        self.disarm("node shutting down")


def main(args=None):
    return spin_node(Controller, args)


if __name__ == "__main__":
    sys.exit(main())
