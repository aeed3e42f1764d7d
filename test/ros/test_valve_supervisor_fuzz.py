"""Property-based fault injection at the valve: arbitrary interleavings of sensor frames and
commands, through the real CanBridge on a python-can virtual bus.

A test-side sensor plays the angle frames at the DBC's 10 ms period on simulated time (it
publishes ``/clock`` at each frame's stamp, so the bridge's decisions are deterministic), two
test writers play the commander (which claims the arm) and an attacker, and a test-side bus
receives the valve frames. Hypothesis draws sequences of: valid frames (angles across the whole
articulation range, inside and beyond the window margin), repeats of the last frame, frames
replayed from the past, conflicting payloads under the last counter, counter jumps, INIT
status, third-party valve frames, junk floods, commands of the commander (also future-stamped),
commands and claims of the attacker, and the commander's claim and release. After every event
the test waits until the bridge has handled it, then checks the invariants:

- a non-zero valve frame answers a command of the armed commander, claimed after the last
  fault, with at least ``TRUST_AFTER`` sensor frames since it, and never drives further out of
  the window from the newest published angle;
- after any fault the newest valve frame is zero current before the next sensor frame (within
  one 10 ms sample);
- every fault frame and every rejected command is counted, and no node crashes: after each
  sequence, ``TRUST_AFTER`` good frames and a claim make the valve answer again.
"""

from __future__ import annotations

import can
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from steertune_ros.canbus.bus import open_bus
from steertune_ros.canbus.protocol import SteeringProtocol
from steertune_ros.canbus.supervisor import TRUST_AFTER
from steertune_ros.nodes.can_bridge import CanBridge
from steertune_ros.nodes.interfaces import (ANGLE_TOPIC, CLAIM, CONTROL_QOS, RELEASE,
                                            VALVE_CMD_TOPIC, sec_to_stamp, valve_arm_message,
                                            valve_command_message)

PROTOCOL = SteeringProtocol()
V_MAX_MA = 550.0
WINDOW = (-0.6, 0.6)          # the default angle_min/angle_max (+-0.7) less the margin (0.1)
SENSOR_FAULTS = ("counter_conflict", "counter_jump", "counter_backward", "status_INIT",
                 "foreign_valve_frame")


class Stack:
    """Bridge, commander, attacker and sensor/valve bus on one virtual channel."""

    def __init__(self, ros, channel):
        self.ros = ros
        self.bridge = ros.node(CanBridge, params={
            "interface": "virtual", "channel": channel, "v_max_ma": V_MAX_MA,
            "use_sim_time": True, "cmd_timeout": 0.1, "sensor_timeout": 0.1})
        self.commander = ros.plain_node("commander")
        self.attacker = ros.plain_node("attacker")
        self.published = []
        self.commander.create_subscription(JointState, ANGLE_TOPIC, self.published.append,
                                           CONTROL_QOS)
        self.cmd = self.commander.create_publisher(JointState, VALVE_CMD_TOPIC, CONTROL_QOS)
        self.evil = self.attacker.create_publisher(JointState, VALVE_CMD_TOPIC, CONTROL_QOS)
        self.clock = self.commander.create_publisher(Clock, "/clock", 10)
        self.bus = open_bus("virtual", channel, preserve_timestamps=True)
        self.t = 1.0
        self.counter = 0
        self.history = []            # every valid frame the sensor sent
        self.frames_sent = 0
        self.commands_sent = 0
        ros.spin(self.bridge, self.commander, self.attacker)
        ros.wait_for(lambda: self.cmd.get_subscription_count() >= 1 and
                     self.evil.get_subscription_count() >= 1 and
                     self.bridge._angle_pub.get_subscription_count() >= 1, "topics to match")

    # --------------------------------------------------------------------- sending
    def _frame(self, frame: can.Message) -> None:
        clock = Clock()
        clock.clock = sec_to_stamp(self.t)
        self.clock.publish(clock)
        self.ros.wait_for(lambda: abs(self.bridge._now() - self.t) < 1e-9, "the bridge clock")
        self.bus.send(frame)
        self.frames_sent += 1
        self.ros.wait_for(lambda: self.bridge.counts().get("rx_frames", 0) >= self.frames_sent,
                          "the bridge to handle the frame")

    def sensor(self, angle: float, status: int = 0) -> can.Message:
        """The real sensor's next frame."""
        self.t += 0.01
        frame = PROTOCOL.encode_angle(angle, self.counter, status, timestamp=self.t)
        self.counter = (self.counter + 1) % 256
        if status == 0:
            self.history.append(frame)
        self._frame(frame)
        return frame

    def raw(self, angle: float, counter: int, status: int = 0) -> None:
        """A frame with any counter, stamped like the sensor's next one (the sensor skips)."""
        self._frame(PROTOCOL.encode_angle(angle, counter % 256, status, timestamp=self.t + 1e-4))

    def replay(self, back: int) -> None:
        frame = self.history[-1 - min(back, len(self.history) - 1)]
        self._frame(can.Message(arbitration_id=frame.arbitration_id, is_extended_id=False,
                                data=frame.data, timestamp=self.t + 1e-4))

    def foreign_valve(self, current_ma: float) -> None:
        self._frame(PROTOCOL.encode_valve(current_ma, 0, timestamp=self.t))

    def flood(self, n: int, seed: int) -> None:
        import random

        rng = random.Random(seed)
        ids = [i for i in range(0x800) if i not in (PROTOCOL.angle_frame_id,
                                                      PROTOCOL.valve_frame_id)]
        for _ in range(n):
            self.bus.send(can.Message(arbitration_id=rng.choice(ids), is_extended_id=False,
                                      data=bytes(rng.randrange(256) for _ in range(8))))

    def _publish(self, pub, msg) -> None:
        pub.publish(msg)
        self.commands_sent += 1
        self.ros.wait_for(lambda: self.bridge.counts().get("commands", 0) >= self.commands_sent,
                          "the bridge to handle the command")

    def newest_stamp(self):
        return self.published[-1].header.stamp if self.published else sec_to_stamp(self.t)

    def command(self, u: float, pub=None, ahead: float = 0.0) -> None:
        stamp = self.newest_stamp()
        if ahead:
            stamp = sec_to_stamp(stamp.sec + stamp.nanosec * 1e-9 + ahead)
        self._publish(pub or self.cmd, valve_command_message(stamp, u))

    def arm(self, kind: str, pub=None, node=None) -> None:
        node = node or self.commander
        self._publish(pub or self.cmd, valve_arm_message(self.newest_stamp(), kind,
                                                         node.get_fully_qualified_name()))

    def valves(self) -> list:
        """The valve frames received since the last call, in bus order."""
        out = []
        while (frame := self.bus.recv(timeout=0.0)) is not None:
            if frame.arbitration_id == PROTOCOL.valve_frame_id:
                fields = PROTOCOL.decode_valve(frame)
                out.append(fields.current_ma if fields.enable else 0.0)
        return out


