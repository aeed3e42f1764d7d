"""Identification of the deadband half-width from a slow ramp (thesis Section 3.4.2, Appendix B).

A slow current ramp is applied at standstill and the recorded ``(u_valve, angle)`` pairs are
searched for the breakpoint where the angle changes from flat to rising. Three estimators are
provided, those compared in thesis Table 3.1:

* :func:`identify_apos` (A-pos, the thesis choice): segmented fit (3.6) of the raw angle, a
  constant tied to the intercept of a quadratic in the input past the breakpoint, minimising
  (B.2) over every admissible breakpoint (B.3). Given the plant's lag it fits the hinge
  through that lag (`lagged_apos_sse`), which removes the bias a slow plant gives the bare
  hinge.
* :func:`identify_avel` (A-vel, B.3): the same grid search on a low-pass filtered velocity, with
  a line instead of the quadratic.
* :func:`identify_threshold` (B.4): the first input at which the angle leaves the noise band of
  a rest baseline.

Data conventions (all three estimators)
---------------------------------------
* Direction: a ramp towards negative current (median of ``u_valve`` < 0) is mirrored,
  ``u -> -u`` and ``angle -> -angle``, and reported with ``direction = -1``; the identified
  half-width is then the negative-side half-width, as a positive number. Mirroring multiplies by
  the direction rather than taking ``|u|``, so a ramp that crosses zero is not folded onto itself.
* Order: the samples are sorted by the (mirrored) input with a stable sort, so a recorded ramp
  with repeated or slightly non-monotone current values is accepted; ``DeadbandFit.index`` points
  into these sorted arrays. A-vel differentiates in recording order before sorting.
* The ramp may start at a non-zero current (the vehicle ramp starts at 220 of 550 mA, thesis
  Section 4.2) and the angle may start at any offset; the sign of the angle response does not
  matter.
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import signal, stats

from .checks import real_number

__all__ = [
    "DeadbandIdentificationError",
    "DeadbandFit",
    "apos_objective",
    "identify_apos",
    "identify_avel",
    "identify_threshold",
    "identify_deadband",
    "FlowLineFit",
    "identify_flow_line",
    "profile_se",
    "lagged_apos_sse",
    "apos_fitted",
]

# Family-wise false-alarm probability of the "did the angle move" F-test over all breakpoints.
_MOTION_ALPHA = 1e-3
# Cholesky pivots below this fraction of their diagonal are treated as rank deficient.
_PIVOT_RTOL = 1e-9
# Pass 2 (subtracting a global polynomial) is run when sum(z^2) / min SSE exceeds this.
_REFINE_RATIO = 1e4


class DeadbandIdentificationError(ValueError):
    """Ramp data from which no deadband half-width can be identified."""


@dataclass(frozen=True)
class DeadbandFit:
    """Result of a deadband identification.

    Attributes
    ----------
    d_hat : float
        Identified half-width, valve units, positive (the magnitude of the current).
    index : int
        Breakpoint index ``k_hat`` into the mirrored, stably sorted input arrays.
    rmse : float
        ``RMSE(k_hat)`` of (B.2) for A-pos (angle units), of the velocity fit for A-vel
        (angle units per second); NaN for the threshold detector.
    coeffs : tuple
        ``(a0, a1, a2)`` of the active segment ``a0 + a1 s + a2 s^2``, ``s = u - d_hat`` in
        valve units and the mirrored angle (A-pos; with a lag, of the lag-free angle, ``a0``
        the angle at the first sample); ``(a0, a1)`` of the velocity line (A-vel);
        ``()`` for the threshold detector.
    method : str
        ``"apos"``, ``"avel"`` or ``"threshold"``.
    n_samples : int
        Number of samples used.
    direction : int
        +1 for a ramp towards positive current, -1 towards negative current.
    d_se : float
        Standard error of `d_hat` from the profile of the objective (A-pos, `profile_se`); NaN
        for the other methods.
    """

    d_hat: float
    index: int
    rmse: float
    coeffs: tuple
    method: str
    n_samples: int
    direction: int
    d_se: float = math.nan


# --------------------------------------------------------------------------- input handling


def _check_int(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise DeadbandIdentificationError(f"{name} must be an integer, got {value!r}")
    if value < minimum:
        raise DeadbandIdentificationError(f"{name} must be >= {minimum}, got {value!r}")
    return int(value)


def _check_pos(name: str, value: Any) -> float:
    return real_number(name, value, DeadbandIdentificationError, lo=0.0, lo_open=True)


def _sort_order(u: np.ndarray):
    """Stable sorting permutation of `u`, or None when it is already non-decreasing."""
    if np.all(u[1:] >= u[:-1]):
        return None
    return np.argsort(u, kind="stable")


def _prepare(u_valve: Any, angle: Any, n_min: int, *, sort: bool = True):
    """Validate, mirror and (optionally) sort a ramp; return ``(u, y, direction)``."""
    try:
        u = np.asarray(u_valve, dtype=float)
        y = np.asarray(angle, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DeadbandIdentificationError("u_valve and angle must be numeric arrays") from exc
    if u.ndim != 1 or y.ndim != 1:
        raise DeadbandIdentificationError(
            f"u_valve and angle must be 1-D, got shapes {u.shape} and {y.shape}"
        )
    if u.size != y.size:
        raise DeadbandIdentificationError(
            f"u_valve and angle must have the same length, got {u.size} and {y.size}"
        )
    if u.size < n_min:
        raise DeadbandIdentificationError(f"too few samples: got {u.size}, need at least {n_min}")
    if not np.all(np.isfinite(u)):
        raise DeadbandIdentificationError("u_valve contains NaN or inf")
    if not np.all(np.isfinite(y)):
        raise DeadbandIdentificationError("angle contains NaN or inf")
    if not np.max(u) > np.min(u):
        raise DeadbandIdentificationError("u_valve is constant: a ramp is needed")
    direction = -1 if np.median(u) < 0.0 else 1
    if direction < 0:
        u, y = -u, -y
    if sort:
        perm = _sort_order(u)
        if perm is not None:
            u, y = u[perm], y[perm]
    return u, y, direction


# --------------------------------------------------------------------------- fast hinge search

# Samples per block of the O(N) sweep. Small blocks keep every temporary small, so the sweep
# reuses the same memory instead of touching megabytes of fresh pages per call.
_BLOCK = 4096


def _exact_sse(u: np.ndarray, y: np.ndarray, j: int, degree: int) -> float:
    """SSE of the tied hinge model with right window ``i >= j``, by direct least squares."""
    if j >= u.size:
        return float(np.sum((y - y.mean()) ** 2))
    s = np.zeros_like(u)
    s[j:] = (u[j:] - u[j - 1]) / (u[-1] - u[0])
    X = np.vander(s, degree + 1, increasing=True)
    # Unit-maximum columns, so lstsq's rcond judges rank on shape, not on the scale of s^q.
    X /= np.abs(X).max(axis=0)
    beta, *_ = np.linalg.lstsq(X, y, rcond=None)
    r = y - X @ beta
    return float(r @ r)


def _poly_fit(x: np.ndarray, y: np.ndarray, degree: int, n_max: int = 512) -> np.ndarray:
    """Rough least-squares polynomial (increasing powers) on at most `n_max` of the samples.

    Only used as a reference to subtract, so any reasonable fit will do.
    """
    step = max(1, x.size // n_max)
    x, y = x[::step], y[::step]
    if np.count_nonzero(x[1:] != x[:-1]) < degree:
        return np.array([float(np.mean(y))])
    coef, *_ = np.linalg.lstsq(np.vander(x, degree + 1, increasing=True), y, rcond=None)
    return coef


def _horner(x, coef: np.ndarray):
    out = coef[-1] * np.ones_like(x) if np.ndim(x) else float(coef[-1])
    for cq in coef[-2::-1]:
        out = out * x + cq
    return out


class _HingeSearch:
    """Tied hinge fits at every admissible breakpoint of a sorted ramp, in O(N).

    The tied model (constant ``c`` for ``u <= d_k``, ``c + a1 s + ... + a_p s^p`` for
    ``u > d_k``, ``s = u - d_k``) is a restricted version of two independent fits, a mean on
    the left window and a degree-``p`` polynomial on the right window, under the single linear
    constraint that the right polynomial equals the left mean at ``d_k``. Restricted least
    squares gives

    .. math::

        SSE(k) = SSE_L(k) + SSE_R(k)
                 + \\frac{(\\bar y_L - \\hat p_R(d_k))^2}{1/n_L + x_d^T G_R^{-1} x_d},

    so every candidate needs only running sums. For conditioning, the right window is
    expressed in ``t = (u_max - u) / (u_max - d_k)`` in ``[0, 1)``, whose power sums come from
    suffix sums of non-negative terms (no cancellation, however short the window); the right
    fit uses ``y`` minus a global polynomial of the same degree, which leaves ``SSE_R``
    unchanged but makes its sums of squares residual-sized instead of signal-sized; and the
    small Gram matrices ``G_R`` are factored by Cholesky. Suffix sums are accumulated from the
    far end (never as total minus prefix) and prefix sums from the near end.

    Ties in ``u`` are handled as the model does: samples with ``u == d_k`` have ``s = 0`` and
    so belong to the constant part whichever side of index ``k`` they lie on; the right window
    of candidate ``k`` starts at the first sample with ``u > u_k``. Candidates whose right
    window has too few distinct inputs, or a numerically singular ``G_R``, are evaluated by
    direct least squares (one solve per distinct right window).
    """

    def __init__(self, u: np.ndarray, y: np.ndarray, degree: int, min_segment: int) -> None:
        n = u.size
        self.u, self.y, self.p, self.n = u, y, degree, n
        self.lo, self.hi = min_segment - 1, n - 1 - min_segment
        self.k = np.arange(self.lo, self.hi + 1)
        rising = u[1:] > u[:-1]
        if rising.all():
            self.jr = self.k + 1
            self.enough = None  # every right window has >= min_segment >= 3 distinct inputs
        else:
            group = np.concatenate(([0], np.cumsum(rising)))
            next_start = np.append(np.flatnonzero(rising) + 1, n)
            gk = group[self.lo : self.hi + 1]
            self.jr = next_start[gk]
            self.enough = (group[-1] - gk) >= degree + 1
        self.u_top = float(u[-1])
        self.inv_span = 1.0 / (self.u_top - float(u[0]))
        self.y_ref = float(np.mean(y[:min_segment]))
        self.bounds = np.append(np.arange(0, n, _BLOCK), n)
        self.cand = np.searchsorted(self.jr, self.bounds)
        # Prefix sums of (y - y_ref) and its square at the block starts, for the left windows.
        nb = self.bounds.size - 1
        block_sums = np.zeros((nb + 1, 2))
        for i in range(nb):
            yl = y[self.bounds[i] : self.bounds[i + 1]] - self.y_ref
            block_sums[i + 1] = yl.sum(), (yl * yl).sum()
        self.left_start = np.cumsum(block_sums, axis=0)
        s1, s2 = self.left_start[-1]
        self.sse_const = max(float(s2 - s1 * s1 / n), 0.0)

    def sweep(self, f_coef: np.ndarray):
        """Return ``(SSE(k), ok(k), sum(z^2))`` for ``z = y - f(v)``, one pass right to left."""
        p = self.p
        m = p + 1
        nr = 2 * p + m + 1
        K = self.k.size
        sse = np.full(K, np.nan)
        ok = np.zeros(K, dtype=bool)  # candidates with an empty right window stay False
        carry = np.zeros(nr)
        u, y, jr, lo = self.u, self.y, self.jr, self.lo
        for i in range(self.bounds.size - 2, -1, -1):
            a, b = int(self.bounds[i]), int(self.bounds[i + 1])
            vb = (self.u_top - u[a:b]) * self.inv_span
            yb = y[a:b]
            rows = np.empty((nr, b - a))
            rows[0] = vb
            for q in range(1, 2 * p):
                np.multiply(rows[q - 1], vb, out=rows[q])
            z = rows[2 * p]
            np.subtract(yb, _horner(vb, f_coef), out=z)
            for q in range(1, m):
                np.multiply(rows[2 * p + q - 1], vb, out=rows[2 * p + q])
            np.multiply(z, z, out=rows[-1])
            cs = np.cumsum(rows[:, ::-1], axis=1)[:, ::-1]
            cs += carry[:, None]
            carry = cs[:, 0].copy()
            c0, c1 = int(self.cand[i]), int(self.cand[i + 1])
            if c1 == c0:
                continue
            idx = jr[c0:c1] - a
            if self.enough is None:  # strictly rising: idx is a contiguous run
                S = cs[:, int(idx[0]) : int(idx[-1]) + 1]
            else:
                S = cs[:, idx]
            # Left window [0, jr): sums up to the block start plus the part inside the block.
            ylb = yb - self.y_ref
            pre = np.zeros((2, b - a + 1))
            np.cumsum(ylb, out=pre[0, 1:])
            np.cumsum(ylb * ylb, out=pre[1, 1:])
            s1 = pre[0, idx] + self.left_start[i, 0]
            s2 = pre[1, idx] + self.left_start[i, 1]
            n_left = (idx + a).astype(float)
            mean_left = self.y_ref + s1 / n_left
            sse_left = np.maximum(s2 - s1 * s1 / n_left, 0.0)
            w = (self.u_top - u[lo + c0 : lo + c1]) * self.inv_span
            okb = w > 0.0
            if self.enough is not None:
                okb &= self.enough[c0:c1]
            inv_w = 1.0 / np.where(okb, w, 1.0)
            T = [self.n - n_left]
            scale = inv_w
            for q in range(1, 2 * p + 1):
                T.append(S[q - 1] * scale)
                scale = scale * inv_w
            L = [[None] * m for _ in range(m)]
            for j in range(m):
                piv = T[2 * j] - sum(L[j][r] ** 2 for r in range(j))
                okb &= piv > _PIVOT_RTOL * T[2 * j]
                L[j][j] = np.sqrt(np.where(okb, piv, 1.0))
                for r in range(j + 1, m):
                    L[r][j] = (T[r + j] - sum(L[r][t] * L[j][t] for t in range(j))) / L[j][j]
            e, c = [], []
            zscale = 1.0
            for r in range(m):
                e.append((1.0 - sum(L[r][t] * e[t] for t in range(r))) / L[r][r])
                bz = S[2 * p + r] * zscale
                c.append((bz - sum(L[r][t] * c[t] for t in range(r))) / L[r][r])
                zscale = zscale * inv_w
            sse_right = np.maximum(S[-1] - sum(x * x for x in c), 0.0)
            p_at_d = sum(ci * ei for ci, ei in zip(c, e)) + _horner(w, f_coef)
            jump = mean_left - p_at_d
            quad = sum(x * x for x in e)
            sse[c0:c1] = sse_left + sse_right + jump * jump / (1.0 / n_left + quad)
            ok[c0:c1] = okb
        return sse, ok, float(carry[-1])

    def curve(self) -> np.ndarray:
        """Return ``SSE(k)`` for all candidates ``self.k``."""
        u, y, p = self.u, self.y, self.p
        j_fit = self.n - max(self.n // 4, 2 * (p + 1))
        v_of = lambda j: (self.u_top - u[j:]) * self.inv_span  # noqa: E731
        with np.errstate(divide="ignore", invalid="ignore"):
            sse, ok, zz_total = self.sweep(_poly_fit(v_of(j_fit), y[j_fit:], p))
        exact: dict[int, float] = {}
        for idx in np.flatnonzero(~ok):
            j = int(self.jr[idx])
            if j not in exact:
                exact[j] = _exact_sse(u, y, j, p)
            sse[idx] = exact[j]
        best = int(np.argmin(sse))
        j_best = int(self.jr[best])
        # Pass 1 subtracted a polynomial fitted to the top quarter of the ramp, usually inside
        # the active region. If the best breakpoint lies above that quarter and the sums of
        # squares are large against the best SSE, refit it on the active region found.
        if ok[best] and j_best > j_fit and zz_total > _REFINE_RATIO * max(sse[best], 1e-300):
            with np.errstate(divide="ignore", invalid="ignore"):
                sse2, ok2, _ = self.sweep(_poly_fit(v_of(j_best), y[j_best:], p))
            sse = np.where(ok2, sse2, sse)
        return sse

    def coeffs(self, index: int) -> tuple:
        """Least-squares coefficients ``(a0, a1, ...)`` of the tied hinge at `index`.

        The left window enters only through its mean, as one weighted pseudo-row.
        """
        u, y, p = self.u, self.y, self.p
        d = u[index]
        j = int(np.searchsorted(u, d, side="right"))
        if j >= self.n:
            return (float(np.mean(y)),) + (0.0,) * p
        scale = float(u[-1] - d)
        s = (u[j:] - d) / scale
        yr = y[j:]
        # Normal equations in s in (0, 1]: the left window adds j * (a0 - mean_left)^2.
        spow = [np.ones_like(s)]
        for _ in range(2 * p):
            spow.append(spow[-1] * s)
        msum = [float(x.sum()) for x in spow]
        G = np.array([[msum[r + q] for q in range(p + 1)] for r in range(p + 1)])
        # elementwise products, not BLAS dot: threaded BLAS stalls on a busy machine
        rhs = np.array([float((yr * spow[r]).sum()) for r in range(p + 1)])
        G[0, 0] += j
        rhs[0] += float(np.sum(y[:j]))
        beta = np.linalg.solve(G, rhs)
        return tuple(float(bq / scale**q) for q, bq in enumerate(beta))


def _search(u: np.ndarray, y: np.ndarray, degree: int, min_segment: Any) -> _HingeSearch:
    min_segment = _check_int("min_segment", min_segment, 3)
    if u.size < 2 * min_segment + 2:
        raise DeadbandIdentificationError(
            f"too few samples: got {u.size}, need at least {2 * min_segment + 2} for "
            f"min_segment={min_segment}"
        )
    return _HingeSearch(u, y, degree, min_segment)


def _motion_check(sse0: float, sse1: float, n: int, n_candidates: int) -> None:
    """Raise unless the hinge-quadratic fit improves significantly on a constant angle.

    F-test of the three-parameter tied model against a constant (``df1 = 2`` added slopes plus
    one for the searched breakpoint), at a family-wise level ``_MOTION_ALPHA`` Bonferroni-split
    over all candidates since the breakpoint was chosen by the same data.
    """
    df1, df2 = 3, n - 4
    if sse0 <= 0.0:
        raise DeadbandIdentificationError("no motion detected: the angle is constant")
    if sse1 <= 0.0:
        return
    f_value = ((sse0 - sse1) / df1) / (sse1 / df2)
    f_crit = float(stats.f.isf(_MOTION_ALPHA / n_candidates, df1, df2))
    if not f_value > f_crit:
        raise DeadbandIdentificationError(
            "no motion detected: the best breakpoint fit does not rise significantly above a "
            f"constant angle (F = {f_value:.3g} <= {f_crit:.3g}); the ramp must drive the "
            "actuator past the deadband"
        )


def _check_start(index: int, lo: int, d_hat: float) -> None:
    if index == lo:
        raise DeadbandIdentificationError(
            "breakpoint at the first admissible sample: the actuator is already moving at the "
            "start of the ramp (the ramp must start below the deadband), or the data show no "
            "breakpoint"
        )
    if not d_hat > 0.0:
        raise DeadbandIdentificationError(
            f"breakpoint at non-positive current {d_hat!r} in the ramp direction: the ramp must "
            "start below the deadband on one side of zero"
        )


PROFILE_LEVEL = 0.95
"""Coverage of the profile confidence interval `profile_se` is read from."""


def profile_se(u: np.ndarray, k: np.ndarray, sse: np.ndarray) -> float:
    """Standard error of a breakpoint from the profile of its objective.

    The breakpoints whose SSE lies within ``chi2_1(PROFILE_LEVEL) s^2`` of the minimum
    (``s^2 = SSE_min / (N - 4)``) form the profile-likelihood confidence interval of the
    breakpoint; its width over ``2 z_{0.975}`` is the standard error. On simulated ramps it
    matches the spread of the estimate over noise seeds (0.0037 against 0.0042 V_max on the
    4.5.2 plant, 0.0116 against 0.013 at sigma 0.008 and K 0.06); on a sharp breakpoint
    (K 0.3, sigma 0.004, no delay) it is about four times the spread, on the safe side.
    """
    sse = np.asarray(sse, dtype=float)
    finite = np.isfinite(sse)
    if not finite.any():
        return math.nan
    s2 = float(np.min(sse[finite])) / max(u.size - 4, 1)
    limit = float(np.min(sse[finite])) + float(stats.chi2.ppf(PROFILE_LEVEL, 1)) * s2
    inside = k[finite & (sse <= limit)]
    width = float(u[inside.max()] - u[inside.min()])
    z = float(stats.norm.ppf(0.5 + PROFILE_LEVEL / 2))
    # at least the input resolution: one sample's step of the ramp
    step = float(np.median(np.diff(u))) if u.size > 1 else 0.0
    return max(width, step) / (2.0 * z)


def _sse_constant(y: np.ndarray) -> float:
    return float(np.sum((y - y.mean()) ** 2))


# --------------------------------------------------------------------------- public API


def apos_objective(u_valve: Any, angle: Any, *, min_segment: int = 10):
    """Evaluate the A-pos objective (B.2) at every admissible breakpoint.

    For each candidate ``k`` (``min_segment - 1 <= k <= N - 1 - min_segment``) fit

    .. math::

        \\hat\\gamma_i = a_0 + H_{k,i} (a_1 s_i + a_2 s_i^2), \\quad
        s_i = u_i - u_k, \\quad H_{k,i} = [i > k],

    by least squares (the left constant tied to the right intercept, ``c = a_0``) and return
    ``RMSE(k) = sqrt(SSE(k) / N)``. All candidates together cost O(N), plus an O(N log N) sort
    when the input is not already non-decreasing.

    Parameters
    ----------
    u_valve, angle : array_like
        Recorded ramp, 1-D, same length, finite.
    min_segment : int
        Minimum number of samples on each side of a candidate breakpoint, >= 3.

    Returns
    -------
    k : ndarray of int
        Candidate indices into the mirrored, stably sorted arrays (see the module notes).
    rmse : ndarray
        ``RMSE(k)`` of (B.2).

    Raises
    ------
    DeadbandIdentificationError
        On invalid input or too few samples.
    """
    u, y, _ = _prepare(u_valve, angle, 8)
    search = _search(u, y, 2, min_segment)
    return search.k, np.sqrt(search.curve() / u.size)


def identify_apos(u_valve: Any, angle: Any, *, min_segment: int = 10,
                  lag: float = 0.0) -> DeadbandFit:
    """Identify the deadband half-width by the A-pos segmented fit (3.6), (B.2), (B.3).

    .. math::

        \\hat k = \\arg\\min_k RMSE(k), \\qquad \\hat d = u_{\\hat k}

    with ``RMSE(k)`` as in :func:`apos_objective` (ties in ``RMSE`` go to the lowest index).

    With a `lag`, the hinge columns ``s H_k`` and ``s^2 H_k`` are the angle of a lag-free
    integrator; the plant's first-order lag ``1 / (tau s + 1)`` between valve flow and angle
    bends the start of the response into a cubic and trails it by up to ``tau``, so fitting the
    bare hinge, even to a command shifted by the lag, puts the breakpoint where the response's
    asymptote starts, biased by a fraction of ``alpha tau``. Here both columns go through the
    same lag before the fit (`lagged_apos_sse`), which is exact for the lag and reduces to the
    thesis's A-pos as ``tau -> 0``.

    Parameters
    ----------
    u_valve, angle : array_like
        Recorded slow ramp: valve current (any units) and angle [rad], 1-D, same length.
    min_segment : int
        Minimum number of samples on each side of a candidate breakpoint, >= 3.
    lag : float
        The plant's lag ``tau`` in samples (``tau / Ts``); 0 is the thesis's A-pos. With a lag
        of a sample or more the samples must be in recording order.

    Returns
    -------
    DeadbandFit
        ``method="apos"``, ``coeffs = (a0, a1, a2)``.

    Raises
    ------
    DeadbandIdentificationError
        On invalid input, too few samples, no significant motion (F-test of the best fit
        against a constant angle, Bonferroni-corrected over all candidates), or a breakpoint at
        the first admissible sample (the ramp started past the deadband).
    """
    lag = _check_lag(lag)
    if lag >= 1.0:
        return _identify_apos_lagged(u_valve, angle, lag, min_segment)
    u, y, direction = _prepare(u_valve, angle, 8)
    search = _search(u, y, 2, min_segment)
    sse = search.curve()
    best = int(np.argmin(sse))
    index = int(search.k[best])
    _motion_check(search.sse_const, float(sse[best]), u.size, search.k.size)
    d_hat = float(u[index])
    _check_start(index, search.lo, d_hat)
    coeffs = search.coeffs(index)
    rmse = math.sqrt(float(sse[best]) / u.size)
    return DeadbandFit(d_hat, index, rmse, coeffs, "apos", int(u.size), direction,
                       profile_se(u, search.k, sse))


def _check_lag(lag: Any) -> float:
    return real_number("lag [samples]", lag, DeadbandIdentificationError, lo=0.0)


# Candidate breakpoints evaluated together by `lagged_apos_sse` (rows of one filter call).
_LAG_BLOCK = 64
# Largest number of candidates of the lagged A-pos's first grid (`identify_apos`).
_LAG_GRID = 1024


def _lag_pole(lag: float) -> float:
    """Pole of the first-order lag of `lag` samples, mapped bilinearly (so a smooth input is
    not shifted by half a sample)."""
    return (2.0 * lag - 1.0) / (2.0 * lag + 1.0)


def _lag_filter(x: np.ndarray, lag: float) -> np.ndarray:
    """First-order lag of time constant `lag` samples along the last axis (`_lag_pole`),
    starting at rest on each row's first value."""
    b = 1.0 / (2.0 * lag + 1.0)
    num, den = np.array([b, b]), np.array([1.0, -_lag_pole(lag)])
    zi = signal.lfilter_zi(num, den)[None, :] * x[:, :1]
    return signal.lfilter(num, den, x, axis=-1, zi=zi)[0]


