"""The per-sample equations of the closed loop, one function each, and the compiled loop.

Controller (`adrc.ErrorAdrc`), deadband compensators (`deadband.Deadband.practical_inverse`,
`deadband.HysteresisInverse`, `deadband.direction_gain`) and plant (`plant.SteeringPlant`)
call these functions sample by sample. `run_columns`, the loop of
:func:`~steertune_ros.core.simulate.batch_closed_loop`, runs the same functions compiled by
numba for thousands of candidate tunings at once (the tuning search). So a tuning's simulated
closed loop and the objects that run it on the vehicle or in the simulated vehicle follow one
set of equations, operation for operation, and agree bit for bit.

Every equation takes and returns plain floats and booleans (tuples of floats for the
coefficients) and uses only arithmetic, comparisons, ``min`` and ``max``: numba compiles it
into the loop (``register_jitable``, on the first `run_columns`), and from Python it is an
ordinary function call. What the
measurement noise decides (a window, a direction, a latch) is computed as a selection rather
than a branch, which keeps the compiled loop free of mispredicted jumps; the result is the same.

The loop and the equations share this file because numba's disk cache of the compiled loop is
keyed on the file that defines it: an edited equation then always recompiles the loop.
"""

from __future__ import annotations

import functools
import importlib.util
import math
import os

import numpy as np

__all__ = [
    'COMPILED',
    'run_columns',
    'saturate',
    'eso_step_1',
    'eso_step_2',
    'practical_inverse',
    'direction_scale',
    'uses_stop_band',
    'valve',
    'zoh_step',
]

COMPILED = importlib.util.find_spec("numba") is not None
"""True where numba is installed: `run_columns` runs compiled (else as plain Python). numba is
imported on the first `run_columns`, so the processes that only step the equations (the
controller node, the simulated vehicle) never load it."""

prange = range
"""The loop over columns: numba's parallel range once `run_columns` has compiled the loop."""

# compensator modes of `run_columns`
NONE, INVERSE, HYSTERESIS = 0, 1, 2


def saturate(u, lower, upper):
    """``u`` clipped to ``[lower, upper]`` (2.36)."""
    return min(max(u, lower), upper)


def eso_step_1(coef, x0, x1, u_fed, e):
    """One sample of the first-order error-based ADRC: ESO update (2.30), law (2.22), (2.36).

    Parameters
    ----------
    coef : tuple of 12 floats
        ``A_ESO`` row-major (4), ``b_ESO`` (2), ``l_d`` (2), ``k_d`` (1), ``b0``, ``u_min``,
        ``u_max``.
    x0, x1 : float
        Observer state :math:`\\hat x(k-1)`.
    u_fed : float
        Command fed to the observer, :math:`u_{lim}(k-1-n)`.
    e : float
        Tracking error ``r(k) - y(k)``.

    Returns
    -------
    tuple of float
        :math:`\\hat x(k)` (two floats) and :math:`u_{lim}(k)`.
    """
    a00, a01, a10, a11, be0, be1, l0, l1, k0, b0, u_min, u_max = coef
    n0 = a00 * x0 + a01 * x1 - be0 * u_fed + l0 * e
    n1 = a10 * x0 + a11 * x1 - be1 * u_fed + l1 * e
    return n0, n1, saturate((k0 * n0 + n1) / b0, u_min, u_max)


def eso_step_2(coef, x0, x1, x2, u_fed, e):
    """One sample of the second-order error-based ADRC, as `eso_step_1`.

    ``coef`` holds 20 floats: ``A_ESO`` row-major (9), ``b_ESO`` (3), ``l_d`` (3), ``k_d``
    (2), ``b0``, ``u_min``, ``u_max``. Returns :math:`\\hat x(k)` (three floats) and
    :math:`u_{lim}(k)`.
    """
    (a00, a01, a02, a10, a11, a12, a20, a21, a22,
     be0, be1, be2, l0, l1, l2, k0, k1, b0, u_min, u_max) = coef
    n0 = a00 * x0 + a01 * x1 + a02 * x2 - be0 * u_fed + l0 * e
    n1 = a10 * x0 + a11 * x1 + a12 * x2 - be1 * u_fed + l1 * e
    n2 = a20 * x0 + a21 * x1 + a22 * x2 - be2 * u_fed + l2 * e
    return n0, n1, n2, saturate((k0 * n0 + k1 * n1 + n2) / b0, u_min, u_max)


