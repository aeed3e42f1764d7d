"""Read rosbag2 MCAP bags (and bare ``.mcap`` files) without ROS, and rescue truncated ones.

Opening a bag scans every file once with mcap's ``StreamReader``, checking chunk CRCs, the
data-section CRC and the summary CRC where the writer stored them, so a damaged file is
reported at open as :class:`BagError` rather than half-way through an analysis.  With
``recover=True`` a damaged file is read up to its last complete, CRC-valid chunk instead
(messages of damaged chunks are dropped).  :func:`recover` writes what is readable into a
new, valid MCAP file, like ``mcap recover`` of the Go CLI.
"""

from __future__ import annotations

import heapq
import os
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator

import yaml
from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from .writer import BagError

__all__ = ["BagMessage", "BagReader", "recover"]

_MAGIC = b"\x89MCAP0\r\n"
_FOOTER_RECORD = 1 + 8 + 8 + 8 + 4
_MAX_CHUNK = 1 << 30  # refuse to inflate a (corrupt) chunk claiming more than 1 GiB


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


@dataclass
class _File:
    path: Path
    intact: bool
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=dict)
    start: int | None = None
    end: int | None = None
    recovered: list[Message] | None = None
    metadata: list[Metadata] = field(default_factory=list)
    dropped_chunks: int = 0


def _expand_chunk(chunk: Chunk) -> list:
    if chunk.uncompressed_size > _MAX_CHUNK:
        raise BagError(f"chunk claims {chunk.uncompressed_size} bytes uncompressed", "corrupt")
    return breakup_chunk(chunk, validate_crc=True)


def _note_message(info: _File, msg: Message) -> None:
    info.counts[msg.channel_id] = info.counts.get(msg.channel_id, 0) + 1
    info.start = msg.log_time if info.start is None else min(info.start, msg.log_time)
    info.end = msg.log_time if info.end is None else max(info.end, msg.log_time)


def _check_summary_crc(f, footer: Footer, size: int) -> None:
    if footer.summary_crc == 0 or footer.summary_start == 0:
        return
    footer_start = size - len(_MAGIC) - _FOOTER_RECORD
    if not 0 < footer.summary_start <= footer_start:
        raise BagError(f"summary start {footer.summary_start} outside the file", "corrupt")
    f.seek(footer.summary_start)
    data = f.read(footer_start - footer.summary_start)
    prefix = struct.pack("<BQQQ", Opcode.FOOTER, 20, footer.summary_start,
                         footer.summary_offset_start)
    if zlib.crc32(prefix, zlib.crc32(data)) != footer.summary_crc:
        raise BagError("summary section CRC mismatch", "corrupt")


def _scan_intact(path: Path) -> _File:
    """Read the whole file strictly; raise on any damage."""
    info = _File(path=path, intact=True)
    size = path.stat().st_size
    with open(path, "rb") as f:
        footer = None
        reader = StreamReader(f, validate_crcs=True, emit_chunks=True, record_size_limit=size)
        for record in reader.records:
            records = _expand_chunk(record) if isinstance(record, Chunk) else [record]
            for rec in records:
                if isinstance(rec, Schema):
                    info.schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    if rec.schema_id != 0 and rec.schema_id not in info.schemas:
                        raise BagError(f"channel {rec.id} refers to missing schema "
                                       f"{rec.schema_id}", "corrupt")
                    info.channels[rec.id] = rec
                elif isinstance(rec, Message):
                    if rec.channel_id not in info.channels:
                        raise BagError(f"message on unknown channel {rec.channel_id}",
                                       "corrupt")
                    _note_message(info, rec)
                elif isinstance(rec, Metadata):
                    info.metadata.append(rec)
                elif isinstance(rec, Footer):
                    footer = rec
        if footer is None:
            raise BagError("no footer", "truncated")
        if f.read(1):
            raise BagError("data after the closing magic", "corrupt")
        _check_summary_crc(f, footer, size)
    return info


