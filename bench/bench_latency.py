"""Benchmark CAN angle frame -> valve frame latency through the CAN bridge and the controller.

Run from the project root (rclpy needs a private network namespace)::

    tools/netns-exec env PYTHONPATH=. .venv/bin/python bench/bench_latency.py

Wall clock, not lockstep: a test-side python-can virtual bus plays the angle sensor at 100 Hz
(`SteeringProtocol.encode_angle` with a rolling counter) and each sample's latency is
``time.perf_counter()`` from just before ``bus.send`` of the angle frame to the reception of the
first valve frame whose ``ValveCounter`` equals that frame's counter.

- ``ROS``: CanBridge (virtual interface, ``stamp_source`` 'receive') and Controller
  (``reference_mode`` 'topic', armed through ``/controller/arm`` from a client node) in one
  private rclpy context, spun by one SingleThreadedExecutor in a thread. The path is python-can
  notifier thread -> /steering/angle -> controller -> /steering/valve_cmd -> bridge -> bus.
- ``echo`` (baseline): a plain-Python thread on a second virtual bus object that recv()s the
  angle frame, decodes it, runs one ErrorAdrc step, encodes the valve frame and sends it back.
  Half of its samples are taken before the ROS phase and half after it (nodes destroyed), so a
  load change during the run shows up as a before/after difference instead of a bias.

A recorded frame that never gets a valve frame with its counter (within 1 s) is *unmatched*.
The bridge labels each valve frame with the counter of the newest angle frame it has received,
so an answer that takes longer than the next sensor period carries the next frame's counter:
the slow frame goes unmatched and the next frame's sample is taken from the slow answer (too
short). The percentiles of the matched samples therefore miss the slowest answers; the row
"unmatched as inf" counts every unmatched frame as an infinitely slow sample, so its
percentiles are upper-side honest. If the controller disarms (e.g. its 0.1 s angle timeout
tripped by a VM pause) it is re-armed through the service and the re-arm is counted. Prints a
table; not part of the test suite.
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
import uuid
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _latency_rig import PERIOD, WARMUP, Harness, RosRig  # noqa: E402
from _latency_rig import latency_stats as _stats  # noqa: E402
from _latency_rig import load_average as _load  # noqa: E402
from steertune_ros.canbus.bus import open_bus  # noqa: E402
from steertune_ros.canbus.protocol import SteeringProtocol  # noqa: E402
from steertune_ros.core.adrc import AdrcParams, ErrorAdrc  # noqa: E402

V_MAX_MA = 550.0       # the bridge's default v_max_ma


# --------------------------------------------------------------------------------------- echo
def echo_phase(n: int, protocol: SteeringProtocol):
    """Baseline: plain-Python decode, one ADRC step, encode, send back."""
    channel = f"bench_echo_{uuid.uuid4().hex[:8]}"
    test_bus = open_bus("virtual", channel)
    echo_bus = open_bus("virtual", channel)
    adrc = ErrorAdrc(AdrcParams(order=1, b0=0.145, omega_cl=2.0, k_eso=5.0))
    stop = threading.Event()

    def echo():
        while not stop.is_set():
            msg = echo_bus.recv(timeout=0.05)
            if msg is None or msg.arbitration_id != protocol.angle_frame_id:
                continue
            sample = protocol.decode_angle(msg)
            u = adrc.step(0.0, sample.angle)
            echo_bus.send(protocol.encode_valve(u * V_MAX_MA, sample.counter, enable=u != 0.0))

    thread = threading.Thread(target=echo, name="echo", daemon=True)
    thread.start()
    harness = Harness(test_bus, protocol)
    try:
        if not harness.wait_answered(WARMUP, 30.0):
            raise RuntimeError("echo thread does not answer")
        harness.record(n, timeout=n * PERIOD * 3 + 30)
    finally:
        harness.stop()
        stop.set()
        thread.join(timeout=2.0)
        test_bus.shutdown()
        echo_bus.shutdown()
    return harness


# ---------------------------------------------------------------------------------------- ROS
def ros_phase(n: int, protocol: SteeringProtocol):
    """CanBridge + Controller on one executor thread; arm via the service; time the answers."""
    channel = f"bench_lat_{uuid.uuid4().hex[:8]}"
    with RosRig(protocol, "virtual", channel, lambda: open_bus("virtual", channel)) as rig:
        rig.harness.record(n, timeout=n * PERIOD * 3 + 30, tick=rig.rearm)
        rig.info["bridge_counts"] = rig.bridge.counts()
    return rig.harness, rig.info


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=3000,
                    help="latency samples per variant after warm-up (default 3000)")
    a = ap.parse_args(argv)
    if a.samples < 10:
        ap.error("--samples must be >= 10")
    protocol = SteeringProtocol()
    load0 = _load()
    half = a.samples // 2
    echo1 = echo_phase(half, protocol)
    load1 = _load()
    ros, info = ros_phase(a.samples, protocol)
    load2 = _load()
    echo2 = echo_phase(a.samples - half, protocol)
    load3 = _load()

    print(f"CAN angle frame -> valve frame latency, wall clock, sensor at {1 / PERIOD:.0f} Hz, "
          f"{WARMUP} warm-up frames per phase; Python {sys.version.split()[0]}, "
          f"RMW {info['rmw']}")
    print(f"load average (1/5/15 min): start {load0}, after echo 1 {load1}, after ROS {load2}, "
          f"end {load3}; {os.cpu_count()} CPUs")
    print()
    echo_unmatched = echo1.unmatched + echo2.unmatched
    rows = [("ROS bridge + controller", ros.latencies, ros.unmatched, 0),
            ("  unmatched as inf", ros.latencies, ros.unmatched, ros.unmatched),
            ("echo baseline (all)", echo1.latencies + echo2.latencies, echo_unmatched, 0),
            ("  echo before ROS", echo1.latencies, echo1.unmatched, 0),
            ("  echo after ROS", echo2.latencies, echo2.unmatched, 0)]
    hdr = (f"{'path':<26} {'n':>6} {'unmatched':>9} {'p50 ms':>8} {'p90 ms':>8} "
           f"{'p99 ms':>8} {'max ms':>8}")
    print(hdr)
    print("-" * len(hdr))
    stats = {}
    for name, lat, unmatched, as_inf in rows:
        s = _stats(lat, as_inf)
        stats[name] = s
        print(f"{name:<26} {s['n']:6d} {unmatched:9d} {s['p50']:8.3f} {s['p90']:8.3f} "
              f"{s['p99']:8.3f} {s['max']:8.3f}")
    r, e = stats["ROS bridge + controller"], stats["echo baseline (all)"]
    print()
    # No p99 ratio: the matched ROS tail is cut at about one sensor period (see the docstring).
    print(f"ROS / echo: median x{r['p50'] / e['p50']:.1f}, p90 x{r['p90'] / e['p90']:.1f}")
    print(f"controller re-armed {info['rearms']} times; valve frames repeating an answered "
          f"counter: ROS {ros.repeated_labels}, "
          f"echo {echo1.repeated_labels + echo2.repeated_labels}"
          f"; bad valve frames {ros.bad_frames + echo1.bad_frames + echo2.bad_frames}")
    print(f"bridge counts: {info.get('bridge_counts', {})}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
