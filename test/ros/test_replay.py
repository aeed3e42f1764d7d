"""Replay of recorded runs: every bag in test/data reproduces, a tuner change is caught, bad bags
get a clear error and exit status 65 (`cli.DATA`), and ``inspect`` summarises a bag.

The golden bags are replayed through the whole path (frames on a virtual CAN bus -> bridge ->
experiment nodes -> tuner); a real vehicle's bag dropped into test/data is picked up with no
code change.
"""

from __future__ import annotations

import dataclasses
import shutil
import struct
from pathlib import Path

import pytest
import yaml
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from steertune_ros.bag.reader import BagReader
from steertune_ros import cli
from steertune_ros.bag.writer import BagWriter
from steertune_ros.nodes import tuner as tuner_module
from steertune_ros.nodes.experiment_base import records_message
from steertune_ros.replay import inspect_bag, replay
from steertune_ros.replay.recording import load_recording

DATA = Path(__file__).resolve().parents[1] / "data"


def _bags():
    """Every bag directory (with metadata.yaml) and bare .mcap file under test/data."""
    found = sorted({p.parent for p in DATA.rglob("metadata.yaml")})
    found += sorted(p for p in DATA.rglob("*.mcap") if not (p.parent / "metadata.yaml").exists())
    return found


BAGS = _bags()
GOLDEN = {p.name: p for p in BAGS}


def test_the_golden_bags_are_there_and_small():
    names = set(GOLDEN)
    assert {"golden_fast", "golden_slow", "golden_asymmetric", "golden_delay",
            "golden_multibody"} <= names
    size = sum(f.stat().st_size for p in BAGS for f in (p.rglob("*") if p.is_dir() else [p])
               if f.is_file())
    # five bags of a probe and a slow ramp per direction and four steps per direction, two of
    # them with a square wave of about 200 s (the fast vehicle and the multibody V0): 20 MB
    assert size < 22e6, f"golden bags take {size / 1e6:.1f} MB"


@pytest.mark.slow
@pytest.mark.parametrize("bag", BAGS, ids=[p.name for p in BAGS])
def test_every_bag_in_test_data_replays_over_can_within_tolerance(bag):
    result = replay.replay_bag(bag, mode="can")
    report = "\n".join(d.describe() for d in result.deviations)
    assert result.ok, f"{result.reason}\n{report}"
    assert result.unanswered == 0
    names = {d.name for d in result.deviations}
    # the experiments were recomputed sample by sample and the tuning compared value by value
    assert {"ramp_experiment.u_valve (max |diff|)", "step_experiment.angle (max |diff|)",
            "deadband.d_pos", "plant.K", "plant.tau", "plant.theta", "controller.order",
            "controller.b0", "controller.omega_cl", "controller.k_eso"} <= names


@pytest.mark.parametrize("bag", BAGS, ids=[p.name for p in BAGS])
def test_every_bag_in_test_data_replays_through_the_tuner(bag):
    result = replay.replay_bag(bag, mode="tuner")
    assert result.ok, result.reason + "\n" + "\n".join(d.describe() for d in result.moved)


def test_rate_paces_the_frames_in_real_time():
    """--rate 0.5: one recorded second of frames takes at least two seconds of wall time (as
    fast as possible it takes a fraction of that), also with /clock on every frame; a bag cut
    short says what did not run."""
    rec = load_recording(GOLDEN["golden_fast"])
    first = rec.experiments[0].start
    short = dataclasses.replace(rec, frames=[f for f in rec.frames if f.t <= first + 1.0])
    result = replay.replay_recording(short, mode="can", rate=0.5, clock_every=1)
    assert result.frames == len(short.frames) and result.recorded_seconds >= 0.99
    assert result.wall_seconds >= result.recorded_seconds / 0.5
    assert not result.ok and "the frames ended before step_experiment started" in result.reason


def test_golden_bags_cover_both_orders_an_asymmetric_deadband_and_a_delay():
    summaries = {name: load_recording(GOLDEN[name]).summary for name in
                 ("golden_fast", "golden_slow", "golden_asymmetric", "golden_delay")}
    assert summaries["golden_fast"]["controller"]["order"] == 1
    assert summaries["golden_slow"]["controller"]["order"] == 2
    d = summaries["golden_asymmetric"]["deadband"]
    assert d["d_pos"] - d["d_neg"] > 0.05
    assert summaries["golden_delay"]["plant"]["theta"] > 0.1
    assert summaries["golden_delay"]["controller"]["input_delay"] > 0


