"""Reproduce thesis Table 3.1: three deadband-identification algorithms on synthetic plants.

Setup (thesis Section 3.4.2.1): deadband half-width d = 0.5 on a normalised valve axis
(V_max = 1), slow ramp u_valve = alpha * t with alpha = 0.002 1/s, sample time Ts = 0.01 s,
white measurement noise sigma in {0.001, 0.01, 0.1} rad, plants K / (s (tau s + 1)).

The thesis does not list its seven plants; this script uses K = 1 and
tau in {0.01, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0} s (the range of its Section 3.3.1).

Two ramp ends are run:
  (a) the thesis setup: the ramp covers the whole input range up to u = 1 (500 s, 50 001
      samples) with no angle limit;
  (b) a vehicle-like ramp that stops once the noise-free angle reaches 0.45 rad.

The plant is simulated exactly under a zero-order hold: the state [angle, rate] with
A = [[0, 1], [0, -1/tau]], B = [0, K/tau] is discretised by scipy.linalg.expm of the augmented
matrix, and the recursion x[k+1] = Ad x[k] + Bd u_LTI[k] is evaluated row by row (an
lfilter for the rate, a cumulative sum for the angle: the same recursion, vectorised). The
project's plant module is deliberately not used.

Usage: python bench/bench_deadband_table_3_1.py [--quick] [--seeds N]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.linalg import expm
from scipy.signal import lfilter

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from steertune_ros.core.deadband import Deadband  # noqa: E402
from steertune_ros.core.deadband_id import (  # noqa: E402
    DeadbandIdentificationError,
    identify_apos,
    identify_avel,
    identify_threshold,
)

D_TRUE = 0.5
ALPHA = 0.002
TS = 0.01
V_MAX = 1.0
K_GAIN = 1.0
TAUS = (0.01, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0)
SIGMAS = (("Low", 0.001), ("Medium", 0.01), ("High", 0.1))
ANGLE_STOP = 0.45
METHODS = ("A-vel", "A-pos", "Threshold", "Thresh-3")

# Thesis Table 3.1: (bias, std, rmse) per noise level and algorithm.
THESIS = {
    ("Low", "A-vel"): (+0.0010, 0.0015, 0.0017),
    ("Low", "A-pos"): (+0.0010, 0.0014, 0.0016),
    ("Low", "Threshold"): (+0.0027, 0.0007, 0.0028),
    ("Medium", "A-vel"): (-0.0006, 0.0020, 0.0019),
    ("Medium", "A-pos"): (+0.0010, 0.0014, 0.0016),
    ("Medium", "Threshold"): (+0.0070, 0.0010, 0.0071),
    ("High", "A-vel"): (-0.0056, 0.0000, 0.0056),
    ("High", "A-pos"): (+0.0009, 0.0014, 0.0016),
    ("High", "Threshold"): (+0.0210, 0.0010, 0.0210),
}


def zoh(K: float, tau: float, Ts: float):
    """Exact ZOH discretisation of [angle, rate] for K / (s (tau s + 1))."""
    A = np.array([[0.0, 1.0], [0.0, -1.0 / tau]])
    B = np.array([0.0, K / tau])
    M = np.zeros((3, 3))
    M[:2, :2] = A
    M[:2, 2] = B
    E = expm(M * Ts)
    return E[:2, :2], E[:2, 2]


def simulate(K: float, tau: float, u_lti: np.ndarray, Ts: float) -> np.ndarray:
    """Angle samples x1[k] of x[k+1] = Ad x[k] + Bd u[k], x[0] = 0."""
    Ad, Bd = zoh(K, tau, Ts)
    # Ad = [[1, a12], [0, a22]]: the rate is a first-order recursion, the angle its running sum.
    rate_next = lfilter([Bd[1]], [1.0, -Ad[1, 1]], u_lti)  # rate[k+1]
    rate = np.concatenate(([0.0], rate_next[:-1]))  # rate[k]
    incr = Ad[0, 1] * rate + Bd[0] * u_lti  # angle[k+1] - angle[k]
    return np.concatenate(([0.0], np.cumsum(incr)[:-1]))


def check_simulator() -> float:
    """Max error of the simulated step response against the closed form (exact under ZOH)."""
    err = 0.0
    for tau in TAUS:
        n = 2000
        t = np.arange(n) * TS
        y = simulate(K_GAIN, tau, np.ones(n), TS)
        ref = K_GAIN * (t - tau * (1.0 - np.exp(-t / tau)))
        err = max(err, float(np.max(np.abs(y - ref))))
    return err


def ramp_runs(ramp: str):
    """Noise-free (u, angle) per plant for ramp end 'a' (full range) or 'b' (angle stop)."""
    n = int(round(V_MAX / (ALPHA * TS))) + 1
    u = ALPHA * TS * np.arange(n)
    u_lti = Deadband.symmetric(D_TRUE, V_MAX).model(u)
    runs = []
    for tau in TAUS:
        ang = simulate(K_GAIN, tau, u_lti, TS)
        if ramp == "b":
            stop = int(np.flatnonzero(np.abs(ang) >= ANGLE_STOP)[0]) + 1
            runs.append((tau, u[:stop], ang[:stop]))
        else:
            runs.append((tau, u, ang))
    return runs


def identify(method: str, u: np.ndarray, y: np.ndarray) -> float:
    if method == "A-pos":
        return identify_apos(u, y).d_hat
    if method == "A-vel":
        return identify_avel(u, y, TS).d_hat
    if method == "Threshold":
        return identify_threshold(u, y).d_hat
    return identify_threshold(u, y, n_consecutive=3).d_hat


def run(ramp: str, seeds: int):
    runs = ramp_runs(ramp)
    err = {(lvl, m): [] for lvl, _ in SIGMAS for m in METHODS}
    fails = {(lvl, m): 0 for lvl, _ in SIGMAS for m in METHODS}
    per_plant = {}
    t0 = time.perf_counter()
    for li, (lvl, sigma) in enumerate(SIGMAS):
        for pi, (tau, u, ang) in enumerate(runs):
            for seed in range(seeds):
                rng = np.random.default_rng([li, pi, seed])
                y = ang + sigma * rng.standard_normal(ang.size)
                for m in METHODS:
                    try:
                        e = identify(m, u, y) - D_TRUE
                    except DeadbandIdentificationError:
                        fails[(lvl, m)] += 1
                        continue
                    err[(lvl, m)].append(e)
                    per_plant.setdefault((lvl, m, tau), []).append(e)
    elapsed = time.perf_counter() - t0
    return runs, err, fails, per_plant, elapsed


def stats(e):
    e = np.asarray(e)
    if e.size == 0:
        return (np.nan, np.nan, np.nan)
    return float(np.mean(e)), float(np.std(e)), float(np.sqrt(np.mean(e * e)))


def print_table(title, err, fails):
    print(title)
    hdr = (
        f"{'Noise':<7}{'Algorithm':<11}{'Bias':>9}{'Std':>8}{'RMSE':>8}{'fail':>6}   |"
        f"{'thesis Bias':>12}{'Std':>8}{'RMSE':>8}"
    )
    print(hdr)
    print("-" * len(hdr))
    for lvl, sigma in SIGMAS:
        for m in METHODS:
            b, s, r = stats(err[(lvl, m)])
            tb, ts, tr = THESIS[(lvl, "Threshold" if m == "Thresh-3" else m)]
            name = f"{lvl}" if m == METHODS[0] else ""
            print(
                f"{name:<7}{m:<11}{b:>+9.4f}{s:>8.4f}{r:>8.4f}{fails[(lvl, m)]:>6}   |"
                f"{tb:>+12.4f}{ts:>8.4f}{tr:>8.4f}"
            )
    print()


def print_per_plant(title, per_plant):
    print(title)
    hdr = f"{'Noise':<7}{'Algorithm':<11}" + "".join(f"{'tau=' + str(t):>10}" for t in TAUS)
    print(hdr)
    print("-" * len(hdr))
    for lvl, _ in SIGMAS:
        for m in METHODS:
            cells = []
            for tau in TAUS:
                e = per_plant.get((lvl, m, tau), [])
                cells.append(f"{np.mean(e):>+10.4f}" if e else f"{'-':>10}")
            print(f"{lvl if m == METHODS[0] else '':<7}{m:<11}" + "".join(cells))
    print()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 seeds, for a smoke run")
    ap.add_argument(
        "--seeds", type=int, default=None, help="noise realisations per plant and level"
    )
    args = ap.parse_args()
    seeds = args.seeds if args.seeds is not None else (2 if args.quick else 20)
    if seeds < 1:
        ap.error("--seeds must be >= 1")

    print(f"Simulator check: max |ZOH step response - closed form| = {check_simulator():.2e} rad")
    print(
        f"d = {D_TRUE}, alpha = {ALPHA} 1/s, Ts = {TS} s, V_max = {V_MAX}, K = {K_GAIN}, "
        f"tau = {TAUS} s"
    )
    print(
        f"{seeds} noise realisations per plant and level -> {len(TAUS) * seeds} runs per cell; "
        "statistics of d_hat - d over plants x seeds (std with ddof=0, so RMSE^2 = bias^2 + std^2)"
    )
    print(
        "A-vel: cutoff 0.5 Hz, Butterworth order 2; Threshold: n_base = 200, k_sigma = 4 "
        "(B.4 as written); Thresh-3: the same but 3 consecutive samples outside the band "
        "(compared with the thesis Threshold row); A-pos/A-vel: min_segment = 10; "
        "fail = runs that raised DeadbandIdentificationError (left out of the statistics)"
    )
    print()
    for ramp, title in (
        ("a", "(a) thesis setup: ramp from 0 to u = 1 (500 s), no angle limit"),
        ("b", f"(b) vehicle-like: ramp from 0 stopped when |angle| reaches {ANGLE_STOP} rad"),
    ):
        runs, err, fails, per_plant, elapsed = run(ramp, seeds)
        lengths = sorted({u.size for _, u, _ in runs})
        ends = sorted(float(u[-1]) for _, u, _ in runs)
        print(
            f"samples per run: {lengths[0]}..{lengths[-1]}; "
            f"u at the end: {ends[0]:.4f}..{ends[-1]:.4f}; {elapsed:.1f} s"
        )
        print_table(f"Table 3.1 {title}", err, fails)
        print_per_plant(f"Mean d_hat - d per plant, ramp ({ramp})", per_plant)


if __name__ == "__main__":
    main()
