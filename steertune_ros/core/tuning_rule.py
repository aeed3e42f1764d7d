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

import math
from dataclasses import dataclass
from typing import Callable

from .adrc import AdrcParams

__all__ = [
    'TAU_SPLIT',
    'TAU_MAX_CALIBRATED',
    'TuningError',
    'AdrcTuning',
    'RuleRow',
    'TABLE_3_2',
    'omega_cl_second_order',
    'thesis_rule',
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
    """

    order: int
    b0: float
    omega_cl: float
    k_eso: float
    half_gain: bool
    rule: str

    def to_params(self, Ts: float = 0.01, u_min: float = -1.0, u_max: float = 1.0,
                  input_delay: int = 0) -> AdrcParams:
        """Return validated :class:`~steertune_ros.core.adrc.AdrcParams` for these settings.

        Parameters
        ----------
        Ts : float
            Controller sample time in s (the thesis validates 0.01 s only).
        u_min, u_max : float
            Command limits.
        input_delay : int
            ESO input delay in samples (0 = thesis controller).

        Raises
        ------
        steertune_ros.core.adrc.AdrcError
            If the combination is invalid.
        """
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
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TuningError(f'{name} must be a real number, got {value!r}') from None
    if isinstance(value, bool) or not math.isfinite(v) or not v > 0.0:
        raise TuningError(f'{name} must be finite and > 0, got {value!r}')
    return v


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
