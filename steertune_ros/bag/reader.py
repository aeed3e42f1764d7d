"""Read rosbag2 MCAP bags (and bare ``.mcap`` files) without ROS, and rescue truncated ones.

Opening a bag scans every file once, checking chunk CRCs, the data-section CRC and the summary
CRC where the writer stored them, so a damaged file is reported at open as :class:`BagError`
rather than half-way through an analysis. With ``recover=True`` a damaged file is read up to
its last complete, CRC-valid chunk instead (messages of damaged chunks are dropped).
:func:`recover` writes what is readable into a new, valid MCAP file, like ``mcap recover`` of
the Go CLI.

Bags are untrusted input. Every size and count a file declares is checked against
:class:`BagLimits` before anything is allocated for it, and chunks are inflated as a stream
that must produce exactly the bytes their record declares. The scan at open keeps counts, not
messages; reading messages holds only the chunks that overlap in log time. Symbolic links (the
bag directory, ``metadata.yaml``, the ``.mcap`` files) are refused, ``metadata.yaml`` is size
capped and checked against the rosbag2 schema, and error messages say what is wrong without
quoting file content.
"""

from __future__ import annotations

import errno
import heapq
import os
import stat
import struct
import zlib
from array import array
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator

import lz4.frame
import yaml
import zstandard
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from .writer import BagError

__all__ = ["BagLimits", "LIMITS", "BagMessage", "BagReader", "load_yaml", "recover"]


@dataclass(frozen=True)
class BagLimits:
    """What a bag may hold before it is refused with a :class:`BagError` of reason ``"limit"``.

    The defaults are far above what the recorder writes (chunks of 256 KiB or one second,
    about 800 messages a second) and keep the memory of reading any bag within a few hundred
    MB.

    Attributes
    ----------
    max_yaml_bytes : int
        Size of ``metadata.yaml`` and of any YAML document read from a message.
    max_files : int
        Storage files of one bag.
    max_chunk_bytes : int
        Uncompressed size of one chunk, and (with the headroom compression may add, see
        `max_record_bytes`) the length of any one record.
    max_chunk_records : int
        Records in one chunk (and in one run of records outside chunks).
    max_chunks : int
        Chunks and runs of records outside chunks in one bag, all files together.
    max_records : int
        Records in one bag, all files together, those inside chunks included.
    max_definition_bytes : int
        Bytes of schema, channel and metadata records kept, all files together.
    max_window_bytes : int
        Inflated chunk data held at once while messages are read in log-time order (chunks
        whose log times overlap are held together).
    """

    max_yaml_bytes: int = 1 << 20
    max_files: int = 1024
    max_chunk_bytes: int = 64 << 20
    max_chunk_records: int = 1_000_000
    max_chunks: int = 100_000
    max_records: int = 5_000_000
    max_definition_bytes: int = 64 << 20
    max_window_bytes: int = 256 << 20

    @property
    def max_record_bytes(self) -> int:
        """Longest record: a chunk's compressed data may exceed its plain size a little."""
        return self.max_chunk_bytes + self.max_chunk_bytes // 64 + 4096


LIMITS = BagLimits()
"""The limits every reader applies unless it is given others."""

_MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEADER = struct.Struct("<BQ")          # opcode, body length
_MESSAGE_HEADER = struct.Struct("<HIQQ")       # channel id, sequence, log time, publish time
_CHUNK_HEADER = struct.Struct("<QQQI")         # start, end, uncompressed size and CRC
_FOOTER = struct.Struct("<QQI")
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")
_HEADER, _FOOTER_OP, _SCHEMA, _CHANNEL = (int(Opcode.HEADER), int(Opcode.FOOTER),
                                          int(Opcode.SCHEMA), int(Opcode.CHANNEL))
_MESSAGE, _CHUNK, _METADATA, _DATA_END = (int(Opcode.MESSAGE), int(Opcode.CHUNK),
                                          int(Opcode.METADATA), int(Opcode.DATA_END))
_FOOTER_RECORD = 1 + 8 + 8 + 8 + 4
_READ_BLOCK = 1 << 20
_OPEN_FLAGS = (os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
               | getattr(os, "O_CLOEXEC", 0))
_DIR_FLAGS = (os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_NOFOLLOW", 0)
              | getattr(os, "O_CLOEXEC", 0))
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_INFO_KEY = "rosbag2_bagfile_information"


@dataclass(frozen=True)
class BagMessage:
    """One stored message.

    Attributes
    ----------
    topic : str
    type_name : str
        ROS type, e.g. ``'sensor_msgs/msg/JointState'`` (``''`` if the channel has no schema).
    log_time_ns : int
    data : bytes
        Serialised CDR message.
    publish_time_ns : int
    """

    topic: str
    type_name: str
    log_time_ns: int
    data: bytes
    publish_time_ns: int = 0


class _Malformed(Exception):
    """A record that does not parse; the message says what, never quoting the bytes."""


class _Truncated(_Malformed):
    """The file ends inside a record or before its footer."""


def _shown(text: str, limit: int = 60) -> str:
    """`text` taken from a bag, quoted on one line and shortened, for an error message."""
    return repr(text if len(text) <= limit else text[:limit] + "...")


def _limit(what: str, name: str, limits: BagLimits) -> BagError:
    return BagError(f"{what}, more than BagLimits.{name} ({getattr(limits, name)})", "limit")


