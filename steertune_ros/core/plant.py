"""Synthetic steering plants: the thesis test environment 1 (Section 3.3.1).

The plant is the three-block model of thesis Section 3.2 with the transport delay of Chapter 4
added::

    u_valve -> clip [-V_max, V_max] -> deadband (+ hysteresis) -> u_LTI
            -> delay theta -> K / (s (tau s + 1)) -> mechanical stops -> + noise -> measured angle

The LTI core is discretised exactly under a zero-order hold (ZOH), including a delay that is not
an integer number of samples, so a simulated step response matches the closed form (3.16) to
rounding error at every sample.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
from numpy.random import PCG64, Generator
from scipy.linalg import expm

from .checks import fields_from_mapping, noise_seed, real_number
from .kernels import valve, zoh_step

__all__ = [
    "PlantError",
    "PlantConfig",
    "SteeringPlant",
    "zoh_delay_matrices",
    "zoh_coefficients",
    "valve_band",
]


class PlantError(ValueError):
    """Invalid plant configuration or input."""


def _finite(name: str, value: Any) -> float:
    return real_number(name, value, PlantError)


@dataclass(frozen=True)
class PlantConfig:
    """Parameters of a synthetic steering plant.

    Parameters
    ----------
    K : float
        Gain of the LTI core (3.1) [rad/s per unit of normalised useful actuation ``u_LTI``], > 0;
        on the positive side only, where `K_neg` is given.
    K_neg : float or None
        Gain on the negative side (a cylinder whose two chambers differ in area moves faster one
        way), > 0; None means ``K`` in both directions.
    tau : float
        Lag time constant [s], > 0.
    delay : float
        Transport delay ``theta`` on the input [s], >= 0; need not be a multiple of `Ts`.
    v_max : float
        Valve limit in valve units (1.0 when normalised, or e.g. 550 mA).
    d_pos, d_neg : float
        Deadband start half-widths on the positive and negative side (valve units, both >= 0,
        < `v_max`). ``d_pos = d_neg = d`` is the symmetric deadband (3.3).
    d_stop_pos, d_stop_neg : float or None
        Stop (release) thresholds for the hysteresis of thesis Section 4.5.4, in
        ``[0, d_pos]`` / ``[0, d_neg]``. None means no hysteresis (stop = start).
    gamma_min, gamma_max : float
        Mechanical stops of the articulation angle [rad], ``gamma_min < gamma_max``.
    noise_sigma : float
        Standard deviation of the white measurement noise [rad], >= 0.
    Ts : float
        Sample time [s], > 0.
    seed : int
        Seed of the noise generator, >= 0.
    """

    K: float = 1.0
    K_neg: float | None = None
    tau: float = 0.1
    delay: float = 0.0
    v_max: float = 1.0
    d_pos: float = 0.0
    d_neg: float = 0.0
    d_stop_pos: float | None = None
    d_stop_neg: float | None = None
    gamma_min: float = -0.7
    gamma_max: float = 0.7
    noise_sigma: float = 0.0
    Ts: float = 0.01
    seed: int = 0

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Check every field; raise `PlantError` naming the offending one."""
        K = _finite("K", self.K)
        tau = _finite("tau", self.tau)
        delay = _finite("delay", self.delay)
        v_max = _finite("v_max", self.v_max)
        d_pos = _finite("d_pos", self.d_pos)
        d_neg = _finite("d_neg", self.d_neg)
        g_min = _finite("gamma_min", self.gamma_min)
        g_max = _finite("gamma_max", self.gamma_max)
        sigma = _finite("noise_sigma", self.noise_sigma)
        Ts = _finite("Ts", self.Ts)
        if K <= 0.0:
            raise PlantError(f"K must be > 0, got {K}")
        if self.K_neg is not None and not _finite("K_neg", self.K_neg) > 0.0:
            raise PlantError(f"K_neg must be > 0, got {self.K_neg}")
        if tau <= 0.0:
            raise PlantError(f"tau must be > 0, got {tau}")
        if Ts <= 0.0:
            raise PlantError(f"Ts must be > 0, got {Ts}")
        if tau < 1e-6 * Ts:
            raise PlantError(f"tau={tau} is below 1e-6*Ts; the lag is numerically meaningless")
        if delay < 0.0:
            raise PlantError(f"delay must be >= 0, got {delay}")
        if v_max <= 0.0:
            raise PlantError(f"v_max must be > 0, got {v_max}")
        for name, d in (("d_pos", d_pos), ("d_neg", d_neg)):
            if not 0.0 <= d < v_max:
                raise PlantError(f"{name} must be in [0, v_max={v_max}), got {d}")
        for name, stop, start in (("d_stop_pos", self.d_stop_pos, d_pos),
                                  ("d_stop_neg", self.d_stop_neg, d_neg)):
            if stop is None:
                continue
            stop = _finite(name, stop)
            if not 0.0 <= stop <= start:
                raise PlantError(
                    f"{name} must be in [0, {start}] (the start threshold), got {stop}")
        if not g_min < g_max:
            raise PlantError(f"gamma_min={g_min} must be < gamma_max={g_max}")
        if sigma < 0.0:
            raise PlantError(f"noise_sigma must be >= 0, got {sigma}")
        noise_seed(self.seed, PlantError)

    @property
    def neg_gain_ratio(self) -> float:
        """``K_neg / K``: the factor the negative side's useful actuation is scaled by."""
        return 1.0 if self.K_neg is None else float(self.K_neg) / float(self.K)

    @property
    def stop_pos(self) -> float:
        """Effective positive stop threshold (``d_pos`` without hysteresis)."""
        return float(self.d_pos if self.d_stop_pos is None else self.d_stop_pos)

    @property
    def stop_neg(self) -> float:
        """Effective negative stop threshold (``d_neg`` without hysteresis)."""
        return float(self.d_neg if self.d_stop_neg is None else self.d_stop_neg)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "PlantConfig":
        """Build a config from a mapping (e.g. parsed YAML); unknown keys are rejected."""
        return cls(**fields_from_mapping(cls, data, PlantError, "plant config", as_is=("seed",),
                                         optional=("d_stop_pos", "d_stop_neg", "K_neg")))

    def to_dict(self) -> dict[str, Any]:
        """Return the fields as a plain dict (round-trips through `from_dict`)."""
        return dataclasses.asdict(self)


