"""Empirical ADRC tuning rule of the thesis (Table 3.2, Section 3.5).

Maps the plant gain K and lag tau of the Type-1 model (3.1),
:math:`G(s) = K / (s(\\tau s + 1))`, to ADRC settings:

============  =====  ========  =====================================  =====
regime        N      b0        omega_CL [rad/s]                       k_ESO
============  =====  ========  =====================================  =====
tau <= 0.5 s  1      K (3.9)   2                                      5
tau >  0.5 s  2      K/tau     0.77 tau^2 - 2.21 tau + 3.23 (3.15)    3
============  =====  ========  =====================================  =====

Half-gain tuning is applied in both regimes.  The 2nd-order rule was fitted
on plants with tau in [0.2, 2.0] s, so tau > 2.0 s is rejected: the
polynomial (3.15) has its minimum at tau = 2.21/1.54 ~= 1.435 s and rises
again beyond it, an artefact of the fit rather than a tuning recommendation.
The 1st-order rule does not depend on tau, so there is no lower limit beyond
tau > 0 (the thesis notes tau below one sample, 0.01 s, is not resolvable).
The coefficients are calibrated to the thesis noise level (sigma = 0.002 rad),
reference sweep and HFR <= 0.01 ceiling (thesis Sections 3.5.2.3 and 5.3).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
from scipy.signal import ss2tf

from .adrc import MAX_INPUT_DELAY, AdrcError, AdrcParams, ErrorAdrc
from .checks import real_number
from .plant import zoh_delay_matrices

__all__ = [
    'TAU_SPLIT',
    'TAU_MAX_CALIBRATED',
    'TuningError',
    'AdrcTuning',
    'RuleRow',
    'TABLE_3_2',
    'omega_cl_second_order',
    'thesis_rule',
    'PM_DESIGN_COMPENSATED',
    'PM_DESIGN_UNCOMPENSATED',
    'OMEGA_CL_MIN',
    'HFR_CUTOFF_HZ',
    'frequency_grid',
    'loop_frequency_response',
    'phase_margin',
    'closed_loop_matrix',
    'loop_margins',
    'delay_aware_rule',
]

TAU_SPLIT = 0.5
"""Order split in s: tau <= TAU_SPLIT selects the 1st-order ADRC (Table 3.2)."""

TAU_MAX_CALIBRATED = 2.0
"""Largest tau in s covered by the sweeps behind (3.15)."""


class TuningError(ValueError):
    """Plant parameters outside the domain of the tuning rule."""


@dataclass(frozen=True)
class AdrcTuning:
    """ADRC settings produced by a tuning rule.

    Attributes
    ----------
    order : int
        ADRC order N.
    b0 : float
        Nominal input gain.
    omega_cl : float
        Closed-loop bandwidth in rad/s.
    k_eso : float
        Observer bandwidth ratio.
    half_gain : bool
        Whether half-gain tuning is applied.
    rule : str
        Human-readable name of the rule row that produced the settings.
    input_delay : int
        Samples of transport delay the ESO input is delayed by (0: the thesis controller); set
        by :func:`delay_aware_rule` with ``compensate_delay=True``.
    """

    order: int
    b0: float
    omega_cl: float
    k_eso: float
    half_gain: bool
    rule: str
    input_delay: int = 0

    def to_params(self, Ts: float = 0.01, u_min: float = -1.0, u_max: float = 1.0,
                  input_delay: Optional[int] = None) -> AdrcParams:
        """Return validated :class:`~steertune_ros.core.adrc.AdrcParams` for these settings.

        Parameters
        ----------
        Ts : float
            Controller sample time in s (the thesis validates 0.01 s only).
        u_min, u_max : float
            Command limits.
        input_delay : int, optional
            ESO input delay in samples; default :attr:`input_delay` of this tuning.

        Raises
        ------
        steertune_ros.core.adrc.AdrcError
            If the combination is invalid.
        """
        if input_delay is None:
            input_delay = self.input_delay
        return AdrcParams(order=self.order, b0=self.b0, omega_cl=self.omega_cl,
                          k_eso=self.k_eso, Ts=Ts, half_gain=self.half_gain,
                          u_min=u_min, u_max=u_max, input_delay=input_delay)


def omega_cl_second_order(tau: float) -> float:
    """Return the 2nd-order bandwidth rule (3.15) in rad/s.

    .. math::

        \\omega_{CL} = 0.77\\tau^2 - 2.21\\tau + 3.23
    """
    return 0.77 * tau * tau - 2.21 * tau + 3.23


@dataclass(frozen=True)
class RuleRow:
    """One row of Table 3.2.

    Attributes
    ----------
    regime : str
        Description of the tau range.
    applies : callable
        ``applies(tau) -> bool``.
    order : int
        ADRC order N.
    b0 : callable
        ``b0(K, tau) -> float``.
    b0_expr : str
        The expression and its equation number.
    omega_cl : callable
        ``omega_cl(tau) -> float``.
    omega_expr : str
        The expression and its equation number.
    k_eso : float
    half_gain : bool
    """

    regime: str
    applies: Callable[[float], bool]
    order: int
    b0: Callable[[float, float], float]
    b0_expr: str
    omega_cl: Callable[[float], float]
    omega_expr: str
    k_eso: float
    half_gain: bool


TABLE_3_2 = (
    RuleRow(regime=f'tau <= {TAU_SPLIT} s', applies=lambda tau: tau <= TAU_SPLIT,
            order=1, b0=lambda K, tau: K, b0_expr='K (3.9)',
            omega_cl=lambda tau: 2.0, omega_expr='2 rad/s',
            k_eso=5.0, half_gain=True),
    RuleRow(regime=f'tau > {TAU_SPLIT} s', applies=lambda tau: tau > TAU_SPLIT,
            order=2, b0=lambda K, tau: K / tau, b0_expr='K/tau (3.8)',
            omega_cl=omega_cl_second_order, omega_expr='0.77 tau^2 - 2.21 tau + 3.23 (3.15)',
            k_eso=3.0, half_gain=True),
)
"""Rows of thesis Table 3.2, tried in order; the first row that applies wins."""


def _check_positive(name: str, value) -> float:
    return real_number(name, value, TuningError, lo=0.0, lo_open=True)


def thesis_rule(K: float, tau: float) -> AdrcTuning:
    """Return the ADRC settings of thesis Table 3.2 for the plant K/(s(tau s + 1)).

    Parameters
    ----------
    K : float
        Plant gain (rad/s per unit command), finite and > 0.
    tau : float
        Plant lag in s, finite, > 0 and <= :data:`TAU_MAX_CALIBRATED`.

    Returns
    -------
    AdrcTuning
        ``tau <= 0.5``: N=1, b0=K, omega_CL=2, k_ESO=5;
        ``tau > 0.5``: N=2, b0=K/tau, omega_CL from (3.15), k_ESO=3;
        half-gain in both.

    Raises
    ------
    TuningError
        If K or tau is not finite and positive, or tau exceeds the calibrated range.
    """
    K = _check_positive('K', K)
    tau = _check_positive('tau', tau)
    if tau > TAU_MAX_CALIBRATED:
        raise TuningError(
            f'tau = {tau:g} s is outside the calibrated range of the 2nd-order rule '
            f'(3.15), tau <= {TAU_MAX_CALIBRATED:g} s; the polynomial rises again '
            'beyond its minimum at tau ~= 1.435 s and is not a valid extrapolation')
    for row in TABLE_3_2:
        if row.applies(tau):
            return AdrcTuning(
                order=row.order, b0=float(row.b0(K, tau)), omega_cl=float(row.omega_cl(tau)),
                k_eso=float(row.k_eso), half_gain=row.half_gain,
                rule=(f'thesis Table 3.2, {row.regime}: N={row.order}, b0={row.b0_expr}, '
                      f'omega_CL={row.omega_expr}, k_ESO={row.k_eso:g}, half-gain'))
    raise TuningError(f'no row of Table 3.2 applies to tau = {tau}')  # unreachable for tau > 0


# --------------------------------------------------------------------------
# delay-aware rule (thesis Sections 5.2 and 5.4)
# --------------------------------------------------------------------------

PM_DESIGN_COMPENSATED = 15.0
"""Design phase margin in degrees of :func:`delay_aware_rule` with the ESO input delayed."""

PM_DESIGN_UNCOMPENSATED = 5.0
"""Design phase margin in degrees of :func:`delay_aware_rule` without delay compensation."""

HFR_CUTOFF_HZ = 0.6
"""HFR cutoff :math:`f_c = 2 f_{ref,max}` of the thesis sweep in Hz (Section 3.5.2.2)."""

OMEGA_CL_MIN = 0.05
"""Smallest bandwidth in rad/s :func:`delay_aware_rule` may return."""

_N_FREQ = 3000


@functools.lru_cache(maxsize=64)
def _plant_matrices(K: float, tau: float, Ts: float, theta: float):
    """Cached :func:`zoh_delay_matrices` (expm is the costly part of a margin evaluation)."""
    Phi, G0, G1, m, f = zoh_delay_matrices(K, tau, Ts, theta)
    for a in (Phi, G0, G1):
        a.setflags(write=False)
    return Phi, G0, G1, m, f


def _check_theta(theta) -> float:
    return real_number("theta (transport delay) [s]", theta, TuningError, lo=0.0)


def _params_of(tuning, Ts: float, input_delay: Optional[int]) -> AdrcParams:
    if isinstance(tuning, AdrcParams):
        return tuning
    if isinstance(tuning, AdrcTuning):
        return tuning.to_params(Ts=Ts, u_min=-math.inf, u_max=math.inf, input_delay=input_delay)
    raise TuningError(f'tuning must be an AdrcTuning or AdrcParams, got {type(tuning).__name__}')


def frequency_grid(theta: float, Ts: float, n_delay: int = 0) -> np.ndarray:
    """Return the log-spaced frequency grid in rad/s used for the loop margins.

    From 1e-3 rad/s to just below the Nyquist frequency :math:`\\pi/T_s`, dense enough that the
    phase of the longest delay in the loop, :math:`(\\theta + (n+2)T_s)\\omega`, moves by less than
    :math:`\\pi/4` between neighbouring points (so the phase unwraps safely).
    """
    w_lo, w_hi = 1e-3, math.pi / Ts * (1.0 - 1e-6)
    span = math.log(w_hi / w_lo)
    total_delay = theta + (n_delay + 2) * Ts
    ratio = (math.pi / 4.0) / (total_delay * w_hi)
    n = max(_N_FREQ, int(math.ceil(span / math.log1p(ratio))) + 1)
    return np.geomspace(w_lo, w_hi, n)


def loop_frequency_response(K: float, tau: float, theta: float, tuning, omega, *,
                            Ts: float = 0.01, input_delay: Optional[int] = None):
    """Return the frequency responses of the discrete ADRC and the sampled delayed plant.

    The controller maps the error to the command (no saturation). From the ESO (2.30) with
    :math:`u(k) = m^T\\hat x(k)`, :math:`m = [k_d, 1]/b_0`, and the ESO fed :math:`u(k-1-n)`:

    .. math::

        C(z) = \\frac{m^T (I - A_{ESO} z^{-1})^{-1} l_d}
                    {1 + z^{-1-n}\\, m^T (I - A_{ESO} z^{-1})^{-1} b_{ESO}}

    The plant is the exact ZOH discretisation of :math:`K e^{-\\theta s}/(s(\\tau s + 1))`
    (:func:`~steertune_ros.core.plant.zoh_delay_matrices`, delay :math:`(m + f) T_s`):

    .. math::

        P(z) = c^T (zI - \\Phi)^{-1} (\\Gamma_0 z^{-m} + \\Gamma_1 z^{-m-1}), \\qquad
        c = (1, 0)

    and the loop transfer function is :math:`L = C P` (measurement y(k) = angle(k), command held
    over the next sample).

    Parameters
    ----------
    K, tau, theta : float
        Plant gain, lag [s] and transport delay [s].
    tuning : AdrcTuning or AdrcParams
        Controller settings.
    omega : array_like
        Frequencies in rad/s, in (0, pi/Ts].
    Ts : float
        Sample time [s] (used with an AdrcTuning; an AdrcParams brings its own).
    input_delay : int, optional
        ESO input delay n in samples for an AdrcTuning; default the tuning's own.

    Returns
    -------
    C, P : ndarray of complex, shape (F,)
    """
    p = _params_of(tuning, Ts, input_delay)
    Ts = p.Ts
    om = np.asarray(omega, dtype=float)
    ctrl = ErrorAdrc(p)
    m = np.append(ctrl.k_d, 1.0) / p.b0
    n = p.input_delay
    z = np.exp(1j * om * Ts)
    # z (zI - A)^{-1} is evaluated as rational functions (ss2tf) rather than per-frequency solves
    Gl = z * _resolvent_form(ctrl.A_eso, ctrl.l_d, m, z)
    Gb = z * _resolvent_form(ctrl.A_eso, ctrl.b_eso, m, z)
    C = Gl / (1.0 + np.exp(-1j * om * Ts * (1 + n)) * Gb)
    Phi, G0, G1, md, _ = _plant_matrices(float(K), float(tau), float(Ts), float(theta))
    c = np.array([1.0, 0.0])
    P = (_resolvent_form(Phi, G0, c, z) * np.exp(-1j * om * Ts * md)
         + _resolvent_form(Phi, G1, c, z) * np.exp(-1j * om * Ts * (md + 1)))
    return C, P


def _resolvent_form(A, b, c, z):
    """Evaluate :math:`c^T (zI - A)^{-1} b` at the points z."""
    if not np.any(b):
        return np.zeros(z.shape, dtype=complex)
    num, den = ss2tf(A, np.asarray(b, float)[:, None], np.asarray(c, float)[None, :],
                     np.zeros((1, 1)))
    return np.polyval(num[0], z) / np.polyval(den, z)


def phase_margin(L, omega) -> float:
    """Return the phase margin in degrees of a loop response on an ascending frequency grid.

    The phase is unwrapped from the lowest frequency and shifted by a multiple of 360 degrees so
    that it starts in (-270, 90] degrees (a type-2 loop starts near -180). At every gain crossover
    (sign change of :math:`\\ln|L|`, located by linear interpolation) the margin is
    :math:`180^\\circ + \\angle L`; the smallest is returned, ``inf`` if |L| never crosses 1.
    """
    L = np.asarray(L, dtype=complex)
    om = np.asarray(omega, dtype=float)
    if L.shape != om.shape or L.ndim != 1 or L.size < 2:
        raise TuningError('L and omega must be 1-D arrays of the same length >= 2')
    ph = np.unwrap(np.angle(L))
    ph -= 2.0 * math.pi * math.floor((ph[0] + 1.5 * math.pi) / (2.0 * math.pi))
    with np.errstate(divide='ignore'):
        mag = np.log(np.abs(L))
    idx = np.flatnonzero(np.signbit(mag[:-1]) != np.signbit(mag[1:]))
    if idx.size == 0:
        return math.inf
    a = mag[idx] / (mag[idx] - mag[idx + 1])
    ph_c = ph[idx] + a * (ph[idx + 1] - ph[idx])
    return float(np.min(np.degrees(math.pi + ph_c)))


def closed_loop_matrix(K: float, tau: float, theta: float, tuning, *, Ts: float = 0.01,
                       input_delay: Optional[int] = None) -> np.ndarray:
    """Return the state matrix of the linear closed loop (r = 0, no saturation, no deadband).

    State :math:`s(k) = [x(k), \\hat x(k-1), u(k-1), \\dots, u(k-H)]` with
    :math:`H = \\max(m, n) + 1`; one sample computes

    .. math::

        \\hat x(k) &= A_{ESO}\\hat x(k-1) - b_{ESO} u(k-1-n) - l_d x_1(k) \\\\
        u(k) &= m^T \\hat x(k) \\\\
        x(k+1) &= \\Phi x(k) + \\Gamma_0 u(k-m) + \\Gamma_1 u(k-m-1)

    The loop is stable iff every eigenvalue lies inside the unit circle.
    """
    p = _params_of(tuning, Ts, input_delay)
    Ts = p.Ts
    ctrl = ErrorAdrc(p)
    A, b, l = ctrl.A_eso, ctrl.b_eso, ctrl.l_d
    mvec = np.append(ctrl.k_d, 1.0) / p.b0
    n = p.input_delay
    Phi, G0, G1, md, _ = _plant_matrices(float(K), float(tau), float(Ts), float(theta))
    N1 = A.shape[0]
    H = max(md, n) + 1
    dim = 2 + N1 + H
    ie = slice(2, 2 + N1)

    def h(j):                       # column of u(k-j), j = 1..H
        return 2 + N1 + j - 1

    X = np.zeros((N1, dim))
    X[:, ie] = A
    X[:, h(n + 1)] -= b
    X[:, 0] -= l
    U = mvec @ X
    M = np.zeros((dim, dim))
    M[0:2, 0:2] = Phi
    u_m = U if md == 0 else np.eye(dim)[h(md)]
    M[0:2] += np.outer(G0, u_m) + np.outer(G1, np.eye(dim)[h(md + 1)])
    M[ie] = X
    M[h(1)] = U
    for j in range(2, H + 1):
        M[h(j), h(j - 1)] = 1.0
    return M


def loop_margins(K: float, tau: float, theta: float, tuning, *, Ts: float = 0.01,
                 input_delay: Optional[int] = None, f_c: float = HFR_CUTOFF_HZ) -> tuple:
    r"""Return ``(phase_margin_deg, spectral_radius, noise_peak)`` of the delayed ADRC loop.

    The phase margin comes from :func:`loop_frequency_response` on :func:`frequency_grid`, the
    spectral radius from :func:`closed_loop_matrix` (< 1: stable), and the noise peak is the
    largest gain from measurement noise to command above the HFR cutoff,

    .. math::

        N_{hf} = \max_{\omega \ge 2\pi f_c} \left|\frac{C(e^{j\omega T_s})}
                 {1 + C(e^{j\omega T_s}) P(e^{j\omega T_s})}\right|
    """
    p = _params_of(tuning, Ts, input_delay)
    om = frequency_grid(theta, p.Ts, p.input_delay)
    C, P = loop_frequency_response(K, tau, theta, p, om)
    L = C * P
    pm = phase_margin(L, om)
    hi = om >= 2.0 * math.pi * f_c
    noise = float(np.max(np.abs(C[hi] / (1.0 + L[hi])))) if hi.any() else 0.0
    rho = float(np.max(np.abs(np.linalg.eigvals(closed_loop_matrix(K, tau, theta, p)))))
    return pm, rho, noise


def _acceptable(K, tau, theta, params, pm_req, noise_max) -> bool:
    pm, rho, noise = loop_margins(K, tau, theta, params)
    return rho < 1.0 - 1e-9 and pm >= pm_req and noise <= noise_max * (1.0 + 1e-9)


_OMEGA_STEP = 1.001
"""Bandwidths are searched on the lattice omega_T * _OMEGA_STEP**(-j), j = 0, 1, ..."""


def _largest_admissible(K, tau, theta, omega_t, j_min, make, pm_req,
                        noise_max) -> Optional[int]:
    """Smallest lattice index j >= j_min whose omega_t * step**-j is admissible (None: none
    down to `OMEGA_CL_MIN`).

    Exponential search down from j_min, then integer bisection; lattice points make repeated
    searches return identical bandwidths, so a running minimum over delays is exact.
    """
    def ok(j):
        return _acceptable(K, tau, theta, make(omega_t * _OMEGA_STEP ** (-j)), pm_req,
                           noise_max)

    if ok(j_min):
        return j_min
    bad, span = j_min, 1
    j_max = int(math.ceil(math.log(omega_t / OMEGA_CL_MIN) / math.log(_OMEGA_STEP)))
    while True:
        good = min(bad + span, j_max)
        if ok(good):
            break
        if good == j_max:
            return None
        bad, span = good, 2 * span
    while good - bad > 1:
        mid = (good + bad) // 2
        if ok(mid):
            good = mid
        else:
            bad = mid
    return good


class _DelayedLoops:
    """Table 3.2's loop on one delayed plant at other bandwidths and ESO input delays.

    ``pm0`` and ``noise0`` are the phase margin and noise peak of Table 3.2's own loop on the
    plant without its delay (the bounds of `delay_aware_rule`).
    """

    def __init__(self, K: float, tau: float, Ts: float, base: AdrcTuning) -> None:
        self.K, self.tau, self.Ts, self.base = K, tau, Ts, base
        self.pm0, _, self.noise0 = loop_margins(K, tau, 0.0, self.params(base.omega_cl, 0))

    def params(self, omega: float, n: int) -> AdrcParams:
        b = self.base
        return AdrcParams(order=b.order, b0=b.b0, omega_cl=omega, k_eso=b.k_eso, Ts=self.Ts,
                          half_gain=b.half_gain, u_min=-math.inf, u_max=math.inf,
                          input_delay=n)

    def tolerated(self, theta: float) -> bool:
        """Table 3.2's loop itself is admissible on a delay of `theta`."""
        return _acceptable(self.K, self.tau, theta, self.params(self.base.omega_cl, 0),
                           min(PM_DESIGN_UNCOMPENSATED, self.pm0), self.noise0)

    def largest(self, delays, compensate: bool, pm_req: float) -> Optional[int]:
        """Lattice index of the largest bandwidth admissible on every delay of `delays` (the
        running minimum), with the ESO fed the command delayed by the nearest sample of each
        delay if `compensate`; None if there is none."""
        j = 0
        for theta in delays:
            n = int(math.floor(theta / self.Ts + 0.5)) if compensate else 0
            j = _largest_admissible(self.K, self.tau, theta, self.base.omega_cl, j,
                                    lambda w, n=n: self.params(w, n), pm_req, self.noise0)
            if j is None:
                return None
        return j


