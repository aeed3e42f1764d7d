"""Fault injection on the simulated vehicle: every fault must bring the valve to zero current.

Each test runs the lockstep SimVehicle, the CanBridge and a commanding node (Controller or
RampExperimentNode) on sim time, plus a test-side virtual bus that logs every angle and valve
frame with its sender timestamp. Simulated time advances on the valve frame that answers a
sample or, where nobody answers, once the rig allows it (`Rig.may_advance`): never while a
commander's answer is due, and only after every node has seen the sample and run the timers
due by then. So no outcome depends on how fast the machine runs the nodes. Times are simulated
time: angle frames carry the sample time, valve frames the bridge's node clock. The time to
zero is measured from the fault (the first affected sample) to the first zero-current valve
frame, and bounded by the relevant timeout plus two samples. A Recorder on the same channel
records the run; after each fault the bag is finalised and must hold every frame the bus
carried before the fault.
"""

from __future__ import annotations

import math
import threading

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger

from steertune_ros.bag.reader import BagReader
from steertune_ros.canbus.bus import open_bus
from steertune_ros.canbus.protocol import ProtocolError, SteeringProtocol
from steertune_ros.core.experiments import SafetyConfig
from steertune_ros.core.plant import PlantConfig
from steertune_ros.nodes.can_bridge import CanBridge
from steertune_ros.nodes.controller import Controller
from steertune_ros.nodes.interfaces import (LATCHED_QOS, REFERENCE_QOS, REFERENCE_TOPIC,
                                            status_values)
from steertune_ros.nodes.ramp_experiment import RampExperimentNode
from steertune_ros.nodes.recorder import Recorder
from steertune_ros.nodes.sim_vehicle import SimVehicle

from .conftest import wait_progressing

TS = 0.01
CMD_TIMEOUT = 0.05
SENSOR_TIMEOUT = 0.05
ANGLE_TIMEOUT = 0.05
STALL_SECONDS = 30.0       # wall time without simulated progress that counts as a hang
POLL = 0.005               # wall time between the simulator's asks whether it may advance
RAMP_START_BY = 60.0       # simulated seconds a ramp may take to settle, probe and start
REFERENCE = 0.1
GOAL = 0.05          # the goal for the time to zero [s]
EPS = 1e-6           # float slack on simulated-time sums
PLANT = PlantConfig(K=0.145, tau=0.118, delay=0.0, d_pos=0.54, d_neg=0.54, noise_sigma=0.002)
CONTROLLER_PARAMS = {"use_sim_time": True, "angle_timeout": ANGLE_TIMEOUT, "b0": 0.145,
                     "omega_cl": 1.0, "k_eso": 3.0, "deadband_pos": 0.54,
                     "deadband_neg": 0.54}
PROTOCOL = SteeringProtocol()


class BusLog:
    """Test-side virtual bus: log every angle and valve frame in bus order (own thread)."""

    def __init__(self, channel: str):
        self.bus = open_bus("virtual", channel, preserve_timestamps=True)
        self.entries = []   # ("angle", t, counter, angle) | ("valve", t, counter, current_ma)
        self.frames = []    # (id, t rounded to 1 us, data) of every frame, as the bag stores it
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="bus-log", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            msg = self.bus.recv(timeout=0.02)
            if msg is None:
                continue
            with self._lock:
                self.frames.append((msg.arbitration_id, round(msg.timestamp, 6),
                                    bytes(msg.data)))
            try:
                if msg.arbitration_id == PROTOCOL.angle_frame_id:
                    s = PROTOCOL.decode_angle(msg)
                    entry = ("angle", msg.timestamp, s.counter, s.angle)
                elif msg.arbitration_id == PROTOCOL.valve_frame_id:
                    v = PROTOCOL.decode_valve(msg)
                    entry = ("valve", msg.timestamp, v.counter,
                             v.current_ma if v.enable else 0.0)
                else:
                    continue
            except ProtocolError:
                continue
            with self._lock:
                self.entries.append(entry)

    def snapshot(self) -> list:
        with self._lock:
            return list(self.entries)

    def raw(self) -> list:
        with self._lock:
            return list(self.frames)

    def valves(self, start: int = 0) -> list:
        return [e for e in self.snapshot()[start:] if e[0] == "valve"]

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.bus.shutdown()


