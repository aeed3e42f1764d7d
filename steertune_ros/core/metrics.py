"""Closed-loop scoring metrics of the thesis (Section 3.5.2.2): NRMSE and HFR."""

from __future__ import annotations

import math

import numpy as np
import scipy.fft

from .checks import real_number

__all__ = [
    'MetricsError',
    'half_period_windows',
    'nrmse_per_half_period',
    'nrmse',
    'hfr',
    'hfr_cutoff',
    'hfr_of_rows',
    'NRMSE_MAX',
    'HFR_MAX',
    'SATURATED',
    'SATURATION_MAX',
    'validation_metrics',
    'validation_misses',
]

NRMSE_MAX = 0.5
"""Largest NRMSE (3.11) of a validation sweep that counts as tracking (thesis 3.5.2.3)."""
HFR_MAX = 0.01
"""Largest HFR (3.12) of a validation sweep's controller output (thesis 3.5.2.3)."""
SATURATED = 0.999
"""A valve command at or beyond this fraction of V_max counts as at the valve limit."""
SATURATION_MAX = 0.02
"""A validated sweep has fewer than this fraction of its samples at the valve limit."""


class MetricsError(ValueError):
    """Signals that cannot be scored."""


def _as_1d(name: str, a, min_len: int = 2) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim != 1:
        raise MetricsError(f'{name} must be 1-D, got shape {arr.shape}')
    if arr.size < min_len:
        raise MetricsError(f'{name} needs at least {min_len} samples, got {arr.size}')
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise MetricsError(f'{name} contains NaN or inf (first at index {bad})')
    return arr


def _check_time(t: np.ndarray) -> None:
    if not np.all(np.diff(t) > 0.0):
        raise MetricsError('t must be strictly increasing')


def half_period_windows(t, r) -> list:
    """Return the index windows between consecutive zero crossings of r.

    A crossing is placed on a sample, without interpolation: for a sign
    change between samples i and i+1 it is the sample with the smaller
    :math:`|r|` (ties: i), so a boundary is off the true crossing by at most
    half a sample.  Samples with :math:`|r| \\le 10^{-12}\\max|r|` count as
    exact zeros (so a sampled sine whose crossing lands on a sample, up to
    rounding, is split there).  A run of zeros contributes its first and last
    sample as boundaries (only the last at the start of the signal, only the
    first at its end); a window containing only zeros is dropped.  Samples
    before the first and after the last boundary (partial half-periods) are
    not part of any window.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing sample times.
    r : array_like, shape (n,)
        Reference.

    Returns
    -------
    list of (int, int)
        Inclusive index pairs ``(i0, i1)``, ``i0 < i1``, in time order;
        window k spans ``t[i0]..t[i1]``.

    Raises
    ------
    MetricsError
        On bad shapes, non-finite values, or non-increasing t.
    """
    t = _as_1d('t', t)
    r = _as_1d('r', r)
    if t.shape != r.shape:
        raise MetricsError(f't and r must have the same length, got {t.size} and {r.size}')
    _check_time(t)
    n = r.size
    r = np.where(np.abs(r) <= 1e-12 * np.max(np.abs(r)), 0.0, r)
    bounds = set()
    sc = np.flatnonzero(r[:-1] * r[1:] < 0.0)
    nearer_next = np.abs(r[sc + 1]) < np.abs(r[sc])
    bounds.update((sc + nearer_next).tolist())
    zero = r == 0.0
    if zero.any():
        z = zero.astype(np.int8)
        edges = np.diff(np.concatenate(([0], z, [0])))
        starts = np.flatnonzero(edges == 1)
        ends = np.flatnonzero(edges == -1) - 1
        for a, b in zip(starts.tolist(), ends.tolist()):
            if a > 0:
                bounds.add(a)
            if b < n - 1:
                bounds.add(b)
    b = sorted(bounds)
    windows = []
    for i0, i1 in zip(b[:-1], b[1:]):
        if np.any(r[i0:i1 + 1] != 0.0):
            windows.append((i0, i1))
    return windows


