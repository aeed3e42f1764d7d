"""Compiled per-column loop of :func:`~steertune_ros.core.simulate.batch_closed_loop`.

The closed loop of one candidate tuning is a scalar recurrence (ESO, control law, deadband
compensator, valve deadband with hysteresis, delayed ZOH plant, mechanical stops) over some
20 000 samples; the tuning search runs thousands of them. Vectorised numpy runs all columns in
lockstep, but pays a dozen array operations per sample from the Python loop. Here numba
compiles the recurrence once (cached on disk, so only the first run on a machine pays the
compile) and runs each column to the end with its state in registers.

The operations and their order are those of ``ErrorAdrc.step``, ``HysteresisInverse``,
``Deadband.practical_inverse`` and ``SteeringPlant.step`` (as vectorised by ``simulate``), so a
column agrees with the scalar run bit for bit (``test/core/test_batch_kernel.py``). Without
numba the vectorised numpy loop runs instead (``simulate.ENGINES``).
"""

from __future__ import annotations

import math
import os

import numpy as np

try:
    import numba
    from numba import prange
except ImportError:          # pragma: no cover - numba is a requirement; this is the fallback
    numba = None
    prange = range

if numba is not None and "NUMBA_THREADING_LAYER" not in os.environ:
    # threads that sleep between parallel loops: OpenMP's spin-wait would keep taking a core
    # from the FFT that follows, and from the 100 Hz nodes on the same computer
    numba.config.THREADING_LAYER = "workqueue"

__all__ = ['AVAILABLE', 'run_columns']

AVAILABLE = numba is not None
"""True where numba is installed (the compiled loop can run)."""

# compensator modes
NONE, INVERSE, HYSTERESIS = 0, 1, 2


def _inverse(u, d_pos, d_neg, gain_pos, gain_neg, g, v_max):
    """Eq. (3.5) for one sample, the operations of
    ``deadband.practical_inverse_of`` (the compiled kernel runs it sample by sample).

    The window is ``d * (u / g)``, which is exactly ``d`` at ``u = g`` (``(d / g) * u`` can
    round past the deadband). Every branch is computed and one selected: the command crosses
    the window at random under noise, and a mispredicted jump costs more than the arithmetic.
    """
    pos = d_pos + (u - g) * gain_pos
    neg = -d_neg + (u + g) * gain_neg
    win = (d_pos if u >= 0.0 else d_neg) * (u / g)
    v = pos if u > g else (neg if u < -g else win)
    return min(max(v, -v_max), v_max)


