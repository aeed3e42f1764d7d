"""Tests for steertune_ros.bag: msgdefs, BagWriter, BagReader and recover().

Every bag written here is read back three independent ways (our BagReader, the mcap library
with mcap_ros2's decoder, rosbags) and all three must agree.  No rclpy.
"""

import dataclasses
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import breakup_chunk
from mcap.data_stream import ReadDataStream
from mcap.records import Message
from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic
from mcap_ros2.decoder import DecoderFactory
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.interfaces import QosTime
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from steertune_ros.bag.msgdefs import (
    BUILTIN_DEFINITIONS,
    SEPARATOR,
    MessageDefinitionError,
    message_definition,
    normalize_type_name,
)
from steertune_ros.bag.reader import BagMessage, BagReader, recover
from steertune_ros.bag.writer import (
    BagError,
    BagWriter,
    normalize_qos_profiles,
    serialize_can_frame,
)

SHARE = Path(__file__).resolve().parents[2] / ".venv" / "share"
JS = "sensor_msgs/msg/JointState"
STR = "std_msgs/msg/String"
F64A = "std_msgs/msg/Float64MultiArray"
DIAG = "diagnostic_msgs/msg/DiagnosticArray"
FRAME = "can_msgs/msg/Frame"
T0 = 1_700_000_000_000_000_000
FUZZ = settings(max_examples=40, derandomize=True, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])

# Offered QoS as rosbag2 <= v8 serialises it (integer enums), e.g. a sensor-data publisher.
QOS_V8 = """- history: 1
  depth: 5
  reliability: 2
  durability: 2
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: 1
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false
"""
QOS_EXPECTED = Qos(QosHistory.KEEP_LAST, 5, QosReliability.BEST_EFFORT, QosDurability.VOLATILE,
                   QosTime(9223372036, 854775807), QosTime(9223372036, 854775807),
                   QosLiveliness.AUTOMATIC, QosTime(9223372036, 854775807), False)


@pytest.fixture(scope="module")
def store():
    ts = get_typestore(Stores.ROS2_KILTED)
    ts.register(get_types_from_msg(BUILTIN_DEFINITIONS[FRAME], FRAME))
    return ts