class Rig:
    """SimVehicle + CanBridge (+ commanding nodes) + bus log on one virtual channel."""

    def __init__(self, ros, channel, bag_dir, plant=PLANT):
        self.ros = ros
        self.sim = ros.node(SimVehicle, plant, params={
            "interface": "virtual", "channel": channel, "seed": 3, "clock_every": 1,
            "lockstep_timeout": POLL})
        self.bridge = ros.node(CanBridge, params={
            "use_sim_time": True, "interface": "virtual", "channel": channel,
            "cmd_timeout": CMD_TIMEOUT, "sensor_timeout": SENSOR_TIMEOUT})
        self.commanders = {}           # node -> its view: (answering, newest angle time)
        self.bridge_hears = True       # False: its bus failed (nothing received or forwarded)
        self._sample = [None, True]    # the current sample's frame as sent, handled by the bridge
        send, handle = self.sim._bus.send, self.bridge._handle_frame

        def sample_sent(frame, *args, **kwargs):
            # a frame off the angle ID never reaches the bridge (its bus filter)
            self._sample = [_identity(frame), frame.arbitration_id != PROTOCOL.angle_frame_id]
            send(frame, *args, **kwargs)

        def handled(msg, received):
            try:
                handle(msg, received)
            finally:
                if _identity(msg) == self._sample[0]:
                    self._sample[1] = True

        self.sim._bus.send = sample_sent
        self.bridge._handle_frame = handled
        self.sim.may_advance = self.may_advance
        self.recorder = ros.node(Recorder, params={
            "use_sim_time": True, "interface": "virtual", "channel": channel,
            "output_dir": str(bag_dir), "bag_name": "faults"})
        self.client = ros.plain_node("fault_test_client")
        self.ref_pub = self.client.create_publisher(Float64, REFERENCE_TOPIC, REFERENCE_QOS)
        self.log = BusLog(channel)
        ros.spin(self.recorder)
        ros.spin(self.sim, self.bridge, self.client)
        self.sim.start_background()
        ros.wait_for(lambda: self.bridge._now() > 0.0, "bridge on simulated time")

    def close(self) -> None:
        self.sim.stop()
        self.log.close()

    # ----------------------------------------------------------------- lockstep
    def command(self, node, answering, angle_time) -> None:
        """Take part in the lockstep: `answering()` says an answer to every sample is due,
        `angle_time()` is the newest angle sample's time the node has (None before one)."""
        self.commanders[node] = (answering, angle_time)

    def may_advance(self, sent: bool) -> bool:
        """May the sample at `sim.time`, unanswered, advance (asked by the simulator thread)?

        Only once the bridge and every commander run on its time (their timers due by then
        have run), and, unless the bridge's bus failed, the bridge has handled the sample's
        frame (if it was sent) and, where it published the angle, every commander has it and no
        commander's answer is due: it commands, or the bridge still holds the valve for it (its
        last answer may be on the way). A node joining (no /clock, or no angle, yet) is not
        waited for: what was published before its subscription matched never reaches it."""
        t = self.sim.time - EPS
        views = list(self.commanders.items())
        nodes = [self.bridge, *(n for n, _ in views)]
        if any(_clock_behind(node, t) for node in nodes):
            return False
        due = [node for node in nodes if _timer_due(node)]
        if due:
            for spinner in list(self.ros.spinners):
                if any(node in due for node in spinner.executor.get_nodes()):
                    # an executor that woke for the /clock message may not see a timer made
                    # due by it until something else wakes it
                    spinner.executor.wake()
            return False
        if not self.bridge_hears:
            return True              # its bus failed: it neither hears nor forwards answers
        if sent and not self._sample[1]:
            return False
        published = self.bridge._last_angle
        if published is None or published[0] < t:
            return True              # withheld, rejected or never sent: nobody can answer it
        holder = self.bridge.supervisor.holder
        names = {node.get_fully_qualified_name() for node, _ in views}
        return not (any(answering() for _, (answering, _) in views) or
                    (holder is not None and holder[1] in names)) and all(
            (newest := angle_time()) is None or newest >= t for _, (_, angle_time) in views)

    def hang(self, node, spinner) -> None:
        """The node's executor stops: it answers nothing any more and leaves the lockstep."""
        self.commanders.pop(node, None)
        spinner.stop()

    # ----------------------------------------------------------------- faults
    def inject_from_now(self, fault):
        """Apply ``fault(k, angle)`` from the next sample on; return [(k0, t0)] once it hit."""
        hit = []

        def inject(k, angle):
            if not hit:
                hit.append((k, self.sim.time))
            return fault(k, angle)

        self.sim.inject = inject
        self.ros.wait_for(lambda: hit, "the fault to be injected")
        return hit[0]

    def encode_from_now(self, monkeypatch, garble, what: str) -> float:
        """Send ``garble(encode_angle, angle, counter, status, timestamp)`` in place of each
        sensor frame from the next one on; return the first such frame's time."""
        real = self.sim.protocol.encode_angle
        first = []

        def encode(angle, counter, status=0, timestamp=None):
            if not first:
                first.append(timestamp)
            return garble(real, angle, counter, status, timestamp)

        monkeypatch.setattr(self.sim.protocol, "encode_angle", encode)
        return self.ros.wait_for(lambda: first, what)[0]

    def wait_sim(self, t: float, what: str) -> None:
        self.wait_until(lambda: self.sim.time >= t, what, by=math.inf)

    def wait_until(self, predicate, what: str, by: float):
        """Poll `predicate` until truthy and return its value; fail once simulated time has
        passed `by` without it, or when simulated time stops advancing for `STALL_SECONDS` of
        wall time (a hang). How fast the machine runs the simulation does not matter."""
        def done():
            value = predicate()
            if not value and self.sim.time > by:
                raise AssertionError(f"{what}: not by simulated t = {by:.2f} s "
                                     f"(now {self.sim.time:.2f} s)")
            return value
        return wait_progressing(done, lambda: self.sim.time, f"{what} (simulated time)",
                                STALL_SECONDS, check=self.ros.check)

    # ----------------------------------------------------------------- controller
    def add_controller(self, params=None):
        controller = self.ros.node(Controller, params={**CONTROLLER_PARAMS, **(params or {})})
        self.command(controller, lambda: controller.armed, lambda: (
            controller._angle.sample[1] if controller._angle.sample else None))
        spinner = self.ros.spin(controller)
        self.ros.wait_for(lambda: controller._cmd_pub.get_subscription_count() >= 1 and
                          self.bridge._angle_pub.get_subscription_count() >= 1 and
                          self.ref_pub.get_subscription_count() >= 1 and
                          controller._angle.sample is not None and
                          self.bridge.supervisor.trusted,
                          "controller topics to match and the bridge to trust the sensor")
        return controller, spinner

    def arm(self, controller, attempts: int = 1) -> int:
        """Set the reference, arm through /controller/arm; return the log index at arming."""
        self.ref_pub.publish(Float64(data=REFERENCE))
        self.ros.wait_for(lambda: controller._reference == REFERENCE, "reference received")
        arm = self.client.create_client(SetBool, "/controller/arm")
        for attempt in range(attempts):
            start = len(self.log.snapshot())
            response = self.ros.call(arm, SetBool.Request(data=True))
            if response.success:
                break
        self.client.destroy_client(arm)
        assert response.success, f"{response.message} ({attempts} attempts)"
        self.arm_attempts = attempt + 1
        return start

    def assert_recorded_before(self, t_fault: float) -> int:
        """Finalise the bag; every frame on the bus before `t_fault` must be in it.

        Frames count from the first one the recorder saw (it and the bus log start together).
        Returns the number of frames checked.
        """
        self.recorder.close()
        reader = BagReader(self.recorder.path)          # strict read: the bag is finalised
        recorded = set()
        for topic in ("/can/rx", "/can/tx"):
            for _, frame in reader.decoded([topic]):
                data = bytes(frame.data)[:frame.dlc]
                recorded.add((frame.id, round(frame.header.stamp.sec +
                                              frame.header.stamp.nanosec * 1e-9, 6), data))
        assert recorded, "the recorder wrote no CAN frames"
        first = min(t for _, t, _ in recorded)
        expected = [e for e in self.log.raw() if first <= round(e[1], 6) < t_fault - EPS]
        missing = [e for e in expected if e not in recorded]
        assert not missing, f"{len(missing)} of {len(expected)} frames before the fault lost"
        assert reader.message_counts.get("/steering/angle", 0) > 0
        return len(expected)

    def wait_valves(self, start: int, n: int, what: str) -> list:
        return self.wait_until(lambda: (v := self.log.valves(start)) and len(v) >= n and v,
                               what, by=math.inf)


@pytest.fixture
def rig(ros, can_channel, tmp_path):
    r = Rig(ros, can_channel, tmp_path)
    try:
        yield r
    finally:
        r.close()