def practical_inverse(u, d_pos, d_neg, gain_pos, gain_neg, g, v_max):
    """Eq. (3.5) for one command ``u`` in ``[-1, 1]``: the valve current, in ``[-v_max, v_max]``.

    ``gain_pos = (v_max - d_pos) / (1 - g)`` and ``gain_neg`` likewise, computed once by the
    caller. The window is ``d * (u / g)``, exactly ``d`` at ``u = g`` (``(d / g) * u`` can
    round past the deadband).
    """
    pos = d_pos + (u - g) * gain_pos
    neg = -d_neg + (u + g) * gain_neg
    win = (d_pos if u >= 0.0 else d_neg) * (u / g)
    return saturate(pos if u > g else (neg if u < -g else win), -v_max, v_max)


def direction_scale(u, scale_pos, scale_neg):
    """``u`` times its direction's factor, clipped to ``[-1, 1]`` (`deadband.direction_gain`)."""
    return saturate(u * (scale_pos if u > 0.0 else scale_neg), -1.0, 1.0)


def uses_stop_band(u, prev, on_stop):
    """Whether the hysteresis inverse takes the stop half-widths for ``u`` after ``prev``.

    At rest (``u`` or ``prev`` zero, or a change of sign) and while ``|u|`` grows: the start
    half-widths; while ``|u|`` shrinks: the stop ones; at equal magnitude the band of the
    previous sample (``on_stop``), so a held command does not toggle.
    """
    a = abs(u)
    b = abs(prev)
    return (u != 0.0) & (prev != 0.0) & ((u > 0.0) == (prev > 0.0)) & (a <= b) & \
        ((a < b) | on_stop)


def valve(u, v_max, d_pos, d_neg, s_pos, s_neg, gain_pos, gain_neg, open_pos, open_neg):
    """The valve's deadband with start/stop hysteresis for one current ``u``.

    The current is clipped to ``[-v_max, v_max]``. A side opens above its start half-width
    (``d_pos``, ``-d_neg``) and stays open down to its stop half-width (``s_pos``, ``-s_neg``);
    while open the useful actuation is ``(u - s_pos) / gain_pos`` or ``(u + s_neg) / gain_neg``
    (``gain_pos = v_max - s_pos``; ``gain_neg = (v_max - s_neg) / r`` for a negative side of
    ``r`` times the positive side's gain), else 0 (the deadband model (3.3) when the stop equals
    the start).

    Returns
    -------
    tuple
        Useful actuation ``u_LTI`` and the latches ``(open_pos, open_neg)`` after ``u``.
    """
    w = saturate(u, -v_max, v_max)
    open_pos = (w > d_pos) | (open_pos & (w > s_pos))
    open_neg = (w < -d_neg) | (open_neg & (w < -s_neg))
    # one division: the operands of the open side, selected
    lti = ((w - s_pos) if open_pos else (w + s_neg)) / (gain_pos if open_pos else gain_neg)
    return (lti if open_pos | open_neg else 0.0), open_pos, open_neg


def zoh_step(coef, angle, rate, u_now, u_before):
    """One sample of the delayed ZOH plant (`plant.zoh_delay_matrices`) and its mechanical stops.

    Parameters
    ----------
    coef : tuple of 10 floats
        ``Phi`` row-major (4), ``Gamma0`` (2), ``Gamma1`` (2), ``gamma_min``, ``gamma_max``.
    angle, rate : float
        State at sample k.
    u_now, u_before : float
        Useful actuation acting in this sample: ``u_LTI[k-m]`` and ``u_LTI[k-m-1]`` for a delay
        of m whole samples and a fraction.

    Returns
    -------
    tuple of float
        Angle and rate at sample k+1; a state beyond a stop is put on it at rest.
    """
    p11, p12, p21, p22, g00, g01, g10, g11, g_min, g_max = coef
    n1 = p11 * angle + p12 * rate + g00 * u_now + g10 * u_before
    n2 = p21 * angle + p22 * rate + g01 * u_now + g11 * u_before
    if n1 > g_max:
        return g_max, 0.0
    if n1 < g_min:
        return g_min, 0.0
    return n1, n2


# --------------------------------------------------------------------------
# the loop over candidate tunings
# --------------------------------------------------------------------------

