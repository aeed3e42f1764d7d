"""``ros2 run steertune_ros replay BAG``: re-derive a recorded tuning and check it did not move.

Two modes:

``can`` (default)
    The recorded angle-sensor frames (``/can/rx``) go back onto a python-can virtual bus with
    their recorded timestamps, on simulated time (``/clock`` follows the frames: the timestamp
    of every `clock_every`-th frame, as autotune's simulated vehicle publishes it). A real CAN
    bridge decodes them, the real ramp and step experiment nodes are started on the samples
    they were started on in the recording, with the recorded parameters, and compute their
    valve commands again; their data goes to a real tuner. Frames are played in lockstep: while
    an experiment runs, the next frame goes out once the valve frame answering the previous
    one is on the bus. The replayed experiment data must equal the recorded data, and the
    tuning must match the recorded ``/tuner/summary`` within `compare.TOLERANCES`.
``tuner``
    Only the tuner: the recorded experiment data is published to a real tuner node. Fast (the
    tuner's fits only); it checks the identification and tuning code, not the bridge and the
    experiments.

The replay is open loop: the recorded angles do not answer the replayed commands. That is exact
as long as the experiments compute the same commands, which the data comparison checks; a
change of the experiments themselves shows up there, and needs a new recording on the vehicle
(or the simulator) to be judged.

Exit status: 0 everything within tolerance, 1 something moved or failed to reproduce, 2 the bag
cannot be replayed (the message says why).
"""

from __future__ import annotations

import os
import sys
import time
import uuid
from dataclasses import dataclass, field

import can
import rclpy
import yaml
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger

from ..canbus.bus import open_bus, release_bus
from ..canbus.protocol import ProtocolError, SteeringProtocol
from ..cli import DATA, NO_RESULT, OK, USAGE, ArgumentParser
from ..nodes.can_bridge import CanBridge
from ..nodes.experiment_base import records_message
from ..nodes.interfaces import (ANGLE_TOPIC, LATCHED_QOS, NO_QOS_EVENTS_PUB, NO_QOS_EVENTS_SUB,
                                RAMP_DATA_TOPIC, STEP_DATA_TOPIC, TUNER_SUMMARY_TOPIC,
                                VALVE_CMD_TOPIC, sec_to_stamp)
from ..nodes.ramp_experiment import RampExperimentNode
from ..nodes.spin import ExecutorThreads, destroy_nodes
from ..nodes.step_experiment import StepExperimentNode
from ..nodes.tuner import TUNING_PARAMETERS, Tuner
from ..core.experiments import records_from_array, records_to_array
from ..topics import CLOCK_EVERY, TunerStatus
from .compare import TOLERANCES, Deviation, compare_data, compare_summaries, parse_tolerance
from .recording import TUNED_STATUSES, Recording, ReplayError, load_recording

__all__ = ["ReplayResult", "replay_recording", "replay_bag", "build_parser", "main"]

BRIDGE_PARAMETERS = ("cmd_timeout", "sensor_timeout", "stamp_source", "v_max_ma")
"""Recorded bridge parameters replay keeps (bus parameters are replay's own)."""


@dataclass
class ReplayResult:
    """Outcome of one replay."""

    ok: bool = False
    mode: str = "can"
    deviations: list[Deviation] = field(default_factory=list)
    summary: dict = field(default_factory=dict)       # the replayed tuner summary
    reason: str = ""                                  # why it failed to reproduce, if it did
    frames: int = 0                                   # frames played
    unanswered: int = 0                               # valid frames no experiment answered
    recorded_seconds: float = 0.0                     # recorded time replayed
    wall_seconds: float = 0.0

    @property
    def moved(self) -> list[Deviation]:
        return [d for d in self.deviations if not d.ok]


