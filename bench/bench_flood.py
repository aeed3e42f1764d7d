"""Benchmark valve-frame latency through the CAN bridge and the controller on a flooded bus.

Run from the project root (rclpy needs a private network namespace)::

    tools/netns-exec env PYTHONPATH=. .venv/bin/python bench/bench_flood.py

About 100 s on two cores; ``--samples 6000 --rounds 3`` runs longer and interleaves more,
``--check`` makes the exit status follow the pass criterion.

What it measures: the angle frame -> valve frame latency of bench_latency.py's ROS path
(CanBridge with ``stamp_source`` 'receive' and Controller armed through ``/controller/arm`` in
one rclpy context on one executor thread, the same 100 Hz sensor harness in the same process,
answers matched by the alive counter) while junk frames flood the bus at 0, 2000 and 10000
frames/s. A junk frame has a random standard identifier other than the angle and valve frames'
(both from SteeringProtocol), a random DLC 0-8 and random data; junk is sent at a steady rate,
a burst every millisecond.

The bus is a separate process: python-can's ``virtual`` bus only reaches buses in its own
process, where a flood sender thread would compete for the bridge's GIL and so measure itself.
This script, started with ``--bus-server``, serves python-can-remote's protocol on 127.0.0.1:
the bridge opens it through its ``interface`` ('remote') and ``channel``
(``ws://127.0.0.1:PORT/bridge``) parameters, the sensor harness as ``.../harness`` with a filter
for the valve frame. The bus process forwards each frame to every other connection whose
``can_filters`` (sent by the client when it opens the bus) accept it, as the kernel applies a
socketcan filter, and generates the junk itself; so the bridge's process spends on the junk
only what receiving and discarding the frames that pass its filters takes, and the bus process
costs CPU on the other core but no GIL. Junk is written to the bridge's socket in order with
the angle frames; when the bridge does not drain the socket the writes block (a bus the bridge
cannot keep up with), which shows as a generated rate below the requested one.

The cases run on one rig in rounds of 0, 2000 and 10000 frames/s followed by a final 0
frames/s, so the no-flood baseline is measured before, between and after the flood cases and a
load change shows up as a difference between its segments. Each segment records after a
settle time at its rate; ``--samples`` latencies per rate are split over its segments.

Reading the table: one row per rate (all its segments), then an indented row per segment.
``unm``: recorded angle frames without a valve frame of their counter within 1 s; the p50, p99
and p99.9 columns count them as infinitely slow (order statistics: with 1 % unmatched the p99
is inf), ``max`` is the slowest matched answer. ``p50 x`` and ``p99 x`` are ratios to the
pooled 0 frames/s row. ``arm``: re-arm attempts through the service (the controller was found
disarmed, e.g. after the bridge revoked the arm; repeated until the bridge grants it).
``gen/s``: junk generated per second; ``to bridge/s``: junk per second that passed the bridge's
filters; ``cpu %``: CPU time of this process (bridge, controller, sensor harness) over the
segment's wall time, ``bus %`` the same of the bus process; ``load``: 1-minute load average
at the segment's end.

Pass criterion: at 2000 junk frames/s (more than a loaded 500 kbit/s bus carries) the p99 is
within 1.5x of the baseline p99. The bench prints whether it holds and exits 0 either way, or
with ``--check`` 1 when it does not hold. Not part of the test suite.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import struct
import subprocess
import sys
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

RATES = (0, 2000, 10000)       # junk frames/s, in the order of a round
CRITERION_RATE = 2000
CRITERION_P99_RATIO = 1.5
SETTLE = 2.0                   # s at a new rate before recording (> UNMATCHED_AFTER)
TICK = 0.001                   # s between junk bursts
JUNK_POOL = 4096


# ---------------------------------------------------------------------------------- bus process
def _filter_accepts(filters, arb_id: int, extended: bool) -> bool:
    """python-can's ``can_filters`` semantics (no filters: everything)."""
    if not filters:
        return True
    for f in filters:
        if "extended" in f and f["extended"] is not None and bool(f["extended"]) != extended:
            continue
        mask = int(f["can_mask"])
        if (arb_id & mask) == (int(f["can_id"]) & mask):
            return True
    return False


def _ws_frame(opcode: int, payload: bytes) -> bytes:
    """An unmasked (server -> client) WebSocket frame."""
    n = len(payload)
    if n <= 125:
        head = bytes((0x80 | opcode, n))
    elif n <= 0xFFFF:
        head = bytes((0x80 | opcode, 126)) + struct.pack(">H", n)
    else:
        head = bytes((0x80 | opcode, 127)) + struct.pack(">Q", n)
    return head + payload


