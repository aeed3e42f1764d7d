"""Bags are untrusted input: a crafted bag ends in one clear line, in bounded memory and time.

Every bag is built here, in a temporary directory (random payloads seeded). Each case goes
through the command-line tools, ``python -m steertune_ros.bag.reader info``, ``inspect`` and
``replay``, in a forked child of a runner process that has imported the tool once; the child's
peak RSS and CPU time (``os.wait4``) are measured. A case must exit non-zero with one line on
stderr that says what is wrong, no traceback, no byte of a file outside the bag, under
``MAX_RSS_MB`` and ``MAX_CPU_SECONDS`` (CPU time: what the case costs, whatever else loads the
machine; wall time only guards against a hang, `CHILD_TIMEOUT`). A few limits are checked
through the API with small :class:`BagLimits` (filling the default ones takes a bag of millions
of records). No rclpy in this process: the ``replay`` runner imports it in its own.
"""

from __future__ import annotations

import json
import math
import os
import random
import shutil
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import lz4.frame
import pytest
import yaml
import zstandard
from mcap.opcode import Opcode

from steertune_ros import cli
from steertune_ros.bag.msgdefs import encode_message
from steertune_ros.bag.reader import LIMITS, BagLimits, BagReader, load_yaml
from steertune_ros.bag.writer import BagError, BagWriter
from steertune_ros.core.experiments import RECORD_FIELDS
from steertune_ros.replay.recording import load_recording

ROOT = Path(__file__).resolve().parents[2]
MAX_RSS_MB = 500
MAX_CPU_SECONDS = 5.0
CHILD_TIMEOUT = 120.0      # wall seconds: a child still running then is killed (a hang fails)
SEED = 20240611
T0 = 1_000_000_000         # 1 s: the synthetic run's clock starts here [ns]
STR = "std_msgs/msg/String"
SECRET = "SECRET-LINE-7f3a"
MAGIC = b"\x89MCAP0\r\n"


# -- MCAP records by hand -------------------------------------------------------------------
def record(opcode: int, body: bytes) -> bytes:
    return struct.pack("<BQ", opcode, len(body)) + body


def text(value: str) -> bytes:
    raw = value.encode()
    return struct.pack("<I", len(raw)) + raw


SCHEMA = record(Opcode.SCHEMA, struct.pack("<H", 1) + text(STR) + text("ros2msg")
                + struct.pack("<I", 11) + b"string data")
CHANNEL = record(Opcode.CHANNEL, struct.pack("<HH", 1, 1) + text("/s") + text("cdr")
                 + struct.pack("<I", 0))


def message(log_time: int, data: bytes = b"") -> bytes:
    return record(Opcode.MESSAGE, struct.pack("<HIQQ", 1, 0, log_time, log_time) + data)


def chunk(compression: str, data: bytes, declared: int, crc: int = 0) -> bytes:
    return record(Opcode.CHUNK, struct.pack("<QQQI", 0, 0, declared, crc) + text(compression)
                  + struct.pack("<Q", len(data)) + data)


def mcap_file(*records: bytes) -> bytes:
    """A complete MCAP file (header, `records`, data end, footer) without summary."""
    return (MAGIC + record(Opcode.HEADER, text("ros2") + text("crafted")) + b"".join(records)
            + record(Opcode.DATA_END, struct.pack("<I", 0))
            + record(Opcode.FOOTER, struct.pack("<QQI", 0, 0, 0)) + MAGIC)


def zstd_zeros(n_blocks: int, block: int = 128 * 1024) -> bytes:
    """A zstd frame of RLE blocks: ``n_blocks * block`` zero bytes in 4 bytes a block.

    The frame header declares the content size; a 128 KiB window keeps streaming decoders
    within their default window limit.
    """
    frame = bytearray(struct.pack("<I", 0xFD2FB528) + bytes([0xC0, 0x38])
                      + struct.pack("<Q", n_blocks * block))
    for i in range(n_blocks):
        frame += struct.pack("<I", (block << 3) | (1 << 1) | (i == n_blocks - 1))[:3] + b"\0"
    return bytes(frame)


