"""Plant identification from a standstill step experiment (thesis Section 3.6.1).

`fit_step` with ``fit_delay=False`` is the thesis estimator: Levenberg-Marquardt on the step
response (3.16) of ``K/(s(tau s+1))`` started from the asymptote guess. With ``fit_delay=True`` it
also fits the transport delay of ``K e^{-theta s}/(s(tau s+1))``, the extension thesis Section 5.4
asks for after the delay of Chapter 4 was folded into the fitted lag (0.288 s = 0.17 s delay +
0.118 s true lag).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares, minimize_scalar

__all__ = [
    "PlantIdentificationError",
    "StepFit",
    "step_response",
    "fit_step",
]

_REASONS = ("no_motion", "saturated", "too_short", "not_converged", "bad_input")

#: Fewest samples after the step onset that `fit_step` accepts.
MIN_SAMPLES = 20
#: The active part after the delay must last at least this many fitted lags.
MIN_SPAN_TAU = 1.0


class PlantIdentificationError(ValueError):
    """Step data that cannot be identified; `reason` says why.

    Attributes
    ----------
    reason : str
        One of ``"no_motion"``, ``"saturated"``, ``"too_short"``, ``"not_converged"``,
        ``"bad_input"``.
    """

    def __init__(self, reason: str, message: str) -> None:
        if reason not in _REASONS:
            raise ValueError(f"unknown reason {reason!r}")
        super().__init__(f"{reason}: {message}")
        self.reason = reason


@dataclass(frozen=True)
class StepFit:
    """Result of `fit_step`.

    Attributes
    ----------
    K, tau, theta : float
        Gain [rad/s per unit input], lag [s] and delay [s]; ``theta = 0.0`` for the ``"lag"`` model.
    K_se, tau_se, theta_se : float
        Asymptotic standard errors from ``s^2 (J^T J)^{-1}`` with the Jacobian ``J`` of the
        residuals at the optimum and ``s^2 = RSS/(N - p)``, plus the effect of the noise in the
        subtracted initial angle ``y0`` (variance ``s^2 / N_0`` when it is the mean of ``N_0``
        pre-step samples, none when the caller passes `y0`), which shifts every sample alike and
        otherwise dominates the error of tau. ``theta_se`` is NaN for the ``"lag"`` model; the step
        response is continuously differentiable in theta, so the same formula holds for the delay.
        NaN where ``J^T J`` is singular.
    rmse, r2 : float
        Root-mean-square residual [rad] and coefficient of determination.
    n_samples : int
        Samples used (those at ``t >= 0``).
    nfev : int
        Residual evaluations of the final nonlinear least-squares call (the delay grid is not
        counted).
    model : str
        ``"lag"`` (3.16) or ``"lag_delay"``.
    """

    K: float
    tau: float
    theta: float
    K_se: float
    tau_se: float
    theta_se: float
    rmse: float
    r2: float
    n_samples: int
    nfev: int
    model: str

    def as_dict(self) -> dict:
        """Return the fields as plain Python scalars."""
        return {k: (v if isinstance(v, str) else (int(v) if isinstance(v, (int, np.integer))
                                                  else float(v)))
                for k, v in dataclasses.asdict(self).items()}


def _shape(ts: np.ndarray, tau: float) -> np.ndarray:
    """Unit step response ``ts - tau (1 - e^{-ts/tau})`` for ``ts >= 0``."""
    return ts + tau * np.expm1(-ts / tau)


def step_response(t, K: float, tau: float, u_step: float, theta: float = 0.0) -> np.ndarray:
    """Evaluate the step response of ``K e^{-theta s} / (s (tau s + 1))``.

    .. math::

        y(t) = K u_{step} \\left[t_\\theta - \\tau \\left(1 - e^{-t_\\theta/\\tau}\\right)\\right],
        \\qquad t_\\theta = \\max(t - \\theta, 0),

    which is thesis (3.16) for ``theta = 0``.

    Parameters
    ----------
    t : array_like
        Time since the step onset [s].
    K, tau : float
        Gain and lag time constant (``tau > 0``).
    u_step : float
        Step amplitude (sign allowed).
    theta : float
        Transport delay [s], >= 0.

    Returns
    -------
    ndarray
        Angle change from the pre-step angle [rad].
    """
    t = np.asarray(t, dtype=float)
    for name, v in (("K", K), ("tau", tau), ("u_step", u_step), ("theta", theta)):
        if not np.isfinite(v):
            raise ValueError(f"{name} must be finite, got {v}")
    if tau <= 0:
        raise ValueError(f"tau must be > 0, got {tau}")
    if theta < 0:
        raise ValueError(f"theta must be >= 0, got {theta}")
    if not np.all(np.isfinite(t)):
        raise ValueError("t contains NaN or inf")
    return K * u_step * _shape(np.maximum(t - theta, 0.0), tau)


def _jacobian(ts_raw, K, tau, theta, u, with_theta):
    """Jacobian of ``step_response`` with respect to ``(K, tau[, theta])``."""
    ts = np.maximum(ts_raw - theta, 0.0)
    e = np.exp(-ts / tau)
    cols = [u * _shape(ts, tau), K * u * (-(1.0 - e) + (ts / tau) * e)]
    if with_theta:
        cols.append(-K * u * (1.0 - e))
    return np.column_stack(cols)


def _noise_sigma(y: np.ndarray) -> float:
    """Robust white-noise std from second differences (smooth signals cancel)."""
    if y.size < 5:
        return 0.0
    d2 = np.diff(y, 2)
    mad = np.median(np.abs(d2 - np.median(d2)))
    return float(1.4826 * mad / math.sqrt(6.0))


def _window_slopes(t: np.ndarray, y: np.ndarray, w: int) -> np.ndarray:
    """Least-squares slopes over non-overlapping windows of `w` samples, ending at the last one."""
    n = t.size
    slopes = []
    for end in range(n, w - 1, -w):
        tt, yy = t[end - w:end], y[end - w:end]
        tc = tt - tt.mean()
        slopes.append(float(np.dot(tc, yy - yy.mean()) / np.dot(tc, tc)))
    return np.array(slopes[::-1])


def _check_saturated(t, y, direction, sigma, dt):
    n = t.size
    w = max(10, n // 8)
    if n < 2 * w:
        return
    slopes = direction * _window_slopes(t, y, w)
    s_end, s_max = slopes[-1], slopes.max()
    se = sigma * math.sqrt(12.0 / (w * (w * w - 1.0))) / dt
    # Without saturation the rate of (3.16) grows monotonically, so the last window is the fastest.
    if s_end < 0.25 * s_max and s_max - s_end > 6.0 * se:
        raise PlantIdentificationError(
            "saturated",
            f"the angle rate drops from {s_max:.4g} to {s_end:.4g} rad/s at the end of the data "
            "(mechanical stop, or the input was switched off): pass only the active part of the "
            "step, before the stop is reached")


def _covariance_se(J: np.ndarray, rss: float, n: int, n_y0: float) -> np.ndarray:
    p = J.shape[1]
    s2 = rss / max(n - p, 1)
    JTJ = J.T @ J
    try:
        if np.linalg.cond(JTJ) > 1e14:
            raise np.linalg.LinAlgError
        JTJ_inv = np.linalg.inv(JTJ)
    except np.linalg.LinAlgError:
        return np.full(p, np.nan)
    cov = s2 * JTJ_inv
    if n_y0 > 0:
        # An error in the subtracted initial angle shifts every sample alike; the model has no
        # offset, so it moves the estimate by (J^T J)^{-1} J^T 1 per rad of y0 error.
        g = JTJ_inv @ J.sum(axis=0)
        cov = cov + np.outer(g, g) * s2 / n_y0
    d = np.diag(cov)
    return np.where(d >= 0, np.sqrt(np.abs(d)), np.nan)


def _asymptote_guess(ts, y, u):
    """Initial ``(K0, tau0)`` from a line fitted to the last third of the data (Section 3.6.1)."""
    n = ts.size
    k = max(5, n // 3)
    slope, intercept = np.polyfit(ts[-k:], y[-k:], 1)
    K0 = slope / u
    if not np.isfinite(K0) or K0 <= 0:
        K0 = y[-1] / (u * ts[-1])
    tau0 = -intercept / slope if slope != 0 else np.nan
    span = ts[-1] - ts[0]
    if not np.isfinite(tau0) or tau0 <= 0:
        tau0 = 0.05 * span
    return float(K0), float(min(tau0, 10.0 * span))


def fit_step(t, y, u_step: float, *, fit_delay: bool = False, theta_max: float = 0.5,
             Ts: float | None = None, y0: float | None = None) -> StepFit:
    """Identify ``K`` and ``tau`` (and optionally the delay) from a step experiment.

    Minimises thesis (3.17),

    .. math::

        J = \\sum_{i=1}^{N} \\left[\\varphi(t_i) - y_0 - y(t_i; K, \\tau, \\theta)\\right]^2,

    over the samples with ``t_i >= 0``, with ``y`` from `step_response`.

    ``fit_delay=False`` (model ``"lag"``, the thesis method (3.18)): ``theta = 0``; the start
    point is read from the asymptote of (3.16): a line fitted to the last third of the data has
    slope ``K u`` and time-axis intercept ``tau``; then Levenberg-Marquardt
    (``least_squares(method="lm")``, analytic Jacobian).

    ``fit_delay=True`` (model ``"lag_delay"``): a profile over theta on the grid
    ``0, Ts, 2 Ts, ..., theta_max``; at each theta the gain is linear given tau (variable
    projection, ``K = <g, y> / <g, g>``) and tau is found by a log-spaced grid followed by a
    bounded 1-D minimisation in ``log tau``. The best grid point starts a joint bounded
    trust-region-reflective refinement (``least_squares(method="trf")``, ``theta`` in
    ``[0, theta_max]``, ``tau >= 0.05 Ts``). The global grid keeps the fit off the local minima a
    noisy or slightly tilted trace can create.

    Parameters
    ----------
    t : array_like, shape (N,)
        Time since the step onset [s], strictly increasing; samples at ``t < 0`` are used only for
        the initial angle and the noise level.
    y : array_like, shape (N,)
        Measured angle [rad].
    u_step : float
        Step amplitude in the units ``K`` refers to (normalised useful actuation), nonzero; a
        negative step is allowed.
    fit_delay : bool
        Also fit the transport delay.
    theta_max : float
        Largest delay searched [s].
    Ts : float, optional
        Delay grid spacing [s]; default the median sample interval.
    y0 : float, optional
        Angle before the step; default the mean of the samples at ``t <= 0``, else ``y[0]``.

    Returns
    -------
    StepFit

    Raises
    ------
    PlantIdentificationError
        ``bad_input`` (NaN/inf, shape or length mismatch, non-increasing ``t``, ``u_step = 0``),
        ``too_short`` (fewer than 20 samples at ``t >= 0``, or an active part after the delay
        shorter than one fitted ``tau``), ``no_motion`` (final angle change within the noise),
        ``saturated`` (the rate falls to about zero at the end: a stop was hit),
        ``not_converged`` (solver failure, or ``K <= 0`` / ``tau <= 0``).
    """
    t, y, u, Ts, theta_max, y0, n_y0 = _check_inputs(t, y, u_step, Ts, theta_max, y0)
    sigma = _noise_sigma(y)
    active = t >= 0.0
    ts, ya = t[active], y[active] - y0
    n = ts.size
    if n < MIN_SAMPLES:
        raise PlantIdentificationError(
            "too_short", f"only {n} samples after the step onset, need at least {MIN_SAMPLES}")
    w = max(5, n // 4)
    end_change = float(np.mean(ya[-w:]))
    threshold = max(6.0 * sigma / math.sqrt(w), 1e-12 * (1.0 + abs(y0)))
    if abs(end_change) <= threshold:
        raise PlantIdentificationError(
            "no_motion", f"the angle changes by {end_change:.3g} rad, within the noise "
            f"threshold {threshold:.3g} rad (noise std ~{sigma:.3g} rad): the step did not move "
            "the plant (deadband not exceeded?)")
    if end_change * u < 0:
        raise PlantIdentificationError(
            "not_converged", f"the angle moves by {end_change:.3g} rad, against the sign of "
            f"u_step={u:g}: the fit would need K < 0 (swapped valve or sensor sign?)")
    dt = float(np.median(np.diff(ts)))
    _check_saturated(ts, ya, math.copysign(1.0, u), sigma, dt)

    if fit_delay:
        fit = _fit_lag_delay(ts, ya, u, Ts, theta_max, n_y0)
    else:
        fit = _fit_lag(ts, ya, u, n_y0)
    if fit.tau > 0 and ts[-1] - fit.theta < MIN_SPAN_TAU * fit.tau:
        raise PlantIdentificationError(
            "too_short", f"the active part lasts {ts[-1] - fit.theta:.3g} s after the delay, less "
            f"than {MIN_SPAN_TAU:g} x the fitted tau={fit.tau:.3g} s: K and tau cannot be "
            "separated; use a smaller step amplitude or a longer step")
    return fit


def _check_inputs(t, y, u_step, Ts, theta_max, y0):
    def bad(msg):
        return PlantIdentificationError("bad_input", msg)

    try:
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float)
    except (TypeError, ValueError) as exc:
        raise bad(f"t and y must be numeric arrays ({exc})") from None
    if t.ndim != 1 or y.ndim != 1:
        raise bad(f"t and y must be 1-D, got shapes {t.shape} and {y.shape}")
    if t.size != y.size:
        raise bad(f"t and y differ in length ({t.size} vs {y.size})")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        raise bad("t or y contains NaN or inf")
    if t.size >= 2 and not np.all(np.diff(t) > 0):
        raise bad("t must be strictly increasing")
    if isinstance(u_step, bool) or not np.isscalar(u_step) or not np.isfinite(u_step) \
            or u_step == 0:
        raise bad(f"u_step must be a finite nonzero number, got {u_step!r}")
    if not np.isfinite(theta_max) or theta_max < 0:
        raise bad(f"theta_max must be finite and >= 0, got {theta_max}")
    if t.size < 2:
        raise PlantIdentificationError("too_short", f"only {t.size} samples")
    if Ts is None:
        Ts = float(np.median(np.diff(t)))
    elif not np.isfinite(Ts) or Ts <= 0:
        raise bad(f"Ts must be finite and > 0, got {Ts}")
    if y0 is None:
        pre = t <= 0.0
        n_y0 = int(np.count_nonzero(pre)) or 1
        y0 = float(np.mean(y[pre])) if np.any(pre) else float(y[0])
    elif isinstance(y0, bool) or not np.isscalar(y0) or not np.isfinite(y0):
        raise bad(f"y0 must be a finite number, got {y0!r}")
    else:
        n_y0 = 0  # given by the caller: treated as exact
    return t, y, float(u_step), float(Ts), float(theta_max), float(y0), n_y0


def _finish(ts, y, u, K, tau, theta, J, nfev, model, n_y0):
    r = y - K * u * _shape(np.maximum(ts - theta, 0.0), tau)
    rss = float(r @ r)
    n = ts.size
    se = _covariance_se(J, rss, n, n_y0)
    tss = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - rss / tss if tss > 0 else float("nan")
    theta_se = float(se[2]) if model == "lag_delay" else float("nan")
    return StepFit(K=float(K), tau=float(tau), theta=float(theta), K_se=float(se[0]),
                   tau_se=float(se[1]), theta_se=theta_se, rmse=math.sqrt(rss / n), r2=r2,
                   n_samples=n, nfev=int(nfev), model=model)


def _physical(K, tau, what):
    if not (np.isfinite(K) and np.isfinite(tau)) or K <= 0 or tau <= 0:
        raise PlantIdentificationError(
            "not_converged", f"{what} ended at a non-physical point K={K:.4g}, tau={tau:.4g} "
            "(need K > 0 for the sign of u_step and tau > 0)")


def _fit_lag(ts, y, u, n_y0):
    K0, tau0 = _asymptote_guess(ts, y, u)
    big = 1e6 * (1.0 + float(np.max(np.abs(y))))

    def resid(p):
        K, tau = p
        if tau <= 0:
            # LM rejects any step that raises the cost, so this keeps tau > 0 without bounds.
            return np.full(ts.size, big)
        return K * u * _shape(ts, tau) - y

    def jac(p):
        K, tau = p
        return _jacobian(ts, K, max(tau, 1e-300), 0.0, u, False)

    try:
        res = least_squares(resid, [K0, tau0], jac=jac, method="lm", x_scale="jac")
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise PlantIdentificationError("not_converged", f"Levenberg-Marquardt failed: {exc}")
    K, tau = res.x
    if not res.success:
        raise PlantIdentificationError(
            "not_converged", f"Levenberg-Marquardt did not converge: {res.message}")
    _physical(K, tau, "Levenberg-Marquardt")
    return _finish(ts, y, u, K, tau, 0.0, jac(res.x), res.nfev, "lag", n_y0)


def _fit_lag_delay(ts, y, u, Ts, theta_max, n_y0):
    span = float(ts[-1])
    theta_hi = min(theta_max, span - 10.0 * float(np.median(np.diff(ts))))
    if theta_hi < 0:
        theta_hi = 0.0
    thetas = np.arange(0.0, theta_hi + 0.5 * Ts, Ts)
    thetas = thetas[thetas <= theta_hi + 1e-12]
    tau_lo, tau_hi = 0.05 * Ts, 10.0 * span
    log_taus = np.linspace(math.log(tau_lo), math.log(tau_hi), 48)
    taus = np.exp(log_taus)
    yy = float(y @ y)

    def vp_cost(G):
        # Residual sum of squares after the optimal linear gain: ||y||^2 - <g,y>^2/<g,g>.
        gg = np.einsum("...i,...i->...", G, G)
        gy = G @ y
        with np.errstate(divide="ignore", invalid="ignore"):
            c = yy - np.where(gg > 0, gy * gy / gg, 0.0)
        return c, np.where(gg > 0, gy / np.where(gg > 0, gg, 1.0), 0.0)

    best = (np.inf, 0.0, 0.0, 0.0)
    for theta in thetas:
        tsd = np.maximum(ts - theta, 0.0)
        G = u * (tsd[None, :] + taus[:, None] * np.expm1(-tsd[None, :] / taus[:, None]))
        cost, _ = vp_cost(G)
        i = int(np.argmin(cost))
        lo, hi = log_taus[max(i - 1, 0)], log_taus[min(i + 1, log_taus.size - 1)]

        def prof(lt, tsd=tsd):
            return float(vp_cost(u * _shape(tsd, math.exp(lt))[None, :])[0][0])

        if hi > lo:
            r = minimize_scalar(prof, bounds=(lo, hi), method="bounded",
                                options={"xatol": 1e-6})
            lt, c = float(r.x), float(r.fun)
            if cost[i] < c:
                lt, c = log_taus[i], float(cost[i])
        else:
            lt, c = log_taus[i], float(cost[i])
        if c < best[0]:
            tau = math.exp(lt)
            g = u * _shape(tsd, tau)
            best = (c, float(g @ y / (g @ g)), tau, float(theta))
    _, K0, tau0, theta0 = best
    if not K0 > 0:
        raise PlantIdentificationError(
            "not_converged", f"the delay grid found no positive gain (best K={K0:.4g}); the angle "
            "moves against the sign of u_step")

    def resid(p):
        K, tau, theta = p
        return K * u * _shape(np.maximum(ts - theta, 0.0), tau) - y

    def jac(p):
        return _jacobian(ts, p[0], p[1], p[2], u, True)

    lower = [-np.inf, tau_lo, 0.0]
    upper = [np.inf, np.inf, max(theta_hi, 1e-12)]
    x0 = [K0, min(max(tau0, tau_lo), 0.5 * tau_hi), min(theta0, upper[2])]
    try:
        res = least_squares(resid, x0, jac=jac, method="trf", bounds=(lower, upper),
                            x_scale="jac")
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise PlantIdentificationError("not_converged", f"delay refinement failed: {exc}")
    if not res.success:
        raise PlantIdentificationError(
            "not_converged", f"delay refinement did not converge: {res.message}")
    K, tau, theta = res.x
    _physical(K, tau, "the delay fit")
    return _finish(ts, y, u, K, tau, theta, jac(res.x), res.nfev, "lag_delay", n_y0)
