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

The YAML documents are untrusted input like the rest of the bag: each is size capped
(``BagLimits.max_yaml_bytes``) and checked against the structure the nodes write
(:func:`check_summary`, :func:`check_config`), values included (types, the int64 range of
ROS integers), so that nothing downstream meets a type it does not expect.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import math

import numpy as np

from ..bag.reader import BagReader, load_yaml
from ..bag.writer import CAN_FRAME_TYPE, BagError
from ..core.experiments import ExperimentError, array_from_message, records_from_array
from ..topics import (BRIDGE_CONFIG_TOPIC, CAN_RX_TOPIC, TUNER_SUMMARY_TOPIC, VALIDATION_TOPIC,
                      TunerStatus)
from .compare import TOLERANCES, summary_value

__all__ = ["ReplayError", "RecordedFrame", "RecordedExperiment", "Recording", "load_recording",
           "check_summary", "check_validation", "check_config", "check_parameters",
           "EXPERIMENTS", "VALIDATION_NUMBERS",
           "TUNED_STATUSES", "REQUIRED_TOPICS"]

EXPERIMENTS = ("ramp_experiment", "step_experiment")
TUNED_STATUSES = TunerStatus.TUNED_ALL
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

    ``damaged`` is True when the file itself is truncated or corrupt (recovery may help);
    ``invalid`` when recorded content does not have the structure the nodes write (a
    malformed bag, not merely an incomplete one).
    """

    def __init__(self, message: str, damaged: bool = False, invalid: bool = False):
        super().__init__(message)
        self.damaged = damaged
        self.invalid = invalid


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


_INT64 = 2**63
SUMMARY_TEXT = ("status", "stage", "reason", "rule")
"""Summary keys that hold text."""
SUMMARY_SECTIONS = ("deadband", "plant", "controller", "search")
"""Summary keys that hold a mapping of values."""
SUMMARY_NUMBERS = ("deadband.d_pos", "deadband.d_neg", "deadband.d_stop_pos",
                   "deadband.d_stop_neg", "plant.K", "plant.tau", "plant.theta")
"""Summary values that are numbers (inspect prints them as such)."""
SUMMARY_REQUIRED = {"deadband": ("d_pos", "d_neg"), "plant": ("K", "tau", "theta")}
"""Keys every summary section the tuner writes holds."""


def _yaml(text: str, what: str) -> dict:
    try:
        value = load_yaml(text, what)
    except BagError as exc:
        raise ReplayError(str(exc), invalid=True) from None
    if not isinstance(value, dict):
        raise ReplayError(f"{what} is not a YAML mapping", invalid=True)
    return value


def _is_scalar(value) -> bool:
    """A bool, an int64, a float or a string (what a ROS parameter or a summary value is)."""
    if isinstance(value, int) and not isinstance(value, bool):
        return -_INT64 <= value < _INT64
    return isinstance(value, (bool, float, str))


def _is_number(value) -> bool:
    return not isinstance(value, (bool, str)) and _is_scalar(value)


def _mapping(value, what: str) -> dict:
    if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
        raise ReplayError(f"{what} is not a mapping with string keys", invalid=True)
    return value


def check_parameters(value, what: str) -> dict:
    """Check recorded ROS parameters: a mapping of names to values a node can be given.

    Values are ``None``, a bool, an int64, a float, a string, or a list of one of these
    types (not None).

    Raises
    ------
    ReplayError
        Naming the parameter (never its value).
    """
    params = _mapping(value, what)
    for name, item in params.items():
        if item is None or _is_scalar(item):
            continue
        if isinstance(item, list) and all(_is_scalar(v) for v in item) and \
                len({type(v) for v in item}) <= 1:
            continue
        raise ReplayError(f"{what}: parameter {name[:60]!r} has a value no ROS parameter "
                          "can hold", invalid=True)
    return params


def check_summary(value, what: str = TUNER_SUMMARY_TOPIC) -> dict:
    """Check a tuner summary (``/tuner/summary``) has the structure the tuner writes.

    The text keys (`SUMMARY_TEXT`) hold strings, the sections (`SUMMARY_SECTIONS`) mappings,
    every compared value of `compare.TOLERANCES` is a scalar, the values of
    `SUMMARY_NUMBERS` are numbers and ``tuner_parameters`` are ROS parameters. Absent keys
    (older summaries) are fine.

    Raises
    ------
    ReplayError
        Naming the key that is wrong.
    """
    summary = _mapping(value, what)
    for key in SUMMARY_TEXT:
        if summary.get(key) is not None and not isinstance(summary[key], str):
            raise ReplayError(f"{what}: {key} is not a string", invalid=True)
    for key in SUMMARY_SECTIONS:
        if summary.get(key) is not None:
            section = _mapping(summary[key], f"{what}: {key}")
            for name in SUMMARY_REQUIRED.get(key, ()):
                if name not in section:
                    raise ReplayError(f"{what}: {key}.{name} is missing", invalid=True)
    controller = summary.get("controller") or {}
    for key, item in controller.items():
        if not _is_scalar(item):
            raise ReplayError(f"{what}: controller.{key[:60]} is not a number or a string",
                              invalid=True)
    for name in TOLERANCES:
        item = summary_value(summary, name)
        if item is not None and not _is_scalar(item):
            raise ReplayError(f"{what}: {name} is not a number or a string", invalid=True)
    for name in SUMMARY_NUMBERS:
        item = summary_value(summary, name)
        if item is not None and not _is_number(item):
            raise ReplayError(f"{what}: {name} is not a number", invalid=True)
    if summary.get("tuner_parameters") is not None:
        check_parameters(summary["tuner_parameters"], f"{what}: tuner_parameters")
    return summary


VALIDATION_NUMBERS = ("nrmse", "hfr", "saturation")
"""Values of the validation result (``/controller/validation``) that are numbers."""


def check_validation(value, what: str = VALIDATION_TOPIC) -> dict:
    """Check a validation result has the structure the controller writes: a mapping whose
    `VALIDATION_NUMBERS` are numbers where present (None allowed).

    Raises
    ------
    ReplayError
        Naming the key that is wrong.
    """
    if not isinstance(value, dict):
        raise ReplayError(f"{what} is not a YAML mapping", invalid=True)
    for key in VALIDATION_NUMBERS:
        item = value.get(key)
        if item is not None and not _is_number(item):
            raise ReplayError(f"{what}: {key} is not a number", invalid=True)
    return value


def check_config(value, what: str, *, started: bool = True) -> dict:
    """Check a node's ``~/config`` (``{node, parameters}``, experiments with ``start_stamp``).

    Parameters
    ----------
    value : object
        The parsed YAML.
    what : str
        The topic, for messages.
    started : bool
        An experiment's config: ``start_stamp`` (a finite number) and ``parameters`` are
        required.

    Raises
    ------
    ReplayError
        Naming what is missing or wrong.
    """
    config = _mapping(value, what)
    if started:
        if "start_stamp" not in config or "parameters" not in config:
            raise ReplayError(f"{what} lacks start_stamp or parameters", invalid=True)
        stamp = config["start_stamp"]
        if not _is_number(stamp) or not math.isfinite(stamp):
            raise ReplayError(f"{what}: start_stamp is not a finite number", invalid=True)
    if config.get("parameters") is not None:
        check_parameters(config["parameters"], f"{what}: parameters")
    return config


def _float_array(msg, topic: str) -> np.ndarray:
    try:
        data = array_from_message(msg)
        if data.size:
            records_from_array(data)      # the checks replay's tuner mode applies
    except ExperimentError as exc:
        raise ReplayError(f"{topic}: {exc}", invalid=True) from None
    if data.size == 0:
        raise ReplayError(f"{topic}: the experiment recorded no samples")
    return data


_SHOWN_TOPICS = 12


def _short(text: str, limit: int = 80) -> str:
    """`text` from a bag on one line and shortened, for a message."""
    text = text.replace("\n", " ")
    return text if len(text) <= limit else text[:limit] + "..."


def _check_topics(reader: BagReader) -> None:
    topics = reader.topics
    counts = reader.message_counts
    missing = [t for t in REQUIRED_TOPICS if t not in topics or counts.get(t, 0) == 0]
    if missing:
        present = sorted(_short(t) for t in topics if counts.get(t))
        shown = ", ".join(present[:_SHOWN_TOPICS]) + \
            (f" and {len(present) - _SHOWN_TOPICS} more" if len(present) > _SHOWN_TOPICS else "")
        raise ReplayError(f"bag lacks {', '.join(missing)} (has {shown}); see the replay "
                          "contract in docs/replay.md")
    wrong = [f"{t} is {_short(topics[t])}, not {want}" for t, want in REQUIRED_TOPICS.items()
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
                summaries.append(check_summary(_yaml(msg.data, topic), topic))
            elif topic == BRIDGE_CONFIG_TOPIC:
                config = check_config(_yaml(msg.data, topic), topic, started=False)
                bridge = dict(config.get("parameters") or {})
            else:
                name, kind = topic.strip("/").split("/")
                if kind == "data":
                    data[name].append(_float_array(msg, topic))
                else:
                    configs[name].append(check_config(_yaml(msg.data, topic), topic))
    except BagError as exc:
        raise ReplayError(f"unreadable bag: {exc}", invalid=True,
                          damaged=exc.reason in ("truncated", "corrupt")) from None

    experiments = []
    for name in EXPERIMENTS:
        if len(data[name]) != 1 or len(configs[name]) != 1:
            raise ReplayError(f"{name}: the bag holds {len(configs[name])} start(s) and "
                              f"{len(data[name])} result(s); replay needs one finished run "
                              "of each experiment")
        config = configs[name][0]
        start = float(config["start_stamp"])
        parameters = dict(config["parameters"] or {})
        if name == "step_experiment" and "repeats" in parameters:
            # a step experiment that predates its rounds ran exactly `repeats` steps, one that
            # predates the square wave ran none
            parameters.setdefault("repeats_max", parameters["repeats"])
            parameters.setdefault("wave", False)
        experiments.append(RecordedExperiment(name, start, parameters, data[name][0]))
    experiments.sort(key=lambda e: e.start)

    tuned = [s for s in summaries if s.get("status") in TUNED_STATUSES]
    if not tuned:
        last = summaries[-1]
        raise ReplayError(f"no tuned result in {TUNER_SUMMARY_TOPIC} (last status "
                          f"{_short(last.get('status') or '')!r}: "
                          f"{_short(last.get('reason') or '')}); nothing to compare with")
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