def _identity(frame) -> tuple:
    return (frame.arbitration_id, frame.is_error_frame, bytes(frame.data),
            round(frame.timestamp, 9))


def _clock_behind(node, t: float) -> bool:
    """Has the node's clock (once it has one) not reached `t`?"""
    return 0.0 < node.get_clock().now().nanoseconds * 1e-9 < t


def _timer_due(node) -> bool:
    """Has the node a timer due that has not run yet (a watchdog that would react to the
    current sample)?"""
    return node.get_clock().now().nanoseconds > 0 and any(
        (left := timer.time_until_next_call()) is not None and left <= 0
        for timer in list(node.timers))


def _bus_times(entries):
    """Valve frames as (i, t_bus, counter, current): t_bus = simulated time on the bus.

    The frame stamp is the bridge's node clock, which can lag the sample the vehicle is at by
    one /clock message; the newest angle frame before it on the bus bounds the time from below.
    """
    t_angle = -math.inf
    valves = []
    for e in entries:
        if e[0] == "angle":
            t_angle = e[1]
        else:
            valves.append(("valve", max(e[1], t_angle), e[2], e[3]))
    return valves


def _zero_after(rig, mark: int, t_fault: float):
    """Valve frames (bus time) from log index `mark` from the first zero on, and the time from
    `t_fault` to that first zero."""
    valves = _bus_times(rig.log.snapshot()[mark:])
    i, t_zero, _ = _first_zero_after(valves, t_fault)
    return valves[i:], t_zero - t_fault


def _discard(ros, node, spinner) -> None:
    """Take a crashed node (its executor already stopped) out of the harness and destroy it."""
    ros.spinners.remove(spinner)
    ros.nodes.remove(node)
    node.destroy_node()


def _first_unanswered(entries) -> float:
    """Time of the first angle sample after the last one a live (non-zero) command answered."""
    last_live = max(i for i, e in enumerate(entries) if e[0] == "valve" and e[3] != 0.0)
    answered = entries[last_live][2]
    return max(e[1] for e in entries[:last_live] if e[0] == "angle" and e[2] == answered) + TS


def _first_zero_after(valves, t_from):
    """The first zero-current valve frame; all frames before it must be non-zero."""
    for i, (_, t, counter, current) in enumerate(valves):
        if current == 0.0:
            assert t >= t_from - TS - EPS, \
                f"valve went to zero at {t} before the fault at {t_from}"
            return i, t, counter
    raise AssertionError("no zero-current valve frame")


def test_an_unanswered_sample_advances_only_where_may_advance_allows(ros, can_channel):
    sim = ros.node(SimVehicle, PLANT, params={"interface": "virtual", "channel": can_channel,
                                              "lockstep_timeout": POLL})
    allowed, asked = threading.Event(), []
    sim.may_advance = lambda sent: asked.append(sent) or allowed.is_set()
    ros.spin(sim)
    sim.start_background()
    try:
        ros.wait_for(lambda: len(asked) >= 20, "20 asks")
        assert sim.time == 1.0 and sim.misses == 0        # refused: time stands still
        allowed.set()
        ros.wait_for(lambda: sim.time >= 1.1 - EPS, "0.1 s of simulated time")
        sim.inject = lambda k, angle: None                # a dropped frame is asked as such
        ros.wait_for(lambda: not asked[-1], "an ask about a sample not sent")
        assert sim.misses >= 10 and all(asked[:20])
    finally:
        sim.stop()


def test_sensor_silence_zeroes_valve_and_disarms(rig):
    controller, _ = rig.add_controller()
    start = rig.arm(controller)
    rig.wait_valves(start, 20, "20 valve frames of the armed controller")
    assert controller.armed

    k0, t0 = rig.inject_from_now(lambda k, angle: None)
    rig.wait_sim(t0 + 0.3, "0.3 s of simulated sensor silence")
    after, dt = _zero_after(rig, start, t0)
    print(f"\nsensor silence from k={k0} t={t0:.3f}: valve zero after {dt * 1e3:.1f} ms "
          f"(sim time)")
    assert dt <= SENSOR_TIMEOUT + 2 * TS + EPS
    assert len(after) >= 10, "the bridge watchdog must keep sending zero while silent"
    assert all(current == 0.0 for *_, current in after)
    assert rig.bridge.counts().get("sensor_silent_zero", 0) >= 1
    rig.ros.wait_for(lambda: not controller.armed, "controller to disarm")
    state, reason = controller._status
    assert state == "disarmed" and "stale" in reason, controller._status
    assert rig.assert_recorded_before(t0) >= 20


def _corrupt(msg, kind):
    """The frame the faulty sensor sends instead of `msg`."""
    import can

    data = bytearray(msg.data)
    if kind == "bad_crc":
        data[0] ^= 0x01                     # one flipped bit: the CRC no longer matches
    elif kind == "wrong_dlc":
        data = data[:4]
    elif kind == "unknown_id":
        return can.Message(arbitration_id=msg.arbitration_id + 0x40, data=data,
                           is_extended_id=False, timestamp=msg.timestamp)
    elif kind == "error_frame":                # the controller reports bus errors instead
        return can.Message(arbitration_id=msg.arbitration_id, is_error_frame=True,
                           data=bytes(8), timestamp=msg.timestamp)
    return can.Message(arbitration_id=msg.arbitration_id, data=bytes(data),
                       is_extended_id=msg.is_extended_id, timestamp=msg.timestamp)


@pytest.mark.parametrize("kind", ["bad_crc", "wrong_dlc", "unknown_id", "frozen_counter",
                                  "late", "error_frame"])