# -- records ----------------------------------------------------------------------------------
class _Cursor:
    """Reads the fields of one record body; reading past its end raises :class:`_Malformed`."""

    __slots__ = ("_buf", "_pos", "_what")

    def __init__(self, buf, what: str):
        self._buf = buf
        self._pos = 0
        self._what = what

    def _take(self, n: int):
        start, end = self._pos, self._pos + n
        if end > len(self._buf):
            raise _Malformed(f"{self._what} record is shorter than its fields")
        self._pos = end
        return self._buf[start:end]

    @property
    def done(self) -> bool:
        return self._pos >= len(self._buf)

    def u16(self) -> int:
        return _U16.unpack(self._take(2))[0]

    def u32(self) -> int:
        return _U32.unpack(self._take(4))[0]

    def u64(self) -> int:
        return _U64.unpack(self._take(8))[0]

    def text(self) -> str:
        raw = self._take(self.u32())
        try:
            return bytes(raw).decode("utf-8")
        except UnicodeDecodeError:
            raise _Malformed(f"{self._what} record holds text that is not UTF-8") from None

    def blob32(self) -> bytes:
        return bytes(self._take(self.u32()))

    def blob64(self):
        return self._take(self.u64())

    def mapping(self) -> dict[str, str]:
        inner = _Cursor(self._take(self.u32()), self._what)
        out = {}
        while not inner.done:
            key = inner.text()
            out[key] = inner.text()
        return out


def _parse_schema(body) -> Schema:
    c = _Cursor(body, "schema")
    return Schema(id=c.u16(), name=c.text(), encoding=c.text(), data=c.blob32())


def _parse_channel(body) -> Channel:
    c = _Cursor(body, "channel")
    return Channel(id=c.u16(), schema_id=c.u16(), topic=c.text(), message_encoding=c.text(),
                   metadata=c.mapping())


def _parse_metadata(body) -> Metadata:
    c = _Cursor(body, "metadata")
    return Metadata(name=c.text(), metadata=c.mapping())


def _parse_chunk(body) -> Chunk:
    c = _Cursor(body, "chunk")
    start, end, size, crc = c.u64(), c.u64(), c.u64(), c.u32()
    compression = c.text()
    return Chunk(message_start_time=start, message_end_time=end, uncompressed_size=size,
                 uncompressed_crc=crc, compression=compression, data=c.blob64())


def _message_at(data, pos: int) -> Message:
    _, length = _RECORD_HEADER.unpack_from(data, pos)
    channel_id, sequence, log_time, publish_time = _MESSAGE_HEADER.unpack_from(data, pos + 9)
    return Message(channel_id=channel_id, sequence=sequence, log_time=log_time,
                   publish_time=publish_time, data=bytes(data[pos + 31:pos + 9 + length]))


# -- chunk decompression ------------------------------------------------------------------------
def _inflate(chunk: Chunk, limits: BagLimits, where: str):
    """The records of `chunk`, exactly the ``uncompressed_size`` bytes it declares.

    Raises
    ------
    BagError
        ``"limit"``: it declares more than ``limits.max_chunk_bytes``.
    _Malformed
        The data inflates to more or fewer bytes than declared, is not valid for its
        compression, or fails its CRC.
    """
    declared = chunk.uncompressed_size
    if declared > limits.max_chunk_bytes:
        raise _limit(f"{where} declares {declared} bytes uncompressed", "max_chunk_bytes", limits)
    if chunk.compression == "":
        data = memoryview(chunk.data)
        if len(data) != declared:
            raise _Malformed(f"{where} holds {len(data)} bytes, its record declares {declared}")
    elif chunk.compression == "zstd":
        data = _unzstd(chunk.data, declared, limits, where)
    elif chunk.compression == "lz4":
        data = _unlz4(chunk.data, declared, where)
    else:
        raise _Malformed(f"{where} uses an unknown compression")
    if chunk.uncompressed_crc != 0 and zlib.crc32(data) != chunk.uncompressed_crc:
        raise _Malformed(f"{where} fails its CRC")
    return data


def _check_inflated(total: int, declared: int, where: str) -> None:
    if total > declared:
        raise _Malformed(f"{where} inflates to more than the {declared} bytes it declares")
    if total < declared:
        raise _Malformed(f"{where} inflates to {total} bytes, not the {declared} it declares")


def _unzstd(compressed, declared: int, limits: BagLimits, where: str):
    out = bytearray(declared + 1)          # one byte more shows a chunk that inflates further
    view = memoryview(out)
    total = 0
    try:
        decompressor = zstandard.ZstdDecompressor(max_window_size=limits.max_chunk_bytes)
        with decompressor.stream_reader(compressed, read_across_frames=True) as stream:
            while total <= declared:
                n = stream.readinto(view[total:])
                if not n:
                    break
                total += n
    except zstandard.ZstdError:
        raise _Malformed(f"{where} is not valid zstd data") from None
    _check_inflated(total, declared, where)
    return view[:declared]


def _unlz4(compressed, declared: int, where: str):
    parts = []
    total = 0
    decompressor = lz4.frame.LZ4FrameDecompressor()
    try:
        piece = decompressor.decompress(compressed, max_length=declared + 1)
        while True:
            parts.append(piece)
            total += len(piece)
            if decompressor.eof or decompressor.needs_input or total > declared:
                break
            piece = decompressor.decompress(b"", max_length=declared + 1 - total)
            if not piece and not decompressor.eof:
                break
    except (RuntimeError, ValueError):
        raise _Malformed(f"{where} is not valid lz4 data") from None
    _check_inflated(total, declared, where)
    if not decompressor.eof:
        raise _Malformed(f"{where} ends inside its lz4 frame")
    if decompressor.unused_data:
        raise _Malformed(f"{where} holds bytes after its lz4 frame")
    return memoryview(b"".join(parts))


# -- files --------------------------------------------------------------------------------------
def _is_symlink(name, dir_fd=None) -> bool:
    try:
        return stat.S_ISLNK(os.stat(name, dir_fd=dir_fd, follow_symlinks=False).st_mode)
    except (OSError, ValueError):
        return False


def _open_dir(path: Path) -> int:
    try:
        return os.open(path, _DIR_FLAGS)
    except OSError as exc:
        if _is_symlink(path):
            raise BagError(f"bag directory {str(path)!r} is a symbolic link; give its real "
                           "path", "symlink") from None
        raise BagError(f"cannot open bag directory {str(path)!r}: {exc.strerror}",
                       "not_found" if exc.errno == errno.ENOENT else "io") from None


