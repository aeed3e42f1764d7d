"""Plant identification from a standstill step experiment (thesis Section 3.6.1).

`fit_step` with ``fit_delay=False`` is the thesis estimator: Levenberg-Marquardt on the step
response (3.16) of ``K/(s(tau s+1))`` started from the asymptote guess. With ``fit_delay=True`` it
also fits the transport delay of ``K e^{-theta s}/(s(tau s+1))``, the extension thesis Section 5.4
asks for after the delay of Chapter 4 was folded into the fitted lag (0.288 s = 0.17 s delay +
0.118 s true lag).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from scipy.optimize import least_squares, minimize_scalar

from .checks import real_number
from .lag_response import input_response, side_inputs, switches

__all__ = [
    "PlantIdentificationError",
    "StepFit",
    "JointStepFit",
    "WaveFit",
    "step_response",
    "fit_step",
    "fit_steps",
    "lag_standard_errors",
]

_REASONS = ("no_motion", "saturated", "too_short", "not_converged", "bad_input")

#: Fewest samples after the step onset that `fit_step` accepts.
MIN_SAMPLES = 20
#: The active part after the delay must last at least this many fitted lags.
MIN_SPAN_TAU = 1.0
#: Largest transport delay the fits search by default [s].
THETA_MAX = 0.5


class PlantIdentificationError(ValueError):
    """Step data that cannot be identified; `reason` says why.

    Attributes
    ----------
    reason : str
        One of ``"no_motion"``, ``"saturated"``, ``"too_short"``, ``"not_converged"``,
        ``"bad_input"``.
    step : int or None
        For `fit_steps`, the index of the step whose data the error is about (None: the
        shared fit).
    """

    def __init__(self, reason: str, message: str) -> None:
        if reason not in _REASONS:
            raise ValueError(f"unknown reason {reason!r}")
        super().__init__(f"{reason}: {message}")
        self.reason = reason
        self.step = None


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
        NaN where ``J^T J`` is singular. For the ``"lag_delay"`` model (`fit_steps`) the initial
        angle is a fitted parameter instead, and ``theta_se`` (and ``tau_se``) are at least the
        reach of the profile over the delay grid.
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


@dataclass(frozen=True)
class JointStepFit:
    """Result of `fit_steps`: one lag (and delay) shared by every step, a gain per step.

    Attributes
    ----------
    fits : tuple of StepFit
        One per step fitted, in input order: its own gain ``K``, ``K_se``, ``rmse``, ``r2`` and
        ``n_samples``; ``tau``, ``theta``, their standard errors and ``nfev`` are the shared
        fit's, the same in every entry.
    excluded : tuple of (int, PlantIdentificationError)
        The steps left out (index into the input) and why: data no fit can use.
    lag_sum_se : float
        Standard error of ``theta + tau``, the offset of the ramp asymptote, which the steps pin
        much better than its split into delay and lag (for the ``"lag"`` model, that of tau).
    cov : ndarray
        Covariance of ``(K_1, ..., K_n, tau[, theta])`` over the fitted steps.
    rss, dof : float, int
        Residual sum of squares and its degrees of freedom (samples less parameters).
    creep : bool
        True if the model includes each step's initial rate (a vehicle still creeping at the
        onset, `fit_steps`).
    waves : tuple of WaveFit
        The square waves fitted with the steps (`fit_steps`), in input order.
    wave_note : str
        What the square waves did to the lag's and the delay's standard errors, or why the
        fit kept the steps' own estimates; empty without waves.
    """

    fits: tuple
    excluded: tuple
    lag_sum_se: float
    cov: np.ndarray = field(repr=False, compare=False)
    rss: float = float("nan")
    dof: int = 0
    creep: bool = False
    waves: tuple = ()
    wave_note: str = ""

    @property
    def fitted(self) -> tuple:
        """Input indices of `fits`."""
        left_out = {i for i, _ in self.excluded}
        return tuple(i for i in range(len(self.fits) + len(left_out)) if i not in left_out)

    def combined_gain(self) -> tuple:
        """``(K, se)``: the inverse-variance weighted gain of `fits`, its standard error from
        the covariance (the gains share the lag and delay, so their errors are correlated)."""
        n = len(self.fits)
        var = np.array([f.K_se ** 2 for f in self.fits])
        K = np.array([f.K for f in self.fits])
        if not (np.all(np.isfinite(var)) and np.all(var > 0)):
            return float(np.mean(K)), float("nan")
        w = (1.0 / var) / np.sum(1.0 / var)
        v = float(w @ self.cov[:n, :n] @ w)
        return float(w @ K), (math.sqrt(v) if v >= 0 else float("nan"))


@dataclass(frozen=True)
class WaveFit:
    """A square wave's part of `fit_steps`: its own gain by direction (the lag and delay are
    the joint fit's).

    Attributes
    ----------
    K_pos, K_neg : float
        Gain while the input is positive / negative [rad/s per unit of useful actuation];
        NaN for a side the wave never drove.
    K_pos_se, K_neg_se : float
        Their standard errors.
    rmse : float
        Root mean square residual of the wave's samples [rad].
    n_samples, n_switches : int
        Samples, and changes of the input.
    """

    K_pos: float
    K_neg: float
    K_pos_se: float
    K_neg_se: float
    rmse: float
    n_samples: int
    n_switches: int


def _shape(ts: np.ndarray, tau: float) -> np.ndarray:
    """Unit step response ``ts - tau (1 - e^{-ts/tau})`` for ``ts >= 0``."""
    return ts + tau * np.expm1(-ts / tau)


def _pulse(t: np.ndarray, tau, theta: float, t_close) -> np.ndarray:
    """Unit response to an input on over ``[0, t_close)`` through the delay `theta`: the step's
    `_shape` less the same step `t_close` later (the plant is linear past the deadband, and the
    valve closes to zero, inside it). ``t_close = inf`` is the step alone; `tau` and `t_close`
    broadcast against `t`."""
    on = np.maximum(t - theta, 0.0)
    off = np.maximum(t - theta - t_close, 0.0)
    return (on - off) + tau * (np.expm1(-on / tau) - np.expm1(-off / tau))


def step_response(t, K: float, tau: float, u_step: float, theta: float = 0.0,
                  t_close: float = math.inf) -> np.ndarray:
    """Evaluate the step response of ``K e^{-theta s} / (s (tau s + 1))``.

    .. math::

        y(t) = K u_{step} \\left[t_\\theta - \\tau \\left(1 - e^{-t_\\theta/\\tau}\\right)\\right],
        \\qquad t_\\theta = \\max(t - \\theta, 0),

    which is thesis (3.16) for ``theta = 0``. With a finite `t_close` the input returns to zero
    there, and the same response delayed by `t_close` is subtracted (the coast after the valve
    closes: the delay, then the lag's decay).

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
    t_close : float
        Time [s] the input returns to zero, > 0; ``inf`` (default): the step stays on.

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
    if not t_close > 0:
        raise ValueError(f"t_close must be > 0, got {t_close}")
    if not np.all(np.isfinite(t)):
        raise ValueError("t contains NaN or inf")
    return K * u_step * _pulse(t, tau, theta, t_close)


def _jacobian(ts_raw, K, tau, theta, u, with_theta, t_close=math.inf):
    """Jacobian of ``step_response`` with respect to ``(K, tau[, theta])``."""
    def parts(x):
        e = np.exp(-x / tau)
        return -(1.0 - e) + (x / tau) * e, -(1.0 - e)

    d_tau_on, d_theta_on = parts(np.maximum(ts_raw - theta, 0.0))
    d_tau_off, d_theta_off = parts(np.maximum(ts_raw - theta - t_close, 0.0))
    cols = [u * _pulse(ts_raw, tau, theta, t_close), K * u * (d_tau_on - d_tau_off)]
    if with_theta:
        cols.append(K * u * (d_theta_on - d_theta_off))
    return np.column_stack(cols)


def lag_standard_errors(steps, tau: float, theta: float, sigma: float, waves=()) -> tuple:
    """Standard errors ``(tau_se, theta_se)`` that `fit_steps` reaches on `steps` at best.

    The Cramer-Rao bound of the shared lag and delay for white sensor noise `sigma` [rad],
    with each step's initial angle and gain free (the fit's linear parameters): the Fisher
    information of ``(tau, theta)`` is the sum over the steps of what is left of it once the
    step's own parameters are projected out (its Schur complement), and the bound the inverse.
    An experiment uses it to plan its steps before it fits them.

    Parameters
    ----------
    steps : sequence of (t, K, u, t_close)
        Each step's sample times since its onset [s] (array), gain [rad/s per unit of `u`],
        amplitude and close time [s] (``inf``: the step stays on).
    tau, theta : float
        Lag [s] (> 0) and delay [s] (>= 0) at which the bound is evaluated.
    sigma : float
        Standard deviation of the sensor noise [rad], > 0.
    waves : sequence of (t, u, K_pos, K_neg)
        Square waves as `fit_steps` takes them (sample times, the input held from each), with
        the gain of each direction; the initial angle and both gains free.

    Returns
    -------
    tuple of float
        ``(tau_se, theta_se)``; ``inf`` where the steps do not identify them.
    """
    if not (math.isfinite(tau) and tau > 0 and math.isfinite(theta) and theta >= 0
            and math.isfinite(sigma) and sigma > 0):
        raise ValueError(f"need tau > 0, theta >= 0, sigma > 0; got {tau}, {theta}, {sigma}")
    info = np.zeros((2, 2))
    for t, K, u, t_close in steps:
        t = np.asarray(t, dtype=float)
        J = _jacobian(t, K, tau, theta, u, True, t_close)      # columns K, tau, theta
        info += _schur(np.column_stack([np.ones(t.size), J[:, 0]]), J[:, 1:])
    for t, u, K_pos, K_neg in waves:
        t = np.asarray(t, dtype=float)
        own, shared = [np.ones(t.size)], np.zeros((t.size, 2))
        for K, side in zip((K_pos, K_neg), side_inputs(u)):
            R, R_tau, R_theta = input_response(t, *switches(t, side), tau, theta)
            if np.any(R):
                own.append(R)
                shared += K * np.column_stack([R_tau, R_theta])
        info += _schur(np.column_stack(own), shared)
    try:
        cov = np.linalg.inv(info) * sigma ** 2
    except np.linalg.LinAlgError:
        return math.inf, math.inf
    var = np.diag(cov)
    return tuple(float(math.sqrt(v)) if v > 0 and math.isfinite(v) else math.inf
                 for v in var)


def _schur(own: np.ndarray, shared: np.ndarray) -> np.ndarray:
    """Information of the `shared` columns left once the `own` ones are projected out (zero
    for a record with no response)."""
    A, B = own.T @ own, own.T @ shared
    try:
        return shared.T @ shared - B.T @ np.linalg.solve(A, B)
    except np.linalg.LinAlgError:
        return np.zeros((shared.shape[1], shared.shape[1]))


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


def _covariance(J: np.ndarray, rss: float, n_y0: int = 0) -> np.ndarray:
    """Covariance ``s^2 (J^T J)^{-1}`` of the estimate, plus the noise of a subtracted initial
    angle, the mean of `n_y0` samples (0: given, exact, or fitted). NaN where ``J^T J`` is
    singular."""
    n, p = J.shape
    s2 = rss / max(n - p, 1)
    JTJ = J.T @ J
    try:
        if np.linalg.cond(JTJ) > 1e14:
            raise np.linalg.LinAlgError
        JTJ_inv = np.linalg.inv(JTJ)
    except np.linalg.LinAlgError:
        return np.full((p, p), np.nan)
    cov = s2 * JTJ_inv
    if n_y0 > 0:
        # An error in the subtracted initial angle shifts every sample alike; the model has no
        # offset, so it moves the estimate by (J^T J)^{-1} J^T 1 per rad of y0 error.
        g = JTJ_inv @ J.sum(axis=0)
        cov = cov + np.outer(g, g) * s2 / n_y0
    return cov


def _standard_errors(cov: np.ndarray) -> np.ndarray:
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


def fit_step(t, y, u_step: float, *, fit_delay: bool = False, theta_max: float = THETA_MAX,
             Ts: float | None = None, y0: float | None = None,
             t_close: float = math.inf) -> StepFit:
    """Identify ``K`` and ``tau`` (and optionally the delay) from a step experiment.

    Minimises thesis (3.17),

    .. math::

        J = \\sum_{i=1}^{N} \\left[\\varphi(t_i) - y_0 - y(t_i; K, \\tau, \\theta)\\right]^2,

    over the samples with ``t_i >= 0``, with ``y`` from `step_response`. Where the input
    returned to zero within the data (`t_close`), the delay fit also fits the coast after it,
    which shows the delay and lag a second time; the thesis fit uses the samples before it.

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
    noisy or slightly tilted trace can create. This is `fit_steps` of one step: the samples at
    ``t <= 0`` enter the fit, with the initial angle (unless `y0` is given) and, where that
    makes the lag's error smaller, the initial rate as further linear parameters.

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
    t_close : float
        Time [s] the input returned to zero (> 0); ``inf`` (default): on to the end.

    Returns
    -------
    StepFit

    Raises
    ------
    PlantIdentificationError
        ``bad_input`` (NaN/inf, shape or length mismatch, non-increasing ``t``, ``u_step = 0``),
        ``too_short`` (fewer than 20 samples in ``0 <= t < t_close``, or an active part after the
        delay shorter than one fitted ``tau``), ``no_motion`` (angle change at the close
        within the noise), ``saturated`` (the rate falls to about zero before the close: a stop
        was hit),
        ``not_converged`` (solver failure, or ``K <= 0`` / ``tau <= 0``).
    """
    d = _step_data(t, y, u_step, Ts, theta_max, y0, t_close)
    if fit_delay:
        fit = _fit_lag_delay(d.t, d.y, d.u, d.Ts, d.theta_max, True, d.t_close) if d.n_y0 \
            else _fit_lag_delay(d.t, d.y - d.y0, d.u, d.Ts, d.theta_max, False, d.t_close)
    else:
        fit = _fit_lag(d.ts, d.ya, d.u, d.n_y0)
    _check_span(float(d.ts[-1]), fit)
    return fit


def fit_steps(steps, *, waves=(), fit_delay: bool = True, theta_max: float = THETA_MAX,
              Ts: float | None = None) -> JointStepFit:
    """Identify one ``tau`` (and ``theta``) from several step experiments, a gain per step.

    Minimises the sum of (3.17) over the steps,

    .. math::

        J = \\sum_j \\sum_{i} \\left[\\varphi_j(t_i) - y_{0,j}
            - y(t_i; K_j, \\tau, \\theta)\\right]^2,

    by the profile and refinement of `fit_step` (``fit_delay=True``; with ``False`` the delay
    grid is only ``theta = 0``). This is the maximum-likelihood estimate for white sensor
    noise of the plant the steps share; a combination of separate fits, weighted by their own
    standard errors, leans toward the steps whose noise happened to make the lag look large (the
    error of a lag estimate grows as the lag shrinks). Each step keeps its own gain: steps at
    different currents pass different flow past a misestimated deadband.

    Parameters
    ----------
    steps : sequence of (t, y, u_step) or (t, y, u_step, t_close)
        Each as `fit_step` takes it.
    waves : sequence of (t, y, u)
        Square waves (`experiments.StepConfig.wave`): sample times [s], angles [rad] and the
        useful actuation held from each sample on (zero before the first; its sign the
        direction). Each has its own initial angle and a gain per direction, and shares the
        lag and delay with the steps (`lag_response`): the steps' fit is refined with them
        jointly. A wave no fit can use, or a joint fit that does not converge to a physical
        point with finite standard errors, leaves the steps' fit as it was, with the reason
        in `JointStepFit.wave_note`.
    fit_delay, theta_max, Ts
        As in `fit_step`; ``Ts`` defaults to the first step's median sample interval.

    Returns
    -------
    JointStepFit
        Steps that fail the checks of `fit_step` before any fit are left out (`excluded`).

    Raises
    ------
    PlantIdentificationError
        The first step's error if no step can be used, else the shared fit's
        (``not_converged``, ``too_short`` if even the longest step is shorter than one lag).
    """
    parts, spans, excluded = [], [], []
    for i, step in enumerate(steps):
        try:
            if len(step) not in (3, 4):
                raise PlantIdentificationError(
                    "bad_input", f"a step is (t, y, u_step[, t_close]), got {len(step)} items")
            d = _step_data(*step[:3], Ts, theta_max, None, *step[3:])
        except PlantIdentificationError as exc:
            exc.step = i
            excluded.append((i, exc))
            continue
        Ts, theta_max = d.Ts, d.theta_max
        parts.append((d.t, d.y, d.u, True, d.t_close))
        spans.append(float(d.ts[-1]))
    if not parts:
        if excluded:
            raise excluded[0][1]
        raise PlantIdentificationError("bad_input", "no step to fit")
    joint = _fit_creep_if_it_pays(parts, Ts, theta_max, fit_delay)
    _check_span(max(spans), joint.fits[0])
    joint = dataclasses.replace(joint, excluded=tuple(excluded))
    return _with_waves(joint, parts, waves, Ts, theta_max, fit_delay) if len(waves) else joint


WAVE_STARTS_SE = 2.0
"""The joint fit with the square waves starts from the steps' delay and this many of its
standard errors either side, and keeps the best: the waves' cost has a minimum a period of
theirs away from the true delay, which the steps' estimate is far nearer."""


def _wave_parts(waves):
    """``(t, y, sides, n_switches)`` of each usable wave (``sides``: ``(t_k, du_k)`` of the
    positive and the negative input, those it has), and the reasons of the others."""
    parts, notes = [], []
    for i, wave in enumerate(waves):
        try:
            t, y, u = (np.asarray(x, dtype=float) for x in wave)
        except (TypeError, ValueError):
            notes.append(f"wave {i + 1}: not (t, y, u) arrays")
            continue
        if not (t.ndim == 1 and t.shape == y.shape == u.shape and t.size >= MIN_SAMPLES):
            notes.append(f"wave {i + 1}: t, y and u must be 1-d, of one length, at least "
                         f"{MIN_SAMPLES} samples")
        elif not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))
                  and np.all(np.isfinite(u))):
            notes.append(f"wave {i + 1}: non-finite samples")
        elif np.any(np.diff(t) <= 0):
            notes.append(f"wave {i + 1}: sample times not increasing")
        else:
            n_switches = switches(t, u)[0].size
            if n_switches == 0:
                notes.append(f"wave {i + 1}: the input never leaves zero")
                continue
            sides = [switches(t, side) for side in side_inputs(u)]
            parts.append((t, y, [sw if sw[0].size else None for sw in sides], n_switches))
            continue
    return parts, notes


