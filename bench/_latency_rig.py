"""Shared machinery of the CAN latency benches (bench_latency.py, bench_flood.py); not a bench.

- `Harness` plays the 100 Hz angle sensor on a python-can bus and times each angle frame's
  valve answer (matched by the alive counter).
- `RosRig` runs CanBridge (``stamp_source`` 'receive', on the bus its ``interface`` and
  ``channel`` parameters name) and Controller (``reference_mode`` 'topic', armed through
  ``/controller/arm``) in one private rclpy context, spun by one SingleThreadedExecutor in a
  thread, with a Harness on a test-side bus.
- `latency_stats` turns recorded latencies into order-statistic percentiles.

The name does not match ``bench_*.py``, so ``make bench`` does not run this file.
"""

from __future__ import annotations

import math
import os
import sys
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from steertune_ros.canbus.protocol import ProtocolError, SteeringProtocol  # noqa: E402

__all__ = ["PERIOD", "UNMATCHED_AFTER", "WARMUP", "Harness", "RosRig", "latency_stats",
           "load_average"]

PERIOD = 0.01          # 100 Hz sensor
WARMUP = 200           # frames discarded after each phase starts answering
UNMATCHED_AFTER = 1.0  # s without an answer: the frame counts as unmatched


def load_average() -> str:
    """The 1/5/15 min load averages as 'a/b/c'."""
    return "/".join(f"{v:.2f}" for v in os.getloadavg())