def native(value):
    """Plain Python structure of a decoded message (mcap_ros2 or rosbags)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, (list, tuple)):
        return [native(v) for v in value]
    if dataclasses.is_dataclass(value):
        return {f.name: native(getattr(value, f.name)) for f in dataclasses.fields(value)
                if not f.name.startswith("__") and not f.name.isupper()}  # no constants
    if hasattr(type(value), "__slots__") and not isinstance(value, (int, float, str, bool)):
        return {k: native(getattr(value, k)) for k in type(value).__slots__}
    if isinstance(value, (np.integer, np.floating, np.bool_)):
        return value.item()
    return value


def stamp(ns):
    return {"sec": ns // 10**9, "nanosec": ns % 10**9}


def build_content(store):
    """Return [(topic, type, log_ns, cdr or None, expected dict, can kwargs or None)]."""
    ts = store
    Time = ts.types["builtin_interfaces/msg/Time"]
    Header = ts.types["std_msgs/msg/Header"]
    items = []
    for i in range(20):
        t = T0 + i * 10_000_000
        pos, vel, eff = 0.1 + i, 0.2 + i, 0.3 + i
        msg = ts.types[JS](header=Header(stamp=Time(**stamp(t)), frame_id="base"),
                           name=["articulation"], position=np.array([pos]),
                           velocity=np.array([vel]), effort=np.array([eff]))
        expected = {"header": {"stamp": stamp(t), "frame_id": "base"}, "name": ["articulation"],
                    "position": [pos], "velocity": [vel], "effort": [eff]}
        items.append(("/joint_states", JS, t + 1000, bytes(ts.serialize_cdr(msg, JS)),
                      expected, None))
        can_id = 0x181 if i % 2 == 0 else 0x1ABCDEF
        data = bytes((i + k) % 256 for k in range(8 - i % 4))
        items.append(("/can/rx", FRAME, t + 2000, None, {
            "header": {"stamp": stamp(t + 2000), "frame_id": ""}, "id": can_id, "is_rtr": False,
            "is_extended": i % 2 == 1, "is_error": False, "dlc": len(data),
            "data": list(data.ljust(8, b"\0"))},
            dict(stamp_ns=t + 2000, can_id=can_id, data=data, is_extended=i % 2 == 1)))
    for i in range(5):
        t = T0 + i * 37_000_000 + 5
        text = f"hello {i} äö"
        items.append(("/chatter", STR, t, bytes(ts.serialize_cdr(ts.types[STR](data=text), STR)),
                      {"data": text}, None))
    for i in range(3):
        t = T0 + i * 51_000_000 + 7
        data = [float(k) * (i + 1) for k in range(i + 2)]
        layout = ts.types["std_msgs/msg/MultiArrayLayout"](dim=[
            ts.types["std_msgs/msg/MultiArrayDimension"](label="x", size=len(data), stride=1)],
            data_offset=0)
        msg = ts.types[F64A](layout=layout, data=np.array(data))
        items.append(("/array", F64A, t, bytes(ts.serialize_cdr(msg, F64A)), {
            "layout": {"dim": [{"label": "x", "size": len(data), "stride": 1}],
                       "data_offset": 0}, "data": data}, None))
    diag_enc = serialize_dynamic(DIAG, message_definition(DIAG))[DIAG]
    for i in range(2):
        t = T0 + i * 100_000_000 + 9
        value = {"header": {"stamp": stamp(t), "frame_id": ""}, "status": [
            {"level": 1, "name": "can_bridge", "message": "late frames",
             "hardware_id": "can0", "values": [{"key": "missed", "value": str(i)}]}]}
        items.append(("/diagnostics", DIAG, t, diag_enc(value), value, None))
    # One late arrival: log time earlier than messages written before it.
    items.append(("/chatter", STR, T0 - 5, bytes(ts.serialize_cdr(ts.types[STR](data="late"),
                                                                   STR)), {"data": "late"}, None))
    return items


def write_bag(path, items, **kwargs):
    with BagWriter(path, **kwargs) as w:
        w.add_topic("/joint_states", JS, qos_profiles=QOS_V8)
        for topic, type_name, t, cdr, _, can in items:
            if can is not None:
                w.write_can_frame(topic, **can)
            else:
                w.add_topic(topic, type_name)
                w.write(topic, cdr, t)
    return path


def expected_sorted(items):
    rows = [(topic, t, exp) for topic, _, t, _, exp, _ in items]
    return sorted(rows, key=lambda r: r[1])


@pytest.fixture(scope="module")
def content(store):
    return build_content(store)


@pytest.fixture(scope="module")
def bag(tmp_path_factory, content):
    return write_bag(tmp_path_factory.mktemp("bags") / "run1", content, chunk_size=2048)


# --- msgdefs --------------------------------------------------------------------------------
def test_definition_of_jointstate_matches_files():
    text = message_definition(JS)
    parts = text.split("\n" + SEPARATOR + "\n")
    assert parts[0] == (SHARE / "sensor_msgs" / "msg" / "JointState.msg").read_text()
    assert parts[1] == "MSG: std_msgs/Header\n" + (SHARE / "std_msgs/msg/Header.msg").read_text()
    assert parts[2] == ("MSG: builtin_interfaces/Time\n"
                        + (SHARE / "builtin_interfaces/msg/Time.msg").read_text())
    assert len(parts) == 3 and len(SEPARATOR) == 80 and set(SEPARATOR) == {"="}
    assert message_definition("sensor_msgs/JointState") is text  # normalised and cached


def test_nested_definition_lists_each_dependency_once():
    text = message_definition(DIAG)
    headers = [line for line in text.splitlines() if line.startswith("MSG: ")]
    assert headers == ["MSG: diagnostic_msgs/DiagnosticStatus", "MSG: diagnostic_msgs/KeyValue",
                       "MSG: std_msgs/Header", "MSG: builtin_interfaces/Time"]


@pytest.mark.parametrize("type_name", [JS, DIAG, F64A, STR, FRAME,
                                       "rcl_interfaces/msg/ParameterEvent",
                                       "rosgraph_msgs/msg/Clock"])
def test_definition_agrees_with_rosbags_typestore(store, type_name):
    ours = get_types_from_msg(message_definition(type_name), type_name)
    if type_name == FRAME:
        assert set(ours) == {FRAME, "std_msgs/msg/Header", "builtin_interfaces/msg/Time"}
        return
    reference = get_types_from_msg(store.generate_msgdef(type_name, ros_version=2)[0], type_name)
    assert ours.keys() == reference.keys()
    for name in ours:
        assert ours[name] == reference[name], name
    assert generate_dynamic(type_name, message_definition(type_name))[type_name]


CUSTOM_MSGS = {
    "Outer.msg": """# Outer test message
