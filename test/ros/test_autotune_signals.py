"""Ctrl-C and SIGTERM in the middle of a run: valve to zero, bag finalised and readable."""

from __future__ import annotations

import os
import selectors
import signal
import subprocess
import sys
import time
from pathlib import Path

import can
import pytest
import yaml

from steertune_ros import cli
from steertune_ros.bag.reader import BagReader
from steertune_ros.canbus.bus import open_bus
from steertune_ros.canbus.protocol import SteeringProtocol

from .conftest import quick_params_file

ROOT = Path(__file__).resolve().parents[2]


STALL_SECONDS = 60.0   # autotune prints progress at least every 2 s; this much silence: hung
PROTOCOL = SteeringProtocol()


def _valve_currents(frames) -> list[float]:
    """The currents [mA] of the valve frames among the CAN frames `frames`, in order."""
    return [PROTOCOL.decode_valve(m).current_ma for m in frames
            if m.arbitration_id == PROTOCOL.valve_frame_id]


def _recorded_currents(reader: BagReader) -> list[float]:
    """The currents [mA] of the valve frames a bag recorded on /can/tx, in order."""
    return _valve_currents(can.Message(arbitration_id=frame.id, data=bytes(frame.data)[:frame.dlc],
                                       is_extended_id=frame.is_extended)
                           for _, frame in reader.decoded(["/can/tx"]))


def _read_until(proc, text: str) -> str:
    """Read the child's stdout until a line contains `text`, for as long as it keeps printing
    (fails after `STALL_SECONDS` without a line, or at its end)."""
    seen = []
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    last = time.monotonic()
    while time.monotonic() - last < STALL_SECONDS:
        if sel.select(timeout=0.5):
            line = proc.stdout.readline()
            if not line:
                break
            seen.append(line)
            last = time.monotonic()
            if text in line:
                return "".join(seen)
    pytest.fail(f"{text!r} not seen (output stopped or ended); output so far:\n"
                f"{''.join(seen)}")


PHASES = {  # phase -> (progress line that says the valve is being driven, validation length)
    # (the runs of these tests take QUICK_EXPERIMENTS: the phases, not the tuning, are tested)
    "ramp": ("[ramp_experiment] ramp_up", "0"),
    "step": ("[step_experiment] step ", "0"),
    "validation": ("validation: sine sweep", "60"),
}


@pytest.mark.slow
@pytest.mark.parametrize("signum, phase", [
    (signal.SIGINT, "ramp"), (signal.SIGTERM, "ramp"), (signal.SIGINT, "step"),
    (signal.SIGTERM, "validation")], ids=["SIGINT-ramp", "SIGTERM-ramp", "SIGINT-step",
                                          "SIGTERM-validation"])