class _Player(Node):
    """Replay's own node: /clock, the service clients, the tuner summary."""

    def __init__(self, **kwargs):
        super().__init__("replay", **kwargs)
        self.summary = None        # the newest /tuner/summary (replaced whole, never mutated)
        self.clock_pub = self.create_publisher(Clock, "/clock", 10,
                                               event_callbacks=NO_QOS_EVENTS_PUB)
        self.data_pubs = {  # tuner mode: the recorded experiment data, as the nodes sent it
            name: self.create_publisher(Float64MultiArray, topic, LATCHED_QOS,
                                        event_callbacks=NO_QOS_EVENTS_PUB)
            for name, topic in (("ramp_experiment", RAMP_DATA_TOPIC),
                                ("step_experiment", STEP_DATA_TOPIC))}
        self.start_clients = {name: self.create_client(Trigger, f"/{name}/start")
                              for name in ("ramp_experiment", "step_experiment")}
        self.create_subscription(String, TUNER_SUMMARY_TOPIC, self._on_summary, LATCHED_QOS,
                                 event_callbacks=NO_QOS_EVENTS_SUB)

    def _on_summary(self, msg):
        self.summary = yaml.safe_load(msg.data)

    def publish_clock(self, t: float) -> None:
        clock = Clock()
        clock.clock = sec_to_stamp(t)
        self.clock_pub.publish(clock)


def _overrides(parameters: dict, keep=None) -> list[Parameter]:
    """Recorded parameters as overrides (`keep`: only these names); ReplayError if unusable."""
    out = []
    for name, value in parameters.items():
        if name == "use_sim_time" or (keep is not None and name not in keep):
            continue
        try:
            out.append(Parameter(name, value=value))
        except (TypeError, ValueError):
            raise ReplayError(f"recorded parameter {name[:60]!r} has a value no ROS parameter "
                              "can hold") from None
    return out


