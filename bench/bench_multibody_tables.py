"""Thesis Tables 3.3, 3.4 and 3.5 on the multibody hydraulic vehicles V0-V8, beside the thesis.

Run from the project root::

    PYTHONPATH=. .venv/bin/python bench/bench_multibody_tables.py

Each vehicle of Table A.3 (``steertune_ros.multibody``: MuJoCo bodies, the package's hydraulic
circuit) is identified at standstill and tuned twice by the same code as the tuner node
(`pipeline.identify_offline`), by the thesis pipeline and by ours, and both tunings run the
thesis's sweep, also on the vehicle with its mass and friction changed.

The two pipelines:

- the thesis pipeline: A-pos deadband, step fit without delay, the Table 3.2 rule, no search
  (the tuner's parameters ``rule: thesis``, ``fit_delay: false``, ``search: false``);
- our default pipeline: the delay fitted too, the delay-aware rule and the robust tuning search
  (the tuner's defaults, what ``autotune`` runs).

Table 3.3 prints what each identified and chose; Table 3.4 the tuned controller on the 200 s
thesis sweep (NRMSE (3.11), HFR (3.12)); Table 3.5 the same controllers on the vehicles with
mass and friction changed by 20 % in the thesis's +-M +-F pattern, with the difference to
nominal. Then V0 with what Chapter 4 found on the real vehicle (``config/vehicles/
v0_chapter4.yaml``: a 0.17 s transport delay and a start/stop hysteresis), where the thesis
rule fails. Last, the wall time of those 200 s closed-loop sweeps and the shares of MuJoCo
and of the hydraulics in one. Sensor noise 0.002 rad throughout (thesis Section 3.6.2),
noise seed 0 for the identification and 1 for the sweeps.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from steertune_ros.config_paths import config_file  # noqa: E402
from steertune_ros.core.adrc import ErrorAdrc  # noqa: E402
from steertune_ros.core.controller_config import controller_from_parameters  # noqa: E402
from steertune_ros.core.metrics import HFR_MAX, validation_misses  # noqa: E402
from steertune_ros.core.pipeline import PipelineError, identify_offline  # noqa: E402
from steertune_ros.core.reference import SineSweep, sine_sweep  # noqa: E402
from steertune_ros.core.simulate import simulate_closed_loop  # noqa: E402
from steertune_ros.core.tuning_search import SearchConfig  # noqa: E402
from steertune_ros.multibody.vehicle import (  # noqa: E402
    TABLE_3_3, TABLE_A3, MultibodyConfig, MultibodyVehicle)
from steertune_ros.nodes.sim_vehicle import load_plant_config  # noqa: E402

NOISE = 0.002
ID_SEED, SWEEP_SEED = 0, 1
DURATION = 200.0

THESIS_TABLE_3_4 = {
    "V0": (0.18985, 0.0034), "V1": (0.18864, 0.0028), "V2": (0.26840, 0.0156),
    "V3": (0.18735, 0.0020), "V4": (0.18777, 0.0023), "V5": (0.18408, 0.0022),
    "V6": (0.18890, 0.0018), "V7": (0.28508, 0.0195), "V8": (0.24213, 0.0081),
}
"""Thesis Table 3.4: (NRMSE, HFR) of the auto-tuned controllers on the 200 s sweep."""

THESIS_TABLE_3_5 = {
    "V0": ("+M+F", 0.24092, 0.0060), "V1": ("-M+F", 0.18198, 0.0027),
    "V2": ("+M-F", 0.26259, 0.0184), "V3": ("-M-F", 0.11671, 0.0029),
    "V4": ("+M-F", 0.18165, 0.0022), "V5": ("-M+F", 0.17673, 0.0021),
    "V6": ("-M-F", 0.11855, 0.0041), "V7": ("+M+F", 0.35626, 0.0223),
    "V8": ("-M-F", 0.14823, 0.0082),
}
"""Thesis Table 3.5: the mismatch pattern of each vehicle and its (NRMSE, HFR)."""

CHAPTER_4 = "vehicles/v0_chapter4.yaml"
"""V0 with the real vehicle's transport delay and start/stop hysteresis (thesis Chapter 4)."""

PIPELINES = {
    "thesis": dict(rule="thesis", fit_delay=False, search=None),
    "ours": dict(rule="delay_aware", fit_delay=True, search=SearchConfig()),
}
"""The two pipelines compared: ``autotune --rule thesis`` and ``autotune``."""


def scale_of(sign: str) -> float:
    return 1.2 if sign == "+" else 0.8


def vehicle(vid, seed: int, **extra) -> MultibodyVehicle:
    """Vehicle `vid` of Table A.3 (or a `MultibodyConfig`) with the noise seed `seed`."""
    base = vid if isinstance(vid, MultibodyConfig) else MultibodyConfig(vehicle=vid,
                                                                        noise_sigma=NOISE)
    return MultibodyVehicle(dataclasses.replace(base, seed=seed, **extra))


