"""Benchmark a full simulated autotune run (ROS nodes, lockstep) against the same pipeline offline.

Run from the project root (rclpy needs a private network namespace)::

    tools/netns-exec env PYTHONPATH=. .venv/bin/python bench/bench_autotune.py

The ROS run is `Autotune(...).run()` with the default simulated vehicle (vehicle, bridge and
recorder in this process, the experiment, controller and tuner nodes in autotune's child
process): ramp, deadband, step, plant fit, tuning, validation sweep, all through the nodes' ROS
interfaces on a python-can virtual bus, the simulator advancing one sample per answered valve
frame. The simulated time covered is the result bag's duration; the lockstep samples are the
bag's ``/steering/angle`` messages (one per simulated sample). Where the run's time goes: the
CPU time of each thread of this process and of autotune's node process (Linux ``/proc``, the
threads named as the nodes name them), per simulated sample.

The baseline is the same work without ROS, CAN or bag: `identify_offline` on the plant of
``config/sim_vehicle.yaml`` (with the tuning search, as the tuner runs it, unless
``--no-search``) plus a closed-loop sine sweep of the same length with
`simulate_closed_loop`. Its sample count is the number of plant steps, counted in a separate
untimed pass. Prints a table; not part of the test suite.
"""

from __future__ import annotations

import argparse
import collections
import math
import os
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from steertune_ros.config_paths import config_file  # noqa: E402
from steertune_ros.core import pipeline  # noqa: E402
from steertune_ros.core.adrc import ErrorAdrc  # noqa: E402
from steertune_ros.core.controller_config import controller_from_parameters  # noqa: E402
from steertune_ros.core.plant import SteeringPlant  # noqa: E402
from steertune_ros.core.reference import SineSweep  # noqa: E402
from steertune_ros.core.simulate import simulate_closed_loop  # noqa: E402
from steertune_ros.core.tuning_search import SearchConfig  # noqa: E402
from steertune_ros.nodes.sim_vehicle import load_plant_config  # noqa: E402

SEED = 0  # the autotune default (--seed 0)


def _load() -> str:
    return "/".join(f"{v:.2f}" for v in os.getloadavg())


# ------------------------------------------------------------------------------------ offline
class _CountingPlant(SteeringPlant):
    """A SteeringPlant that counts its steps (used only in the untimed counting pass)."""

    steps = 0

    def step(self, u):
        type(self).steps += 1
        return super().step(u)


def _sweep_closed_loop(plant_config, report, duration):
    """Run the tuned controller over a validation sweep of `duration` s on a fresh plant."""
    Ts = plant_config.Ts
    # the controller the node builds from the same parameters
    params, comp = controller_from_parameters({**report.controller_parameters(), "Ts": Ts})
    sweep = SineSweep(duration=duration)
    n = int(round(duration / Ts))
    r = sweep(np.arange(n) * Ts)
    plant = SteeringPlant(plant_config)
    plant.reset(seed=SEED)
    res = simulate_closed_loop(plant, ErrorAdrc(params), r, compensator=comp, Ts=Ts)
    return res, sweep.f_ref_max


def offline_once(plant_config, duration, search):
    """Time identify_offline and the sweep once; return the times and the results."""
    t0 = time.perf_counter()
    report = pipeline.identify_offline(plant_config, seed=SEED,
                                       search=SearchConfig() if search else None)
    t1 = time.perf_counter()
    res, f_max = (_sweep_closed_loop(plant_config, report, duration) if duration > 0
                  else (None, None))
    t2 = time.perf_counter()
    return {"t_id": t1 - t0, "t_cl": t2 - t1, "t": t2 - t0, "report": report,
            "sweep_samples": 0 if res is None else len(res.t),
            "metrics": {} if res is None else res.metrics(f_max)}


def offline_samples(plant_config) -> int:
    """Count the plant steps identify_offline takes (untimed)."""
    _CountingPlant.steps = 0
    pipeline.identify_offline(_CountingPlant(plant_config), seed=SEED)
    return _CountingPlant.steps


