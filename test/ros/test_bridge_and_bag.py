"""CanBridge against a test-side sensor and valve on a python-can virtual bus, and the Recorder.

The test plays the angle sensor (frames built with `SteeringProtocol.encode_angle`, sent on a
``preserve_timestamps`` virtual bus so the frame timestamp reaches the bridge) and the valve
amplifier (valve frames received and decoded with `decode_valve`). Frames the bridge must drop
are followed by a valid sentinel frame: the notifier handles frames in order, so once the
sentinel is published every earlier frame has been handled, and no sleep is needed to show that
nothing else was published. The bag the Recorder writes is read back with the package's
BagReader, with mcap + mcap_ros2 directly, and with rosbags, and all three must agree.
"""

from __future__ import annotations

import dataclasses
import math
import time

import can
import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from steertune_ros.bag.msgdefs import message_definition
from steertune_ros.bag.reader import BagReader
from steertune_ros.canbus.bus import open_bus
from steertune_ros.canbus.latency import HISTOGRAM_KEY, decode
from steertune_ros.canbus.protocol import SteeringProtocol
from steertune_ros.nodes.can_bridge import CanBridge
from steertune_ros.canbus.supervisor import PERIOD_MIN_FRAMES, TRUST_AFTER
from steertune_ros.nodes.interfaces import (ANGLE_TOPIC, CLAIM, CONTROL_QOS, JOINT_NAME,
                                            RELEASE, VALVE_CMD_TOPIC, valve_arm_message,
                                            valve_command_message)
from steertune_ros.nodes.recorder import CAN_RX_TOPIC, CAN_TX_TOPIC, Recorder
from steertune_ros.topics import BRIDGE_STATUS_NAME

V_MAX_MA = 550.0
# The bridge runs on the rig's clock (/clock at each angle frame's time, `Rig.publish_clock`),
# so no outcome depends on how fast the machine runs the test; its watchdog limits are far above
# the few samples a test step takes.
BRIDGE_PARAMS = {"interface": "virtual", "v_max_ma": V_MAX_MA, "cmd_timeout": 5.0,
                 "sensor_timeout": 5.0, "use_sim_time": True}
