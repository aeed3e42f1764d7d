"""Reference and excitation signals (thesis Section 3.5.2.1 and the step/ramp experiments)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .checks import real_number

__all__ = [
    'ReferenceSignalError',
    'SineSweep',
    'sine_sweep',
    'ramp',
    'step_and_return',
]


class ReferenceSignalError(ValueError):
    """Invalid signal parameters or evaluation times."""


def _finite(name: str, value, positive: bool = False) -> float:
    return real_number(name, value, ReferenceSignalError, lo=0.0 if positive else None,
                       lo_open=positive)


def _times(t) -> np.ndarray:
    arr = np.asarray(t, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ReferenceSignalError('t contains NaN or inf')
    return arr


@dataclass(frozen=True)
class SineSweep:
    """Exponential sine sweep with a falling amplitude (thesis Section 3.5.2.1).

    Frequency rises exponentially (log-linear chirp) from f0 to f1 over
    ``duration``:

    .. math::

        f(t) = f_0 q^{t/T}, \\qquad q = f_1/f_0, \\qquad
        \\varphi(t) = 2\\pi\\int_0^t f = \\frac{2\\pi f_0 T}{\\ln q}\\left(q^{t/T} - 1\\right)

    Amplitude law.  The thesis gives only the end points: peak steering rate
    about 10 deg/s at 0.02 Hz falling to about 1.5 deg/s at 0.3 Hz, and a
    maximum angle of 0.45 rad.  This project takes the peak rate
    :math:`\\rho` log-linear in frequency between those end points (a power
    law in f, hence exponential in t),

    .. math::

        \\rho(t) = \\rho_0 (\\rho_1/\\rho_0)^{\\ln(f/f_0)/\\ln q}
                 = \\rho_0 (\\rho_1/\\rho_0)^{t/T}, \\qquad
        A(t) = \\min\\left(A_{max}, \\frac{\\rho(t)}{2\\pi f(t)}\\right),

    and :math:`r(t) = A(t)\\sin\\varphi(t)`.  With the defaults the
    0.45 rad cap binds below about 0.039 Hz, so the envelope peak rate at
    0.02 Hz is :math:`0.45 \\cdot 2\\pi \\cdot 0.02` = 3.24 deg/s, not 10
    deg/s (an amplitude of 1.39 rad would be needed), and the largest
    envelope rate is about 6.3 deg/s at the knee; the 10 deg/s figure acts
    as an upper bound that is never exceeded.  At 0.3 Hz the rate is
    1.5 deg/s (amplitude 0.0139 rad).

    Attributes
    ----------
    f0, f1 : float
        Start and end frequency in Hz, ``0 < f0 < f1``.
    duration : float
        Sweep length T in s.
    rate0_deg, rate1_deg : float
        Peak rate at f0 and f1 in deg/s before the amplitude cap.
    amp_max : float
        Amplitude cap in rad.
    """

    f0: float = 0.02
    f1: float = 0.3
    duration: float = 200.0
    rate0_deg: float = 10.0
    rate1_deg: float = 1.5
    amp_max: float = 0.45

    def __post_init__(self) -> None:
        for name in ('f0', 'f1', 'duration', 'rate0_deg', 'rate1_deg', 'amp_max'):
            object.__setattr__(self, name, _finite(name, getattr(self, name), positive=True))
        if not self.f1 > self.f0:
            raise ReferenceSignalError(
                f'f1 must be > f0 (up-sweep), got f0={self.f0}, f1={self.f1}')

    @property
    def f_ref_max(self) -> float:
        """Highest reference frequency in Hz (f1)."""
        return self.f1

    def _tn(self, t) -> np.ndarray:
        """Return t/T, checking 0 <= t <= T (1e-9 relative slack at the end)."""
        arr = _times(t)
        T = self.duration
        if np.any(arr < 0.0) or np.any(arr > T * (1.0 + 1e-9)):
            raise ReferenceSignalError(
                f't must lie in [0, duration={T:g}] s, got range '
                f'[{arr.min() if arr.size else 0:g}, {arr.max() if arr.size else 0:g}]')
        return np.minimum(arr, T) / T

    def frequency(self, t) -> np.ndarray:
        """Return the instantaneous frequency f(t) in Hz."""
        return self.f0 * (self.f1 / self.f0) ** self._tn(t)

    def phase(self, t) -> np.ndarray:
        """Return the phase :math:`\\varphi(t)` in rad (closed form, phi(0) = 0)."""
        lnq = math.log(self.f1 / self.f0)
        return 2.0 * math.pi * self.f0 * self.duration / lnq * np.expm1(lnq * self._tn(t))

    def peak_rate(self, t) -> np.ndarray:
        """Return the envelope peak rate :math:`A(t) 2\\pi f(t)` in rad/s (after the cap)."""
        return self.amplitude(t) * 2.0 * math.pi * self.frequency(t)

    def amplitude(self, t) -> np.ndarray:
        """Return the amplitude A(t) in rad."""
        tn = self._tn(t)
        rate0 = math.radians(self.rate0_deg)
        rate1 = math.radians(self.rate1_deg)
        rate = rate0 * (rate1 / rate0) ** tn
        f = self.f0 * (self.f1 / self.f0) ** tn
        return np.minimum(self.amp_max, rate / (2.0 * math.pi * f))

    def __call__(self, t) -> np.ndarray:
        """Return r(t) = A(t) sin(phi(t)) in rad."""
        return self.amplitude(t) * np.sin(self.phase(t))


def sine_sweep(Ts: float = 0.01, **kw):
    """Sample a :class:`SineSweep` every Ts from 0 to its duration.

    Parameters
    ----------
    Ts : float
        Sample time in s, > 0.
    **kw
        Fields of :class:`SineSweep`.

    Returns
    -------
    t : ndarray, shape (n,)
        ``k * Ts`` for k = 0 .. floor(duration/Ts).
    r : ndarray, shape (n,)
    """
    Ts = _finite('Ts', Ts, positive=True)
    sweep = SineSweep(**kw)
    n = int(math.floor(sweep.duration / Ts + 1e-9)) + 1
    t = np.minimum(np.arange(n) * Ts, sweep.duration)
    return t, sweep(t)


def ramp(t, start: float, slope: float, stop: float) -> np.ndarray:
    """Return a ramp that is 0 before ``start``, rises with ``slope`` and holds after ``stop``.

    .. math::

        r(t) = \\text{slope}\\cdot(\\min(\\max(t, t_{start}), t_{stop}) - t_{start})

    Parameters
    ----------
    t : array_like
        Times in s.
    start, stop : float
        Ramp start and end times in s, ``stop >= start``.
    slope : float
        Rate in units per s.
    """
    start = _finite('start', start)
    stop = _finite('stop', stop)
    slope = _finite('slope', slope)
    if stop < start:
        raise ReferenceSignalError(f'stop must be >= start, got start={start}, stop={stop}')
    tt = _times(t)
    return slope * (np.clip(tt, start, stop) - start)


def step_and_return(t, amplitude: float, t_on: float, t_off: float) -> np.ndarray:
    """Return a pulse: ``amplitude`` for ``t_on <= t < t_off``, else 0.

    Parameters
    ----------
    t : array_like
        Times in s.
    amplitude : float
        Pulse height.
    t_on, t_off : float
        Step-up and return times in s, ``t_off > t_on``.
    """
    amplitude = _finite('amplitude', amplitude)
    t_on = _finite('t_on', t_on)
    t_off = _finite('t_off', t_off)
    if not t_off > t_on:
        raise ReferenceSignalError(f't_off must be > t_on, got t_on={t_on}, t_off={t_off}')
    tt = _times(t)
    return np.where((tt >= t_on) & (tt < t_off), amplitude, 0.0)