def test_the_multibody_golden_bag_is_the_hydraulic_vehicle_v0():
    summary = load_recording(GOLDEN["golden_multibody"]).summary
    # the open-centre valve's flow is not linear past its recirculation zone: the tuner says so
    assert any("flow not linear past the deadband" in w for w in summary["warnings"])
    assert summary["deadband"]["d_pos"] == pytest.approx(0.387, rel=0.1)


@pytest.fixture
def detuned_tuner(monkeypatch):
    """A deliberate change to the tuner: every bandwidth it derives is 5 % higher."""
    real_tune = tuner_module.tune

    def detuned(*args, **kwargs):
        report = real_tune(*args, **kwargs)
        tuning = dataclasses.replace(report.tuning, omega_cl=report.tuning.omega_cl * 1.05)
        return dataclasses.replace(report, tuning=tuning)

    monkeypatch.setattr(tuner_module, "tune", detuned)


def test_a_deliberate_tuner_change_makes_the_replay_fail(detuned_tuner, capsys):
    rc = replay.main([str(GOLDEN["golden_fast"]), "--mode", "tuner"])
    out = capsys.readouterr().out
    assert rc == 1, out
    line = next(s for s in out.splitlines() if "controller.omega_cl" in s)
    assert line.startswith("MOVED") and "moved by" in line and "+5.00%" in line
    assert "FAIL" in out and "controller.omega_cl" in out.splitlines()[-1]
    # the unchanged values still pass
    assert any(s.startswith("ok") and "plant.K" in s for s in out.splitlines())


def test_a_loosened_tolerance_accepts_the_change(detuned_tuner, capsys):
    assert replay.main([str(GOLDEN["golden_fast"]), "--mode", "tuner",
                        "--tolerance", "controller.omega_cl=6%"]) == 0
    assert "PASS" in capsys.readouterr().out


# --------------------------------------------------------------------------------- bad bags
def _rewrite(src: Path, dst: Path, *, drop=(), retype=None, replace=None) -> Path:
    """Copy bag `src` to `dst` message by message, dropping, retyping or replacing topics."""
    retype, replace = retype or {}, replace or {}
    reader = BagReader(src)
    with BagWriter(dst) as writer:
        for topic, type_name in reader.topics.items():
            if topic not in drop:
                writer.add_topic(topic, retype.get(topic, type_name))
        for msg in reader.messages():
            if msg.topic in drop:
                continue
            data = replace[msg.topic](msg.data) if msg.topic in replace else msg.data
            writer.write(msg.topic, data, msg.log_time_ns, msg.publish_time_ns)
    return dst


def _mcap(bag: Path) -> Path:
    (path,) = bag.glob("*.mcap")
    return path


def _summary_start(path: Path) -> int:
    """Offset of the summary section from the MCAP footer."""
    data = path.read_bytes()
    footer = data[-8 - 29:-8]
    return struct.unpack("<BQQQI", footer)[2]


def _replay_fails_cleanly(capsys, *args, status=cli.DATA) -> str:
    rc = replay.main([*map(str, args)])
    out = capsys.readouterr()
    text = out.out + out.err
    assert rc == status, text
    assert "Traceback" not in text
    return text


def test_missing_topic_is_named(tmp_path, capsys):
    bag = _rewrite(GOLDEN["golden_fast"], tmp_path / "bag", drop={"/can/rx"})
    assert "bag lacks /can/rx" in _replay_fails_cleanly(capsys, bag)


def test_wrong_message_type_is_named(tmp_path, capsys):
    bag = _rewrite(GOLDEN["golden_fast"], tmp_path / "bag",
                   retype={"/tuner/summary": "std_msgs/msg/Float64"})
    text = _replay_fails_cleanly(capsys, bag)
    assert "/tuner/summary is std_msgs/msg/Float64, not std_msgs/msg/String" in text


