"""Time the O(N) A-pos identification against the naive per-candidate least squares.

Data: the exact ramp response (B.1) of K / (s (tau s + 1)) with K = 1, tau = 0.2 s behind a
deadband d = 0.5 (V_max = 1), ramp over u in [0, 1], white noise sigma = 0.01 rad.

* fast: `identify_apos` (the whole call: validation, O(N) objective, motion test,
  coefficients) and `apos_objective` (the curve only), median over repeats.
* naive: one `np.linalg.lstsq` on [1, s H_k, s^2 H_k] per candidate k (what (B.2) says
  literally). At N = 5 000 it is timed over all candidates; at N = 100 000 (about 1e5
  candidates of 1e5 rows each) it is timed on an evenly spaced subsample of candidates and
  extrapolated linearly in the number of candidates, which is exact in expectation since every
  candidate costs the same. The columns are scaled to unit maximum before `lstsq`: unscaled,
  its default `rcond` truncates the tiny s^2 column of the last candidates at N = 100 000 and
  overstates their RMSE by up to 7e-5 relative.

Usage: python bench/bench_deadband_speed.py [--repeats R] [--naive-sample M]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from steertune_ros.core.deadband_id import apos_objective, identify_apos  # noqa: E402

D_TRUE, TAU, SIGMA, ALPHA = 0.5, 0.2, 0.01, 0.002


def ramp(n: int, seed: int = 0):
    u = np.linspace(0.0, 1.0, n)
    a = ALPHA / (1.0 - D_TRUE)
    x = np.clip((u - D_TRUE) / ALPHA, 0.0, None)
    y = a / 2 * x**2 - a * TAU * x + a * TAU**2 * (1.0 - np.exp(-x / TAU))
    return u, y + SIGMA * np.random.default_rng(seed).standard_normal(n)


def naive(u: np.ndarray, y: np.ndarray, ks: np.ndarray) -> np.ndarray:
    n = u.size
    idx = np.arange(n)
    out = np.empty(ks.size)
    for i, k in enumerate(ks):
        s = u - u[k]
        h = idx > k
        X = np.column_stack((np.ones(n), s * h, s * s * h))
        X /= np.abs(X).max(axis=0)
        beta, *_ = np.linalg.lstsq(X, y, rcond=None)
        r = y - X @ beta
        out[i] = np.sqrt(r @ r / n)
    return out


def median_time(fn, repeats: int) -> float:
    fn()  # warm-up
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=21)
    ap.add_argument("--naive-sample", type=int, default=100, help="candidates timed at N=100k")
    args = ap.parse_args()

    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    rows = []
    for n, full in ((5_000, True), (100_000, False)):
        u, y = ramp(n)
        t_fit = median_time(lambda: identify_apos(u, y), args.repeats)
        t_obj = median_time(lambda: apos_objective(u, y), args.repeats)
        k, rmse = apos_objective(u, y)
        if full:
            ks = k
        else:
            ks = k[np.linspace(0, k.size - 1, args.naive_sample).astype(int)]
        t0 = time.perf_counter()
        ref = naive(u, y, ks)
        t_naive = (time.perf_counter() - t0) * (k.size / ks.size)
        pos = np.searchsorted(k, ks)
        agree = float(np.max(np.abs(rmse[pos] - ref) / ref))
        argmin_same = bool(k[np.argmin(rmse)] == ks[np.argmin(ref)]) if full else None
        fit = identify_apos(u, y)
        rows.append((n, k.size, t_fit, t_obj, t_naive, ks.size, agree, argmin_same, fit.d_hat))

    hdr = (
        f"{'N':>8}{'cands':>8}{'identify_apos':>15}{'objective':>11}{'naive lstsq':>14}"
        f"{'naive/fast':>12}{'naive timed on':>16}{'max rel diff':>14}{'argmin same':>13}"
        f"{'d_hat':>9}"
    )
    print(hdr)
    print("-" * len(hdr))
    for n, nc, t_fit, t_obj, t_naive, n_timed, agree, same, d_hat in rows:
        timed = "all" if n_timed == nc else f"{n_timed} (extrap.)"
        print(
            f"{n:>8}{nc:>8}{t_fit * 1e3:>12.2f} ms{t_obj * 1e3:>8.2f} ms{t_naive:>12.2f} s"
            f"{t_naive / t_fit:>12.0f}{timed:>16}{agree:>14.1e}"
            f"{('yes' if same else 'no') if same is not None else 'n/a':>13}{d_hat:>9.4f}"
        )
    print(f"median of {args.repeats} repeats; goal identify_apos <= 20 ms at N = 100 000")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