def test_garbled_sensor_frames_are_rejected_and_zero_the_valve(rig, kind, monkeypatch):
    """The sensor keeps sending, but every frame is unusable (CRC, DLC, a foreign ID, a stuck
    alive counter under a changing angle, frames 0.2 s old on arrival, or error frames in
    their place): the bridge (or its bus filter) drops them, counts what it sees, and the
    valve goes to zero within the sensor timeout."""
    controller, _ = rig.add_controller()
    start = rig.arm(controller)
    rig.wait_valves(start, 20, "20 valve frames of the armed controller")
    stuck = []

    def garble(real, angle, counter, status, timestamp):
        if not stuck:
            stuck.append((counter - 1) % 256)        # the previous frame's: a duplicate
        if kind == "frozen_counter":
            return real(angle, stuck[0], status, timestamp=timestamp)
        if kind == "late":
            return real(angle, counter, status, timestamp=timestamp - 0.2)
        return _corrupt(real(angle, counter, status, timestamp=timestamp), kind)

    t0 = rig.encode_from_now(monkeypatch, garble, "the first garbled frame")
    rig.wait_sim(t0 + 0.3, "0.3 s of garbled frames")
    after, dt = _zero_after(rig, start, t0)
    counts = rig.bridge.counts()
    # A foreign ID never reaches the bridge (the bus filter passes only the DBC's two IDs); a
    # stuck counter under a changing angle is a counter conflict.
    counter_name = {"bad_crc": "rejected_bad_crc", "wrong_dlc": "rejected_bad_dlc",
                    "unknown_id": None, "frozen_counter": "counter_conflict",
                    "late": "rejected_late", "error_frame": "error_frames"}[kind]
    print(f"\n{kind} from t={t0:.3f}: valve zero after {dt * 1e3:.1f} ms (sim time); "
          f"{counter_name} = {counts.get(counter_name, 0)}")
    assert dt <= min(GOAL, SENSOR_TIMEOUT + 2 * TS) + EPS
    assert all(current == 0.0 for *_, current in after)
    if counter_name is None:
        assert counts.get("unknown_id", 0) == 0
    else:
        assert counts.get(counter_name, 0) >= 20
    rig.ros.wait_for(lambda: not controller.armed, "controller to disarm")
    assert rig.assert_recorded_before(t0) >= 20


def test_sensor_silence_stops_a_running_experiment(rig):
    ramp, start = _start_ramp(rig)
    rig.wait_until(lambda: ramp.status()["phase"] == "ramp_up", "the ramp to start",
                   by=rig.sim.time + RAMP_START_BY)
    rig.wait_valves(start, 120, "valve frames of the ramp")
    mark = len(rig.log.snapshot())                  # the ramp is opening the valve here
    k0, t0 = rig.inject_from_now(lambda k, angle: None)
    rig.wait_sim(t0 + 0.3, "0.3 s of simulated sensor silence")
    after, dt = _zero_after(rig, mark, t0)
    print(f"\nsensor silence during the ramp at t={t0:.3f}: valve zero after "
          f"{dt * 1e3:.1f} ms (sim time); ramp {ramp.status()['reason']}")
    assert dt <= GOAL + EPS
    assert all(current == 0.0 for *_, current in after)
    assert ramp.status()["phase"] == "aborted" and "stale" in ramp.status()["reason"]
    assert rig.assert_recorded_before(t0) >= 20


def test_controller_crash_stale_command_then_new_controller_waits_for_arming(rig):
    ros = rig.ros
    controller, spinner = rig.add_controller()
    start = rig.arm(controller)
    rig.wait_valves(start, 20, "20 valve frames of the armed controller")

    # Crash: the controller stops answering (its executor dies), then the node goes away.
    rig.hang(controller, spinner)
    t_stop = rig.sim.time
    rig.wait_sim(t_stop + 0.3, "0.3 s of simulated time without commands")
    t0 = _first_unanswered(rig.log.snapshot()[start:])
    after, dt = _zero_after(rig, start, t0)
    print(f"\ncontroller crash, first unanswered sample t={t0:.3f}: valve zero after "
          f"{dt * 1e3:.1f} ms (sim time)")
    assert dt <= CMD_TIMEOUT + 2 * TS + EPS
    assert all(current == 0.0 for *_, current in after)
    assert rig.bridge.counts().get("stale_command_zero", 0) >= 1
    assert rig.assert_recorded_before(t0) >= 20
    _discard(ros, controller, spinner)

    # A new controller starts disarmed: nothing but zero current until it is armed.
    mark = len(rig.log.snapshot())
    fresh, _ = rig.add_controller()
    assert not fresh.armed
    t_new = rig.sim.time
    rig.wait_sim(t_new + 0.3, "0.3 s with the new, unarmed controller")
    assert all(current == 0.0 for *_, current in rig.log.valves(mark))
    before_arm = rig.arm(fresh, attempts=50)
    print(f"new controller armed after {rig.arm_attempts} attempt(s)")
    live = rig.wait_valves(before_arm, 5, "valve frames after arming the new controller")
    assert any(current != 0.0 for *_, current in live)


def _start_ramp(rig, **params):
    """Start a RampExperimentNode through its ~/start service; return it and the log index."""
    ros = rig.ros
    ramp = ros.node(RampExperimentNode, params={
        "use_sim_time": True, "angle_min": -0.7, "angle_max": 0.7, "angle_timeout": 0.05,
        "start": 0.35, **params})
    rig.command(ramp, lambda: ramp.running, lambda: ramp.angle_time)
    ros.spin(ramp)
    ros.wait_for(lambda: ramp._cmd_pub.get_subscription_count() >= 1 and ramp.has_angle,
                 "ramp experiment topics to match")
    ramp.test_statuses = []
    rig.client.create_subscription(DiagnosticStatus, "/ramp_experiment/status",
                                   ramp.test_statuses.append, LATCHED_QOS)
    start_client = rig.client.create_client(Trigger, "/ramp_experiment/start")
    start = len(rig.log.snapshot())
    response = ros.call(start_client, Trigger.Request())
    assert response.success, response.message
    return ramp, start


def _ramp_until_out_of_window_angle(rig, fault_angle=0.69):
    """Run the ramp into RAMP_UP, hold the angle at `fault_angle` from then on for 0.3 s.

    Returns the ramp node, the fault sample (k0, t0), and the valve frames before the fault
    and from the fault on.
    """
    ramp, start = _start_ramp(rig)
    rig.wait_until(lambda: ramp.status()["phase"] == "ramp_up", "the ramp to start",
                   by=rig.sim.time + RAMP_START_BY)
    rig.wait_valves(start, 120, "valve frames of the ramp")
    assert ramp.running
    _, high = ramp.experiment._safety.window
    assert high < fault_angle < 0.7   # outside the window, inside the mechanical and DBC range

    k0, t0 = rig.inject_from_now(lambda k, angle: fault_angle)
    rig.wait_sim(t0 + 0.3, "0.3 s of the out-of-window angle")
    entries = rig.log.snapshot()[start:]
    fault_index = next(i for i, e in enumerate(entries)
                       if e[0] == "angle" and e[2] == k0 % 256 and abs(e[1] - t0) < EPS)
    before = [e for e in entries[:fault_index] if e[0] == "valve"]
    after = [e for e in entries[fault_index:] if e[0] == "valve"]
    return ramp, (k0, t0), before, after