def nrmse_per_half_period(t, r, y) -> np.ndarray:
    """Return the normalised RMS tracking error of each reference half-period (3.10).

    .. math::

        \\mathrm{NRMSE}_k = \\frac{1}{\\max_{t \\in W_k}|r(t)|}
        \\sqrt{\\frac{1}{t_{k+1} - t_k}\\int_{t_k}^{t_{k+1}} (r(t) - y(t))^2 dt}

    The integral is the trapezoid rule over the samples of window
    :math:`W_k` (see :func:`half_period_windows` for the windows).

    Parameters
    ----------
    t, r, y : array_like, shape (n,)
        Sample times (strictly increasing), reference and output.

    Returns
    -------
    ndarray, shape (M,)
        One value per half-period.

    Raises
    ------
    MetricsError
        On bad input or if r has no complete half-period.
    """
    t = _as_1d('t', t)
    r = _as_1d('r', r)
    y = _as_1d('y', y)
    if not t.shape == r.shape == y.shape:
        raise MetricsError(f't, r, y must have the same length, got {t.size}, {r.size}, {y.size}')
    windows = half_period_windows(t, r)
    if not windows:
        raise MetricsError('r has no complete half-period (needs at least two zero crossings)')
    e2 = (r - y) ** 2
    out = np.empty(len(windows))
    for k, (i0, i1) in enumerate(windows):
        tt = t[i0:i1 + 1]
        ee = e2[i0:i1 + 1]
        integral = float(np.sum(0.5 * (ee[1:] + ee[:-1]) * np.diff(tt)))
        peak = float(np.max(np.abs(r[i0:i1 + 1])))
        out[k] = math.sqrt(integral / (tt[-1] - tt[0])) / peak
    return out


def nrmse(t, r, y) -> float:
    """Return the mean of the per-half-period NRMSE over the run (3.11).

    .. math::

        \\mathrm{NRMSE} = \\frac{1}{M}\\sum_{k=0}^{M-1}\\mathrm{NRMSE}_k

    Parameters
    ----------
    t, r, y : array_like, shape (n,)
        Sample times, reference and output.

    Returns
    -------
    float

    Raises
    ------
    MetricsError
        As :func:`nrmse_per_half_period`.
    """
    return float(np.mean(nrmse_per_half_period(t, r, y)))


def hfr_cutoff(f_ref_max: float) -> float:
    """Return the HFR cutoff :math:`f_c = 2 f_{ref,max}` in Hz (thesis: 0.6 Hz)."""
    return 2.0 * real_number("f_ref_max", f_ref_max, MetricsError, lo=0.0, lo_open=True)


def hfr(u, Ts: float, f_c: float) -> float:
    """Return the fraction of the control-signal energy above f_c (3.12).

    .. math::

        \\mathrm{HFR} = \\frac{\\int_{f_c}^{f_{Nyq}} |U(f)|^2 df}
                             {\\int_0^{f_{Nyq}} |U(f)|^2 df}

    U is the real DFT of the whole record (no window, no detrending: the
    mean of u counts as energy at 0 Hz).  The one-sided spectrum is weighted
    so that it sums to the signal energy (Parseval): bins strictly between 0
    and Nyquist count twice, the 0 Hz and Nyquist bins once.  Bins with
    frequency strictly above f_c form the numerator (a bin within a relative
    1e-9 of f_c counts as below).  An all-zero u has no
    energy anywhere and is given HFR = 0.0 (no high-frequency effort).

    Parameters
    ----------
    u : array_like, shape (n,)
        Control signal sampled every Ts, n >= 2.
    Ts : float
        Sample time in s, > 0.
    f_c : float
        Cutoff in Hz, 0 < f_c < 1/(2 Ts); see :func:`hfr_cutoff`.

    Returns
    -------
    float
        Ratio in [0, 1].

    Raises
    ------
    MetricsError
        On non-finite or too short u, or Ts/f_c out of range.
    """
    u = _as_1d('u', u)
    Ts = real_number("Ts", Ts, MetricsError, lo=0.0, lo_open=True)
    f_c = real_number("f_c", f_c, MetricsError)
    f_nyq = 0.5 / Ts
    if not 0.0 < f_c < f_nyq:
        raise MetricsError(f'f_c must be in (0, f_Nyq={f_nyq:g} Hz), got {f_c}')
    return float(hfr_of_rows(u[np.newaxis, :], Ts, f_c)[0])