def _columns(r, noise, noise_row, sigma, order, eso, c_delay, sat_top, sat_bottom,
             mode, scaled, scale_pos, scale_neg, g, start, stop,
             zoh, valve_band, p_delay, v_max,
             is_start, end_window, span, peaks, dt, stop_count,
             nrmse, saturated, U, Y, ANGLE, UV):
    """Run every column m to the end; write its NRMSE and saturated-sample count.

    ``eso`` (M, 20) holds each column's `eso_step_1`/`eso_step_2` coefficients (zero-padded),
    ``zoh`` (M, 10) its `zoh_step` coefficients, ``valve_band`` (M, 6) the half-widths and
    gains of its `valve`, ``start``/``stop`` (M, 4) the compensator's `practical_inverse`
    bands. A column whose saturated-sample count reaches `stop_count` stops there: its NRMSE is
    then inf and its count `stop_count` (a search that rejects such tunings needs no more of
    them).

    ``U`` (M, n) receives u_comp when it has n columns, ``Y``, ``ANGLE`` and ``UV`` the other
    signals when they do (else they are (0, 0) placeholders). Columns run in parallel. Each
    column's coefficients and state are local scalars (an array access costs an index check).
    """
    n = r.size
    M = eso.shape[0]
    keep_u = U.shape[1] == n
    keep_signals = Y.shape[1] == n
    n_windows = span.size
    hysteresis = mode == HYSTERESIS
    for m in prange(M):
        # controller (ErrorAdrc.step): ESO state; a ring of u_lim whose slot of u_lim(k) holds
        # u_lim(k-1-delay) when it is read
        c = eso[m]                  # (the tuple of the column's order is the one used)
        eso_1 = (c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9], c[10], c[11])
        eso_2 = (c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9], c[10], c[11],
                 c[12], c[13], c[14], c[15], c[16], c[17], c[18], c[19])
        top, bottom = sat_top[m], sat_bottom[m]
        c_len = c_delay[m] + 1
        c_hist = np.zeros(c_len)
        c_slot = 0
        x0 = x1 = x2 = 0.0
        # compensator (direction_gain, HysteresisInverse, eq. 3.5)
        gm, sp, sn = g[m], scale_pos[m], scale_neg[m]
        d0, d1, d2, d3 = start[m, 0], start[m, 1], start[m, 2], start[m, 3]
        h0, h1, h2, h3 = stop[m, 0], stop[m, 1], stop[m, 2], stop[m, 3]
        use_stop = False
        prev = 0.0
        # plant (SteeringPlant): angle, rate, valve latches; a ring of u_LTI whose slot of
        # step k is k mod p_len, with u_LTI[k-m-1] one slot and u_LTI[k-m] two slots ahead
        zr = zoh[m]
        plant = (zr[0], zr[1], zr[2], zr[3], zr[4], zr[5], zr[6], zr[7], zr[8], zr[9])
        vb = valve_band[m]
        dp, dn, s_pos, s_neg, gain_p, gain_n = vb[0], vb[1], vb[2], vb[3], vb[4], vb[5]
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
                x0, x1, x2, u = eso_step_2(eso_2, x0, x1, x2, uf, e)
            else:
                x0, x1, u = eso_step_1(eso_1, x0, x1, uf, e)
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
                uc = direction_scale(u, sp, sn) if scaled else saturate(u, -1.0, 1.0)
                if hysteresis:
                    if k > 0:
                        use_stop = uses_stop_band(uc, prev, use_stop)
                    prev = uc
                uv = practical_inverse(uc, h0 if use_stop else d0, h1 if use_stop else d1,
                                       h2 if use_stop else d2, h3 if use_stop else d3, gm, v_max)
            if keep_signals:
                Y[m, k] = y
                ANGLE[m, k] = angle
                UV[m, k] = uv
            if k < n - 1:
                lti, open_pos, open_neg = valve(uv, v_max, dp, dn, s_pos, s_neg, gain_p, gain_n,
                                                open_pos, open_neg)
                p_hist[p_slot] = lti
                i1 = p_slot + 1
                i1 = i1 - p_len if i1 >= p_len else i1
                i0 = i1 + 1
                i0 = i0 - p_len if i0 >= p_len else i0
                p_slot = i1
                y1, y2 = zoh_step(plant, y1, y2, p_hist[i0], p_hist[i1])
        nrmse[m] = math.inf if stopped else total / n_windows
        saturated[m] = count


EQUATIONS = (saturate, eso_step_1, eso_step_2, practical_inverse, direction_scale,
             uses_stop_band, valve, zoh_step)
"""The equations `_columns` calls: numba compiles them into it."""


@functools.lru_cache(maxsize=None)
def _compiled_columns():
    """`_columns` compiled by numba (loaded from its disk cache after the first compile)."""
    global prange
    import numba
    from numba.extending import register_jitable

    if "NUMBA_THREADING_LAYER" not in os.environ:
        # threads that sleep between parallel loops: OpenMP's spin-wait would keep taking a
        # core from the FFT that follows, and from the 100 Hz nodes on the same computer
        numba.config.THREADING_LAYER = "workqueue"
    for equation in EQUATIONS:          # callable from compiled code
        register_jitable(equation)
    prange = numba.prange
    return numba.njit(cache=True, parallel=True, nogil=True)(_columns)


def run_columns(**arrays) -> None:
    """Run the loop on the arrays `simulate` prepares (compiled where numba is installed)."""
    (_compiled_columns() if COMPILED else _columns)(**arrays)
