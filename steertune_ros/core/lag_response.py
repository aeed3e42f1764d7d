"""Response of the identified plant ``K e^{-theta s} / (s (tau s + 1))`` to any sampled input.

A step (`plant_id.step_response`) switches the input once on and once off; the square wave of
the step experiment (`experiments.StepConfig.wave`) switches it hundreds of times. Both hold
the command from the sample it was sent at to the next one, so the input is a staircase that
changes by ``du_k`` at the times ``t_k`` where the command changed, and reaches the lag the
delay ``theta`` later, at ``s_k = t_k + theta``. The unit-gain response is the sum of shifted
ramp responses,

.. math::

    R(t) = \\sum_{s_k < t} du_k \\left[x_k - \\tau \\left(1 - e^{-x_k/\\tau}\\right)\\right],
    \\qquad x_k = t - s_k,

evaluated here without the sum over every switch at every sample: the linear part is a running
sum, and the exponential part the recursion

.. math::

    E_j = E_{j-1} e^{-(s_j - s_{j-1})/\\tau} + du_j, \\qquad
    F_j = \\left(F_{j-1} + (s_j - s_{j-1}) E_{j-1}\\right) e^{-(s_j - s_{j-1})/\\tau},

over the switches, ``E_j = sum_k du_k e^{-(s_j - s_k)/tau}`` and ``F_j`` its moment, from which
the response and its derivatives in ``tau`` and ``theta`` follow at any time after ``s_j``.
The sample times need not be uniform.
"""

from __future__ import annotations

import numpy as np

__all__ = ["switches", "input_response", "side_inputs"]


def switches(t, u) -> tuple:
    """``(t_k, du_k)``: where the held input `u` (one value per sample time `t`, zero before
    the first) changes, and by how much."""
    t = np.asarray(t, dtype=float)
    u = np.asarray(u, dtype=float)
    du = np.diff(u, prepend=0.0)
    k = np.flatnonzero(du != 0.0)
    return t[k], du[k]


def side_inputs(u) -> tuple:
    """``(u_pos, u_neg)``: the input split by its sign, for a plant whose gain differs by
    direction (``K_pos u_pos + K_neg u_neg`` drives the lag)."""
    u = np.asarray(u, dtype=float)
    return np.maximum(u, 0.0), np.minimum(u, 0.0)


def input_response(t, t_switch, du, tau: float, theta: float) -> tuple:
    """Unit-gain response to the input switching by `du` at `t_switch`, and its derivatives.

    Parameters
    ----------
    t : array_like
        Times to evaluate at [s], increasing.
    t_switch, du : array_like
        Switch times [s] (increasing) and input changes (`switches`).
    tau, theta : float
        Lag (> 0) and delay (>= 0) [s].

    Returns
    -------
    tuple of ndarray
        ``(R, dR/dtau, dR/dtheta)`` at `t`: the angle change per unit gain since before the
        first switch.
    """
    t = np.asarray(t, dtype=float)
    s = np.asarray(t_switch, dtype=float) + theta
    du = np.asarray(du, dtype=float)
    n = s.size
    out = np.zeros((3, t.size))
    if n == 0:
        return out[0], out[1], out[2]
    E = np.empty(n)
    F = np.empty(n)
    E[0], F[0] = du[0], 0.0
    decay = np.exp(-np.diff(s) / tau)
    gaps = np.diff(s)
    for j in range(1, n):
        F[j] = (F[j - 1] + gaps[j - 1] * E[j - 1]) * decay[j - 1]
        E[j] = E[j - 1] * decay[j - 1] + du[j]
    level = np.cumsum(du)                       # the delayed input after each switch
    moment = np.cumsum(du * s)
    j = np.searchsorted(s, t, side="left") - 1  # last switch strictly before each time
    live = j >= 0
    jj = j[live]
    d = t[live] - s[jj]
    g = np.exp(-d / tau)
    ge = g * E[jj]
    c1 = level[jj]
    out[0, live] = (t[live] - tau) * c1 - moment[jj] + tau * ge
    out[1, live] = -c1 + ge + g * (F[jj] + d * E[jj]) / tau
    out[2, live] = -c1 + ge
    return out[0], out[1], out[2]
