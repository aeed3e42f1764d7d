"""CAN bridge: angle sensor frames in, valve current frames out, guarded by the safety supervisor.

Frames are decoded and encoded from the DBC (config/steering.dbc by default); the bus only
delivers the DBC's two identifiers (kernel ``can_filters`` on socketcan, python-can's filter
elsewhere). Every angle frame passes the supervisor (`steertune_ros.canbus.supervisor`: status,
alive counter, payload conflicts, sensor period) before it is published on ``/steering/angle``;
every command on ``/steering/valve_cmd`` passes it before it reaches the valve: only the writer
that holds the arm (claimed on that topic, announced on ``/steering/valve_arm``), answering a
sample the bridge published, within the articulation window (``angle_min``, ``angle_max``,
``margin``). Anything else is zero current or no frame, counted, and an ERROR on /diagnostics.

The bridge also sends zero current when the holder's newest command is older than
``cmd_timeout`` (checked on every angle frame and by a watchdog timer), when no angle frame
arrived for ``sensor_timeout`` (and for every command decided then), on a non-finite command,
and on shutdown. Nothing but zero goes out until a commander holds the arm. The safety
parameters are read-only, except the two timeouts, which may only be tightened at run time.
All timing is on the node clock, so ``use_sim_time`` works. Only the control-step latency
reported on /diagnostics (from an angle frame's arrival to the valve frame answering it,
`steertune_ros.canbus.latency`) is taken on the monotonic wall clock, for samples that arrive
while a commander holds the arm: a measurement of the computer, nothing decides on it.

Valve decisions and the frames that carry them are one step (``_valve_lock``): the command a
commander sent, a fault the receive thread detects, the watchdog's zero and the zero on close
are each decided and sent before another of them is decided. So a command decided before a
fault cannot reach the valve after the fault's zero current, and nothing follows the zero on
close.

A bus that fails (receive raises, e.g. the interface went down or bus-off; or ``SEND_FAILURES``
sends in a row fail) is reported on /diagnostics as an ERROR with the cause; the bridge tries
to send zero current and re-opens the bus every ``reconnect_period`` until it works again. No
command is forwarded while the bus is down, and after it is back the sensor must prove itself
again and the commanders, which saw the angle go stale, must be started or armed again.
"""

from __future__ import annotations

import collections
import sys
import threading
import time

import can
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor, SetParametersResult
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from .base import SteertuneNode, float_descriptor
from ..canbus.bus import BoundedReceiver, bus_state_name, open_bus, release_bus
from ..canbus.latency import LatencyHistogram
from ..canbus.protocol import ProtocolError, SteeringProtocol
from ..canbus.supervisor import ValveSupervisor
from .spin import spin_node
from .interfaces import (ANGLE_TOPIC, CLAIM, CONFIG_TOPIC, CONTROL_QOS, LATCHED_QOS,
                         NO_QOS_EVENTS_PUB, NO_QOS_EVENTS_SUB, RELEASE, VALVE_ARM_TOPIC,
                         VALVE_CMD_TOPIC, angle_message, config_message, diagnostics_message,
                         sec_to_stamp, status_message)
from ..topics import BRIDGE_STATUS_NAME
from .vehicle import V_MAX_MA, declare_window, loosened, window_of

__all__ = ["CanBridge", "SAFETY_EVENTS", "main"]

SEND_FAILURES = 3  # consecutive failed sends after which the bus counts as failed
TIGHTEN_ONLY = ("cmd_timeout", "sensor_timeout")  # safety timeouts: run-time changes may shrink
# Counters that make the diagnostic level ERROR in the period they grow (each its own cause).
SAFETY_EVENTS = (
    "rejected_foreign_command", "rejected_claim", "rejected_release", "rejected_future_stamp",
    "rejected_unknown_stamp", "rejected_stale_command", "rejected_command_nan",
    "rejected_command_shape", "blocked_untrusted", "blocked_silent_sensor", "window_blocked",
    "arm_revoked", "counter_conflict", "counter_jump", "counter_backward", "foreign_valve_frame",
    "period_fault", "rejected_late", "rejected_bad_crc", "rejected_bad_dlc",
    "rejected_out_of_range", "rejected_status_fault", "rejected_not_finite",
    "rejected_decode_error", "sensor_silent_zero", "stale_command_zero", "rx_dropped",
)


def _source(info) -> bytes:
    """The identity of a command's writer: its DDS publisher GID (empty if rmw gives none)."""
    gid = (info or {}).get("publisher_gid") or {}
    return bytes(gid.get("data", b""))