def _open_regular(name, display: str, dir_fd=None):
    """Open a regular file for reading without following a symbolic link; (file, stat)."""
    try:
        fd = os.open(name, _OPEN_FLAGS, dir_fd=dir_fd)
    except OSError as exc:
        if _is_symlink(name, dir_fd):
            raise BagError(f"{display} is a symbolic link; bags are read from regular files "
                           "only", "symlink") from None
        raise BagError(f"cannot open {display}: {exc.strerror}",
                       "not_found" if exc.errno == errno.ENOENT else "io") from None
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        raise BagError(f"{display} is not a regular file", "corrupt")
    return os.fdopen(fd, "rb"), st


def load_yaml(text, what: str, limits: BagLimits = LIMITS):
    """Parse one YAML document read from a bag (``metadata.yaml``, a ``String`` message).

    Parameters
    ----------
    text : str or bytes
        The document (bytes must be UTF-8).
    what : str
        What it is, for the error message, e.g. ``'/tuner/summary'``.
    limits : BagLimits
        ``max_yaml_bytes`` bounds its size.

    Returns
    -------
    object
        What ``yaml.safe_load`` returns.

    Raises
    ------
    BagError
        ``"limit"`` if it is too long, ``"invalid"`` if it is not UTF-8 or not one YAML
        document; the message gives the line, not the text.
    """
    if len(text) > limits.max_yaml_bytes or (
            isinstance(text, str) and len(text.encode("utf-8")) > limits.max_yaml_bytes):
        raise _limit(f"{what} is longer than {limits.max_yaml_bytes} bytes", "max_yaml_bytes",
                     limits)
    if not isinstance(text, str):
        try:
            text = bytes(text).decode("utf-8")
        except UnicodeDecodeError:
            raise BagError(f"{what} is not UTF-8 text", "invalid") from None
    try:
        return yaml.load(text, Loader=_YAML_LOADER)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        at = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        raise BagError(f"{what} is not valid YAML{at}", "invalid") from None
    except (yaml.YAMLError, RecursionError, ValueError, TypeError):
        raise BagError(f"{what} is not valid YAML", "invalid") from None


# rosbag2 metadata: key -> kind (a kind is a check name, a dict of optional keys, or a
# one-item list for a list of that kind).
_TIME = {"nanoseconds_since_epoch": "time"}
_DURATION = {"nanoseconds": "nanoseconds"}
_BAG_METADATA = {
    "version": "version",
    "storage_identifier": "text",
    "duration": _DURATION,
    "starting_time": _TIME,
    "message_count": "count",
    "topics_with_message_count": [{
        "topic_metadata": {"name": "text", "type": "text", "serialization_format": "text",
                           "offered_qos_profiles": "qos", "type_description_hash": "text"},
        "message_count": "count",
    }],
    "compression_format": "text",
    "compression_mode": "text",
    "relative_file_paths": ["text"],
    "files": [{"path": "text", "starting_time": _TIME, "duration": _DURATION,
               "message_count": "count"}],
    "custom_data": "text_map",
    "ros_distro": "text",
}
_KINDS = {
    "text": ("a string", lambda v: isinstance(v, str)),
    "version": ("an integer in [1, 2**31)", lambda v: _is_int(v, 1, 2**31)),
    "count": ("an integer in [0, 2**64)", lambda v: _is_int(v, 0, 2**64)),
    "nanoseconds": ("an integer in [0, 2**63)", lambda v: _is_int(v, 0, 2**63)),
    "time": ("an integer in [-2**63, 2**63)", lambda v: _is_int(v, -2**63, 2**63)),
    "qos": ("a string or a list of mappings", lambda v: isinstance(v, str) or (
        isinstance(v, list) and all(isinstance(p, dict) for p in v))),
    "text_map": ("a mapping of strings to strings", lambda v: isinstance(v, dict) and all(
        isinstance(k, str) and isinstance(x, str) for k, x in v.items())),
}


def _is_int(value, low: int, high: int) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and low <= value < high


def _check_kind(value, kind, name: str, what: str) -> None:
    """Check `value` against `kind`; the schema's depth bounds the work (aliases included)."""
    if isinstance(kind, dict):
        if not isinstance(value, dict):
            raise BagError(f"{what}: {name} must be a mapping", "invalid")
        for key, sub in kind.items():
            if value.get(key) is not None:
                _check_kind(value[key], sub, f"{name}.{key}", what)
    elif isinstance(kind, list):
        if not isinstance(value, list):
            raise BagError(f"{what}: {name} must be a list", "invalid")
        for i, item in enumerate(value):
            _check_kind(item, kind[0], f"{name}[{i}]", what)
    else:
        expected, check = _KINDS[kind]
        if not check(value):
            raise BagError(f"{what}: {name} must be {expected}", "invalid")


def _bag_metadata_files(doc, what: str, limits: BagLimits) -> list[str]:
    """Check a parsed ``metadata.yaml`` and return the file names it lists."""
    if not isinstance(doc, dict) or not isinstance(doc.get(_INFO_KEY), dict):
        raise BagError(f"{what} is not a mapping with {_INFO_KEY}", "invalid")
    info = doc[_INFO_KEY]
    _check_kind(info, _BAG_METADATA, _INFO_KEY, what)
    if info.get("storage_identifier", "mcap") != "mcap":
        raise BagError(f"{what}: the storage is not mcap", "unsupported")
    if (info.get("compression_mode") or "").lower() not in ("", "none"):
        raise BagError(f"{what}: rosbag2 file or message compression is not supported",
                       "unsupported")
    paths = info.get("relative_file_paths")
    if not paths:
        raise BagError(f"{what}: relative_file_paths must list at least one file", "invalid")
    if len(paths) > limits.max_files:
        raise _limit(f"{what} lists {len(paths)} files", "max_files", limits)
    names = [p.replace("\\", "/").rsplit("/", 1)[-1] for p in paths]
    for i, name in enumerate(names):
        if name in ("", ".", "..") or "\0" in name:
            raise BagError(f"{what}: relative_file_paths[{i}] is not a file name", "invalid")
    if len(set(names)) != len(names):
        raise BagError(f"{what}: relative_file_paths lists a file twice", "invalid")
    return names


