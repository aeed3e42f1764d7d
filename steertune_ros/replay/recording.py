"""What a bag must hold to be replayed, and loading it (the replay contract, no rclpy).

A bag recorded by the recorder during a standstill run (``autotune`` or the nodes started by
hand) holds, among others:

============================  ========================  ==========================================
topic                         type                      needed for
============================  ========================  ==========================================
``/can/rx``                   can_msgs/msg/Frame        the angle-sensor frames, put back on CAN
``/ramp_experiment/data``     std_msgs/Float64MultiArray  the ramp as recorded (tuner input)
``/step_experiment/data``     std_msgs/Float64MultiArray  the step as recorded (tuner input)
``/tuner/summary``            std_msgs/String (YAML)    the result to reproduce (status ``tuned``,
                                                        ``applied`` or ``tuned_not_applied``)
``/ramp_experiment/config``   std_msgs/String (YAML)    parameters and start stamp of the ramp
``/step_experiment/config``   std_msgs/String (YAML)    parameters and start stamp of the step
``/can_bridge/config``        std_msgs/String (YAML)    bridge parameters (optional)
============================  ========================  ==========================================

The frames replay needs are those of ``/can/rx`` from the first experiment's start to the
last one's end. :func:`load_recording` checks all of it and raises :class:`ReplayError` with a
message that names what is missing or wrong.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import yaml

from ..bag.reader import BagReader
from ..bag.writer import CAN_FRAME_TYPE, BagError
from ..core.experiments import ExperimentError, array_from_message
from ..topics import BRIDGE_CONFIG_TOPIC, CAN_RX_TOPIC, TUNER_SUMMARY_TOPIC

__all__ = ["ReplayError", "RecordedFrame", "RecordedExperiment", "Recording", "load_recording",
           "EXPERIMENTS", "TUNED_STATUSES", "REQUIRED_TOPICS"]

EXPERIMENTS = ("ramp_experiment", "step_experiment")
TUNED_STATUSES = ("tuned", "applied", "tuned_not_applied", "apply_failed")
FLOAT_ARRAY = "std_msgs/msg/Float64MultiArray"
STRING = "std_msgs/msg/String"

REQUIRED_TOPICS = {
    CAN_RX_TOPIC: CAN_FRAME_TYPE,
    TUNER_SUMMARY_TOPIC: STRING,
    **{f"/{name}/data": FLOAT_ARRAY for name in EXPERIMENTS},
    **{f"/{name}/config": STRING for name in EXPERIMENTS},
}
"""Topic -> type every replayable bag holds."""


class ReplayError(RuntimeError):
    """The bag cannot be replayed; the message says what is missing or wrong.

    ``damaged`` is True when the file itself is truncated or corrupt (recovery may help).
    """

    def __init__(self, message: str, damaged: bool = False):
        super().__init__(message)
        self.damaged = damaged


@dataclass(frozen=True)
class RecordedFrame:
    """One CAN frame of ``/can/rx``."""

    t: float            # frame timestamp [s] (the sensor's time base)
    can_id: int
    data: bytes
    is_extended: bool = False
    is_error: bool = False


@dataclass
class RecordedExperiment:
    """One experiment of the bag: how it was started and what it recorded."""

    name: str
    start: float                 # stamp of the angle sample it started on [s]
    parameters: dict
    data: np.ndarray             # (N, len(RECORD_FIELDS)), as published on ~/data


@dataclass
class Recording:
    """Everything replay takes from a bag."""

    path: str
    frames: list[RecordedFrame]
    experiments: list[RecordedExperiment]
    summary: dict                                   # the last tuned /tuner/summary
    bridge_parameters: dict = field(default_factory=dict)
    recovered: bool = False                         # read from a damaged bag

    @property
    def tuner_parameters(self) -> dict:
        """Tuner parameters of the recorded result ({} if the summary predates them).

        A summary that predates the tuning search (no ``search`` key) was tuned without it.
        """
        params = dict(self.summary.get("tuner_parameters") or {})
        if params:
            params.setdefault("search", False)
        return params

    def experiment(self, name: str) -> RecordedExperiment:
        return next(e for e in self.experiments if e.name == name)

    @property
    def experiment_span(self) -> float:
        """Seconds from the first experiment's start to the last experiment sample."""
        return max(e.data[-1, 0] for e in self.experiments) - \
            min(e.start for e in self.experiments)

    @property
    def duration(self) -> float:
        """Seconds of frames replay plays (first experiment start to the last frame it needs)."""
        return self.frames[-1].t - self.frames[0].t if self.frames else 0.0


def _yaml(text: str, what: str) -> dict:
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ReplayError(f"{what} is not valid YAML: {exc}") from None
    if not isinstance(value, dict):
        raise ReplayError(f"{what} is not a YAML mapping")
    return value