int8 K=3            # a constant
string NAME="a # not a comment"
Inner single        # relative name, same package
tpkg/Inner[] many
tpkg/Inner[2] pair
int32[<=5] bounded
float64[3] fixed [1.0, 2.0, 3.0]
string<=10 short
string<=4[<=3] shorts
int32 x 7
std_msgs/Header header
""",
    "Inner.msg": "uint16 a\nstd_msgs/Empty[] e\n",
}


@pytest.fixture
def custom_share(tmp_path):
    (tmp_path / "tpkg" / "msg").mkdir(parents=True)
    for name, text in CUSTOM_MSGS.items():
        (tmp_path / "tpkg" / "msg" / name).write_text(text)
    return tmp_path


def test_custom_definition_features(custom_share):
    text = message_definition("tpkg/msg/Outer", search_paths=[custom_share])
    headers = [line for line in text.splitlines() if line.startswith("MSG: ")]
    assert headers == ["MSG: std_msgs/Header", "MSG: builtin_interfaces/Time",
                       "MSG: tpkg/Inner", "MSG: std_msgs/Empty"]
    assert text.startswith(CUSTOM_MSGS["Outer.msg"])
    # Both third-party parsers accept the text and see the same fields.
    types = get_types_from_msg(text, "tpkg/msg/Outer")
    fields = dict(types["tpkg/msg/Outer"][1])
    assert set(fields) == {"single", "many", "pair", "bounded", "fixed", "short", "shorts", "x",
                           "header"}
    # Serialise with rosbags (mcap_ros2's encoder rejects array defaults), decode with mcap_ros2.
    ts = get_typestore(Stores.ROS2_KILTED)
    ts.register(types)
    Inner, Time = ts.types["tpkg/msg/Inner"], ts.types["builtin_interfaces/msg/Time"]
    def inner(a):
        return Inner(a=a, e=[])
    msg = ts.types["tpkg/msg/Outer"](
        single=inner(1), many=[inner(2)], pair=[inner(3), inner(4)],
        bounded=np.array([1, 2], dtype=np.int32), fixed=np.array([4.0, 5.0, 6.0]), short="hi",
        shorts=["a"], x=9,
        header=ts.types["std_msgs/msg/Header"](stamp=Time(sec=1, nanosec=2), frame_id="f"))
    cdr = bytes(ts.serialize_cdr(msg, "tpkg/msg/Outer"))
    dec = generate_dynamic("tpkg/msg/Outer", text)["tpkg/msg/Outer"]
    out = native(dec(cdr))
    assert out == native(ts.deserialize_cdr(cdr, "tpkg/msg/Outer"))
    assert out["pair"][1]["a"] == 4 and out["fixed"] == [4.0, 5.0, 6.0] and out["x"] == 9
    assert out["header"]["frame_id"] == "f" and out["shorts"] == ["a"]


def test_dependency_cycle_terminates(tmp_path):
    (tmp_path / "cpkg" / "msg").mkdir(parents=True)
    (tmp_path / "cpkg" / "msg" / "A.msg").write_text("B[<=1] b\nint32 v\n")
    (tmp_path / "cpkg" / "msg" / "B.msg").write_text("A[<=1] a\nC c\n")
    (tmp_path / "cpkg" / "msg" / "C.msg").write_text("A[] a2\nB[] b2\n")
    text = message_definition("cpkg/msg/A", search_paths=[tmp_path])
    assert [line for line in text.splitlines() if line.startswith("MSG: ")] == [
        "MSG: cpkg/B", "MSG: cpkg/C"]
    assert set(generate_dynamic("cpkg/msg/A", text)) >= {"cpkg/msg/A", "cpkg/B", "cpkg/C"}


def test_ament_prefix_path_is_searched_first(tmp_path, monkeypatch):
    share = tmp_path / "prefix" / "share" / "can_msgs" / "msg"
    share.mkdir(parents=True)
    (share / "Frame.msg").write_text("# installed copy\n" + BUILTIN_DEFINITIONS[FRAME])
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "prefix"))
    assert message_definition(FRAME).startswith("# installed copy\n")
    monkeypatch.delenv("AMENT_PREFIX_PATH")
    assert message_definition(FRAME).startswith(BUILTIN_DEFINITIONS[FRAME])


@pytest.mark.parametrize("bad", ["JointState", "sensor_msgs/srv/X", "a/b/c/d", "", 5,
                                 "1pkg/msg/X", "pkg/msg/"])
def test_bad_type_names(bad):
    with pytest.raises(MessageDefinitionError):
        normalize_type_name(bad)


def test_unknown_type_and_unparsable_definition(tmp_path):
    with pytest.raises(MessageDefinitionError, match="not found"):
        message_definition("nonexistent_msgs/msg/Thing")
    (tmp_path / "bpkg" / "msg").mkdir(parents=True)
    (tmp_path / "bpkg" / "msg" / "Bad.msg").write_text("int32\n")
    with pytest.raises(MessageDefinitionError, match="cannot parse"):
        message_definition("bpkg/msg/Bad", search_paths=[tmp_path])
    (tmp_path / "bpkg" / "msg" / "Full.msg").write_text("bpkg/msg/Dep m\n")
    with pytest.raises(MessageDefinitionError, match="cannot parse"):
        message_definition("bpkg/msg/Full", search_paths=[tmp_path])
    (tmp_path / "bpkg" / "msg" / "Dep.msg").write_text("Missing m\n")
    with pytest.raises(MessageDefinitionError, match="Missing"):
        message_definition("bpkg/msg/Dep", search_paths=[tmp_path])
    assert issubclass(MessageDefinitionError, ValueError)


# --- writing and the three readers ------------------------------------------------------------
def test_metadata_yaml(bag, content):
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    times = [t for _, _, t, _, _, _ in content]
    assert info["version"] >= 5 and info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["run1_0.mcap"]
    assert (bag / "run1_0.mcap").is_file()
    assert info["message_count"] == len(content)
    assert info["starting_time"]["nanoseconds_since_epoch"] == min(times)
    assert info["duration"]["nanoseconds"] == max(times) - min(times)
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in info["topics_with_message_count"]}
    assert counts == {"/joint_states": 20, "/can/rx": 20, "/chatter": 6, "/array": 3,
                      "/diagnostics": 2}
    for entry in info["topics_with_message_count"]:
        meta = entry["topic_metadata"]
        assert meta["serialization_format"] == "cdr"
        assert isinstance(meta["offered_qos_profiles"], list)
        assert set(meta) >= {"name", "type", "serialization_format", "offered_qos_profiles"}
    types = {t["topic_metadata"]["name"]: t["topic_metadata"]["type"]
             for t in info["topics_with_message_count"]}
    assert types["/can/rx"] == FRAME and types["/joint_states"] == JS
    js = next(t for t in info["topics_with_message_count"]
              if t["topic_metadata"]["name"] == "/joint_states")
    assert js["topic_metadata"]["offered_qos_profiles"][0]["reliability"] == "best_effort"
    assert info["files"] == [{"path": "run1_0.mcap",
                              "starting_time": info["starting_time"],
                              "duration": info["duration"], "message_count": len(content)}]
    assert info["compression_mode"] == "" and info["custom_data"] == {}
    assert not list(bag.glob(".*tmp"))


def test_bagreader_roundtrip(bag, content):
    reader = BagReader(bag)
    assert not reader.recovered
    assert reader.topics == {"/joint_states": JS, "/can/rx": FRAME, "/chatter": STR,
                             "/array": F64A, "/diagnostics": DIAG}
    assert reader.message_counts["/can/rx"] == 20 and reader.message_count == len(content)
    times = [t for _, _, t, _, _, _ in content]
    assert (reader.start_ns, reader.end_ns) == (min(times), max(times))
    assert reader.duration == max(times) - min(times)
    got = [(m.topic, m.log_time_ns, native(obj)) for m, obj in reader.decoded()]
    assert got == expected_sorted(content)
    raw = list(reader.messages("/chatter"))
    assert all(isinstance(m, BagMessage) and m.type_name == STR for m in raw)
    assert [m.log_time_ns for m in raw] == sorted(m.log_time_ns for m in raw)
    by_topic = {(topic, t): cdr for topic, _, t, cdr, _, _ in content if cdr is not None}
    for m in reader.messages(["/joint_states", "/array"]):
        assert m.data == by_topic[(m.topic, m.log_time_ns)]  # raw CDR preserved
    assert BagReader(bag / "run1_0.mcap").message_counts == reader.message_counts
    with pytest.raises(ValueError):
        list(reader.messages("/nope"))
    names = [name for name, _ in reader.metadata_records]
    assert names == ["rosbag2"]


def test_mcap_library_reads_the_bag(bag, content):
    with open(bag / "run1_0.mcap", "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary.statistics.message_count == len(content)
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        assert all("offered_qos_profiles" in c.metadata for c in summary.channels.values())
        assert len(summary.chunk_indexes) > 3  # small chunks
        got = [(channel.topic, message.log_time, native(obj))
               for _, channel, message, obj in reader.iter_decoded_messages()]
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert got == expected_sorted(content)
    serialized = yaml.safe_load(metadata["rosbag2"]["serialized_metadata"])
    assert serialized["message_count"] == len(content)


def test_rosbags_reads_the_bag(bag, content, store):
    with RosbagsReader(bag) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert {t: c.msgtype for t, c in conns.items()} == {
            "/joint_states": JS, "/can/rx": FRAME, "/chatter": STR, "/array": F64A,
            "/diagnostics": DIAG}
        assert {t: c.msgcount for t, c in conns.items()}["/can/rx"] == 20
        assert conns["/joint_states"].ext.offered_qos_profiles == [QOS_EXPECTED]
        assert reader.message_count == len(content)
        got = [(conn.topic, t, native(store.deserialize_cdr(data, conn.msgtype)))
               for conn, t, data in reader.messages()]
    assert sorted(got, key=lambda r: r[1]) == expected_sorted(content)


@pytest.mark.parametrize("fields", [
    dict(name=["articulation"], position=[0.1], velocity=[], effort=[]),
    dict(name=[], position=[], velocity=[], effort=[]),
    dict(name=["a"], position=[0.1], velocity=[0.2], effort=[]),
])
def test_empty_arrays_from_mcap_ros2_are_accepted_by_rosbags(tmp_path, store, fields):
    """mcap_ros2's CDR has no trailing padding, so rosbags' strict size check passes."""
    value = {"header": {"stamp": stamp(T0), "frame_id": ""}, **fields}
    cdr = serialize_dynamic(JS, message_definition(JS))[JS](value)
    reference = store.serialize_cdr(store.types[JS](
        header=store.types["std_msgs/msg/Header"](
            stamp=store.types["builtin_interfaces/msg/Time"](**stamp(T0)), frame_id=""),
        name=fields["name"], position=np.array(fields["position"], dtype=np.float64),
        velocity=np.array(fields["velocity"], dtype=np.float64),
        effort=np.array(fields["effort"], dtype=np.float64)), JS)
    assert cdr == bytes(reference)
    with BagWriter(tmp_path / "e") as w:
        w.add_topic("/js", JS)
        w.write("/js", cdr, T0)
    with RosbagsReader(tmp_path / "e") as rb:
        (conn, _, data), = list(rb.messages())
        assert native(store.deserialize_cdr(data, JS)) == value
    (_, obj), = list(BagReader(tmp_path / "e").decoded())
    assert native(obj) == value


def test_empty_bag(tmp_path):
    with BagWriter(tmp_path / "empty") as w:
        w.add_topic("/x", STR)
    reader = BagReader(tmp_path / "empty")
    assert reader.topics == {"/x": STR} and reader.message_counts == {"/x": 0}
    assert reader.start_ns is None and reader.duration == 0 and list(reader.messages()) == []
    with RosbagsReader(tmp_path / "empty") as rb:
        assert rb.message_count == 0


@pytest.mark.parametrize("compression", ["zstd", "lz4", None])
def test_compression_options(tmp_path, store, compression):
    cdr = bytes(store.serialize_cdr(store.types[STR](data="x" * 100), STR))
    with BagWriter(tmp_path / "b", compression=compression, chunk_size=300) as w:
        w.add_topic("/s", STR)
        for i in range(10):
            w.write("/s", cdr, T0 + i)
    assert [native(o)["data"] for _, o in BagReader(tmp_path / "b").decoded()] == ["x" * 100] * 10
    with RosbagsReader(tmp_path / "b") as rb:
        assert len(list(rb.messages())) == 10


# --- writer behaviour ---------------------------------------------------------------------------
def test_metadata_written_at_open_and_flush(tmp_path, store):
    cdr = bytes(store.serialize_cdr(store.types[STR](data="a"), STR))
    w = BagWriter(tmp_path / "live", custom_data={"run": "step"})
    info = yaml.safe_load((tmp_path / "live" / "metadata.yaml").read_text())
    assert info["rosbag2_bagfile_information"]["message_count"] == 0
    assert info["rosbag2_bagfile_information"]["custom_data"] == {"run": "step"}
    w.add_topic("/s", STR)
    w.write("/s", cdr, T0)
    w.write("/s", cdr, T0 + 10)
    w.flush(fsync=True)
    info = yaml.safe_load((tmp_path / "live" / "metadata.yaml").read_text())
    assert info["rosbag2_bagfile_information"]["message_count"] == 2
    assert info["rosbag2_bagfile_information"]["duration"]["nanoseconds"] == 10
    w.close()
    w.close()  # idempotent
    w.flush()  # no-op after close
    assert w.closed
    with pytest.raises(BagError) as err:
        w.write("/s", cdr, T0)
    assert err.value.reason == "closed"
    with pytest.raises(BagError):
        w.add_topic("/t", STR)
    assert BagReader(tmp_path / "live").message_count == 2


def test_existing_or_unwritable_path(tmp_path):
    (tmp_path / "exists").mkdir()
    with pytest.raises(BagError) as err:
        BagWriter(tmp_path / "exists")
    assert err.value.reason == "exists"
    (tmp_path / "afile").write_text("x")
    with pytest.raises(BagError) as err:
        BagWriter(tmp_path / "afile")
    assert err.value.reason == "exists"
    with pytest.raises(BagError) as err:
        BagWriter(tmp_path / "afile" / "bag")  # parent is a regular file
    assert err.value.reason == "io"
    with pytest.raises(BagError):
        BagWriter("/proc/steertune_no_such_bag")  # not writable even for root


DISK_FULL_SCRIPT = r"""
import resource, signal, sys
from steertune_ros.bag.writer import BagError, BagWriter
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # writes beyond the limit fail with EFBIG
resource.setrlimit(resource.RLIMIT_FSIZE, (20000, resource.RLIM_INFINITY))
w = BagWriter(sys.argv[1], chunk_size=1024, compression=None)
w.add_topic("/s", "std_msgs/msg/String")
try:
    for i in range(10000):
        w.write("/s", b"\x00\x01\x00\x00" + bytes(200), 10**9 + i)