def _listed_files(dir_fd: int, path: Path, recover: bool, limits: BagLimits):
    """File names ``metadata.yaml`` lists; None without a usable one (recovery, or absent)."""
    display = repr(str(path / "metadata.yaml"))
    try:
        os.stat("metadata.yaml", dir_fd=dir_fd, follow_symlinks=False)
    except FileNotFoundError:
        return None
    try:
        f, st = _open_regular("metadata.yaml", display, dir_fd)
        with f:
            if st.st_size > limits.max_yaml_bytes:
                raise _limit(f"{display} is {st.st_size} bytes", "max_yaml_bytes", limits)
            raw = f.read(limits.max_yaml_bytes + 1)
        return _bag_metadata_files(load_yaml(raw, display, limits), display, limits)
    except OSError as exc:
        if recover:
            return None
        raise BagError(f"cannot read {display}: {exc.strerror}", "io") from None
    except BagError as exc:
        if recover and exc.reason in ("invalid", "limit", "corrupt"):
            return None
        raise


@dataclass
class _Source:
    """A chunk, or a run of records outside chunks, holding messages: where, and of what."""

    offset: int
    length: int = 0
    chunked: bool = True
    records: int = 0
    stats: dict[int, list[int]] = field(default_factory=dict)  # id -> [count, first, last]


@dataclass
class _File:
    display: str                   # quoted path, for messages
    path: Path
    directory: Path | None         # the bag directory it is opened from, None for a bare file
    identity: tuple | None = None  # (st_dev, st_ino) at the scan
    intact: bool = True
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    sources: list[_Source] = field(default_factory=list)
    metadata: list[Metadata] = field(default_factory=list)
    dropped_chunks: int = 0

    def open(self):
        """Open the file as at the scan (no symbolic link; the same file)."""
        if self.directory is None:
            f, st = _open_regular(self.path, self.display)
        else:
            dir_fd = _open_dir(self.directory)
            try:
                f, st = _open_regular(self.path.name, self.display, dir_fd)
            finally:
                os.close(dir_fd)
        if self.identity is not None and (st.st_dev, st.st_ino) != self.identity:
            f.close()
            raise BagError(f"{self.display} was replaced since the bag was opened", "corrupt")
        return f, st

    def usable_channels(self) -> dict[int, Channel]:
        """Channels whose schema is known (all of them in an intact file)."""
        return {cid: ch for cid, ch in self.channels.items()
                if ch.schema_id == 0 or ch.schema_id in self.schemas}


def _bag_files(path: Path, recover: bool, limits: BagLimits) -> list[_File]:
    try:
        st = os.lstat(path)
    except (OSError, ValueError):
        raise BagError(f"no bag at {str(path)!r}", "not_found") from None
    if stat.S_ISLNK(st.st_mode):
        raise BagError(f"{str(path)!r} is a symbolic link; give the real path of the bag",
                       "symlink")
    if stat.S_ISREG(st.st_mode):
        return [_File(repr(str(path)), path, None)]
    if not stat.S_ISDIR(st.st_mode):
        raise BagError(f"{str(path)!r} is neither a bag directory nor an MCAP file",
                       "not_found")
    dir_fd = _open_dir(path)
    try:
        names = _listed_files(dir_fd, path, recover, limits)
        if names is not None:
            present = []
            for name in names:
                try:
                    mode = os.stat(name, dir_fd=dir_fd, follow_symlinks=False).st_mode
                except FileNotFoundError:
                    if not recover:
                        raise BagError(f"bag file {_shown(name)} of {str(path)!r} is missing",
                                       "not_found") from None
                    continue
                if stat.S_ISLNK(mode):
                    raise BagError(f"bag file {str(path / name)!r} is a symbolic link; bags "
                                   "are read from regular files only", "symlink")
                present.append(name)
            if present:
                return [_File(repr(str(path / n)), path / n, path) for n in present]
        names = sorted(n for n in os.listdir(dir_fd) if n.endswith(".mcap"))
    finally:
        os.close(dir_fd)
    if not names:
        raise BagError(f"no .mcap file in {str(path)!r}", "not_found")
    if len(names) > limits.max_files:
        raise _limit(f"{str(path)!r} holds {len(names)} .mcap files", "max_files", limits)
    for name in names:
        if _is_symlink(path / name):
            raise BagError(f"bag file {str(path / name)!r} is a symbolic link; bags are read "
                           "from regular files only", "symlink")
    return [_File(repr(str(path / n)), path / n, path) for n in names]


# -- the scan -----------------------------------------------------------------------------------
class _Budget:
    """What one bag has used of its limits."""

    def __init__(self, limits: BagLimits):
        self.limits = limits
        self.records = 0
        self.chunks = 0
        self.definition_bytes = 0

    def used(self) -> tuple[int, int, int]:
        return self.records, self.chunks, self.definition_bytes

    def restore(self, used: tuple[int, int, int]) -> None:
        self.records, self.chunks, self.definition_bytes = used

    def add_records(self, n: int, display: str) -> None:
        self.records += n
        if self.records > self.limits.max_records:
            raise _limit(f"{display}: the bag holds more records", "max_records", self.limits)

    def add_chunk(self, display: str) -> None:
        self.chunks += 1
        if self.chunks > self.limits.max_chunks:
            raise _limit(f"{display}: the bag holds more chunks", "max_chunks", self.limits)

    def add_definition(self, nbytes: int, display: str) -> None:
        self.definition_bytes += nbytes
        if self.definition_bytes > self.limits.max_definition_bytes:
            raise _limit(f"{display}: the bag's schemas, channels and metadata take more bytes",
                         "max_definition_bytes", self.limits)


def _define(info: _File, record, nbytes: int, strict: bool, budget: _Budget) -> None:
    """Keep a schema or channel record (a repeated identical one costs nothing)."""
    table = info.schemas if isinstance(record, Schema) else info.channels
    old = table.get(record.id)
    if old == record or (old is not None and not strict):
        return                      # identical, or recovery keeps the first definition
    if isinstance(record, Channel) and strict and record.schema_id != 0 \
            and record.schema_id not in info.schemas:
        raise _Malformed(f"channel {record.id} refers to a missing schema")
    budget.add_definition(nbytes, info.display)
    table[record.id] = record