class Harness:
    """Play the sensor at 100 Hz on `bus` and time each frame's valve answer.

    Frames sent while `record` runs carry its `label`; `latencies` and `unmatched` hold all
    recorded frames, `by_label` and `unmatched_by_label` the same per label.
    """

    def __init__(self, bus, protocol: SteeringProtocol):
        self.bus = bus
        self.protocol = protocol
        self.lock = threading.Lock()
        self.pending = {}          # counter -> (t_send, label or None when not recording)
        self.latencies = []
        self.unmatched = 0
        self.by_label = {}
        self.unmatched_by_label = {}
        self.bad_frames = 0
        self.repeated_labels = 0   # valve frames whose counter was already answered
        self.answered = 0          # answered frames, recording or not
        self._label = None
        self._stop = threading.Event()
        self._k = 0
        self._threads = [threading.Thread(target=self._send_loop, name="sensor", daemon=True),
                         threading.Thread(target=self._recv_loop, name="valve-rx", daemon=True)]
        for t in self._threads:
            t.start()

    def _count_unmatched(self, label) -> None:
        """Under the lock."""
        self.unmatched += 1
        self.unmatched_by_label[label] = self.unmatched_by_label.get(label, 0) + 1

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
                if old is not None and old[1] is not None:
                    self._count_unmatched(old[1])   # its counter came round again unanswered
                label = self._label
                t_send = time.perf_counter()
                self.pending[counter] = (t_send, label)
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
                t_send, label = entry
                if t - t_send > UNMATCHED_AFTER:
                    if label is not None:
                        self._count_unmatched(label)
                    continue
                self.answered += 1
                if label is not None:
                    self.latencies.append(t - t_send)
                    self.by_label.setdefault(label, []).append(t - t_send)

    def wait_answered(self, n: int, timeout: float) -> bool:
        """Wait until `n` frames have been answered in total."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.answered >= n:
                return True
            time.sleep(0.02)
        return False

    def record(self, n: int, timeout: float, tick=None, label=True) -> None:
        """Record until `n` latencies under `label` are collected (or `timeout` s), calling
        `tick` often."""
        start = len(self.by_label.get(label, ()))
        with self.lock:
            self._label = label
        deadline = time.monotonic() + timeout
        while len(self.by_label.get(label, ())) - start < n and time.monotonic() < deadline:
            if tick is not None:
                tick()
            time.sleep(0.05)
        with self.lock:
            self._label = None

    def expire(self) -> None:
        """Count recorded frames unanswered for `UNMATCHED_AFTER` s as unmatched now (a late
        answer to them is then ignored)."""
        now = time.perf_counter()
        with self.lock:
            for counter, (t_send, label) in list(self.pending.items()):
                if label is not None and now - t_send > UNMATCHED_AFTER:
                    self._count_unmatched(label)
                    self.pending[counter] = (t_send, None)

    def stop(self) -> None:
        time.sleep(0.2)                  # let the last answers arrive
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2.0)
        with self.lock:                  # recorded frames never answered
            for _, label in self.pending.values():
                if label is not None:
                    self._count_unmatched(label)
            self.pending.clear()


class RosRig:
    """CanBridge + Controller on one executor thread, armed via the service; a Harness on
    the bus that `open_test_bus()` returns.

    Use as a context manager; `rearm` is the `tick` for `Harness.record` (it re-arms a
    disarmed controller through the service and counts it in ``info['rearms']``).
    """

    def __init__(self, protocol: SteeringProtocol, interface: str, channel: str, open_test_bus,
                 name: str = "bench_latency"):
        self.protocol = protocol
        self.interface = interface
        self.channel = channel
        self.open_test_bus = open_test_bus
        self.name = name
        self.info = {"rearms": 0}
        self.harness = None
        self.bridge = None
        self.controller = None
        self._context = None
        self._nodes = []
        self._executor = None
        self._thread = None
        self._test_bus = None
        self._arm_client = None

    def __enter__(self):
        try:
            self.start()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc):
        self.close()

    def start(self) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from rclpy.signals import SignalHandlerOptions
        from std_srvs.srv import SetBool

        from steertune_ros.nodes.can_bridge import CanBridge
        from steertune_ros.nodes.controller import Controller

        self._SetBool = SetBool
        self._context = context = Context()
        rclpy.init(args=[self.name], context=context,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.info["rmw"] = rclpy.get_rmw_implementation_identifier()
        self.bridge = CanBridge(context=context, parameter_overrides=[
            Parameter("interface", value=self.interface),
            Parameter("channel", value=self.channel),
            Parameter("stamp_source", value="receive")])
        self._nodes.append(self.bridge)
        self.controller = Controller(context=context, parameter_overrides=[
            Parameter("reference_mode", value="topic")])
        self._nodes.append(self.controller)
        client_node = rclpy.create_node(f"{self.name}_client", context=context)
        self._nodes.append(client_node)
        self._arm_client = client_node.create_client(SetBool, "/controller/arm")
        self._executor = executor = SingleThreadedExecutor(context=context)
        for node in self._nodes:
            executor.add_node(node)

        def spin():
            try:
                executor.spin()
            except ExternalShutdownException:
                pass

        self._thread = threading.Thread(target=spin, name="executor", daemon=True)
        self._thread.start()
        self._test_bus = self.open_test_bus()
        self.harness = Harness(self._test_bus, self.protocol)
        deadline = time.monotonic() + 20.0
        while not self.arm():            # needs a fresh angle sample first
            if time.monotonic() > deadline:
                raise RuntimeError("controller refuses to arm")
            time.sleep(0.1)
        if not self.harness.wait_answered(WARMUP, 30.0):
            raise RuntimeError("no valve frames answer the angle frames")

    def arm(self) -> bool:
        """Ask /controller/arm to arm; True when it says it did."""
        if not self._arm_client.wait_for_service(timeout_sec=5.0):
            raise RuntimeError("/controller/arm not available")
        future = self._arm_client.call_async(self._SetBool.Request(data=True))
        deadline = time.monotonic() + 5.0
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.005)
        return future.done() and future.result().success

    def rearm(self) -> None:
        if not self.controller.armed:
            self.info["rearms"] += 1
            self.arm()

    def close(self) -> None:
        import rclpy

        if self.harness is not None:
            self.harness.stop()
        if self._executor is not None:
            self._executor.shutdown(timeout_sec=2.0)
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        for node in reversed(self._nodes):
            node.destroy_node()
        self._nodes = []
        if self._context is not None:
            rclpy.try_shutdown(context=self._context)
            self._context = None
        if self._test_bus is not None:
            self._test_bus.shutdown()
            self._test_bus = None


def latency_stats(lat, unmatched: int = 0, percentiles=(50, 90, 99)) -> dict:
    """Percentiles (keys ``p50`` ...) and ``max`` in ms; `unmatched` extra samples count as
    infinitely slow. ``n`` is the number of latencies."""
    a = np.concatenate([np.asarray(lat, dtype=float) * 1e3, np.full(unmatched, np.inf)])
    if a.size == 0:
        return {"n": 0, **{f"p{p:g}": math.nan for p in percentiles}, "max": math.nan}
    # inverted_cdf: an order statistic, no interpolation towards inf
    q = {f"p{p:g}": float(np.percentile(a, p, method="inverted_cdf")) for p in percentiles}
    return {"n": len(lat), **q, "max": float(a.max())}
