"""Identification robustness over a randomised plant family (the vehicles nobody has seen).

Run: ``python bench/bench_identification_robustness.py [--plants 200] [--seeds 5]
[--nrmse-runs 40] [--jobs 2]``. Prints tables; not part of the test suite.

Every (plant, seed) runs the standstill pipeline exactly as the tuner does
(`pipeline.identify_standstill_offline` and `tune` with the default experiments and rule):
ramp, steps, identification, tuning (with the search where the NRMSE is measured or the plant's
delay/lag split is unresolved, which only the search tunes). The plant family is drawn from a
fixed seed:

========================  ====================================================
K                         0.05-0.5 rad/s, log-uniform
tau                       0.02-1.5 s, log-uniform
delay                     0-0.3 s, uniform
start half-widths         0.05-0.7 of V_max, the other side up to 2:1 from it
stop / start              1 (no hysteresis) on half the plants, else 0.5-1
K_neg / K                 1/1.5-1.5, log-uniform
sensor noise sigma        0.0005-0.01 rad, log-uniform
========================  ====================================================

It prints the success rate, the reasons of every failure, the error percentiles of K (per
side), tau, theta and each half-width against the truth, the runs with the largest errors,
what the experiments can tell (the fits' own standard errors, how often the delay could not be
separated from the lag, how often and how long the square wave ran, and what the runs short of
a 2.5 % standard error of tau had),
how often hysteresis was reported on plants without one, and, for the first ``--nrmse-runs``
successful runs, the cost of the identification error: the tuning the search chose on the
identified plant and the one the same search chooses on the true plant, both validated on the
true plant (the mean NRMSE over the thesis sweep on `VALIDATION_NOISE_DRAWS` noise realisations).
"""

from __future__ import annotations

import argparse
import collections
import math
import multiprocessing
import re
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from steertune_ros.core.controller_config import tunings_of  # noqa: E402
from steertune_ros.core.deadband import Deadband  # noqa: E402
from steertune_ros.core.pipeline import (DeadbandResult, PipelineError,  # noqa: E402
                                         PlantResult, TuningReport,
                                         identify_standstill_offline, significant_delay,
                                         tune)
from steertune_ros.core.plant import PlantConfig  # noqa: E402
from steertune_ros.core.reference import sine_sweep  # noqa: E402
from steertune_ros.core.simulate import batch_closed_loop  # noqa: E402
from steertune_ros.core.tuning_search import SearchConfig  # noqa: E402

FAMILY_SEED = 20261217
WORST_SHOWN = 3   # runs listed per error, largest first
TS = 0.01
TAU_SE_GOAL = 0.025   # a standard error of 2.5 %: about 5 % at two of them (the p95 goal)
VALIDATION_NOISE_DRAWS = 8   # noise realisations each tuning is validated on


def draw_family(n: int, seed: int = FAMILY_SEED) -> list:
    """Return `n` plants drawn from the family of the module docstring (noise seed 0)."""
    rng = np.random.default_rng(seed)

    def log_uniform(lo, hi):
        return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))

    plants = []
    for _ in range(n):
        K = log_uniform(0.05, 0.5)
        tau = log_uniform(0.02, 1.5)
        delay = float(rng.uniform(0.0, 0.3))
        d_pos = float(rng.uniform(0.05, 0.7))
        d_neg = float(np.clip(d_pos * log_uniform(0.5, 2.0), 0.05, 0.7))
        if rng.uniform() < 0.5:
            stop = {}
        else:
            ratio = float(rng.uniform(0.5, 1.0))
            stop = {"d_stop_pos": d_pos * ratio, "d_stop_neg": d_neg * ratio}
        K_neg = K * log_uniform(1 / 1.5, 1.5)
        sigma = log_uniform(0.0005, 0.01)
        plants.append(PlantConfig(K=K, K_neg=K_neg, tau=tau, delay=delay, d_pos=d_pos,
                                  d_neg=d_neg, noise_sigma=sigma, Ts=TS, **stop))
    return plants


def evaluate(report: TuningReport, plant: PlantConfig, reference, seed: int) -> dict:
    """NRMSE, HFR and saturation of the controller of `report` on the true `plant`, each the
    mean over `VALIDATION_NOISE_DRAWS` noise realisations (seeds from `seed` on): on a plant
    with a deep hysteresis one realisation can move the NRMSE by a third."""
    plants = [replace(plant, seed=seed + k) for k in range(VALIDATION_NOISE_DRAWS)]
    out = batch_closed_loop(plants, tunings_of(report.controller_parameters()), reference)
    return {k: float(np.mean(v)) for k, v in out.items()}


def true_plant_tuning(plant: PlantConfig, search: SearchConfig) -> TuningReport:
    """The tuner's `tune` (rule and search) on the true plant: a perfect identification."""
    exact = 1e-9
    deadband = DeadbandResult(Deadband(plant.d_pos, plant.d_neg, 1.0),
                              Deadband(plant.stop_pos, plant.stop_neg, 1.0),
                              se={k: exact for k in ("start_pos", "start_neg", "stop_pos",
                                                     "stop_neg")})
    k_neg = plant.K_neg if plant.K_neg is not None else plant.K
    K = 0.5 * (plant.K + k_neg)
    result = PlantResult(K, plant.tau, plant.delay, exact, exact, exact,
                         side_gains={"pos": (plant.K, exact), "neg": (k_neg, exact)})
    return tune(deadband, result, search=search, noise_sigma=plant.noise_sigma, Ts=plant.Ts)