def zoh_delay_matrices(K: float, tau: float, Ts: float, delay: float = 0.0):
    """Discretise ``K e^{-theta s} / (s (tau s + 1))`` exactly under a zero-order hold.

    With ``x = [angle, rate]``, ``A = [[0, 1], [0, -1/tau]]``, ``B = [0, K/tau]`` and the delay
    split as ``theta = (m + f) Ts`` (integer ``m``, ``0 <= f < 1``), the input over one sample is
    ``u[k-m-1]`` for the first ``f Ts`` and ``u[k-m]`` for the remaining ``(1-f) Ts``, so

    .. math::

        x[k+1] = \\Phi x[k] + \\Gamma_0 u[k-m] + \\Gamma_1 u[k-m-1],

        \\Phi = e^{A T_s},\\quad
        \\Gamma_0 = \\int_0^{(1-f)T_s} e^{A s}\\,ds\\,B,\\quad
        \\Gamma_1 = e^{A (1-f) T_s} \\int_0^{f T_s} e^{A s}\\,ds\\,B.

    Each integral comes from ``expm`` of the augmented matrix ``[[A, B], [0, 0]] h``.

    Parameters
    ----------
    K, tau, Ts : float
        Gain, lag time constant [s] and sample time [s], all > 0.
    delay : float
        Transport delay [s], >= 0.

    Returns
    -------
    Phi : ndarray, shape (2, 2)
    Gamma0, Gamma1 : ndarray, shape (2,)
    m : int
        Whole-sample part of the delay.
    f : float
        Fractional part of the delay in samples.
    """
    for name, value in (("K", K), ("tau", tau), ("Ts", Ts)):
        if _finite(name, value) <= 0.0:
            raise PlantError(f"{name} must be > 0, got {value}")
    if _finite("delay", delay) < 0.0:
        raise PlantError(f"delay must be >= 0, got {delay}")
    q = delay / Ts
    if abs(q - round(q)) < 1e-9:
        # 0.17 / 0.01 is 17.000000000000004 in floating point: treat it as 17 whole samples.
        m, f = int(round(q)), 0.0
    else:
        m = int(math.floor(q))
        f = q - m
    A = np.array([[0.0, 1.0], [0.0, -1.0 / tau]])
    B = np.array([0.0, K / tau])

    def phi_gamma(h: float):
        M = np.zeros((3, 3))
        M[:2, :2] = A * h
        M[:2, 2] = B * h
        E = expm(M)
        return E[:2, :2], E[:2, 2]

    Phi, _ = phi_gamma(Ts)
    Phi_late, Gamma0 = phi_gamma((1.0 - f) * Ts)
    if f > 0.0:
        _, Gamma_early = phi_gamma(f * Ts)
        Gamma1 = Phi_late @ Gamma_early
    else:
        Gamma1 = np.zeros(2)
    return Phi, Gamma0, Gamma1, m, f