T0 = 1000.0     # simulated time of the rig's first angle frame [s]
PROTOCOL = SteeringProtocol()


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _stamp(t: float) -> Time:
    sec, nanosec = divmod(int(round(t * 1e9)), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


class Rig:
    """Bridge + test node (angle subscriber, command publisher, clock) + sensor/valve bus."""

    def __init__(self, ros, channel, extra_nodes=(), n_subscribers=1, n_cmd_subscribers=1):
        self.ros = ros
        self.bridge = ros.node(CanBridge, params={**BRIDGE_PARAMS, "channel": channel})
        self.node = ros.plain_node("test_vehicle")
        self.angles = []
        self.node.create_subscription(JointState, ANGLE_TOPIC, self.angles.append, CONTROL_QOS)
        self.cmd_pub = self.node.create_publisher(JointState, VALVE_CMD_TOPIC, CONTROL_QOS)
        self.clock_pub = self.node.create_publisher(Clock, "/clock", 10)
        self.bus = open_bus("virtual", channel, preserve_timestamps=True)
        self.counter = 0
        self.t = T0 - 0.01       # time of the newest angle frame
        self.clock = 0.0         # newest time on /clock (it never goes back)
        ros.spin(self.bridge, self.node, *extra_nodes)
        ros.wait_for(lambda: self.bridge._angle_pub.get_subscription_count() >= n_subscribers
                     and self.cmd_pub.get_subscription_count() >= n_cmd_subscribers
                     and self.clock_pub.get_subscription_count() >= 1,
                     "bridge topics to match")

    def close(self):
        self.bus.shutdown()

    # ------------------------------------------------------------------ sensor side
    def publish_clock(self, t: float) -> None:
        """Move the bridge's clock to `t` (never back)."""
        self.clock = max(self.clock, t)
        self.clock_pub.publish(Clock(clock=_stamp(self.clock)))

    def angle_frame(self, angle, counter=None) -> can.Message:
        """The next angle frame, 10 ms after the previous one; the clock moves to its time."""
        self.t += 0.01
        self.publish_clock(self.t)
        counter = self.counter if counter is None else counter
        return PROTOCOL.encode_angle(angle, counter, timestamp=self.t)

    def send(self, frame: can.Message) -> None:
        self.bus.send(frame)

    def send_angle(self, angle, counter=None) -> can.Message:
        """Send one valid angle frame (next counter by default); return it."""
        frame = self.angle_frame(angle, counter)
        if counter is None:
            self.counter = (self.counter + 1) % 256
        self.send(frame)
        return frame

    def wait_angles(self, n: int, what: str = "angle messages"):
        self.ros.wait_for(lambda: len(self.angles) >= n, f"{n} {what}")
        return self.angles[:n]

    # ------------------------------------------------------------------ valve side
    def claim(self) -> None:
        """Arm this test node's command writer at the bridge."""
        self.cmd_pub.publish(valve_arm_message(self.angles[-1].header.stamp, CLAIM,
                                               self.node.get_fully_qualified_name()))

    def arm_on_a_trusted_sensor(self) -> None:
        """Send angle frames one by one until the sensor period is verified, then arm."""
        for _ in range(PERIOD_MIN_FRAMES + 1):
            self.send_angle(0.1)
            self.wait_angles(len(self.angles) + 1)
        self.claim()
        self.ros.wait_for(lambda: self.bridge.supervisor.holder is not None, "the arm")

    def drive_armed(self, u: float) -> None:
        """Arm on a trusted sensor and see command `u` reach the valve."""
        self.arm_on_a_trusted_sensor()
        self.command(u)
        assert self.recv_valve()[1].current_ma == pytest.approx(u * V_MAX_MA, abs=0.1)

    def command(self, u: float, stamp=None) -> None:
        stamp = stamp if stamp is not None else self.angles[-1].header.stamp
        self.cmd_pub.publish(valve_command_message(stamp, u))

    def recv_valve(self, timeout: float = 10.0):
        """Return (frame, decoded fields) of the next valve frame on the bus."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.ros.check()
            frame = self.bus.recv(timeout=0.05)
            if frame is not None and frame.arbitration_id == PROTOCOL.valve_frame_id:
                return frame, PROTOCOL.decode_valve(frame)
        raise AssertionError(f"no valve frame within {timeout:.0f} s")


def _decoded_angle(frame: can.Message) -> float:
    return PROTOCOL.decode_angle(frame).angle


def test_bridge_angle_frames_commands_faults_and_close(ros, can_channel):
    rig = Rig(ros, can_channel)
    bridge = rig.bridge
    try:
        # Angle frames become /steering/angle with the frame's value and timestamp; the rate is
        # the change over the counter's sensor periods (the DBC cycle, 10 ms).
        values = [0.10, 0.11, 0.125, -0.2, 0.4] + [0.4] * PERIOD_MIN_FRAMES
        frames = []
        for a in values:                  # one at a time: the control QoS keeps 10
            frames.append(rig.send_angle(a))
            msgs = rig.wait_angles(len(frames))
        for i, (frame, msg) in enumerate(zip(frames, msgs)):
            assert list(msg.name) == [JOINT_NAME]
            assert msg.position[0] == _decoded_angle(frame)
            assert abs(msg.position[0] - values[i]) <= PROTOCOL.angle_resolution
            assert _ns(msg.header.stamp) == int(round(frame.timestamp * 1e9))
            assert msg.effort[0] == 0.0   # no command sent yet
            if i:
                rate = (_decoded_angle(frame) - _decoded_angle(frames[i - 1])) / 0.01
                assert msg.velocity[0] == pytest.approx(rate, rel=1e-6, abs=1e-9)
            else:
                assert msg.velocity[0] == 0.0
        assert bridge.counts()["angle_frames"] == len(frames)
        assert bridge.supervisor.trusted          # the period is verified

        # A command from a writer that holds no arm reaches no valve frame.
        rig.command(0.5)
        rig.command(0.0)
        rig.ros.wait_for(lambda: bridge.counts().get("rejected_foreign_command", 0) == 2,
                         "the unarmed commands to be rejected")
        assert bridge.counts().get("valve_frames", 0) == 0

        # Armed, a command becomes a valve frame: current = u * V_max, counter of its sample.
        rig.claim()
        last_counter = PROTOCOL.decode_angle(frames[-1]).counter
        for u, current, enable in ((0.5, 275.0, True), (-0.25, -137.5, True),
                                   (1.5, V_MAX_MA, True), (0.0, 0.0, False)):
            rig.command(u)
            frame, valve = rig.recv_valve()
            assert valve.current_ma == pytest.approx(current, abs=PROTOCOL.current_resolution)
            assert valve.enable is enable
            assert valve.counter == last_counter
        assert bridge.counts()["clipped_command"] == 1
        rig.command(0.3)
        assert rig.recv_valve()[1].current_ma == pytest.approx(165.0, abs=0.1)
        # The next angle message reports the command last sent.
        frames.append(rig.send_angle(0.4))
        assert rig.wait_angles(len(frames))[-1].effort[0] == pytest.approx(0.3)

        # A NaN command sends zero current.
        rig.command(math.nan)
        _, valve = rig.recv_valve()
        assert (valve.current_ma, valve.enable) == (0.0, False)
        assert valve.counter == PROTOCOL.decode_angle(frames[-1]).counter
        assert bridge.counts()["rejected_command_nan"] == 1

        # Malformed frames are counted and not published; a foreign ID never reaches the
        # bridge (the bus filter passes only the DBC's two identifiers).
        n = len(rig.angles)
        good = rig.angle_frame(0.4)
        bad_crc = bytearray(good.data)
        bad_crc[0] ^= 0x01
        malformed = [
            can.Message(arbitration_id=good.arbitration_id, is_extended_id=False,
                        data=bytes(bad_crc), timestamp=good.timestamp),
            can.Message(arbitration_id=good.arbitration_id, is_extended_id=False,
                        data=bytes(good.data[:7]), dlc=7, timestamp=good.timestamp),
            can.Message(arbitration_id=0x123, is_extended_id=False, data=bytes(good.data),
                        timestamp=good.timestamp),
        ]
        for frame in malformed:
            rig.send(frame)
        sentinel = rig.send_angle(0.4)          # same counter as `good`: it was never accepted
        msgs = rig.wait_angles(n + 1)
        assert len(rig.angles) == n + 1, "a malformed frame was published"
        assert _ns(msgs[-1].header.stamp) == int(round(sentinel.timestamp * 1e9))
        counts = bridge.counts()
        assert counts["rejected_bad_crc"] == 1
        assert counts["rejected_bad_dlc"] == 1
        assert counts.get("unknown_id", 0) == 0

        # The very same frame again is a repeat, dropped.
        rig.send(sentinel)
        last = rig.send_angle(0.4)
        rig.wait_angles(n + 2)
        assert len(rig.angles) == n + 2, "a repeated frame was published"
        assert bridge.counts()["duplicate"] == 1
        rig.command(0.1)
        _, valve = rig.recv_valve()
        assert valve.counter == PROTOCOL.decode_angle(last).counter and valve.enable

        # Another payload under the same counter is a second sender: zero at once, the arm
        # is withdrawn, and no angle is published until TRUST_AFTER good frames.
        rig.send(rig.angle_frame(0.3, counter=PROTOCOL.decode_angle(last).counter))
        _, valve = rig.recv_valve()
        assert (valve.current_ma, valve.enable) == (0.0, False)
        assert bridge.counts()["counter_conflict"] == 1
        assert bridge.supervisor.holder is None and not bridge.supervisor.trusted
        for _ in range(TRUST_AFTER - 1):
            rig.send_angle(0.4)
        sentinel = rig.send_angle(0.4)
        msgs = rig.ros.wait_for(lambda: len(rig.angles) > n + 2 and rig.angles,
                                "the angle back after TRUST_AFTER good frames")
        assert len(msgs) == n + 3 and _ns(msgs[-1].header.stamp) == int(round(
            sentinel.timestamp * 1e9))
        assert bridge.counts()["trust_restored"] == 1
        # every withheld frame was answered with zero current
        withheld = []
        while (frame := rig.bus.recv(timeout=0.0)) is not None:
            if frame.arbitration_id == PROTOCOL.valve_frame_id:
                withheld.append(PROTOCOL.decode_valve(frame))
        assert len(withheld) == TRUST_AFTER - 1
        assert all(v.current_ma == 0.0 and not v.enable for v in withheld)
        rig.command(0.1)                          # the arm is gone: ignored
        rig.ros.wait_for(lambda: bridge.counts()["rejected_foreign_command"] == 3,
                         "the revoked commander to be ignored")
        rig.claim()
        rig.command(0.1)
        _, valve = rig.recv_valve()
        assert valve.current_ma == pytest.approx(55.0, abs=0.1)

        # Closing the bridge sends zero current.
        sent = bridge.counts()["valve_frames"]
        bridge.close()
        _, valve = rig.recv_valve()
        assert (valve.current_ma, valve.enable) == (0.0, False)
        assert valve.counter == PROTOCOL.decode_angle(sentinel).counter
        assert bridge.counts()["valve_frames"] == sent + 1
    finally:
        rig.close()


def test_bridge_reports_the_latency_of_each_answered_sample_on_diagnostics(ros, can_channel):
    """Each sample that arrives armed and is answered adds one latency (frame handled ->
    valve frame sent) to the histogram on /diagnostics, at most the test's own send-to-receive
    time; a second command for the same sample adds none, nor does the answer to a sample that
    arrived before anyone held the arm (an idle wait, not a control step)."""
    rig = Rig(ros, can_channel)
    statuses = []
    rig.node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: statuses.extend(
        s for s in m.status if s.name == BRIDGE_STATUS_NAME), 10)
    try:
        rig.arm_on_a_trusted_sensor()
        rig.command(0.1)                            # answers the sample from before the claim
        rig.recv_valve()
        round_trips = []
        for i in range(20):
            n = len(rig.angles)
            t0 = time.perf_counter()
            rig.send_angle(0.1)
            rig.wait_angles(n + 1)
            rig.command(0.1)
            rig.recv_valve()
            round_trips.append(time.perf_counter() - t0)
            if i == 0:                              # answered again: not a second latency
                rig.command(0.2)
                rig.recv_valve()

        def reported():
            values = {kv.key: kv.value for kv in statuses[-1].values} if statuses else {}
            return values if values.get("latency_samples") == "20" else None

        rig.publish_clock(rig.t + 1.0)              # diagnostics come once a second
        values = rig.ros.wait_for(reported, "the 20 latencies on /diagnostics")
        hist = decode(values[HISTOGRAM_KEY])
        assert hist.total == 20 and 0.0 < hist.max_ms <= 1e3 * max(round_trips)
        assert float(values["latency_max_ms"]) == pytest.approx(hist.max_ms, rel=1e-3)

        # An armed sample left unanswered, the arm released, and its counter back 256 frames
        # later with nobody armed: answering that one after a new claim is no latency.
        n = len(rig.angles)
        rig.send_angle(0.1)
        rig.wait_angles(n + 1)
        rig.cmd_pub.publish(valve_arm_message(rig.angles[-1].header.stamp, RELEASE,
                                              rig.node.get_fully_qualified_name()))
        rig.ros.wait_for(lambda: rig.bridge.supervisor.holder is None, "the release")
        frames = rig.bridge.counts()["angle_frames"]
        for burst in range(1, 33):                # 8 at a time: the receive queue is bounded
            for _ in range(8):
                rig.send_angle(0.1)
            rig.ros.wait_for(lambda: rig.bridge.counts()["angle_frames"] == frames + 8 * burst,
                             "the burst's angle frames")
        rig.claim()
        rig.ros.wait_for(lambda: rig.bridge.supervisor.holder is not None, "the arm again")
        rig.command(0.1)
        rig.recv_valve()
        assert rig.bridge._latency.total == 20
    finally:
        rig.close()


def test_a_command_late_for_a_silent_sensor_is_zero(ros, can_channel):
    """Once the watchdog found the sensor silent (no angle frame for ``sensor_timeout``), a
    command answering the last sample (a commander late on a busy computer) is zero current,
    counted: the valve never moves on an angle older than the sensor timeout."""
    rig = Rig(ros, can_channel)
    bridge = rig.bridge
    try:
        rig.drive_armed(0.2)
        # tightened at run time; the sensor sends no more while 0.1 s pass: silent
        assert bridge.set_parameters([Parameter("sensor_timeout", value=0.005)])[0].successful
        rig.publish_clock(rig.t + 0.1)
        rig.ros.wait_for(lambda: bridge.counts().get("sensor_silent_zero"), "silence found")
        commands = bridge.counts()["commands"]
        rig.command(0.2)
        rig.ros.wait_for(lambda: bridge.counts()["commands"] == commands + 1, "the command")
        while (frame := rig.bus.recv(timeout=0.0)) is not None:
            if frame.arbitration_id == PROTOCOL.valve_frame_id:
                assert PROTOCOL.decode_valve(frame).current_ma == 0.0, "the valve moved"
        assert bridge.counts()["blocked_silent_sensor"] == 1
    finally:
        rig.close()


# A slow send gives another thread this long to act; where the bridge serialises decisions
# and frames correctly, nothing can act during the send and the test waits this long in vain.
SLOW_SEND = 1.0


def _fault_frame(rig, fault: str) -> can.Message:
    if fault == "counter_conflict":       # the newest sample's counter again, another payload
        return rig.angle_frame(0.3, counter=(rig.counter - 1) % 256)
    return PROTOCOL.encode_valve(100.0, 0, enable=True, timestamp=rig.t)   # a second valve


@pytest.mark.parametrize("fault", ["counter_conflict", "foreign_valve_frame"])
def test_a_fault_during_a_commands_send_is_the_last_word_on_the_valve(ros, can_channel,
                                                                       monkeypatch, fault):
    """A fault the receive thread detects while an armed, non-zero command is on its way to
    the bus (a slow send: a full transmit queue) is answered after that command: the fault's
    zero current follows it and is never overtaken by a command decided before the fault."""
    rig = Rig(ros, can_channel)
    bridge = rig.bridge
    try:
        rig.drive_armed(0.2)

        bus_send, paused = bridge._bus.send, []

        def slow_send(frame, timeout=None):
            if not paused and PROTOCOL.decode_valve(frame).current_ma != 0.0:
                paused.append(frame)            # the fault arrives while this frame waits
                rig.send(_fault_frame(rig, fault))
                deadline = time.monotonic() + SLOW_SEND
                while not bridge.counts().get(fault) and time.monotonic() < deadline:
                    time.sleep(0.001)
            bus_send(frame, timeout=timeout)

        monkeypatch.setattr(bridge._bus, "send", slow_send)
        rig.command(0.3)
        rig.ros.wait_for(lambda: bridge.counts().get(fault) == 1, f"the {fault}")
        assert paused and bridge.supervisor.holder is None
        # The next sample, withheld while the sensor is distrusted, is answered with zero:
        # every valve frame before that answer is on the bus.
        sentinel = PROTOCOL.decode_angle(rig.send_angle(0.1)).counter
        currents = []
        while True:
            _, valve = rig.recv_valve()
            if valve.counter == sentinel and not valve.enable:
                break
            currents.append(round(valve.current_ma, 1))
        assert currents == [165.0, 0.0], "a command decided before the fault followed its zero"
    finally:
        rig.close()


# ---------------------------------------------------------------------------- recording
def _plain(value):
    """Reduce a decoded message of any of the readers to lists, dicts and scalars."""
    if isinstance(value, (bool, int, float, str)) or value is None:
        return value
    if isinstance(value, (bytes, bytearray, memoryview)):
        return list(bytes(value))
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if dataclasses.is_dataclass(value):       # rosbags: not its __msgtype__, nor constants
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if not f.name.startswith("__") and not f.name.isupper()}
    slots = getattr(type(value), "__slots__", None)
    if slots:
        return {name: _plain(getattr(value, name)) for name in slots}
    raise TypeError(f"cannot reduce {type(value).__name__}")


def _same(a, b) -> bool:
    """Equal in value and type, NaN equal to NaN."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


def _by_topic(records):
    """topic -> [(log_time_ns, plain message)] in log-time order."""
    out = {}
    for topic, log_time, msg in records:
        out.setdefault(topic, []).append((log_time, _plain(msg)))
    return {t: sorted(v, key=lambda item: item[0]) for t, v in out.items()}


def _read_bag_reader(path):
    reader = BagReader(path)
    return reader, [(m.topic, m.log_time_ns, obj) for m, obj in reader.decoded()]


def _read_mcap(path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    records = []
    (mcap_file,) = sorted(path.glob("*.mcap"))
    with open(mcap_file, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            records.append((channel.topic, message.log_time, decoded))
    return records


def _typestore():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = getattr(Stores, "ROS2_KILTED", None) or max(
        (s for s in Stores if s.name.startswith("ROS2_")), key=lambda s: s.name)
    typestore = get_typestore(store)
    typestore.register(get_types_from_msg(message_definition("can_msgs/msg/Frame"),
                                          "can_msgs/msg/Frame"))
    return typestore


def _read_rosbags(path):
    from rosbags.rosbag2 import Reader

    typestore = _typestore()
    records = []
    with Reader(path) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        for connection, timestamp, raw in reader.messages():
            records.append((connection.topic, timestamp,
                            typestore.deserialize_cdr(raw, connection.msgtype)))
    return topics, records


def test_recorder_bag_is_read_alike_by_bag_reader_mcap_and_rosbags(ros, can_channel, tmp_path):
    recorder = ros.node(Recorder, params={"output_dir": str(tmp_path), "bag_name": "bag",
                                          "interface": "virtual", "channel": can_channel})
    rig = Rig(ros, can_channel, extra_nodes=(recorder,), n_subscribers=2, n_cmd_subscribers=2)
    n = 20
    sent, valve_frames, commands = [], [], []
    try:
        for k in range(n):
            sent.append(rig.send_angle(0.3 * math.sin(0.2 * k)))
            msg = rig.wait_angles(k + 1)[-1]
            if k == 0:
                rig.claim()
            u = 0.04 * k - 0.4
            commands.append(u)
            rig.command(u, msg.header.stamp)
            valve_frames.append(rig.recv_valve()[0])

        def recorded(topic):
            return recorder._writer._topics[topic].count
        for topic in (ANGLE_TOPIC, VALVE_CMD_TOPIC, CAN_RX_TOPIC, CAN_TX_TOPIC):
            ros.wait_for(lambda: recorded(topic) >= n, f"{n} messages on {topic} recorded")
        recorder.close()
        assert recorder.healthy, recorder.last_error
    finally:
        rig.close()

    bag = tmp_path / "bag"
    assert (bag / "metadata.yaml").is_file()
    reader, ours = _read_bag_reader(bag)
    expected_types = {ANGLE_TOPIC: "sensor_msgs/msg/JointState",
                      VALVE_CMD_TOPIC: "sensor_msgs/msg/JointState",
                      CAN_RX_TOPIC: "can_msgs/msg/Frame", CAN_TX_TOPIC: "can_msgs/msg/Frame"}
    for topic, type_name in expected_types.items():
        assert reader.topics[topic] == type_name
        claims = 1 if topic == VALVE_CMD_TOPIC else 0
        assert reader.message_counts[topic] == n + claims, (topic, reader.message_counts)

    ours = _by_topic(ours)
    direct = _by_topic(_read_mcap(bag))
    rb_topics, rb_records = _read_rosbags(bag)
    rosbags = _by_topic(rb_records)
    for topic, type_name in expected_types.items():
        assert rb_topics[topic] == type_name
    assert set(ours) == set(direct) == set(rosbags)
    assert set(expected_types) <= set(ours)
    for topic in ours:
        assert len(ours[topic]) == len(direct[topic]) == len(rosbags[topic]), topic
        for (t1, m1), (t2, m2), (t3, m3) in zip(ours[topic], direct[topic], rosbags[topic]):
            assert t1 == t2 == t3, topic
            assert _same(m1, m2), (topic, m1, m2)
            assert _same(m1, m3), (topic, m1, m3)

    # And the values are the ones that were exchanged.
    angles = [m for _, m in ours[ANGLE_TOPIC]]
    assert [m["position"][0] for m in angles] == [_decoded_angle(f) for f in sent]
    assert [_ns(_stamp(f.timestamp)) for f in sent] == [
        m["header"]["stamp"]["sec"] * 1_000_000_000 + m["header"]["stamp"]["nanosec"]
        for m in angles]
    cmds = [m for _, m in ours[VALVE_CMD_TOPIC] if m["header"]["frame_id"] != CLAIM]
    assert [m["effort"][0] for m in cmds] == pytest.approx(commands)
    assert all(math.isnan(m["position"][0]) for m in cmds)
    rx = [m for _, m in ours[CAN_RX_TOPIC]]
    assert [(m["id"], m["dlc"], m["data"]) for m in rx] == [
        (PROTOCOL.angle_frame_id, 8, list(f.data)) for f in sent]
    tx = [m for _, m in ours[CAN_TX_TOPIC]]
    assert [(m["id"], m["dlc"], m["data"]) for m in tx] == [
        (PROTOCOL.valve_frame_id, 8, list(f.data)) for f in valve_frames]
    # Virtual buses opened with preserve_timestamps carry the sender's time to every receiver.
    for stored, frames in ((rx, sent), (tx, valve_frames)):
        assert [m["header"]["stamp"]["sec"] * 1_000_000_000 + m["header"]["stamp"]["nanosec"]
                for m in stored] == [int(round(f.timestamp * 1e9)) for f in frames]


def test_recorder_keeps_a_burst_deeper_than_the_control_queue(ros, can_channel, tmp_path):
    recorder = ros.node(Recorder, params={"output_dir": str(tmp_path), "bag_name": "bag",
                                          "interface": "virtual", "channel": can_channel})
    rig = Rig(ros, can_channel, extra_nodes=(recorder,), n_subscribers=2, n_cmd_subscribers=2)
    # Regression: the recorder once subscribed with the depth-10 control QoS and lost
    # messages whenever its executor fell behind; a burst shows it deterministically.
    n = 200       # a 2 s stall of the recorder's executor at 100 Hz
    try:
        for k in range(n):
            rig.send_angle(0.001 * k)
        # The bridge's receive queue holds RX_QUEUE_FRAMES (canbus.bus): of a 2 s burst it drops
        # the oldest (counted; the counter gap is then a fault that withholds the rest) and
        # publishes what came before; the recorder must keep every one it published.
        ros.wait_for(lambda: recorder._writer._topics[CAN_RX_TOPIC].count >= n
                     and rig.bridge.counts().get("rx_frames", 0)
                     + rig.bridge.counts().get("rx_dropped", 0) >= n,
                     f"{n} frames through the bridge and on /can/rx")
        published = rig.bridge.counts()["angle_frames"]
        assert published > 10                              # deeper than the control queue
        # Done when all are recorded; give up only after the count stopped moving for 3 s.
        progress = {"count": -1, "since": time.monotonic()}

        def settled():
            count = recorder._writer._topics[ANGLE_TOPIC].count
            if count != progress["count"]:
                progress.update(count=count, since=time.monotonic())
            return count >= published or time.monotonic() - progress["since"] > 3.0
        ros.wait_for(settled, "the recorder to take the burst", timeout=30.0)
        assert recorder._writer._topics[ANGLE_TOPIC].count == published
    finally:
        rig.close()