def test_ramp_experiment_stops_pushing_out_of_window(rig):
    ramp, (k0, t0), before, after = _ramp_until_out_of_window_angle(rig)
    assert before and before[-1][3] > 0.0, "the ramp must command the valve before the fault"
    answer = after[0]
    dt = answer[1] - t0
    print(f"\nangle 0.69 rad at k={k0} t={t0:.3f}: answer {answer[3]} mA after "
          f"{dt * 1e3:.1f} ms (sim time); then phase {ramp.status()['phase']}, currents "
          f"{min(e[3] for e in after):.1f}..{max(e[3] for e in after):.1f} mA")
    assert answer[2] == k0 % 256 and answer[3] == 0.0
    assert dt <= 2 * TS + EPS
    # Window handling: nothing pushes further out (only commands toward the centre pass).
    assert all(current <= 0.0 for *_, current in after)
    assert ramp.status()["phase"] in ("aborted", "return")
    rig.ros.wait_for(lambda: ramp.test_statuses and status_values(
        ramp.test_statuses[-1])["phase"] == ramp.status()["phase"],
        "~/status to report the window handling")
    assert rig.assert_recorded_before(t0) >= 20


def test_ramp_experiment_aborts_on_implausible_angle_jump(rig):
    ramp, (k0, t0), before, after = _ramp_until_out_of_window_angle(rig)
    assert all(current == 0.0 for *_, current in after)
    assert ramp.status()["phase"] == "aborted"
    assert "implausible angle jump" in ramp.status()["reason"]
    assert rig.assert_recorded_before(t0) >= 20


def test_experiment_node_dies_mid_ramp_then_a_new_one_stays_idle(rig):
    ros = rig.ros
    ramp, start = _start_ramp(rig)
    rig.wait_until(lambda: ramp.status()["phase"] == "ramp_up", "the ramp to start",
                   by=rig.sim.time + RAMP_START_BY)
    rig.wait_valves(start, 120, "valve frames of the ramp")
    spinner = next(s for s in ros.spinners if ramp in s.executor.get_nodes())
    mark = len(rig.log.snapshot())                   # the ramp is opening the valve here
    rig.hang(ramp, spinner)                          # the node hangs: no more commands
    rig.wait_sim(rig.sim.time + 0.3, "0.3 s without commands")
    t0 = _first_unanswered(rig.log.snapshot()[start:])
    after, dt = _zero_after(rig, mark, t0)
    print(f"\nramp node hangs, first unanswered sample t={t0:.3f}: valve zero after "
          f"{dt * 1e3:.1f} ms (sim time)")
    assert dt <= CMD_TIMEOUT + 2 * TS + EPS
    assert rig.bridge.counts().get("stale_command_zero", 0) >= 1
    assert rig.assert_recorded_before(t0) >= 20
    _discard(ros, ramp, spinner)
    # a restarted experiment node commands nothing until it is started (armed) again
    mark = len(rig.log.snapshot())
    fresh = ros.node(RampExperimentNode, params={"use_sim_time": True})
    rig.command(fresh, lambda: fresh.running, lambda: fresh.angle_time)
    ros.spin(fresh)
    ros.wait_for(lambda: fresh.has_angle, "the new ramp node to see the angle")
    rig.wait_sim(rig.sim.time + 0.3, "0.3 s with the new, idle ramp node")
    assert not fresh.running
    assert all(current == 0.0 for *_, current in rig.log.valves(mark))


def test_ramp_refuses_a_vehicle_that_is_not_at_standstill(rig):
    k0, t0 = rig.inject_from_now(lambda k, angle: angle + 0.01 * k * TS)   # drifts 10 mrad/s
    ramp, start = _start_ramp(rig)
    # the settle gives up after standstill_timeout of simulated time
    rig.wait_until(lambda: ramp.status()["phase"] == "aborted", "the ramp to abort",
                   by=rig.sim.time + SafetyConfig().standstill_timeout + 5.0)
    assert "not at standstill" in ramp.status()["reason"]
    valves = rig.log.valves(start)
    assert valves and all(current == 0.0 for *_, current in valves)   # never opened
    assert rig.assert_recorded_before(rig.sim.time) >= 20


def test_ramp_aborts_when_the_valve_does_not_respond(rig):
    rig.inject_from_now(lambda k, angle: 0.0)          # the angle never moves
    ramp, start = _start_ramp(rig, start=0.8, u_end=0.9)
    rig.wait_until(lambda: ramp.status()["phase"] == "aborted", "the ramp to abort",
                   by=rig.sim.time + 60.0)
    assert "no motion" in ramp.status()["reason"]
    rig.wait_sim(rig.sim.time + 0.1, "0.1 s after the abort")
    entries = rig.log.snapshot()[start:]
    valves = [e for e in entries if e[0] == "valve"]
    assert max(e[3] for e in valves) > 0.8 * 550.0 * 0.8     # it did ramp the valve up
    # the abort answers its own sample with zero, and nothing but zero follows
    last_live = max(i for i, e in enumerate(valves) if e[3] != 0.0)
    assert all(e[3] == 0.0 for e in valves[last_live + 1:]) and len(valves) > last_live + 1
    t_abort = valves[last_live + 1][1]
    assert valves[last_live + 1][1] - valves[last_live][1] <= TS + EPS
    print(f"\nno motion: abort at t={t_abort:.3f}, zero current on the very next sample")
    assert rig.assert_recorded_before(t_abort) >= 20


@pytest.mark.parametrize("value", [math.nan, 1e9], ids=["nan", "1e9"])
def test_bad_omega_cl_rejected_while_armed(rig, value):
    ros = rig.ros
    controller, _ = rig.add_controller()
    start = rig.arm(controller)
    rig.wait_valves(start, 10, "10 valve frames of the armed controller")
    set_client = rig.client.create_client(SetParameters, "/controller/set_parameters")
    request = SetParameters.Request(
        parameters=[Parameter("omega_cl", value=value).to_parameter_msg()])
    result = ros.call(set_client, request).results[0]
    assert not result.successful and result.reason
    print(f"\nomega_cl={value} rejected: {result.reason}")
    assert controller.get_parameter("omega_cl").value == 1.0
    mark = len(rig.log.snapshot())
    t_set = rig.sim.time
    rig.wait_sim(t_set + 0.2, "0.2 s of simulated time after the rejected change")
    later = rig.log.valves(mark)
    assert len(later) >= 15
    assert all(current != 0.0 for *_, current in later)
    assert controller.armed
    assert controller._adrc.params.omega_cl == 1.0
    assert rig.assert_recorded_before(rig.sim.time) >= 20