except BagError as exc:
    print("write", exc.reason, i)
try:
    w.close()
except BagError as exc:
    print("close", exc.reason)
w.close()
print("done")
"""


def test_disk_full_is_bag_error(tmp_path):
    root = Path(__file__).resolve().parents[2]
    out = subprocess.run([sys.executable, "-c", DISK_FULL_SCRIPT, str(tmp_path / "full")],
                         capture_output=True, text=True, timeout=60, cwd=root,
                         env={**os.environ, "PYTHONPATH": str(root)})
    assert out.returncode == 0, out.stderr
    lines = out.stdout.split("\n")
    assert lines[0].startswith("write io ") and 0 < int(lines[0].split()[2]) < 10000
    assert "done" in lines


def test_invalid_writer_arguments(tmp_path, store):
    with pytest.raises(ValueError):
        BagWriter(tmp_path / "a", chunk_size=0)
    with pytest.raises(ValueError):
        BagWriter(tmp_path / "b", compression="bz2")
    with pytest.raises(ValueError):
        BagWriter(tmp_path / "c", custom_data={"k": 1})
    cdr = bytes(store.serialize_cdr(store.types[STR](data="a"), STR))
    with BagWriter(tmp_path / "d") as w:
        for topic in ["", "noslash", "/a b", "/1a", "/", 5, "/a//b"]:
            with pytest.raises(ValueError):
                w.add_topic(topic, STR)
        with pytest.raises(MessageDefinitionError):
            w.add_topic("/x", "nonexistent_msgs/msg/Thing")
        with pytest.raises(ValueError):
            w.add_topic("/q", STR, qos_profiles="- {history: 9}")
        with pytest.raises(ValueError):
            w.add_topic("/q", STR, qos_profiles="- {colour: red}")
        with pytest.raises(ValueError):
            w.add_topic("/q", STR, qos_profiles=": : :")
        w.add_topic("/s", STR)
        w.add_topic("/s", "std_msgs/String")  # same type again: no-op
        with pytest.raises(ValueError, match="already registered"):
            w.add_topic("/s", JS)
        with pytest.raises(ValueError, match="add_topic"):
            w.write("/unregistered", cdr, T0)
        for bad_cdr in [b"", b"\x00\x01", "text", None]:
            with pytest.raises(ValueError):
                w.write("/s", bad_cdr, T0)
        for bad_time in [-1, 2**64, 1.5, None, True]:
            with pytest.raises(ValueError):
                w.write("/s", cdr, bad_time)
        with pytest.raises(ValueError):
            w.write("/s", cdr, T0, publish_time_ns=-3)
        with pytest.raises(ValueError, match="already registered"):
            w.write_can_frame("/s", stamp_ns=T0, can_id=1, data=b"")
        assert w.message_count == 0


@pytest.mark.parametrize("kwargs", [
    dict(can_id=0x800), dict(can_id=-1), dict(can_id=2**29, is_extended=True),
    dict(data=bytes(9)), dict(data="abc"), dict(dlc=9), dict(dlc=3, data=b"ab"),
    dict(is_extended=1), dict(stamp_ns=-1), dict(stamp_ns=2**31 * 10**9), dict(frame_id=3),
])
def test_can_frame_validation(kwargs):
    args = dict(stamp_ns=T0, can_id=0x181, data=b"\x01\x02")
    args.update(kwargs)
    with pytest.raises(ValueError):
        serialize_can_frame(**args)


def test_can_frame_layout_against_rosbags(store):
    cdr = serialize_can_frame(stamp_ns=T0 + 5, can_id=0x123, data=b"\xaa\xbb", is_rtr=True,
                              dlc=4, frame_id="can0")
    msg = store.deserialize_cdr(cdr, FRAME)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (T0 // 10**9, 5)
    assert msg.header.frame_id == "can0" and msg.id == 0x123 and msg.is_rtr and msg.dlc == 4
    assert msg.data.tolist() == [0xAA, 0xBB, 0, 0, 0, 0, 0, 0]
    rb = store.serialize_cdr(msg, FRAME)
    assert bytes(rb) == cdr


def test_qos_normalisation():
    v9 = normalize_qos_profiles(QOS_V8)
    assert v9[0]["history"] == "keep_last" and v9[0]["durability"] == "volatile"
    assert normalize_qos_profiles(yaml.safe_dump(v9)) == v9
    assert normalize_qos_profiles("") == [] and normalize_qos_profiles([]) == []
    partial = normalize_qos_profiles([{"reliability": "reliable", "depth": 10}])
    assert partial[0]["history"] == "system_default" and partial[0]["deadline"] == {
        "sec": 0, "nsec": 0}


def test_time_bounded_chunks_limit_loss_on_crash(tmp_path, store):
    """A writer killed without close() leaves everything but the last second recoverable."""
    cdr = bytes(store.serialize_cdr(store.types[STR](data="tick"), STR))
    w = BagWriter(tmp_path / "crash", chunk_size=10 * 2**20)  # size limit never reached
    w.add_topic("/tick", STR)
    n = 350
    for i in range(n):
        w.write("/tick", cdr, T0 + i * 10_000_000)  # 100 Hz for 3.5 s
    snapshot = tmp_path / "snapshot.mcap"
    shutil.copyfile(w.mcap_path, snapshot)  # what is on disk when the process dies
    with pytest.raises(BagError) as err:
        BagReader(snapshot)
    assert err.value.reason == "truncated"
    rescued = BagReader(snapshot, recover=True)
    count = rescued.message_count
    assert n - 101 <= count < n
    assert [m.log_time_ns for m in rescued.messages()] == [T0 + i * 10_000_000
                                                           for i in range(count)]
    w.close()


# --- damaged files ----------------------------------------------------------------------------
def chunk_ends_and_counts(path):
    """(end offset, message count) of every chunk, found through the intact summary."""
    out = []
    with open(path, "rb") as f:
        reader = make_reader(f)
        for index in reader.get_summary().chunk_indexes:
            f.seek(index.chunk_start_offset + 9)
            chunk = Chunk.read(ReadDataStream(f))
            n = sum(isinstance(r, Message) for r in breakup_chunk(chunk))
            out.append((index.chunk_start_offset + index.chunk_length, n))
    return out


@pytest.mark.parametrize("fraction", [0.0, 0.001, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5,
                                      0.77, 0.97, 0.999])
def test_truncated_file(bag, tmp_path, fraction, store):
    src = bag / "run1_0.mcap"
    data = src.read_bytes()
    cut = int(len(data) * fraction)
    damaged = tmp_path / "cut.mcap"
    damaged.write_bytes(data[:cut])
    with pytest.raises(BagError) as err:
        BagReader(damaged)
    assert err.value.reason in ("truncated", "corrupt")
    expected = sum(n for end, n in chunk_ends_and_counts(src) if end <= cut)
    if cut < 8:
        with pytest.raises(BagError):
            BagReader(damaged, recover=True)
        return
    reader = BagReader(damaged, recover=True)
    assert reader.recovered and reader.message_count == expected
    out = tmp_path / "rescued.mcap"
    assert recover(damaged, out) == expected
    # The rescued file is valid for all three readers and holds the leading messages.
    rescued = BagReader(out)
    assert not rescued.recovered and rescued.message_count == expected
    with open(src, "rb") as f:
        file_order = [(c.topic, m.log_time, m.data)
                      for _, c, m in make_reader(f).iter_messages(log_time_order=False)]
    got = sorted((m.topic, m.log_time_ns, m.data) for m in rescued.messages())
    assert got == sorted(file_order[:expected])
    with open(out, "rb") as f:
        assert len(list(make_reader(f, validate_crcs=True).iter_messages())) == expected
    if expected:
        with RosbagsReader(out) as rb:
            decoded = [store.deserialize_cdr(d, c.msgtype) for c, _, d in rb.messages()]
            assert len(decoded) == expected


def test_cuts_at_every_chunk_boundary(bag, tmp_path):
    src = bag / "run1_0.mcap"
    data = src.read_bytes()
    chunks = chunk_ends_and_counts(src)
    assert len(chunks) > 3
    for end, _ in chunks:
        for cut in (end - 1, end, end + 1):
            damaged = tmp_path / f"cut{cut}.mcap"
            damaged.write_bytes(data[:cut])
            expected = sum(n for e, n in chunks if e <= cut)
            with pytest.raises(BagError):
                BagReader(damaged)
            assert BagReader(damaged, recover=True).message_count == expected
            assert recover(damaged, tmp_path / f"out{cut}.mcap") == expected


def test_recover_intact_bag_copies_everything(bag, tmp_path, content):
    assert recover(bag, tmp_path / "all.mcap") == len(content)
    got = [(m.topic, m.log_time_ns, native(o)) for m, o in BagReader(tmp_path / "all.mcap")
           .decoded()]
    assert got == expected_sorted(content)
    with pytest.raises(BagError) as err:
        recover(bag, tmp_path / "all.mcap")
    assert err.value.reason == "exists"


def test_not_a_bag(tmp_path):
    with pytest.raises(BagError) as err:
        BagReader(tmp_path / "missing")
    assert err.value.reason == "not_found"
    (tmp_path / "emptydir").mkdir()
    with pytest.raises(BagError) as err:
        BagReader(tmp_path / "emptydir")
    assert err.value.reason == "not_found"
    (tmp_path / "junk.mcap").write_bytes(b"this is not an mcap file at all")
    for recover_flag in (False, True):
        with pytest.raises(BagError) as err:
            BagReader(tmp_path / "junk.mcap", recover=recover_flag)
        assert err.value.reason == "corrupt"


def test_corrupt_metadata_yaml(bag, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(bag, copy)
    (copy / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed")
    with pytest.raises(BagError):
        BagReader(copy)
    assert BagReader(copy, recover=True).message_count == BagReader(bag).message_count


@pytest.fixture(scope="module")
def small_bag_bytes(tmp_path_factory, content):
    path = write_bag(tmp_path_factory.mktemp("fuzz") / "small", content[:12], chunk_size=512)
    return (path / "small_0.mcap").read_bytes()


def read_everything(path, recover_flag):
    reader = BagReader(path, recover=recover_flag)
    _ = (reader.topics, reader.message_counts, reader.duration)
    return sum(1 for _ in reader.decoded())


@FUZZ
@given(data=st.data())
def test_fuzzed_files_raise_only_bag_error(small_bag_bytes, tmp_path_factory, data):
    blob = bytearray(small_bag_bytes)
    for _ in range(data.draw(st.integers(1, 4), label="flips")):
        pos = data.draw(st.integers(0, len(blob) - 1), label="pos")
        blob[pos] ^= data.draw(st.integers(1, 255), label="mask")
    if data.draw(st.booleans(), label="truncate"):
        blob = blob[: data.draw(st.integers(0, len(blob)), label="cut")]
    path = tmp_path_factory.getbasetemp() / "fuzzed.mcap"
    path.write_bytes(bytes(blob))
    for recover_flag in (False, True):
        try:
            count = read_everything(path, recover_flag)
        except BagError:
            continue
        assert 0 <= count <= 12