def identify(vid, pipeline: str, **extra):
    """The pipeline's `TuningReport` on the vehicle, or the reason it refused."""
    try:
        return identify_offline(vehicle(vid, ID_SEED, **extra), seed=ID_SEED,
                                **PIPELINES[pipeline])
    except PipelineError as exc:
        return str(exc)


SWEEP_WALLS: list = []
"""Wall time of each closed-loop sweep run [s] (the speed section)."""


def sweep(vid, report, r, **extra) -> dict:
    """NRMSE, HFR and saturation of the report's controller on the vehicle over the sweep."""
    params, comp = controller_from_parameters(report.controller_parameters())
    plant, controller = vehicle(vid, SWEEP_SEED, **extra), ErrorAdrc(params)
    t0 = time.perf_counter()
    res = simulate_closed_loop(plant, controller, r, compensator=comp)
    SWEEP_WALLS.append(time.perf_counter() - t0)
    return res.metrics(SineSweep().f_ref_max)


def mark(hfr: float) -> str:
    return "*" if hfr > HFR_MAX else " "


def hr(char="-"):
    print(char * 100)


def table_3_3(vids, reports) -> None:
    hr("=")
    print("Table 3.3: identification and tuning at standstill (thesis beside ours)")
    hr("=")
    print(f"{'ID':3s} {'':9s} {'d^':>7s} {'K^':>7s} {'tau^':>7s} {'theta^':>7s} "
          f"{'N':>2s} {'b0':>7s} {'w_CL':>6s} {'k':>4s} {'n':>3s}  errors vs thesis (d, K, tau)")
    for vid in vids:
        d, K, tau, N, b0, w = TABLE_3_3[vid]
        print(f"{vid:3s} {'Table 3.3':9s} {d:7.4f} {K:7.4f} {tau:7.4f} {'':>7s} {N:2d} "
              f"{b0:7.4f} {w:6.3f} {5:4d}")
        for name in PIPELINES:
            rep = reports[vid][name]
            if isinstance(rep, str):
                print(f"{'':3s} {name:9s} refused: {rep}")
                continue
            c = rep.controller_parameters()
            dd = (rep.deadband.start.d_pos + rep.deadband.start.d_neg) / 2.0
            p = rep.plant
            errors = (f"{100 * (dd / d - 1):+5.1f} % {100 * (p.K / K - 1):+5.1f} % "
                      f"{100 * (p.tau / tau - 1):+6.1f} %")
            print(f"{'':3s} {name:9s} {dd:7.4f} {p.K:7.4f} {p.tau:7.4f} {p.theta:7.4f} "
                  f"{c['order']:2d} {c['b0']:7.4f} {c['omega_cl']:6.3f} {c['k_eso']:4g} "
                  f"{c['input_delay']:3d}  {errors}")
    print("Table 3.3: the thesis's values; thesis: the thesis pipeline on this model; ours: our "
          "default pipeline. d^: mean of the two sides' start half-widths [V_max]; theta^: the "
          "fitted transport delay [s] (the thesis fits none); n: ESO input delay [samples]")


def table_3_4(vids, results) -> None:
    hr("=")
    print(f"Table 3.4: tuned controllers on the {DURATION:g} s sweep (NRMSE, HFR; * HFR > "
          f"{HFR_MAX})")
    hr("=")
    print(f"{'ID':3s} {'thesis NRMSE':>12s} {'HFR':>7s} | {'thesis rule':>11s} {'HFR':>8s} | "
          f"{'ours':>7s} {'HFR':>8s}")
    for vid in vids:
        nr, hf = THESIS_TABLE_3_4[vid]
        cells = []
        for name in PIPELINES:
            m = results[vid][name]
            cells.append("refused" if m is None else
                         f"{m['nrmse']:7.4f} {m['hfr']:7.4f}{mark(m['hfr'])}")
        print(f"{vid:3s} {nr:12.5f} {hf:7.4f} | {cells[0]:>20s} | {cells[1]:>16s}")


def table_3_5(vids, results, mismatched) -> None:
    hr("=")
    print("Table 3.5: the same controllers, mass and friction +-20 % (difference to nominal)")
    hr("=")
    print(f"{'ID':3s} {'pattern':7s} {'thesis NRMSE':>21s} {'HFR':>16s} | "
          f"{'thesis rule':>21s} | {'ours':>21s}")
    for vid in vids:
        pattern, nr, hf = THESIS_TABLE_3_5[vid]
        nr0, hf0 = THESIS_TABLE_3_4[vid]
        cells = []
        for name in PIPELINES:
            m, m0 = mismatched[vid][name], results[vid][name]
            cells.append("refused" if m is None else
                         f"{m['nrmse']:7.4f} ({m['nrmse'] - m0['nrmse']:+8.5f}){mark(m['hfr'])}")
        print(f"{vid:3s} {pattern:7s} {nr:8.5f} ({nr - nr0:+8.5f}) {hf:6.4f} ({hf - hf0:+7.4f}) | "
              f"{cells[0]:>21s} | {cells[1]:>21s}")