class _Session:
    """The nodes of one replay, in their own rclpy context."""

    def __init__(self, recording: Recording, mode: str, dbc_file: str, timeout: float):
        self.recording = recording
        self.mode = mode
        self.timeout = timeout
        self.channel = f"steertune_replay_{uuid.uuid4().hex[:8]}"
        self.context = Context()
        rclpy.init(args=["replay"], context=self.context,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.nodes = []
        self.executors = None     # ExecutorThreads once built
        self.bus = None
        self.dbc_file = dbc_file

    def node(self, cls, parameters):
        try:
            node = cls(context=self.context, parameter_overrides=[
                Parameter("use_sim_time", value=True), *parameters])
        except Exception as exc:  # noqa: BLE001 - recorded parameters the node rejects
            raise ReplayError(f"cannot build {cls.__name__} with the recorded parameters: "
                              f"{type(exc).__name__}: {exc}") from None
        self.nodes.append(node)
        return node

    def build(self) -> None:
        rec = self.recording
        self.player = self.node(_Player, [])
        tuner_params = {k: v for k, v in rec.tuner_parameters.items() if k in TUNING_PARAMETERS}
        self.tuner = self.node(Tuner, [*_overrides(tuner_params),
                                       Parameter("controller_node", value=""),
                                       Parameter("params_file", value="")])
        self.experiments = {}
        if self.mode == "can":
            bus = [Parameter("interface", value="virtual"),
                   Parameter("channel", value=self.channel),
                   Parameter("dbc_file", value=self.dbc_file)]
            self.bridge = self.node(CanBridge, [*_overrides(rec.bridge_parameters,
                                                            BRIDGE_PARAMETERS), *bus])
            for cls in (RampExperimentNode, StepExperimentNode):
                exp = rec.experiment(cls.DATA_TOPIC.split("/")[1])
                self.experiments[exp.name] = self.node(cls, _overrides(exp.parameters))
            self.protocol = SteeringProtocol(self.dbc_file or None)
            self.bus = open_bus("virtual", self.channel, preserve_timestamps=True)
        self.executors = ExecutorThreads(self.context, [[node] for node in self.nodes],
                                         name="replay_executor")
        self._wait_for_graph()

    def _wait_for_graph(self) -> None:
        """Wait until every subscriber a first message must reach is discovered."""
        needs = {RAMP_DATA_TOPIC: 1, STEP_DATA_TOPIC: 1}
        if self.mode == "can":
            needs.update({ANGLE_TOPIC: len(self.experiments), VALVE_CMD_TOPIC: 1})
        try:
            self.wait("discovery", lambda: all(self.player.count_subscribers(t) >= n
                                               for t, n in needs.items()), 30.0)
            if self.mode == "can":
                for name, client in self.player.start_clients.items():
                    if not client.wait_for_service(timeout_sec=30.0):
                        raise TimeoutError(f"{name} start service not available")
        except TimeoutError as exc:
            raise ReplayError(f"the replay's nodes did not connect: {exc}") from None

    def wait(self, what: str, predicate, timeout=None, busy=None):
        """Poll `predicate` until truthy; `timeout` s of wall time count only while `busy()`
        (a node computing, which a slow computer must be allowed to finish) is false."""
        limit = self.timeout if timeout is None else timeout
        deadline = time.monotonic() + limit
        while True:
            value = predicate()
            if value:
                return value
            if self.executors is not None and self.executors.error is not None:
                raise ReplayError(f"executor failed: {self.executors.error}")
            if busy is not None and busy():
                deadline = time.monotonic() + limit
            elif time.monotonic() >= deadline:
                raise TimeoutError(f"timed out waiting for {what}")
            time.sleep(0.0005)

    def tuner_result(self):
        """Wait for the tuner's final word (a tuning or a rejection)."""
        def done():
            s = self.player.summary
            if s and (s.get("status") in TUNED_STATUSES or s.get("status") == TunerStatus.REJECTED):
                return s
            return None
        return self.wait("the tuner's result", done, busy=lambda: self.tuner.computing)

    def close(self) -> None:
        if self.bus is not None:
            release_bus(self.bus)
        bridge = getattr(self, "bridge", None)
        if bridge is not None:
            bridge.close()
        if self.executors is not None:
            self.executors.stop(timeout=10.0)
        destroy_nodes(self.nodes)     # best effort: a replay's verdict is already made
        rclpy.try_shutdown(context=self.context)


def _play_frames(session: _Session, result: ReplayResult, rate: float,
                 answer_timeout: float, clock_every: int) -> dict:
    """Play /can/rx in lockstep with the experiments; return the replayed data by name."""
    rec = session.recording
    starts = {round(e.start * 1e9): e.name for e in rec.experiments}
    nodes = session.experiments
    order = [e.name for e in rec.experiments]
    player, bus, protocol = session.player, session.bus, session.protocol
    started = []
    t_first = rec.frames[0].t
    wall_first = time.monotonic()
    for i, frame in enumerate(rec.frames):
        if len(started) == len(order) and not any(n.running for n in nodes.values()):
            break
        if rate > 0:
            delay = wall_first + (frame.t - t_first) / rate - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        running = any(n.running for n in nodes.values())
        msg = can.Message(arbitration_id=frame.can_id, data=frame.data,
                          is_extended_id=frame.is_extended, is_error_frame=frame.is_error,
                          timestamp=frame.t)
        counter = None
        if frame.can_id == protocol.angle_frame_id and not frame.is_error:
            try:
                counter = protocol.decode_angle(msg).counter
            except ProtocolError:
                counter = None
        if i % clock_every == 0:
            player.publish_clock(frame.t)
        bus.send(msg)
        result.frames += 1
        name = starts.get(round(frame.t * 1e9))
        if name is not None and name not in started:
            node = nodes[name]
            try:
                session.wait(f"{name} to see the sample at t = {frame.t:.3f} s",
                             lambda: node.angle_time is not None and
                             abs(node.angle_time - frame.t) < 1e-9, answer_timeout)
            except TimeoutError as exc:
                raise ReplayError(f"the bridge did not deliver the start sample of {name}: "
                                  f"{exc}") from None
            future = player.start_clients[name].call_async(Trigger.Request())
            response = session.wait(f"{name} start", future.done) and future.result()
            if not response.success:
                result.reason = f"{name} refused to start at t = {frame.t:.3f} s: " \
                    f"{response.message}"
                return {}
            started.append(name)
            running = True
        if counter is None:
            continue
        if running:
            if not _await_answer(bus, protocol, counter, answer_timeout):
                result.unanswered += 1
        else:
            # Nobody commands: still wait until the sample is through, so /clock never runs
            # ahead of what the nodes have seen.
            waiting = [nodes[n] for n in order if n not in started][:1] or list(nodes.values())
            try:
                session.wait("the bridge", lambda: waiting[0].angle_time is not None and
                             waiting[0].angle_time >= frame.t - 1e-9, answer_timeout)
            except TimeoutError:
                result.unanswered += 1
    result.recorded_seconds = frame.t - t_first
    missing = [n for n in order if n not in started]
    if missing:
        result.reason = f"the frames ended before {', '.join(missing)} started"
        return {}
    out = {}
    for name in order:
        exp = nodes[name].experiment
        if exp is None or not exp.finished:
            result.reason = f"{name} did not finish within the recorded frames"
            return {}
        if not exp.done:
            result.reason = f"{name} aborted in replay: {exp.reason}"
            return {}
        out[name] = records_to_array(exp.records)
    return out


def _await_answer(bus, protocol, counter: int, timeout: float) -> bool:
    """Wait for the valve frame answering the angle frame with `counter`."""
    deadline = time.monotonic() + timeout
    while (left := deadline - time.monotonic()) > 0:
        msg = bus.recv(timeout=min(left, 0.05))
        if msg is None or msg.arbitration_id != protocol.valve_frame_id:
            continue
        try:
            if protocol.decode_valve(msg).counter == counter:
                return True
        except ProtocolError:
            continue
    return False


def replay_recording(recording: Recording, *, mode: str = "can", rate: float = 0.0,
                     tolerances: dict | None = None, dbc_file: str = "",
                     timeout: float = 120.0, answer_timeout: float = 5.0,
                     clock_every: int = CLOCK_EVERY) -> ReplayResult:
    """Replay a loaded recording and compare; see the module docstring."""
    if mode not in ("can", "tuner"):
        raise ValueError(f"mode must be 'can' or 'tuner', got {mode!r}")
    if isinstance(clock_every, bool) or not isinstance(clock_every, int) or clock_every < 1:
        raise ValueError(f"clock_every must be an int >= 1, got {clock_every!r}")
    result = ReplayResult(mode=mode)
    wall = time.monotonic()
    session = _Session(recording, mode, dbc_file, timeout)
    try:
        session.build()
        if mode == "can":
            replayed = _play_frames(session, result, rate, answer_timeout, clock_every)
            if replayed:
                for exp in recording.experiments:
                    result.deviations += compare_data(exp.name, exp.data, replayed[exp.name])
        else:
            for exp in recording.experiments:
                session.player.data_pubs[exp.name].publish(
                    records_message(records_from_array(exp.data)))
                if exp.name == "ramp_experiment":   # the step needs the tuner's deadband first
                    session.wait("the deadband", lambda: (session.player.summary or {}).get(
                        "status", "waiting") != "waiting")
            result.recorded_seconds = recording.experiment_span
        if not result.reason:
            summary = session.tuner_result()
            result.summary = summary
            if summary.get("status") not in TUNED_STATUSES:
                result.reason = f"the tuner rejected the replayed data at " \
                    f"{summary.get('stage')}: {summary.get('reason')}"
            else:
                result.deviations += compare_summaries(recording.summary, summary, tolerances)
    except TimeoutError as exc:
        result.reason = str(exc)
    finally:
        session.close()
    result.wall_seconds = time.monotonic() - wall
    result.ok = not result.reason and not result.moved and bool(result.deviations)
    return result


def replay_bag(path, **kwargs) -> ReplayResult:
    """Load the bag at `path` (raises ReplayError) and replay it."""
    recover = kwargs.pop("recover", False)
    return replay_recording(load_recording(path, recover=recover), **kwargs)


def build_parser() -> ArgumentParser:
    parser = ArgumentParser(
        prog="replay", description="Replay a recorded standstill run over a virtual CAN bus "
        "and check that the tuner still derives what it derived then.")
    parser.add_argument("bag", help="bag directory or .mcap file")
    parser.add_argument("--mode", choices=("can", "tuner"), default="can",
                        help="can: frames -> bridge -> experiments -> tuner (default); "
                             "tuner: recorded experiment data -> tuner")
    parser.add_argument("--rate", type=float, default=0.0,
                        help="play at this multiple of real time (0: as fast as possible)")
    parser.add_argument("--clock-every", type=int, default=CLOCK_EVERY,
                        help="can mode: publish /clock with every N-th frame (node timers "
                             f"tick at N samples; default {CLOCK_EVERY}, as autotune's)")
    parser.add_argument("--tolerance", action="append", default=[], metavar="NAME=VALUE",
                        help="override a tolerance: NAME=ABS or NAME=REL%% (repeatable); "
                             f"names: {', '.join(TOLERANCES)}")
    parser.add_argument("--dbc-file", default="",
                        help="DBC of the recorded frames (default: the package's)")
    parser.add_argument("--recover", action="store_true",
                        help="read a damaged or truncated bag up to its last complete chunk")
    parser.add_argument("--timeout", type=float, default=120.0,
                        help="wall-clock limit of each wait in s")
    parser.add_argument("--quiet", action="store_true", help="print only the verdict")
    return parser


def main(argv=None) -> int:
    """``replay BAG ...``: exit status 0 pass, 1 values moved, `cli.USAGE`, `cli.DATA`."""
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    if args.rate < 0:
        print("replay: --rate must be >= 0", file=sys.stderr)
        return USAGE
    if args.clock_every < 1:
        print("replay: --clock-every must be >= 1", file=sys.stderr)
        return USAGE
    try:
        tolerances = dict(TOLERANCES)
        tolerances.update(parse_tolerance(t) for t in args.tolerance)
    except ValueError as exc:
        print(f"replay: {exc}", file=sys.stderr)
        return USAGE
    dbc = args.dbc_file or ""
    if dbc and not os.path.isfile(dbc):
        print(f"replay: no DBC file {dbc!r}", file=sys.stderr)
        return USAGE
    try:
        recording = load_recording(args.bag, recover=args.recover)
    except ReplayError as exc:
        hint = "; try --recover" if exc.damaged and not args.recover else ""
        print(f"replay: {args.bag}: {exc}{hint}", file=sys.stderr)
        return DATA
    if recording.recovered and not args.quiet:
        print(f"replay: {args.bag} was damaged; replaying what could be recovered")
    try:
        result = replay_recording(recording, mode=args.mode, rate=args.rate,
                                  tolerances=tolerances, dbc_file=dbc, timeout=args.timeout,
                                  clock_every=args.clock_every)
    except ReplayError as exc:
        print(f"replay: {args.bag}: {exc}", file=sys.stderr)
        return DATA
    if not args.quiet:
        for dev in result.deviations:
            print(dev.describe())
        speed = result.recorded_seconds / result.wall_seconds if result.wall_seconds else 0.0
        extra = f", {result.frames} frames, {result.unanswered} unanswered" \
            if args.mode == "can" else ""
        print(f"replayed {result.recorded_seconds:.1f} s of recording in "
              f"{result.wall_seconds:.1f} s ({speed:.1f}x real time{extra})")
    moved = result.moved
    if result.ok:
        print(f"PASS {args.bag}: {len(result.deviations)} values within tolerance")
        return OK
    why = result.reason or f"{len(moved)} value(s) moved: " + ", ".join(d.name for d in moved)
    print(f"FAIL {args.bag}: {why}")
    return NO_RESULT


if __name__ == "__main__":
    sys.exit(main())
