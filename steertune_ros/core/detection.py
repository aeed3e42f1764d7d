"""Decisions an experiment makes on noisy samples: noise level, motion, standstill.

Every decision is a test against the sensor noise the experiment measured at standstill, sized so
that noise alone triggers it with a probability below `FALSE_ALARM` over a whole experiment, and
no decision rests on one sample.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy import stats

__all__ = [
    "FALSE_ALARM",
    "MOTION_WINDOW",
    "noise_at_rest",
    "critical_z",
    "motion_threshold",
    "slope_standard_error",
    "samples_for_slope",
]

FALSE_ALARM = 1e-4
"""Probability that sensor noise alone triggers a decision over one experiment."""

MOTION_WINDOW = 20
"""Samples averaged by a motion or polarity decision."""


def noise_at_rest(t, y) -> float:
    """Standard deviation of the angle about its least-squares line [rad] (``ddof = 2``).

    Measured on samples at standstill (zero valve), where the angle is a constant (or a slow
    drift) plus white sensor noise.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.size < 3:
        return 0.0
    tc = t - t.mean()
    den = float(tc @ tc)
    slope = float(tc @ (y - y.mean())) / den if den > 0 else 0.0
    r = y - y.mean() - slope * tc
    return float(math.sqrt(float(r @ r) / (t.size - 2)))


@functools.lru_cache(maxsize=256)
def critical_z(n_tests: float, alpha: float = FALSE_ALARM) -> float:
    """One-sided normal quantile for family-wise level `alpha` over `n_tests` tests (Bonferroni)."""
    return float(stats.norm.isf(alpha / max(float(n_tests), 1.0)))


def motion_threshold(sigma: float, n_window: int, n_baseline: int, duration: float, Ts: float,
                     floor: float = 0.0, alpha: float = FALSE_ALARM) -> float:
    """Smallest change of a `n_window`-sample mean from an `n_baseline`-sample baseline that counts
    as motion [rad].

    The difference of the two means has standard deviation
    ``sigma sqrt(1/n_window + 1/n_baseline)``; over an experiment of `duration` seconds there are
    about ``duration / (n_window Ts)`` independent windows, so the threshold is that deviation
    times `critical_z` for as many tests, and never below `floor`.
    """
    n_tests = max(1.0, duration / (max(n_window, 1) * Ts))
    sd = sigma * math.sqrt(1.0 / max(n_window, 1) + 1.0 / max(n_baseline, 1))
    return max(floor, critical_z(n_tests, alpha) * sd)


def slope_standard_error(sigma: float, n: int, Ts: float) -> float:
    """Standard error of a least-squares slope over `n` samples `Ts` apart with white noise
    `sigma` [rad/s]: ``sigma sqrt(12 / (n (n^2 - 1))) / Ts``."""
    if n < 3:
        return math.inf
    return sigma * math.sqrt(12.0 / (n * (n * n - 1.0))) / Ts


def samples_for_slope(sigma: float, se_max: float, Ts: float, duration_max: float) -> int:
    """Fewest samples whose least-squares slope has a standard error of at most `se_max` at
    noise `sigma` (`slope_standard_error`, with ``n^2 - 1 ~ n^2``), capped at `duration_max`."""
    cap = max(3, int(math.ceil(duration_max / Ts)))
    if sigma <= 0.0:
        return 3
    n = int(math.ceil((12.0 * sigma * sigma / (se_max * se_max * Ts * Ts)) ** (1.0 / 3.0)))
    return min(max(n, 3), cap)
