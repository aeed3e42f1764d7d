"""Write rosbag2-compatible bag directories with MCAP storage, without ROS.

Layout, as ``ros2 bag record -s mcap`` produces it::

    <dir>/metadata.yaml      rosbag2 metadata, format version 9
    <dir>/<dir name>_0.mcap  profile 'ros2', schema encoding 'ros2msg', message encoding 'cdr'

Messages arrive as CDR bytes already serialised by rclpy (``raw=True`` subscriptions);
raw CAN frames are serialised here as ``can_msgs/msg/Frame``.

Crash safety: ``metadata.yaml`` is written when the bag is opened (zero counts) and rewritten
on every :meth:`BagWriter.flush` and at :meth:`BagWriter.close`.  Chunks are small (256 KiB by
default) and are also closed whenever they span more than `max_chunk_interval_ns` of log
time, so a killed writer loses at most about that much data.  The MCAP file of a killed
writer has no summary section; rescue its complete chunks with ``mcap recover`` (the Go CLI)
or with :func:`steertune_ros.bag.reader.recover`, or read it with
``BagReader(path, recover=True)``.
"""

from __future__ import annotations

import numbers
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml
from mcap.exceptions import McapError
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType
from mcap.writer import Writer as McapWriter

from .msgdefs import encode_message, message_definition, normalize_type_name

__all__ = [
    "BAG_VERSION",
    "CAN_FRAME_TYPE",
    "BagError",
    "BagWriter",
    "normalize_qos_profiles",
    "serialize_can_frame",
]

BAG_VERSION = 9
CAN_FRAME_TYPE = "can_msgs/msg/Frame"
_TOPIC_RE = re.compile(r"^(/[A-Za-z_][A-Za-z0-9_]*)+$")
_UINT64 = 2**64
# metadata.yaml is rewritten on every flush (once a second while recording): libyaml's dumper
# where PyYAML has it, the same safe representation either way.
_YAML_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)

_QOS_ENUMS = {
    "history": ("system_default", "keep_last", "keep_all", "unknown"),
    "reliability": ("system_default", "reliable", "best_effort", "unknown", "best_available"),
    "durability": ("system_default", "transient_local", "volatile", "unknown",
                   "best_available"),
    "liveliness": ("system_default", "automatic", "manual_by_node", "manual_by_topic",
                   "unknown", "best_available"),
}
_QOS_TIMES = ("deadline", "lifespan", "liveliness_lease_duration")
_QOS_KEYS = ("history", "depth", "reliability", "durability", "deadline", "lifespan",
             "liveliness", "liveliness_lease_duration", "avoid_ros_namespace_conventions")


class BagError(RuntimeError):
    """A bag cannot be created, written, read or recovered.

    Attributes
    ----------
    reason : str
        Short machine-readable cause, e.g. ``"exists"``, ``"io"``, ``"closed"``,
        ``"truncated"``, ``"corrupt"``, ``"not_found"``.
    """

    def __init__(self, message: str, reason: str = "io"):
        super().__init__(message)
        self.reason = reason


