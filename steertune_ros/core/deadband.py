"""Valve deadband model and its static inverses (thesis Section 3.4.1, eqs. 3.3-3.5).

The controller works on a normalised command ``u_comp`` in ``[-1, 1]``; the valve takes a current
``u_valve`` in ``[-V_max, V_max]``. Between them sits the compensator, and between the valve and
the LTI core sits the deadband::

    u_comp --(inverse 3.4 / 3.5)--> u_valve --(deadband 3.3)--> u_LTI

The thesis deadband is symmetric with half-width ``d``; here the two sides may differ
(``d_pos`` for positive current, ``d_neg`` for negative current), which reduces to the thesis
equations when ``d_pos == d_neg``. :class:`HysteresisInverse` adds the start/stop distinction of
thesis Section 4.5.4.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from . import kernels
from .checks import real_number

__all__ = [
    "DeadbandError",
    "Deadband",
    "HysteresisInverse",
    "PRACTICAL_G",
    "G_MIN",
    "effective_window",
    "direction_gain",
    "direction_gain_limits",
    "inverse_band",
]

PRACTICAL_G = 0.1
"""Half-width ``g`` of the window around zero where the practical inverse (3.5) blends the two
sides linearly, unless a tuning sets another."""

G_MIN = 1e-3
"""Narrowest window of the practical inverse (`effective_window`, for a deadband of about 0)."""


class DeadbandError(ValueError):
    """Invalid deadband parameters or input."""


def _real(name: str, value: Any) -> float:
    return real_number(name, value, DeadbandError)


def _check_g(g: Any) -> float:
    g = _real("g", g)
    if not 0.0 < g < 1.0:
        raise DeadbandError(f"g must lie in (0, 1), got {g!r}")
    return g


def _as_signal(name: str, x: Any) -> np.ndarray:
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DeadbandError(f"{name} must be numeric, got {x!r}") from exc
    if not np.all(np.isfinite(arr)):
        raise DeadbandError(f"{name} must be finite (no NaN or inf)")
    return arr


def _each(equation, u: np.ndarray, *args):
    """``equation(v, *args)`` (a `kernels` function) of a scalar `u`, or of each element of an
    array `u` (the result has its shape)."""
    if u.ndim == 0:
        return equation(float(u), *args)
    return np.array([equation(v, *args) for v in u.ravel().tolist()]).reshape(u.shape)


def _out(arr: np.ndarray) -> float | np.ndarray:
    return float(arr) if arr.ndim == 0 else arr


@dataclass(frozen=True)
class Deadband:
    """Valve deadband in valve-current units, possibly asymmetric.

    Parameters
    ----------
    d_pos : float
        Half-width on the positive side, ``0 <= d_pos < v_max``, in the units of `v_max`.
    d_neg : float
        Half-width on the negative side, given as a positive number, ``0 <= d_neg < v_max``.
    v_max : float
        Absolute valve limit ``V_max > 0`` (1.0 on a normalised axis, or e.g. 550 mA).

    Raises
    ------
    DeadbandError
        If a value is not a finite real number or is out of range.
    """

    d_pos: float
    d_neg: float
    v_max: float

    def __post_init__(self) -> None:
        d_pos = _real("d_pos", self.d_pos)
        d_neg = _real("d_neg", self.d_neg)
        v_max = _real("v_max", self.v_max)
        if v_max <= 0.0:
            raise DeadbandError(f"v_max must be > 0, got {v_max!r}")
        for name, d in (("d_pos", d_pos), ("d_neg", d_neg)):
            if not 0.0 <= d < v_max:
                raise DeadbandError(
                    f"{name} must satisfy 0 <= {name} < v_max = {v_max!r}, got {d!r}"
                )
        object.__setattr__(self, "d_pos", d_pos)
        object.__setattr__(self, "d_neg", d_neg)
        object.__setattr__(self, "v_max", v_max)

    @classmethod
    def symmetric(cls, d: float, v_max: float) -> "Deadband":
        """Return the symmetric deadband of half-width `d` used in the thesis (3.3)."""
        return cls(d_pos=d, d_neg=d, v_max=v_max)

    def normalised(self) -> "Deadband":
        """Return the same deadband on a normalised valve axis (``v_max = 1``, ``d / v_max``)."""
        return Deadband(self.d_pos / self.v_max, self.d_neg / self.v_max, 1.0)

    def model(self, u_valve: Any) -> float | np.ndarray:
        """Map valve current to useful actuation (deadband model, eq. 3.3).

        .. math::

            u_{LTI} = \\begin{cases}
                \\dfrac{u_{valve} + d_-}{V_{max} - d_-}, & u_{valve} < -d_- \\\\
                0, & -d_- \\le u_{valve} \\le d_+ \\\\
                \\dfrac{u_{valve} - d_+}{V_{max} - d_+}, & u_{valve} > d_+
            \\end{cases}

        Parameters
        ----------
        u_valve : float or array_like
            Valve current. Values beyond ``±v_max`` are not clipped: the linear branches are
            extrapolated (``|u_LTI| > 1``), since clipping belongs to the valve, not the deadband.

        Returns
        -------
        float or ndarray
            ``u_LTI``; a float for scalar input, an array of the input's shape otherwise.

        Raises
        ------
        DeadbandError
            If the input contains NaN or inf.
        """
        u = _as_signal("u_valve", u_valve)
        pos = (u - self.d_pos) / (self.v_max - self.d_pos)
        neg = (u + self.d_neg) / (self.v_max - self.d_neg)
        y = np.where(u > self.d_pos, pos, np.where(u < -self.d_neg, neg, 0.0))
        return _out(y)

    def ideal_inverse(self, u_comp: Any) -> float | np.ndarray:
        """Map a normalised command to valve current with the ideal dead-zone inverse (eq. 3.4).

        .. math::

            u_{valve} = u_{comp} (V_{max} - d) + d \\, \\mathrm{sgn}(u_{comp}),

        with ``d = d_pos`` for ``u_comp > 0``, ``d = d_neg`` for ``u_comp < 0`` and
        ``sgn(0) = 0``. The map jumps by ``d_pos + d_neg`` at zero.

        Parameters
        ----------
        u_comp : float or array_like
            Normalised command. Values outside ``[-1, 1]`` are clipped to ``[-1, 1]``: the
            controller output is already limited there, and clipping keeps the current within
            ``[-v_max, v_max]``.

        Returns
        -------
        float or ndarray
            Valve current ``u_valve``, within ``[-v_max, v_max]`` (the end points are clipped
            too, so rounding can never push the current past the limit).

        Raises
        ------
        DeadbandError
            If the input contains NaN or inf.
        """
        u = np.clip(_as_signal("u_comp", u_comp), -1.0, 1.0)
        pos = u * (self.v_max - self.d_pos) + self.d_pos
        neg = u * (self.v_max - self.d_neg) - self.d_neg
        y = np.where(u > 0.0, pos, np.where(u < 0.0, neg, 0.0))
        return _out(np.clip(y, -self.v_max, self.v_max))

    def practical_inverse(self, u_comp: Any, g: float = PRACTICAL_G) -> float | np.ndarray:
        """Map a normalised command to valve current with the continuous inverse (eq. 3.5).

        .. math::

            u_{valve} = \\begin{cases}
                d_+ + (u_{comp} - g) \\dfrac{V_{max} - d_+}{1 - g}, & u_{comp} > g \\\\
                \\dfrac{d_+}{g} u_{comp}, & 0 \\le u_{comp} \\le g \\\\
                \\dfrac{d_-}{g} u_{comp}, & -g \\le u_{comp} < 0 \\\\
                -d_- + (u_{comp} + g) \\dfrac{V_{max} - d_-}{1 - g}, & u_{comp} < -g
            \\end{cases}

        The map is continuous and non-decreasing, reaches ``±v_max`` at ``u_comp = ±1`` and
        leaves a residual deadband ``|u_comp| <= g`` in the command:
        ``model(practical_inverse(u)) = sgn(u) (|u| - g) / (1 - g)`` outside it.

        Parameters
        ----------
        u_comp : float or array_like
            Normalised command, clipped to ``[-1, 1]`` as in :meth:`ideal_inverse`.
        g : float
            Window half-width, ``0 < g < 1`` (thesis value 0.1).

        Returns
        -------
        float or ndarray
            Valve current ``u_valve``, within ``[-v_max, v_max]``.

        Raises
        ------
        DeadbandError
            If the input contains NaN or inf, or `g` is out of range.
        """
        g = _check_g(g)
        u = np.clip(_as_signal("u_comp", u_comp), -1.0, 1.0)
        band = inverse_band(self.d_pos, self.d_neg, g, self.v_max)
        return _each(kernels.practical_inverse, u, *band, g, self.v_max)


def effective_window(g, d_pos, d_neg):
    """The window the compensator runs (3.5) with: `g`, narrowed to the smaller half-width.

    (3.5) with a window wider than the deadband adds a deadband of its own (at ``d = 0`` it
    maps ``|u| <= g`` to zero); narrowing the window to the deadband keeps the map linear. Not
    below `G_MIN`. Floats, or arrays (one column per tuning).
    """
    return np.minimum(g, np.maximum(np.minimum(d_pos, d_neg), G_MIN))


def inverse_band(d_pos, d_neg, g, v_max):
    """``(d_pos, d_neg, gain_pos, gain_neg)`` of `kernels.practical_inverse` (eq. 3.5).

    ``gain = (v_max - d) / (1 - g)`` per side; floats, or arrays (one column per tuning in the
    batch simulation).
    """
    return d_pos, d_neg, (v_max - d_pos) / (1.0 - g), (v_max - d_neg) / (1.0 - g)


def direction_gain(u_comp: Any, scale_pos: float = 1.0, scale_neg: float = 1.0):
    """Scale a command by direction, before the deadband inverse, clipped to ``[-1, 1]``.

    .. math::

        u' = \\mathrm{clip}\\left(u \\, (s_+ [u > 0] + s_- [u < 0]), -1, 1\\right)

    A valve whose useful gain differs by direction (``K_+ != K_-``) looks like one of gain
    ``K`` both ways with ``s_+ = K / K_+`` and ``s_- = K / K_-``. Scalars or arrays.
    """
    u = _as_signal("u_comp", u_comp)
    return _each(kernels.direction_scale, u, scale_pos, scale_neg)


def direction_gain_limits(scale_pos: float = 1.0, scale_neg: float = 1.0) -> tuple:
    """``(u_min, u_max)``: the command range that `direction_gain` passes unclipped.

    A side scaled up (``s > 1``, the weaker side of the valve) reaches the full valve at
    ``|u| = 1 / s``; a controller limited there (2.36) knows when the valve is saturated, and
    its observer is fed the command the valve applies.
    """
    return -min(1.0, 1.0 / scale_neg), min(1.0, 1.0 / scale_pos)


class HysteresisInverse:
    """Direction-aware practical inverse: start currents while |u| grows, stop while it shrinks.

    Thesis Section 4.5.4 measured that the current that starts the motion is higher than the
    current at which it stops. This compensator applies eq. (3.5) with the `start` deadband
    while ``|u_comp|`` grows (and whenever the plant is taken to be at rest) and with the `stop`
    deadband while ``|u_comp|`` shrinks without changing sign.

    The plant is taken to be at rest on the first sample after construction or :meth:`reset`,
    when ``u_comp == 0`` and when the command changes sign. A command of unchanged magnitude
    keeps the deadband used on the previous sample, so a held command does not toggle. Switching
    between the two maps steps the current by at most the difference of the half-widths; that
    step is the hysteresis being compensated.

    Parameters
    ----------
    start : Deadband
        Start (break-away) half-widths.
    stop : Deadband
        Stop (release) half-widths, each ``<=`` the matching start half-width, same `v_max`.
    g : float
        Window half-width of eq. (3.5), ``0 < g < 1``.

    Raises
    ------
    DeadbandError
        If the arguments are of the wrong type, the limits differ or a stop half-width exceeds
        its start half-width.
    """

    def __init__(self, start: Deadband, stop: Deadband, g: float = PRACTICAL_G) -> None:
        if not isinstance(start, Deadband) or not isinstance(stop, Deadband):
            raise DeadbandError("start and stop must be Deadband instances")
        if start.v_max != stop.v_max:
            raise DeadbandError(
                f"start and stop must share v_max, got {start.v_max!r} and {stop.v_max!r}"
            )
        if stop.d_pos > start.d_pos or stop.d_neg > start.d_neg:
            raise DeadbandError(
                "stop half-widths must not exceed start half-widths, got "
                f"stop ({stop.d_pos!r}, {stop.d_neg!r}) > start ({start.d_pos!r}, {start.d_neg!r})"
            )
        self.start = start
        self.stop = stop
        self.g = _check_g(g)
        self.reset()

    def reset(self) -> None:
        """Forget the command history: the next sample uses the start deadband."""
        self._prev: float | None = None
        self._use_stop = False

    def __call__(self, u_comp: float) -> float:
        """Return the valve current for one command sample (updates the direction state)."""
        u = _as_signal("u_comp", u_comp)
        if u.ndim != 0:
            raise DeadbandError(f"u_comp must be a scalar, got shape {u.shape}")
        u = kernels.saturate(float(u), -1.0, 1.0)
        if self._prev is not None:
            self._use_stop = kernels.uses_stop_band(u, self._prev, self._use_stop)
        self._prev = u
        band = self.stop if self._use_stop else self.start
        return band.practical_inverse(u, self.g)