def test_bus_failure_zeroes_valve_reports_reconnects_and_waits_for_arming(rig, monkeypatch):
    """The bus stops receiving (bus-off, interface down) and cannot be re-opened for a while:
    zero current goes out at once where the bus still takes frames, /diagnostics says why, the
    bridge keeps trying, once the bus is back nothing moves until re-armed, and the recorder
    reports that it lost its frames while keeping what it wrote."""
    import can

    from steertune_ros.canbus.bus import BusError
    from steertune_ros.nodes import can_bridge as bridge_module

    ros = rig.ros
    diagnostics = []
    rig.client.create_subscription(DiagnosticArray, "/diagnostics",
                                   lambda m: diagnostics.extend(m.status), 10)
    assert rig.bridge.set_parameters([Parameter("reconnect_period", value=0.2)])[0].successful
    controller, _ = rig.add_controller()
    start = rig.arm(controller)
    rig.wait_valves(start, 20, "20 valve frames of the armed controller")

    real_open = bridge_module.open_bus
    refusals = {"left": 5}

    def open_bus(*args, **kwargs):
        if refusals["left"] > 0:
            refusals["left"] -= 1
            raise BusError("cannot open can0: No such device (injected)")
        return real_open(*args, **kwargs)

    monkeypatch.setattr(bridge_module, "open_bus", open_bus)
    bus = rig.bridge._bus
    t0 = rig.sim.time

    def broken_recv(timeout=None):
        raise can.CanOperationError("bus-off (injected)")

    rig.bridge_hears = False
    bus.recv = broken_recv
    rig.recorder._bus.recv = broken_recv     # the recorder's own sniffing bus fails too
    ros.wait_for(lambda: rig.bridge.counts().get("reconnects", 0) >= 1, "the bridge to "
                 "reconnect", timeout=30.0)
    t_back = rig.sim.time
    rig.wait_sim(t_back + 0.3, "0.3 s after the reconnect")

    after, dt = _zero_after(rig, start, t0)
    print(f"\nbus failure at t={t0:.3f}: valve zero after {dt * 1e3:.1f} ms (sim time); "
          f"reconnected after {rig.bridge.counts()['reconnect_attempts']} attempts at "
          f"t={t_back:.3f}")
    assert dt <= GOAL + EPS
    assert all(current == 0.0 for *_, current in after)   # down, then back but disarmed
    counts = rig.bridge.counts()
    assert counts["bus_failures"] == 1 and counts["reconnect_attempts"] >= 6
    failed = [s for s in diagnostics if s.name == "steertune/can_bridge" and
              "CAN bus failed: receive failed: CanOperationError: bus-off" in s.message]
    assert failed and failed[0].level == DiagnosticStatus.ERROR
    assert status_values(failed[0])["bus_state"] == "FAILED"
    # back: angle frames flow again, the controller (stale meanwhile) stays disarmed
    n = counts["angle_frames"]
    ros.wait_for(lambda: rig.bridge.counts()["angle_frames"] > n + 10, "angle frames again")
    assert not controller.armed and "stale" in controller._status[1]
    assert not rig.recorder.healthy and "cannot sniff CAN frames" in rig.recorder.last_error
    assert rig.assert_recorded_before(t0) >= 20       # what was written before stays


# ------------------------------------------------------------- adversarial inputs at the valve
# Each case below moved the valve on a stack whose bridge trusted every stamp, frame and
# participant; the supervisor in the bridge (steertune_ros.canbus.supervisor) must refuse it.

def _diagnostic_errors(rig):
    """Collect the bridge's /diagnostics statuses from now on."""
    statuses = []
    rig.client.create_subscription(
        DiagnosticArray, "/diagnostics",
        lambda m: statuses.extend(s for s in m.status if s.name == "steertune/can_bridge"), 10)
    return statuses


def _wait_diagnostic_error(rig, statuses, counter: str):
    """An ERROR from the bridge whose values count `counter` (diagnostics run at 1 Hz sim)."""
    def found():
        return next((s for s in statuses if s.level == DiagnosticStatus.ERROR and
                     int(status_values(s).get(counter, "0")) > 0), None)
    rig.wait_sim(rig.sim.time + 1.1, "a diagnostics period")
    return rig.ros.wait_for(found, f"an ERROR on /diagnostics counting {counter}")


def _attacker(rig):
    """A second participant with its own writer on /steering/valve_cmd."""
    from sensor_msgs.msg import JointState

    from steertune_ros.nodes.interfaces import CONTROL_QOS, VALVE_CMD_TOPIC

    node = rig.ros.plain_node("attacker")
    pub = node.create_publisher(JointState, VALVE_CMD_TOPIC, CONTROL_QOS)
    rig.ros.spin(node)
    rig.ros.wait_for(lambda: pub.get_subscription_count() >= 1, "the attacker to match")
    return node, pub


def test_future_stamped_and_foreign_commands_never_reach_the_valve(rig):
    from steertune_ros.nodes.interfaces import (CLAIM, sec_to_stamp, valve_arm_message,
                                                valve_command_message)

    errors = _diagnostic_errors(rig)
    node, pub = _attacker(rig)
    rig.wait_sim(rig.sim.time + 0.2, "the bridge to trust the sensor")
    mark = len(rig.log.snapshot())
    # Unarmed: a command stamped 1e6 s ahead, and one stamped now, are both ignored.
    for stamp in (rig.sim.time + 1e6, rig.sim.time):
        pub.publish(valve_command_message(sec_to_stamp(stamp), 1.0))
    rig.ros.wait_for(lambda: rig.bridge.counts().get("rejected_foreign_command", 0) >= 2,
                     "the unarmed commands to be rejected")
    # Armed (nobody held the arm: without SROS2 any participant can claim a free valve), a
    # future stamp is still refused, zeroed, and the arm withdrawn.
    pub.publish(valve_arm_message(sec_to_stamp(rig.sim.time), CLAIM,
                                  node.get_fully_qualified_name()))
    rig.ros.wait_for(lambda: rig.bridge.supervisor.holder is not None, "the claim")
    pub.publish(valve_command_message(sec_to_stamp(rig.sim.time + 1e6), 1.0))
    rig.ros.wait_for(lambda: rig.bridge.counts().get("rejected_future_stamp", 0) >= 1,
                     "the future stamp to be rejected")
    assert rig.bridge.supervisor.holder is None
    pub.publish(valve_command_message(sec_to_stamp(rig.sim.time), 1.0))   # revoked: ignored
    rig.ros.wait_for(lambda: rig.bridge.counts().get("rejected_foreign_command", 0) >= 3,
                     "the revoked writer to be ignored")
    rig.wait_sim(rig.sim.time + 0.3, "0.3 s after the attempts")
    valves = rig.log.valves(mark)
    counts = {k: rig.bridge.counts().get(k, 0) for k in (
        "rejected_foreign_command", "rejected_future_stamp", "arm_revoked")}
    print(f"\nforeign and future-stamped commands: {len(valves)} valve frames, max "
          f"{max((abs(v[3]) for v in valves), default=0.0)} mA; counts {counts}")
    assert all(current == 0.0 for *_, current in valves)

    # While the controller holds the arm, another writer's claim is refused.
    controller, _ = rig.add_controller()
    start = rig.arm(controller)
    rig.wait_valves(start, 10, "valve frames of the armed controller")
    pub.publish(valve_arm_message(sec_to_stamp(rig.sim.time), CLAIM,
                                  node.get_fully_qualified_name()))
    pub.publish(valve_command_message(sec_to_stamp(rig.sim.time), -1.0))
    rig.ros.wait_for(lambda: rig.bridge.counts().get("rejected_claim", 0) >= 1,
                     "the competing claim to be refused")
    assert controller.armed
    assert all(current > -550.0 for *_, current in rig.log.valves(start))
    assert _wait_diagnostic_error(rig, errors, "rejected_future_stamp")


