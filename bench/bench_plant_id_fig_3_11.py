"""Reproduce the trend of thesis Figure 3.11 and the delay folding of thesis Section 4.5.

Part 1 (Figure 3.11): relative error of the NLS step estimator (3.18) against the measurement
noise sigma, for several plant gains K and lags tau. Each experiment steps the useful actuation
from 0 to U_STEP and ends when the measured angle reaches ANGLE_LIMIT = 0.45 rad (the company's
maximum steering angle, thesis Section 3.5.2.1) or after T_MAX; higher gains reach the limit
sooner and give fewer samples. Medians over SEEDS seeds; failed fits (PlantIdentificationError)
are counted, not hidden.

Part 2 (Sections 4.3 and 4.5.2): the synthetic plant K = 0.145, true lag 0.118 s, delay 0.17 s,
fitted without the delay (thesis: tau = 0.288 s) and with it.

Run: .venv/bin/python bench/bench_plant_id_fig_3_11.py   (about a minute on one core)
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from steertune_ros.core.plant import PlantConfig, SteeringPlant  # noqa: E402
from steertune_ros.core.plant_id import PlantIdentificationError, fit_step  # noqa: E402

TS = 0.01
U_STEP = 1.0
ANGLE_LIMIT = 0.45
T_MAX = 10.0
N_PRE = 20
KS = (0.1, 0.5, 1.0, 2.0)
TAUS = (0.05, 0.2, 0.5, 1.0)
REASONS: dict[str, int] = {}
SIGMAS = (1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2, 1e-1)
SEEDS = range(12)


def step_experiment(cfg: PlantConfig, u_step: float, t_max: float, limit: float | None):
    """Hold 0 for N_PRE samples, step to u_step; stop at |measured angle| >= limit or t_max."""
    plant = SteeringPlant(cfg)
    n = int(round(t_max / cfg.Ts))
    y_pre = plant.simulate(np.zeros(N_PRE))
    y = plant.simulate(np.full(n, u_step))
    if limit is not None:
        hit = np.flatnonzero(np.abs(y - y_pre.mean()) >= limit)
        if hit.size:
            y = y[:hit[0]]
    t = np.r_[np.arange(-N_PRE + 1, 1) * cfg.Ts, np.arange(1, y.size + 1) * cfg.Ts]
    return t, np.r_[y_pre, y]


def part1():
    rows = []
    for K in KS:
        for tau in TAUS:
            for sigma in SIGMAS:
                eK, et, ns, fails = [], [], [], 0
                for seed in SEEDS:
                    cfg = PlantConfig(K=K, tau=tau, noise_sigma=sigma, seed=seed, Ts=TS,
                                      gamma_min=-10.0, gamma_max=10.0)
                    t, y = step_experiment(cfg, U_STEP, T_MAX, ANGLE_LIMIT)
                    ns.append(int(np.sum(t > 0)))
                    try:
                        fit = fit_step(t, y, U_STEP)
                    except PlantIdentificationError as exc:
                        fails += 1
                        REASONS[exc.reason] = REASONS.get(exc.reason, 0) + 1
                        continue
                    eK.append(abs(fit.K - K) / K)
                    et.append(abs(fit.tau - tau) / tau)
                rows.append((K, tau, sigma, np.median(eK) if eK else np.nan,
                             np.median(et) if et else np.nan, int(np.median(ns)), fails))
    return rows


def print_part1(rows):
    print(f"Part 1: Figure 3.11, U_STEP={U_STEP}, angle limit {ANGLE_LIMIT} rad, T_MAX={T_MAX} s, "
          f"Ts={TS} s, median over {len(SEEDS)} seeds; 'f' = fits that raised (of {len(SEEDS)}); "
          f"N = median samples in the step at the lowest sigma")
    for label, col in (("relative error of K", 3), ("relative error of tau", 4)):
        print(f"\n{label} (median)")
        head = f"{'K':>5} {'tau':>5} {'N':>5} |" + "".join(f"{s:>11.0e}" for s in SIGMAS)
        print(head)
        print("-" * len(head))
        for K in KS:
            for tau in TAUS:
                sel = [r for r in rows if r[0] == K and r[1] == tau]
                cells = ""
                for r in sel:
                    cell = "fail" if np.isnan(r[col]) else f"{r[col]:.1e}"
                    if r[6]:
                        cell += f"/{r[6]}f"
                    cells += f"{cell:>11}"
                print(f"{K:>5} {tau:>5} {sel[0][5]:>5} |{cells}")
    print(f"\nfailure reasons over the whole grid: {REASONS}")
    print("\nAt sigma = 1e-3 rad: thesis says ~1e-3 for low gains, ~1e-1 for high gains")
    print(f"{'K':>5} {'tau':>5} | {'K err (here)':>12} {'tau err (here)':>14}")
    for K in KS:
        for tau in TAUS:
            r = [r for r in rows if r[0] == K and r[1] == tau and r[2] == 1e-3][0]
            print(f"{K:>5} {tau:>5} | {r[3]:>12.1e} {r[4]:>14.1e}")


def part2():
    K, tau, theta, sigma = 0.145, 0.118, 0.17, 0.002
    print(f"\nPart 2: thesis 4.5.2 plant K={K}, true lag tau={tau} s, delay theta={theta} s, "
          f"sigma={sigma} rad, 10 seeds each; median [min, max]")
    print("thesis (real vehicle, delay-free fit (3.16)): K=0.145, tau=0.288 s")
    head = (f"{'u_step':>6} {'T':>4} {'model':>9} | {'K':>24} | {'tau [s]':>24} | "
            f"{'theta [s]':>24} | {'tau_se':>7} {'theta_se':>8}")
    print(head)
    print("-" * len(head))

    def fmt(v):
        return f"{np.median(v):.4f} [{np.min(v):.4f}, {np.max(v):.4f}]"

    for u_step, t_len in ((0.5, 5.0), (0.5, 10.0), (1.0, 5.0)):
        res = {"lag": [], "lag_delay": []}
        for seed in range(10):
            cfg = PlantConfig(K=K, tau=tau, delay=theta, noise_sigma=sigma, seed=seed, Ts=TS,
                              gamma_min=-2.0, gamma_max=2.0)
            t, y = step_experiment(cfg, u_step, t_len, None)
            for model, fd in (("lag", False), ("lag_delay", True)):
                f = fit_step(t, y, u_step, fit_delay=fd)
                res[model].append((f.K, f.tau, f.theta, f.tau_se, f.theta_se))
        for model, v in res.items():
            v = np.array(v)
            print(f"{u_step:>6} {t_len:>4.0f} {model:>9} | {fmt(v[:, 0]):>24} | "
                  f"{fmt(v[:, 1]):>24} | {fmt(v[:, 2]):>24} | {np.median(v[:, 3]):>7.4f} "
                  f"{np.nanmedian(v[:, 4]) if model == 'lag_delay' else float('nan'):>8.4f}")

    # Same plant in valve units: 550 mA limit, identified deadband 298.5 mA (thesis 4.2), the
    # valve current from the ideal inverse (3.4) for u_LTI = 0.5.
    d, v_max, u_lti = 298.5, 550.0, 0.5
    u_valve = u_lti * (v_max - d) + d
    fits = []
    for seed in range(10):
        cfg = PlantConfig(K=K, tau=tau, delay=theta, v_max=v_max, d_pos=d, d_neg=d,
                          noise_sigma=sigma, seed=seed, Ts=TS, gamma_min=-2.0, gamma_max=2.0)
        t, y = step_experiment(cfg, u_valve, 5.0, None)
        fd = fit_step(t, y, u_lti, fit_delay=True)
        fits.append((fit_step(t, y, u_lti).tau, fd.tau, fd.theta))
    fits = np.array(fits)
    print(f"valve units: u_valve={u_valve:.2f} mA (d={d}, V_max={v_max}) -> u_LTI={u_lti}, T=5 s: "
          f"tau(lag)={np.median(fits[:, 0]):.4f}, tau(lag_delay)={np.median(fits[:, 1]):.4f}, "
          f"theta={np.median(fits[:, 2]):.4f} (medians)")


def main():
    t0 = time.perf_counter()
    print_part1(part1())
    part2()
    print(f"\nruntime {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
