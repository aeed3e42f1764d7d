"""CAN bridge: angle sensor frames in, valve current frames out, with command and sensor watchdogs.

Frames are decoded and encoded from the DBC (config/steering.dbc by default). The bridge
publishes every valid angle frame on ``/steering/angle`` and forwards each command from
``/steering/valve_cmd`` to the valve at once, scaled by ``v_max_ma``. It sends zero current when
the newest command is older than ``cmd_timeout`` (checked on every angle frame and by a watchdog
timer), when no angle frame arrived for ``sensor_timeout``, on a non-finite command, and on
shutdown. All timing is on the node clock, so ``use_sim_time`` works.

A bus that fails (receive raises, e.g. the interface went down or bus-off; or ``SEND_FAILURES``
sends in a row fail) is reported on /diagnostics as an ERROR with the cause; the bridge tries
to send zero current and re-opens the bus every ``reconnect_period`` until it works again. No
command is forwarded while the bus is down, and after it is back the commanders, which saw the
angle go stale, have stopped and must be started or armed again.
"""

from __future__ import annotations

import collections
import math
import threading

import can
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from ..canbus.bus import FrameListener, bus_state_name, open_bus
from ..canbus.protocol import ProtocolError, SteeringProtocol, counter_delta
from .spin import spin_node
from .interfaces import (ANGLE_TOPIC, CONFIG_TOPIC, CONTROL_QOS, LATCHED_QOS, NO_QOS_EVENTS_PUB,
                         NO_QOS_EVENTS_SUB, VALVE_CMD_TOPIC, angle_message, config_message,
                         diagnostics_message, sec_to_stamp, stamp_to_sec, status_message)

__all__ = ["CanBridge", "main"]

SEND_FAILURES = 3  # consecutive failed sends after which the bus counts as failed
RESYNC_AFTER = 3  # consecutive out-of-order frames after which the sender is taken to have reset
COUNTER_MEMORY = 64  # recent angle frames whose counters a late command can still be matched to


def _float_param(description, lo, hi, step=0.0):
    return ParameterDescriptor(description=description, floating_point_range=[
        FloatingPointRange(from_value=lo, to_value=hi, step=step)])


