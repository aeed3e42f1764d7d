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
import math
import os
import sys
import threading
import time
import uuid
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from steertune_ros.canbus.bus import open_bus  # noqa: E402
from steertune_ros.canbus.protocol import ProtocolError, SteeringProtocol  # noqa: E402
from steertune_ros.core.adrc import AdrcParams, ErrorAdrc  # noqa: E402

PERIOD = 0.01          # 100 Hz sensor
WARMUP = 200           # frames discarded after each phase starts answering
UNMATCHED_AFTER = 1.0       # s without an answer: the frame counts as unmatched
V_MAX_MA = 550.0       # the bridge's default v_max_ma


def _load() -> str:
    return "/".join(f"{v:.2f}" for v in os.getloadavg())


class Harness:
    """Play the sensor at 100 Hz on `bus` and time each frame's valve answer."""

    def __init__(self, bus, protocol: SteeringProtocol):
        self.bus = bus
        self.protocol = protocol
        self.lock = threading.Lock()
        self.pending = {}          # counter -> (t_send, recording)
        self.latencies = []
        self.unmatched = 0
        self.bad_frames = 0
        self.repeated_labels = 0   # valve frames whose counter was already answered
        self.recording = False
        self.answered = 0          # answered frames, recording or not
        self._stop = threading.Event()
        self._k = 0
        self._threads = [threading.Thread(target=self._send_loop, name="sensor", daemon=True),
                         threading.Thread(target=self._recv_loop, name="valve-rx", daemon=True)]
        for t in self._threads:
            t.start()

    def _send_loop(self) -> None:
        deadline = time.perf_counter()
        while not self._stop.is_set():
            now = time.perf_counter()
            if deadline > now:
                time.sleep(deadline - now)
            deadline += PERIOD
            if time.perf_counter() - deadline > PERIOD:   # paused: do not burst to catch up
                deadline = time.perf_counter() + PERIOD
            counter = self._k % 256
            angle = 0.1 * math.sin(2 * math.pi * 0.2 * self._k * PERIOD)
            frame = self.protocol.encode_angle(angle, counter)
            with self.lock:
                old = self.pending.get(counter)
                if old is not None and old[1]:
                    self.unmatched += 1       # its counter came round again unanswered
                recording = self.recording
                t_send = time.perf_counter()
                self.pending[counter] = (t_send, recording)
            self.bus.send(frame)
            self._k += 1

    def _recv_loop(self) -> None:
        valve_id = self.protocol.valve_frame_id
        while not self._stop.is_set():
            msg = self.bus.recv(timeout=0.05)
            t = time.perf_counter()
            if msg is None or msg.arbitration_id != valve_id:
                continue
            try:
                counter = self.protocol.decode_valve(msg).counter
            except ProtocolError:
                self.bad_frames += 1
                continue
            with self.lock:
                entry = self.pending.pop(counter, None)
                if entry is None:        # a second frame for an answered counter
                    self.repeated_labels += 1
                    continue
                t_send, recording = entry
                if t - t_send > UNMATCHED_AFTER:
                    if recording:
                        self.unmatched += 1
                    continue
                self.answered += 1
                if recording:
                    self.latencies.append(t - t_send)

    def wait_answered(self, n: int, timeout: float) -> bool:
        """Wait until `n` frames have been answered in total."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.answered >= n:
                return True
            time.sleep(0.02)
        return False

    def record(self, n: int, timeout: float, tick=None) -> None:
        """Record until `n` latencies are collected (or `timeout` s), calling `tick` often."""
        start = len(self.latencies)
        with self.lock:
            self.recording = True
        deadline = time.monotonic() + timeout
        while len(self.latencies) - start < n and time.monotonic() < deadline:
            if tick is not None:
                tick()
            time.sleep(0.05)
        with self.lock:
            self.recording = False

    def stop(self) -> None:
        time.sleep(0.2)                  # let the last answers arrive
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2.0)
        with self.lock:                  # recorded frames never answered
            self.unmatched += sum(1 for _, rec in self.pending.values() if rec)
            self.pending.clear()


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
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions
    from std_srvs.srv import SetBool

    from steertune_ros.nodes.can_bridge import CanBridge
    from steertune_ros.nodes.controller import Controller

    channel = f"bench_lat_{uuid.uuid4().hex[:8]}"
    context = Context()
    rclpy.init(args=["bench_latency"], context=context,
               signal_handler_options=SignalHandlerOptions.NO)
    info = {"rmw": rclpy.get_rmw_implementation_identifier(), "rearms": 0}
    nodes, executor, thread, harness, test_bus = [], None, None, None, None
    try:
        bridge = CanBridge(context=context, parameter_overrides=[
            Parameter("interface", value="virtual"), Parameter("channel", value=channel),
            Parameter("stamp_source", value="receive")])
        nodes.append(bridge)
        controller = Controller(context=context, parameter_overrides=[
            Parameter("reference_mode", value="topic")])
        nodes.append(controller)
        client_node = rclpy.create_node("bench_latency_client", context=context)
        nodes.append(client_node)
        arm_client = client_node.create_client(SetBool, "/controller/arm")
        executor = SingleThreadedExecutor(context=context)
        for node in nodes:
            executor.add_node(node)

        def spin():
            try:
                executor.spin()
            except ExternalShutdownException:
                pass

        thread = threading.Thread(target=spin, name="executor", daemon=True)
        thread.start()
        test_bus = open_bus("virtual", channel)
        harness = Harness(test_bus, protocol)

        def arm() -> bool:
            if not arm_client.wait_for_service(timeout_sec=5.0):
                raise RuntimeError("/controller/arm not available")
            future = arm_client.call_async(SetBool.Request(data=True))
            deadline = time.monotonic() + 5.0
            while not future.done() and time.monotonic() < deadline:
                time.sleep(0.005)
            return future.done() and future.result().success

        deadline = time.monotonic() + 20.0
        while not arm():                 # needs a fresh angle sample first
            if time.monotonic() > deadline:
                raise RuntimeError("controller refuses to arm")
            time.sleep(0.1)
        if not harness.wait_answered(WARMUP, 30.0):
            raise RuntimeError("no valve frames answer the angle frames")

        def rearm():
            if not controller.armed:
                info["rearms"] += 1
                arm()
        harness.record(n, timeout=n * PERIOD * 3 + 30, tick=rearm)
        info["bridge_counts"] = bridge.counts()
    finally:
        if harness is not None:
            harness.stop()
        if executor is not None:
            executor.shutdown(timeout_sec=2.0)
        if thread is not None:
            thread.join(timeout=5.0)
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        if test_bus is not None:
            test_bus.shutdown()
    return harness, info


def _stats(lat, unmatched=0):
    """Percentiles in ms; `unmatched` extra samples count as infinitely slow."""
    a = np.concatenate([np.asarray(lat, dtype=float) * 1e3, np.full(unmatched, np.inf)])
    # inverted_cdf: an order statistic, no interpolation towards inf
    q = {f"p{p}": float(np.percentile(a, p, method="inverted_cdf")) for p in (50, 90, 99)}
    return {"n": len(lat), **q, "max": float(a.max())}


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
          f"counter: ROS {ros.repeated_labels}, echo {echo1.repeated_labels + echo2.repeated_labels}"
          f"; bad valve frames {ros.bad_frames + echo1.bad_frames + echo2.bad_frames}")
    print(f"bridge counts: {info.get('bridge_counts', {})}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