# ---------------------------------------------------------------------------------------- ROS
class ThreadCpu:
    """CPU seconds of every thread of this process and of its child processes, read from
    ``/proc`` every `period` s while a run lasts (the last reading of a thread counts: the node
    process's threads end with the run). Linux only; elsewhere it reads nothing."""

    def __init__(self, period: float = 0.5):
        self.period = period
        self._tick = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
        self._start = self._read()          # this process's threads before the run
        self._last: dict = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="bench-cpu", daemon=True)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self._last.update(self._read())

    def _run(self) -> None:
        while not self._stop.wait(self.period):
            self._last.update(self._read())

    def _read(self) -> dict:
        """``{(process, tid): (thread name, cpu s)}`` of this process and its descendants."""
        me = os.getpid()
        # this process's threads that the OS knows only by the executable (the main thread,
        # python-can's notifier) by their Python names
        python_names = {t.native_id: t.name.split(" for ")[0] for t in threading.enumerate()}
        out = {}
        for pid, process in [(me, "autotune")] + [(c, "node process") for c in _children(me)]:
            for task in Path(f"/proc/{pid}/task").glob("*"):
                try:
                    name = (task / "comm").read_text().strip()
                    fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
                except OSError:
                    continue            # the thread ended meanwhile
                if pid == me and name == Path(sys.executable).name[:15]:
                    name = python_names.get(int(task.name), "(unnamed)")
                cpu = (int(fields[11]) + int(fields[12])) / self._tick   # utime + stime
                out[(process, pid, task.name)] = (name, cpu)
        return out

    def by_thread(self) -> list:
        """``[(process, thread name, cpu s)]``, largest first; threads of one name summed."""
        total = collections.Counter()
        for key, (name, cpu) in self._last.items():
            before = self._start.get(key, (name, 0.0))[1]
            total[(key[0], name)] += cpu - before
        return [(process, name, cpu) for (process, name), cpu in total.most_common()]