def test_signal_mid_run_zeroes_valve_and_finalises_bag(tmp_path, signum, phase):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    errlog = open(tmp_path.parent / f"{tmp_path.name}.stderr", "w+")
    line, validation = PHASES[phase]
    # A suite started in the background inherits SIGINT ignored, and so would the child:
    # give it the default disposition a user's terminal gives it.
    proc = subprocess.Popen(
        [sys.executable, "-m", "steertune_ros.autotune", "--output-dir", str(tmp_path),
         "--validation-duration", validation, "--params-file",
         str(quick_params_file(tmp_path))],
        stdout=subprocess.PIPE, stderr=errlog, text=True, env=env, cwd=ROOT,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        _read_until(proc, line)          # the valve is being driven now
        proc.send_signal(signum)
        out, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    errlog.seek(0)
    assert proc.returncode == 1, (proc.returncode, out[-2000:], errlog.read()[-3000:])
    assert "interrupted" in out
    bags = [p for p in tmp_path.iterdir() if p.is_dir()]
    assert len(bags) == 1
    reader = BagReader(bags[0])              # strict: finalised, no recovery needed
    counts = reader.message_counts
    assert counts["/steering/angle"] > 100 and counts["/can/tx"] > 100
    currents = _recorded_currents(reader)
    assert max(abs(c) for c in currents) > 100.0       # the ramp was driving the valve
    assert currents[-1] == 0.0                          # and the last word was zero current
    # what was measured up to the interruption, and why it stopped, in the run's report
    page = (bags[0] / "report.html").read_text()
    assert ("not tuned" if phase != "validation" else "tuned, validation sweep not finished") \
        in page


def test_unwritable_output_refuses_to_start(tmp_path, capsys):
    from steertune_ros.autotune import main
    blocker = tmp_path / "not_a_directory"
    blocker.write_text("")
    assert main(["--output-dir", str(blocker / "runs"), "--validation-duration", "0"]) == \
        cli.USAGE
    out = capsys.readouterr()
    assert "cannot start" in out.err and "bag directory" in out.err
    assert "ramp_experiment: started" not in out.out


def test_disk_full_mid_run_keeps_the_loop_safe_reports_and_refuses_the_next_experiment(
        tmp_path, monkeypatch, capsys):
    """The disk fills up during the ramp: the ramp finishes safely (nothing stops the loop), the
    recorder says so on /diagnostics, autotune starts no further experiment, the valve ends at
    zero, and what was written before the failure stays readable."""
    from steertune_ros.autotune import main
    from steertune_ros.bag import writer as writer_module

    real_write = writer_module.BagWriter.write
    written = {"n": 0}
    full_after = 3000          # messages: well inside the ramp

    def write(self, topic, cdr, log_time_ns, publish_time_ns=None):
        written["n"] += 1
        if written["n"] > full_after:
            raise writer_module.BagError(f"cannot write bag {str(self.path)!r}: "
                                         "[Errno 28] No space left on device")
        return real_write(self, topic, cdr, log_time_ns, publish_time_ns)

    monkeypatch.setattr(writer_module.BagWriter, "write", write)
    out_dir = tmp_path / "runs"
    channel = f"disk_full_{os.getpid()}"
    tap = open_bus("virtual", channel)                   # sees every frame on the bus
    try:
        assert main(["--output-dir", str(out_dir), "--validation-duration", "0",
                     "--channel", channel, "--params-file",
                     str(quick_params_file(tmp_path))]) == 1
        frames = []
        while (msg := tap.recv(timeout=0.0)) is not None:
            frames.append(msg)
    finally:
        tap.shutdown()
    valve = _valve_currents(frames)
    assert max(abs(c) for c in valve) > 100.0 and valve[-1] == 0.0
    out = capsys.readouterr().out
    assert "ramp_experiment: done" in out                 # the loop kept running safely
    assert "autotune stopped: cannot record:" in out and "No space left on device" in out
    assert "step_experiment: started" not in out          # nothing that cannot be recorded
    (bag,) = out_dir.iterdir()
    reader = BagReader(bag)                                # finalised and readable
    assert 0.9 * full_after <= reader.message_count <= full_after
    diagnostics = [s for _, msg in reader.decoded(["/diagnostics"]) for s in msg.status
                   if s.name == "steertune/recorder"]
    assert diagnostics and diagnostics[0].level == 0      # healthy before the failure
    assert reader.message_counts["/can/tx"] > 100        # the ramp's frames up to the failure


@pytest.mark.slow
def test_kill_9_mid_run_leaves_a_bag_the_documented_command_recovers(tmp_path):
    """kill -9 gives no chance to finalise: the MCAP file has no summary. The README's command
    (``python -m steertune_ros.bag.reader recover``) rescues its complete chunks, and inspect
    reads it with --recover; at most about the last second of the run is lost."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "steertune_ros.autotune", "--output-dir", str(tmp_path),
         "--validation-duration", "0", "--clock-every", "1"],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env, cwd=ROOT)
    try:
        _read_until(proc, "[ramp_experiment] ramp_up")
        time.sleep(3.0)                                    # well into the ramp
        proc.kill()
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    (bag,) = tmp_path.iterdir()
    (mcap,) = bag.glob("*.mcap")
    with pytest.raises(Exception, match="truncated|recover"):
        BagReader(bag)                                     # not finalised
    rescued = tmp_path / "rescued.mcap"
    done = subprocess.run([sys.executable, "-m", "steertune_ros.bag.reader", "recover",
                           str(mcap), str(rescued)], capture_output=True, text=True, env=env,
                          cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "rescued" in done.stdout
    reader = BagReader(rescued)                            # a valid, finalised MCAP file
    counts = reader.message_counts
    assert counts["/steering/angle"] > 100 and counts["/can/rx"] > 100
    assert counts["/ramp_experiment/config"] == 1          # the experiment's start is there
    angles = [msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
              for _, msg in reader.decoded(["/steering/angle"])]
    assert max(angles) - min(angles) > 1.0                 # more than the last second survives
    shown = subprocess.run([sys.executable, "-m", "steertune_ros.replay.inspect_bag",
                            str(bag), "--recover"], capture_output=True, text=True, env=env,
                           cwd=ROOT, timeout=120)
    assert shown.returncode == 0, shown.stderr
    assert "damaged: recovered part only" in shown.stdout and "ramp_up" in shown.stdout



def test_a_bus_that_cannot_be_opened_is_a_clear_error(tmp_path, capsys):
    """A SocketCAN interface that does not exist: the CI machine has no SocketCAN at all, and
    on a machine that has it the name matches no interface, so nothing can move."""
    from steertune_ros.autotune import main
    channel = "steertune_nocan"
    opening = f"cannot open CAN bus interface='socketcan' channel='{channel}'"
    assert main(["--interface", "socketcan", "--channel", channel, "--yes", "--output-dir",
                 str(tmp_path), "--validation-duration", "0"]) == 1
    out = capsys.readouterr().out
    assert f"cannot start: {opening}" in out
    assert "ramp_experiment: started" not in out
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", "import sys; from steertune_ros.nodes."
                           "can_bridge import main; sys.exit(main(sys.argv))", "--ros-args",
                           "-p", "interface:=socketcan", "-p", f"channel:={channel}"],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=60)
    assert done.returncode == cli.NO_RESULT
    assert f"CanBridge: {opening}" in done.stderr
    assert "Traceback" not in done.stdout + done.stderr


def test_node_process_dying_mid_ramp_stops_the_run_at_zero_current(tmp_path):
    """The experiment, controller and tuner nodes run in autotune's child process: if it dies
    while the ramp drives the valve, autotune notices, says why, ends at 0 mA and finalises the
    bag (on a vehicle the bridge's command timeout zeroes the valve even before)."""
    import threading

    from steertune_ros.autotune import Autotune, build_parser

    channel = f"node_process_death_{os.getpid()}"
    tap = open_bus("virtual", channel)
    args = build_parser().parse_args(["--output-dir", str(tmp_path), "--validation-duration",
                                      "0", "--channel", channel, "--quiet"])
    run = Autotune(args)
    out = {}
    thread = threading.Thread(target=lambda: out.update(result=run.run()), daemon=True)
    thread.start()
    frames, driven = [], 0
    try:
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline:             # 2 s into the ramp driving the valve
            msg = tap.recv(timeout=0.5)
            if msg is not None:
                frames.append(msg)
                if msg.arbitration_id == PROTOCOL.valve_frame_id \
                        and abs(PROTOCOL.decode_valve(msg).current_ma) > 100.0:
                    driven += 1
                    if driven >= 200:
                        break
        else:
            pytest.fail("the ramp never drove the valve")
        run.node_process._proc.kill()
        thread.join(60.0)
        assert not thread.is_alive()
        while (msg := tap.recv(timeout=0.0)) is not None:
            frames.append(msg)
    finally:
        tap.shutdown()
    result = out["result"]
    assert not result.ok and "node process ended" in result.reason
    valve = _valve_currents(frames)
    assert max(abs(c) for c in valve) > 100.0 and valve[-1] == 0.0
    reader = BagReader(result.bag)                        # finalised: no recovery needed
    assert reader.message_counts["/can/tx"] > 100


def test_a_crash_while_nodes_are_destroyed_loses_nothing(tmp_path):
    """The middleware may crash while nodes are destroyed (rmw_fastrtps can, right after a peer
    process was killed on a loaded machine): by then the valve is at zero, the bag finalised
    and the run's summary and report written."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    params = quick_params_file(tmp_path)
    crash = ("import os, sys; import steertune_ros.autotune as a; "
             "a.destroy_nodes = lambda nodes: os._exit(139); "
             "sys.exit(a.main(sys.argv[1:]))")
    done = subprocess.run([sys.executable, "-c", crash, "--output-dir", str(tmp_path / "runs"),
                           "--validation-duration", "0", "--no-search", "--params-file",
                           str(params), "--quiet"], capture_output=True, text=True, env=env,
                          cwd=ROOT)
    assert done.returncode == 139, done.stdout[-3000:] + done.stderr[-3000:]
    (bag,) = (tmp_path / "runs").iterdir()
    reader = BagReader(bag)                              # strict: finalised, no recovery needed
    assert reader.message_counts["/tuner/summary"] >= 1
    currents = _recorded_currents(reader)
    assert currents[-1] == 0.0
    summary = yaml.safe_load((bag / "autotune_summary.yaml").read_text())
    assert summary["ok"] is True and summary["tuning"]["status"] == "applied"
    assert "<section" in (bag / "report.html").read_text()