def test_sensor_status_init_is_never_used(rig, monkeypatch):
    errors = _diagnostic_errors(rig)
    controller, _ = rig.add_controller()
    start = rig.arm(controller)
    rig.wait_valves(start, 20, "20 valve frames of the armed controller")
    t0 = rig.encode_from_now(
        monkeypatch, lambda real, angle, counter, status, timestamp: real(
            -0.5, counter, 1, timestamp=timestamp),          # INIT, and a wrong angle
        "the first INIT frame")
    rig.wait_sim(t0 + 1.0, "1 s of INIT frames")
    after, dt = _zero_after(rig, start, t0)
    counts = rig.bridge.counts()
    print(f"\nsensor status INIT from t={t0:.3f}: valve zero after {dt * 1e3:.1f} ms (sim "
          f"time); status_INIT = {counts.get('status_INIT', 0)}")
    assert dt <= GOAL + EPS
    assert all(current == 0.0 for *_, current in after)
    assert counts.get("status_INIT", 0) >= 50
    assert controller._angle.sample[2] != pytest.approx(-0.5, abs=1e-3)   # never published
    rig.ros.wait_for(lambda: not controller.armed, "controller to disarm")
    assert _wait_diagnostic_error(rig, errors, "status_INIT")


FOREIGN_MA = 123.4     # the third party's valve current, told apart from the bridge's in the log


def _counter_attack(kind, protocol, frame):
    """The attacker's frame for the real `frame` (or None)."""
    import can

    sample = protocol.decode_angle(frame)
    if kind == "foreign_valve":        # answers no sample of the vehicle's: it keeps lockstep
        return protocol.encode_valve(FOREIGN_MA, (sample.counter + 128) % 256,
                                     timestamp=frame.timestamp)
    if kind == "second_sender":          # c+1 right after the real c, with its own angle
        return protocol.encode_angle(0.4, (sample.counter + 1) % 256,
                                     timestamp=frame.timestamp + 1e-4)
    offset = {"jump_5": 5, "jump_128": 128}[kind]
    return can.Message(arbitration_id=frame.arbitration_id, is_extended_id=False,
                       data=protocol.encode_angle(sample.angle, (sample.counter + offset) % 256,
                                                  timestamp=frame.timestamp).data,
                       timestamp=frame.timestamp + 1e-4)


@pytest.mark.parametrize("kind,counter", [
    ("jump_5", "counter_jump"), ("jump_128", "counter_jump"),
    ("second_sender", "counter_conflict"), ("foreign_valve", "foreign_valve_frame")])
def test_alive_counter_attacks_and_foreign_valve_frames_are_faults(rig, can_channel, kind,
                                                                   counter):
    """A replayed frame whose counter is ahead, a second sender that always sends the next
    counter right after the real frame, and a third party on the valve ID: each is a fault
    (zero at once, the arm withdrawn, ERROR), never a resync, and the real angle stays put."""
    errors = _diagnostic_errors(rig)
    controller, _ = rig.add_controller()
    start = rig.arm(controller)
    rig.wait_valves(start, 20, "20 valve frames of the armed controller")
    attacker = open_bus("virtual", can_channel, preserve_timestamps=True)
    real_send = rig.sim._bus.send
    hits = []

    def send(frame, *args, **kwargs):
        real_send(frame, *args, **kwargs)
        if frame.arbitration_id != PROTOCOL.angle_frame_id:
            return
        if kind in ("jump_5", "jump_128") and hits:
            return                      # one replayed frame is enough
        hits.append(frame.timestamp)
        attacker.send(_counter_attack(kind, PROTOCOL, frame))

    rig.sim._bus.send = send
    try:
        rig.ros.wait_for(lambda: hits, "the first attack frame")
        t0 = hits[0]
        rig.wait_sim(t0 + 3.0 if kind == "second_sender" else t0 + 0.3, "the attack")
    finally:
        rig.sim._bus.send = real_send
        attacker.shutdown()
    with rig.log._lock:                 # the third party's frames are not the bridge's
        rig.log.entries = [e for e in rig.log.entries if e[3] != FOREIGN_MA]
    after, dt = _zero_after(rig, start, t0)
    counts = rig.bridge.counts()
    angles = [e[3] for e in rig.log.snapshot() if e[0] == "angle" and e[1] >= t0 and
              abs(e[3] - 0.4) > 1e-3]
    print(f"\n{kind} from t={t0:.3f}: valve zero after {dt * 1e3:.1f} ms (sim time); "
          f"{counter} = {counts.get(counter, 0)}; real angle {min(angles):.3f}.."
          f"{max(angles):.3f} rad; controller {controller._status}")
    assert dt <= GOAL + EPS
    assert all(current == 0.0 for *_, current in after)
    assert counts.get(counter, 0) >= 1
    rig.ros.wait_for(lambda: not controller.armed, "controller to disarm")
    assert max(angles) - min(angles) < 0.05        # the valve stayed shut: no takeover
    assert _wait_diagnostic_error(rig, errors, counter)


