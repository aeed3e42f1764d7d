"""How late a 100 Hz loop runs while the tuning search computes, in-process or in a subprocess.

Run: ``python bench/bench_search_isolation.py [--repeats N]``. Prints a table; not a test.

The tuner node runs `core.tuning_search` once per tuning: a few seconds of numba's compiled
loop on every core (it releases the GIL), numpy and Python between its blocks. A process that
ran it beside the CAN bridge or the 100 Hz paths would share its cores and its GIL with them,
which is why the tuner runs it in a process of its own. A thread that wakes every 10 ms on
`time.sleep` stands in for such a path; its lateness (wake-up time minus the deadline) is
measured while the search runs in the same process (`search_tuning`) and while it runs in a
spawned process (`search_tuning_in_subprocess`, what the tuner does), beside the same thread
with nothing else running (the baseline, measured in the same run). This VM pauses processes for
tens of milliseconds now and then, so maxima are noisy; compare the percentiles.
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from steertune_ros.core.plant import PlantConfig  # noqa: E402
from steertune_ros.core.tuning_rule import delay_aware_rule  # noqa: E402
from steertune_ros.core.tuning_search import (search_tuning,  # noqa: E402
                                              search_tuning_in_subprocess)

MODEL = PlantConfig(K=0.145, tau=0.11, delay=0.176, d_pos=0.54, d_neg=0.54, noise_sigma=0.002)
PERIOD = 0.01


def _ticker(stop: threading.Event, late: list) -> None:
    deadline = time.perf_counter()
    while not stop.is_set():
        deadline += PERIOD
        wait = deadline - time.perf_counter()
        if wait > 0:
            time.sleep(wait)
        late.append(time.perf_counter() - deadline)


def measure(work) -> tuple:
    """Run `work` while the 100 Hz thread ticks; return (seconds, lateness array in ms)."""
    stop, late = threading.Event(), []
    thread = threading.Thread(target=_ticker, args=(stop, late), daemon=True)
    thread.start()
    t0 = time.perf_counter()
    work()
    elapsed = time.perf_counter() - t0
    stop.set()
    thread.join()
    return elapsed, 1e3 * np.array(late[1:])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeats', type=int, default=2, help='runs of each variant (default 2)')
    a = ap.parse_args(argv)
    if a.repeats < 1:
        ap.error('--repeats must be >= 1')
    rule = delay_aware_rule(MODEL.K, MODEL.tau, MODEL.delay)
    n = int(round(MODEL.delay / MODEL.Ts))
    variants = {
        'baseline (100 Hz thread alone)': lambda: time.sleep(10.0),
        'search in the same process': lambda: search_tuning(MODEL, rule, delay_samples=n),
        'search in a subprocess (tuner)': lambda: search_tuning_in_subprocess(
            MODEL, rule, delay_samples=n),
    }
    print(f'100 Hz sleep loop lateness while the tuning search runs (4.5.2-like model, '
          f'{os.cpu_count()} CPUs, load {os.getloadavg()[0]:.2f}); {a.repeats} runs each, pooled')
    print(f"{'variant':<34} {'wall s':>7} {'ticks':>6} {'p50 ms':>7} {'p99 ms':>7} "
          f"{'p99.9 ms':>8} {'max ms':>7} {'> 20 ms':>7}")
    for name, work in variants.items():
        runs = [measure(work) for _ in range(a.repeats)]
        late = np.concatenate([r[1] for r in runs])
        wall = float(np.median([r[0] for r in runs]))
        print(f'{name:<34} {wall:7.1f} {late.size:6d} {np.median(late):7.2f} '
              f'{np.percentile(late, 99):7.2f} {np.percentile(late, 99.9):8.2f} '
              f'{late.max():7.1f} {int(np.sum(late > 20.0)):7d}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