def test_empty_experiment_is_rejected(tmp_path, capsys):
    empty = bytes(serialize_message(records_message([])))
    bag = _rewrite(GOLDEN["golden_fast"], tmp_path / "bag",
                   replace={"/step_experiment/data": lambda _: empty})
    assert "/step_experiment/data: the experiment recorded no samples" in \
        _replay_fails_cleanly(capsys, bag)


def test_a_bag_without_a_tuned_result_is_rejected(tmp_path, capsys):
    rejected = bytes(serialize_message(String(data=yaml.safe_dump(
        {"status": "rejected", "stage": "plant", "reason": "no motion"}))))
    bag = _rewrite(GOLDEN["golden_fast"], tmp_path / "bag",
                   replace={"/tuner/summary": lambda _: rejected})
    text = _replay_fails_cleanly(capsys, bag)
    assert "no tuned result in /tuner/summary (last status 'rejected': no motion)" in text


def test_truncated_bag_is_refused_without_recover_and_rescued_with_it(tmp_path, capsys):
    bag = tmp_path / "bag"
    shutil.copytree(GOLDEN["golden_delay"], bag)
    path = _mcap(bag)
    # cut like a writer killed after its last chunk: summary, footer and closing magic gone
    cut = _summary_start(path)
    path.write_bytes(path.read_bytes()[:cut])
    text = _replay_fails_cleanly(capsys, bag)
    assert "truncated" in text and "try --recover" in text
    rc = replay.main([str(bag), "--mode", "tuner", "--recover"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "was damaged; replaying what could be recovered" in out and "PASS" in out


def test_bag_cut_mid_run_says_what_is_missing(tmp_path, capsys):
    bag = tmp_path / "bag"
    shutil.copytree(GOLDEN["golden_fast"], bag)
    path = _mcap(bag)
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    _replay_fails_cleanly(capsys, bag)
    text = _replay_fails_cleanly(capsys, bag, "--recover")
    assert "bag lacks" in text or "needs one finished run" in text


def test_not_a_bag(tmp_path, capsys):
    (tmp_path / "x.mcap").write_bytes(b"not an mcap file at all")
    assert "not an MCAP file" in _replay_fails_cleanly(capsys, tmp_path / "x.mcap")
    assert "no bag at" in _replay_fails_cleanly(capsys, tmp_path / "nothing")


def test_bad_command_line_values(capsys):
    bag = GOLDEN["golden_fast"]
    usage = dict(status=cli.USAGE)
    assert "tolerance must be NAME=VALUE" in _replay_fails_cleanly(
        capsys, bag, "--tolerance", "plant.X=1", **usage)
    assert "not a number" in _replay_fails_cleanly(capsys, bag, "--tolerance", "plant.K=abc",
                                                   **usage)
    assert "--rate must be >= 0" in _replay_fails_cleanly(capsys, bag, "--rate", "-1", **usage)
    assert "--clock-every must be >= 1" in _replay_fails_cleanly(capsys, bag, "--clock-every",
                                                                 "0", **usage)
    with pytest.raises(SystemExit) as exited:       # argparse, with the same status
        replay.main([str(bag), "--mode", "sideways"])
    assert exited.value.code == cli.USAGE


# ---------------------------------------------------------------------------------- inspect
def test_inspect_summarises_a_golden_bag(capsys):
    assert inspect_bag.main([str(GOLDEN["golden_delay"])]) == 0
    out = capsys.readouterr().out
    for text in ("/can/rx", "can_msgs/msg/Frame", "duration:", "ramp_experiment phases:",
                 "ramp_up      +", "ramp_up      -", "step_experiment phases:", "step  ",
                 "tuner: applied", "plant: K", "theta", "controller: order 1",
                 "replayable: yes"):
        assert text in out, text


def test_inspect_on_damaged_and_incomplete_bags(tmp_path, capsys):
    bag = tmp_path / "bag"
    shutil.copytree(GOLDEN["golden_fast"], bag)
    path = _mcap(bag)
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    assert inspect_bag.main([str(bag)]) == cli.DATA
    err = capsys.readouterr().err
    assert "truncated" in err and "try --recover" in err and "recover=" not in err
    assert inspect_bag.main([str(bag), "--recover"]) == 0
    out = capsys.readouterr().out
    assert "damaged: recovered part only" in out and "replayable: no:" in out