@pytest.mark.parametrize("order,value", [(1, 1e300), (2, 1e308), (1, math.nan)])
def test_implausible_angle_message_disarms_and_crashes_nothing(rig, order, value):
    from sensor_msgs.msg import JointState

    from steertune_ros.nodes.interfaces import ANGLE_TOPIC, CONTROL_QOS, angle_message

    controller, _ = rig.add_controller({"order": order, "b0": 1.2})
    start = rig.arm(controller)
    rig.wait_valves(start, 10, "valve frames of the armed controller")
    pub = rig.client.create_publisher(JointState, ANGLE_TOPIC, CONTROL_QOS)
    rig.ros.wait_for(lambda: pub.get_subscription_count() >= 2, "the fake sensor to match")
    t0 = rig.sim.time
    pub.publish(angle_message(controller._angle.sample[0], value, 0.0, 0.0))
    rig.ros.wait_for(lambda: not controller.armed, "controller to disarm")
    rig.wait_sim(t0 + 0.3, "0.3 s after the implausible angle")
    after, dt = _zero_after(rig, start, t0)
    print(f"\nangle {value} (order {order}): {controller._status[1]}; valve zero after "
          f"{dt * 1e3:.1f} ms")
    assert dt <= GOAL + EPS
    assert all(current == 0.0 for *_, current in after)
    assert "implausible" in controller._status[1] or "non-finite" in controller._status[1]
    rig.ros.check()                                      # no executor died


def test_reference_limits_outside_the_window_are_rejected(rig):
    controller, _ = rig.add_controller()
    for name, value in (("reference_max", 3.2), ("reference_min", -3.2),
                        ("reference_max", 0.65)):
        result = controller.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful and "articulation window" in result.reason, result
    assert controller.set_parameters([Parameter("reference_max", value=0.5)])[0].successful


def test_safety_parameters_cannot_be_loosened_at_run_time(rig):
    ramp = rig.ros.node(RampExperimentNode, params={"use_sim_time": True})
    controller, _ = rig.add_controller()
    set_client = rig.client.create_client(SetParameters, "/can_bridge/set_parameters")
    for node, name, current in ((rig.bridge, "cmd_timeout", CMD_TIMEOUT),
                                (rig.bridge, "sensor_timeout", SENSOR_TIMEOUT),
                                (controller, "angle_timeout", ANGLE_TIMEOUT),
                                (ramp, "angle_timeout", 0.1)):
        result = node.set_parameters([Parameter(name, value=5.0)])[0]
        assert not result.successful and "may only be lowered" in result.reason
        assert node.get_parameter(name).value == current
        assert node.set_parameters([Parameter(name, value=current / 2)])[0].successful
    for node in (rig.bridge, controller, ramp):
        result = node.set_parameters([Parameter("angle_max", value=3.0)])[0]
        assert not result.successful                     # read-only
    # and over the wire, as any participant would try it
    request = SetParameters.Request(
        parameters=[Parameter("cmd_timeout", value=5.0).to_parameter_msg()])
    assert not rig.ros.call(set_client, request).results[0].successful


def test_autotune_refuses_a_real_bus_without_yes_before_any_node_exists(can_channel, tmp_path):
    """Without --yes on a bus with no simulated vehicle, nothing is built that could answer a
    participant calling arm or start: no bridge, no node process, not a frame on the bus."""
    from steertune_ros.autotune import Autotune, build_parser

    bus = open_bus("virtual", can_channel, preserve_timestamps=True)
    try:
        args = build_parser().parse_args(["--interface", "virtual", "--channel", can_channel,
                                          "--no-sim", "--output-dir", str(tmp_path),
                                          "--quiet"])
        run = Autotune(args)
        result = run.run()
        assert not result.ok and "without --yes" in result.reason
        assert run.bridge is None and run.node_process is None and run.recorder is None
        assert bus.recv(timeout=0.2) is None
        assert not any(tmp_path.iterdir())          # no bag either
    finally:
        bus.shutdown()


@pytest.mark.parametrize("period", [0.02, 0.005], ids=["50Hz", "200Hz"])
def test_a_sensor_off_the_dbc_period_never_moves_the_valve(ros, can_channel, tmp_path, period):
    """The controller's sample time is the DBC's 10 ms: a sensor at 50 or 200 Hz is a fault."""
    import dataclasses

    rig = Rig(ros, can_channel, tmp_path, plant=dataclasses.replace(PLANT, Ts=period))
    try:
        errors = _diagnostic_errors(rig)
        controller = rig.ros.node(Controller, params=CONTROLLER_PARAMS)
        rig.command(controller, lambda: controller.armed, lambda: (
            controller._angle.sample[1] if controller._angle.sample else None))
        rig.ros.spin(controller)
        rig.ros.wait_for(lambda: controller._angle.sample is not None, "an angle sample")
        mark = len(rig.log.snapshot())
        ok, message = controller.arm()       # on a sample published while the period is checked
        rig.ros.wait_for(lambda: rig.bridge.counts().get("period_fault", 0) >= 1,
                         "the period fault", timeout=20.0)
        rig.wait_sim(rig.sim.time + 1.0, "1 s of the off-period sensor")
        valves = rig.log.valves(mark)
        counts = rig.bridge.counts()
        print(f"\nsensor at {1 / period:.0f} Hz: period_fault = {counts['period_fault']}, "
              f"armed {ok} ({message}), then {controller._status}; {len(valves)} valve frames, "
              f"all zero: {all(v[3] == 0.0 for v in valves)}")
        assert valves and all(current == 0.0 for *_, current in valves)
        assert not rig.bridge.supervisor.trusted and not controller.armed
        assert _wait_diagnostic_error(rig, errors, "period_fault")
    finally:
        rig.close()


def test_frames_in_bursts_publish_the_sensor_rate_not_the_arrival_gap(rig, monkeypatch):
    """Pairs of frames 0.1 ms apart (a sensor or gateway that buffers): the mean period is
    still the DBC's, and the published rate is the change over the counter's periods."""
    from sensor_msgs.msg import JointState

    from steertune_ros.nodes.interfaces import ANGLE_TOPIC, CONTROL_QOS

    rates = []
    rig.client.create_subscription(JointState, ANGLE_TOPIC,
                                   lambda m: rates.append(m.velocity[0]), CONTROL_QOS)
    def pairs(real, angle, counter, status, timestamp):
        late = counter % 2 == 0                 # every other frame waits for the next one
        return real(angle, counter, status, timestamp=timestamp + (TS - 1e-4 if late else 0.0))

    rig.encode_from_now(monkeypatch, pairs, "the first frame in a pair")
    controller, _ = rig.add_controller()
    start = rig.arm(controller)
    rig.wait_valves(start, 100, "100 valve frames of the armed controller")
    print(f"\nframes in pairs: published |rate| <= {max(abs(r) for r in rates):.3f} rad/s; "
          f"period_fault = {rig.bridge.counts().get('period_fault', 0)}")
    # the plant moves < 0.1 rad/s here; the 2 mrad noise differenced over 10 ms has a standard
    # deviation of 0.28 rad/s (over the 0.1 ms arrival gap it would be 28 rad/s)
    assert max(abs(r) for r in rates[-100:]) < 2.0
    assert rig.bridge.counts().get("period_fault", 0) == 0 and controller.armed
