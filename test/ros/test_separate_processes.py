"""The stack in separate processes, as on a vehicle: the CAN bus server (`sim_bus`), the
simulated vehicle (`sim_vehicle`) and autotune (bridge, recorder, and its node process) are
three processes in one network namespace, joined only by python-can-remote on loopback and DDS.

The simulated vehicle owns the time and runs in lockstep with the stack across the processes,
so the run is the in-process run of the same vehicle and seed: the golden bag of the fast
synthetic plant (recorded by autotune with the simulator in its process,
`tools/make_golden_bags`) must come out identical, to rounding. The vehicle's process builds
either model through the same `load_plant_config` (test_sim_vehicle); the multibody V0 is
checked against its golden bag in process (test_autotune_multibody).
"""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from .conftest import GOLDEN_SEED, assert_equal_to_rounding, recorded_summary

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ROOT = Path(__file__).resolve().parents[2]
HANG_GUARD = 1500.0   # wall seconds: only against a hang; autotune's phases bound themselves


def _python(*args: str) -> list:
    return [sys.executable, "-m", *args]


def _stop(proc: subprocess.Popen) -> int:
    """SIGTERM (as a service manager stops a process) and its exit status."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
    return proc.wait(timeout=60)


@pytest.mark.parametrize("vehicle, golden", [("sim_fast.yaml", "golden_fast")])
def test_autotune_with_the_vehicle_and_bus_in_processes_of_their_own_tunes_as_in_one(
        tmp_path, vehicle, golden):
    bus_log = tmp_path / "sim_bus.log"
    with open(bus_log, "w") as log:
        bus = subprocess.Popen(_python("steertune_ros.canbus.sim_bus", "--port", "0"),
                               stdout=subprocess.PIPE, stderr=log, text=True, cwd=ROOT)
    sim = None
    try:
        line = bus.stdout.readline()           # "sim_bus: serving ws://127.0.0.1:P/ ..."
        assert line.startswith("sim_bus: serving ws://127.0.0.1:"), (line, bus_log.read_text())
        channel = line.split()[2]
        sim_log = tmp_path / "sim_vehicle.log"
        with open(sim_log, "w") as log:
            sim = subprocess.Popen(_python(
                "steertune_ros.nodes.sim_vehicle", "--ros-args", "-p", "interface:=remote",
                "-p", f"channel:={channel}", "-p",
                f"vehicle_config:={ROOT / 'config' / vehicle}", "-p", f"seed:={GOLDEN_SEED}",
                "-p", "clock_every:=10", "-p", "autostart:=false"),
                stdout=log, stderr=subprocess.STDOUT, cwd=ROOT)
        run = subprocess.run(_python(
            "steertune_ros.autotune", "--interface", "remote", "--channel", channel,
            "--sim-time", "--yes", "--validation-duration", "0", "--output-dir",
            str(tmp_path), "--bag-name", "run", "--quiet"),
            capture_output=True, text=True, cwd=ROOT, timeout=HANG_GUARD)
        assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
        summary = yaml.safe_load((tmp_path / "run" / "autotune_summary.yaml").read_text())
        recorded = recorded_summary(golden)
        for doc in (summary, recorded):
            doc.pop("params_file")
        assert_equal_to_rounding(summary, recorded)
        assert _stop(sim) == 0
        sim_output = sim_log.read_text()
        assert "Traceback" not in sim_output and "ERROR" not in sim_output, sim_output[-2000:]
    finally:
        if sim is not None:
            _stop(sim)
        assert _stop(bus) == 0
    assert "Traceback" not in bus_log.read_text()
