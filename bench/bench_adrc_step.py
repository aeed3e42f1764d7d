"""Benchmark the cost of one ADRC step (scalar and batch) against plain-Python baselines.

Run: ``python bench/bench_adrc_step.py``.  Prints a table; not part of the test suite.
"""

import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from steertune_ros.core.adrc import AdrcParams, BatchErrorAdrc, ErrorAdrc  # noqa: E402

STEPS = 100_000
REPEATS = 7
BATCH_M = 1000
BATCH_STEPS = 2_000


def _signals(n):
    k = np.arange(n)
    r = (0.3 * np.sin(2 * math.pi * 0.1 * k * 0.01)).tolist()
    y = (0.3 * np.sin(2 * math.pi * 0.1 * k * 0.01 - 0.05)).tolist()
    return r, y


def _time_loop(fn, R, Y):
    """Median seconds per call of fn(r, y) over REPEATS passes of the input lists."""
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        for r, y in zip(R, Y):
            fn(r, y)
        times.append(time.perf_counter() - t0)
    return statistics.median(times) / len(R)


def _trivial(r, y):
    return r - y


def _plain_order2(ctrl):
    """The same order-2 equations as bare float arithmetic in a closure (no checks)."""
    A = [float(v) for v in ctrl.A_eso.ravel()]
    b = [float(v) for v in ctrl.b_eso]
    l = [float(v) for v in ctrl.l_d]
    k = [float(v) for v in ctrl.k_d]
    b0, lo, hi = ctrl.params.b0, ctrl.params.u_min, ctrl.params.u_max
    s = [0.0, 0.0, 0.0, 0.0]     # x1, x2, x3, u_prev

    def step(r, y):
        e = r - y
        x1, x2, x3, up = s
        n1 = A[0] * x1 + A[1] * x2 + A[2] * x3 - b[0] * up + l[0] * e
        n2 = A[3] * x1 + A[4] * x2 + A[5] * x3 - b[1] * up + l[1] * e
        n3 = A[6] * x1 + A[7] * x2 + A[8] * x3 - b[2] * up + l[2] * e
        u = (k[0] * n1 + k[1] * n2 + n3) / b0
        u = hi if u > hi else (lo if u < lo else u)
        s[0], s[1], s[2], s[3] = n1, n2, n3, u
        return u
    return step


def main():
    R, Y = _signals(STEPS)
    rows = []
    t_trivial = _time_loop(_trivial, R, Y)
    rows.append(('trivial fn call r - y (loop baseline)', t_trivial, None))
    p2 = AdrcParams(order=2, b0=1.0, omega_cl=2.0, k_eso=3.0)
    plain = _plain_order2(ErrorAdrc(p2))
    t_plain = _time_loop(plain, R, Y)
    rows.append(('plain-float order-2 closure (baseline)', t_plain, None))
    for order in (1, 2):
        ctrl = ErrorAdrc(AdrcParams(order=order, b0=1.0, omega_cl=2.0, k_eso=5.0))
        rows.append((f'ErrorAdrc.step order {order}', _time_loop(ctrl.step, R, Y), t_plain))
    ctrl = ErrorAdrc(AdrcParams(order=2, b0=1.0, omega_cl=2.0, k_eso=5.0, input_delay=5))
    rows.append(('ErrorAdrc.step order 2, input_delay=5', _time_loop(ctrl.step, R, Y), t_plain))

    print(f'ADRC step cost: median of {REPEATS} x {STEPS} steps, Python {sys.version.split()[0]}, '
          f'numpy {np.__version__}')
    print(f'{"variant":<42} {"us/step":>9} {"x plain":>8} {"x trivial":>10}')
    for name, t, ref in rows:
        ratio = f'{t / ref:8.2f}' if ref else f'{"-":>8}'
        print(f'{name:<42} {t * 1e6:9.3f} {ratio} {t / t_trivial:10.2f}')

    print()
    print(f'BatchErrorAdrc: M={BATCH_M}, median of {REPEATS} x {BATCH_STEPS} steps')
    print(f'{"variant":<42} {"us/step":>9} {"us/set":>8} {"vs scalar":>10}')
    rng = np.random.default_rng(0)
    for order in (1, 2):
        for delay in (0, 3):
            batch = BatchErrorAdrc.from_arrays(
                order, b0=rng.uniform(0.1, 2.0, BATCH_M), omega_cl=rng.uniform(0.5, 6.0, BATCH_M),
                k_eso=rng.uniform(3.0, 5.0, BATCH_M), input_delay=delay)
            yv = [np.full(BATCH_M, y) for y in Y[:BATCH_STEPS]]
            times = []
            for _ in range(REPEATS):
                t0 = time.perf_counter()
                for r, y in zip(R, yv):
                    batch.step(r, y)
                times.append(time.perf_counter() - t0)
            t = statistics.median(times) / BATCH_STEPS
            t_scalar = next(tt for name, tt, _ in rows if name == f'ErrorAdrc.step order {order}')
            print(f'{f"batch order {order}, input_delay={delay}":<42} {t * 1e6:9.1f} '
                  f'{t / BATCH_M * 1e6:8.4f} {t_scalar / (t / BATCH_M):9.1f}x')


if __name__ == '__main__':
    main()