EVENTS = st.one_of(
    st.tuples(st.just("good"), st.floats(-0.7, 0.7)),
    st.tuples(st.just("repeat"), st.just(0)),
    st.tuples(st.just("replay"), st.integers(1, 300)),
    st.tuples(st.just("conflict"), st.floats(-0.7, 0.7)),
    st.tuples(st.just("jump"), st.integers(4, 250)),
    st.tuples(st.just("init"), st.floats(-0.7, 0.7)),
    st.tuples(st.just("foreign_valve"), st.floats(-500.0, 500.0)),
    st.tuples(st.just("flood"), st.integers(1, 200)),
    st.tuples(st.just("command"), st.floats(-1.5, 1.5)),
    st.tuples(st.just("future_command"), st.floats(1e-3, 1e6)),
    st.tuples(st.just("attacker_command"), st.floats(-1.5, 1.5)),
    st.tuples(st.just("attacker_claim"), st.just(0)),
    st.tuples(st.just("claim"), st.just(0)),
    st.tuples(st.just("release"), st.just(0)),
)
FRAME_FAULTS = ("conflict", "jump", "init", "foreign_valve")


class Model:
    """What the test knows without the bridge's rules: claims, faults, frames since a fault.

    ``holder`` is the writer whose claim was granted since the last fault ('commander',
    'attacker': without SROS2 any participant can claim a free valve) or None.
    """

    def __init__(self):
        self.holder = None
        self.frames_since_fault = 0
        self.newest_angle = None
        self.last_current = 0.0


def _counted(before: dict, after: dict, names) -> bool:
    return any(after.get(n, 0) > before.get(n, 0) for n in names)


