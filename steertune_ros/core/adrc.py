"""Discrete-time error-based ADRC of order 1 and 2 (thesis Chapter 2).

The controller estimates the tracking error, its derivatives and the
error-domain total disturbance with a current-form extended state observer
(ESO), cancels the disturbance and applies state feedback on the estimated
error states.  Gains follow the bandwidth parameterisation in the z-domain
(thesis Section 2.4), optionally halved (half-gain tuning, Section 2.3.3),
and the observer is fed the saturated command (anti-windup, Section 2.4.3).

Notation follows the thesis: ``N`` is the ADRC order, the augmented state is
:math:`x = (e, \\dot e, \\dots, e^{(N-1)}, f^*)`, ``Ts`` the sample time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral
from typing import Iterable, Optional, Sequence

import numpy as np

from .checks import real_number
from .kernels import eso_step_1, eso_step_2

__all__ = [
    'ORDERS',
    'MAX_INPUT_DELAY',
    'AdrcError',
    'AdrcParams',
    'continuous_model',
    'controller_gains',
    'observer_gains',
    'discrete_model',
    'eso_matrices',
    'ESO_COEFFICIENTS',
    'eso_coefficients',
    'ErrorAdrc',
    'params_from_arrays',
    'batch_coefficients',
]

ORDERS = (1, 2)
"""ADRC orders implemented."""

MAX_INPUT_DELAY = 10_000
"""Largest ``input_delay`` accepted, in samples (100 s at 10 ms)."""


class AdrcError(ValueError):
    """Invalid ADRC parameter, gain or input."""


# --------------------------------------------------------------------------
# input checks
# --------------------------------------------------------------------------

def _check_order(order) -> int:
    if isinstance(order, bool) or not isinstance(order, Integral):
        raise AdrcError(f'order must be an integer in {ORDERS}, got {order!r}')
    if int(order) not in ORDERS:
        raise AdrcError(f'order must be one of {ORDERS}, got {order!r}')
    return int(order)


def _check_real(name: str, value, *, positive: bool = False,
                allow_inf: bool = False) -> float:
    return real_number(name, value, AdrcError, lo=0.0 if positive else None, lo_open=positive,
                       allow_inf=allow_inf)


def _pole(name: str, omega: float, Ts: float) -> float:
    """Return z = exp(-omega*Ts), rejecting values that are not inside (0, 1)."""
    z = math.exp(-omega * Ts)
    if not 0.0 < z < 1.0:
        raise AdrcError(
            f'{name}: omega*Ts = {omega * Ts:.6g} maps to z = exp(-omega*Ts) = {z!r}, '
            'which is not strictly inside (0, 1) in floating point '
            '(bandwidth too high or too low for the sample time)')
    return z


# --------------------------------------------------------------------------
# model and gains
# --------------------------------------------------------------------------

def continuous_model(order: int, b0: float):
    """Return the continuous augmented error model (A, b, c) of eqs (2.6)/(2.7).

    .. math::

        \\dot x = A x - b u, \\qquad e = c^T x

    with A the (N+1)x(N+1) upper shift (integrator chain), ``b = b0`` in
    row N-1 (the row of :math:`e^{(N-1)}`), and ``c = (1, 0, ..., 0)``.

    Parameters
    ----------
    order : int
        ADRC order N, 1 or 2.
    b0 : float
        Nominal input gain, > 0.

    Returns
    -------
    A : ndarray, shape (N+1, N+1)
    b : ndarray, shape (N+1,)
        Input vector; note the minus sign in the model.
    c : ndarray, shape (N+1,)
    """
    n = _check_order(order)
    b0 = _check_real('b0', b0, positive=True)
    A = np.eye(n + 1, k=1)
    b = np.zeros(n + 1)
    b[n - 1] = b0
    c = np.zeros(n + 1)
    c[0] = 1.0
    return A, b, c


def discrete_model(order: int, b0: float, Ts: float):
    """Return the ZOH discretisation (Ad, bd, c) of the augmented error model (2.27).

    .. math::

        x(k+1) = A_d x(k) - b_d u(k), \\qquad
        A_d = e^{A T_s}, \\qquad b_d = \\int_0^{T_s} e^{A\\tau} d\\tau \\, b

    A is nilpotent, so the closed forms are
    :math:`A_d[i, j] = T_s^{j-i}/(j-i)!` for ``j >= i`` and
    :math:`b_d[i] = b_0 T_s^{N-i}/(N-i)!` for ``i < N`` (``b_d[N] = 0``).
    ``bd`` is defined with the sign of (2.6) kept outside, so that the model
    reads ``x(k+1) = Ad x(k) - bd u(k)``.

    Parameters
    ----------
    order : int
        ADRC order N, 1 or 2.
    b0 : float
        Nominal input gain, > 0.
    Ts : float
        Sample time in s, > 0.

    Returns
    -------
    Ad : ndarray, shape (N+1, N+1)
    bd : ndarray, shape (N+1,)
    c : ndarray, shape (N+1,)
    """
    n = _check_order(order)
    b0 = _check_real('b0', b0, positive=True)
    Ts = _check_real('Ts', Ts, positive=True)
    Ad = np.zeros((n + 1, n + 1))
    for i in range(n + 1):
        for j in range(i, n + 1):
            Ad[i, j] = Ts ** (j - i) / math.factorial(j - i)
    bd = np.zeros(n + 1)
    for i in range(n):
        bd[i] = b0 * Ts ** (n - i) / math.factorial(n - i)
    c = np.zeros(n + 1)
    c[0] = 1.0
    return Ad, bd, c


def controller_gains(order: int, omega_cl: float, Ts: float) -> np.ndarray:
    """Return the discrete state-feedback gains k_d placing all poles at z_CL.

    The closed loop of the discretised unit-gain integrator chain (2.11) with
    :math:`u_0 = k_d^T x` gets the characteristic polynomial
    :math:`(z - z_{CL})^N`, :math:`z_{CL} = e^{-\\omega_{CL} T_s}` (2.23).

    Order 2, eq (2.25):

    .. math::

        k_{d,1} = \\frac{(1 - z_{CL})^2}{T_s^2}, \\qquad
        k_{d,2} = \\frac{4 - (1 + z_{CL})^2}{2 T_s}

    Order 1 (first-order equivalent): the loop
    :math:`e(k+1) = e(k) - T_s k_{d,1} e(k)` has the pole
    :math:`1 - k_{d,1} T_s = z_{CL}`, so

    .. math::

        k_{d,1} = \\frac{1 - z_{CL}}{T_s}

    Half-gain tuning is not applied here (see :class:`ErrorAdrc`).

    Parameters
    ----------
    order : int
        ADRC order N, 1 or 2.
    omega_cl : float
        Closed-loop bandwidth in rad/s, > 0.
    Ts : float
        Sample time in s, > 0.

    Returns
    -------
    k_d : ndarray, shape (N,)
    """
    n = _check_order(order)
    omega_cl = _check_real('omega_cl', omega_cl, positive=True)
    Ts = _check_real('Ts', Ts, positive=True)
    z = _pole('z_CL', omega_cl, Ts)
    one_minus_z = -math.expm1(-omega_cl * Ts)    # 1 - z without cancellation
    if n == 1:
        return np.array([one_minus_z / Ts])
    # 4 - (1 + z)^2 = (1 - z)(3 + z)
    return np.array([one_minus_z ** 2 / Ts ** 2,
                     one_minus_z * (3.0 + z) / (2.0 * Ts)])


def observer_gains(order: int, omega_o: float, Ts: float) -> np.ndarray:
    """Return the current-observer gains l_d placing all N+1 ESO poles at z_ESO.

    :math:`z_{ESO} = e^{-\\omega_O T_s}` with :math:`\\omega_O = k_{ESO}\\omega_{CL}`
    (2.32).  Order 2, eq (2.33):

    .. math::

        l_{d,1} = 1 - z_{ESO}^3, \\quad
        l_{d,2} = \\frac{3}{2 T_s}(1 - z_{ESO})^2 (1 + z_{ESO}), \\quad
        l_{d,3} = \\frac{(1 - z_{ESO})^3}{T_s^2}

    Order 1 (both poles of :math:`A_{ESO}` at :math:`z_{ESO}`; from
    :math:`\\det A_{ESO} = 1 - l_{d,1}` and
    :math:`\\operatorname{tr} A_{ESO} = 2 - l_{d,1} - l_{d,2} T_s`):

    .. math::

        l_{d,1} = 1 - z_{ESO}^2, \\qquad l_{d,2} = \\frac{(1 - z_{ESO})^2}{T_s}

    Half-gain tuning is not applied here (see :class:`ErrorAdrc`).

    Parameters
    ----------
    order : int
        ADRC order N, 1 or 2.
    omega_o : float
        Observer bandwidth in rad/s, > 0.
    Ts : float
        Sample time in s, > 0.

    Returns
    -------
    l_d : ndarray, shape (N+1,)
    """
    n = _check_order(order)
    omega_o = _check_real('omega_o', omega_o, positive=True)
    Ts = _check_real('Ts', Ts, positive=True)
    z = _pole('z_ESO', omega_o, Ts)
    wt = omega_o * Ts
    one_minus_z = -math.expm1(-wt)
    if n == 1:
        return np.array([-math.expm1(-2.0 * wt), one_minus_z ** 2 / Ts])
    return np.array([-math.expm1(-3.0 * wt),
                     1.5 / Ts * one_minus_z ** 2 * (1.0 + z),
                     one_minus_z ** 3 / Ts ** 2])


def eso_matrices(order: int, b0: float, l_d, Ts: float):
    """Return the current-observer matrices (A_ESO, b_ESO) of eq (2.31).

    .. math::

        A_{ESO} = A_d - l_d c^T A_d, \\qquad b_{ESO} = b_d - l_d c^T b_d

    so that the observer update (2.30) reads
    :math:`\\hat x(k) = A_{ESO}\\hat x(k-1) - b_{ESO} u(k-1) + l_d e(k)`.
    For order 2 this equals the explicit form (2.34)/(2.35).

    Parameters
    ----------
    order : int
        ADRC order N, 1 or 2.
    b0 : float
        Nominal input gain, > 0.
    l_d : array_like, shape (N+1,)
        Observer gains (with or without half-gain).
    Ts : float
        Sample time in s, > 0.

    Returns
    -------
    A_eso : ndarray, shape (N+1, N+1)
    b_eso : ndarray, shape (N+1,)
    """
    n = _check_order(order)
    Ad, bd, c = discrete_model(n, b0, Ts)
    l_d = np.asarray(l_d, dtype=float)
    if l_d.shape != (n + 1,):
        raise AdrcError(f'l_d must have shape ({n + 1},) for order {n}, got {l_d.shape}')
    if not np.all(np.isfinite(l_d)):
        raise AdrcError(f'l_d must be finite, got {l_d}')
    A_eso = Ad - np.outer(l_d, c @ Ad)
    b_eso = bd - l_d * (c @ bd)
    return A_eso, b_eso


# --------------------------------------------------------------------------
# parameters
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class AdrcParams:
    """Settings of one error-based ADRC.

    Attributes
    ----------
    order : int
        ADRC order N, 1 or 2.
    b0 : float
        Nominal (critical) input gain, > 0 (a negative plant gain must be
        handled by flipping the sign of the command outside the controller).
    omega_cl : float
        Closed-loop bandwidth in rad/s, > 0.
    k_eso : float
        Observer-to-controller bandwidth ratio, > 0
        (:math:`\\omega_O = k_{ESO}\\omega_{CL}`, (2.18)).
    Ts : float
        Sample time in s, > 0.
    half_gain : bool
        Halve the discrete gains k_d and l_d after pole placement (2.20).
    u_min, u_max : float
        Command limits of (2.36), ``u_min < u_max``; infinite values mean no limit.
    input_delay : int
        Samples n of transport delay assumed in the ESO input: the observer is
        fed :math:`u_{lim}(k-1-n)` instead of :math:`u_{lim}(k-1)`.
        0 (default) is the thesis controller.

    Raises
    ------
    AdrcError
        On construction (and from :meth:`validate`) if any field is invalid.
    """

    order: int
    b0: float
    omega_cl: float
    k_eso: float
    Ts: float = 0.01
    half_gain: bool = True
    u_min: float = -1.0
    u_max: float = 1.0
    input_delay: int = 0

    def __post_init__(self) -> None:
        self.validate()
        # normalise numeric types so the controller runs on plain floats
        for name in ('b0', 'omega_cl', 'k_eso', 'Ts', 'u_min', 'u_max'):
            object.__setattr__(self, name, float(getattr(self, name)))
        object.__setattr__(self, 'order', int(self.order))
        object.__setattr__(self, 'input_delay', int(self.input_delay))
        object.__setattr__(self, 'half_gain', bool(self.half_gain))

    @property
    def omega_o(self) -> float:
        """Observer bandwidth :math:`k_{ESO}\\omega_{CL}` in rad/s."""
        return self.k_eso * self.omega_cl

    def validate(self) -> None:
        """Raise :class:`AdrcError` with the reason if any field is invalid."""
        _check_order(self.order)
        _check_real('b0', self.b0, positive=True)
        omega = _check_real('omega_cl', self.omega_cl, positive=True)
        k_eso = _check_real('k_eso', self.k_eso, positive=True)
        Ts = _check_real('Ts', self.Ts, positive=True)
        if not isinstance(self.half_gain, (bool, np.bool_)):
            raise AdrcError(f'half_gain must be a bool, got {self.half_gain!r}')
        u_min = _check_real('u_min', self.u_min, allow_inf=True)
        u_max = _check_real('u_max', self.u_max, allow_inf=True)
        if not u_min < u_max:
            raise AdrcError(f'u_min must be < u_max, got u_min={u_min}, u_max={u_max}')
        d = self.input_delay
        if isinstance(d, bool) or not isinstance(d, Integral):
            raise AdrcError(f'input_delay must be an integer number of samples, got {d!r}')
        if not 0 <= int(d) <= MAX_INPUT_DELAY:
            raise AdrcError(f'input_delay must be in [0, {MAX_INPUT_DELAY}] samples, got {d}')
        _pole('z_CL (omega_cl*Ts)', omega, Ts)
        _pole('z_ESO (k_eso*omega_cl*Ts)', k_eso * omega, Ts)


def _design(p: AdrcParams):
    """Return (k_d, l_d, A_eso, b_eso) for validated params, half-gain applied."""
    k_d = controller_gains(p.order, p.omega_cl, p.Ts)
    l_d = observer_gains(p.order, p.k_eso * p.omega_cl, p.Ts)
    if p.half_gain:
        k_d = 0.5 * k_d
        l_d = 0.5 * l_d
    A_eso, b_eso = eso_matrices(p.order, p.b0, l_d, p.Ts)
    return k_d, l_d, A_eso, b_eso


ESO_COEFFICIENTS = 20
"""Length of an order-2 `eso_coefficients` tuple (an order-1 tuple has 12)."""


def eso_coefficients(p: AdrcParams) -> tuple:
    """The coefficients of `kernels.eso_step_1` / `kernels.eso_step_2` for validated settings.

    ``A_ESO`` row-major, ``b_ESO``, ``l_d``, ``k_d`` (half-gain applied), then ``b0``,
    ``u_min``, ``u_max``: 12 floats for order 1, `ESO_COEFFICIENTS` for order 2.
    """
    k_d, l_d, A_eso, b_eso = _design(p)
    return (tuple(float(a) for a in A_eso.ravel()) + tuple(float(b) for b in b_eso)
            + tuple(float(v) for v in l_d) + tuple(float(v) for v in k_d)
            + (p.b0, p.u_min, p.u_max))


def _float_or_raise(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise AdrcError(f'{name} must be a real number, got {value!r}') from None
    if not math.isfinite(v):
        raise AdrcError(f'{name} must be finite, got {v}')
    return v


# --------------------------------------------------------------------------
# scalar controller
# --------------------------------------------------------------------------

class ErrorAdrc:
    """Discrete current-form ESO + state feedback on the tracking error, with anti-windup.

    Each :meth:`step` computes, for order N and :math:`\\hat x \\in R^{N+1}`,

    .. math::

        e(k) &= r(k) - y(k) \\\\
        \\hat x(k) &= A_{ESO}\\hat x(k-1) - b_{ESO} u_{lim}(k-1-n) + l_d e(k)
            \\qquad (2.30) \\\\
        u(k) &= \\frac{1}{b_0}\\left(k_d^T \\hat x_{1..N}(k) + \\hat x_{N+1}(k)\\right)
            \\qquad (2.22) \\\\
        u_{lim}(k) &= \\mathrm{sat}_{u_{min}}^{u_{max}}(u(k)) \\qquad (2.36)

    where n is ``params.input_delay`` (0 in the thesis).  Feeding the
    saturated command to the observer is the anti-windup of Section 2.4.3.
    With ``half_gain`` the discrete k_d and l_d are halved after the z-domain
    pole placement (Section 2.3.3, last paragraph).

    The state is kept in plain Python floats; a step allocates no arrays.

    Parameters
    ----------
    params : AdrcParams
        Controller settings.
    """

    def __init__(self, params: AdrcParams) -> None:
        self._configure(params)
        self.reset()

    # -- configuration -----------------------------------------------------

    def _configure(self, params: AdrcParams) -> None:
        if not isinstance(params, AdrcParams):
            raise AdrcError(f'params must be an AdrcParams, got {type(params).__name__}')
        params.validate()
        k_d, l_d, A_eso, b_eso = _design(params)
        self._params = params
        self._order = params.order
        self._k_d = k_d
        self._l_d = l_d
        self._A_eso = A_eso
        self._b_eso = b_eso
        self._coef = eso_coefficients(params)

    @property
    def params(self) -> AdrcParams:
        """Current settings."""
        return self._params

    @property
    def order(self) -> int:
        """ADRC order N."""
        return self._order

    @property
    def state(self) -> np.ndarray:
        """Copy of the observer state :math:`\\hat x(k)`, shape (N+1,)."""
        return np.array(self._x, dtype=float)

    @property
    def k_d(self) -> np.ndarray:
        """Discrete controller gains in use (after half-gain), shape (N,)."""
        return self._k_d.copy()

    @property
    def l_d(self) -> np.ndarray:
        """Discrete observer gains in use (after half-gain), shape (N+1,)."""
        return self._l_d.copy()

    @property
    def A_eso(self) -> np.ndarray:
        """Observer matrix :math:`A_{ESO}` in use, shape (N+1, N+1)."""
        return self._A_eso.copy()

    @property
    def b_eso(self) -> np.ndarray:
        """Observer input vector :math:`b_{ESO}` in use, shape (N+1,)."""
        return self._b_eso.copy()

    @property
    def last_output(self) -> float:
        """Last command :math:`u_{lim}(k)` returned (``u0`` after a reset)."""
        return self._u_last

    # -- runtime -----------------------------------------------------------

    def reset(self, x0: Optional[Iterable[float]] = None, u0: float = 0.0) -> None:
        """Reset the observer state and the input history.

        Parameters
        ----------
        x0 : array_like, shape (N+1,), optional
            Initial :math:`\\hat x`; zeros if omitted.
        u0 : float, optional
            Value of every past command :math:`u_{lim}(k-1-n), \\dots, u_{lim}(k-1)`
            the observer will be fed; must lie within ``[u_min, u_max]``.
        """
        n = self._order
        if x0 is None:
            x = [0.0] * (n + 1)
        else:
            arr = np.asarray(x0, dtype=float)
            if arr.shape != (n + 1,):
                raise AdrcError(f'x0 must have shape ({n + 1},) for order {n}, got {arr.shape}')
            if not np.all(np.isfinite(arr)):
                raise AdrcError(f'x0 must be finite, got {arr}')
            x = [float(v) for v in arr]
        u0 = _float_or_raise('u0', u0)
        p = self._params
        if not p.u_min <= u0 <= p.u_max:
            raise AdrcError(f'u0={u0} is outside [u_min, u_max] = [{p.u_min}, {p.u_max}]')
        self._x = x
        self._hist = [u0] * (p.input_delay + 1)
        self._pos = 0
        self._u_last = u0

    def step(self, reference: float, measurement: float) -> float:
        """Run one sample: update the ESO with e = r - y and return u_lim(k).

        Parameters
        ----------
        reference : float
            Reference r(k).
        measurement : float
            Measured output y(k).

        Returns
        -------
        float
            Saturated command :math:`u_{lim}(k) \\in [u_{min}, u_{max}]`.

        Raises
        ------
        AdrcError
            If r or y is not a finite real number; the state is left unchanged.
        """
        try:
            e = float(reference) - float(measurement)
        except (TypeError, ValueError):
            raise AdrcError(f'reference and measurement must be real numbers, '
                            f'got {reference!r}, {measurement!r}') from None
        if not math.isfinite(e):
            raise AdrcError(f'non-finite tracking error: reference={reference!r}, '
                            f'measurement={measurement!r}')
        hist = self._hist
        pos = self._pos
        uf = hist[pos]              # u_lim(k-1-n)
        x = self._x
        if self._order == 2:
            n0, n1, n2, u = eso_step_2(self._coef, x[0], x[1], x[2], uf, e)
            self._x = [n0, n1, n2]
        else:
            n0, n1, u = eso_step_1(self._coef, x[0], x[1], uf, e)
            self._x = [n0, n1]
        hist[pos] = u
        pos += 1
        if pos == len(hist):
            pos = 0
        self._pos = pos
        self._u_last = u
        return u

    def retune(self, params: AdrcParams) -> None:
        """Switch to new settings without a bump in the command.

        The estimated error states :math:`\\hat x_{1..N}` are kept and the
        disturbance estimate is re-solved so that the new control law
        reproduces the last command :math:`u_{lim}(k)`:

        .. math::

            \\hat x_{N+1} \\leftarrow b_0' u_{lim}(k) - k_d'^T \\hat x_{1..N}

        The new gains and matrices act from the next :meth:`step`.  At a
        steady state (e = 0, :math:`\\hat x` at the observer fixed point)
        the next command is then exactly the last one.

        Changing the order keeps :math:`\\hat e`; going 1 -> 2 the derivative
        estimate is taken from the first-order model,
        :math:`\\hat{\\dot e} = \\hat f^*_1 - b_0 u`, with u the input the
        observer will be fed next; going 2 -> 1 :math:`\\hat{\\dot e}` is
        dropped.  The disturbance is then re-solved as above, so an order
        change is bumpless too.  Changing ``input_delay`` keeps the most
        recent commands of the history (padding with the oldest one).  If
        the new limits exclude the last command, the next command is clipped.

        Parameters
        ----------
        params : AdrcParams
            New settings.
        """
        old = self._params
        old_x = list(self._x)
        hist = self._hist
        ordered = hist[self._pos:] + hist[:self._pos]      # oldest first
        self._configure(params)
        p = self._params
        if p.order == old.order:
            xe = old_x[:p.order]
        elif old.order == 1:
            xe = [old_x[0], old_x[1] - old.b0 * ordered[0]]
        else:
            xe = [old_x[0]]
        u_last = self._u_last
        f = p.b0 * u_last
        for k, xi in zip(self._k_d, xe):
            f -= float(k) * xi
        self._x = xe + [f]
        length = p.input_delay + 1
        if length <= len(ordered):
            ordered = ordered[-length:]
        else:
            ordered = [ordered[0]] * (length - len(ordered)) + ordered
        self._hist = ordered
        self._pos = 0


# --------------------------------------------------------------------------
# many controllers (the tuning search)
# --------------------------------------------------------------------------

def params_from_arrays(order: int, b0, omega_cl, k_eso, Ts=0.01, half_gain=True,
                       u_min=-1.0, u_max=1.0, input_delay=0) -> list:
    """One validated `AdrcParams` per element of broadcastable arrays of settings.

    Parameters
    ----------
    order : int
        Common ADRC order.
    b0, omega_cl, k_eso, Ts, half_gain, u_min, u_max, input_delay : array_like
        Broadcast together to shape (M,) (scalars allowed).

    Returns
    -------
    list of AdrcParams
        M settings; equal elements share one (validated once: a sweep repeats settings).
    """
    try:
        arrays = np.broadcast_arrays(
            np.atleast_1d(np.asarray(b0, dtype=float)),
            np.atleast_1d(np.asarray(omega_cl, dtype=float)),
            np.atleast_1d(np.asarray(k_eso, dtype=float)),
            np.atleast_1d(np.asarray(Ts, dtype=float)),
            np.atleast_1d(np.asarray(half_gain)),
            np.atleast_1d(np.asarray(u_min, dtype=float)),
            np.atleast_1d(np.asarray(u_max, dtype=float)),
            np.atleast_1d(np.asarray(input_delay)))
    except ValueError as exc:
        raise AdrcError(f'settings do not broadcast to a common shape: {exc}') from None
    if arrays[0].ndim != 1:
        raise AdrcError(f'settings must be scalars or 1-D, got shape {arrays[0].shape}')
    hg, dl = arrays[4], arrays[7]
    if hg.dtype != np.bool_:
        raise AdrcError(f'half_gain must be boolean, got dtype {hg.dtype}')
    if not np.issubdtype(dl.dtype, np.integer):
        raise AdrcError(f'input_delay must be integer, got dtype {dl.dtype}')
    keys = [(float(a[0]), float(a[1]), float(a[2]), float(a[3]), bool(a[4]),
             float(a[5]), float(a[6]), int(a[7])) for a in zip(*arrays)]
    distinct = {}
    for key in keys:
        if key not in distinct:
            distinct[key] = AdrcParams(order, *key)
    return [distinct[key] for key in keys]


def batch_coefficients(params: Sequence[AdrcParams]) -> np.ndarray:
    """`eso_coefficients` of each setting, zero-padded to `ESO_COEFFICIENTS` columns.

    Parameters
    ----------
    params : sequence of AdrcParams
        M >= 1 settings of one order (the layout of `kernels.run_columns`).

    Returns
    -------
    ndarray, shape (M, ESO_COEFFICIENTS)
    """
    params = tuple(params)
    if not params:
        raise AdrcError('batch_coefficients needs at least one AdrcParams')
    for i, p in enumerate(params):
        if not isinstance(p, AdrcParams):   # (frozen, validated when constructed)
            raise AdrcError(f'params[{i}] must be an AdrcParams, got {type(p).__name__}')
    orders = {p.order for p in params}
    if len(orders) != 1:
        raise AdrcError(f'all parameter sets must have the same order, got {sorted(orders)}')
    distinct = {}                # a tuning sweep repeats settings: each is designed once
    out = np.zeros((len(params), ESO_COEFFICIENTS))
    for i, p in enumerate(params):
        if p not in distinct:
            distinct[p] = eso_coefficients(p)
        coef = distinct[p]
        out[i, :len(coef)] = coef
    return out