def _with_waves(joint: JointStepFit, steps, waves, Ts, theta_max, with_theta) -> JointStepFit:
    """`joint` refined by least squares over the steps (`_fit_shared`'s model, with its
    initial rates where `joint` has them) and the waves together; `joint` with the reason
    in `wave_note` where that fails."""
    parts, notes = _wave_parts(waves)
    f0 = joint.fits[0]

    def kept(why):
        return dataclasses.replace(joint, wave_note="; ".join(notes + [why]))

    if not parts:
        return kept("the steps' fit alone")
    creep = joint.creep
    # parameters: per step [y0, v0 (with the creep), K], per wave [y0, K_pos, K_neg] (the
    # sides it drives), then tau[, theta]
    layout, n_lin = [], 0
    for _ in steps:
        names = ("y0", "v0", "K") if creep else ("y0", "K")
        layout.append({name: n_lin + i for i, name in enumerate(names)})
        n_lin += len(names)
    for _, _, sides, _ in parts:
        names = ["y0"] + [name for name, sw in zip(("K_pos", "K_neg"), sides) if sw is not None]
        layout.append({name: n_lin + i for i, name in enumerate(names)})
        n_lin += len(names)
    n_rows = sum(p[0].size for p in steps) + sum(p[0].size for p in parts)

    @functools.lru_cache(maxsize=1)
    def columns(tau, theta):
        """Per record: the columns of its linear parameters, and the derivatives of the model
        in tau and theta per unit of each (as dicts by name). The last point's are kept:
        least squares asks for the residuals and the Jacobian at the same point."""
        out = []
        for t, _, u, _, t_close in steps:
            d = _jacobian(t, 1.0, tau, theta, u, True, t_close)
            lin = {"y0": np.ones(t.size), "K": d[:, 0]}
            nonlin = {"K": (d[:, 1], d[:, 2])}
            if creep:
                lin["v0"] = _creep(t, tau)
                nonlin["v0"] = (_creep_dtau(t, tau), np.zeros(t.size))
            out.append((lin, nonlin))
        for t, _, sides, _ in parts:
            lin, nonlin = {"y0": np.ones(t.size)}, {}
            for name, sw in zip(("K_pos", "K_neg"), sides):
                if sw is not None:
                    R, R_tau, R_theta = input_response(t, *sw, tau, theta)
                    lin[name], nonlin[name] = R, (R_tau, R_theta)
            out.append((lin, nonlin))
        return out

    records = [(t, y) for t, y, *_ in steps] + [(t, y) for t, y, *_ in parts]

    def split(p):
        return float(p[n_lin]), (float(p[n_lin + 1]) if with_theta else 0.0)

    def resid(p):
        tau, theta = split(p)
        return np.concatenate([sum(p[cols[k]] * c for k, c in lin.items()) - y
                               for (lin, _), cols, (_, y) in zip(columns(tau, theta), layout,
                                                                 records)])

    def jac(p):
        tau, theta = split(p)
        J = np.zeros((n_rows, p.size))
        row = 0
        for (lin, nonlin), cols, (t, _) in zip(columns(tau, theta), layout, records):
            rows = slice(row, row + t.size)
            for k, c in lin.items():
                J[rows, cols[k]] = c
            for k, (d_tau, d_theta) in nonlin.items():
                J[rows, n_lin] += p[cols[k]] * d_tau
                if with_theta:
                    J[rows, n_lin + 1] += p[cols[k]] * d_theta
            row += t.size
        return J

    def linear_start(tau, theta):
        x = np.zeros(n_lin)
        for (lin, _), cols, (_, y) in zip(columns(tau, theta), layout, records):
            names = list(lin)
            A = np.column_stack([lin[k] for k in names])
            coef = np.linalg.lstsq(A, y, rcond=None)[0]
            for k, c in zip(names, coef):
                x[cols[k]] = c
        return x

    tau_lo = 0.05 * Ts
    theta_hi = 0.0
    if with_theta:
        theta_hi = max(0.0, min(min(theta_max, min(float(t[-1]), t_close)
                                    - 10.0 * float(np.median(np.diff(t))))
                                for t, _, _, _, t_close in steps))
    starts = [f0.theta]
    if with_theta and math.isfinite(f0.theta_se) and f0.theta_se > 0:
        starts += [f0.theta - WAVE_STARTS_SE * f0.theta_se, f0.theta + WAVE_STARTS_SE * f0.theta_se]
    lower = [-np.inf] * n_lin + [tau_lo] + ([0.0] if with_theta else [])
    upper = [np.inf] * n_lin + [np.inf] + ([max(theta_hi, 1e-12)] if with_theta else [])
    best = None
    for theta in starts:
        theta = min(max(theta, 0.0), upper[-1]) if with_theta else 0.0
        tau = max(f0.tau, tau_lo)
        x0 = list(linear_start(tau, theta)) + [tau] + ([theta] if with_theta else [])
        try:
            res = least_squares(resid, x0, jac=jac, method="trf", bounds=(lower, upper),
                                x_scale="jac")
        except (ValueError, np.linalg.LinAlgError):
            continue
        if res.success and (best is None or res.cost < best.cost):
            best = res
    if best is None:
        return kept("the joint fit with the square wave did not converge; the steps' fit "
                    "alone")
    p = best.x
    tau, theta = split(p)
    gains = [p[cols[k]] for cols in layout for k in cols if k.startswith("K")]
    if not (all(math.isfinite(k) and k > 0 for k in gains) and tau > 0):
        return kept(f"the joint fit with the square wave ended at a non-physical point (tau "
                    f"{tau:.4g} s); the steps' fit alone")
    if with_theta and tau < Ts:
        # where the data hardly depend on the lag, only the steps' profile bounds the split
        return kept(f"the joint fit with the square wave put the lag below one sample "
                    f"({tau:.2g} s); the steps' fit alone, whose profile bounds the split")
    J = jac(p)
    r = resid(p)
    rss = float(r @ r)
    cov = _covariance(J, rss)
    se = _standard_errors(cov)
    lag = [n_lin] + ([n_lin + 1] if with_theta else [])
    if not np.all(np.isfinite(se[lag]) & (se[lag] > 0)):
        return kept("the joint fit with the square wave left the lag or the delay without a "
                    "standard error; the steps' fit alone")
    model = "lag_delay" if with_theta else "lag"
    tau_se = float(se[n_lin])
    theta_se = float(se[n_lin + 1]) if with_theta else float("nan")
    if tau_se > f0.tau_se or (with_theta and theta_se > f0.theta_se):
        # The waves only add information, so the joint errors cannot exceed the steps' alone;
        # where the curvature says they do, it is not the error there (a lag of about a
        # sample, whose steps' error is the profile's reach)
        return kept(f"the joint fit with the square wave widened the lag's or the delay's "
                    f"standard error ({1e3 * f0.tau_se:.2f} -> {1e3 * tau_se:.2f} ms, "
                    f"{1e3 * f0.theta_se:.2f} -> {1e3 * theta_se:.2f} ms); the steps' fit "
                    f"alone")
    if with_theta:
        var = cov[n_lin, n_lin] + cov[n_lin + 1, n_lin + 1] + 2.0 * cov[n_lin, n_lin + 1]
        lag_sum_se = float(math.sqrt(var)) if var >= 0 else float("nan")
    else:
        lag_sum_se = tau_se
    fits, waves_out, row = [], [], 0
    for i, ((t, y), cols) in enumerate(zip(records, layout)):
        r_i = r[row:row + t.size]
        row += t.size
        rss_i = float(r_i @ r_i)
        if i < len(steps):
            tss = float(np.sum((y - y.mean()) ** 2))
            fits.append(StepFit(K=float(p[cols["K"]]), tau=float(tau), theta=float(theta),
                                K_se=float(se[cols["K"]]), tau_se=tau_se, theta_se=theta_se,
                                rmse=math.sqrt(rss_i / t.size),
                                r2=1.0 - rss_i / tss if tss > 0 else float("nan"),
                                n_samples=int(np.count_nonzero(t >= 0.0)),
                                nfev=int(best.nfev), model=model))
        else:
            def gain(name, cols=cols):
                return (float(p[cols[name]]), float(se[cols[name]])) if name in cols \
                    else (float("nan"), float("nan"))
            (kp, kp_se), (kn, kn_se) = gain("K_pos"), gain("K_neg")
            waves_out.append(WaveFit(kp, kn, kp_se, kn_se, math.sqrt(rss_i / t.size),
                                     int(t.size), int(parts[i - len(steps)][3])))
    keep = [cols["K"] for cols in layout[:len(steps)]] + lag
    seconds = sum(float(t[-1] - t[0]) for t, *_ in parts)
    reversals = sum(w.n_switches for w in waves_out)
    what = (f"the square wave ({seconds:.0f} s, {reversals} switches of the valve) fitted with "
            f"the steps: "
            f"the lag's standard error {1e3 * f0.tau_se:.2f} -> {1e3 * tau_se:.2f} ms")
    if with_theta:
        what += f", the delay's {1e3 * f0.theta_se:.2f} -> {1e3 * theta_se:.2f} ms"
    return dataclasses.replace(
        joint, fits=tuple(fits), lag_sum_se=lag_sum_se, cov=cov[np.ix_(keep, keep)], rss=rss,
        dof=int(n_rows - p.size), waves=tuple(waves_out), wave_note="; ".join(notes + [what]))