def _scan_recover(path: Path) -> _File:
    """Collect every message of complete, CRC-valid chunks up to the first unreadable byte."""
    info = _File(path=path, intact=False, recovered=[])
    size = path.stat().st_size
    with open(path, "rb") as f:
        if f.read(len(_MAGIC)) != _MAGIC:
            raise BagError(f"{str(path)!r} is not an MCAP file (bad magic)", "corrupt")
        f.seek(0)
        reader = StreamReader(f, validate_crcs=False, emit_chunks=True, record_size_limit=size)
        pending: list[Message] = []
        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    try:
                        records = _expand_chunk(record)
                    except Exception:  # damaged chunk: drop it, the framing around it is intact
                        info.dropped_chunks += 1
                        continue
                else:
                    records = [record]
                for rec in records:
                    if isinstance(rec, Schema):
                        info.schemas.setdefault(rec.id, rec)
                    elif isinstance(rec, Channel):
                        info.channels.setdefault(rec.id, rec)
                    elif isinstance(rec, Message):
                        pending.append(rec)
                    elif isinstance(rec, Metadata):
                        info.metadata.append(rec)
        except Exception:  # noqa: BLE001 - EndOfFile (truncation) or any parse error
            pass  # ends the readable part
    for msg in pending:
        channel = info.channels.get(msg.channel_id)
        if channel is None or (channel.schema_id != 0 and channel.schema_id not in info.schemas):
            continue
        info.recovered.append(msg)
        _note_message(info, msg)
    info.recovered.sort(key=lambda m: m.log_time)  # stable: file order for equal times
    return info


def _bag_files(path: Path, recover: bool) -> list[Path]:
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise BagError(f"no bag at {str(path)!r}", "not_found")
    meta = path / "metadata.yaml"
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
            names = [Path(p).name for p in info["relative_file_paths"]]
            if info.get("storage_identifier", "mcap") != "mcap":
                raise BagError(f"storage {info['storage_identifier']!r} is not mcap",
                               "unsupported")
            if not names or not all(isinstance(n, str) and n for n in names):
                raise ValueError("empty relative_file_paths")
        except BagError:
            raise
        except Exception as exc:  # noqa: BLE001 - any damage of the YAML
            if not recover:
                raise BagError(f"unreadable {meta}: {exc}", "corrupt") from exc
            names = None
        if names is not None:
            files = [path / n for n in names]
            missing = [str(p) for p in files if not p.is_file()]
            if missing and not recover:
                raise BagError(f"bag files missing: {missing}", "not_found")
            files = [p for p in files if p.is_file()]
            if files:
                return files
    files = sorted(path.glob("*.mcap"))
    if not files:
        raise BagError(f"no .mcap file in {str(path)!r}", "not_found")
    return files


