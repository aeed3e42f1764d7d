"""Delay-aware ADRC tuning against the thesis rule and a brute-force oracle (thesis 4.5.2, 5.4).

Run: ``python bench/bench_delay_oracle.py [--quick] [--calibrate] [--seed N]``.
Prints tables; not part of the test suite.

Sections
--------
1. The thesis pipeline's failure on the synthetic 4.5.2 plant (K = 0.145, tau = 0.118 s,
   theta = 0.17 s, deadband 0.54): Table 3.2 on the delay-folded fit (tau = 0.288 s) and the
   thesis's manual detune (omega_CL = 0.3, k_ESO = 3).
2. The oracle: the best NRMSE of any plain thesis-family ADRC (no ESO input delay) on an
   exhaustive grid, subject to HFR <= 0.01 and < 2 % of samples at the command limit; and the
   same grid with the ESO fed the command delayed by the true delay (the compensated family).
3. The delay-aware rule with the true plant and with the parameters the pipeline identifies;
   the identification's accuracy over 12 seeds against the steps per direction and their
   amplitudes; and the whole pipeline with the robust tuning search (core/tuning_search.py),
   which is what the tuner node runs, against the plain oracle of each of 8 seeds.
4. Delay-free plants: the delay-aware rule on the identified (~0) delay, and the pipeline with
   the search, against Table 3.2.
``--calibrate`` adds the sweep that fixes the design phase margins of the rule.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from steertune_ros.core.controller_config import tunings_of  # noqa: E402
from steertune_ros.core.experiments import StepConfig  # noqa: E402
from steertune_ros.core.pipeline import identify_offline  # noqa: E402
from steertune_ros.core.plant import PlantConfig, SteeringPlant  # noqa: E402
from steertune_ros.core.plant_id import fit_step  # noqa: E402
from steertune_ros.core.reference import SineSweep, sine_sweep  # noqa: E402
from steertune_ros.core.simulate import batch_closed_loop  # noqa: E402
from steertune_ros.core.tuning_rule import (  # noqa: E402
    PM_DESIGN_COMPENSATED, PM_DESIGN_UNCOMPENSATED, TuningError, delay_aware_rule, loop_margins,
    thesis_rule)
from steertune_ros.core.tuning_search import SearchConfig  # noqa: E402
from steertune_ros.core.metrics import HFR_MAX  # noqa: E402

TS = 0.01
SIGMA = 0.002
SAT_MAX = 0.02
G = 0.1
K_452, TAU_452, THETA_452, D_452 = 0.145, 0.118, 0.17, 0.54


def plant_452(seed: int, **kw) -> PlantConfig:
    """Return the synthetic plant of thesis Section 4.5.2."""
    cfg = dict(K=K_452, tau=TAU_452, delay=THETA_452, d_pos=D_452, d_neg=D_452,
               noise_sigma=SIGMA, Ts=TS, seed=seed)
    cfg.update(kw)
    return PlantConfig(**cfg)


def feasible(res) -> np.ndarray:
    return (res['hfr'] <= HFR_MAX) & (res['saturation'] < SAT_MAX)


def verdict(nr, hf, sat) -> str:
    bad = []
    if hf > HFR_MAX:
        bad.append('HFR')
    if sat >= SAT_MAX:
        bad.append('SAT')
    return 'ok' if not bad else 'FAIL ' + '+'.join(bad)


def tuning_dict(rows):
    """Stack (order, b0, omega, k_eso, input_delay, d_hat) rows into batch arrays."""
    a = np.array(rows, dtype=float)
    return dict(order=a[:, 0].astype(int), b0=a[:, 1], omega_cl=a[:, 2], k_eso=a[:, 3],
                input_delay=a[:, 4].astype(int), d_hat=a[:, 5], g=G)


def row_of(t, d_hat):
    return (t.order, t.b0, t.omega_cl, t.k_eso, t.input_delay, d_hat)


def run_rows(cfg, rows, r, seeds):
    """Simulate tunings on `cfg` for each seed; return per-seed result dicts."""
    return [batch_closed_loop(cfg, tuning_dict(rows), r, seed=s) for s in seeds]


def hr(char='-', n=100):
    print(char * n)


# ------------------------------------------------------------------------------ section 1
def section_failure(r, seed):
    hr('=')
    print('1. Thesis pipeline on the 4.5.2 plant (K=0.145, tau=0.118 s, theta=0.17 s, d=0.54, '
          f'sigma={SIGMA} rad), seed {seed}')
    hr('=')
    folded = thesis_rule(0.145, 0.288)
    rows = [row_of(folded, D_452), (1, 0.145, 0.3, 3.0, 0, D_452)]
    names = ['Table 3.2 on folded fit (N=1, b0=0.145, w=2, k=5)  [Fig 4.5]',
             'manual detune (N=1, b0=0.145, w=0.3, k=3)          [Fig 4.6]']
    res = run_rows(plant_452(seed), rows, r, [seed])[0]
    print(f"{'tuning':58s} {'NRMSE':>7s} {'HFR':>8s} {'sat%':>6s}  verdict")
    for i, name in enumerate(names):
        print(f"{name:58s} {res['nrmse'][i]:7.3f} {res['hfr'][i]:8.4f} "
              f"{100 * res['saturation'][i]:6.2f}  "
              f"{verdict(res['nrmse'][i], res['hfr'][i], res['saturation'][i])}")
    return res


# ------------------------------------------------------------------------------ section 2
def oracle_grid(quick: bool, d_extra=(), input_delay: int = 0):
    """Exhaustive grid of the thesis family; ``input_delay > 0``: the compensated family."""
    K, tau = K_452, TAU_452
    if quick:
        b0_1 = K * np.array([0.8, 1.0, 1.6, 2.5, 3.6])
        b0_2 = K / tau * np.array([0.5, 1.0])
        omegas = np.geomspace(0.3, 9.0, 16)
        keso = [2.5, 3.0, 5.0, 8.0]
        ds = [0.54, 0.58, 0.62]
    else:
        b0_1 = K * np.unique(np.r_[np.geomspace(0.5, 4.5, 11), 1.0])
        b0_2 = K / tau * np.unique(np.r_[np.geomspace(0.3, 2.0, 6), 1.0])
        omegas = np.geomspace(0.3, 9.0, 30)
        keso = [2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0]
        ds = [0.50, 0.52, 0.54, 0.56, 0.58, 0.60, 0.62, 0.64, 0.66]
    ds = sorted(set(ds) | {round(float(d), 4) for d in d_extra})
    n = int(input_delay)
    rows = [(1, b0, w, k, n, d) for b0, w, k, d in itertools.product(b0_1, omegas, keso, ds)]
    if n == 0:      # the second-order family only for the plain oracle (tau < 0.5 s: order 1)
        rows += [(2, b0, w, k, 0, d) for b0, w, k, d in itertools.product(b0_2, omegas, keso,
                                                                          ds)]
    return rows


def best(rows, res, mask=None):
    ok = feasible(res)
    if mask is not None:
        ok &= mask
    if not ok.any():
        return None
    j = int(np.flatnonzero(ok)[np.argmin(res['nrmse'][ok])])
    return j, rows[j], float(res['nrmse'][j]), float(res['hfr'][j]), float(res['saturation'][j])


def plain_oracle(cfg: PlantConfig, r, seed: int, quick: bool = False):
    """The plain oracle of `cfg` with noise `seed`: `best` over `oracle_grid` (no input delay)."""
    rows = oracle_grid(quick)
    return best(rows, batch_closed_loop(cfg, tuning_dict(rows), r, seed=seed, chunk=2500))


def section_oracle(r, seed, quick, d_extra):
    hr('=')
    print('2. Oracle: best thesis-family ADRC (half-gain) on the 4.5.2 plant, true plant known, '
          f'seed {seed}, subject to HFR <= {HFR_MAX} and sat < {100 * SAT_MAX:g} %')
    hr('=')
    out = {}
    n_true = int(round(THETA_452 / TS))
    for family, n in (('plain (input_delay 0)', 0), (f'compensated (input_delay {n_true})',
                                                     n_true)):
        rows = oracle_grid(quick, d_extra, n)
        t0 = time.perf_counter()
        res = batch_closed_loop(plant_452(seed), tuning_dict(rows), r, seed=seed, chunk=2500)
        el = time.perf_counter() - t0
        a = np.array(rows)
        print(f'{family}: {len(rows)} tunings (orders {sorted(set(a[:, 0].astype(int)))}, '
              f'{len(np.unique(a[:, 1]))} b0 in [{a[:, 1].min():.3f}, {a[:, 1].max():.3f}], '
              f'{len(np.unique(a[:, 2]))} omega_CL in [{a[:, 2].min():g}, {a[:, 2].max():g}], '
              f'k_ESO {sorted(set(a[:, 3].tolist()))}, d_hat {sorted(set(a[:, 5].tolist()))}), '
              f'simulated in {el:.0f} s; {int(feasible(res).sum())} feasible')
        masks = {'all d_hat': None}
        for d in d_extra:
            masks[f'd_hat = {d:.4f}'] = np.isclose(a[:, 5], round(float(d), 4))
            masks[f'd_hat = {d:.4f}, b0 = K (Table 3.2 b0)'] = (
                np.isclose(a[:, 5], round(float(d), 4)) & (a[:, 0] == 1)
                & np.isclose(a[:, 1], K_452))
        print(f"  {'oracle subset':44s} {'N':>2s} {'b0':>7s} {'w_CL':>6s} {'k':>4s} "
              f"{'d_hat':>6s} {'NRMSE':>7s} {'HFR':>7s} {'sat%':>6s}")
        for name, m in masks.items():
            b = best(rows, res, m)
            out[name if n == 0 else f'compensated, {name}'] = b
            if b is None:
                print(f'  {name:44s}  no feasible tuning')
                continue
            _, row, nr, hf, sat = b
            print(f'  {name:44s} {int(row[0]):2d} {row[1]:7.4f} {row[2]:6.3f} {row[3]:4.0f} '
                  f'{row[5]:6.4f} {nr:7.4f} {hf:7.4f} {100 * sat:6.2f}')
    return out


STEP_PLANS = (('1 x 0.8', StepConfig(repeats=1)),
              ('3 x 0.8', StepConfig(repeats=3, u_step_low=0.0)),
              ('3 x 0.8 + 0.4 (default)', StepConfig()))
"""Step experiments compared in section 3a: steps per direction and their amplitudes."""


def section_identification(seeds):
    hr('=')
    print('3a. Identification of the 4.5.2 plant by the standstill pipeline (ramp + steps) '
          f'against the steps per direction and their amplitudes, {len(seeds)} seeds')
    hr('=')
    print(f"{'steps per direction':24s} {'theta mean':>10s} {'std':>6s} {'mean SE':>7s} "
          f"{'max err':>7s} {'tau mean':>8s} {'std':>6s} {'max err':>7s} {'d err std':>9s} "
          f"{'d max err':>9s} {'n = 17':>6s}")
    for name, plan in STEP_PLANS:
        th, ths, ta, dd, ns = [], [], [], [], []
        for seed in seeds:
            rep = identify_offline(plant_452(seed), seed=seed, step=plan)
            p = rep.plant
            th.append(p.theta), ths.append(p.theta_se), ta.append(p.tau)
            dd += [rep.deadband.start.d_pos - D_452, rep.deadband.start.d_neg - D_452]
            ns.append(int(round(p.theta / TS)) == round(THETA_452 / TS))
        th, ta, dd = np.array(th), np.array(ta), np.array(dd)
        print(f'{name:24s} {th.mean():10.4f} {th.std():6.4f} {np.mean(ths):7.4f} '
              f'{np.abs(th - THETA_452).max():7.4f} {ta.mean():8.4f} {ta.std():6.4f} '
              f'{np.abs(ta - TAU_452).max():7.4f} {dd.std():9.4f} {np.abs(dd).max():9.4f} '
              f'{sum(ns):3d}/{len(ns)}')
    print('(true theta 0.17 s, tau 0.118 s, d 0.54 V_max; d: the half-width the tuner uses, the '
          'ramp\'s alone unless the steps ran at two amplitudes (flow line fused in); "n = 17": '
          'seeds whose round(theta^/Ts) is the true 17 samples)')


def section_search(r, oracle, seeds, quick):
    hr('=')
    print('3b. The whole pipeline on the 4.5.2 plant, as the tuner node runs it: ramp + step '
          'identification, delay-aware rule, robust tuning search (tuner parameter search=true)')
    hr('=')
    comp = oracle['compensated, all d_hat'][2]
    print(f'ratio = NRMSE / plain oracle of the same seed (the yardstick; each seed identifies '
          f'afresh and is validated on its own noise); compensated oracle {comp:.4f} '
          f'(seed {seeds[0]})')
    print(f"{'seed':>4s} {'case':14s} {'theta^':>6s} {'tau^':>6s} {'N':>1s} {'b0':>6s} "
          f"{'w_CL':>6s} {'k':>3s} {'n':>3s} {'d_comp':>6s} {'NRMSE':>7s} {'HFR':>7s} "
          f"{'sat%':>5s} {'oracle':>6s} {'ratio':>6s} {'vs comp':>7s} {'search s':>8s}  verdict")
    ratios = []
    for seed in seeds:
        plain = plain_oracle(plant_452(seed), r, seed, quick)[2]
        for case, search in (('rule only', None), ('rule + search', SearchConfig())):
            t0 = time.perf_counter()
            rep = identify_offline(plant_452(seed), seed=seed, search=search)
            el = time.perf_counter() - t0
            c = rep.controller_parameters()
            res = batch_closed_loop(plant_452(seed), tunings_of(c), r, seed=seed)
            nr, hf, sat = res['nrmse'][0], res['hfr'][0], res['saturation'][0]
            if search is not None:
                ratios.append(nr / plain)
            print(f'{seed:4d} {case:14s} {rep.plant.theta:6.3f} {rep.plant.tau:6.3f} '
                  f'{c["order"]:1d} {c["b0"]:6.3f} {c["omega_cl"]:6.3f} {c["k_eso"]:3.0f} '
                  f'{c["input_delay"]:3d} {c["deadband_pos"]:6.4f} {nr:7.4f} {hf:7.4f} '
                  f'{100 * sat:5.2f} {plain:6.4f} {nr / plain:6.3f} {nr / comp:7.3f} '
                  f'{el if search else 0.0:8.1f}  {verdict(nr, hf, sat)}')
    met = sum(x <= 1.05 for x in ratios)
    print(f'rule + search: NRMSE / plain oracle of the seed: median {np.median(ratios):.3f}, '
          f'worst {max(ratios):.3f}; within 5 % on {met} of {len(ratios)} seeds')


# ------------------------------------------------------------------------------ section 3
def step_record(cfg: PlantConfig, d_hat: float, seed: int):
    """Standstill step through the ideal inverse d + u (1 - d) for 3 s; return (t, y, u_lti).

    u_LTI = 0.5, reduced on fast plants so the angle moves at most 0.4 rad (stops at 0.7).
    """
    plant = SteeringPlant(cfg)
    plant.reset(seed=seed)
    u_lti = min(0.5, 0.4 / (cfg.K * 3.0))
    u_valve = d_hat + u_lti * (cfg.v_max - d_hat) if d_hat > 0 else u_lti * cfg.v_max
    n_pre, n_step = 50, int(round(3.0 / cfg.Ts))
    y = [plant.measure() for _ in range(n_pre)]
    y += [plant.step(u_valve) for _ in range(n_step)]
    t = (np.arange(n_pre + n_step) - n_pre + 1) * cfg.Ts
    return t, np.array(y), u_lti


def step_identification(cfg: PlantConfig, d_hat: float, seed: int, fit_delay: bool = True):
    """Fit the step record (thesis (3.16) with ``fit_delay=False``)."""
    t, y, u = step_record(cfg, d_hat, seed)
    return fit_step(t, y, u, fit_delay=fit_delay, Ts=cfg.Ts)


def identify(cfg: PlantConfig, seed: int):
    """Return (K, tau, theta, d_hat, source) identified by the pipeline (or the fallback)."""
    try:
        from steertune_ros.core.pipeline import identify_offline
    except ImportError:
        identify_offline = None
    if identify_offline is not None and cfg.d_pos > 0.0:
        try:
            rep = identify_offline(cfg, seed=seed)
            db = rep.deadband.start
            d_hat = 0.5 * (db.d_pos + db.d_neg)
            return (rep.plant.K, rep.plant.tau, rep.plant.theta, d_hat,
                    'pipeline.identify_offline (ramp + step)')
        except Exception as exc:   # report and fall back: the benchmark must still run
            print(f'  identify_offline failed ({type(exc).__name__}: {exc}); using own step fit')
    d_hat = 1.01 * cfg.d_pos
    fit = step_identification(cfg, d_hat, seed)
    return fit.K, fit.tau, fit.theta, d_hat, 'own step fit, d_hat = 1.01 d'


def section_rule(r, seed, oracle, seeds):
    hr('=')
    print('3. Delay-aware rule on the 4.5.2 plant')
    hr('=')
    K_i, tau_i, th_i, d_i, src = identify(plant_452(seed), seed)
    print(f'identified ({src}): K = {K_i:.4f}, tau = {tau_i:.4f} s, theta = {th_i:.4f} s, '
          f'd_hat = {d_i:.4f}')
    d_true = round(1.01 * D_452, 4)
    cases = [
        ('thesis rule, folded fit (reference)', thesis_rule(0.145, 0.288), D_452, None),
        ('delay-aware, true K/tau/theta, no compensation',
         delay_aware_rule(K_452, TAU_452, THETA_452, compensate_delay=False), d_true, d_true),
        ('delay-aware, true K/tau/theta, compensated',
         delay_aware_rule(K_452, TAU_452, THETA_452, compensate_delay=True), d_true, d_true),
        ('delay-aware, identified, no compensation',
         delay_aware_rule(K_i, tau_i, th_i, compensate_delay=False), d_i, d_i),
        ('delay-aware, identified, compensated',
         delay_aware_rule(K_i, tau_i, th_i, compensate_delay=True), d_i, d_i),
    ]
    rows = [row_of(t, d) for _, t, d, _ in cases]
    results = run_rows(plant_452(seed), rows, r, seeds)
    full = oracle['all d_hat'][2]
    print(f'oracle (all d_hat) NRMSE = {full:.4f}; "ratio@d" divides by the oracle restricted to '
          'the same d_hat as the rule (the fair comparison of tunings), "ratio@d,K" by the oracle '
          'also restricted to b0 = K (the Table 3.2 b0 the rule keeps); 5 % target on ratio@d')
    print(f"{'case':48s} {'N':>1s} {'w_CL':>6s} {'k':>3s} {'n':>3s} {'d_hat':>6s} "
          f"{'PM':>6s} {'NRMSE':>7s} {'HFR':>7s} {'sat%':>6s} {'ratio':>6s} {'ratio@d':>7s} "
          f"{'ratio@d,K':>9s}  "
          f"verdict (seed {seeds[0]}; worst of seeds {seeds})")
    summary = []
    for i, (name, t, d, dref) in enumerate(cases):
        pm = loop_margins(K_452, TAU_452, THETA_452, t)[0]
        nr = results[0]['nrmse'][i]
        hf = results[0]['hfr'][i]
        sat = results[0]['saturation'][i]
        nr_w = max(x['nrmse'][i] for x in results)
        hf_w = max(x['hfr'][i] for x in results)
        sat_w = max(x['saturation'][i] for x in results)
        key = f'd_hat = {dref:.4f}' if dref is not None else None
        od = oracle.get(key) if key else None
        ratio_d = f'{nr / od[2]:7.3f}' if od else '      -'
        odk = oracle.get(key + ', b0 = K (Table 3.2 b0)') if key else None
        ratio_k = f'{nr / odk[2]:9.3f}' if odk else '        -'
        targets = verdict(nr_w, hf_w, sat_w)
        if od:
            targets += ', within 5 %' if nr <= 1.05 * od[2] else ', MISSES 5 %'
        print(f'{name:48s} {t.order:1d} {t.omega_cl:6.3f} {t.k_eso:3.0f} {t.input_delay:3d} '
              f'{d:6.4f} {pm:6.1f} {nr:7.4f} {hf:7.4f} {100 * sat:6.2f} {nr / full:6.3f} '
              f'{ratio_d} {ratio_k}  {targets}; worst NRMSE {nr_w:.4f} HFR {hf_w:.4f} '
              f'sat {100 * sat_w:.2f} %')
        summary.append((name, t, nr, hf, sat))
    return summary


# ------------------------------------------------------------------------------ section 4
DELAY_FREE = ([(1.0, tau, 0.0) for tau in (0.05, 0.1, 0.2, 0.4, 0.8, 1.5)]
              + [(K_452, tau, D_452) for tau in (0.05, 0.118, 0.3, 0.8)]
              + [(1.0, 0.1, 0.4), (1.0, 0.8, 0.4), (0.1478, 0.0734, 0.39)])
"""(K, tau, deadband) of the delay-free plants; the pipeline with search needs a deadband (its
ramp must start below one), so it runs on the plants with d > 0."""


def section_delay_free(r, seed, quick):
    hr('=')
    print('4. Delay-free plants: delay-aware rule on the identified plant vs Table 3.2 on the '
          'thesis fit (3.16) (no delay term)')
    hr('=')
    print(f"{'plant':28s} {'K^':>6s} {'tau^':>6s} {'theta^':>6s} {'thesis w/NRMSE/HFR':>22s} "
          f"{'delay-aware w/n/NRMSE/HFR':>28s} {'ratio':>6s} {'+search NRMSE/HFR':>18s} "
          f"{'ratio':>6s}  verdict")
    plants = DELAY_FREE[:-1][::2] + DELAY_FREE[-1:] if quick else DELAY_FREE
    worst = worst_search = 0.0
    for K, tau, d in plants:
        cfg = PlantConfig(K=K, tau=tau, delay=0.0, d_pos=d, d_neg=d, noise_sigma=SIGMA, Ts=TS,
                          seed=seed)
        K_i, tau_i, th_i, d_i, _ = identify(cfg, seed)
        # thesis pipeline: the lag-only fit (3.16) of the same kind of step
        lag = step_identification(cfg, d_i if d > 0 else 0.0, seed, fit_delay=False)
        t_thesis = thesis_rule(lag.K, lag.tau)
        try:
            t_new = delay_aware_rule(K_i, tau_i, th_i)
        except TuningError as exc:
            print(f'K={K:g} tau={tau:g}: delay-aware rule refused: {exc}')
            continue
        rows = [row_of(t_thesis, d_i if d > 0 else 0.0), row_of(t_new, d_i if d > 0 else 0.0)]
        tun = tuning_dict(rows)
        if d == 0.0:
            del tun['d_hat'], tun['g']
        res = batch_closed_loop(cfg, tun, r, seed=seed)
        ratio = res['nrmse'][1] / res['nrmse'][0]
        worst = max(worst, ratio)
        srch = '                 -       -'
        if d > 0:   # the pipeline (ramp + step) needs a deadband to find
            rep = identify_offline(cfg, seed=seed, search=SearchConfig())
            rs = batch_closed_loop(cfg, tunings_of(rep.controller_parameters()), r,
                                   seed=seed)
            ratio_s = rs['nrmse'][0] / res['nrmse'][0]
            worst_search = max(worst_search, ratio_s)
            srch = f'{rs["nrmse"][0]:11.4f}/{rs["hfr"][0]:.4f} {ratio_s:6.3f}'
            ratio = max(ratio, ratio_s)
        v = 'ok' if ratio <= 1.05 else 'WORSE by > 5 %'
        v += '' if feasible(res)[1] or not feasible(res)[0] else ' (infeasible, thesis feasible)'
        name = f'K={K:g} tau={tau:g}' + (f' d={d:g}' if d else '')
        print(f'{name:28s} {K_i:6.3f} {tau_i:6.3f} {th_i:6.3f} '
              f'{t_thesis.omega_cl:6.3f}/{res["nrmse"][0]:.4f}/{res["hfr"][0]:.4f} '
              f'{t_new.omega_cl:9.3f}/{t_new.input_delay:d}/{res["nrmse"][1]:.4f}/'
              f'{res["hfr"][1]:.4f} {res["nrmse"][1] / res["nrmse"][0]:6.3f} {srch}  {v}')
    print(f'worst NRMSE ratio delay-aware / thesis: {worst:.3f}; pipeline with search / thesis: '
          f'{worst_search:.3f}')


# ------------------------------------------------------------------------------ calibration
CAL_TAUS = (0.05, 0.118, 0.2, 0.3, 0.45, 0.8, 1.5)
CAL_THETAS = (0.02, 0.05, 0.1, 0.17, 0.25)
CAL_PMS = (0.0, 5.0, 10.0, 15.0, 20.0, 25.0)


def section_calibrate(r, quick):
    """Closed-loop check of candidate design margins on a (tau, theta) grid."""
    hr('=')
    print('Calibration of the design phase margin: K=0.145, d=0.54 (d_hat = 1.01 d), '
          f'sigma={SIGMA}, seeds 1 and 2 (worst case shown)')
    print('per cell: omega_CL of the rule / NRMSE / HFR / sat%; the thesis row is Table 3.2 on '
          'the same plant (theta = 0 column: no delay)')
    hr('=')
    taus = CAL_TAUS[::2] if quick else CAL_TAUS
    thetas = CAL_THETAS[1::2] if quick else CAL_THETAS
    seeds = (1,) if quick else (1, 2)
    summary = {}
    for tau in taus:
        base = thesis_rule(K_452, tau)
        for theta in (0.0,) + tuple(thetas):
            cands = [('thesis', base)]
            if theta > 0:
                for comp in (False, True):
                    for pm in CAL_PMS:
                        try:
                            t = delay_aware_rule(K_452, tau, theta, compensate_delay=comp,
                                                 phase_margin_deg=pm)
                        except TuningError:
                            continue
                        cands.append((('C' if comp else 'U') + f'{pm:g}', t))
            cfg = PlantConfig(K=K_452, tau=tau, delay=theta, d_pos=D_452, d_neg=D_452,
                              noise_sigma=SIGMA, Ts=TS)
            res = run_rows(cfg, [row_of(t, 1.01 * D_452) for _, t in cands], r, seeds)
            for i, (name, t) in enumerate(cands):
                nr = max(x['nrmse'][i] for x in res)
                hf = max(x['hfr'][i] for x in res)
                sat = max(x['saturation'][i] for x in res)
                summary[(tau, theta, name)] = (t.omega_cl, nr, hf, sat)
    names = ['thesis'] + [v + f'{pm:g}' for v in 'UC' for pm in CAL_PMS]
    for tau in taus:
        print(f'tau = {tau:g} s')
        print(f"  {'theta':>6s} " + ' '.join(f'{n:>24s}' for n in names[:1 + len(CAL_PMS)]))
        for theta in (0.0,) + tuple(thetas):
            cells = []
            for n in names[:1 + len(CAL_PMS)]:
                v = summary.get((tau, theta, n))
                cells.append(f'{v[0]:5.2f}/{v[1]:.3f}/{v[2]:.4f}/{100 * v[3]:4.1f}'
                             if v else ' ' * 24)
            print(f'  {theta:6.2f} ' + ' '.join(f'{c:>24s}' for c in cells))
        for theta in thetas:
            cells = [' ' * 24]
            for n in names[1 + len(CAL_PMS):]:
                v = summary.get((tau, theta, n))
                cells.append(f'{v[0]:5.2f}/{v[1]:.3f}/{v[2]:.4f}/{100 * v[3]:4.1f}'
                             if v else ' ' * 24)
            print(f'  {theta:6.2f} ' + ' '.join(f'{c:>24s}' for c in cells) + '   (compensated)')
    # the criterion: no saturation, and HFR no worse than max(0.01, the thesis loop without delay)
    hr()
    print('criterion per candidate margin: cells with sat >= 2 % or HFR > max(0.01, 1.1 x HFR of '
          'Table 3.2 on the same tau without delay); mean NRMSE over the grid')
    for v in 'UC':
        for pm in CAL_PMS:
            n = v + f'{pm:g}'
            bad, nrs = [], []
            for tau in taus:
                hf0 = summary[(tau, 0.0, 'thesis')][2]
                for theta in thetas:
                    c = summary.get((tau, theta, n))
                    if c is None:
                        bad.append(f'{tau:g}/{theta:g}:refused')
                        continue
                    nrs.append(c[1])
                    if c[3] >= SAT_MAX or c[2] > max(HFR_MAX, 1.1 * hf0):
                        bad.append(f'{tau:g}/{theta:g}')
            print(f'  {n:>4s}: mean NRMSE {np.mean(nrs):.3f}, failing cells {len(bad):2d} '
                  f'{" ".join(bad)}')
    return summary


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='small grids (about a minute)')
    ap.add_argument('--calibrate', action='store_true', help='also run the margin calibration')
    ap.add_argument('--only-calibrate', action='store_true', help='run only the calibration')
    ap.add_argument('--seed', type=int, default=1)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    t, r = sine_sweep(TS)
    print(f'reference: SineSweep() {SineSweep().f0}-{SineSweep().f1} Hz, {t[-1]:g} s, '
          f'{t.size} samples; compensator: practical inverse (3.5), g = {G}; design margins '
          f'{PM_DESIGN_UNCOMPENSATED:g} deg (uncompensated), {PM_DESIGN_COMPENSATED:g} deg '
          '(compensated)')
    if not args.only_calibrate:
        section_failure(r, args.seed)
        K_i, tau_i, th_i, d_i, _ = identify(plant_452(args.seed), args.seed)
        oracle = section_oracle(r, args.seed, args.quick, (round(1.01 * D_452, 4), d_i))
        seeds = (args.seed,) if args.quick else (args.seed, args.seed + 1, args.seed + 2)
        section_rule(r, args.seed, oracle, seeds)
        section_identification(range(args.seed, args.seed + (4 if args.quick else 12)))
        section_search(r, oracle, (args.seed,) if args.quick else
                       tuple(range(args.seed, args.seed + 8)), args.quick)
        section_delay_free(r, args.seed, args.quick)
    if args.calibrate or args.only_calibrate:
        section_calibrate(r, args.quick)
    print(f'total {time.perf_counter() - t0:.0f} s')


if __name__ == '__main__':
    main()