def _children(pid: int) -> list:
    """The processes descended from `pid` (``/proc/*/stat`` parent ids)."""
    parent = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            parent[int(stat.parent.name)] = int(stat.read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
    found, frontier = [], [pid]
    while frontier:
        kids = [p for p, pp in parent.items() if pp in frontier]
        found += kids
        frontier = kids
    return found


def ros_run(duration, search):
    """One in-process autotune run; return wall time, simulated time, samples and the result."""
    from steertune_ros.autotune import Autotune, build_parser
    from steertune_ros.bag.reader import BagReader

    with tempfile.TemporaryDirectory(prefix="bench_autotune_") as tmp:
        args = build_parser().parse_args(["--validation-duration", f"{duration:g}", "--quiet",
                                          "--output-dir", tmp] + ([] if search else
                                                                  ["--no-search"]))
        t0 = time.perf_counter()
        with ThreadCpu() as cpu:
            # the nodes' INFO lines (bag paths of this run's temporary directory) stay out of
            # the output
            result = Autotune(args, ["--ros-args", "--log-level", "warn"]).run()
        wall = time.perf_counter() - t0
        sim, samples = float("nan"), 0
        if result.bag:
            bag = BagReader(result.bag)
            sim = bag.duration * 1e-9
            samples = bag.message_counts.get("/steering/angle", 0)
    return {"wall": wall, "sim": sim, "samples": samples, "result": result,
            "cpu": cpu.by_thread()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="autotune runs (default 3)")
    ap.add_argument("--validation-duration", type=float, default=60.0,
                    help="validation sweep length in s (default 60; 0 skips it)")
    ap.add_argument("--no-search", dest="search", action="store_false",
                    help="tune with the rule alone (autotune --no-search), offline too")
    a = ap.parse_args(argv)
    if a.repeats < 1:
        ap.error("--repeats must be >= 1")
    if not (math.isfinite(a.validation_duration) and a.validation_duration >= 0):
        ap.error("--validation-duration must be finite and >= 0")
    path = config_file("sim_vehicle.yaml")
    if path is None:
        sys.exit("config/sim_vehicle.yaml not found")
    plant_config = load_plant_config(str(path))

    import rclpy
    rmw = rclpy.get_rmw_implementation_identifier()
    load0 = _load()
    # One offline pass before each ROS run (at least 3), so both see the same load drift.
    n_base = max(3, a.repeats)
    bases = [offline_once(plant_config, a.validation_duration, a.search)
             for _ in range(n_base - a.repeats)]
    runs = []
    for i in range(a.repeats):
        bases.append(offline_once(plant_config, a.validation_duration, a.search))
        run = ros_run(a.validation_duration, a.search)
        run["load"] = os.getloadavg()[0]
        runs.append(run)
        if not run["result"].ok:
            print(f"run {i + 1}: autotune failed: {run['result'].reason}", file=sys.stderr)
    load1 = _load()
    base = {k: statistics.median(b[k] for b in bases) for k in ("t_id", "t_cl", "t")}
    base.update(report=bases[-1]["report"], metrics=bases[-1]["metrics"],
                samples=offline_samples(plant_config) + bases[-1]["sweep_samples"])

    print(f"Simulated autotune: default vehicle ({path.name}), seed {SEED}, validation sweep "
          f"{a.validation_duration:g} s, tuning search {'on' if a.search else 'off'}, "
          f"Python {sys.version.split()[0]}, "
          f"RMW {rmw}")
    print(f"load average (1/5/15 min) at start {load0}, at end {load1}, {os.cpu_count()} CPUs")
    print()
    hdr = (f"{'variant':<34} {'ok':>3} {'wall s':>8} {'sim s':>8} {'samples':>8} "
           f"{'samples/wall s':>15} {'sim s/wall s':>13} {'load 1m':>8}")
    print(hdr)
    print("-" * len(hdr))
    for i, r in enumerate(runs):
        print(f"{f'ROS autotune run {i + 1}':<34} {'yes' if r['result'].ok else 'NO':>3} "
              f"{r['wall']:8.2f} {r['sim']:8.2f} {r['samples']:8d} "
              f"{r['samples'] / r['wall']:15.0f} {r['sim'] / r['wall']:13.2f} {r['load']:8.2f}")
    wall = statistics.median(r["wall"] for r in runs)
    sim = statistics.median(r["sim"] for r in runs)
    samples = int(statistics.median(r["samples"] for r in runs))
    print(f"{f'ROS autotune median of {len(runs)}':<34} {'':>3} {wall:8.2f} {sim:8.2f} "
          f"{samples:8d} {samples / wall:15.0f} {sim / wall:13.2f}")
    sim_base = base["samples"] * plant_config.Ts
    print(f"{f'offline baseline median of {n_base}':<34} {'':>3} {base['t']:8.3f} "
          f"{sim_base:8.2f} {base['samples']:8d} {base['samples'] / base['t']:15.0f} "
          f"{sim_base / base['t']:13.1f}")
    print(f"{'  identify_offline' + (' + search' if a.search else ''):<34} {'':>3} "
          f"{base['t_id']:8.3f}")
    print(f"{'  simulate_closed_loop sweep':<34} {'':>3} {base['t_cl']:8.3f}")
    print()
    print(f"ROS / offline: wall time x{wall / base['t']:.0f}, "
          f"per sample x{(wall / samples) / (base['t'] / base['samples']):.0f} "
          f"({wall / samples * 1e6:.0f} us vs {base['t'] / base['samples'] * 1e6:.1f} us "
          "per sample)")

    print()
    per_thread = collections.Counter()
    for r in runs:
        for process, name, seconds in r["cpu"]:
            per_thread[(process, name)] += seconds
    all_samples = sum(r["samples"] for r in runs)
    if per_thread and all_samples:
        print(f"CPU per simulated sample by thread, {len(runs)} run(s); wall "
              f"{sum(r['wall'] for r in runs) / all_samples * 1e6:.0f} us per sample")
        print(f"{'process':<14} {'thread':<16} {'cpu s':>8} {'us/sample':>10}")
        for (process, name), seconds in per_thread.most_common():
            if seconds >= 0.005 * sum(per_thread.values()):
                print(f"{process:<14} {name:<16} {seconds:8.1f} "
                      f"{seconds / all_samples * 1e6:10.0f}")
        total = sum(per_thread.values())
        print(f"{'all threads':<31} {total:8.1f} {total / all_samples * 1e6:10.0f}")

    # Same work? Compare what both derived (the ROS sweep starts where the step test left the
    # plant, the offline one from rest, so the metrics agree only roughly).
    print()
    rep = base["report"]
    s = runs[0]["result"].summary or {}
    v = runs[0]["result"].validation or {}
    p, c = s.get("plant", {}), s.get("controller", {})
    oc = rep.controller_parameters()
    rows = [("K", p.get("K"), rep.plant.K), ("tau [s]", p.get("tau"), rep.plant.tau),
            ("theta [s]", p.get("theta"), rep.plant.theta),
            ("d_pos", s.get("deadband", {}).get("d_pos"), rep.deadband.start.d_pos),
            ("omega_cl [rad/s]", c.get("omega_cl"), oc["omega_cl"]),
            ("input_delay", c.get("input_delay"), oc["input_delay"]),
            ("NRMSE", v.get("nrmse"), base["metrics"].get("nrmse")),
            ("HFR", v.get("hfr"), base["metrics"].get("hfr"))]
    print(f"{'result (run 1 vs offline)':<26} {'ROS':>10} {'offline':>10}")
    for name, x, y in rows:
        fx = "n/a" if x is None else f"{float(x):10.4f}"
        fy = "n/a" if y is None else f"{float(y):10.4f}"
        print(f"{name:<26} {fx:>10} {fy:>10}")
    return 0 if all(r["result"].ok for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