def run(job):
    """One (plant, seed): identification errors, or the failure reason."""
    index, plant, seed, with_nrmse = job
    t0 = time.perf_counter()
    try:
        db, pl = identify_standstill_offline(plant, seed=seed)
        # The tuner runs the search; here it runs where its result is measured, and where the
        # plant needs it (an unresolved delay/lag split is only tuned by the search).
        search = SearchConfig() if with_nrmse or not pl.split_resolved else None
        report = tune(db, pl, search=search, Ts=plant.Ts)
    except PipelineError as exc:
        return {"index": index, "seed": seed, "ok": False, "reason": str(exc),
                "wall": time.perf_counter() - t0}
    k_side = {side: k for side, (k, _) in pl.K_by_side.items()}
    out = {"index": index, "seed": seed, "ok": True, "wall": time.perf_counter() - t0,
           "tau": pl.tau / plant.tau - 1.0,
           "theta": significant_delay(pl, TS) - plant.delay,
           "d_pos": db.start.d_pos - plant.d_pos, "d_neg": db.start.d_neg - plant.d_neg,
           "tau_z": z_score(pl.tau - plant.tau, pl.tau_se),
           "theta_z": z_score(pl.theta - plant.delay, pl.theta_se),
           "split_resolved": pl.split_resolved,
           "tau_rse": pl.tau_se / plant.tau, "theta_se": pl.theta_se,
           "repeats": min(sum(1 for key in pl.fits if key.split("_")[0] == side)
                          for side in ("pos", "neg")),
           "wave": wave_seconds(pl.notes),
           "hyst_true": plant.d_stop_pos is not None, "hyst_found": db.hysteresis,
           "warnings": list(report.warnings)}
    if len(k_side) == 2:
        out["K_neg"] = k_side["neg"] / plant.K_neg - 1.0
        out["K_pos"] = k_side["pos"] / plant.K - 1.0
    if db.hysteresis and plant.d_stop_pos is not None:
        out["stop_pos"] = db.stop.d_pos - plant.stop_pos
        out["stop_neg"] = db.stop.d_neg - plant.stop_neg
    if with_nrmse:
        _, reference = sine_sweep(TS, duration=200.0)
        draws = 1000 + VALIDATION_NOISE_DRAWS * seed
        ident = evaluate(report, plant, reference, seed=draws)
        best = evaluate(true_plant_tuning(plant, SearchConfig()), plant, reference, seed=draws)
        out.update(nrmse_ident=ident["nrmse"], nrmse_true=best["nrmse"],
                   hfr_ident=ident["hfr"], sat_ident=ident["saturation"])
    return out


def wave_seconds(notes) -> float:
    """Length [s] of the square wave fitted with the steps, from the plant's note of it (0:
    none was fitted)."""
    for note in notes:
        found = re.match(r"the square wave \((\d+) s", note)
        if found:
            return float(found.group(1))
    return 0.0


def information(ok: list) -> None:
    """Print what the experiments can tell: the fits' own standard errors (the linearised
    Cramér-Rao bound at the fit, which the errors above follow), how often the square wave
    was fitted with the steps, and what the runs short of `TAU_SE_GOAL` had."""
    fitted = [r for r in ok if math.isfinite(r["theta_se"])]
    lag_only = [r for r in ok if not math.isfinite(r["theta_se"])]
    print(f"\nthe fits' own standard errors (p50 / p95 / max): tau SE / tau [%] "
          f"{percentiles([r['tau_rse'] for r in ok], 100)}; theta SE [ms] "
          f"{percentiles([r['theta_se'] for r in fitted], 1000)} where the delay was fitted")
    print(f"lag-only fits (delay and lag not separable, the delay taken into the lag) on "
          f"{len(lag_only)} of {len(ok)} runs: tau [%] "
          f"{percentiles([r['tau'] for r in lag_only], 100)}")
    waved = [r["wave"] for r in ok if r["wave"] > 0]
    print(f"square wave fitted with the steps on {len(waved)} of {len(ok)} runs, for "
          f"{percentiles(waved)} s (p50 / p95 / max)")
    short = [r for r in ok if r["tau_rse"] > TAU_SE_GOAL]
    print(f"own tau SE above {100 * TAU_SE_GOAL:g} % (no estimator on these records reaches a "
          f"tau error p95 of {200 * TAU_SE_GOAL:g} % there) on {len(short)} of {len(ok)} runs; "
          f"their steps per direction {percentiles([r['repeats'] for r in short])}, square "
          f"wave {percentiles([r['wave'] for r in short])} s")


def z_score(error: float, se: float) -> float:
    """`error` in units of its standard error `se` (NaN without one)."""
    return error / se if math.isfinite(se) and se > 0 else math.nan