def lz4_zeros(total: int, piece: int = 1 << 20) -> bytes:
    compressor = lz4.frame.LZ4FrameCompressor()
    out = [compressor.begin()]
    zeros = bytes(piece)
    out += [compressor.compress(zeros) for _ in range(total // piece)]
    out.append(compressor.flush())
    return b"".join(out)


def metadata(files, **fields) -> dict:
    info = {"version": 9, "storage_identifier": "mcap", "duration": {"nanoseconds": 0},
            "starting_time": {"nanoseconds_since_epoch": 0}, "message_count": 0,
            "topics_with_message_count": [], "compression_format": "", "compression_mode": "",
            "relative_file_paths": list(files), "files": [], "custom_data": {},
            "ros_distro": ""}
    info.update(fields)
    return {"rosbag2_bagfile_information": info}


def bag_dir(path: Path, mcap: bytes, meta=None) -> Path:
    """A bag directory holding `mcap` as ``<name>_0.mcap``; `meta` replaces metadata.yaml."""
    path.mkdir(parents=True)
    name = f"{path.name}_0.mcap"
    (path / name).write_bytes(mcap)
    if meta is None:
        meta = yaml.safe_dump(metadata([name]))
    (path / "metadata.yaml").write_text(meta)
    return path


# -- a small replayable run, written with BagWriter -----------------------------------------
def yaml_message(value) -> bytes:
    body = value if isinstance(value, str) else yaml.safe_dump(value, sort_keys=False)
    return encode_message(STR, {"data": body})


def experiment_data(t0: float, segment: int, n: int = 50) -> bytes:
    rows = [[t0 + 0.01 * k, 0.1 * k, 0.001 * k, segment, 1, math.nan] for k in range(n)]
    return encode_message("std_msgs/msg/Float64MultiArray", {
        "layout": {"dim": [
            {"label": "sample", "size": n, "stride": n * len(RECORD_FIELDS)},
            {"label": ",".join(RECORD_FIELDS), "size": len(RECORD_FIELDS),
             "stride": len(RECORD_FIELDS)}], "data_offset": 0},
        "data": [v for row in rows for v in row]})


def status(phase: str, direction: str) -> bytes:
    return encode_message("diagnostic_msgs/msg/DiagnosticStatus", {
        "level": 0, "name": "steertune/ramp_experiment", "message": phase,
        "hardware_id": "steering", "values": [{"key": "phase", "value": phase},
                                              {"key": "direction", "value": direction},
                                              {"key": "reason", "value": ""}]})


SUMMARY = {"status": "tuned", "stage": "tuning", "reason": "", "rule": "delay_aware",
           "deadband": {"d_pos": 0.4, "d_neg": 0.4},
           "plant": {"K": 0.15, "tau": 0.1, "theta": 0.05},
           "controller": {"order": 1, "b0": 0.3, "half_gain": True},
           "tuner_parameters": {"rule": "delay_aware", "g": 0.1, "search": False}}


def run_bag(path: Path, *, summary=None, direction="1", bridge_parameters=None,
            ramp_parameters=None, validation=None, ramp_data=None,
            step_parameters=None) -> Path:
    """A two-experiment run that ``load_recording`` accepts, with one part replaced."""
    summary = SUMMARY if summary is None else summary
    with BagWriter(path) as w:
        for topic, type_name in (("/ramp_experiment/config", STR),
                                 ("/step_experiment/config", STR), ("/can_bridge/config", STR),
                                 ("/ramp_experiment/data", "std_msgs/msg/Float64MultiArray"),
                                 ("/step_experiment/data", "std_msgs/msg/Float64MultiArray"),
                                 ("/ramp_experiment/status",
                                  "diagnostic_msgs/msg/DiagnosticStatus"),
                                 ("/tuner/summary", STR), ("/controller/validation", STR)):
            w.add_topic(topic, type_name)
        w.write("/can_bridge/config", yaml_message(
            {"node": "can_bridge", "parameters": bridge_parameters or {"cmd_timeout": 0.1}}),
            T0)
        w.write("/ramp_experiment/config", yaml_message(
            {"node": "ramp_experiment", "start_stamp": 1.0,
             "parameters": ramp_parameters or {"slope": 0.015, "directions": [1, -1]}}), T0)
        w.write("/ramp_experiment/status", status("ramp_up", direction), T0)
        for k in range(201):                                   # 100 Hz from 1 s to 3 s
            stamp = T0 + k * 10_000_000
            w.write_can_frame("/can/rx", stamp_ns=stamp, can_id=0x101, data=bytes(8))
            if k == 100:
                w.write("/step_experiment/config", yaml_message(
                    {"node": "step_experiment", "start_stamp": 2.0,
                     "parameters": step_parameters or {"step": 0.5}}), stamp)
        w.write("/ramp_experiment/data", ramp_data or experiment_data(1.0, 1), T0 + 2 * 10**9)
        w.write("/step_experiment/data", experiment_data(2.0, 3), T0 + 2 * 10**9 + 1)
        w.write("/tuner/summary", yaml_message(summary), T0 + 2 * 10**9 + 2)
        w.write("/controller/validation", yaml_message(
            validation or {"nrmse": 0.1, "hfr": 0.01, "saturation": 0.0}), T0 + 2 * 10**9 + 3)
    return path


def valid_bag(path: Path) -> Path:
    with BagWriter(path) as w:
        w.add_topic("/s", STR)
        for i in range(50):
            w.write("/s", encode_message(STR, {"data": f"message {i}"}), T0 + i)
    return path


def with_summary(**changes) -> dict:
    summary = json.loads(json.dumps(SUMMARY))
    for dotted, value in changes.items():
        section, _, key = dotted.partition("__")
        if key:
            summary[section][key] = value
        else:
            summary[section] = value
    return summary


# -- the cases ------------------------------------------------------------------------------
# name -> (builder(root) -> path given to the tools, what stderr says, tools that must fail)
STORAGE = ("info", "inspect", "replay")
CONTENT = ("inspect", "replay")


def _zstd_bomb(root):
    # 98 KB of RLE blocks whose frame header declares 3 GiB; the chunk record claims 1 MiB.
    return bag_dir(root / "zstd_bomb", mcap_file(
        SCHEMA, CHANNEL, chunk("zstd", zstd_zeros(24576), declared=1 << 20)))


def _zstd_declares_3gib(root):
    return bag_dir(root / "zstd_3gib", mcap_file(
        SCHEMA, CHANNEL, chunk("zstd", zstd_zeros(24576), declared=3 << 30)))


def _zstd_short(root):
    return bag_dir(root / "zstd_short", mcap_file(
        SCHEMA, CHANNEL, chunk("zstd", zstd_zeros(8), declared=2 << 20)))


def _lz4_claims_zero(root):
    return bag_dir(root / "lz4_zero", mcap_file(
        SCHEMA, CHANNEL, chunk("lz4", lz4_zeros(1 << 30), declared=0)))


def _lz4_claims_less(root):
    return bag_dir(root / "lz4_less", mcap_file(
        SCHEMA, CHANNEL, chunk("lz4", lz4_zeros(64 << 20), declared=1 << 20)))


def _record_count_bomb(root):
    # Two million 31-byte messages: an honest chunk, within the chunk byte limit.
    raw = message(5) * 2_000_000
    return bag_dir(root / "record_bomb", mcap_file(
        SCHEMA, CHANNEL, chunk("zstd", zstandard.compress(raw), declared=len(raw))))


def _outside_file(root, name: str, content: bytes) -> Path:
    path = root / "outside" / name
    path.parent.mkdir(exist_ok=True)
    path.write_bytes(content)
    return path


def _symlinked_dir(root):
    real = valid_bag(root / "real_bag")
    link = root / "linked_bag"
    link.symlink_to(real)
    return link


def _symlinked_metadata(root):
    bag = root / "linked_meta"
    bag.mkdir()
    (bag / "linked_meta_0.mcap").write_bytes(valid_mcap(root))
    (bag / "metadata.yaml").symlink_to(_outside_file(root, "secret.txt",
                                                     f"token: [{SECRET}\n".encode()))
    return bag


def _symlinked_mcap(root):
    bag = bag_dir(root / "linked_mcap", valid_mcap(root))
    passwd = _outside_file(root, "passwd", f"root:x:0:0:{SECRET}:/root:/bin/sh\n".encode())
    mcap = bag / "linked_mcap_0.mcap"
    mcap.unlink()
    mcap.symlink_to(passwd)
    return bag


def _symlinked_mcap_without_metadata(root):
    (root / "glob").mkdir()
    bag = _symlinked_mcap(root / "glob")
    (bag / "metadata.yaml").unlink()
    return bag


def valid_mcap(root) -> bytes:
    source = root / "valid_source"
    if not source.exists():
        valid_bag(source)
    return (source / "valid_source_0.mcap").read_bytes()


def _garbage_file(root):
    path = root / "garbage.mcap"
    path.write_bytes(f"{SECRET} is not an mcap file\n".encode() * 10)
    return path


def _garbage_after_magic(root):
    rng = random.Random(SEED)
    path = root / "noise.mcap"
    path.write_bytes(MAGIC + bytes(rng.getrandbits(8) for _ in range(4096)))
    return path


def _truncated_mcap(root):
    data = valid_mcap(root)
    return bag_dir(root / "truncated", data[:len(data) // 2])


def _truncated_metadata(root):
    meta = yaml.safe_dump(metadata(["truncated_meta_0.mcap"], ros_distro=SECRET))
    return bag_dir(root / "truncated_meta", valid_mcap(root),
                   meta=meta[:meta.index(SECRET) + 4] + "\n  files: [unclosed")


def _oversized_metadata(root):
    # 22 MB of custom_data, written directly (a YAML dumper takes long over it).
    meta = yaml.safe_dump(metadata(["big_meta_0.mcap"], custom_data=None))
    meta = meta.replace("  custom_data: null\n", "  custom_data:\n" + "".join(
        f"    k{i}: {'v' * 100}\n" for i in range(200_000)))
    return bag_dir(root / "big_meta", valid_mcap(root), meta=meta)


def _metadata_case(name, **fields):
    def build(root):
        meta = metadata([f"{name}_0.mcap"])
        info = meta["rosbag2_bagfile_information"]
        for key, value in fields.items():
            if key == "whole":
                meta["rosbag2_bagfile_information"] = value
            else:
                info[key] = value
        return bag_dir(root / name, valid_mcap(root), meta=yaml.safe_dump(meta))
    return build


def _deep_metadata(root):
    return bag_dir(root / "deep_meta", valid_mcap(root),
                   meta="rosbag2_bagfile_information: " + "[" * 100_000 + "\n")


def _run_case(name, **kwargs):
    def build(root):
        return run_bag(root / name, **kwargs)
    return build


CASES = {
    "zstd_bomb": (_zstd_bomb, "inflates to more than the 1048576 bytes", STORAGE),
    "zstd_declares_3gib": (_zstd_declares_3gib, "BagLimits.max_chunk_bytes", STORAGE),
    "zstd_shorter_than_declared": (_zstd_short, "inflates to 1048576 bytes, not the 2097152",
                                   STORAGE),
    "lz4_claims_zero_bytes": (_lz4_claims_zero, "inflates to more than the 0 bytes", STORAGE),
    "lz4_claims_less": (_lz4_claims_less, "inflates to more than the 1048576 bytes", STORAGE),
    "record_count_bomb": (_record_count_bomb, "BagLimits.max_chunk_records", STORAGE),
    "symlinked_bag_directory": (_symlinked_dir, "is a symbolic link", STORAGE),
    "symlinked_metadata": (_symlinked_metadata, "metadata.yaml' is a symbolic link", STORAGE),
    "symlinked_mcap": (_symlinked_mcap, "is a symbolic link", STORAGE),
    "symlinked_mcap_without_metadata": (_symlinked_mcap_without_metadata,
                                        "is a symbolic link", STORAGE),
    "garbage_file": (_garbage_file, "not an MCAP file (bad magic)", STORAGE),
    "garbage_after_magic": (_garbage_after_magic, "noise.mcap' is ", STORAGE),
    "truncated_mcap": (_truncated_mcap, "is truncated (", STORAGE),
    "truncated_metadata": (_truncated_metadata, "metadata.yaml' is not valid YAML (line",
                           STORAGE),
    "oversized_metadata": (_oversized_metadata, "BagLimits.max_yaml_bytes", STORAGE),
    "deeply_nested_metadata": (_deep_metadata, "metadata.yaml' is not valid YAML", STORAGE),
    "metadata_not_a_mapping": (_metadata_case("meta_list", whole=[1, 2]),
                               "is not a mapping with rosbag2_bagfile_information", STORAGE),
    "metadata_file_name_not_text": (_metadata_case("meta_int", relative_file_paths=[1]),
                                    "relative_file_paths[0] must be a string", STORAGE),
    "metadata_file_names_not_a_list": (
        _metadata_case("meta_str", relative_file_paths="meta_str_0.mcap"),
        "relative_file_paths must be a list", STORAGE),
    "metadata_file_name_dot_dot": (_metadata_case("meta_dots", relative_file_paths=[".."]),
                                   "relative_file_paths[0] is not a file name", STORAGE),
    "metadata_version_text": (_metadata_case("meta_version", version="nine"),
                              "version must be an integer", STORAGE),
    "metadata_negative_count": (_metadata_case("meta_count", message_count=-1),
                                "message_count must be an integer in [0, 2**64)", STORAGE),
    "metadata_infinite_duration": (
        _metadata_case("meta_inf", duration={"nanoseconds": math.inf}),
        "duration.nanoseconds must be an integer", STORAGE),
    "metadata_huge_start": (
        _metadata_case("meta_huge", starting_time={"nanoseconds_since_epoch": 10**30}),
        "starting_time.nanoseconds_since_epoch must be an integer", STORAGE),
    "metadata_topic_not_a_mapping": (
        _metadata_case("meta_topic", topics_with_message_count=[{"topic_metadata": [1]}]),
        "topics_with_message_count[0].topic_metadata must be a mapping", STORAGE),
    "metadata_custom_data_not_text": (_metadata_case("meta_custom", custom_data={"a": 1}),
                                      "custom_data must be a mapping of strings", STORAGE),
    "metadata_storage_sqlite": (_metadata_case("meta_sqlite", storage_identifier="sqlite3"),
                                "the storage is not mcap", STORAGE),
    # The recorded YAML of a well-formed bag (what inspect and replay read).
    "summary_lacks_plant_K": (_run_case("no_k", summary=with_summary(plant={"tau": 0.1,
                                                                           "theta": 0.0})),
                              "/tuner/summary: plant.K is missing", CONTENT),
    "summary_reason_not_text": (_run_case("reason_int", summary=with_summary(reason=5)),
                                "/tuner/summary: reason is not a string", CONTENT),
    "summary_K_text": (_run_case("k_text", summary=with_summary(plant__K="abc")),
                       "/tuner/summary: plant.K is not a number", CONTENT),
    "summary_K_beyond_float": (_run_case("k_huge", summary=with_summary(plant__K=10**400)),
                               "/tuner/summary: plant.K is not a number", CONTENT),
    "summary_not_yaml": (_run_case("summary_text", summary="status: [tuned\n"),
                         "/tuner/summary is not valid YAML (line", CONTENT),
    "summary_tuner_parameter_mixed_list": (
        _run_case("mixed", summary=with_summary(tuner_parameters={"g": [1, "a"]})),
        "parameter 'g' has a value no ROS parameter can hold", CONTENT),
    "status_direction_infinite": (_run_case("dir_inf", direction="inf"),
                                  "direction is not a finite number", ("inspect",)),
    "status_direction_text": (_run_case("dir_text", direction="left"),
                              "direction is not a finite number", ("inspect",)),
    "bridge_parameters_list": (_run_case("bridge_list", bridge_parameters=[1, 2]),
                               "/can_bridge/config: parameters is not a mapping", CONTENT),
    "ramp_parameter_mapping": (_run_case("ramp_map", ramp_parameters={"slope": {"a": 1}}),
                               "parameter 'slope' has a value no ROS parameter can hold",
                               CONTENT),
    "validation_nrmse_text": (_run_case("nrmse", validation={"nrmse": "abc", "hfr": 0.1}),
                              "/controller/validation: nrmse is not a number", ("inspect",)),
    "experiment_data_not_finite": (
        _run_case("nan_data", ramp_data=experiment_data(math.nan, 1)),
        "/ramp_experiment/data: experiment data holds non-finite", CONTENT),
}
"""Case -> (builder, what stderr says, the tools that must refuse it)."""

RUNNER = r"""
import json, os, resource, sys, time, traceback
cases = json.load(open(sys.argv[1]))
tool = sys.argv[2]
if tool == "info":
    from steertune_ros.bag.reader import main
    prefix = ["info"]
elif tool == "inspect":
    from steertune_ros.replay.inspect_bag import main
    prefix = []
else:
    from steertune_ros.replay.replay import main
    prefix = []
results = {}
for name, path, out in cases:
    start = time.monotonic()
    pid = os.fork()
    if pid == 0:
        resource.setrlimit(resource.RLIMIT_AS, (8 << 30, 8 << 30))  # spare the machine
        for fd, suffix in ((1, ".out"), (2, ".err")):
            os.dup2(os.open(out + suffix, os.O_WRONLY | os.O_CREAT | os.O_TRUNC), fd)
        try:
            rc = main(prefix + [path])
        except BaseException:
            traceback.print_exc()
            rc = 99
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(rc if isinstance(rc, int) else 98)
    while True:
        done, status, usage = os.wait4(pid, os.WNOHANG)
        if done:
            break
        if time.monotonic() - start > float(sys.argv[3]):
            os.kill(pid, 9)
            done, status, usage = os.wait4(pid, 0)
            break
        time.sleep(0.01)
    results[name] = {"rc": os.waitstatus_to_exitcode(status),
                     "cpu_seconds": usage.ru_utime + usage.ru_stime,
                     "rss_mb": usage.ru_maxrss / 1024.0,
                     "stdout": open(out + ".out", errors="replace").read(),
                     "stderr": open(out + ".err", errors="replace").read()}
json.dump(results, sys.stdout)
"""


TOOLS = ("info", "inspect", "replay")
EXIT_STATUS = {"info": cli.DATA, "inspect": cli.DATA, "replay": cli.DATA}
"""What each tool exits with for a bag it refuses."""


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Build every case and run the tools on it: (case, tool) -> rc, cpu_seconds, rss_mb, output.

    ``info`` runs on every case (content cases must pass it: their storage is sound), the
    other tools on the cases they must refuse.
    """
    root = tmp_path_factory.mktemp("untrusted")
    paths = {name: str(builder(root)) for name, (builder, _, _) in CASES.items()}
    out = {}
    for tool in TOOLS:
        cases = [(name, paths[name], str(root / f"{name}.{tool}"))
                 for name, (_, _, refusing) in CASES.items()
                 if tool == "info" or tool in refusing]
        spec = root / f"{tool}.json"
        spec.write_text(json.dumps(cases))
        done = subprocess.run([sys.executable, "-c", RUNNER, str(spec), tool,
                               str(CHILD_TIMEOUT)], capture_output=True, text=True, cwd=ROOT,
                              env={**os.environ, "PYTHONPATH": str(ROOT)},
                              timeout=CHILD_TIMEOUT * len(cases) + 120)
        assert done.returncode == 0, done.stderr[-3000:]
        for name, result in json.loads(done.stdout).items():
            out[name, tool] = result
    return out


@pytest.mark.parametrize("case", list(CASES))
def test_crafted_bag_ends_in_one_clear_line(results, case):
    _, expected, refusing = CASES[case]
    for tool in TOOLS:
        result = results.get((case, tool))
        if result is None:
            continue
        where = f"{tool} on {case}: {result}"
        assert "Traceback" not in result["stderr"], where
        assert SECRET not in result["stderr"] + result["stdout"], where
        assert result["rss_mb"] < MAX_RSS_MB, where
        assert result["cpu_seconds"] < MAX_CPU_SECONDS, where
        if tool in refusing:
            assert result["rc"] == EXIT_STATUS[tool], where
            lines = result["stderr"].strip().splitlines()
            assert len(lines) == 1 and expected in lines[0], where
        else:
            assert result["rc"] == 0, where          # the storage itself is sound


def test_error_messages_hold_no_bytes_of_the_file(results):
    """Bad magic is named, not shown (the old message listed the first eight bytes)."""
    for name, content in (("garbage_file", f"{SECRET} is"), ("symlinked_mcap", "root:x:0")):
        head = str(tuple(content.encode()[:8]))[1:-1]
        for tool in TOOLS:
            assert head not in results[name, tool]["stderr"], (name, tool)


def test_the_run_bag_itself_is_replayable(tmp_path):
    """The content cases differ from an accepted bag in the one value they name."""
    recording = load_recording(run_bag(tmp_path / "run"))
    assert [e.name for e in recording.experiments] == ["ramp_experiment", "step_experiment"]
    assert recording.summary["plant"]["K"] == 0.15


# -- limits through the API -----------------------------------------------------------------
def test_bag_record_limit(tmp_path):
    """Many small, honest chunks: the count over all chunks is bounded, not just per chunk."""
    raw = message(5) * 1000
    path = tmp_path / "many.mcap"
    path.write_bytes(mcap_file(SCHEMA, CHANNEL, *[chunk("", raw, len(raw))] * 30))
    assert BagReader(path, limits=BagLimits(max_records=40_000)).message_count == 30_000
    with pytest.raises(BagError) as err:
        BagReader(path, limits=BagLimits(max_records=20_000))
    assert err.value.reason == "limit" and "BagLimits.max_records (20000)" in str(err.value)
    with pytest.raises(BagError, match="BagLimits.max_chunks"):
        BagReader(path, limits=BagLimits(max_chunks=10))


def test_overlapping_chunks_are_bounded_while_reading_in_time_order(tmp_path):
    """Chunks that all overlap in log time must be held together: the window is bounded."""
    raw = b"".join(message(t, bytes(1000)) for t in range(100))
    path = tmp_path / "overlap.mcap"
    path.write_bytes(mcap_file(SCHEMA, CHANNEL, *[chunk("", raw, len(raw))] * 20))
    reader = BagReader(path, limits=BagLimits(max_window_bytes=10 * len(raw)))
    assert reader.message_count == 2000
    with pytest.raises(BagError) as err:
        list(reader.messages())
    assert err.value.reason == "limit" and "max_window_bytes" in str(err.value)
    times = [m.log_time_ns for m in BagReader(path).messages()]
    assert times == sorted(times) and len(times) == 2000


def test_chunk_crc_and_unknown_compression(tmp_path):
    raw = message(5) * 3
    bad_crc = tmp_path / "crc.mcap"
    bad_crc.write_bytes(mcap_file(SCHEMA, CHANNEL, chunk("", raw, len(raw),
                                                         crc=zlib.crc32(raw) ^ 1)))
    with pytest.raises(BagError, match="fails its CRC"):
        BagReader(bad_crc)
    assert BagReader(bad_crc, recover=True).message_count == 0
    unknown = tmp_path / "bz2.mcap"
    unknown.write_bytes(mcap_file(SCHEMA, CHANNEL, chunk("bz2", raw, len(raw))))
    with pytest.raises(BagError, match="unknown compression"):
        BagReader(unknown)


def test_record_longer_than_the_limit(tmp_path):
    path = tmp_path / "long.mcap"
    path.write_bytes(mcap_file(SCHEMA, CHANNEL, message(1, bytes(10_000))))
    assert BagReader(path).message_count == 1
    with pytest.raises(BagError, match="max_record_bytes"):
        BagReader(path, limits=BagLimits(max_chunk_bytes=1024))


def test_load_yaml_limits_and_errors():
    assert load_yaml("a: 1", "doc") == {"a": 1}
    with pytest.raises(BagError, match="max_yaml_bytes") as err:
        load_yaml("a: " + "x" * LIMITS.max_yaml_bytes, "doc")
    assert err.value.reason == "limit"
    with pytest.raises(BagError, match=r"doc is not valid YAML \(line 3, column 1\)") as err:
        load_yaml(f"a: 1\nb: [{SECRET}\n", "doc")
    assert SECRET not in str(err.value) and err.value.reason == "invalid"
    with pytest.raises(BagError, match="not UTF-8"):
        load_yaml(b"a: \xff", "doc")


def test_symlinked_bag_file_given_directly_is_refused(tmp_path):
    real = valid_bag(tmp_path / "real") / "real_0.mcap"
    link = tmp_path / "link.mcap"
    link.symlink_to(real)
    with pytest.raises(BagError) as err:
        BagReader(link)
    assert err.value.reason == "symlink"
    shutil.copyfile(real, tmp_path / "copy.mcap")
    assert BagReader(tmp_path / "copy.mcap").message_count == 50


def test_a_step_experiment_that_predates_its_rounds_replays_with_its_repeats(tmp_path):
    """Before `repeats_max`, a step experiment ran exactly `repeats` steps per direction: its
    replay must not add rounds the recording never had."""
    old = load_recording(run_bag(tmp_path / "old", step_parameters={"repeats": 3}))
    assert old.experiment("step_experiment").parameters["repeats_max"] == 3
    new = load_recording(run_bag(tmp_path / "new",
                                 step_parameters={"repeats": 3, "repeats_max": 7}))
    assert new.experiment("step_experiment").parameters["repeats_max"] == 7


def test_a_step_experiment_that_predates_the_square_wave_replays_without_it(tmp_path):
    old = load_recording(run_bag(tmp_path / "old", step_parameters={"repeats": 3}))
    assert old.experiment("step_experiment").parameters["wave"] is False
    new = load_recording(run_bag(tmp_path / "new", step_parameters={"repeats": 3,
                                                                     "wave": True}))
    assert new.experiment("step_experiment").parameters["wave"] is True
