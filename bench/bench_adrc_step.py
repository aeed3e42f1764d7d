"""Benchmark the cost of one ADRC step, and of one closed-loop sample, scalar and compiled.

Run: ``python bench/bench_adrc_step.py``.  Prints a table; not part of the test suite.

`ErrorAdrc.step` (what the 100 Hz controller node runs) against the same order-2 equations
typed out as bare float arithmetic in a closure and against a trivial function call, all in
the same run. Then one closed-loop sample (ESO, deadband compensator with hysteresis, valve,
delayed plant) through the scalar objects (`simulate_closed_loop`) against the same equations
compiled into the tuning search's loop (`batch_closed_loop`, 1000 tunings, no HFR), per
tuning and sample.
"""

import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from steertune_ros.core.adrc import AdrcParams, ErrorAdrc  # noqa: E402
from steertune_ros.core.deadband import Deadband, HysteresisInverse  # noqa: E402
from steertune_ros.core.plant import PlantConfig, SteeringPlant  # noqa: E402
from steertune_ros.core.reference import sine_sweep  # noqa: E402
from steertune_ros.core.simulate import batch_closed_loop, simulate_closed_loop  # noqa: E402

STEPS = 100_000
REPEATS = 7
BATCH_M = 1000
LOOP_SECONDS = 200.0
PLANT = PlantConfig(K=0.145, tau=0.118, delay=0.17, d_pos=0.54, d_neg=0.54, d_stop_pos=0.5,
                    d_stop_neg=0.5, noise_sigma=0.002, seed=5)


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
    _closed_loop_rows()


def _closed_loop_rows():
    r = sine_sweep(PLANT.Ts, duration=LOOP_SECONDS)[1]
    p = AdrcParams(order=1, b0=0.29, omega_cl=5.0, k_eso=2.5, input_delay=17)
    times = []
    for _ in range(3):
        inverse = HysteresisInverse(Deadband(0.54, 0.54, 1.0), Deadband(0.5, 0.5, 1.0))
        t0 = time.perf_counter()
        simulate_closed_loop(SteeringPlant(PLANT), ErrorAdrc(p), r, compensator=inverse)
        times.append(time.perf_counter() - t0)
    t_scalar = statistics.median(times) / r.size
    rng = np.random.default_rng(0)
    tunings = dict(order=1, b0=rng.uniform(0.1, 2.0, BATCH_M),
                   omega_cl=rng.uniform(0.5, 8.0, BATCH_M), k_eso=rng.uniform(2.0, 6.0, BATCH_M),
                   input_delay=rng.integers(0, 19, BATCH_M), d_hat=0.54, d_stop=0.5)
    batch_closed_loop(PLANT, {**tunings, 'b0': 0.29, 'omega_cl': 5.0, 'k_eso': 2.5,
                              'input_delay': 17}, r, hfr=False)       # compiled / loaded
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        batch_closed_loop(PLANT, tunings, r, hfr=False)
        times.append(time.perf_counter() - t0)
    t_batch = statistics.median(times) / (r.size * BATCH_M)
    print(f'One closed-loop sample ({LOOP_SECONDS:.0f} s sweep, order 1, hysteresis inverse, '
          f'delay 0.17 s), median of 3')
    print(f'{"variant":<42} {"us/sample":>9} {"x scalar":>8}')
    print(f'{"scalar objects (simulate_closed_loop)":<42} {t_scalar * 1e6:9.3f} {1.0:8.2f}')
    print(f'{f"compiled loop, {BATCH_M} tunings":<42} {t_batch * 1e6:9.4f} '
          f'{t_batch / t_scalar:8.4f}')


if __name__ == '__main__':
    main()