def _check_span(span: float, fit) -> None:
    if fit.tau > 0 and span - fit.theta < MIN_SPAN_TAU * fit.tau:
        raise PlantIdentificationError(
            "too_short", f"the active part lasts {span - fit.theta:.3g} s after the delay, less "
            f"than {MIN_SPAN_TAU:g} x the fitted tau={fit.tau:.3g} s: K and tau cannot be "
            "separated; use a smaller step amplitude or a longer step")


class _StepData(NamedTuple):
    """One step's checked data: all samples ``t, y``, the initial angle ``y0`` (the mean of
    ``n_y0`` samples at ``t <= 0``, or as the caller gave it with ``n_y0 = 0``), and the active
    part ``ts, ya = y - y0`` at ``0 <= t < t_close``; ``u``, ``Ts``, ``theta_max`` and
    ``t_close`` as floats."""

    t: np.ndarray
    y: np.ndarray
    y0: float
    n_y0: int
    ts: np.ndarray
    ya: np.ndarray
    u: float
    Ts: float
    theta_max: float
    t_close: float


def _step_data(t, y, u_step, Ts, theta_max, y0, t_close=math.inf) -> _StepData:
    """Check one step's data; raise the `PlantIdentificationError` of `fit_step` for data no
    fit can use."""
    t, y, u, Ts, theta_max, y0, n_y0 = _check_inputs(t, y, u_step, Ts, theta_max, y0)
    t_close = real_number("t_close", t_close,
                          lambda msg: PlantIdentificationError("bad_input", msg),
                          lo=0.0, lo_open=True, allow_inf=True)
    sigma = _noise_sigma(y)
    active = (t >= 0.0) & (t < t_close)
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
    return _StepData(t, y, y0, n_y0, ts, ya, u, Ts, theta_max, t_close)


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
    theta_max = real_number("theta_max", theta_max, bad, lo=0.0)
    if t.size < 2:
        raise PlantIdentificationError("too_short", f"only {t.size} samples")
    if Ts is None:
        Ts = float(np.median(np.diff(t)))
    else:
        Ts = real_number("Ts", Ts, bad, lo=0.0, lo_open=True)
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
    se = _standard_errors(_covariance(J, rss, n_y0))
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