def delay_aware_rule(K: float, tau: float, theta: float, *, Ts: float = 0.01,
                     compensate_delay: bool = True,
                     phase_margin_deg: Optional[float] = None) -> AdrcTuning:
    r"""Return ADRC settings for the delayed plant K e^{-theta s}/(s(tau s + 1)).

    Order, b0, k_ESO and half-gain come from Table 3.2 (:func:`thesis_rule` on the lag tau).
    Let :math:`\omega_T` be its bandwidth, :math:`PM_0` and :math:`N_0` the phase margin and the
    noise peak (:func:`loop_margins`) of that loop on the delay-free plant. A loop with
    bandwidth :math:`\omega` and ESO input delay n is *admissible* for a margin
    :math:`\varphi` if on the delayed plant it is stable and

    .. math::

        PM(\omega, n) \ge \min(\varphi, PM_0), \qquad N_{hf}(\omega, n) \le N_0,

    i.e. it keeps a phase margin and feeds no more sensor noise into the command above the HFR
    cutoff than the thesis loop does without delay. Then

    1. if Table 3.2 itself (n = 0, :math:`\omega_T`) is admissible for :math:`\varphi_u`, the
       delay is tolerated and the thesis settings are returned (with this rule's description);
    2. otherwise :math:`\omega_U` is the largest :math:`\omega \le \omega_T` admissible with
       n = 0 for :math:`\varphi_u`, and, with ``compensate_delay``, :math:`\omega_C` the largest
       admissible with n = round(theta/Ts) (halves up) for :math:`\varphi_c`; compensation is
       used only if :math:`\omega_C > \omega_U` (where it buys bandwidth: the first-order
       regime; on the slow second-order plants it does not, and it costs NRMSE there);
    3. each of :math:`\omega_U, \omega_C` must be admissible for theta and for every shorter
       delay k Ts < theta that Table 3.2 does not tolerate (running minimum), so that the
       bandwidth is non-increasing in theta on the sample lattice (the margins alone are not
       monotone in theta within a sample). Bandwidths are searched on the lattice
       :math:`\omega_T \cdot 1.001^{-j}`.

    :math:`\varphi_u` = :data:`PM_DESIGN_UNCOMPENSATED`, :math:`\varphi_c` =
    :data:`PM_DESIGN_COMPENSATED` (``phase_margin_deg`` overrides the one used in step 2). The
    cap by :math:`PM_0` and the bound :math:`N_0` make the rule continuous at theta -> 0, and the
    observer bandwidth :math:`k_{ESO}\omega_{CL}` falls with :math:`\omega_{CL}`. Derivation
    and calibration: docs/delay_aware_tuning.md.

    ``theta == 0`` returns exactly ``thesis_rule(K, tau)``.

    Parameters
    ----------
    K : float
        Plant gain, finite and > 0.
    tau : float
        Plant lag in s (the lag alone, not lag + delay), in (0, :data:`TAU_MAX_CALIBRATED`].
    theta : float
        Transport delay in s, finite and >= 0.
    Ts : float
        Controller sample time in s.
    compensate_delay : bool
        Allow feeding the ESO the delayed command.
    phase_margin_deg : float, optional
        Design margin of step 2 in degrees, in [0, 90); default per variant.

    Returns
    -------
    AdrcTuning
        ``input_delay = round(theta/Ts)`` where compensation is used (step 2), else 0.

    Raises
    ------
    TuningError
        On invalid K, tau, theta, Ts or margin, or if no bandwidth down to
        :data:`OMEGA_CL_MIN` is admissible.
    """
    base = thesis_rule(K, tau)
    K, tau = float(K), float(tau)
    theta = _check_theta(theta)
    Ts = _check_positive("Ts", Ts)
    if not isinstance(compensate_delay, (bool, np.bool_)):
        raise TuningError(f'compensate_delay must be a bool, got {compensate_delay!r}')
    if phase_margin_deg is None:
        phase_margin_deg = (PM_DESIGN_COMPENSATED if compensate_delay
                            else PM_DESIGN_UNCOMPENSATED)
    try:
        pm_d = float(phase_margin_deg)
    except (TypeError, ValueError):
        raise TuningError(f'phase_margin_deg must be a real number, got {phase_margin_deg!r}') \
            from None
    if isinstance(phase_margin_deg, bool) or not math.isfinite(pm_d) or not 0.0 <= pm_d < 90.0:
        raise TuningError(f'phase_margin_deg must be in [0, 90), got {phase_margin_deg!r}')
    if theta == 0.0:
        return base
    n_comp = int(math.floor(theta / Ts + 0.5))     # nearest sample, halves up
    if compensate_delay and n_comp > MAX_INPUT_DELAY:
        raise TuningError(f'theta = {theta:g} s is {n_comp} samples, above the ESO limit '
                          f'{MAX_INPUT_DELAY}')
    try:
        loops = _DelayedLoops(K, tau, Ts, base)
        if loops.tolerated(theta):
            return AdrcTuning(
                order=base.order, b0=base.b0, omega_cl=base.omega_cl, k_eso=base.k_eso,
                half_gain=base.half_gain, input_delay=0,
                rule=(f'delay-aware rule (theta={theta:g} s tolerated): Table 3.2 unchanged, '
                      f'phase margin >= {min(PM_DESIGN_UNCOMPENSATED, loops.pm0):.3g} deg and '
                      'noise peak <= the delay-free loop\'s'))
        # theta and the shorter delays k*Ts < theta Table 3.2 does not tolerate: the running
        # minimum keeps omega_CL non-increasing in theta (the margins are not monotone in
        # theta within a sample)
        delays = [theta] + [th for th in (k * Ts for k in range(int(math.ceil(theta / Ts)) - 1,
                                                                 0, -1))
                            if not loops.tolerated(th)]
        req_u = min(PM_DESIGN_UNCOMPENSATED if compensate_delay else pm_d, loops.pm0)
        j, n, pm_req = loops.largest(delays, False, req_u), 0, req_u
        if compensate_delay:
            req_c = min(pm_d, loops.pm0)
            j_c = loops.largest(delays, True, req_c)
            # compensation only where it buys bandwidth
            if j_c is not None and (j is None or j_c < j):
                j, n, pm_req = j_c, n_comp, req_c
    except AdrcError as exc:
        raise TuningError(f'cannot evaluate the delayed loop: {exc}') from None
    if j is None:
        raise TuningError(
            f'no bandwidth >= {OMEGA_CL_MIN} rad/s keeps a phase margin of {pm_req:.1f} deg and '
            f'the delay-free noise peak on K={K:g}, tau={tau:g} s, theta={theta:g} s or a '
            f'shorter delay, {"with or " if compensate_delay else ""}without delay compensation')
    omega = base.omega_cl * _OMEGA_STEP ** (-j)
    comp = f'ESO input delayed {n} samples' if n else 'no delay compensation'
    return AdrcTuning(
        order=base.order, b0=base.b0, omega_cl=float(omega), k_eso=base.k_eso,
        half_gain=base.half_gain, input_delay=n,
        rule=(f'delay-aware rule (theta={theta:g} s, {comp}): Table 3.2 N={base.order}, '
              f'b0={base.b0:g}, k_ESO={base.k_eso:g}, half-gain; omega_CL={omega:.4g} rad/s = '
              f'largest <= {base.omega_cl:.4g} with phase margin >= {pm_req:.3g} deg and noise '
              'peak <= the delay-free loop\'s, for theta and every shorter delay'))