def chapter_4(r) -> None:
    config = load_plant_config(str(config_file(CHAPTER_4)))
    hr("=")
    print(f"config/{CHAPTER_4}: V0 with Chapter 4's transport delay ({config.delay:g} s) and "
          f"start/stop hysteresis (solenoid start {config.solenoid_start:g}, stop "
          f"{config.solenoid_stop:g} of V_max)")
    hr("=")
    for name in PIPELINES:
        rep = identify(config, name)
        if isinstance(rep, str):
            print(f"{name:8s} refused: {rep}")
            continue
        c = rep.controller_parameters()
        m = sweep(config, rep, r)
        ok = not validation_misses({"hfr": m["hfr"], "saturation": m["saturation_fraction"]})
        print(f"{name:8s} d^ {c['deadband_pos']:.4f}/{c['deadband_neg']:.4f} stop "
              f"{c['deadband_stop_pos']:.4f}/{c['deadband_stop_neg']:.4f} K^ {rep.plant.K:.4f} "
              f"tau^ {rep.plant.tau:.4f} theta^ {rep.plant.theta:.4f} N {c['order']} b0 "
              f"{c['b0']:.4f} w_CL {c['omega_cl']:.3f} n {c['input_delay']}: NRMSE "
              f"{m['nrmse']:.4f} HFR {m['hfr']:.4f} saturated {100 * m['saturation_fraction']:.1f}"
              f" % -> {'ok' if ok else 'FAILS (HFR <= 0.01 and < 2 % saturated)'}")


def speed(r) -> None:
    hr("=")
    print(f"Speed: the {len(SWEEP_WALLS)} closed-loop {DURATION:g} s sweeps above, and where "
          "the time goes")
    hr("=")
    steps = r.size * MultibodyConfig().substeps
    walls = np.array(SWEEP_WALLS)
    print(f"{r.size} samples, {steps} physics steps of 1 ms per sweep: wall median "
          f"{np.median(walls):.2f} s ({walls.min():.2f}-{walls.max():.2f} s), "
          f"{np.median(walls) / steps * 1e6:.1f} us per physics step")
    v = vehicle("V0", SWEEP_SEED)
    spent = {"mechanics": 0.0, "hydraulics": 0.0}

    def timed(name, fn):
        def call(*args):
            t0 = time.perf_counter()
            out = fn(*args)
            spent[name] += time.perf_counter() - t0
            return out
        return call

    v.mechanics.step = timed("mechanics", v.mechanics.step)
    v.hydraulics.step = timed("hydraulics", v.hydraulics.step)
    u = 0.6 * np.sin(2 * np.pi * 0.2 * np.arange(r.size) * 0.01)
    t0 = time.perf_counter()
    v.simulate(u)
    total = time.perf_counter() - t0
    print(f"shares (V0 open loop under a 0.6 V_max sine at 0.2 Hz, each step timed: "
          f"{total:.2f} s): MuJoCo and friction {100 * spent['mechanics'] / total:.0f} %, "
          f"hydraulics {100 * spent['hydraulics'] / total:.0f} %, the rest (delay line, "
          f"solenoid, reading the cylinders) {100 * (1 - sum(spent.values()) / total):.0f} %")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", nargs="+", default=list(TABLE_A3), choices=list(TABLE_A3))
    args = ap.parse_args(argv)
    t_start = time.perf_counter()
    _, r = sine_sweep(0.01, duration=DURATION)
    reports, results, mismatched = {}, {}, {}
    for vid in args.vehicles:
        pattern = THESIS_TABLE_3_5[vid][0]
        mismatch = dict(mass=scale_of(pattern[0]), friction=scale_of(pattern[2]))
        reports[vid], results[vid], mismatched[vid] = {}, {}, {}
        for name in PIPELINES:
            rep = reports[vid][name] = identify(vid, name)
            ok = not isinstance(rep, str)
            results[vid][name] = sweep(vid, rep, r) if ok else None
            mismatched[vid][name] = sweep(vid, rep, r, **mismatch) if ok else None
        print(f"{vid} done ({time.perf_counter() - t_start:.0f} s)", flush=True)
    table_3_3(args.vehicles, reports)
    table_3_4(args.vehicles, results)
    table_3_5(args.vehicles, results, mismatched)
    chapter_4(r)
    speed(r)
    print(f"total {time.perf_counter() - t_start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