class _Closed(Exception):
    pass


class _Connection:
    """One client of the bus process: its socket, its filters and its counters."""

    def __init__(self, name: str, sock, rfile):
        self.name = name
        self.sock = sock
        self.rfile = rfile
        self.filters = []
        self.own = False
        self.lock = threading.Lock()
        self.alive = True
        self.junk_delivered = 0
        self.junk_filtered = 0
        self.forwarded = 0
        self.frames_in = 0
        self.junk_accept = None    # per pool entry, filled by the bus

    def configure(self, config: dict) -> None:
        """Take the client's bus config (``can_filters``, ``receive_own_messages``)."""
        self.filters = config.get("can_filters") or []
        self.own = bool(config.get("receive_own_messages", False))

    def write(self, data: bytes) -> None:
        with self.lock:
            if not self.alive:
                raise _Closed()
            self.sock.sendall(data)

    def read_frame(self):
        """(opcode, payload) of the next client frame (masked)."""
        head = self.rfile.read(2)
        if len(head) < 2:
            raise _Closed()
        opcode, n = head[0] & 0x0F, head[1] & 0x7F
        if n == 126:
            n = struct.unpack(">H", self.rfile.read(2))[0]
        elif n == 127:
            n = struct.unpack(">Q", self.rfile.read(8))[0]
        mask = self.rfile.read(4) if head[1] & 0x80 else b""
        data = self.rfile.read(n)
        if len(data) < n:
            raise _Closed()
        if mask:
            key = (mask * (n // 4 + 1))[:n]
            data = (int.from_bytes(data, "big") ^ int.from_bytes(key, "big")).to_bytes(n, "big")
        return opcode, data


class _Bus:
    """The frames of all connections, plus the junk generator."""

    def __init__(self, exclude, seed: int):
        from can_remote.protocol import BINARY_MSG_STRUCT

        self.head = BINARY_MSG_STRUCT
        rng = random.Random(seed)
        ids = [i for i in range(0x800) if i not in exclude]
        self.pool = []
        for _ in range(JUNK_POOL):
            dlc = rng.randrange(9)
            self.pool.append((rng.choice(ids), dlc, bytes(rng.randrange(256) for _ in range(dlc))))
        self.lock = threading.Lock()
        self.connections = []
        self.rate = 0.0
        self.generated = 0
        self.resyncs = 0           # the generator fell behind by > 50 ms and skipped ahead
        self._origin = (time.perf_counter(), 0)
        threading.Thread(target=self._junk_loop, name="junk", daemon=True).start()

    def add(self, conn: _Connection) -> None:
        conn.junk_accept = [_filter_accepts(conn.filters, arb, False) for arb, _, _ in self.pool]
        with self.lock:
            self.connections.append(conn)

    def remove(self, conn: _Connection) -> None:
        with self.lock:
            if conn in self.connections:
                self.connections.remove(conn)
        with conn.lock:
            conn.alive = False

    def set_rate(self, rate: float) -> None:
        with self.lock:
            self.rate = rate
            self._origin = (time.perf_counter(), self.generated)

    def forward(self, source: _Connection, payload: bytes) -> None:
        """A binary CAN message from `source` to every connection whose filters accept it."""
        _, arb_id, _, flags = self.head.unpack_from(payload, 1)
        frame = _ws_frame(0x2, payload)
        with self.lock:
            targets = [c for c in self.connections if c is not source or c.own]
        for conn in targets:
            if _filter_accepts(conn.filters, arb_id, bool(flags & 0x1)):
                try:
                    conn.write(frame)
                    conn.forwarded += 1
                except (_Closed, OSError):
                    self.remove(conn)

    def _junk_loop(self) -> None:
        head = self.head
        while True:
            time.sleep(TICK)
            with self.lock:
                rate = self.rate
                t0, g0 = self._origin
                targets = list(self.connections)
            if rate <= 0:
                continue
            now = time.perf_counter()
            due = g0 + int((now - t0) * rate) - self.generated
            if due > rate * 0.05:        # paused: do not burst to catch up
                self.resyncs += 1
                with self.lock:
                    self._origin = (now, self.generated)
                continue
            if due <= 0:
                continue
            ts = time.time()
            first = self.generated
            idx = [(first + k) % JUNK_POOL for k in range(due)]
            frames = [_ws_frame(0x2, b"\x01" + head.pack(ts, self.pool[i][0], self.pool[i][1], 0)
                                + self.pool[i][2]) for i in idx]
            self.generated += due
            for conn in targets:
                accept = conn.junk_accept
                chunk = [f for i, f in zip(idx, frames) if accept[i]]
                passed = len(chunk)
                conn.junk_filtered += due - passed
                if not passed:
                    continue
                try:
                    conn.write(b"".join(chunk))   # blocks while the client does not drain it
                    conn.junk_delivered += passed
                except (_Closed, OSError):
                    self.remove(conn)

    def stats(self) -> dict:
        with self.lock:
            conns = list(self.connections)
        return {"generated": self.generated, "resyncs": self.resyncs,
                "cpu": time.process_time(),
                "connections": {c.name: {"junk_delivered": c.junk_delivered,
                                         "junk_filtered": c.junk_filtered,
                                         "forwarded": c.forwarded, "frames_in": c.frames_in,
                                         "filters": c.filters} for c in conns}}


def _handler(bus: _Bus):
    from can_remote.websocket import get_accept_key

    class Handler(BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"
        disable_nagle_algorithm = True

        def log_message(self, *args):
            pass

        def do_GET(self):
            if self.headers.get("Upgrade", "").lower() != "websocket":
                self.send_error(404)
                return
            offered = [p.strip() for p in
                       self.headers.get("Sec-WebSocket-Protocol", "").split(",")]
            if "can.binary+json.v1" not in offered:
                self.send_error(400, "only the can.binary+json.v1 protocol is served")
                return
            self.send_response(101)
            self.send_header("Upgrade", "WebSocket")
            self.send_header("Connection", "Upgrade")
            self.send_header("Sec-WebSocket-Accept",
                             get_accept_key(self.headers["Sec-WebSocket-Key"]))
            self.send_header("Sec-WebSocket-Protocol", "can.binary+json.v1")
            self.end_headers()
            self.wfile.flush()
            self._serve(self.path.strip("/") or "client")

        def _serve(self, name: str) -> None:
            conn = _Connection(name, self.request, self.rfile)
            try:
                opcode, data = conn.read_frame()
                event = json.loads(data.decode()) if opcode == 0x1 else {}
                if event.get("type") != "bus_request":
                    return
                conn.configure(event["payload"]["config"])
                conn.write(_ws_frame(0x1, json.dumps({"type": "bus_response", "payload": {
                    "channel_info": f"bench flood bus /{name}"}}).encode()))
                bus.add(conn)
                while True:
                    opcode, data = conn.read_frame()
                    if opcode == 0x2 and data[:1] == b"\x01":
                        conn.frames_in += 1
                        bus.forward(conn, bytes(data))
                    elif opcode == 0x8:          # close: answer it and end
                        bus.remove(conn)
                        try:
                            self.request.sendall(_ws_frame(0x8, bytes(data[:2])))
                        except OSError:
                            pass
                        return
                    elif opcode == 0x9:
                        conn.write(_ws_frame(0xA, bytes(data)))
            except (_Closed, OSError, ValueError, KeyError):
                pass
            finally:
                bus.remove(conn)
                self.close_connection = True

    return Handler


def bus_server_main(argv) -> int:
    """The bus process: serve on 127.0.0.1, print the port, obey 'rate N' / 'stats' lines on
    stdin until EOF."""
    ap = argparse.ArgumentParser(prog="bench_flood.py --bus-server")
    ap.add_argument("--exclude", default="", help="comma-separated ids junk must not use")
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    exclude = {int(x, 0) for x in a.exclude.split(",") if x}
    bus = _Bus(exclude, a.seed)
    server = ThreadingHTTPServer(("127.0.0.1", 0), _handler(bus))
    server.daemon_threads = True
    threading.Thread(target=server.serve_forever, name="accept", daemon=True).start()
    print(f"port {server.server_address[1]}", flush=True)
    for line in sys.stdin:
        cmd = line.split()
        if cmd[:1] == ["rate"]:
            bus.set_rate(float(cmd[1]))
            print(f"ok {float(cmd[1])}", flush=True)
        elif cmd[:1] == ["stats"]:
            print(json.dumps(bus.stats()), flush=True)
    server.shutdown()
    return 0


class BusProcess:
    """The bus process, seen from the bench."""

    def __init__(self, exclude, seed: int):
        self.proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), "--bus-server",
             "--exclude", ",".join(hex(i) for i in exclude), "--seed", str(seed)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)
        line = self.proc.stdout.readline().split()
        if line[:1] != ["port"]:
            self.close()
            raise RuntimeError("bus process did not start")
        self.port = int(line[1])

    def url(self, name: str) -> str:
        return f"ws://127.0.0.1:{self.port}/{name}"

    def _ask(self, line: str) -> str:
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        return self.proc.stdout.readline()

    def set_rate(self, rate: float) -> None:
        if not self._ask(f"rate {rate}").startswith("ok"):
            raise RuntimeError("bus process does not answer")

    def stats(self) -> dict:
        return json.loads(self._ask("stats"))

    def close(self) -> None:
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        try:
            self.proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self.proc.terminate()
            self.proc.wait(timeout=5.0)


# ------------------------------------------------------------------------------------- bench
def _fmt(v: float, width: int = 8) -> str:
    if math.isnan(v):
        return f"{'-':>{width}}"
    if math.isinf(v):
        return f"{'inf':>{width}}"
    return f"{v:{width}.3f}"


def _ratio(a: float, b: float) -> str:
    if math.isnan(a) or math.isnan(b) or math.isinf(b) or b == 0:
        return f"{'-':>6}"
    if math.isinf(a):
        return f"{'inf':>6}"
    return f"{a / b:6.2f}"


def run(samples: int, rounds: int, seed: int):
    from _latency_rig import PERIOD, RosRig
    from steertune_ros.canbus.bus import open_bus
    from steertune_ros.canbus.protocol import SteeringProtocol

    protocol = SteeringProtocol()
    valve_id = protocol.valve_frame_id
    schedule = [r for _ in range(rounds) for r in RATES] + [0]
    n_segments = {rate: schedule.count(rate) for rate in RATES}
    segments = []
    bus = BusProcess((protocol.angle_frame_id, valve_id), seed)
    try:
        def harness_bus():
            return open_bus("remote", bus.url("harness"), can_filters=[
                {"can_id": valve_id, "can_mask": 0x7FF, "extended": False}])

        with RosRig(protocol, "remote", bus.url("bridge"), harness_bus,
                    name="bench_flood") as rig:
            h = rig.harness
            for index, rate in enumerate(schedule):
                n = samples // n_segments[rate]
                bus.set_rate(rate)
                settle_end = time.monotonic() + SETTLE
                while time.monotonic() < settle_end:
                    rig.rearm()
                    time.sleep(0.05)
                h.expire()                    # the previous segment's frames are settled
                s0, c0, t0 = bus.stats(), time.process_time(), time.monotonic()
                rearms0 = rig.info["rearms"]
                h.record(n, timeout=n * PERIOD * 1.5 + 10, tick=rig.rearm, label=index)
                s1, c1, t1 = bus.stats(), time.process_time(), time.monotonic()
                wall = t1 - t0
                conn0 = s0["connections"].get("bridge", {})
                conn1 = s1["connections"].get("bridge", {})
                segments.append({
                    "index": index, "rate": rate, "wall": wall,
                    "generated": (s1["generated"] - s0["generated"]) / wall,
                    "to_bridge": (conn1.get("junk_delivered", 0)
                                  - conn0.get("junk_delivered", 0)) / wall,
                    "cpu": 100.0 * (c1 - c0) / wall, "load": os.getloadavg()[0],
                    "bus_cpu": 100.0 * (s1["cpu"] - s0["cpu"]) / wall,
                    "rearms": rig.info["rearms"] - rearms0,
                    "resyncs": s1["resyncs"] - s0["resyncs"]})
                print(f"  segment {index + 1}/{len(schedule)}: {rate} junk frames/s, "
                      f"{len(h.by_label.get(index, ()))} samples", file=sys.stderr, flush=True)
            bus.set_rate(0)
            info = dict(rig.info)
            info["bridge_counts"] = rig.bridge.counts()
            info["bus_stats"] = bus.stats()
    finally:
        bus.close()
    for seg in segments:           # after Harness.stop: every recorded frame is settled
        seg["lat"] = h.by_label.get(seg["index"], [])
        seg["unmatched"] = h.unmatched_by_label.get(seg["index"], 0)
    info["repeated_labels"], info["bad_frames"] = h.repeated_labels, h.bad_frames
    return segments, info


def report(segments, info, samples: int, rounds: int) -> bool:
    from _latency_rig import PERIOD, WARMUP, latency_stats

    pct = (50, 99, 99.9)

    def row_stats(segs):
        lat = [x for s in segs for x in s["lat"]]
        unmatched = sum(s["unmatched"] for s in segs)
        st = latency_stats(lat, unmatched, pct)
        st["max"] = max(lat) * 1e3 if lat else math.nan
        st["unmatched"] = unmatched
        st["rearms"] = sum(s["rearms"] for s in segs)
        wall = sum(s["wall"] for s in segs)
        for key in ("generated", "to_bridge", "cpu", "bus_cpu"):
            st[key] = sum(s[key] * s["wall"] for s in segs) / wall if wall else math.nan
        return st

    by_rate = {rate: [s for s in segments if s["rate"] == rate] for rate in RATES}
    pooled = {rate: row_stats(segs) for rate, segs in by_rate.items()}
    base = pooled[0]
    print(f"CAN angle frame -> valve frame latency on a flooded bus, wall clock, sensor at "
          f"{1 / PERIOD:.0f} Hz, {WARMUP} warm-up frames, {SETTLE:.0f} s settle per segment")
    print(f"{rounds} rounds of {'/'.join(str(r) for r in RATES)} junk frames/s, then 0; "
          f"{samples} samples per rate; Python {sys.version.split()[0]}, RMW {info.get('rmw')}, "
          f"{os.cpu_count()} CPUs")
    print(f"load average (1/5/15 min): start {info['load_start']}, end {info['load_end']}")
    print()
    hdr = (f"{'junk frames/s':<16} {'n':>5} {'unm':>4} {'arm':>3} {'gen/s':>6} "
           f"{'to bridge/s':>11} {'cpu %':>5} {'bus %':>5} {'load':>5} {'p50 ms':>8} "
           f"{'p99 ms':>8} {'p99.9 ms':>8} {'max ms':>8} {'p50 x':>6} {'p99 x':>6}")
    print(hdr)
    print("-" * len(hdr))

    def line(name, st, load=""):
        print(f"{name:<16} {st['n']:5d} {st['unmatched']:4d} {st['rearms']:3d} "
              f"{st['generated']:6.0f} {st['to_bridge']:11.0f} {st['cpu']:5.0f} "
              f"{st['bus_cpu']:5.0f} {load:>5} "
              f"{_fmt(st['p50'])} {_fmt(st['p99'])} {_fmt(st['p99.9'])} {_fmt(st['max'])} "
              f"{_ratio(st['p50'], base['p50'])} {_ratio(st['p99'], base['p99'])}")

    for rate in RATES:
        line(f"{rate}" + (" (baseline)" if rate == 0 else ""), pooled[rate])
        for seg in by_rate[rate]:
            line(f"  segment {seg['index'] + 1}", row_stats([seg]), f"{seg['load']:.2f}")
    print()
    r = pooled[CRITERION_RATE]
    head = (f"criterion: p99 at {CRITERION_RATE} junk frames/s within {CRITERION_P99_RATIO}x of "
            f"the baseline p99:")
    if not math.isfinite(base["p99"]) or base["p99"] <= 0:
        holds = False       # >= 1 % of the baseline unmatched: nothing to compare against
        print(f"{head} cannot be judged, the baseline p99 is {base['p99']} -> FAILS")
    else:
        ratio = r["p99"] / base["p99"]
        holds = bool(ratio <= CRITERION_P99_RATIO)
        print(f"{head} {r['p99']:.3f} ms / {base['p99']:.3f} ms = x{ratio:.2f} -> "
              f"{'holds' if holds else 'FAILS'}")
    resyncs = sum(s["resyncs"] for s in segments)
    print(f"re-arm attempts {info['rearms']} (settle times included); valve frames repeating "
          f"an answered counter {info['repeated_labels']}; bad valve frames {info['bad_frames']}; "
          f"junk generator skipped ahead {resyncs} times")
    bridge_conn = info["bus_stats"]["connections"].get("bridge", {})
    print(f"bridge bus filters (as sent to the bus): {bridge_conn.get('filters') or 'none'}")
    print(f"bridge counts: {info.get('bridge_counts', {})}")
    return holds


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--bus-server"]:
        return bus_server_main(argv[1:])
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=2400,
                    help="latency samples per junk rate, split over its segments (default 2400)")
    ap.add_argument("--rounds", type=int, default=2,
                    help="rounds of 0/2000/10000 junk frames/s before the final 0 (default 2)")
    ap.add_argument("--seed", type=int, default=1, help="junk frame seed (default 1)")
    ap.add_argument("--check", action="store_true",
                    help="exit 1 when the 2000 frames/s criterion does not hold")
    a = ap.parse_args(argv)
    if a.rounds < 1:
        ap.error("--rounds must be >= 1")
    if a.samples < 10 * (a.rounds + 1):
        ap.error("--samples must be >= 10 per segment")
    from _latency_rig import load_average

    load_start = load_average()
    segments, info = run(a.samples, a.rounds, a.seed)
    info["load_start"], info["load_end"] = load_start, load_average()
    holds = report(segments, info, a.samples, a.rounds)
    return 1 if a.check and not holds else 0


if __name__ == "__main__":
    sys.exit(main())