def _check_time(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer number of nanoseconds, got {value!r}")
    if not 0 <= int(value) < _UINT64:
        raise ValueError(f"{name} must be in [0, 2**64), got {value}")
    return int(value)


def _enum_name(field: str, value) -> str:
    names = _QOS_ENUMS[field]
    if isinstance(value, bool):
        raise ValueError(f"QoS {field} must be a name or an integer, got {value!r}")
    if isinstance(value, numbers.Integral):
        if not 0 <= int(value) < len(names):
            raise ValueError(f"QoS {field} value {value} not in 0..{len(names) - 1}")
        return names[int(value)]
    if isinstance(value, str) and value.lower() in names:
        return value.lower()
    raise ValueError(f"QoS {field} {value!r} is not one of {names}")


def normalize_qos_profiles(qos_profiles: str | Sequence[Mapping[str, Any]]) -> list[dict]:
    """Return offered QoS profiles as the list of dicts rosbag2 version 9 writes.

    Parameters
    ----------
    qos_profiles : str or sequence of mapping
        ``""`` (none known), the YAML text rosbag2 stores (version 4..8 integer enums or
        version 9 names), or already parsed profiles.  Missing keys take the rmw defaults
        (``system_default``, depth 0, durations 0).

    Returns
    -------
    list of dict
        Keys ``history, depth, reliability, durability, deadline, lifespan, liveliness,
        liveliness_lease_duration, avoid_ros_namespace_conventions``; enums as lower-case
        names, durations as ``{sec, nsec}``.

    Raises
    ------
    ValueError
        If the text is not YAML, not a list of mappings, or holds unknown keys or values.
    """
    if isinstance(qos_profiles, str):
        if not qos_profiles.strip():
            return []
        try:
            parsed = yaml.safe_load(qos_profiles)
        except yaml.YAMLError as exc:
            raise ValueError(f"offered QoS profiles are not valid YAML: {exc}") from exc
    else:
        parsed = qos_profiles
    if parsed is None:
        return []
    if not isinstance(parsed, (list, tuple)) or not all(isinstance(p, Mapping) for p in parsed):
        raise ValueError(f"offered QoS profiles must be a list of mappings, got {parsed!r}")
    result = []
    for profile in parsed:
        unknown = set(profile) - set(_QOS_KEYS)
        if unknown:
            raise ValueError(f"unknown QoS keys {sorted(unknown)}; allowed {_QOS_KEYS}")
        out: dict[str, Any] = {}
        for key in _QOS_KEYS:
            value = profile.get(key)
            if key in _QOS_ENUMS:
                out[key] = _enum_name(key, 0 if value is None else value)
            elif key in _QOS_TIMES:
                value = value or {"sec": 0, "nsec": 0}
                if not isinstance(value, Mapping) or set(value) != {"sec", "nsec"} or not all(
                        isinstance(v, numbers.Integral) and not isinstance(v, bool)
                        for v in value.values()):
                    raise ValueError(f"QoS {key} must be {{sec: int, nsec: int}}, got {value!r}")
                out[key] = {"sec": int(value["sec"]), "nsec": int(value["nsec"])}
            elif key == "depth":
                value = 0 if value is None else value
                if isinstance(value, bool) or not isinstance(value, numbers.Integral) \
                        or value < 0:
                    raise ValueError(f"QoS depth must be a non-negative integer, got {value!r}")
                out[key] = int(value)
            else:
                value = False if value is None else value
                if not isinstance(value, bool):
                    raise ValueError(f"QoS {key} must be a bool, got {value!r}")
                out[key] = value
        result.append(out)
    return result


def serialize_can_frame(*, stamp_ns: int, can_id: int, data: bytes, is_extended: bool = False,
                        is_rtr: bool = False, is_error: bool = False, dlc: int | None = None,
                        frame_id: str = "") -> bytes:
    """Serialise a CAN frame as a CDR ``can_msgs/msg/Frame``.

    Parameters
    ----------
    stamp_ns : int
        ``header.stamp`` in ns since the epoch of the recording clock.
    can_id : int
        Arbitration id (11 bit, or 29 bit if `is_extended` or `is_error`).
    data : bytes
        0..8 payload bytes (classic CAN; padded with zeros to the fixed ``uint8[8]``).
    is_extended, is_rtr, is_error : bool
        Frame flags.
    dlc : int, optional
        Data length code, default ``len(data)`` (give it for remote frames).
    frame_id : str
        ``header.frame_id``.

    Returns
    -------
    bytes
        CDR (little-endian encapsulation) message.

    Raises
    ------
    ValueError
        If a field is out of range.
    """
    stamp_ns = _check_time(stamp_ns, "stamp_ns")
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    if sec >= 2**31:
        raise ValueError(f"stamp_ns {stamp_ns} does not fit builtin_interfaces/Time (int32 sec)")
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise ValueError(f"data must be bytes, got {type(data).__name__}")
    data = bytes(data)
    if len(data) > 8:
        raise ValueError(f"classic CAN frames carry at most 8 data bytes, got {len(data)}")
    for name, flag in (("is_extended", is_extended), ("is_rtr", is_rtr), ("is_error", is_error)):
        if not isinstance(flag, bool):
            raise ValueError(f"{name} must be a bool, got {flag!r}")
    limit = 2**29 if (is_extended or is_error) else 2**11
    if isinstance(can_id, bool) or not isinstance(can_id, numbers.Integral) \
            or not 0 <= can_id < limit:
        raise ValueError(f"can_id {can_id!r} outside 0..0x{limit - 1:X}")
    dlc = len(data) if dlc is None else dlc
    if isinstance(dlc, bool) or not isinstance(dlc, numbers.Integral) or not 0 <= dlc <= 8:
        raise ValueError(f"dlc must be in 0..8, got {dlc!r}")
    if not is_rtr and dlc != len(data):
        raise ValueError(f"dlc {dlc} != {len(data)} data bytes")
    if not isinstance(frame_id, str):
        raise ValueError(f"frame_id must be a string, got {frame_id!r}")
    return encode_message(CAN_FRAME_TYPE, {
        "header": {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": frame_id},
        "id": int(can_id),
        "is_rtr": is_rtr,
        "is_extended": is_extended,
        "is_error": is_error,
        "dlc": int(dlc),
        "data": data.ljust(8, b"\0"),
    })


@dataclass
class _Topic:
    type_name: str
    channel_id: int
    qos: list
    type_hash: str
    count: int = 0


class BagWriter:
    """Write a rosbag2 bag directory: ``<dir>/metadata.yaml`` + ``<dir>/<name>_0.mcap``.

    Parameters
    ----------
    path : str or path-like
        Bag directory; must not exist yet (parents are created).
    chunk_size : int
        Uncompressed chunk size in bytes after which a chunk is written out.
    compression : {"zstd", "lz4", None}
        MCAP chunk compression (internal to the file; rosbag2 reports none).
    max_chunk_interval_ns : int or None
        Also close the current chunk once it spans this much log time (default 1 s), which
        bounds the data lost if the process dies; None disables.
    custom_data : mapping of str to str, optional
        rosbag2 ``custom_data``.
    ros_distro : str, optional
        Stored in the metadata; default ``$ROS_DISTRO`` or ``""``.

    Raises
    ------
    BagError
        ``"exists"`` if `path` exists, ``"io"`` if it cannot be created or written.
    ValueError
        For invalid arguments.
    """

    def __init__(self, path, *, chunk_size: int = 256 * 1024, compression: str | None = "zstd",
                 max_chunk_interval_ns: int | None = 1_000_000_000,
                 custom_data: Mapping[str, str] | None = None, ros_distro: str | None = None):
        if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size <= 0:
            raise ValueError(f"chunk_size must be a positive integer, got {chunk_size!r}")
        compressions = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                        None: CompressionType.NONE, "none": CompressionType.NONE,
                        "": CompressionType.NONE}
        if compression not in compressions:
            raise ValueError(f"compression must be 'zstd', 'lz4' or None, got {compression!r}")
        if max_chunk_interval_ns is not None:
            max_chunk_interval_ns = _check_time(max_chunk_interval_ns, "max_chunk_interval_ns")
        custom = dict(custom_data or {})
        if not all(isinstance(k, str) and isinstance(v, str) for k, v in custom.items()):
            raise ValueError("custom_data must map str to str")
        self.path = Path(path)
        self.custom_data = custom
        self.ros_distro = os.environ.get("ROS_DISTRO", "") if ros_distro is None else ros_distro
        self.max_chunk_interval_ns = max_chunk_interval_ns
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._chunk_start_ns: int | None = None
        self._closed = True  # until the file is open
        self._stream = None

        if self.path.exists() or self.path.is_symlink():
            raise BagError(f"bag directory {str(self.path)!r} already exists", "exists")
        try:
            self.path.mkdir(parents=True)
        except FileExistsError:
            raise BagError(f"bag directory {str(self.path)!r} already exists", "exists") from None
        except OSError as exc:
            raise BagError(f"cannot create bag directory {str(self.path)!r}: {exc}") from exc
        self.file_name = f"{self.path.name}_0.mcap"
        try:
            self._stream = open(self.path / self.file_name, "xb")
            self._mcap = McapWriter(
                self._stream,
                chunk_size=chunk_size,
                compression=compressions[compression],
                enable_crcs=True,
                enable_data_crcs=True,
            )
            self._mcap.start(profile="ros2", library=f"steertune_ros; {LIBRARY_IDENTIFIER}")
            self._stream.flush()
            self._closed = False
            self._write_metadata()
        except (OSError, McapError, BagError) as exc:
            self._closed = True
            if self._stream is not None:
                self._stream.close()
            raise BagError(f"cannot write bag {str(self.path)!r}: {exc}") from exc

    # -- context manager ----------------------------------------------------------------------
    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has run."""
        return self._closed

    @property
    def mcap_path(self) -> Path:
        """Path of the MCAP storage file."""
        return self.path / self.file_name

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return sum(t.count for t in self._topics.values())

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f"bag {str(self.path)!r} is closed", "closed")

    # -- topics and messages ------------------------------------------------------------------
    def add_topic(self, topic: str, type_name: str, *,
                  qos_profiles: str | Sequence[Mapping[str, Any]] = "",
                  type_description_hash: str = "") -> None:
        """Register `topic` with its message type (once; repeated calls are no-ops).

        Parameters
        ----------
        topic : str
            Fully qualified topic name, e.g. ``'/steering/angle'``.
        type_name : str
            ROS type, e.g. ``'sensor_msgs/msg/JointState'``.
        qos_profiles : str or sequence of mapping
            Offered QoS profiles as rosbag2 stores them (see :func:`normalize_qos_profiles`).
        type_description_hash : str
            ``RIHS01_...`` type hash if known.

        Raises
        ------
        ValueError
            Bad topic name, unknown type, or the topic is registered with another type.
        BagError
            Closed bag or write failure.
        """
        self._check_open()
        if not isinstance(topic, str) or not _TOPIC_RE.match(topic):
            raise ValueError(
                f"topic must be a fully qualified ROS name like '/a/b', got {topic!r}")
        type_name = normalize_type_name(type_name)
        if topic in self._topics:
            if self._topics[topic].type_name != type_name:
                raise ValueError(f"topic {topic!r} already registered with type "
                                 f"{self._topics[topic].type_name}, not {type_name}")
            return
        qos = normalize_qos_profiles(qos_profiles)
        if not isinstance(type_description_hash, str):
            raise ValueError("type_description_hash must be a string")
        definition = message_definition(type_name)
        metadata = {"offered_qos_profiles": yaml.safe_dump(qos, sort_keys=False) if qos else ""}
        if type_description_hash:
            metadata["topic_type_hash"] = type_description_hash
        try:
            if type_name not in self._schemas:
                self._schemas[type_name] = self._mcap.register_schema(
                    name=type_name, encoding="ros2msg", data=definition.encode())
            channel_id = self._mcap.register_channel(
                topic=topic, message_encoding="cdr", schema_id=self._schemas[type_name],
                metadata=metadata)
        except (OSError, McapError) as exc:
            raise BagError(f"cannot write bag {str(self.path)!r}: {exc}") from exc
        self._topics[topic] = _Topic(type_name, channel_id, qos, type_description_hash)

    def write(self, topic: str, cdr: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Append one serialised message.

        Parameters
        ----------
        topic : str
            A topic registered with :meth:`add_topic`.
        cdr : bytes
            CDR message including the 4-byte encapsulation header.
        log_time_ns : int
            Receive time in ns (the bag's time axis).
        publish_time_ns : int, optional
            Publish time in ns, default `log_time_ns`.

        Raises
        ------
        ValueError
            Unknown topic, non-bytes or too short `cdr`, bad timestamps.
        BagError
            Closed bag or write failure.
        """
        self._check_open()
        entry = self._topics.get(topic)
        if entry is None:
            raise ValueError(f"topic {topic!r} not registered: call add_topic() first")
        if not isinstance(cdr, (bytes, bytearray, memoryview)):
            raise ValueError(f"cdr must be bytes, got {type(cdr).__name__}")
        cdr = bytes(cdr)
        if len(cdr) < 4:
            raise ValueError(f"cdr of {len(cdr)} bytes lacks the 4-byte encapsulation header")
        log_time_ns = _check_time(log_time_ns, "log_time_ns")
        publish_time_ns = log_time_ns if publish_time_ns is None else _check_time(
            publish_time_ns, "publish_time_ns")
        try:
            self._mcap.add_message(channel_id=entry.channel_id, log_time=log_time_ns,
                                   data=cdr, publish_time=publish_time_ns,
                                   sequence=(entry.count + 1) % 2**32)
            entry.count += 1
            self._start_ns = log_time_ns if self._start_ns is None else min(self._start_ns,
                                                                          log_time_ns)
            self._end_ns = log_time_ns if self._end_ns is None else max(self._end_ns, log_time_ns)
            if self._chunk_start_ns is None:
                self._chunk_start_ns = log_time_ns
            elif (self.max_chunk_interval_ns is not None
                  and abs(log_time_ns - self._chunk_start_ns) >= self.max_chunk_interval_ns):
                self._mcap.flush()
                self._chunk_start_ns = None
        except (OSError, McapError) as exc:
            raise BagError(f"cannot write bag {str(self.path)!r}: {exc}") from exc

    def write_can_frame(self, topic: str, *, stamp_ns: int, can_id: int, data: bytes,
                        is_extended: bool = False, is_rtr: bool = False,
                        is_error: bool = False, dlc: int | None = None, frame_id: str = "",
                        log_time_ns: int | None = None) -> None:
        """Serialise a raw CAN frame as ``can_msgs/msg/Frame`` and append it.

        The topic is registered with that type on first use.  Arguments as
        :func:`serialize_can_frame`; `log_time_ns` defaults to `stamp_ns`.

        Raises
        ------
        ValueError
            Bad field values, or `topic` registered with another type.
        BagError
            Closed bag or write failure.
        """
        self._check_open()
        cdr = serialize_can_frame(stamp_ns=stamp_ns, can_id=can_id, data=data,
                                  is_extended=is_extended, is_rtr=is_rtr, is_error=is_error,
                                  dlc=dlc, frame_id=frame_id)
        self.add_topic(topic, CAN_FRAME_TYPE)
        self.write(topic, cdr, stamp_ns if log_time_ns is None else log_time_ns)

    # -- persistence --------------------------------------------------------------------------
    def flush(self, *, fsync: bool = False) -> None:
        """Write the current chunk and an up-to-date ``metadata.yaml`` to disk.

        Parameters
        ----------
        fsync : bool
            Also ``os.fsync`` the MCAP file (survives power loss, not only a killed process).

        Raises
        ------
        BagError
            Write failure. A closed bag is a no-op.
        """
        if self._closed:
            return
        try:
            self._mcap.flush()
            self._chunk_start_ns = None
            if fsync:
                os.fsync(self._stream.fileno())
        except (OSError, McapError) as exc:
            raise BagError(f"cannot write bag {str(self.path)!r}: {exc}") from exc
        self._write_metadata()

    def close(self) -> None:
        """Finish the MCAP file (summary, indexes) and write the final ``metadata.yaml``.

        Idempotent.

        Raises
        ------
        BagError
            Write failure (the file handle is closed regardless).
        """
        if self._closed:
            return
        self._closed = True
        try:
            try:
                self._mcap.add_metadata("rosbag2", {
                    "ROS_DISTRO": self.ros_distro,
                    "serialized_metadata": yaml.safe_dump(
                        self._metadata()["rosbag2_bagfile_information"], sort_keys=False),
                })
                self._mcap.finish()
                self._stream.flush()
                os.fsync(self._stream.fileno())
            finally:
                self._stream.close()
        except (OSError, McapError) as exc:
            raise BagError(f"cannot finish bag {str(self.path)!r}: {exc}") from exc
        self._write_metadata()

    def _metadata(self) -> dict:
        count = self.message_count
        start = self._start_ns if count else 0
        duration = (self._end_ns - self._start_ns) if count else 0
        topics = [
            {
                "topic_metadata": {
                    "name": name,
                    "type": t.type_name,
                    "serialization_format": "cdr",
                    "offered_qos_profiles": t.qos,
                    "type_description_hash": t.type_hash,
                },
                "message_count": t.count,
            }
            for name, t in self._topics.items()
        ]
        return {"rosbag2_bagfile_information": {
            "version": BAG_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": topics,
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.file_name],
            "files": [{
                "path": self.file_name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": count,
            }],
            "custom_data": dict(self.custom_data),
            "ros_distro": self.ros_distro,
        }}

    def _write_metadata(self) -> None:
        target = self.path / "metadata.yaml"
        tmp = self.path / ".metadata.yaml.tmp"
        text = yaml.dump(self._metadata(), Dumper=_YAML_DUMPER, sort_keys=False,
                         default_flow_style=False)
        try:
            with open(tmp, "w", encoding="utf-8") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, target)  # atomic: a crash leaves the old or the new file
        except OSError as exc:
            raise BagError(f"cannot write {str(target)!r}: {exc}") from exc