def percentiles(values, scale=1.0):
    a = np.abs(np.asarray(values, float)) * scale
    if a.size == 0:
        return "n/a"
    return " / ".join(f"{np.percentile(a, q):.4g}" for q in (50, 95, 100))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plants", type=int, default=200)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--nrmse-runs", type=int, default=40,
                    help="successful runs (first seed of each plant) also tuned by search")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--first", type=int, default=0, help="first plant index (for reruns)")
    args = ap.parse_args(argv)
    plants = draw_family(args.first + args.plants)[args.first:]
    jobs = [(args.first + i, p, s, i < args.nrmse_runs and s == 0)
            for i, p in enumerate(plants) for s in range(args.seeds)]
    t0 = time.perf_counter()
    results = []
    with multiprocessing.get_context("fork").Pool(args.jobs) as pool:
        for r in pool.imap(run, jobs, chunksize=1):
            results.append(r)
            if len(results) % max(1, len(jobs) // 10) == 0:
                print(f"  {len(results)} of {len(jobs)} runs done, "
                      f"{time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    wall = time.perf_counter() - t0
    ok = [r for r in results if r["ok"]]
    print(f"{len(ok)} of {len(results)} (plant, seed) identified and tuned "
          f"({100 * len(ok) / len(results):.1f} %), {wall:.0f} s wall, {args.jobs} jobs")
    reasons = collections.Counter(r["reason"].split(":")[0] + ": " + r["reason"].split(":")[1]
                                  [:70] for r in results if not r["ok"])
    for r in results:
        if not r["ok"]:
            p = plants[r["index"] - args.first]
            print(f"  plant {r['index']} seed {r['seed']}: {r['reason'][:160]}\n"
                  f"    (K {p.K:.3g}/{p.K_neg:.3g} tau {p.tau:.3g} delay {p.delay:.3f} "
                  f"d {p.d_pos:.3f}/{p.d_neg:.3f} stop {p.stop_pos:.3f}/{p.stop_neg:.3f} "
                  f"sigma {p.noise_sigma:.4f})")
    print("failure kinds:", dict(reasons))
    print("\n| error (p50 / p95 / max) | value |\n|---|---|")
    for key, label, scale in (("K_pos", "K+ [%]", 100),
                              ("K_neg", "K- [%]", 100), ("tau", "tau [%]", 100),
                              ("theta", "theta [ms]", 1000), ("d_pos", "d+ [V_max]", 1),
                              ("d_neg", "d- [V_max]", 1), ("stop_pos", "stop+ [V_max]", 1),
                              ("stop_neg", "stop- [V_max]", 1)):
        print(f"| {label} | {percentiles([r[key] for r in ok if key in r], scale)} |")
    print("\nlargest errors (rerun a plant with --first PLANT --plants 1):")
    for key, label, scale in (("K_pos", "K+ %", 100), ("K_neg", "K- %", 100),
                              ("tau", "tau %", 100), ("theta", "theta ms", 1000),
                              ("tau_z", "tau / SE", 1), ("theta_z", "theta / SE", 1)):
        worst = sorted((r for r in ok if math.isfinite(r.get(key, math.nan))),
                       key=lambda r: -abs(r[key]))[:WORST_SHOWN]
        print(f"  {label}: " + "; ".join(f"plant {r['index']} seed {r['seed']} "
                                         f"{scale * r[key]:+.3g}" for r in worst))
    resolved = [r for r in ok if r["split_resolved"]]
    print(f"\ndelay/lag split unresolved (sum resolved; tuned by the search over the split) on "
          f"{len(ok) - len(resolved)} of {len(ok)} runs; among the {len(resolved)} others: "
          f"tau [%] {percentiles([r['tau'] for r in resolved], 100)}, theta [ms] "
          f"{percentiles([r['theta'] for r in resolved], 1000)}")
    print("error / own standard error (p50 / p95 / max): tau "
          f"{percentiles([r['tau_z'] for r in ok if math.isfinite(r['tau_z'])])}, theta "
          f"{percentiles([r['theta_z'] for r in ok if math.isfinite(r['theta_z'])])}")
    information(ok)
    no_hyst = [r for r in ok if not r["hyst_true"]]
    false_h = sum(r["hyst_found"] for r in no_hyst)
    with_h = [r for r in ok if r["hyst_true"]]
    print(f"\nhysteresis reported on {false_h} of {len(no_hyst)} runs of plants without it; "
          f"found on {sum(r['hyst_found'] for r in with_h)} of {len(with_h)} with it")
    nr = [r for r in ok if "nrmse_ident" in r]
    if nr:
        ratio = np.array([r["nrmse_ident"] / r["nrmse_true"] for r in nr])
        print(f"tuned NRMSE / true-plant search NRMSE over {len(nr)} runs: p50 "
              f"{np.percentile(ratio, 50):.3f}, p95 {np.percentile(ratio, 95):.3f}, max "
              f"{ratio.max():.3f}; below 1 (the identified plant's search did better on the "
              f"true plant than the true plant's) on {int(np.sum(ratio < 1.0))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