class CanBridge(Node):
    """Bridge between the steering CAN bus and the ``/steering/*`` topics."""

    def __init__(self, **kwargs):
        super().__init__("can_bridge", **kwargs)
        ro = dict(read_only=True)
        self.declare_parameter("interface", "socketcan", ParameterDescriptor(
            description="python-can interface: socketcan on the vehicle, virtual in tests", **ro))
        self.declare_parameter("channel", "can0", ParameterDescriptor(
            description="CAN channel (can0, or a virtual channel name)", **ro))
        self.declare_parameter("bitrate", 0, ParameterDescriptor(
            description="Bitrate for interfaces that set it (0: leave as configured; socketcan "
                        "bitrates are set with ip link)",
            integer_range=[IntegerRange(from_value=0, to_value=8_000_000)], **ro))
        self.declare_parameter("dbc_file", "", ParameterDescriptor(
            description="DBC file with the frame layout ('' = the package's steering.dbc)", **ro))
        self.declare_parameter("v_max_ma", 550.0, ParameterDescriptor(
            description="Valve current at a normalised command of 1 [mA]",
            floating_point_range=[FloatingPointRange(from_value=1.0, to_value=3000.0)], **ro))
        self.declare_parameter("cmd_timeout", 0.1, _float_param(
            "A command older than this is stale and zero current is sent [s]", 0.005, 5.0))
        self.declare_parameter("sensor_timeout", 0.1, _float_param(
            "No angle frame for this long: sensor silent, zero current [s]", 0.005, 5.0))
        self.declare_parameter("watchdog_period", 0.01, ParameterDescriptor(
            description="Period of the zero-current watchdog [s]", read_only=True,
            floating_point_range=[FloatingPointRange(from_value=0.001, to_value=1.0)]))
        self.declare_parameter("reconnect_period", 1.0, _float_param(
            "Interval of re-open attempts while the bus is failed [s]", 0.05, 60.0))
        self.declare_parameter("stamp_source", "frame", ParameterDescriptor(
            description="Angle stamps from the CAN frame timestamp ('frame': kernel receive "
                        "time on socketcan, recorded/simulated time in replay and simulation; "
                        "a frame older than sensor_timeout on arrival is rejected as late) "
                        "or from the node clock at reception ('receive')", **ro))
        self.add_on_set_parameters_callback(self._on_set_parameters)

        p = self.get_parameter
        dbc = p("dbc_file").value or None
        self._v_max = float(p("v_max_ma").value)
        self._stamp_from_frame = p("stamp_source").value == "frame"
        if p("stamp_source").value not in ("frame", "receive"):
            raise ValueError("stamp_source must be 'frame' or 'receive'")
        self._protocol = SteeringProtocol(dbc)
        self._lock = threading.Lock()
        self._counts = collections.Counter()
        self._last_counter = None
        self._counters = collections.OrderedDict()  # stamp ns -> counter of recent frames
        self._out_of_order_run = 0
        self._last_angle = None          # (t, angle)
        self._last_cmd_stamp = None      # stamp seconds of the newest command
        self._last_cmd = 0.0
        self._sent_zero_for_stale = False
        self._bus_state = "UNKNOWN"
        self._bus_failure = ""           # why the bus is down ('' while it works)
        self._send_failures = 0          # consecutive failed sends
        self._next_reconnect = None      # node-clock time of the next re-open attempt
        self._closed = False

        self._angle_pub = self.create_publisher(JointState, ANGLE_TOPIC, CONTROL_QOS,
                                                event_callbacks=NO_QOS_EVENTS_PUB)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10,
                                               event_callbacks=NO_QOS_EVENTS_PUB)
        self._config_pub = self.create_publisher(String, CONFIG_TOPIC, LATCHED_QOS,
                                                 event_callbacks=NO_QOS_EVENTS_PUB)
        self._config_pub.publish(config_message(self))
        self.create_subscription(JointState, VALVE_CMD_TOPIC, self._on_command, CONTROL_QOS,
                                 event_callbacks=NO_QOS_EVENTS_SUB)

        interface = p("interface").value
        channel = p("channel").value
        self._bus_args = (interface, channel, p("bitrate").value or None)
        self._bus = None
        self._notifier = None
        self._open()
        self.create_timer(p("watchdog_period").value, self._watchdog)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(f"bridge on {interface}:{channel}, V_max {self._v_max} mA, "
                               f"angle frame 0x{self._protocol.angle_frame_id:X}, valve frame "
                               f"0x{self._protocol.valve_frame_id:X}")

    # ------------------------------------------------------------------------------- bus
    def _open(self) -> None:
        """Open the bus and start receiving (raises BusError)."""
        interface, channel, bitrate = self._bus_args
        self._bus = open_bus(interface, channel, bitrate,
                             preserve_timestamps=interface == "virtual")
        listener = FrameListener(self._on_frame, lambda exc: self._bus_failed(
            f"receive failed: {type(exc).__name__}: {exc}"))
        self._notifier = can.Notifier(self._bus, [listener], timeout=0.05)

    def _release(self) -> None:
        notifier, bus = self._notifier, self._bus
        self._notifier = None
        with self._lock:
            self._bus = None
        if notifier is not None:
            notifier.stop(timeout=0.2)
        if bus is not None:
            try:
                bus.shutdown()
            except Exception:  # noqa: BLE001 - a broken bus may fail to shut down too
                pass

    def _bus_failed(self, reason: str) -> None:
        """Mark the bus as down (any thread); the watchdog re-opens it."""
        with self._lock:
            if self._bus_failure:
                return
            self._bus_failure = reason
            self._counts["bus_failures"] += 1
        self.get_logger().error(f"CAN bus failed: {reason}; zero current, reconnecting every "
                                f"{self.get_parameter('reconnect_period').value} s")

    def _reconnect(self, now: float) -> None:
        """Try once to re-open a failed bus (watchdog, executor thread)."""
        if self._next_reconnect is not None and now < self._next_reconnect:
            return
        self._next_reconnect = now + self.get_parameter("reconnect_period").value
        try:
            self._send(0.0, force=True)   # if the bus still takes frames, the valve closes
        except Exception:  # noqa: BLE001 - the bus is down; best effort only
            pass
        self._release()
        self._counts["reconnect_attempts"] += 1
        try:
            self._open()
        except Exception as exc:  # noqa: BLE001 - BusError, OSError, CanError: try again later
            self.get_logger().warning(f"CAN bus re-open failed: {exc}",
                                      throttle_duration_sec=5.0)
            return
        with self._lock:
            self._bus_failure = ""
            self._send_failures = 0
            self._last_angle = None      # the sensor must prove itself alive again
            self._last_counter = None
        self._next_reconnect = None
        self._counts["reconnects"] += 1
        self.get_logger().info("CAN bus re-opened")

    # ------------------------------------------------------------------------ parameters
    def _on_set_parameters(self, params):
        for param in params:
            if param.name in ("cmd_timeout", "sensor_timeout") and not math.isfinite(param.value):
                return SetParametersResult(successful=False, reason=f"{param.name} must be "
                                           "finite")
        return SetParametersResult(successful=True)

    # ---------------------------------------------------------------------------- frames in
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_frame(self, msg: can.Message) -> None:
        """Decode one received frame (python-can notifier thread)."""
        if msg.is_error_frame:
            self._counts["error_frames"] += 1
            return
        if msg.arbitration_id != self._protocol.angle_frame_id:
            if msg.arbitration_id != self._protocol.valve_frame_id:
                self._counts["unknown_id"] += 1
            return
        try:
            sample = self._protocol.decode_angle(msg)
        except ProtocolError as exc:
            self._counts[f"rejected_{exc.reason}"] += 1
            return
        if self._stamp_from_frame and \
                self._now() - sample.timestamp > self.get_parameter("sensor_timeout").value:
            self._counts["rejected_late"] += 1   # taken longer than the sensor timeout: stale
            return
        with self._lock:
            if self._last_counter is not None:
                delta = counter_delta(self._last_counter, sample.counter)
                if delta == 0:
                    self._counts["duplicate"] += 1
                    return
                if delta > 128:
                    self._out_of_order_run += 1
                    if self._out_of_order_run < RESYNC_AFTER:
                        self._counts["out_of_order"] += 1
                        return
                    self._counts["resync"] += 1
                elif delta > 1:
                    self._counts["missed"] += delta - 1
            self._out_of_order_run = 0
            self._last_counter = sample.counter
            t = sample.timestamp if self._stamp_from_frame else self._now()
            rate = 0.0
            if self._last_angle is not None and t > self._last_angle[0]:
                rate = (sample.angle - self._last_angle[1]) / (t - self._last_angle[0])
            self._last_angle = (t, sample.angle)
            self._counters[int(round(t * 1e9))] = sample.counter
            while len(self._counters) > COUNTER_MEMORY:
                self._counters.popitem(last=False)
            self._counts["angle_frames"] += 1
            valve = self._last_cmd
            stale = self._command_stale(t)
        self._angle_pub.publish(angle_message(sec_to_stamp(t), sample.angle, rate, valve))
        if stale:
            self._send_zero_once()

    def _command_stale(self, t: float) -> bool:
        timeout = self.get_parameter("cmd_timeout").value
        return self._last_cmd_stamp is not None and t - self._last_cmd_stamp > timeout

    # -------------------------------------------------------------------------- frames out
    def _on_command(self, msg: JointState) -> None:
        if self._closed:
            return
        if len(msg.effort) != 1:
            self._counts["rejected_command_shape"] += 1
            return
        u = float(msg.effort[0])
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        with self._lock:
            self._last_cmd_stamp = stamp_to_sec(msg.header.stamp)
            answering = self._counters.get(stamp_ns)
        if not math.isfinite(u):
            self._counts["rejected_command_nan"] += 1
            self._send(0.0, answering)
            return
        if abs(u) > 1.0:
            self._counts["clipped_command"] += 1
            u = max(-1.0, min(1.0, u))
        self._sent_zero_for_stale = False
        self._send(u, answering)

    def _send(self, u: float, counter=None, force: bool = False) -> None:
        """Send a valve frame; its counter names the angle frame it answers (default: latest).

        While the bus is failed only zero frames go out, and only when `force`d (reconnect).
        """
        with self._lock:
            if self._bus_failure and not (force and u == 0.0):
                return
            if counter is None:
                counter = self._last_counter if self._last_counter is not None else 0
            self._last_cmd = u
            bus = self._bus
        if bus is None:      # released while it is re-opened
            return
        frame = self._protocol.encode_valve(u * self._v_max, counter, enable=u != 0.0,
                                            timestamp=self._now())
        try:
            bus.send(frame, timeout=0.01)
            self._counts["valve_frames"] += 1
            self._send_failures = 0
        except (can.CanError, OSError) as exc:
            self._counts["send_errors"] += 1
            self._send_failures += 1
            self.get_logger().error(f"cannot send valve frame: {exc}",
                                    throttle_duration_sec=1.0)
            if self._send_failures >= SEND_FAILURES:
                self._bus_failed(f"{self._send_failures} sends in a row failed: {exc}")

    def _send_zero_once(self) -> None:
        if not self._sent_zero_for_stale:
            self._sent_zero_for_stale = True
            self._counts["stale_command_zero"] += 1
            self._send(0.0)

    def _watchdog(self) -> None:
        """Send zero while the command is stale or the sensor is silent (node clock)."""
        if self._closed:
            return
        now = self._now()
        if self._bus_failure:
            self._reconnect(now)
            return
        with self._lock:
            silent = (self._last_angle is not None and
                      now - self._last_angle[0] > self.get_parameter("sensor_timeout").value)
            stale = self._last_cmd_stamp is not None and self._command_stale(
                self._last_angle[0] if self._last_angle else now)
        if silent:
            self._counts["sensor_silent_zero"] += 1
            self._send(0.0)
        elif stale:
            self._send(0.0)

    # -------------------------------------------------------------------------- reporting
    def counts(self) -> dict:
        """Return a copy of the frame and fault counters."""
        return dict(self._counts)

    def _publish_diagnostics(self) -> None:
        failure = self._bus_failure
        self._bus_state = "FAILED" if failure else bus_state_name(self._bus)
        now = self._now()
        age = None if self._last_angle is None else now - self._last_angle[0]
        level, message = DiagnosticStatus.OK, "ok"
        if failure:
            level, message = DiagnosticStatus.ERROR, f"CAN bus failed: {failure}; reconnecting"
        elif age is None:
            level, message = DiagnosticStatus.WARN, "no angle frame yet"
        elif age > self.get_parameter("sensor_timeout").value:
            level, message = DiagnosticStatus.ERROR, f"angle sensor silent for {age:.3f} s"
        elif self._bus_state in ("ERROR", "PASSIVE"):
            level, message = DiagnosticStatus.ERROR, f"CAN bus {self._bus_state}"
        values = {"bus_state": self._bus_state, "last_command": f"{self._last_cmd:.4f}"}
        values.update({k: v for k, v in sorted(self._counts.items())})
        self._diag_pub.publish(diagnostics_message(
            self, status_message("steertune/can_bridge", level, message, values)))

    def close(self) -> None:
        """Send zero current and release the bus (idempotent)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._send(0.0, force=True)
        except Exception:  # noqa: BLE001 - a failed zero must not prevent releasing the bus
            pass
        self._release()

    def destroy_node(self):
        self.close()
        return super().destroy_node()


def main(args=None):
    return spin_node(CanBridge, args)