class CanBridge(SteertuneNode):
    """Bridge between the steering CAN bus and the ``/steering/*`` topics."""

    def __init__(self, **kwargs):
        super().__init__("can_bridge", **kwargs)
        ro = dict(read_only=True)
        self.declare_parameter("vehicle_name", "", ParameterDescriptor(
            description="Name of the vehicle on this bus (recorded, shown in reports)", **ro))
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
        self.declare_parameter("v_max_ma", V_MAX_MA, float_descriptor(
            "Valve current at a normalised command of 1 [mA]", 1.0, 3000.0, **ro))
        self.declare_parameter("cmd_timeout", 0.1, float_descriptor(
            "A command older than this is stale and zero current is sent [s]; may only be "
            "lowered at run time", 0.005, 5.0))
        self.declare_parameter("sensor_timeout", 0.1, float_descriptor(
            "No angle frame for this long: sensor silent, zero current [s]; may only be "
            "lowered at run time", 0.005, 5.0))
        declare_window(self)
        self.declare_parameter("watchdog_period", 0.01, float_descriptor(
            "Period of the zero-current watchdog [s]", 0.001, 1.0, **ro))
        self.declare_parameter("reconnect_period", 1.0, float_descriptor(
            "Interval of re-open attempts while the bus is failed [s]", 0.05, 60.0))
        self.declare_parameter("stamp_source", "frame", ParameterDescriptor(
            description="Angle stamps from the CAN frame timestamp ('frame': kernel receive "
                        "time on socketcan, recorded/simulated time in replay and simulation; "
                        "a frame older than sensor_timeout on arrival is rejected as late) "
                        "or from the node clock at reception ('receive')", **ro))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(lambda params: self._timeouts_changed())

        p = self.get_parameter
        dbc = p("dbc_file").value or None
        self._v_max = float(p("v_max_ma").value)
        self._stamp_from_frame = p("stamp_source").value == "frame"
        if p("stamp_source").value not in ("frame", "receive"):
            raise ValueError("stamp_source must be 'frame' or 'receive'")
        self._protocol = SteeringProtocol(dbc)
        cycle = self._protocol.angle_cycle_time
        if cycle is None:
            raise ValueError("the DBC gives the angle frame no GenMsgCycleTime")
        self._lock = threading.Lock()        # state shared by the receive and executor threads
        # Held from a valve decision to its frame being sent (outside `_lock`, never inside it).
        self._valve_lock = threading.RLock()
        self._supervisor = ValveSupervisor(
            cycle, window_of(self), p("cmd_timeout").value, p("sensor_timeout").value,
            self._protocol.status_choices)
        self._counts = self._supervisor.counts       # one set of counters for the node
        self._reported = collections.Counter()      # counts at the previous diagnostics
        self._last_counter = None
        self._received = {}              # counter -> monotonic arrival of an armed sample
        self._latency = LatencyHistogram()   # angle frame in -> the valve frame answering it
        self._last_angle = None          # (t, angle) of the newest published sample
        self._last_cmd = 0.0
        self._sent_zero_for_stale = False
        self._bus_state = "UNKNOWN"
        self._bus_failure = ""           # why the bus is down ('' while it works)
        self._send_failures = 0          # consecutive failed sends
        self._next_reconnect = None      # node-clock time of the next re-open attempt
        self._closed = False

        self._angle_pub = self.create_publisher(JointState, ANGLE_TOPIC, CONTROL_QOS,
                                                event_callbacks=NO_QOS_EVENTS_PUB)
        self._arm_pub = self.create_publisher(String, VALVE_ARM_TOPIC, LATCHED_QOS,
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
        self._receiver = None
        self._rx_dropped_before = 0      # frames the receive queues of released buses dropped
        self._open()
        self.create_timer(p("watchdog_period").value, self._watchdog)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(f"bridge on {interface}:{channel}, V_max {self._v_max} mA, "
                               f"angle frame 0x{self._protocol.angle_frame_id:X}, valve frame "
                               f"0x{self._protocol.valve_frame_id:X}")
        self.built()

    # ------------------------------------------------------------------------------- bus
    def _can_filters(self) -> list[dict]:
        """Receive only the DBC's angle and valve identifiers (kernel filters on socketcan).

        The filters match the identifier bits only, not the frame format: a frame with the right
        bits in the other format reaches the decoder and is rejected and counted there.
        """
        return [{"can_id": frame_id, "can_mask": 0x1FFFFFFF if frame_id > 0x7FF else 0x7FF}
                for frame_id in (self._protocol.angle_frame_id, self._protocol.valve_frame_id)]

    def _open(self) -> None:
        """Open the bus and start receiving (raises BusError)."""
        interface, channel, bitrate = self._bus_args
        self._bus = open_bus(interface, channel, bitrate,
                             preserve_timestamps=interface == "virtual",
                             can_filters=self._can_filters())
        self._receiver = BoundedReceiver(self._bus, self._on_frame, lambda exc: self._bus_failed(
            f"receive failed: {type(exc).__name__}: {exc}"))

    def _release(self) -> None:
        receiver, bus = self._receiver, self._bus
        self._receiver = None
        with self._lock:
            self._bus = None
        if receiver is not None:
            receiver.stop(timeout=0.2)
            self._rx_dropped_before += receiver.dropped
        if bus is not None:
            release_bus(bus)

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
        with self._valve_lock, self._lock:
            self._bus_failure = ""
            self._send_failures = 0
            self._last_angle = None      # the sensor must prove itself alive again
            self._last_counter = None
            self._supervisor.forget_sensor("bus re-opened: sensor not verified yet")
        self._announce_arm_events()
        self._next_reconnect = None
        self._counts["reconnects"] += 1
        self.get_logger().info("CAN bus re-opened")

    # ------------------------------------------------------------------------ parameters
    def _on_set_parameters(self, params):
        problem = loosened(self, params, TIGHTEN_ONLY)
        return SetParametersResult(successful=not problem, reason=problem)

    def _timeouts_changed(self) -> None:
        with self._lock:
            self._supervisor.cmd_timeout = self.get_parameter("cmd_timeout").value
            self._supervisor.sensor_timeout = self.get_parameter("sensor_timeout").value

    # ---------------------------------------------------------------------------- frames in
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_frame(self, msg: can.Message) -> None:
        """Handle one received frame (the bus reader's thread); count it when done."""
        try:
            self._handle_frame(msg, time.perf_counter())
        finally:
            self._counts["rx_frames"] += 1

    def _handle_frame(self, msg: can.Message, received: float) -> None:
        if msg.is_error_frame:
            self._counts["error_frames"] += 1
            return
        if msg.arbitration_id == self._protocol.valve_frame_id:
            with self._valve_lock:
                with self._lock:          # the bridge does not receive its own frames
                    self._supervisor.on_foreign_valve_frame()
                self._zero_while_untrusted()
            self._announce_arm_events()
            return
        if msg.arbitration_id != self._protocol.angle_frame_id:
            self._counts["unknown_id"] += 1     # only where the bus filter lets it through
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
        t = sample.timestamp if self._stamp_from_frame else self._now()
        with self._valve_lock:
            with self._lock:
                rate = self._supervisor.on_angle(sample.counter, bytes(msg.data), sample.status,
                                                 t, sample.angle)
                if rate is not None:
                    self._last_counter = sample.counter
                    if self._supervisor.holder is not None:  # a control step, not an idle wait
                        self._received[sample.counter] = received
                    else:                                    # an older sample's, never answered
                        self._received.pop(sample.counter, None)
                    self._last_angle = (t, sample.angle)
                    self._counts["angle_frames"] += 1
                    valve = self._last_cmd
            if rate is None:
                self._zero_while_untrusted(sample.counter)
        if rate is None:
            self._announce_arm_events()
            return
        self._angle_pub.publish(angle_message(sec_to_stamp(t), sample.angle, rate, valve))
        with self._valve_lock:
            if self._command_stale(t):
                self._send_zero_once()

    def _zero_while_untrusted(self, counter=None) -> None:
        """Answer a withheld frame (caller holds `_valve_lock`): zero current while the
        supervisor distrusts the sensor (every such frame, so a lockstep simulator advances and
        an amplifier stays at zero)."""
        if not self._supervisor.trusted and (counter is not None or self._last_cmd != 0.0):
            self._send(0.0, counter)

    def _command_stale(self, t: float) -> bool:
        last = self._supervisor.last_command
        return last is not None and t - last > self.get_parameter("cmd_timeout").value

    # -------------------------------------------------------------------------- frames out
    def _on_command(self, msg: JointState, info) -> None:
        """Handle one command, claim or release (executor thread); count it when done.

        `info` is rclpy's MessageInfo (the callback takes two arguments): its publisher GID
        names the writer.
        """
        try:
            self._handle_command(msg, info)
        finally:
            self._counts["commands"] += 1

    def _handle_command(self, msg: JointState, info) -> None:
        if len(msg.effort) != 1:
            self._counts["rejected_command_shape"] += 1
            return
        with self._valve_lock:
            if not self._closed:
                self._decide_and_send(msg, _source(info))
        self._announce_arm_events()

    def _decide_and_send(self, msg: JointState, source: bytes) -> None:
        """Pass one command, claim or release through the supervisor and send what it allows
        (caller holds `_valve_lock`: no fault's zero can come between decision and frame)."""
        kind = msg.header.frame_id
        if kind in (CLAIM, RELEASE):
            name = msg.name[0] if len(msg.name) == 1 else "?"
            with self._lock:
                if kind == CLAIM:
                    self._supervisor.claim(source, name)
                else:
                    self._supervisor.release(source)
            return
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        with self._lock:
            decision = self._supervisor.command(source, stamp_ns, float(msg.effort[0]),
                                                self._now())
        if not decision.send:
            return
        if decision.u != 0.0:
            self._sent_zero_for_stale = False
        self._send(decision.u, decision.counter)
        if decision.counter is not None:
            with self._lock:                  # the first answer to a sample is its latency
                received = self._received.pop(decision.counter, None)
                if received is not None:
                    self._latency.add(time.perf_counter() - received)

    def _announce_arm_events(self) -> None:
        with self._lock:
            events, self._supervisor.events = self._supervisor.events, []
        for event, commander, reason in events:
            self._arm_pub.publish(String(data=yaml.safe_dump(
                {"event": event, "commander": commander, "reason": reason}, sort_keys=False)))
            if event in ("refused", "revoked"):
                self.get_logger().error(f"valve arm {event} for {commander}: {reason}")

    def _send(self, u: float, counter=None, force: bool = False) -> None:
        """Send a valve frame; its counter names the angle frame it answers (default: latest).

        While the bus is failed only zero frames go out, and only when `force`d (reconnect).
        Frames go out one at a time in the order they were decided (`_valve_lock`).
        """
        with self._valve_lock:
            self._send_locked(u, counter, force)

    def _send_locked(self, u: float, counter, force: bool) -> None:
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
        with self._valve_lock:
            with self._lock:
                silent = (self._last_angle is not None and
                          now - self._last_angle[0] > self.get_parameter("sensor_timeout").value)
                stale = self._command_stale(self._last_angle[0] if self._last_angle else now)
            if silent:
                self._counts["sensor_silent_zero"] += 1
                self._send(0.0)
            elif stale:
                self._send(0.0)

    # -------------------------------------------------------------------------- reporting
    def counts(self) -> dict:
        """Return a copy of the frame and fault counters."""
        receiver = self._receiver
        with self._lock:
            dropped = self._rx_dropped_before + (receiver.dropped if receiver else 0)
            if dropped:
                self._counts["rx_dropped"] = dropped
            return dict(self._counts)

    @property
    def supervisor(self) -> ValveSupervisor:
        """The safety supervisor (read its state under no assumptions of thread safety)."""
        return self._supervisor

    def _publish_diagnostics(self) -> None:
        failure = self._bus_failure
        self._bus_state = "FAILED" if failure else bus_state_name(self._bus)
        now = self._now()
        age = None if self._last_angle is None else now - self._last_angle[0]
        counts = self.counts()
        with self._lock:
            fault, faulted = self._supervisor.fault, self._supervisor.faulted
            holder = self._supervisor.holder
        previous, self._reported = self._reported, collections.Counter(counts)
        grown = sorted(k for k in SAFETY_EVENTS if counts.get(k, 0) > previous[k])
        level, message = DiagnosticStatus.OK, "ok"
        if failure:
            level, message = DiagnosticStatus.ERROR, f"CAN bus failed: {failure}; reconnecting"
        elif faulted:
            level, message = DiagnosticStatus.ERROR, f"sensor not trusted: {fault}"
        elif grown:
            level, message = DiagnosticStatus.ERROR, "rejected: " + ", ".join(
                f"{k} +{counts[k] - previous[k]}" for k in grown)
        elif age is None:
            level, message = DiagnosticStatus.WARN, "no angle frame yet"
        elif age > self.get_parameter("sensor_timeout").value:
            level, message = DiagnosticStatus.ERROR, f"angle sensor silent for {age:.3f} s"
        elif fault:
            level, message = DiagnosticStatus.WARN, fault
        elif self._bus_state in ("ERROR", "PASSIVE"):
            level, message = DiagnosticStatus.ERROR, f"CAN bus {self._bus_state}"
        values = {"bus_state": self._bus_state, "last_command": f"{self._last_cmd:.4f}",
                  "armed_for": holder[1] if holder else ""}
        values.update({k: v for k, v in sorted(counts.items())})
        with self._lock:
            values.update(self._latency.diagnostic_values())
        self._diag_pub.publish(diagnostics_message(
            self, status_message(BRIDGE_STATUS_NAME, level, message, values)))

    def close(self) -> None:
        """Send zero current and release the bus (idempotent)."""
        with self._valve_lock:       # no command decided before the close follows its zero
            if self._closed:
                return
            self._closed = True
            try:
                self._send(0.0, force=True)
            except Exception:  # noqa: BLE001 - a failed zero must not prevent releasing the bus
                pass
        self._release()

    def teardown(self) -> None:
        self.close()


def main(args=None):
    return spin_node(CanBridge, args)


if __name__ == "__main__":
    sys.exit(main())