def _run(stack: Stack, model: Model, event) -> None:
    kind, value = event
    bridge = stack.bridge
    before = bridge.counts()
    n_published = len(stack.published)
    if kind == "good":
        stack.sensor(value)
    elif kind == "repeat" and stack.history:
        stack.replay(0)
    elif kind == "replay" and stack.history:
        stack.replay(value)
    elif kind == "conflict" and stack.history:
        last = PROTOCOL.decode_angle(stack.history[-1]).angle
        stack.raw(value if abs(value - last) > 1e-4 else last + 0.01, stack.counter - 1)
    elif kind == "jump" and stack.history:
        stack.raw(PROTOCOL.decode_angle(stack.history[-1]).angle, stack.counter - 1 + value)
    elif kind == "init":
        stack.sensor(value, status=1)
    elif kind == "foreign_valve":
        stack.foreign_valve(value)
    elif kind == "flood":
        stack.flood(value, seed=value)
        stack.sensor(model.newest_angle or 0.0)        # the bus is still in order after it
        kind = "good"
    elif kind == "command":
        stack.command(value)
    elif kind == "future_command":
        stack.command(0.5, ahead=value)
    elif kind == "attacker_command":
        stack.command(value, pub=stack.evil)
    elif kind == "attacker_claim":
        stack.arm(CLAIM, pub=stack.evil, node=stack.attacker)
    elif kind == "claim":
        stack.arm(CLAIM)
    elif kind == "release":
        stack.arm(RELEASE)
    else:
        return
    after = bridge.counts()
    if kind in ("good", "repeat", "replay", "conflict", "jump", "init", "foreign_valve"):
        stack.ros.wait_for(lambda: len(stack.published) >= n_published + (
            after.get("angle_frames", 0) - before.get("angle_frames", 0)),
            "the published angle to arrive")
    valves = stack.valves()
    used = after.get("angle_frames", 0) > before.get("angle_frames", 0)

    fault = _counted(before, after, (*SENSOR_FAULTS, "rejected_future_stamp"))
    # A frame not published is counted (a fault, or a repeat of the bridge's newest frame), or
    # in order but withheld while an earlier fault lasts (the bridge's view of the counter is
    # its newest frame, which need not be the real sensor's).
    withheld = bridge.supervisor.faulted
    if kind in FRAME_FAULTS:
        assert not used, f"{kind} frame published"
    if kind in (*FRAME_FAULTS, "repeat", "replay") and not used:
        assert withheld or _counted(before, after, (*SENSOR_FAULTS, "duplicate")), \
            f"{kind} frame neither counted nor withheld"
    if kind == "attacker_command" and model.holder != "attacker":
        assert all(v == 0.0 for v in valves), "the attacker's command moved the valve"
        assert after["rejected_foreign_command"] > before.get("rejected_foreign_command", 0)
    if kind == "future_command":
        assert all(v == 0.0 for v in valves)
        assert _counted(before, after, ("rejected_future_stamp", "rejected_foreign_command"))
    for current in valves:
        if current != 0.0:
            writer = {"command": "commander", "attacker_command": "attacker"}.get(kind)
            assert writer, f"non-zero valve frame after {kind}"
            assert model.holder == writer, f"non-zero valve frame from {writer} while not armed"
            assert model.frames_since_fault >= TRUST_AFTER or model.frames_since_fault < 0, \
                "non-zero valve frame before the sensor regained trust"
            angle = model.newest_angle
            assert not (angle >= WINDOW[1] and current > 0.0), (angle, current)
            assert not (angle <= WINDOW[0] and current < 0.0), (angle, current)
    if valves:
        model.last_current = valves[-1]
    if fault:
        assert model.last_current == 0.0, "no zero current after a fault"
        model.holder = None
        model.frames_since_fault = 0
    if used:
        model.newest_angle = stack.published[-1].position[0]
    if kind == "good" and model.frames_since_fault >= 0:
        model.frames_since_fault += 1
    granted = not _counted(before, after, ("rejected_claim",))
    if kind in ("claim", "attacker_claim") and granted:
        model.holder = "commander" if kind == "claim" else "attacker"
    if kind == "release" and model.holder == "commander":
        model.holder = None


@pytest.fixture
def stack(ros, can_channel):
    """One stack for all examples of a test: the bridge carries its state from one to the next."""
    s = Stack(ros, can_channel)
    s.model = Model()
    s.model.frames_since_fault = -1          # a fresh bridge: only its start-up check applies
    try:
        yield s
    finally:
        s.bus.shutdown()


@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(events=st.lists(EVENTS, min_size=1, max_size=40))
def test_no_interleaving_of_faults_moves_the_valve_unsafely(stack, events):
    model = stack.model
    for event in events:
        _run(stack, model, event)
        stack.ros.check()
    # Liveness: the bridge still works: the attacker lets go, good frames, a claim, a command.
    stack.arm(RELEASE, pub=stack.evil, node=stack.attacker)
    if model.holder == "attacker":
        model.holder = None
    for _ in range(TRUST_AFTER + 1):
        _run(stack, model, ("good", 0.0))
    _run(stack, model, ("claim", 0))
    _run(stack, model, ("command", 0.2))
    assert model.last_current == pytest.approx(0.2 * V_MAX_MA, abs=0.1)