def _lagged_columns(u: np.ndarray, d: np.ndarray, lag: float):
    """``L[s]`` and ``L[s^2]`` (rows per breakpoint in `d`) with ``s = max(u - d, 0) / (max(u)
    - d)``, the lag started at rest on the first sample."""
    span = np.maximum(float(u.max()) - d, 1e-300)
    s = np.maximum(u[None, :] - d[:, None], 0.0) / span[:, None]
    return _lag_filter(s, lag), _lag_filter(s * s, lag)


def _nuisance_basis(n: int, lag: float) -> np.ndarray:
    """Orthonormal columns of what the lagged hinge leaves free besides the breakpoint: the
    angle at rest and the lag's state at the first sample, whatever came before the ramp (a
    settle that ended while the lag still decayed, the ramp up before a ramp back down), an
    angle ``1 - p^k`` with the lag's pole ``p ~ e^{-1 / lag}``."""
    decay = _lag_pole(lag) ** np.arange(n)
    q, _ = np.linalg.qr(np.column_stack([np.ones(n), 1.0 - decay]))
    return q


def lagged_apos_sse(u: np.ndarray, y: np.ndarray, breakpoints: np.ndarray,
                    lag: float) -> np.ndarray:
    """SSE of the lagged tied hinge at each of `breakpoints`, for a ramp in recording order.

    For a breakpoint ``d`` the model is ``a0 + a1 L[s] + a2 L[s^2] + c (1 - e^{-k/lag})``,
    ``s = max(u - d, 0)``, where ``L`` is the lag of `lag` samples: the A-pos hinge (3.6) as
    the angle of a plant whose flow reaches the angle through ``1 / (tau s + 1)``. The
    constant is the angle at rest, which the lag passes unchanged; the last term is the lag's
    free state at the first sample (`_nuisance_basis`), which also absorbs `L`'s start from
    rest. Columns are scaled to ``s / (max(u) - d)``; a candidate whose columns are collinear
    gets its SSE by `lstsq`.
    """
    q = _nuisance_basis(u.size, lag)
    yc = y - q @ (q.T @ y)
    syy = float(yc @ yc)
    out = np.empty(breakpoints.size)
    for start in range(0, breakpoints.size, _LAG_BLOCK):
        d = breakpoints[start:start + _LAG_BLOCK]
        c1, c2 = _lagged_columns(u, d, lag)
        c1 -= (c1 @ q) @ q.T
        c2 -= (c2 @ q) @ q.T
        g11 = np.einsum("ij,ij->i", c1, c1)
        g22 = np.einsum("ij,ij->i", c2, c2)
        g12 = np.einsum("ij,ij->i", c1, c2)
        b1, b2 = c1 @ yc, c2 @ yc
        det = g11 * g22 - g12 * g12
        ok = det > _PIVOT_RTOL * g11 * g22
        with np.errstate(divide="ignore", invalid="ignore"):
            explained = (g22 * b1 * b1 - 2.0 * g12 * b1 * b2 + g11 * b2 * b2) / det
        sse = np.maximum(syy - explained, 0.0)
        for i in np.flatnonzero(~ok):
            X = np.column_stack([c1[i], c2[i]])
            beta, *_ = np.linalg.lstsq(X, yc, rcond=None)
            r = yc - X @ beta
            sse[i] = float(r @ r)
        out[start:start + d.size] = sse
    return out