def _note(stats: dict, channel_id: int, log_time: int) -> None:
    entry = stats.get(channel_id)
    if entry is None:
        stats[channel_id] = [1, log_time, log_time]
    else:
        entry[0] += 1
        if log_time < entry[1]:
            entry[1] = log_time
        elif log_time > entry[2]:
            entry[2] = log_time


def _scan_chunk(info: _File, data, source: _Source, strict: bool, limits: BagLimits,
                budget: _Budget, where: str) -> list:
    """Count the messages of one inflated chunk; return its schema and channel records."""
    definitions = []
    defined = set()
    stats = source.stats
    pos, end, n = 0, len(data), 0
    while pos < end:
        if end - pos < 9:
            raise _Malformed(f"{where} ends inside a record")
        opcode, length = _RECORD_HEADER.unpack_from(data, pos)
        body = pos + 9
        if length > end - body:
            raise _Malformed(f"{where} holds a record longer than the chunk")
        n += 1
        if n > limits.max_chunk_records:
            raise _limit(f"{info.display}: {where} holds more records", "max_chunk_records",
                         limits)
        if opcode == _MESSAGE:
            if length < _MESSAGE_HEADER.size:
                raise _Malformed(f"{where} holds a message shorter than its header")
            channel_id, _, log_time, _ = _MESSAGE_HEADER.unpack_from(data, body)
            entry = stats.get(channel_id)
            if entry is None:
                if strict and channel_id not in info.channels and channel_id not in defined:
                    raise _Malformed(f"{where} holds a message on undefined channel "
                                     f"{channel_id}")
                stats[channel_id] = [1, log_time, log_time]
            else:               # _note, inline: this loop runs once per record of the bag
                entry[0] += 1
                if log_time < entry[1]:
                    entry[1] = log_time
                elif log_time > entry[2]:
                    entry[2] = log_time
        elif opcode == _SCHEMA or opcode == _CHANNEL:
            parse = _parse_schema if opcode == _SCHEMA else _parse_channel
            record = parse(data[body:body + length])
            definitions.append((record, length))
            if isinstance(record, Channel):
                defined.add(record.id)
        pos = body + length
    source.records = n
    budget.add_records(n, info.display)
    return definitions


def _scan(info: _File, recover: bool, limits: BagLimits, budget: _Budget) -> None:
    """Read the file once: definitions, and where its messages are (never the messages)."""
    strict = not recover
    f, st = info.open()
    info.identity = (st.st_dev, st.st_ino)
    size = st.st_size
    with f:
        magic = f.read(len(_MAGIC))
        if magic != _MAGIC:
            raise BagError(f"{info.display} is not an MCAP file (bad magic)", "corrupt")
        crc = zlib.crc32(magic)
        pos = len(_MAGIC)
        run = None                    # the open run of messages outside chunks
        data_ended = False
        footer = None
        while True:
            header = f.read(9)
            if len(header) < 9:
                raise _Truncated("it ends before its footer")
            opcode, length = _RECORD_HEADER.unpack(header)
            if length > size - pos - 9:
                raise _Truncated(f"the record at byte {pos} runs past the end of the file")
            if length > limits.max_record_bytes:
                raise _limit(f"{info.display}: the record at byte {pos} is {length} bytes",
                             "max_record_bytes", limits)
            body = f.read(length)
            if len(body) < length:
                raise _Truncated(f"the record at byte {pos} runs past the end of the file")
            at, pos = pos, pos + 9 + length
            budget.add_records(1, info.display)
            if strict and at == len(_MAGIC) and opcode != _HEADER:
                raise _Malformed("it does not start with a header record")
            if strict and not data_ended:
                if opcode == _DATA_END:
                    stored = _U32.unpack_from(body)[0] if length >= 4 else 0
                    if stored != 0 and stored != crc:
                        raise _Malformed("its data section fails its CRC")
                else:
                    crc = zlib.crc32(body, zlib.crc32(header, crc))
            if opcode == _CHUNK:
                run = None
                budget.add_chunk(info.display)
                where = f"the chunk at byte {at}"
                source = _Source(offset=at, length=9 + length)
                try:
                    chunk = _parse_chunk(body)
                    definitions = _scan_chunk(info, _inflate(chunk, limits, where), source,
                                              strict, limits, budget, where)
                except _Malformed:
                    if strict:
                        raise
                    info.dropped_chunks += 1     # the framing around it is intact
                    continue
                for record, nbytes in definitions:
                    _define(info, record, nbytes, strict, budget)
                if source.stats:
                    info.sources.append(source)
            elif opcode == _MESSAGE:
                if length < _MESSAGE_HEADER.size:
                    raise _Malformed(f"the message at byte {at} is shorter than its header")
                channel_id, _, log_time, _ = _MESSAGE_HEADER.unpack_from(body)
                if strict and channel_id not in info.channels:
                    raise _Malformed(f"the message at byte {at} is on undefined channel "
                                     f"{channel_id}")
                if run is None or run.records >= limits.max_chunk_records \
                        or pos - run.offset > limits.max_chunk_bytes:
                    budget.add_chunk(info.display)
                    run = _Source(offset=at, chunked=False)
                    info.sources.append(run)
                run.length = pos - run.offset
                run.records += 1
                _note(run.stats, channel_id, log_time)
            elif opcode in (_SCHEMA, _CHANNEL):
                # The summary repeats the definitions (and holds those no message used):
                # they never replace one of the data section.
                parse = _parse_schema if opcode == _SCHEMA else _parse_channel
                _define(info, parse(body), length, strict and not data_ended, budget)
            elif opcode == _METADATA:
                budget.add_definition(length, info.display)
                info.metadata.append(_parse_metadata(body))
            elif opcode == _DATA_END:
                data_ended = True
                run = None
            elif opcode == _FOOTER_OP:
                if length < _FOOTER.size:
                    raise _Malformed("its footer is shorter than its fields")
                footer = Footer(*_FOOTER.unpack_from(body))
                break
        if strict:
            if f.read(len(_MAGIC)) != _MAGIC:
                raise _Truncated("it has no closing magic")
            if f.read(1):
                raise _Malformed("it holds data after the closing magic")
            _check_summary_crc(f, footer, size)


