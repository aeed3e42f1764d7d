"""Recorder: every steering topic plus the raw CAN frames both ways into a rosbag2 MCAP bag.

ROS topics are taken serialized (``raw=True``) and written as the CDR rclpy produced. The CAN
frames are read by a listen-only bus object of the recorder's own on the same channel (like
candump), so the bag also holds frames the bridge rejected; angle-sensor frames go to
``/can/rx`` and valve frames to ``/can/tx`` as ``can_msgs/msg/Frame``. The bag is flushed every
second, so a crash loses at most about a second; a bag whose writer was killed can be rescued
with ``python -m steertune_ros.bag.reader recover <bag>/<file>.mcap <out>.mcap`` (see README).
A write error (disk full, unwritable) is reported on /diagnostics and never stops the loop. A
message or frame the bag cannot encode (a CAN FD frame with more than 8 data bytes, a time
stamp before the epoch) is dropped and counted (``dropped`` on /diagnostics); closing always
finalises the bag.
"""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

import can
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.qos import HistoryPolicy, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, String

from .base import SteertuneNode
from ..bag.writer import BagError, BagWriter
from ..canbus.bus import BusError, FrameListener, open_bus, release_bus
from ..canbus.protocol import SteeringProtocol
from .interfaces import (ANGLE_TOPIC, CONTROL_QOS, CONTROLLER_OUTPUT_TOPIC, LATCHED_QOS,
                         RAMP_DATA_TOPIC, REFERENCE_QOS, REFERENCE_TOPIC, STEP_DATA_TOPIC,
                         NO_QOS_EVENTS_PUB, NO_QOS_EVENTS_SUB, TUNER_SUMMARY_TOPIC,
                         VALIDATION_TOPIC, VALVE_CMD_TOPIC, diagnostics_message, status_message)
from ..topics import (BRIDGE_CONFIG_TOPIC, CAN_RX_TOPIC, CAN_TX_TOPIC, CONFIG_TOPIC, STATUS_TOPIC,
                      TUNER_STATUS_TOPIC, node_topic)
from .spin import spin_node

__all__ = ["Recorder", "RECORDED_TOPICS", "default_bag_name", "CAN_RX_TOPIC", "CAN_TX_TOPIC",
           "main"]

RECORD_DEPTH = 5000  # samples queued per topic while the recorder is busy (50 s at 100 Hz)


RECORDED_TOPICS = (
    (ANGLE_TOPIC, JointState, CONTROL_QOS),
    (VALVE_CMD_TOPIC, JointState, CONTROL_QOS),
    (REFERENCE_TOPIC, Float64, REFERENCE_QOS),
    (CONTROLLER_OUTPUT_TOPIC, Float64MultiArray, CONTROL_QOS),
    (RAMP_DATA_TOPIC, Float64MultiArray, LATCHED_QOS),
    (STEP_DATA_TOPIC, Float64MultiArray, LATCHED_QOS),
    (TUNER_SUMMARY_TOPIC, String, LATCHED_QOS),
    (VALIDATION_TOPIC, String, LATCHED_QOS),
    (node_topic("ramp_experiment", STATUS_TOPIC), DiagnosticStatus, LATCHED_QOS),
    (node_topic("step_experiment", STATUS_TOPIC), DiagnosticStatus, LATCHED_QOS),
    (node_topic("controller", STATUS_TOPIC), DiagnosticStatus, LATCHED_QOS),
    (TUNER_STATUS_TOPIC, DiagnosticStatus, LATCHED_QOS),
    (BRIDGE_CONFIG_TOPIC, String, LATCHED_QOS),
    (node_topic("ramp_experiment", CONFIG_TOPIC), String, LATCHED_QOS),
    (node_topic("step_experiment", CONFIG_TOPIC), String, LATCHED_QOS),
    ("/diagnostics", DiagnosticArray, 10),
)
"""(topic, type, QoS) of every ROS topic the recorder writes."""


def _type_name(msg_type) -> str:
    module = msg_type.__module__.split(".")[0]
    return f"{module}/msg/{msg_type.__name__}"


def _qos_yaml(qos) -> str:
    if isinstance(qos, int):
        return ""
    durability = "transient_local" if qos.durability.name.lower() == "transient_local" \
        else "volatile"
    return ("- history: keep_last\n"
            f"  depth: {qos.depth}\n"
            f"  reliability: {qos.reliability.name.lower()}\n"
            f"  durability: {durability}\n"
            "  deadline:\n    sec: 0\n    nsec: 0\n"
            "  lifespan:\n    sec: 0\n    nsec: 0\n"
            "  liveliness: automatic\n"
            "  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n"
            "  avoid_ros_namespace_conventions: false\n")


def _recording_qos(qos):
    """The publisher's QoS with a deep history: a busy recorder must queue, not drop."""
    if isinstance(qos, int):
        return max(qos, RECORD_DEPTH)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(qos.depth, RECORD_DEPTH),
                      reliability=qos.reliability, durability=qos.durability)


def default_bag_name() -> str:
    """``run_<UTC time>``: the bag directory of a run that names none."""
    return time.strftime("run_%Y%m%d_%H%M%S", time.gmtime())