class BagReader:
    """Read a rosbag2 MCAP bag directory or a single ``.mcap`` file.

    Parameters
    ----------
    path : str or path-like
        Bag directory (``metadata.yaml`` names the files; without it every ``*.mcap`` is
        read) or an ``.mcap`` file.
    recover : bool
        Read damaged or truncated files up to what is readable instead of raising.

    Attributes
    ----------
    path : pathlib.Path
    files : list of pathlib.Path
    recovered : bool
        True if any file was damaged and read in recovery mode.

    Raises
    ------
    BagError
        ``"not_found"``, ``"truncated"`` or ``"corrupt"`` (the message says what).
    """

    def __init__(self, path, *, recover: bool = False):
        self.path = Path(path)
        try:
            self.files = _bag_files(self.path, recover)
            self._infos = [self._open(p, recover) for p in self.files]
            self._summarise()
        except BagError:
            raise
        except OSError as exc:
            raise BagError(f"cannot read bag {str(self.path)!r}: {exc}", "io") from exc
        except Exception as exc:  # noqa: BLE001 - any library error on bad input
            raise BagError(f"cannot read bag {str(self.path)!r}: {type(exc).__name__}: {exc}",
                           "corrupt") from exc
        self.recovered = any(not i.intact for i in self._infos)
        self._decoders: dict = {}

    @staticmethod
    def _open(path: Path, recover: bool) -> _File:
        try:
            return _scan_intact(path)
        except Exception as exc:  # noqa: BLE001 - classified below
            if recover:
                return _scan_recover(path)
            with open(path, "rb") as f:
                head = f.read(len(_MAGIC))
                f.seek(max(0, path.stat().st_size - len(_MAGIC)))
                tail = f.read(len(_MAGIC))
            if head != _MAGIC:
                reason, what = "corrupt", "not an MCAP file (bad magic)"
            elif tail != _MAGIC or isinstance(exc, EndOfFile):
                reason, what = "truncated", "truncated (no closing magic)"
            else:
                reason, what = "corrupt", "damaged"
            detail = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
            raise BagError(
                f"{str(path)!r} is {what}: {detail}; open with recover=True or use "
                "steertune_ros.bag.reader.recover() to rescue complete chunks",
                reason,
            ) from exc

    def _summarise(self) -> None:
        topics: dict[str, str] = {}
        counts: dict[str, int] = {}
        for info in self._infos:
            for cid, channel in info.channels.items():
                schema = info.schemas.get(channel.schema_id)
                type_name = schema.name if schema is not None else ""
                if topics.setdefault(channel.topic, type_name) != type_name:
                    raise BagError(f"topic {channel.topic!r} has types {topics[channel.topic]} "
                                   f"and {type_name}", "corrupt")
                counts[channel.topic] = counts.get(channel.topic, 0) + info.counts.get(cid, 0)
        self._topics = topics
        self._counts = counts
        starts = [i.start for i in self._infos if i.start is not None]
        ends = [i.end for i in self._infos if i.end is not None]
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

    @staticmethod
    def _iter_file(info: _File, wanted: set[str] | None):
        def item(channel, schema, msg):
            bag_msg = BagMessage(channel.topic, schema.name if schema is not None else "",
                                 msg.log_time, bytes(msg.data), msg.publish_time)
            return bag_msg, schema, channel, msg

        if info.recovered is not None:
            for msg in info.recovered:
                channel = info.channels[msg.channel_id]
                if wanted is None or channel.topic in wanted:
                    yield item(channel, info.schemas.get(channel.schema_id), msg)
            return
        with open(info.path, "rb") as f:
            reader = make_reader(f, validate_crcs=True)
            for schema, channel, msg in reader.iter_messages(
                    topics=None if wanted is None else sorted(wanted), log_time_order=True):
                yield item(channel, schema, msg)

    def _records(self, topics):
        wanted = self._select(topics)
        streams = [self._iter_file(i, wanted) for i in self._infos]
        merged = streams[0] if len(streams) == 1 else heapq.merge(
            *streams, key=lambda t: t[0].log_time_ns)
        try:
            yield from merged
        except BagError:
            raise
        except Exception as exc:  # noqa: BLE001 - file changed or damaged since open
            raise BagError(f"error reading {str(self.path)!r}: {type(exc).__name__}: {exc}",
                           "corrupt") from exc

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
            The file became unreadable.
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
                raise BagError(f"topic {channel.topic!r} has no schema to decode with",
                               "no_schema")
            key = (schema.name, schema.encoding, bytes(schema.data), channel.message_encoding)
            decoder = self._decoders.get(key)
            try:
                if decoder is None:
                    decoder = DecoderFactory().decoder_for(channel.message_encoding, schema)
                    if decoder is None:
                        raise BagError(f"cannot decode {channel.message_encoding!r} messages "
                                       f"with a {schema.encoding!r} schema", "no_schema")
                    self._decoders[key] = decoder
                yield bag_msg, decoder(bag_msg.data)
            except BagError:
                raise
            except Exception as exc:  # noqa: BLE001 - malformed CDR or schema
                raise BagError(f"cannot decode {bag_msg.topic} message at "
                               f"{bag_msg.log_time_ns} ns as {schema.name}: {exc}",
                               "decode") from exc


def recover(src, dst) -> int:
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

    Returns
    -------
    int
        Number of messages rescued.

    Raises
    ------
    BagError
        `src` not found, `dst` exists or cannot be written.
    """
    dst = Path(dst)
    if dst.exists():
        raise BagError(f"{str(dst)!r} already exists", "exists")
    reader = BagReader(src, recover=True)
    try:
        out = open(dst, "xb")
    except OSError as exc:
        raise BagError(f"cannot create {str(dst)!r}: {exc}") from exc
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
            raise BagError(f"cannot write {str(dst)!r}: {exc}") from exc
        raise
    return count


def main(argv=None) -> int:
    """``python -m steertune_ros.bag.reader recover SRC DST`` | ``info BAG``."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m steertune_ros.bag.reader",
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
        print(f"error: {exc}")
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