def _check_summary_crc(f, footer: Footer, size: int) -> None:
    if footer.summary_crc == 0 or footer.summary_start == 0:
        return
    footer_start = size - len(_MAGIC) - _FOOTER_RECORD
    if not 0 < footer.summary_start <= footer_start:
        raise _Malformed("its summary starts outside the file")
    f.seek(footer.summary_start)
    crc = 0
    left = footer_start - footer.summary_start
    while left > 0:
        block = f.read(min(left, _READ_BLOCK))
        if not block:
            raise _Truncated("its summary section ends early")
        crc = zlib.crc32(block, crc)
        left -= len(block)
    prefix = struct.pack("<BQQQ", Opcode.FOOTER, 20, footer.summary_start,
                         footer.summary_offset_start)
    if zlib.crc32(prefix, crc) != footer.summary_crc:
        raise _Malformed("its summary section fails its CRC")


# -- reading messages in log-time order ---------------------------------------------------------
class _Window:
    """Inflated chunk data held at once while a bag is read in log-time order."""

    def __init__(self, limits: BagLimits):
        self.limits = limits
        self.held = 0

    def take(self, nbytes: int, display: str) -> None:
        if self.held and self.held + nbytes > self.limits.max_window_bytes:
            raise _limit(f"{display}: chunks that overlap in log time hold more bytes",
                         "max_window_bytes", self.limits)
        self.held += nbytes

    def release(self, nbytes: int) -> None:
        self.held -= nbytes


class _Loaded:
    """The wanted messages of one source, in log-time order (stable), read one at a time."""

    __slots__ = ("data", "positions", "times", "index", "nbytes")

    def __init__(self, data, channel_ids: set[int]):
        positions, times = array("Q"), array("Q")
        pos, end = 0, len(data)
        ordered = True
        while pos < end:
            if end - pos < 9:
                raise _Malformed("a chunk ends inside a record")
            opcode, length = _RECORD_HEADER.unpack_from(data, pos)
            if length > end - pos - 9:
                raise _Malformed("a record is longer than its chunk")
            if opcode == _MESSAGE and length >= _MESSAGE_HEADER.size:
                channel_id, _, log_time, _ = _MESSAGE_HEADER.unpack_from(data, pos + 9)
                if channel_id in channel_ids:
                    if times and log_time < times[-1]:
                        ordered = False
                    positions.append(pos)
                    times.append(log_time)
            pos += 9 + length
        if not ordered:
            order = sorted(range(len(times)), key=times.__getitem__)
            positions = array("Q", (positions[i] for i in order))
            times = array("Q", (times[i] for i in order))
        self.data = data
        self.positions = positions
        self.times = times
        self.index = 0
        self.nbytes = len(data) + 16 * len(times)

    @property
    def time(self) -> int:
        return self.times[self.index]

    def message(self) -> Message:
        return _message_at(self.data, self.positions[self.index])

    def advance(self) -> bool:
        self.index += 1
        return self.index < len(self.times)


def _load(f, source: _Source, limits: BagLimits):
    """The records of `source` (a chunk inflated, or a run as stored)."""
    f.seek(source.offset)
    raw = f.read(source.length)
    if len(raw) != source.length:
        raise _Malformed("it is shorter than at the scan")
    if not source.chunked:
        return memoryview(raw)
    opcode, length = _RECORD_HEADER.unpack_from(raw)
    if opcode != _CHUNK or 9 + length != source.length:
        raise _Malformed(f"the chunk at byte {source.offset} moved")
    return _inflate(_parse_chunk(memoryview(raw)[9:]), limits,
                    f"the chunk at byte {source.offset}")