def apos_fitted(u_valve: Any, angle: Any, d_hat: float, *, lag: float = 0.0) -> np.ndarray:
    """The A-pos model's angle at breakpoint `d_hat`, least squares, in the samples' order.

    The tied hinge (3.6) of `identify_apos` (with a `lag` of a sample or more, the lagged hinge
    of `lagged_apos_sse`, samples in recording order) fitted at the given half-width: what a
    plot of a ramp lays over the measured angle. `d_hat` is a positive current in the ramp's
    direction, as `DeadbandFit.d_hat`.
    """
    u, y, direction = _prepare(u_valve, angle, 8, sort=False)
    lag = _check_lag(lag)
    d = _check_pos("d_hat", d_hat)
    if lag >= 1.0:
        c1, c2 = _lagged_columns(u, np.array([d]), lag)
        X = np.column_stack([c1[0], c2[0], _nuisance_basis(u.size, lag)])
    else:
        s = np.maximum(u - d, 0.0) / max(float(u.max()) - d, 1e-300)
        X = np.column_stack([np.ones(u.size), s, s * s])
    beta, *_ = np.linalg.lstsq(X, y, rcond=None)
    return direction * (X @ beta)


def _identify_apos_lagged(u_valve: Any, angle: Any, lag: float,
                          min_segment: int) -> DeadbandFit:
    """`identify_apos` with the lag: the same candidates, motion test and checks."""
    u_t, y_t, direction = _prepare(u_valve, angle, 8, sort=False)
    order = np.argsort(u_t, kind="stable")
    u = u_t[order]
    search = _search(u, y_t[order], 2, min_segment)
    # Each candidate costs a pass over the ramp. On a long ramp a grid of at most
    # _LAG_GRID candidates comes first, then every candidate around its best: the objective
    # of a lagged response changes over many samples, and the grid step stays far below the
    # breakpoint's standard error (a 0.002/s ramp of 15000 samples: 3e-4 of V_max).
    stride = max(1, search.k.size // _LAG_GRID)
    picked = np.arange(0, search.k.size, stride)
    coarse = lagged_apos_sse(u_t, y_t, u[search.k[picked]], lag)
    if stride > 1:
        around = int(picked[np.argmin(coarse)])
        fine = np.arange(max(0, around - 3 * stride), min(search.k.size, around + 3 * stride + 1))
        fine = np.setdiff1d(fine, picked)
        picked = np.concatenate([picked, fine])
        coarse = np.concatenate([coarse, lagged_apos_sse(u_t, y_t, u[search.k[fine]], lag)])
        keep = np.argsort(picked)
        picked, coarse = picked[keep], coarse[keep]
    k, sse = search.k[picked], coarse
    best = int(np.argmin(sse))
    index = int(k[best])
    # motion against the model without the hinge: rest and the lag's state at the start
    q = _nuisance_basis(u.size, lag)
    rest = y_t - q @ (q.T @ y_t)
    _motion_check(float(rest @ rest), float(sse[best]), u.size, search.k.size)
    d_hat = float(u[index])
    _check_start(index, search.lo, d_hat)
    rmse = math.sqrt(float(sse[best]) / u.size)
    c1, c2 = _lagged_columns(u_t, np.array([d_hat]), lag)
    X = np.column_stack([c1[0], c2[0], q])
    beta, *_ = np.linalg.lstsq(X, y_t, rcond=None)
    span = float(u.max()) - d_hat
    rest_angle = float(q[0] @ beta[2:])  # the angle at the first sample, before any flow
    coeffs = (rest_angle, float(beta[0] / span), float(beta[1] / span**2))
    return DeadbandFit(d_hat, index, rmse, coeffs, "apos", int(u.size), direction,
                       profile_se(u, k, sse))


def identify_avel(
    u_valve: Any,
    angle: Any,
    dt: float,
    *,
    cutoff_hz: float = 0.5,
    order: int = 2,
    min_segment: int = 10,
) -> DeadbandFit:
    """Identify the deadband half-width by the A-vel velocity fit (Appendix B.3).

    The angle is differentiated in recording order by central differences divided by `dt`
    (``np.gradient``), low-pass filtered without phase lag (Butterworth of `order`, run
    forward and backward by ``scipy.signal.filtfilt``), sorted by input, and fitted with the
    tied segmented model with a line in the active region:

    .. math::

        \\hat{\\dot\\gamma}_i = a_0 + H_{k,i} \\, a_1 s_i, \\qquad s_i = u_i - u_k,
        \\qquad \\hat d = u_{\\hat k}.

    Parameters
    ----------
    u_valve, angle : array_like
        Recorded slow ramp in recording order at the uniform sample time `dt`.
    dt : float
        Sample time [s], > 0.
    cutoff_hz : float
        Filter cutoff [Hz], below the Nyquist frequency. The default 0.5 Hz suits ramps of
        ``alpha ~ 0.002 / s`` at 100 Hz: the velocity past the breakpoint grows over tens of
        seconds, while the zero-phase filter's ~0.5 s smoothing is worth ``alpha * 0.5 = 0.001``
        of input and is symmetric about the breakpoint.
    order : int
        Butterworth order, >= 1.
    min_segment : int
        Minimum number of samples on each side of a candidate breakpoint, >= 3.

    Returns
    -------
    DeadbandFit
        ``method="avel"``, ``coeffs = (a0, a1)`` of the velocity line, ``rmse`` of the velocity
        fit [angle units / s].

    Raises
    ------
    DeadbandIdentificationError
        As :func:`identify_apos`. The motion test uses the raw angle and the position model at
        the A-vel breakpoint, because filtered velocity residuals are far from independent.
    """
    dt = _check_pos("dt", dt)
    cutoff_hz = _check_pos("cutoff_hz", cutoff_hz)
    order = _check_int("order", order, 1)
    nyquist = 0.5 / dt
    if not cutoff_hz < nyquist:
        raise DeadbandIdentificationError(
            f"cutoff_hz must be below the Nyquist frequency {nyquist:g} Hz, got {cutoff_hz!r}"
        )
    u_t, y_t, direction = _prepare(u_valve, angle, 8, sort=False)
    b, a = signal.butter(order, cutoff_hz, fs=1.0 / dt)
    padlen = 3 * max(len(a), len(b))
    if u_t.size <= max(padlen, 8):
        raise DeadbandIdentificationError(
            f"too few samples for the velocity filter: got {u_t.size}, need more than {padlen}"
        )
    vel = signal.filtfilt(b, a, np.gradient(y_t, dt))
    perm = _sort_order(u_t)
    if perm is not None:
        u_t, y_t, vel = u_t[perm], y_t[perm], vel[perm]
    search = _search(u_t, vel, 1, min_segment)
    sse = search.curve()
    best = int(np.argmin(sse))
    index = int(search.k[best])
    j = int(np.searchsorted(u_t, u_t[index], side="right"))
    _motion_check(_sse_constant(y_t), _exact_sse(u_t, y_t, j, 2), u_t.size, search.k.size)
    d_hat = float(u_t[index])
    _check_start(index, search.lo, d_hat)
    coeffs = search.coeffs(index)
    rmse = math.sqrt(float(sse[best]) / u_t.size)
    return DeadbandFit(d_hat, index, rmse, coeffs, "avel", int(u_t.size), direction)


def identify_threshold(
    u_valve: Any, angle: Any, *, n_base: int = 200, k_sigma: float = 4.0, n_consecutive: int = 1
) -> DeadbandFit:
    """Identify the deadband half-width with the noise-band threshold detector (B.4).

    .. math::

        \\hat d = \\min \\{ u_i \\mid i \\ge N_{base}, \\;
                  |\\gamma_i - \\mu_0| > k_\\sigma \\sigma_0 \\}

    with ``mu_0`` and ``sigma_0`` (``ddof=1``) the mean and standard deviation of the first
    `n_base` samples of the ramp, which must lie in the dead region. The search starts after
    the baseline, which is at rest by assumption. The detector is deliberately simple: it
    triggers late by the time the angle needs to leave the band, and, as written in (B.4)
    (``n_consecutive=1``), a long dead region of white noise holds a ``k_sigma`` excursion by
    chance (about 1.6 expected in 25 000 samples at ``k_sigma = 4``), which triggers it early.
    ``n_consecutive > 1`` requires that many consecutive samples outside the band and reports
    the first of them.

    Parameters
    ----------
    u_valve, angle : array_like
        Recorded slow ramp, 1-D, same length.
    n_base : int
        Number of baseline samples, >= 2.
    k_sigma : float
        Band half-width in baseline standard deviations, > 0.
    n_consecutive : int
        Consecutive samples outside the band needed to trigger, >= 1 (1 is (B.4) as written).

    Returns
    -------
    DeadbandFit
        ``method="threshold"``, ``rmse = nan``, ``coeffs = ()``.

    Raises
    ------
    DeadbandIdentificationError
        On invalid input, too few samples, an angle that never leaves the band, or one that
        leaves it on the first sample after the baseline (the ramp started past the deadband).
    """
    n_base = _check_int("n_base", n_base, 2)
    k_sigma = _check_pos("k_sigma", k_sigma)
    n_consecutive = _check_int("n_consecutive", n_consecutive, 1)
    u, y, direction = _prepare(u_valve, angle, n_base + n_consecutive + 1)
    base = y[:n_base]
    mu0 = float(np.mean(base))
    sigma0 = float(np.std(base, ddof=1))
    outside = np.abs(y[n_base:] - mu0) > k_sigma * sigma0
    if n_consecutive > 1:
        run = np.convolve(outside.astype(np.int64), np.ones(n_consecutive, np.int64), "valid")
        outside = run == n_consecutive
    out = np.flatnonzero(outside)
    if out.size == 0:
        raise DeadbandIdentificationError(
            f"no motion detected: the angle never leaves the {k_sigma:g}-sigma band of the "
            f"first {n_base} samples" + (
                f" for {n_consecutive} consecutive samples" if n_consecutive > 1 else ""
            )
        )
    index = int(out[0]) + n_base
    if index == n_base:
        raise DeadbandIdentificationError(
            "the angle leaves the noise band on the first sample after the baseline: the ramp "
            "must start below the deadband with at least n_base samples at rest"
        )
    d_hat = float(u[index])
    if not d_hat > 0.0:
        raise DeadbandIdentificationError(
            f"threshold crossed at non-positive current {d_hat!r} in the ramp direction"
        )
    return DeadbandFit(d_hat, index, math.nan, (), "threshold", int(u.size), direction)


_METHODS = {"apos": identify_apos, "avel": identify_avel, "threshold": identify_threshold}


def identify_deadband(u_valve: Any, angle: Any, *, method: str = "apos", **kw: Any) -> DeadbandFit:
    """Identify the deadband half-width with the named method.

    Parameters
    ----------
    u_valve, angle : array_like
        Recorded slow ramp.
    method : {"apos", "avel", "threshold"}
        Estimator; ``"avel"`` needs ``dt=``.
    **kw
        Keyword arguments of the chosen estimator.

    Returns
    -------
    DeadbandFit

    Raises
    ------
    DeadbandIdentificationError
        For an unknown method, a missing or unknown keyword, or any error of the estimator.
    """
    fn = _METHODS.get(method) if isinstance(method, str) else None
    if fn is None:
        raise DeadbandIdentificationError(
            f"unknown method {method!r}; choose one of {sorted(_METHODS)}"
        )
    try:
        inspect.signature(fn).bind(u_valve, angle, **kw)
    except TypeError as exc:
        raise DeadbandIdentificationError(f"bad arguments for method {method!r}: {exc}") from None
    return fn(u_valve, angle, **kw)


# ------------------------------------------------------------------- flow line from step rates
FLOW_LINE_MIN_ROOT = 0.1
"""A flow line whose root lies further below zero than this [V_max] is rejected; a root just
below zero is a zero half-width seen through noise."""

@dataclass(frozen=True)
class FlowLineFit:
    """Valve flow line ``rate = a (v - d)`` through steady rates at several valve currents.

    Attributes
    ----------
    d_hat, d_se : float
        Half-width where the flow line starts (valve units) and its standard error.
    K, K_se : float
        Rate at full valve, ``a (1 - d)`` (the useful-actuation gain of the deadband model
        (3.3) with a normalised valve), and its standard error.
    n_levels : int
        Distinct valve currents.
    """

    d_hat: float
    d_se: float
    K: float
    K_se: float
    n_levels: int


def identify_flow_line(valves: Any, rates: Any, rate_ses: Any) -> FlowLineFit:
    """Fit the flow line of the deadband model to steady rates measured at valve currents.

    In the deadband model (3.3) with a normalised valve the plant is driven by
    ``u_LTI = (v - d) / (1 - d)`` while open, so the steady angle rate of a step to current
    ``v`` is ``K (v - d) / (1 - d) = a v + b`` with ``a = K / (1 - d)`` and ``b = -a d``: a
    straight line in ``v`` whose root is the half-width. Weighted least squares on
    ``(v_i, rate_i)`` with weights ``1 / rate_se_i^2`` gives ``(a, b)`` and their covariance;
    ``d = -b / a`` and ``K = a + b`` (the rate at ``v = 1``), with standard errors by the delta
    method.

    Parameters
    ----------
    valves : array_like
        Valve currents of the steps (one direction, mirrored to positive), normalised.
    rates : array_like
        Their steady angle rates (mirrored to positive) [rad/s].
    rate_ses : array_like
        Standard errors of the rates, > 0.

    Raises
    ------
    DeadbandIdentificationError
        Fewer than two distinct currents, non-finite or non-positive values, a line that does
        not rise with the current, or a root below ``-FLOW_LINE_MIN_ROOT``.
    """
    try:
        v = np.asarray(valves, dtype=float).ravel()
        r = np.asarray(rates, dtype=float).ravel()
        se = np.asarray(rate_ses, dtype=float).ravel()
    except (TypeError, ValueError) as exc:
        raise DeadbandIdentificationError(f"valves, rates and rate_ses must be numeric ({exc})") \
            from None
    if not v.size == r.size == se.size:
        raise DeadbandIdentificationError(
            f"valves, rates and rate_ses differ in length ({v.size}, {r.size}, {se.size})")
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(r)) and np.all(np.isfinite(se))):
        raise DeadbandIdentificationError("valves, rates and rate_ses must be finite")
    if np.any(v <= 0) or np.any(v > 1) or np.any(r <= 0) or np.any(se <= 0):
        raise DeadbandIdentificationError(
            "valves must lie in (0, 1] and rates and their standard errors be positive")
    levels = np.unique(np.round(v, 9))
    if levels.size < 2:
        raise DeadbandIdentificationError(
            f"the flow line needs steps at two or more valve currents, got {levels.size}")
    sw = 1.0 / se
    A = np.column_stack([v, np.ones_like(v)]) * sw[:, None]
    (a, b), *_ = np.linalg.lstsq(A, r * sw, rcond=None)
    if not a > 0:
        raise DeadbandIdentificationError(
            f"the steady rate does not rise with the valve current (slope {a:.4g})")
    cov = np.linalg.inv(A.T @ A)
    d = -b / a          # below the smallest current, as every rate is positive
    if d < -FLOW_LINE_MIN_ROOT:
        raise DeadbandIdentificationError(
            f"the flow line would start at a current of {d:.4f}: the rates do not scale with "
            "the valve opening as the deadband model (3.3) says")
    grad_d = np.array([b / a ** 2, -1.0 / a])
    grad_k = np.array([1.0, 1.0])
    return FlowLineFit(d_hat=float(d), d_se=float(math.sqrt(grad_d @ cov @ grad_d)),
                       K=float(a + b), K_se=float(math.sqrt(grad_k @ cov @ grad_k)),
                       n_levels=int(levels.size))