def _columns(r, noise, noise_row, sigma,
             order, A, B, L, Kd, b0, u_min, u_max, c_delay,
             mode, scaled, scale_pos, scale_neg, g, start, stop,
             P, G0, G1, p_delay, plant_band, g_min, g_max, v_max,
             sat_top, sat_bottom, is_start, end_window, span, peaks, dt, stop_count,
             nrmse, saturated, U, Y, ANGLE, UV):
    """Run every column m to the end; write its NRMSE and saturated-sample count.

    A column whose saturated-sample count reaches `stop_count` stops there: its NRMSE is then
    inf and its count `stop_count` (a search that rejects such tunings needs no more of them).

    ``U`` (M, n) receives u_comp when it has n columns, ``Y``, ``ANGLE`` and ``UV`` the other
    signals when they do (else they are (0, 0) placeholders). Columns run in parallel. Each
    column's coefficients and state are local scalars (an array access costs an index check),
    and what the noise decides (window, direction, latch, band) is selected, not branched on
    (a mispredicted jump costs more than the arithmetic).
    """
    n = r.size
    M = b0.size
    keep_u = U.shape[1] == n
    keep_signals = Y.shape[1] == n
    n_windows = span.size
    hysteresis = mode == HYSTERESIS
    for m in prange(M):
        # controller (ErrorAdrc.step): ESO state; a ring of u_lim whose slot of u_lim(k) holds
        # u_lim(k-1-delay) when it is read
        a00, a01, a02 = A[m, 0, 0], A[m, 0, 1], A[m, 0, 2]
        a10, a11, a12 = A[m, 1, 0], A[m, 1, 1], A[m, 1, 2]
        a20, a21, a22 = A[m, 2, 0], A[m, 2, 1], A[m, 2, 2]
        be0, be1, be2 = B[m, 0], B[m, 1], B[m, 2]
        l0, l1, l2 = L[m, 0], L[m, 1], L[m, 2]
        k0, k1 = Kd[m, 0], Kd[m, 1]
        bm, lo_u, hi_u = b0[m], u_min[m], u_max[m]
        top, bottom = sat_top[m], sat_bottom[m]
        c_len = c_delay[m] + 1
        c_hist = np.zeros(c_len)
        c_slot = 0
        x0 = x1 = x2 = 0.0
        # compensator (HysteresisInverse and eq. 3.5)
        gm, sp, sn = g[m], scale_pos[m], scale_neg[m]
        d0, d1, d2, d3 = start[m, 0], start[m, 1], start[m, 2], start[m, 3]
        h0, h1, h2, h3 = stop[m, 0], stop[m, 1], stop[m, 2], stop[m, 3]
        use_stop = False
        prev = 0.0
        # plant (SteeringPlant): angle, rate, valve latches; a ring of u_LTI whose slot of
        # step k is k mod p_len, with u_LTI[k-m-1] one slot and u_LTI[k-m] two slots ahead
        p11, p12, p21, p22 = P[m, 0], P[m, 1], P[m, 2], P[m, 3]
        g00, g01, g10, g11 = G0[m, 0], G0[m, 1], G1[m, 0], G1[m, 1]
        dp, dn, s_pos, s_neg = plant_band[m, 0], plant_band[m, 1], plant_band[m, 2], \
            plant_band[m, 3]
        gain_p, gain_n = plant_band[m, 4], plant_band[m, 5]
        gmin, gmax = g_min[m], g_max[m]
        p_len = p_delay[m] + 2
        p_hist = np.zeros(p_len)
        p_slot = 0
        y1 = y2 = 0.0
        open_pos = open_neg = False
        sig = sigma[m]
        z = noise[noise_row[m]]
        # online NRMSE (3.10)
        acc = total = e2_prev = 0.0
        active = False
        count = 0
        stopped = False
        for k in range(n):
            angle = y1
            y = angle + sig * z[k]
            rk = r[k]
            e = rk - y
            uf = c_hist[c_slot]
            if order == 2:
                n0 = a00 * x0 + a01 * x1 + a02 * x2 - be0 * uf + l0 * e
                n1 = a10 * x0 + a11 * x1 + a12 * x2 - be1 * uf + l1 * e
                n2 = a20 * x0 + a21 * x1 + a22 * x2 - be2 * uf + l2 * e
                x0, x1, x2 = n0, n1, n2
                u = (k0 * n0 + k1 * n1 + n2) / bm
            else:
                n0 = a00 * x0 + a01 * x1 - be0 * uf + l0 * e
                n1 = a10 * x0 + a11 * x1 - be1 * uf + l1 * e
                x0, x1 = n0, n1
                u = (k0 * n0 + n1) / bm
            u = min(max(u, lo_u), hi_u)
            c_hist[c_slot] = u
            c_slot += 1
            c_slot = 0 if c_slot == c_len else c_slot
            count += (u >= top) | (u <= bottom)
            if count >= stop_count:
                stopped = True
                break
            if keep_u:
                U[m, k] = u
            err = rk - angle
            e2 = err * err
            if active:
                acc += 0.5 * (e2 + e2_prev) * dt
                j = end_window[k]
                if j >= 0:
                    total += math.sqrt(acc / span[j]) / peaks[j]
                    active = False
            if is_start[k]:
                acc = 0.0
                active = True
            e2_prev = e2
            if mode == NONE:
                uv = v_max * u
            else:
                uc = u * (sp if u > 0.0 else sn) if scaled else u
                uc = min(max(uc, -1.0), 1.0)
                if hysteresis:
                    if k > 0:               # (& and |: no jumps on what the noise decides)
                        a = abs(uc)
                        b = abs(prev)
                        # moving on (not at rest: no zero, no sign change), not growing,
                        # and shrinking or already on the stop band
                        use_stop = (uc != 0.0) & (prev != 0.0) & ((uc > 0.0) == (prev > 0.0)) \
                            & (a <= b) & ((a < b) | use_stop)
                    prev = uc
                uv = _inverse(uc, h0 if use_stop else d0, h1 if use_stop else d1,
                              h2 if use_stop else d2, h3 if use_stop else d3, gm, v_max)
            if keep_signals:
                Y[m, k] = y
                ANGLE[m, k] = angle
                UV[m, k] = uv
            if k < n - 1:
                w = min(max(uv, -v_max), v_max)
                open_pos = (w > dp) | (open_pos & (w > s_pos))
                open_neg = (w < -dn) | (open_neg & (w < -s_neg))
                # one division: the operands of the open side, selected
                lti = ((w - s_pos) if open_pos else (w + s_neg)) / \
                    (gain_p if open_pos else gain_n)
                lti = lti if open_pos | open_neg else 0.0
                p_hist[p_slot] = lti
                i1 = p_slot + 1
                i1 = i1 - p_len if i1 >= p_len else i1
                i0 = i1 + 1
                i0 = i0 - p_len if i0 >= p_len else i0
                p_slot = i1
                u0 = p_hist[i0]
                u1 = p_hist[i1]
                m1 = p11 * y1 + p12 * y2 + g00 * u0 + g10 * u1
                m2 = p21 * y1 + p22 * y2 + g01 * u0 + g11 * u1
                if m1 > gmax:
                    m1 = gmax
                    m2 = 0.0
                elif m1 < gmin:
                    m1 = gmin
                    m2 = 0.0
                y1, y2 = m1, m2
        nrmse[m] = math.inf if stopped else total / n_windows
        saturated[m] = count


if numba is not None:
    _inverse = numba.njit(cache=True, inline='always')(_inverse)
    _columns = numba.njit(cache=True, parallel=True, nogil=True)(_columns)


def run_columns(**arrays) -> None:
    """Run the compiled loop on prepared arrays (see ``simulate._run_group_compiled``)."""
    if numba is None:
        raise RuntimeError('numba is not installed: use the numpy engine')
    _columns(**arrays)