def zoh_coefficients(config: PlantConfig, matrices=None) -> tuple:
    """The coefficients of `kernels.zoh_step` for a plant (`zoh_delay_matrices`, then the stops).

    ``matrices`` is ``(Phi, Gamma0, Gamma1)`` where the caller has them already.
    """
    if matrices is None:
        matrices = zoh_delay_matrices(config.K, config.tau, config.Ts, config.delay)[:3]
    Phi, Gamma0, Gamma1 = matrices
    return (tuple(float(v) for v in Phi.ravel()) + tuple(float(v) for v in Gamma0)
            + tuple(float(v) for v in Gamma1)
            + (float(config.gamma_min), float(config.gamma_max)))


def valve_band(config: PlantConfig) -> tuple:
    """``(d_pos, d_neg, s_pos, s_neg, gain_pos, gain_neg)`` of `kernels.valve` for a plant."""
    v_max = float(config.v_max)
    s_pos, s_neg = float(config.stop_pos), float(config.stop_neg)
    return (float(config.d_pos), float(config.d_neg), s_pos, s_neg, v_max - s_pos,
            (v_max - s_neg) / config.neg_gain_ratio)


class SteeringPlant:
    """Simulate a synthetic steering plant sample by sample.

    Deadband (+ hysteresis) -> delay -> ``K/(s(tau s+1))`` exactly discretised under ZOH
    (`zoh_delay_matrices`) -> mechanical stops -> white measurement noise.

    Deadband and hysteresis. ``u_valve`` is clipped to ``[-v_max, v_max]``. On the positive side
    the valve opens once ``u > d_pos`` (start threshold) and stays open while
    ``u > d_stop_pos`` (stop threshold, ``<= d_pos``); the negative side mirrors this with
    ``d_neg``/``d_stop_neg``. While open the useful actuation is

    .. math::

        u_{LTI} = \\frac{u - d_{stop,pos}}{V_{max} - d_{stop,pos}}\\ (u > 0),\\qquad
        u_{LTI} = r \\frac{u + d_{stop,neg}}{V_{max} - d_{stop,neg}}\\ (u < 0),

    with ``r = K_neg / K``, and 0 while closed (`kernels.valve`). This is continuous at the stop
    threshold, so at the start current the actuation jumps from 0 to
    ``(d_start - d_stop)/(v_max - d_stop)``: the start bump of thesis Figure 4.8, and motion
    continues down to the lower stop current. Without hysteresis (``d_stop = d_start``) it is
    exactly the deadband model (3.3).

    Mechanical stops. After each sample update the angle is checked against
    ``[gamma_min, gamma_max]``; a state beyond a stop is clamped to it and its rate set to 0
    (inelastic stop, resolved at the sample instants). The plant leaves the stop as soon as the
    input drives it away.

    Noise. A ``numpy.random.Generator(PCG64(seed))`` draws one standard normal per measurement, in
    call order (`measure` and `step` alike), also when ``noise_sigma = 0``; so the n-th
    measurement after a reset always uses the n-th draw and a given seed gives the same noise
    sequence, scaled by ``noise_sigma``, whatever the input.

    Parameters
    ----------
    config : PlantConfig
    angle0 : float
        Initial articulation angle [rad], inside the stops; the rate starts at 0 and the delay
        line holds zeros (plant at rest).
    """

    def __init__(self, config: PlantConfig, angle0: float = 0.0) -> None:
        if not isinstance(config, PlantConfig):
            raise PlantError(f"config must be a PlantConfig, got {type(config).__name__}")
        self.config = config
        Phi, Gamma0, Gamma1, m, f = zoh_delay_matrices(config.K, config.tau, config.Ts,
                                                       config.delay)
        self.Phi, self.Gamma0, self.Gamma1 = Phi, Gamma0, Gamma1
        self.delay_samples, self.delay_fraction = m, f
        # plain floats: the per-sample update is scalar arithmetic, far cheaper than tiny numpy ops
        self._zoh = zoh_coefficients(config, (Phi, Gamma0, Gamma1))
        self._v_max = float(config.v_max)
        self._band = valve_band(config)
        self._g_min, self._g_max = float(config.gamma_min), float(config.gamma_max)
        self._sigma = float(config.noise_sigma)
        self.reset(angle0)

    def reset(self, angle0: float = 0.0, seed: int | None = None) -> None:
        """Return to rest at `angle0` and restart the noise stream (config seed unless `seed`)."""
        angle0 = _finite("angle0", angle0)
        if not self._g_min <= angle0 <= self._g_max:
            raise PlantError(
                f"angle0={angle0} outside the mechanical stops [{self._g_min}, {self._g_max}]")
        if seed is None:
            seed = self.config.seed
        noise_seed(seed, PlantError)
        self._x1, self._x2 = angle0, 0.0
        self._open_pos = self._open_neg = False
        self._u_lti = 0.0
        # hist[j] = u_LTI[k-j]; index m and m+1 feed the current sample.
        self._hist = deque([0.0] * (self.delay_samples + 2), maxlen=self.delay_samples + 2)
        self._rng = Generator(PCG64(int(seed)))

    @property
    def angle(self) -> float:
        """True (noise-free) articulation angle [rad]."""
        return self._x1

    @property
    def rate(self) -> float:
        """True articulation rate [rad/s]."""
        return self._x2

    @property
    def u_lti(self) -> float:
        """Useful actuation produced by the last `step` input (before the delay)."""
        return self._u_lti

    @property
    def valve_open(self) -> tuple[bool, bool]:
        """Hysteresis state ``(open_positive, open_negative)`` after the last `step`."""
        return self._open_pos, self._open_neg

    def _advance(self, u_valve: float) -> None:
        self._u_lti, self._open_pos, self._open_neg = valve(
            u_valve, self._v_max, *self._band, self._open_pos, self._open_neg)
        hist = self._hist
        hist.appendleft(self._u_lti)
        m = self.delay_samples
        self._x1, self._x2 = zoh_step(self._zoh, self._x1, self._x2, hist[m], hist[m + 1])

    def measure(self) -> float:
        """Return a noisy measurement of the current angle (consumes one noise draw)."""
        return self._x1 + self._sigma * float(self._rng.standard_normal())

    def step(self, u_valve: float) -> float:
        """Hold `u_valve` for one sample (ZOH), advance, and return the noisy new angle.

        Parameters
        ----------
        u_valve : float
            Valve command in valve units; clipped to ``[-v_max, v_max]``.

        Returns
        -------
        float
            Measured angle at the next sample instant [rad].
        """
        u_valve = _finite("u_valve", u_valve)
        self._advance(u_valve)
        return self.measure()

    def simulate(self, u_valve) -> np.ndarray:
        """Run the plant open loop over an input sequence.

        ``y[k]`` is the measurement taken after applying ``u_valve[k]``; the result equals
        calling `step` in a loop (the plant state carries over between calls).

        Parameters
        ----------
        u_valve : array_like, shape (N,)

        Returns
        -------
        ndarray, shape (N,)
        """
        u = np.asarray(u_valve, dtype=float)
        if u.ndim != 1:
            raise PlantError(f"u_valve must be 1-D, got shape {u.shape}")
        if not np.all(np.isfinite(u)):
            raise PlantError("u_valve contains NaN or inf")
        x = np.empty(u.size)
        for k, uk in enumerate(u.tolist()):
            self._advance(uk)
            x[k] = self._x1
        # One batch draw gives the same numbers as one draw per step (PCG64 stream order).
        return x + self._sigma * self._rng.standard_normal(u.size)
