"""Benchmark replay speed as a multiple of real time, for every golden bag in test/data.

Per bag: the tuner-only replay (``replay --mode tuner``: the recorded experiment data to a real
tuner node, its result compared with the recorded one), timed from building the nodes to the
verdict, median of ``--repeat`` runs, goal >= 100x real time; as baseline, in the same run, the
same fits and the rule's tuning called directly on the core (no ROS and no tuning search, which
the replayed tuner runs where the bag records ``search: true``), median of as many runs; with
``--can``, the full CAN replay (``replay --mode can``: frames -> bridge -> experiments -> tuner
in lockstep), once per bag. "Real time" is the recorded span from the first experiment's start
to the last experiment sample (tuner-only and baseline) or the span of the frames played (CAN).

Run from the project root (rclpy needs a private network namespace)::

    tools/netns-exec env PYTHONPATH=. .venv/bin/python bench/bench_replay.py [--can]

Prints a table; not part of the test suite.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from steertune_ros.core.experiments import records_from_array  # noqa: E402
from steertune_ros.core.pipeline import (deadband_from_ramp, identify_standstill,  # noqa: E402
                                         tune)
from steertune_ros.replay.recording import load_recording  # noqa: E402
from steertune_ros.replay.replay import replay_recording  # noqa: E402


def _offline(rec) -> float:
    """The tuner's work on the core alone; returns seconds."""
    p = rec.tuner_parameters
    Ts = float(p.get("Ts", 0.01))
    t0 = time.perf_counter()
    ramp = records_from_array(rec.experiment("ramp_experiment").data)
    step = records_from_array(rec.experiment("step_experiment").data)
    deadband, plant = identify_standstill(ramp, step, fit_delay=bool(p.get("fit_delay", True)),
                                          Ts=Ts, deadband=deadband_from_ramp(ramp))
    tune(deadband, plant, rule=p.get("rule", "delay_aware"), g=float(p.get("g", 0.1)), Ts=Ts)
    return time.perf_counter() - t0


@contextlib.contextmanager
def _node_logs_held(held: list):
    """The nodes' log lines (written by rcutils to file descriptor 2) go to `held` instead of
    into the table; the caller prints them where a replay fails."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            held.append(sink.read().decode(errors="replace"))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--can", action="store_true", help="also time the full CAN replay")
    args = parser.parse_args(argv)
    bags = sorted({p.parent for p in (ROOT / "test" / "data").rglob("metadata.yaml")})
    print(f"load average {'/'.join(f'{v:.2f}' for v in os.getloadavg())}, "
          f"{args.repeat} runs per bag, medians")
    print(f"{'bag':20s} {'recorded':>9s} {'tuner replay':>13s} {'x real':>8s} "
          f"{'core only':>10s} {'x real':>8s} {'replay/core':>11s}" +
          (f" {'CAN replay':>11s} {'x real':>7s}" if args.can else ""))
    worst = float("inf")
    for bag in bags:
        rec = load_recording(bag)
        span = rec.experiment_span
        walls = []
        for _ in range(args.repeat):
            result = replay_recording(rec, mode="tuner")
            if not result.ok:
                print(f"{bag.name}: replay failed: {result.reason}")
                return 1
            walls.append(result.wall_seconds)
        core = [_offline(rec) for _ in range(args.repeat)]
        wall, base = statistics.median(walls), statistics.median(core)
        worst = min(worst, span / wall)
        line = (f"{bag.name:20s} {span:8.1f}s {wall:12.3f}s {span / wall:7.0f}x "
                f"{base:9.3f}s {span / base:7.0f}x {wall / base:10.1f}x")
        if args.can:
            logs = []
            with _node_logs_held(logs):
                result = replay_recording(rec, mode="can")
            if not result.ok:
                print(f"{bag.name}: CAN replay failed: {result.reason}\n{logs[0]}")
                return 1
            speed = result.recorded_seconds / result.wall_seconds
            line += f" {result.wall_seconds:10.1f}s {speed:6.1f}x"
        print(line)
    print(f"slowest tuner-only replay: {worst:.0f}x real time (goal >= 100x: "
          f"{'met' if worst >= 100 else 'NOT met'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