def _float_array(msg, topic: str) -> np.ndarray:
    try:
        data = array_from_message(msg)
    except ExperimentError as exc:
        raise ReplayError(f"{topic}: {exc}") from None
    if data.size == 0:
        raise ReplayError(f"{topic}: the experiment recorded no samples")
    return data


def _check_topics(reader: BagReader) -> None:
    topics = reader.topics
    counts = reader.message_counts
    missing = [t for t in REQUIRED_TOPICS if t not in topics or counts.get(t, 0) == 0]
    if missing:
        raise ReplayError(f"bag lacks {', '.join(missing)} (has "
                          f"{', '.join(sorted(t for t in topics if counts.get(t)))}); see "
                          "the replay contract in docs/replay.md")
    wrong = [f"{t} is {topics[t]}, not {want}" for t, want in REQUIRED_TOPICS.items()
             if topics[t] != want]
    if wrong:
        raise ReplayError("wrong message types: " + "; ".join(wrong))


def load_recording(path, *, recover: bool = False) -> Recording:
    """Read and check everything replay needs from the bag at `path`.

    Parameters
    ----------
    path : str or path-like
        Bag directory or ``.mcap`` file.
    recover : bool
        Read a damaged or truncated bag up to its last complete chunk.

    Raises
    ------
    ReplayError
        Unreadable bag, missing topics, wrong types, no experiment or no tuned result.
    """
    try:
        reader = BagReader(path, recover=recover)
        _check_topics(reader)
        frames = []
        configs = {name: [] for name in EXPERIMENTS}
        data = {name: [] for name in EXPERIMENTS}
        summaries = []
        bridge = {}
        wanted = [CAN_RX_TOPIC, TUNER_SUMMARY_TOPIC, *(f"/{n}/{k}" for n in EXPERIMENTS
                                                 for k in ("data", "config"))]
        if BRIDGE_CONFIG_TOPIC in reader.topics:
            wanted.append(BRIDGE_CONFIG_TOPIC)
        for bag_msg, msg in reader.decoded(wanted):
            topic = bag_msg.topic
            if topic == CAN_RX_TOPIC:
                stamp = msg.header.stamp
                dlc = max(0, min(int(msg.dlc), len(msg.data)))
                frames.append(RecordedFrame(stamp.sec + stamp.nanosec * 1e-9, int(msg.id),
                                            bytes(msg.data[:dlc]), bool(msg.is_extended),
                                            bool(msg.is_error)))
            elif topic == TUNER_SUMMARY_TOPIC:
                summaries.append(_yaml(msg.data, topic))
            elif topic == BRIDGE_CONFIG_TOPIC:
                bridge = dict(_yaml(msg.data, topic).get("parameters") or {})
            else:
                name, kind = topic.strip("/").split("/")
                if kind == "data":
                    data[name].append(_float_array(msg, topic))
                else:
                    configs[name].append(_yaml(msg.data, topic))
    except BagError as exc:
        raise ReplayError(f"unreadable bag: {exc}",
                          damaged=exc.reason in ("truncated", "corrupt")) from None

    experiments = []
    for name in EXPERIMENTS:
        if len(data[name]) != 1 or len(configs[name]) != 1:
            raise ReplayError(f"{name}: the bag holds {len(configs[name])} start(s) and "
                              f"{len(data[name])} result(s); replay needs one finished run "
                              "of each experiment")
        config = configs[name][0]
        try:
            start = float(config["start_stamp"])
            parameters = dict(config["parameters"])
        except (KeyError, TypeError, ValueError):
            raise ReplayError(f"/{name}/config lacks start_stamp or parameters") from None
        experiments.append(RecordedExperiment(name, start, parameters, data[name][0]))
    experiments.sort(key=lambda e: e.start)

    tuned = [s for s in summaries if s.get("status") in TUNED_STATUSES]
    if not tuned:
        last = summaries[-1]
        raise ReplayError(f"no tuned result in {TUNER_SUMMARY_TOPIC} (last status "
                          f"{last.get('status')!r}: {last.get('reason', '')}); nothing to "
                          "compare with")
    first = experiments[0].start
    frames = [f for f in frames if f.t >= first - 1e-9]
    if not frames:
        raise ReplayError(f"{CAN_RX_TOPIC} holds no frame after the first experiment started "
                          f"(t = {first:.3f} s)")
    for exp in experiments:
        if not any(abs(f.t - exp.start) < 1e-6 for f in frames):
            raise ReplayError(f"{CAN_RX_TOPIC} holds no frame at the start of {exp.name} "
                              f"(t = {exp.start:.6f} s): frames were lost")
        if exp.data[-1, 0] > frames[-1].t + 1e-6:
            raise ReplayError(f"{CAN_RX_TOPIC} ends at {frames[-1].t:.3f} s, before "
                              f"{exp.name} ended ({exp.data[-1, 0]:.3f} s): bag truncated")
    return Recording(str(path), frames, experiments, tuned[-1], bridge,
                     recovered=reader.recovered)