class Recorder(SteertuneNode):
    """Write the run to ``<output_dir>/<bag_name>/`` (metadata.yaml + MCAP)."""

    def __init__(self, **kwargs):
        super().__init__("recorder", **kwargs)
        ro = dict(read_only=True)
        self.declare_parameter("output_dir", "runs", ParameterDescriptor(
            description="Directory that receives the bag directories", **ro))
        self.declare_parameter("bag_name", "", ParameterDescriptor(
            description="Bag directory name ('' = run_<UTC time>)", **ro))
        self.declare_parameter("interface", "socketcan", ParameterDescriptor(
            description="python-can interface to sniff raw frames on ('' = no raw frames)",
            **ro))
        self.declare_parameter("channel", "can0", ParameterDescriptor(
            description="CAN channel to sniff", **ro))
        self.declare_parameter("dbc_file", "", ParameterDescriptor(
            description="DBC for the frame IDs ('' = the package's steering.dbc)", **ro))
        p = self.get_parameter
        name = p("bag_name").value or default_bag_name()
        self.path = Path(p("output_dir").value) / name
        self.errors = 0
        self.dropped = 0          # messages and frames the bag cannot encode
        self.last_error = ""
        self._lock = threading.Lock()
        self._writer = BagWriter(self.path)  # BagError here: cannot record, refuse to start
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10,
                                               event_callbacks=NO_QOS_EVENTS_PUB)
        for topic, msg_type, qos in RECORDED_TOPICS:
            self._writer.add_topic(topic, _type_name(msg_type), qos_profiles=_qos_yaml(qos))
            self.create_subscription(msg_type, topic, self._writer_callback(topic),
                                     _recording_qos(qos), raw=True,
                                     event_callbacks=NO_QOS_EVENTS_SUB)
        self._bus = None
        self._notifier = None
        interface = p("interface").value
        if interface:
            protocol = SteeringProtocol(p("dbc_file").value or None)
            self._rx_id, self._tx_id = protocol.angle_frame_id, protocol.valve_frame_id
            for topic in (CAN_RX_TOPIC, CAN_TX_TOPIC):
                self._writer.add_topic(topic, "can_msgs/msg/Frame")
            try:
                self._bus = open_bus(interface, p("channel").value)
            except BusError as exc:
                self._fail(f"cannot sniff CAN frames: {exc}")
            else:
                listener = FrameListener(self._on_frame, lambda exc: self._fail(
                    f"cannot sniff CAN frames: {type(exc).__name__}: {exc}"))
                self._notifier = can.Notifier(self._bus, [listener], timeout=0.05)
        self.create_timer(1.0, self._tick)
        self.get_logger().info(f"recording to {self.path}")
        self.built()

    # ------------------------------------------------------------------------------ writing
    def _writer_callback(self, topic):
        def callback(data: bytes) -> None:
            self._write(topic, data, self.get_clock().now().nanoseconds)
        return callback

    def _write(self, topic, data, stamp_ns) -> None:
        with self._lock:
            if self._writer.closed:
                return
            try:
                self._writer.write(topic, data, stamp_ns)
            except ValueError:
                self.dropped += 1
            except BagError as exc:
                self._fail(str(exc))

    def _on_frame(self, msg: can.Message) -> None:
        if msg.arbitration_id == self._rx_id:
            topic = CAN_RX_TOPIC
        elif msg.arbitration_id == self._tx_id:
            topic = CAN_TX_TOPIC
        else:
            topic = CAN_RX_TOPIC  # unknown frames are kept too: they are evidence
        stamp_ns = int(round(msg.timestamp * 1e9))
        with self._lock:
            if self._writer.closed:
                return
            try:
                self._writer.write_can_frame(
                    topic, stamp_ns=stamp_ns, can_id=msg.arbitration_id, data=bytes(msg.data),
                    is_extended=msg.is_extended_id, is_rtr=msg.is_remote_frame,
                    is_error=msg.is_error_frame, dlc=msg.dlc, frame_id=str(msg.channel or ""))
            except ValueError:
                self.dropped += 1     # not a classic CAN frame can_msgs/msg/Frame can hold
            except BagError as exc:
                self._fail(str(exc))

    def _fail(self, reason: str) -> None:
        self.errors += 1
        if reason != self.last_error:
            self.get_logger().error(f"recording error: {reason}")
        self.last_error = reason

    @property
    def healthy(self) -> bool:
        """True while nothing failed to be written."""
        return self.errors == 0

    def _tick(self) -> None:
        with self._lock:
            if not self._writer.closed:
                try:
                    self._writer.flush()
                except BagError as exc:
                    self._fail(str(exc))
            count = self._writer.message_count
        level = DiagnosticStatus.OK if self.healthy else DiagnosticStatus.ERROR
        self._diag_pub.publish(diagnostics_message(self, status_message(
            "steertune/recorder", level, self.last_error or "recording",
            {"path": str(self.path), "messages": count, "errors": self.errors,
             "dropped": self.dropped})))

    def close(self) -> None:
        """Stop sniffing and finalise the bag (idempotent; the bag is finalised whatever fails)."""
        try:
            if self._notifier is not None:
                notifier, self._notifier = self._notifier, None
                notifier.stop(timeout=0.2)
            if self._bus is not None:
                bus, self._bus = self._bus, None
                # Frames still queued (the bridge's last zero-current frame among them) go in.
                try:
                    while (msg := bus.recv(timeout=0.0)) is not None:
                        self._on_frame(msg)
                except (can.CanError, OSError) as exc:   # a failed bus: keep what was written
                    self._fail(f"cannot sniff CAN frames: {exc}")
                finally:
                    release_bus(bus)
        finally:
            with self._lock:
                try:
                    self._writer.close()
                except BagError as exc:
                    self._fail(str(exc))

    def teardown(self) -> None:
        self.close()


def main(args=None):
    return spin_node(Recorder, args)


if __name__ == "__main__":
    sys.exit(main())