def hfr_of_rows(U: np.ndarray, Ts: float, f_c: float) -> np.ndarray:
    """:func:`hfr` of each row of `U` (shape (M, n), checked by the caller), shape (M,).

    The rows' spectra are computed in parallel over the rows, on every core (scipy.fft).
    """
    n = U.shape[1]
    P = np.abs(scipy.fft.rfft(U, axis=1, workers=-1)) ** 2
    w = np.full(P.shape[1], 2.0)
    w[0] = 1.0
    if n % 2 == 0:
        w[-1] = 1.0
    P *= w
    total = P.sum(axis=1)
    # bin k sits at k/(n Ts); compare indices so a bin on f_c is not split by rounding
    high = np.arange(P.shape[1]) > f_c * n * Ts * (1.0 + 1e-9)
    hi = P[:, high].sum(axis=1)
    with np.errstate(invalid='ignore', divide='ignore'):
        return np.where(total > 0.0, hi / np.where(total > 0.0, total, 1.0), 0.0)


def validation_metrics(samples, f_ref_max: float) -> dict:
    """NRMSE (3.11), HFR (3.12) and valve-limit fraction of a sweep's samples.

    `samples` are rows ``(t, reference, angle, u_comp, u_valve)`` (the controller's output
    fields); the HFR is of the controller output ``u_comp`` above `hfr_cutoff` (`f_ref_max`),
    the valve-limit fraction of ``|u_valve| >= SATURATED``. Returns the values and whether
    they meet `NRMSE_MAX` and `HFR_MAX`; raises `MetricsError` for fewer than 10 samples.
    """
    data = np.asarray(samples, dtype=float)
    if data.ndim != 2 or data.shape[0] < 10 or data.shape[1] < 5:
        raise MetricsError('the sweep produced too few samples')
    t, r, y, u = data[:, 0], data[:, 1], data[:, 2], data[:, 3]
    Ts = float(np.median(np.diff(t)))
    e = nrmse(t, r, y)
    h = hfr(u, Ts, hfr_cutoff(f_ref_max))
    sat = float(np.mean(np.abs(data[:, 4]) >= SATURATED))
    return {'nrmse': float(e), 'hfr': float(h), 'saturation': sat, 'samples': int(len(t)),
            'nrmse_ok': bool(e <= NRMSE_MAX), 'hfr_ok': bool(h <= HFR_MAX)}


def validation_misses(result: dict) -> list:
    """What a `validation_metrics` result misses of a validated sweep: HFR <= `HFR_MAX` and
    fewer than `SATURATION_MAX` of the samples at the valve limit (the NRMSE is reported
    against `NRMSE_MAX`, not required). Empty when validated; a result without scores
    (``error``) misses them all."""
    if result.get('hfr') is None or result.get('saturation') is None:
        return [f"no score: {result.get('error', 'the sweep was not scored')}"]
    misses = []
    if not result['hfr'] <= HFR_MAX:
        misses.append(f"HFR {result['hfr']:.4f} > {HFR_MAX}")
    if not result['saturation'] < SATURATION_MAX:
        misses.append(f"{100 * result['saturation']:.1f} % of samples at the valve limit "
                      f"(< {100 * SATURATION_MAX:g} %)")
    return misses