def _fit_lag_delay(t, y, u, Ts, theta_max, offset, t_close):
    return _fit_creep_if_it_pays([(t, y, u, offset, t_close)], Ts, theta_max, True).fits[0]


def _profile_reach(thetas: np.ndarray, profile: np.ndarray, theta: float, rss: float,
                   s2: float) -> float:
    """Largest distance from `theta` to where the profile RSS ``min over tau`` on the delay
    grid rises `s2` above the optimum `rss` (one standard error for one parameter), the
    crossing interpolated between grid points; at a grid end, the distance to the end."""
    limit = rss + s2
    reach = 0.0
    for side in (-1, 1):
        pts = thetas[thetas * side > theta * side]
        vals = profile[thetas * side > theta * side]
        if side < 0:
            pts, vals = pts[::-1], vals[::-1]
        prev_t, prev_c = theta, rss
        edge = prev_t
        for t_k, c_k in zip(pts, vals):
            if c_k > limit:
                frac = (limit - prev_c) / (c_k - prev_c) if c_k > prev_c else 0.0
                edge = prev_t + min(max(frac, 0.0), 1.0) * (t_k - prev_t)
                break
            prev_t, prev_c, edge = t_k, max(c_k, rss), t_k
        reach = max(reach, abs(edge - theta))
    return float(reach)