class BagReader:
    """Read a rosbag2 MCAP bag directory or a single ``.mcap`` file.

    Parameters
    ----------
    path : str or path-like
        Bag directory (``metadata.yaml`` names the files; without it every ``*.mcap`` is
        read) or an ``.mcap`` file. Symbolic links are refused.
    recover : bool
        Read damaged or truncated files up to what is readable instead of raising.
    limits : BagLimits
        What the bag may hold (default :data:`LIMITS`).

    Attributes
    ----------
    path : pathlib.Path
    files : list of pathlib.Path
    recovered : bool
        True if any file was damaged and read in recovery mode.

    Raises
    ------
    BagError
        ``"not_found"``, ``"truncated"``, ``"corrupt"``, ``"symlink"``, ``"invalid"``
        (``metadata.yaml`` does not follow the rosbag2 schema), ``"unsupported"``, ``"limit"``
        (a limit of `limits` is exceeded) or ``"io"``; the message says what.
    """

    def __init__(self, path, *, recover: bool = False, limits: BagLimits = LIMITS):
        self.path = Path(path)
        self.limits = limits
        budget = _Budget(limits)
        try:
            self._infos = [self._open(info, recover, budget)
                           for info in _bag_files(self.path, recover, limits)]
            self._summarise()
        except BagError:
            raise
        except OSError as exc:
            raise BagError(f"cannot read bag {str(self.path)!r}: {exc.strerror}", "io") from None
        except Exception as exc:  # noqa: BLE001 - any library error on bad input
            raise BagError(f"cannot read bag {str(self.path)!r} ({type(exc).__name__})",
                           "corrupt") from None
        self.files = [info.path for info in self._infos]
        self.recovered = any(not i.intact for i in self._infos)
        self._decoders: dict = {}

    @staticmethod
    def _open(info: _File, recover: bool, budget: _Budget) -> _File:
        """Scan `info` strictly; in recovery, scan a damaged file again up to its damage."""
        used = budget.used()
        try:
            _scan(info, False, budget.limits, budget)
            return info
        except _Malformed as exc:
            if recover:
                budget.restore(used)
                rescued = _File(info.display, info.path, info.directory, intact=False)
                try:
                    _scan(rescued, True, budget.limits, budget)
                except _Malformed:
                    pass                          # ends the readable part
                return rescued
            if isinstance(exc, _Truncated):
                reason, what = "truncated", f"truncated ({exc})"
            else:
                reason, what = "corrupt", f"damaged ({exc})"
            raise BagError(f"{info.display} is {what}; the complete chunks before the damage "
                           "can still be read in recovery mode", reason) from None

    def _summarise(self) -> None:
        topics: dict[str, str] = {}
        counts: dict[str, int] = {}
        starts, ends = [], []
        for info in self._infos:
            usable = info.usable_channels()
            for cid, channel in usable.items():
                schema = info.schemas.get(channel.schema_id)
                type_name = schema.name if schema is not None else ""
                if topics.setdefault(channel.topic, type_name) != type_name:
                    raise BagError(f"topic {_shown(channel.topic)} has two types, "
                                   f"{_shown(topics[channel.topic])} and {_shown(type_name)}",
                                   "corrupt")
                counts.setdefault(channel.topic, 0)
            for source in info.sources:
                for cid, (count, first, last) in source.stats.items():
                    channel = usable.get(cid)
                    if channel is None:
                        continue
                    counts[channel.topic] += count
                    starts.append(first)
                    ends.append(last)
        self._topics = topics
        self._counts = counts
        self._start = min(starts) if starts else None
        self._end = max(ends) if ends else None

    # -- summary --------------------------------------------------------------------------
    @property
    def topics(self) -> dict[str, str]:
        """Topic name -> ROS type name."""
        return dict(self._topics)

    @property
    def message_counts(self) -> dict[str, int]:
        """Topic name -> number of (readable) messages."""
        return dict(self._counts)

    @property
    def message_count(self) -> int:
        """Total number of readable messages."""
        return sum(self._counts.values())

    @property
    def start_ns(self) -> int | None:
        """Earliest log time in ns, None for an empty bag."""
        return self._start

    @property
    def end_ns(self) -> int | None:
        """Latest log time in ns, None for an empty bag."""
        return self._end

    @property
    def duration(self) -> int:
        """``end_ns - start_ns`` in ns (0 for an empty bag)."""
        return 0 if self._start is None else self._end - self._start

    @property
    def metadata_records(self) -> list[tuple[str, dict[str, str]]]:
        """MCAP metadata records (name, mapping), e.g. rosbag2's ``'rosbag2'`` record."""
        return [(m.name, dict(m.metadata)) for i in self._infos for m in i.metadata]

    # -- messages ---------------------------------------------------------------------------
    def _select(self, topics) -> set[str] | None:
        if topics is None:
            return None
        wanted = {topics} if isinstance(topics, str) else set(topics)
        unknown = wanted - set(self._topics)
        if unknown:
            raise ValueError(f"topics {sorted(unknown)} not in bag; it has {sorted(self._topics)}")
        return wanted

    def _iter_file(self, info: _File, wanted: set[str] | None, window: _Window):
        """Yield (BagMessage, schema, channel, message) of one file in log-time order.

        Sources (chunks) are taken in order of their first wanted message; one is inflated
        once the next message due could come from it, and released when it is read through.
        """
        channels = {cid: ch for cid, ch in info.usable_channels().items()
                    if wanted is None or ch.topic in wanted}
        channel_ids = set(channels)
        sources = [s for s in info.sources if not channels.keys().isdisjoint(s.stats)]
        if not sources:
            return
        starts = [min(s.stats[c][1] for c in channels if c in s.stats) for s in sources]
        counts = [sum(s.stats[c][0] for c in channels if c in s.stats) for s in sources]
        order = sorted(range(len(sources)), key=starts.__getitem__)
        f, _ = info.open()
        with f:
            heap: list = []
            taken = 0
            while heap or taken < len(order):
                while taken < len(order) and (not heap or starts[order[taken]] <= heap[0][0]):
                    i = order[taken]
                    taken += 1
                    loaded = _Loaded(_load(f, sources[i], self.limits), channel_ids)
                    if len(loaded.times) != counts[i]:
                        raise _Malformed(f"a chunk at byte {sources[i].offset} changed")
                    window.take(loaded.nbytes, info.display)
                    heapq.heappush(heap, (loaded.time, i, loaded))
                _, i, loaded = heapq.heappop(heap)
                msg = loaded.message()
                channel = channels[msg.channel_id]
                schema = info.schemas.get(channel.schema_id)
                yield (BagMessage(channel.topic, schema.name if schema is not None else "",
                                  msg.log_time, msg.data, msg.publish_time),
                       schema, channel, msg)
                if loaded.advance():
                    heapq.heappush(heap, (loaded.time, i, loaded))
                else:
                    window.release(loaded.nbytes)

    def _records(self, topics):
        wanted = self._select(topics)
        window = _Window(self.limits)
        streams = [self._iter_file(i, wanted, window) for i in self._infos]
        merged = streams[0] if len(streams) == 1 else heapq.merge(
            *streams, key=lambda t: t[0].log_time_ns)
        try:
            yield from merged
        except BagError:
            raise
        except _Malformed as exc:
            raise BagError(f"{str(self.path)!r} changed or was damaged since it was opened "
                           f"({exc})", "corrupt") from None
        except OSError as exc:
            raise BagError(f"error reading {str(self.path)!r}: {exc.strerror}", "io") from None
        except Exception as exc:  # noqa: BLE001 - any library error on bad input
            raise BagError(f"error reading {str(self.path)!r} ({type(exc).__name__})",
                           "corrupt") from None

    def messages(self, topics: str | Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Yield raw messages in log-time order.

        Parameters
        ----------
        topics : str or iterable of str, optional
            Only these topics (all if None).

        Yields
        ------
        BagMessage

        Raises
        ------
        ValueError
            A requested topic is not in the bag.
        BagError
            The file became unreadable, or chunks that overlap in log time exceed
            ``limits.max_window_bytes``.
        """
        for bag_msg, _, _, _ in self._records(topics):
            yield bag_msg

    def decoded(self, topics: str | Iterable[str] | None = None
                ) -> Iterator[tuple[BagMessage, object]]:
        """Yield messages with their content decoded by mcap_ros2 (attribute access).

        Parameters
        ----------
        topics : str or iterable of str, optional
            Only these topics (all if None).

        Yields
        ------
        tuple of (BagMessage, object)

        Raises
        ------
        ValueError
            A requested topic is not in the bag.
        BagError
            No usable schema, or the CDR does not match it.
        """
        from mcap_ros2.decoder import DecoderFactory

        for bag_msg, schema, channel, _ in self._records(topics):
            if schema is None:
                raise BagError(f"topic {_shown(channel.topic)} has no schema to decode with",
                               "no_schema")
            key = (schema.name, schema.encoding, bytes(schema.data), channel.message_encoding)
            decoder = self._decoders.get(key)
            try:
                if decoder is None:
                    decoder = DecoderFactory().decoder_for(channel.message_encoding, schema)
                    if decoder is None:
                        raise BagError(f"cannot decode {_shown(channel.message_encoding)} "
                                       f"messages with a {_shown(schema.encoding)} schema",
                                       "no_schema")
                    self._decoders[key] = decoder
                yield bag_msg, decoder(bag_msg.data)
            except BagError:
                raise
            except Exception as exc:  # noqa: BLE001 - malformed CDR or schema
                raise BagError(f"cannot decode the {_shown(bag_msg.topic)} message at "
                               f"{bag_msg.log_time_ns} ns as {_shown(schema.name)} "
                               f"({type(exc).__name__})", "decode") from None


def recover(src, dst, *, limits: BagLimits = LIMITS) -> int:
    """Copy every readable message of a (truncated) MCAP file or bag into a new MCAP file.

    Messages of complete, CRC-valid chunks up to the first unreadable byte are kept, with their
    schemas, channels (topic, encoding, QoS metadata), log/publish times and sequence numbers.
    To make the result a bag again, put it in a directory and run ``ros2 bag reindex``, or
    read it directly with :class:`BagReader`.

    Parameters
    ----------
    src : str or path-like
        Damaged ``.mcap`` file or bag directory.
    dst : str or path-like
        New ``.mcap`` file; must not exist.
    limits : BagLimits
        What `src` may hold (default :data:`LIMITS`).

    Returns
    -------
    int
        Number of messages rescued.

    Raises
    ------
    BagError
        `src` not found or over a limit, `dst` exists or cannot be written.
    """
    dst = Path(dst)
    if dst.exists() or dst.is_symlink():
        raise BagError(f"{str(dst)!r} already exists", "exists")
    reader = BagReader(src, recover=True, limits=limits)
    try:
        out = open(dst, "xb")
    except OSError as exc:
        raise BagError(f"cannot create {str(dst)!r}: {exc.strerror}") from None
    count = 0
    try:
        with out:
            writer = McapWriter(out, chunk_size=256 * 1024, compression=CompressionType.ZSTD,
                                enable_data_crcs=True)
            writer.start(profile="ros2", library="steertune_ros recover")
            schema_ids: dict[tuple, int] = {}
            channel_ids: dict[tuple, int] = {}
            for bag_msg, schema, channel, msg in reader._records(None):
                skey = None
                if schema is not None:
                    skey = (schema.name, schema.encoding, bytes(schema.data))
                    if skey not in schema_ids:
                        schema_ids[skey] = writer.register_schema(*skey)
                ckey = (channel.topic, channel.message_encoding, skey,
                        tuple(sorted(channel.metadata.items())))
                if ckey not in channel_ids:
                    channel_ids[ckey] = writer.register_channel(
                        topic=channel.topic, message_encoding=channel.message_encoding,
                        schema_id=0 if skey is None else schema_ids[skey],
                        metadata=dict(channel.metadata))
                writer.add_message(channel_id=channel_ids[ckey], log_time=msg.log_time,
                                   data=msg.data, publish_time=msg.publish_time,
                                   sequence=msg.sequence)
                count += 1
            for name, data in reader.metadata_records:
                writer.add_metadata(name, data)
            writer.finish()
            out.flush()
            os.fsync(out.fileno())
    except BaseException as exc:
        dst.unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise BagError(f"cannot write {str(dst)!r}: {exc.strerror}") from None
        raise
    return count


def main(argv=None) -> int:
    """``python -m steertune_ros.bag.reader recover SRC DST`` | ``info BAG``.

    Exit status 0, `cli.USAGE`, or `cli.DATA` for a bag that cannot be read or rescued.
    """
    import sys

    from ..cli import DATA, OK, ArgumentParser

    parser = ArgumentParser(prog="python -m steertune_ros.bag.reader",
                            description="Inspect or rescue steertune bags.")
    sub = parser.add_subparsers(dest="command", required=True)
    rec = sub.add_parser("recover", help="copy the readable messages of a damaged bag")
    rec.add_argument("src", help="damaged .mcap file or bag directory")
    rec.add_argument("dst", help="new .mcap file (must not exist)")
    info = sub.add_parser("info", help="topics, types and message counts")
    info.add_argument("bag", help=".mcap file or bag directory")
    info.add_argument("--recover", action="store_true", help="read a truncated bag")
    args = parser.parse_args(argv)
    try:
        if args.command == "recover":
            print(f"rescued {recover(args.src, args.dst)} messages into {args.dst}")
        else:
            reader = BagReader(args.bag, recover=args.recover)
            print(f"duration: {reader.duration / 1e9:.3f} s, messages: {reader.message_count}")
            counts = reader.message_counts
            for topic, type_name in sorted(reader.topics.items()):
                print(f"  {topic:32s} {type_name:36s} {counts.get(topic, 0):8d}")
    except BagError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return DATA
    return OK


if __name__ == "__main__":
    raise SystemExit(main())