def _creep(t: np.ndarray, tau: float) -> np.ndarray:
    """Angle change from a rate of 1 at ``t = 0`` decaying through the lag with zero input:
    ``tau (1 - e^{-t/tau})`` for ``t >= 0``, continued by its tangent ``t`` before."""
    return np.where(t >= 0.0, -tau * np.expm1(-np.maximum(t, 0.0) / tau), t)


def _creep_dtau(t: np.ndarray, tau: float) -> np.ndarray:
    tp = np.maximum(t, 0.0)
    e = np.exp(-tp / tau)
    return np.where(t >= 0.0, -np.expm1(-tp / tau) - (tp / tau) * e, 0.0)


def _fit_shared(parts, Ts, theta_max, with_theta, creep=True) -> "JointStepFit":
    """Least squares of the steps `parts` (``(t, y, u, offset, t_close)`` each: every sample,
    the initial angle free where `offset`, else already subtracted, the input on until
    `t_close`) with one lag (and delay) shared by all and, per step, a gain, an initial rate
    and the initial angle.

    A vehicle still creeping at the onset (a long lag decays slowly after the return) would
    otherwise read as an early response: the delay biased low by about the creep's fraction
    of the step rate times the lag. The creep is the lag's zero-input response, so it costs
    one linear parameter per step (`_creep`). The nonlinear ``(tau, theta)`` are found by the
    grid profile of `fit_step` over the sum of the steps' residual sums of squares, the linear
    ones projected out at each grid point, then refined jointly.
    """
    spans = [min(float(t[-1]), t_close) for t, _, _, _, t_close in parts]
    if with_theta:
        theta_hi = max(0.0, min(min(theta_max, span - 10.0 * float(np.median(np.diff(t))))
                                for (t, _, _, _, _), span in zip(parts, spans)))
        thetas = np.arange(0.0, theta_hi + 0.5 * Ts, Ts)
        thetas = thetas[thetas <= theta_hi + 1e-12]
    else:
        theta_hi, thetas = 0.0, np.zeros(1)
    tau_lo, tau_hi = 0.05 * Ts, 10.0 * max(spans)
    log_taus = np.linspace(math.log(tau_lo), math.log(tau_hi), 48)

    # Every step's samples in one array; per-step sums by reduceat.
    T = np.concatenate([t for t, _, _, _, _ in parts])
    Y = np.concatenate([y for _, y, _, _, _ in parts])
    U = np.concatenate([np.full(t.size, u) for t, _, u, _, _ in parts])
    T_close = np.concatenate([np.full(t.size, t_close) for t, _, _, _, t_close in parts])
    starts = np.cumsum([0] + [t.size for t, _, _, _, _ in parts[:-1]])
    free = np.array([off for _, _, _, off, _ in parts], bool)
    counts = np.array([t.size for t, _, _, _, _ in parts], float)
    sum_y = np.add.reduceat(Y, starts)
    sum_yy = np.add.reduceat(Y * Y, starts)

    def linear_fit(C, G):
        """Least squares of the linear parameters [y0, v0, K] per step for creep columns `C`
        and step columns `G` (``(B, N)`` for B lags): ``(RSS summed over the steps (B,),
        coefficients (B, steps, 3))``; y0 is held at 0 for a step whose angle is given."""
        def per_step(X):
            return np.add.reduceat(X, starts, axis=-1)
        batch = np.broadcast_shapes(C.shape, G.shape)[:-1]
        A = np.empty(batch + (starts.size, 3, 3))
        rhs = np.empty(batch + (starts.size, 3))
        sc, sg = per_step(C), per_step(G)
        A[..., 0, 0] = counts
        A[..., 0, 1] = A[..., 1, 0] = sc
        A[..., 0, 2] = A[..., 2, 0] = sg
        A[..., 1, 1] = per_step(C * C)
        A[..., 1, 2] = A[..., 2, 1] = per_step(C * G)
        A[..., 2, 2] = per_step(G * G)
        rhs[..., 0] = sum_y
        rhs[..., 1] = per_step(C * Y)
        rhs[..., 2] = per_step(G * Y)
        for col, used in ((0, free), (1, np.full(free.size, creep))):
            if not used.all():      # a parameter held at zero
                A[..., ~used, col, :] = 0.0
                A[..., ~used, :, col] = 0.0
                A[..., ~used, col, col] = 1.0
                rhs[..., ~used, col] = 0.0
        try:
            coef = np.linalg.solve(A, rhs[..., None])[..., 0]
        except np.linalg.LinAlgError:
            coef = np.stack([np.linalg.lstsq(a, r, rcond=None)[0]
                             for a, r in zip(A.reshape(-1, 3, 3), rhs.reshape(-1, 3))]
                            ).reshape(rhs.shape)
        rss = sum_yy - np.einsum("...i,...i->...", coef, rhs)
        return rss.sum(axis=-1), coef

    def creep_columns(tau_values):
        # Held at zero (`linear_fit` masks the rate) without evaluating them.
        if not creep:
            return np.zeros((1, T.size))
        return np.stack([_creep(T, tau) for tau in tau_values])

    taus = np.exp(log_taus)
    C_grid = creep_columns(taus)
    best = (np.inf, 0.0, 0.0)
    profile = []                        # least RSS over tau at each grid delay
    for theta in thetas:
        cost, _ = linear_fit(C_grid, U * _pulse(T[None, :], taus[:, None], theta,
                                                T_close[None, :]))
        i = int(np.argmin(cost))
        lo, hi = log_taus[max(i - 1, 0)], log_taus[min(i + 1, log_taus.size - 1)]

        def prof(lt, theta=theta):
            tau = math.exp(lt)
            return float(linear_fit(creep_columns([tau]),
                                    U * _pulse(T, tau, theta, T_close)[None, :])[0][0])

        lt, c = log_taus[i], float(cost[i])
        if hi > lo:
            r = minimize_scalar(prof, bounds=(lo, hi), method="bounded",
                                options={"xatol": 1e-6})
            if float(r.fun) <= c:
                lt, c = float(r.x), float(r.fun)
        profile.append(c)
        if c < best[0]:
            best = (c, math.exp(lt), float(theta))
    _, tau0, theta0 = best
    _, coef0 = linear_fit(creep_columns([tau0]), U * _pulse(T, tau0, theta0, T_close)[None, :])
    coef0 = coef0[0]
    # Parameters: per step [y0 (where free), v0 (with the creep), K], then tau[, theta].
    layout, n_lin = [], 0
    for off in free:
        cols = {}
        for name, used in (("y0", off), ("v0", creep), ("K", True)):
            if used:
                cols[name], n_lin = n_lin, n_lin + 1
        layout.append(cols)
    lin0 = [float(c[k]) for c, cols in zip(coef0, layout)
            for k, name in enumerate(("y0", "v0", "K")) if name in cols]
    rows, start = [], 0
    for t, _, _, _, _ in parts:
        rows.append(slice(start, start + t.size))
        start += t.size

    def split(p):
        return p[n_lin], (p[n_lin + 1] if with_theta else 0.0)

    def resid(p):
        tau, theta = split(p)
        out = []
        for (t, y, u, _, t_close), cols in zip(parts, layout):
            model = p[cols["K"]] * u * _pulse(t, tau, theta, t_close) - y
            if "v0" in cols:
                model = model + p[cols["v0"]] * _creep(t, tau)
            out.append(model + p[cols["y0"]] if "y0" in cols else model)
        return np.concatenate(out)

    def jac(p):
        tau, theta = split(p)
        J = np.zeros((start, p.size))
        for (t, _, u, _, t_close), cols, rw in zip(parts, layout, rows):
            d = _jacobian(t, p[cols["K"]], tau, theta, u, with_theta, t_close)
            J[rw, cols["K"]] = d[:, 0]
            J[rw, n_lin] = d[:, 1]
            if with_theta:
                J[rw, n_lin + 1] = d[:, 2]
            if "y0" in cols:
                J[rw, cols["y0"]] = 1.0
            if "v0" in cols:
                J[rw, cols["v0"]] = _creep(t, tau)
                J[rw, n_lin] += p[cols["v0"]] * _creep_dtau(t, tau)
        return J

    lower = [-np.inf] * n_lin + [tau_lo] + ([0.0] if with_theta else [])
    upper = [np.inf] * n_lin + [np.inf] + ([max(theta_hi, 1e-12)] if with_theta else [])
    x0 = lin0 + [min(max(tau0, tau_lo), 0.5 * tau_hi)] + \
        ([min(theta0, upper[-1])] if with_theta else [])
    try:
        res = least_squares(resid, x0, jac=jac, method="trf", bounds=(lower, upper),
                            x_scale="jac")
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise PlantIdentificationError("not_converged", f"delay refinement failed: {exc}")
    if not res.success:
        raise PlantIdentificationError(
            "not_converged", f"delay refinement did not converge: {res.message}")
    tau, theta = split(res.x)
    gains = [float(res.x[cols["K"]]) for cols in layout]
    for k in gains:
        _physical(k, tau, "the delay fit" if with_theta else "the lag fit")
    J = jac(res.x)
    r = resid(res.x)
    rss = float(r @ r)
    cov = _covariance(J, rss)
    held = with_theta and tau < Ts
    if held:
        # A lag below one sample, where the data hardly depend on it (J^T J near singular, the
        # curvature meaningless at the bound): the other estimates' errors with the lag held
        # there; its own, and the split's, from the profile below.
        keep = [j for j in range(res.x.size) if j != n_lin]
        cov = np.full_like(cov, np.nan)
        cov[np.ix_(keep, keep)] = _covariance(J[:, keep], rss)
    se = _standard_errors(cov)
    model = "lag_delay" if with_theta else "lag"
    tau_se = float(se[n_lin])
    theta_se = float(se[n_lin + 1]) if with_theta else float("nan")
    if with_theta and held:
        lag_sum_se = theta_se
    elif with_theta:
        var = cov[n_lin, n_lin] + cov[n_lin + 1, n_lin + 1] + 2.0 * cov[n_lin, n_lin + 1]
        lag_sum_se = float(math.sqrt(var)) if var >= 0 else float("nan")
    else:
        lag_sum_se = tau_se
    if with_theta:
        # Where delay and lag trade off along a flat valley, the curvature at the optimum
        # (and, with the lag held, the conditional error) understates how far the split can
        # move: take the profile's reach where it is wider. The lag moves against the delay.
        reach = _profile_reach(thetas, np.array(profile), theta, rss,
                               rss / max(start - res.x.size, 1))
        if not theta_se >= reach:
            theta_se = reach
        if held or tau_se < reach:
            tau_se = reach
    gain_index = [cols["K"] for cols in layout]
    fits = []
    for i, ((t, y, _, _, _), rw) in enumerate(zip(parts, rows)):
        rss_i = float(r[rw] @ r[rw])
        tss = float(np.sum((y - y.mean()) ** 2))
        fits.append(StepFit(K=gains[i], tau=float(tau), theta=float(theta),
                            K_se=float(se[gain_index[i]]), tau_se=tau_se, theta_se=theta_se,
                            rmse=math.sqrt(rss_i / t.size),
                            r2=1.0 - rss_i / tss if tss > 0 else float("nan"),
                            n_samples=int(np.count_nonzero(t >= 0.0)), nfev=int(res.nfev),
                            model=model))
    keep = gain_index + list(range(n_lin, res.x.size))
    return JointStepFit(tuple(fits), (), lag_sum_se, cov[np.ix_(keep, keep)], rss,
                        int(start - res.x.size), creep)


def _fit_creep_if_it_pays(parts, Ts, theta_max, with_theta) -> "JointStepFit":
    """`_fit_shared` with or without the initial rates, whichever has the smaller estimated
    mean squared error of the lag (and delay).

    A free rate per step costs precision on a record that no creep biases; left out where a
    creep remains, it biases the delay low (`_fit_shared`) by more than the noise the rates
    would add. The plain fit is the more precise and the fit with the rates the unbiased one,
    so the difference ``d`` of their lag estimates estimates the plain fit's bias, with the
    variance ``V`` the rates add (nested least squares: ``cov(crept) - cov(plain)``). The
    plain fit's squared bias is then ``|d|^2 - tr V`` on average, and it is kept where that is
    below the ``tr V`` the rates would cost: the rates are fitted where ``|d|^2 > 2 tr V``
    (the mean-squared-error test of Toro-Vizcarrondo and Wallace, 1968)."""
    plain = _fit_shared(parts, Ts, theta_max, with_theta, creep=False)
    try:
        crept = _fit_shared(parts, Ts, theta_max, with_theta, creep=True)
    except PlantIdentificationError:
        return plain
    return crept if _creep_pays(plain, crept) else plain


def _creep_pays(plain: "JointStepFit", crept: "JointStepFit") -> bool:
    """True if `crept`'s lag (and delay) has the smaller estimated mean squared error
    (`_fit_creep_if_it_pays`); False if either fit's covariance is not usable."""
    lag = slice(len(plain.fits), None)      # tau[, theta] follow the gains in `cov`
    if len(crept.fits) != len(plain.fits):
        return False
    d = np.array([crept.fits[0].tau - plain.fits[0].tau,
                  crept.fits[0].theta - plain.fits[0].theta])[:plain.cov[lag, lag].shape[0]]
    added = float(np.trace(crept.cov[lag, lag]) - np.trace(plain.cov[lag, lag]))
    if not (np.all(np.isfinite(d)) and math.isfinite(added)):
        return False
    return float(d @ d) > 2.0 * max(added, 0.0)
