"""Closed-loop simulation of the error-based ADRC on the synthetic steering plant.

The loop is the one of thesis Figures 3.1 and 3.3 with the delay of Chapter 4 inside the plant::

    r(k) --> ErrorAdrc --u_comp--> compensator (3.5) --u_valve--> SteeringPlant --y(k+1)-->
                ^                                                                  |
                +------------------------------ y(k) <-----------------------------+

:func:`simulate_closed_loop` runs one controller against one :class:`SteeringPlant`;
:func:`batch_closed_loop` runs M candidate tunings, each on its own copy of the plant (sharing
one noise realisation), for tuning sweeps (thesis Section 3.5.2.3), in the compiled loop of
`kernels`. Both run the per-sample equations of `kernels`, so a batch column equals the scalar
run bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from numbers import Integral
from typing import Any, Callable, Mapping, Optional, Sequence

import numpy as np
from numpy.random import PCG64, Generator

from . import kernels
from .adrc import ErrorAdrc, batch_coefficients, params_from_arrays
from .checks import noise_seed, real_number
from .deadband import PRACTICAL_G, inverse_band
from .metrics import half_period_windows, hfr, hfr_cutoff, hfr_of_rows, nrmse
from .plant import PlantConfig, valve_band, zoh_coefficients, zoh_delay_matrices

__all__ = [
    'SATURATION_TOLERANCE',
    'SimulationError',
    'Tunings',
    'ClosedLoopResult',
    'saturation_fraction',
    'simulate_closed_loop',
    'batch_closed_loop',
]

SATURATION_TOLERANCE = 0.999
"""A command counts as saturated when ``|u_comp| >= SATURATION_TOLERANCE * |limit|``."""

class SimulationError(ValueError):
    """Invalid closed-loop simulation input."""


def _reference(reference) -> np.ndarray:
    try:
        r = np.asarray(reference, dtype=float)
    except (TypeError, ValueError):
        raise SimulationError('reference must be a numeric array') from None
    if r.ndim != 1:
        raise SimulationError(f'reference must be 1-D, got shape {r.shape}')
    if r.size < 2:
        raise SimulationError(f'reference needs at least 2 samples, got {r.size}')
    if not np.all(np.isfinite(r)):
        bad = int(np.flatnonzero(~np.isfinite(r))[0])
        raise SimulationError(f'reference contains NaN or inf (first at index {bad})')
    return r


def _same_ts(name: str, value: float, Ts: float) -> None:
    if not math.isclose(value, Ts, rel_tol=1e-12, abs_tol=0.0):
        raise SimulationError(f'{name} Ts = {value!r} differs from the simulation Ts = {Ts!r}')


def saturation_fraction(u, u_min: float = -1.0, u_max: float = 1.0) -> np.ndarray | float:
    """Return the fraction of samples at a command limit.

    A sample counts when :math:`u \\ge u_{max} - 0.001|u_{max}|` or
    :math:`u \\le u_{min} + 0.001|u_{min}|` (``|u| >= 0.999`` for the limits +-1).

    Parameters
    ----------
    u : array_like, shape (N,) or (N, M)
        Controller output; a 2-D input is scored column by column.
    u_min, u_max : float or array_like, shape (M,)
        Command limits; an infinite limit is never reached.

    Returns
    -------
    float or ndarray, shape (M,)
    """
    u = np.asarray(u, dtype=float)
    if u.ndim not in (1, 2) or u.shape[0] == 0:
        raise SimulationError(f'u must be a non-empty 1-D or 2-D array, got shape {u.shape}')
    bottom, top = _saturation_bounds(u_min, u_max)
    at = (u >= top) | (u <= bottom)
    frac = np.mean(at, axis=0)
    return float(frac) if u.ndim == 1 else frac


def _saturation_bounds(u_min, u_max):
    """(bottom, top): a command at or beyond either counts as at the limit."""
    lo = np.asarray(u_min, dtype=float)
    hi = np.asarray(u_max, dtype=float)
    tol = 1.0 - SATURATION_TOLERANCE
    with np.errstate(invalid='ignore'):        # an infinite limit gives inf - inf
        top = np.where(np.isfinite(hi), hi - tol * np.abs(hi), np.inf)
        bottom = np.where(np.isfinite(lo), lo + tol * np.abs(lo), -np.inf)
    return bottom, top


@dataclass(frozen=True, eq=False)
class ClosedLoopResult:
    """Signals of one closed-loop run, all of shape (N,).

    Attributes
    ----------
    t : ndarray
        Sample times ``k Ts`` [s].
    r : ndarray
        Reference [rad].
    y : ndarray
        Measured (noisy) angle fed to the controller at sample k [rad].
    angle : ndarray
        True angle at sample k [rad].
    u_comp : ndarray
        Controller output :math:`u_{lim}(k)` (normalised command, before the compensator).
    u_valve : ndarray
        Valve command after the compensator, in the plant's valve units.
    Ts : float
        Sample time [s].
    u_min, u_max : float
        Controller command limits, for the saturation fraction.
    """

    t: np.ndarray
    r: np.ndarray
    y: np.ndarray
    angle: np.ndarray
    u_comp: np.ndarray
    u_valve: np.ndarray
    Ts: float = 0.01
    u_min: float = -1.0
    u_max: float = 1.0

    def metrics(self, f_ref_max: float = 0.3) -> dict:
        """Score the run with the thesis metrics.

        ``nrmse`` is (3.11) of the true angle against the reference (the sensor noise is not
        tracking error), ``hfr`` is (3.12) of ``u_comp`` with :math:`f_c = 2 f_{ref,max}`, and
        ``saturation_fraction`` the share of samples with ``u_comp`` at a limit
        (:func:`saturation_fraction`).

        Parameters
        ----------
        f_ref_max : float
            Highest reference frequency [Hz] (0.3 for the thesis sweep).

        Returns
        -------
        dict
            ``{'nrmse': float, 'hfr': float, 'saturation_fraction': float}``.
        """
        return {
            'nrmse': nrmse(self.t, self.r, self.angle),
            'hfr': hfr(self.u_comp, self.Ts, hfr_cutoff(f_ref_max)),
            'saturation_fraction': saturation_fraction(self.u_comp, self.u_min, self.u_max),
        }


_PLANT_INTERFACE = ("config", "measure", "step", "angle")
"""What `simulate_closed_loop` needs of a plant."""


def simulate_closed_loop(plant, controller: ErrorAdrc, reference, *,
                         compensator: Optional[Callable[[float], float]] = None,
                         Ts: float = 0.01) -> ClosedLoopResult:
    """Run the controller against the plant over a sampled reference.

    Per sample k, starting from the plant's current state:

    .. math::

        y(k) &= \\text{plant.measure() for k = 0, else the output of the last step} \\\\
        u_{comp}(k) &= \\text{controller.step}(r(k), y(k)) \\\\
        u_{valve}(k) &= \\text{compensator}(u_{comp}(k)) \\\\
        y(k+1) &= \\text{plant.step}(u_{valve}(k))

    The plant is stepped N-1 times for N reference samples (the last command has no further
    measurement to act on). Neither the plant nor the controller is reset: pass fresh objects.

    Parameters
    ----------
    plant : SteeringPlant or a plant like it
        Plant, in the state the run starts from: anything with the simulated-plant interface
        of `SteeringPlant` (``config.Ts``, ``config.v_max``, ``measure()``, ``step(u)``, the
        true ``angle``), e.g. the multibody vehicle.
    controller : ErrorAdrc
        Controller, in the state the run starts from.
    reference : array_like, shape (N,)
        Reference r(k), N >= 2.
    compensator : callable, optional
        ``u_comp -> u_valve`` in the plant's valve units, e.g.
        ``Deadband.symmetric(d, v_max).practical_inverse``. Default: ``u_valve = V_max u_comp``
        (no deadband compensation).
    Ts : float
        Sample time [s]; must equal the plant's and the controller's.

    Returns
    -------
    ClosedLoopResult

    Raises
    ------
    SimulationError
        On a bad reference, wrong argument types, mismatched sample times or a compensator that
        returns a non-finite value.
    """
    if not all(hasattr(plant, name) for name in _PLANT_INTERFACE):
        raise SimulationError(f'plant must have {", ".join(_PLANT_INTERFACE)} (a simulated '
                              f'plant such as SteeringPlant), got {type(plant).__name__}')
    if not isinstance(controller, ErrorAdrc):
        raise SimulationError(f'controller must be an ErrorAdrc, got {type(controller).__name__}')
    if compensator is not None and not callable(compensator):
        raise SimulationError(f'compensator must be callable, got {compensator!r}')
    r = _reference(reference)
    Ts = real_number("Ts", Ts, SimulationError, lo=0.0, lo_open=True)
    _same_ts('plant', plant.config.Ts, Ts)
    _same_ts('controller', controller.params.Ts, Ts)
    v_max = float(plant.config.v_max)
    n = r.size
    y = np.empty(n)
    angle = np.empty(n)
    u_comp = np.empty(n)
    u_valve = np.empty(n)
    rl = r.tolist()
    yk = plant.measure()
    for k in range(n):
        y[k] = yk
        angle[k] = plant.angle
        uk = controller.step(rl[k], yk)
        uv = v_max * uk if compensator is None else compensator(uk)
        try:
            uv = float(uv)
        except (TypeError, ValueError):
            raise SimulationError(f'compensator returned {uv!r}, not a number') from None
        if not math.isfinite(uv):
            raise SimulationError(f'compensator returned {uv} for u_comp = {uk}')
        u_comp[k] = uk
        u_valve[k] = uv
        if k < n - 1:
            yk = plant.step(uv)
    p = controller.params
    return ClosedLoopResult(t=np.arange(n) * Ts, r=r, y=y, angle=angle, u_comp=u_comp,
                            u_valve=u_valve, Ts=Ts, u_min=p.u_min, u_max=p.u_max)


# --------------------------------------------------------------------------
# batch
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class Tunings:
    """Candidate tunings of :func:`batch_closed_loop`: arrays (or scalars), one column each.

    Column m runs ``ErrorAdrc(AdrcParams(order[m], b0[m], omega_cl[m], k_eso[m], Ts,
    half_gain[m], u_min[m], u_max[m], input_delay[m]))`` and, when `d_hat` is given, the
    deadband compensator ``Deadband(d_hat[m], d_hat_neg[m], V_max).practical_inverse(., g[m])``
    after ``direction_gain(., scale_pos[m], scale_neg[m])``; with stop half-widths
    (`d_stop`/`d_stop_neg`, default the start ones when either is given) the
    ``HysteresisInverse`` instead. `controller_config.tunings_of` gives the column of the
    controller node's parameters (the compensator the vehicle runs).

    Attributes
    ----------
    order : int or array_like
        1 or 2; mixed orders run as separate groups.
    b0, omega_cl, k_eso : float or array_like
    half_gain : bool or array_like
    input_delay : int or array_like
        ESO input delay [samples].
    u_min, u_max : float or array_like
        Command limits.
    d_hat, d_hat_neg : float or array_like, optional
        Start half-widths of the compensator in valve units (none: no compensator; `d_hat_neg`
        defaults to `d_hat`).
    d_stop, d_stop_neg : float or array_like, optional
        Stop half-widths (the direction-aware inverse).
    g : float or array_like, optional
        Window of (3.5) (default `deadband.PRACTICAL_G`).
    scale_pos, scale_neg : float or array_like
        `deadband.direction_gain` before the inverse.
    """

    order: Any
    b0: Any
    omega_cl: Any
    k_eso: Any
    half_gain: Any = True
    input_delay: Any = 0
    u_min: Any = -1.0
    u_max: Any = 1.0
    d_hat: Any = None
    d_hat_neg: Any = None
    d_stop: Any = None
    d_stop_neg: Any = None
    g: Any = None
    scale_pos: Any = 1.0
    scale_neg: Any = 1.0


_TUNING_FIELDS = tuple(f.name for f in dataclasses.fields(Tunings))
_REQUIRED_FIELDS = tuple(f.name for f in dataclasses.fields(Tunings)
                         if f.default is dataclasses.MISSING)
_DEADBAND_KEYS = ('d_hat', 'd_hat_neg', 'd_stop', 'd_stop_neg')


def _as_tunings(tunings) -> Tunings:
    """`tunings` as a `Tunings` (a mapping holds its fields by name)."""
    if isinstance(tunings, Tunings):
        return tunings
    if not isinstance(tunings, Mapping):
        raise SimulationError(f'tunings must be a Tunings or a mapping of its fields, got '
                              f'{type(tunings).__name__}')
    unknown = sorted(set(tunings) - set(_TUNING_FIELDS))
    if unknown:
        raise SimulationError(f'unknown tuning keys {unknown}; valid keys are '
                              f'{list(_TUNING_FIELDS)}')
    for key in _REQUIRED_FIELDS:
        if key not in tunings:
            raise SimulationError(f'tunings is missing the required key {key!r}')
    return Tunings(**tunings)


def _tuning_arrays(tunings, columns: Optional[int] = None) -> dict:
    """Validate `tunings` and broadcast them to a common length (to `columns` if given)."""
    t = _as_tunings(tunings)
    compensate = t.d_hat is not None
    if not compensate:
        given = [key for key in ('d_hat_neg', 'd_stop', 'd_stop_neg', 'g')
                 if getattr(t, key) is not None]
        given += [key for key in ('scale_pos', 'scale_neg')
                  if np.any(np.asarray(getattr(t, key)) != 1.0)]
        if given:
            raise SimulationError(f"tunings has {given[0]!r} but no 'd_hat': {given[0]} belongs "
                                  "to the compensator")
    raw = {
        'order': np.asarray(t.order),
        'b0': np.asarray(t.b0, dtype=float),
        'omega_cl': np.asarray(t.omega_cl, dtype=float),
        'k_eso': np.asarray(t.k_eso, dtype=float),
        'half_gain': np.asarray(t.half_gain),
        'input_delay': np.asarray(t.input_delay),
        'u_min': np.asarray(t.u_min, dtype=float),
        'u_max': np.asarray(t.u_max, dtype=float),
    }
    hysteresis = compensate and (t.d_stop is not None or t.d_stop_neg is not None)
    if compensate:
        raw['d_hat'] = np.asarray(t.d_hat, dtype=float)
        raw['d_hat_neg'] = np.asarray(t.d_hat if t.d_hat_neg is None else t.d_hat_neg,
                                      dtype=float)
        raw['g'] = np.asarray(PRACTICAL_G if t.g is None else t.g, dtype=float)
        raw['scale_pos'] = np.asarray(t.scale_pos, dtype=float)
        raw['scale_neg'] = np.asarray(t.scale_neg, dtype=float)
    if hysteresis:
        raw['d_stop'] = np.asarray(raw['d_hat'] if t.d_stop is None else t.d_stop, dtype=float)
        raw['d_stop_neg'] = np.asarray(raw['d_hat_neg'] if t.d_stop_neg is None
                                       else t.d_stop_neg, dtype=float)
    for key, a in raw.items():
        if a.ndim > 1:
            raise SimulationError(f'tuning {key!r} must be a scalar or 1-D, got shape {a.shape}')
    try:
        arrays = np.broadcast_arrays(*[np.atleast_1d(a) for a in raw.values()])
    except ValueError as exc:
        raise SimulationError(f'tuning arrays do not broadcast to a common length: {exc}') from None
    if columns is not None and arrays[0].size != columns:
        if arrays[0].size != 1:
            raise SimulationError(f'{columns} plants for {arrays[0].size} tunings: give one '
                                  'plant, or one per tuning')
        arrays = [np.repeat(a, columns) for a in arrays]
    out = dict(zip(raw.keys(), [np.array(a) for a in arrays]))
    order = out['order']
    if not (np.issubdtype(order.dtype, np.integer) or np.issubdtype(order.dtype, np.floating)):
        raise SimulationError(f'order must be integer, got dtype {order.dtype}')
    if not np.all(np.isfinite(order)) or np.any(order != np.round(order)):
        raise SimulationError('order must hold whole numbers')
    out['order'] = order.astype(int)
    if out['half_gain'].dtype != np.bool_:
        raise SimulationError(f'half_gain must be boolean, got dtype {out["half_gain"].dtype}')
    dl = out['input_delay']
    if not np.issubdtype(dl.dtype, np.integer):
        raise SimulationError(f'input_delay must be integer samples, got dtype {dl.dtype}')
    for key in ('b0', 'omega_cl', 'k_eso', 'g', 'scale_pos', 'scale_neg') + _DEADBAND_KEYS:
        if key in out and not np.all(np.isfinite(out[key])):
            raise SimulationError(f'tuning {key!r} contains NaN or inf')
    for key in ('scale_pos', 'scale_neg'):
        if key in out and np.any(out[key] <= 0.0):
            raise SimulationError(f'tuning {key!r} must be > 0')
    if hysteresis and (np.any(out['d_stop'] > out['d_hat'])
                       or np.any(out['d_stop_neg'] > out['d_hat_neg'])):
        raise SimulationError('stop half-widths d_stop/d_stop_neg must not exceed the start '
                              'half-widths d_hat/d_hat_neg')
    out['compensate'] = compensate
    out['hysteresis'] = hysteresis
    return out


def _windows_arrays(t: np.ndarray, r: np.ndarray):
    """Half-period windows of the reference for the online NRMSE (3.10)."""
    windows = half_period_windows(t, r)
    if not windows:
        raise SimulationError('reference has no complete half-period (needs two zero crossings)')
    return windows


def _plant_columns(configs) -> dict:
    """Each column's plant as the arrays of `kernels.run_columns` (a search runs thousands of
    columns on a few plants: each distinct plant is discretised once)."""
    distinct = {}
    for c in configs:
        if c not in distinct:
            matrices = zoh_delay_matrices(c.K, c.tau, c.Ts, c.delay)
            distinct[c] = (zoh_coefficients(c, matrices[:3]), valve_band(c), matrices[3])
    rows = [distinct[c] for c in configs]
    return {'zoh': np.array([row[0] for row in rows]),
            'valve_band': np.array([row[1] for row in rows]),
            'p_delay': np.array([row[2] for row in rows], dtype=np.int64),
            'v_max': float(configs[0].v_max)}


def _compensator_columns(tun: dict, idx: np.ndarray, v_max: float) -> dict:
    """The deadband compensator of the tunings `idx` as the arrays of `kernels.run_columns`:
    none, eq. (3.5), or ``HysteresisInverse`` when stop half-widths are given; each after
    ``direction_gain`` when a direction scale differs from 1."""
    M = idx.size
    if not tun['compensate']:
        zeros = np.zeros((M, 4))
        return {'mode': kernels.NONE, 'scaled': False, 'scale_pos': np.ones(M),
                'scale_neg': np.ones(M), 'g': np.ones(M), 'start': zeros, 'stop': zeros}
    g = tun['g'][idx]
    start = np.column_stack(inverse_band(tun['d_hat'][idx], tun['d_hat_neg'][idx], g, v_max))
    stop = start
    if tun['hysteresis']:
        stop = np.column_stack(inverse_band(tun['d_stop'][idx], tun['d_stop_neg'][idx], g, v_max))
    scale_pos, scale_neg = tun['scale_pos'][idx], tun['scale_neg'][idx]
    return {'mode': kernels.HYSTERESIS if tun['hysteresis'] else kernels.INVERSE,
            'scaled': bool(np.any(scale_pos != 1.0) or np.any(scale_neg != 1.0)),
            'scale_pos': np.ascontiguousarray(scale_pos),
            'scale_neg': np.ascontiguousarray(scale_neg),
            'g': np.ascontiguousarray(g), 'start': start, 'stop': stop}


def _run_group(configs, tun: dict, idx: np.ndarray, r: np.ndarray, draws: np.ndarray,
               draw_of: np.ndarray, windows, f_c: float, keep_signals: bool, with_hfr: bool,
               stop_count: int):
    """Simulate the tunings ``idx`` (one order) and return their metrics (and signals).

    ``configs`` holds each column's plant; ``draws`` (S, n) the noise realisations and
    ``draw_of`` (M_total,) the one each column uses; a column stops once `stop_count` of its
    samples are at the command limit (NRMSE inf, saturation ``stop_count / n``). Each column
    runs to its end in `kernels.run_columns`; u_comp is stored only where the HFR or the signals
    need it (else memory is O(columns)).
    """
    cfgs = [configs[i] for i in idx]
    Ts = float(cfgs[0].Ts)
    params = params_from_arrays(
        int(tun['order'][idx[0]]), tun['b0'][idx], tun['omega_cl'][idx], tun['k_eso'][idx],
        Ts, tun['half_gain'][idx], tun['u_min'][idx], tun['u_max'][idx], tun['input_delay'][idx])
    plant = _plant_columns(cfgs)
    n, M = r.size, idx.size
    w_start, w_end, span, peaks = _nrmse_windows(windows, r, Ts)
    is_start = np.zeros(n, dtype=np.bool_)
    is_start[w_start] = True
    end_window = np.full(n, -1, dtype=np.int64)
    end_window[w_end] = np.arange(w_end.size)
    u_min = np.array([p.u_min for p in params])
    u_max = np.array([p.u_max for p in params])
    bottom, top = _saturation_bounds(u_min, u_max)
    keep_u = keep_signals or with_hfr
    U = np.empty((M, n) if keep_u else (0, 0))
    sig = {name: np.empty((M, n) if keep_signals else (0, 0))
           for name in ('y', 'angle', 'u_valve')}
    nrmse_ = np.empty(M)
    saturated = np.zeros(M, dtype=np.int64)
    kernels.run_columns(
        r=np.ascontiguousarray(r), noise=np.ascontiguousarray(draws),
        noise_row=np.ascontiguousarray(draw_of[idx], dtype=np.int64),
        sigma=np.array([float(c.noise_sigma) for c in cfgs]), order=params[0].order,
        eso=batch_coefficients(params),
        c_delay=np.array([p.input_delay for p in params], dtype=np.int64),
        sat_top=top, sat_bottom=bottom, **_compensator_columns(tun, idx, plant['v_max']),
        **plant, is_start=is_start, end_window=end_window, span=span, peaks=peaks, dt=Ts,
        stop_count=int(stop_count), nrmse=nrmse_, saturated=saturated,
        U=U, Y=sig['y'], ANGLE=sig['angle'], UV=sig['u_valve'])
    out = {'nrmse': nrmse_, 'saturation': saturated / n}
    if with_hfr:
        out['hfr'] = _batch_hfr(U.T, Ts, f_c)
    if keep_signals:
        out['u_comp'] = U.T
        out.update({name: a.T for name, a in sig.items()})
    return out


def _nrmse_windows(windows, r: np.ndarray, dt: float):
    """Start and end sample, span [s] and peak |r| of each half-period window of (3.10)."""
    w_start = np.array([w[0] for w in windows])
    w_end = np.array([w[1] for w in windows])
    span = (w_end - w_start) * dt
    peaks = np.array([float(np.max(np.abs(r[a:b + 1]))) for a, b in windows])
    return w_start, w_end, span, peaks


def _batch_hfr(U: np.ndarray, Ts: float, f_c: float, cols: int = 256) -> np.ndarray:
    """Column-wise (3.12) of ``U`` (n, M), `cols` columns at a time (bounds the spectra)."""
    M = U.shape[1]
    out = np.empty(M)
    for a in range(0, M, cols):
        # one contiguous row per column, whatever the layout of U
        out[a:a + cols] = hfr_of_rows(np.ascontiguousarray(U[:, a:a + cols].T), Ts, f_c)
    return out


def _least_count(fraction: float, n: int) -> int:
    """The least sample count c with ``c / n >= fraction`` (in floating point)."""
    c = max(1, math.ceil(fraction * n))
    while c > 1 and (c - 1) / n >= fraction:
        c -= 1
    while c / n < fraction:
        c += 1
    return c


def _plant_list(plant_config) -> Optional[list]:
    """Return the plants of a per-column batch, or None for one `PlantConfig` shared by all."""
    if isinstance(plant_config, PlantConfig):
        return None
    if isinstance(plant_config, (str, bytes, Mapping)) or not isinstance(plant_config, Sequence):
        raise SimulationError(f'plant_config must be a PlantConfig or a sequence of them, got '
                              f'{type(plant_config).__name__}')
    configs = list(plant_config)
    bad = [type(c).__name__ for c in configs if not isinstance(c, PlantConfig)]
    if not configs or bad:
        raise SimulationError(f'plant_config must hold PlantConfig instances, got {bad or "none"}')
    for c in configs[1:]:
        if c.Ts != configs[0].Ts or c.v_max != configs[0].v_max:
            raise SimulationError('all plants of a batch must share Ts and v_max, got '
                                  f'Ts {c.Ts} / {configs[0].Ts}, v_max {c.v_max} / '
                                  f'{configs[0].v_max}')
    return configs


def batch_closed_loop(plant_config, tunings, reference, *,
                      seed: Optional[int] = None, f_ref_max: float = 0.3,
                      chunk: int = 2000, return_signals: bool = False, hfr: bool = True,
                      stop_saturated: Optional[float] = None) -> dict:
    """Simulate M candidate tunings on copies of one plant (or on M plants).

    Each column m is the loop of :func:`simulate_closed_loop` with the controller and the
    compensator of column m of `tunings` (`Tunings`) and a fresh ``SteeringPlant(plant_config
    with seed)``; the signals agree with those scalar runs bit for bit. The metrics are those
    of :meth:`ClosedLoopResult.metrics`, computed on the whole batch at once (NRMSE accumulated
    online per half-period window, so only the command history is stored; agreement with
    :func:`metrics.nrmse` is to rounding).

    Parameters
    ----------
    plant_config : PlantConfig or sequence of PlantConfig
        The plant every tuning runs on, or one plant per tuning (a single tuning is then run on
        each); its ``Ts`` is the simulation sample time, and all plants share ``Ts`` and
        ``v_max``.
    tunings : Tunings or mapping
        The candidates (a mapping holds the fields of `Tunings` by name), broadcast to a common
        length M.
    reference : array_like, shape (N,)
        Reference sampled every Ts.
    seed : int, optional
        Noise seed shared by all columns; default each plant's own ``seed`` (columns on plants
        with the same seed share the realisation).
    f_ref_max : float
        Highest reference frequency [Hz] for the HFR cutoff.
    chunk : int
        Largest number of tunings simulated at once (bounds memory: the command history takes
        ``8 N chunk`` bytes).
    return_signals : bool
        Also return ``y``, ``angle``, ``u_comp``, ``u_valve`` of shape (N, M) (for small M).
    hfr : bool
        Also compute the HFR (3.12). Its spectrum needs the whole command history of every
        column; without it the loop stores no signal at all (memory O(M)), and runs
        several times faster.
    stop_saturated : float, optional
        Stop a column once this fraction of its samples is at the command limit (a search
        that rejects such tunings needs no more of them): its ``nrmse`` is then inf and its
        ``saturation`` the least fraction >= this value. Not with `hfr` or `return_signals`.

    Returns
    -------
    dict
        ``nrmse``, ``hfr`` (if `hfr`), ``saturation``: ndarray, shape (M,), in the order of the
        tunings (plus the signals if requested).

    Raises
    ------
    SimulationError
        On bad tunings, reference or seed.
    steertune_ros.core.adrc.AdrcError
        If a tuning is not a valid ADRC (e.g. ``b0 <= 0``).
    """
    r = _reference(reference)
    configs = _plant_list(plant_config)
    tun = _tuning_arrays(tunings, None if configs is None else len(configs))
    M = tun['b0'].size
    if configs is None:
        configs = [plant_config] * M
    if tun['compensate']:
        v_max = float(configs[0].v_max)
        g = tun['g']
        for key in _DEADBAND_KEYS:
            d = tun.get(key)
            if d is not None and (np.any(d < 0.0) or np.any(d >= v_max)):
                raise SimulationError(f'{key} must lie in [0, v_max={v_max}), got range '
                                      f'[{d.min()}, {d.max()}]')
        if np.any(g <= 0.0) or np.any(g >= 1.0):
            raise SimulationError(f'g must lie in (0, 1), got range [{g.min()}, {g.max()}]')
    seeds = [seed] if seed is not None else sorted({c.seed for c in configs})
    for s in seeds:
        noise_seed(s, SimulationError)
    if isinstance(chunk, bool) or not isinstance(chunk, Integral) or chunk < 1:
        raise SimulationError(f'chunk must be a positive int, got {chunk!r}')
    f_c = hfr_cutoff(f_ref_max)
    Ts = float(configs[0].Ts)
    if not f_c < 0.5 / Ts:
        raise SimulationError(f'HFR cutoff {f_c} Hz is not below Nyquist {0.5 / Ts} Hz')
    if stop_saturated is not None and (hfr or return_signals):
        raise SimulationError('stop_saturated leaves the signals unfinished: not with hfr or '
                              'return_signals')
    if stop_saturated is not None and not (isinstance(stop_saturated, (int, float))
                                           and 0.0 < stop_saturated <= 1.0):
        raise SimulationError(f'stop_saturated must lie in (0, 1], got {stop_saturated!r}')
    n = r.size
    # One draw per measurement; the scalar plant draws them one by one in the same stream order.
    draws = np.array([Generator(PCG64(int(s))).standard_normal(n) for s in seeds])
    row_of = {int(s): i for i, s in enumerate(seeds)}
    draw_of = np.array([0 if seed is not None else row_of[int(c.seed)] for c in configs],
                       dtype=np.int64)
    stop_count = n + 1 if stop_saturated is None else _least_count(stop_saturated, n)
    t = np.arange(n) * Ts
    windows = _windows_arrays(t, r)
    result = {key: np.empty(M) for key in ('nrmse', 'hfr', 'saturation') if hfr or key != 'hfr'}
    if return_signals:
        for name in ('y', 'angle', 'u_comp', 'u_valve'):
            result[name] = np.empty((n, M))
    for order in np.unique(tun['order']):
        members = np.flatnonzero(tun['order'] == order)
        for a in range(0, members.size, chunk):
            idx = members[a:a + chunk]
            out = _run_group(configs, tun, idx, r, draws, draw_of, windows, f_c,
                             return_signals, hfr, stop_count)
            for key, value in out.items():
                if value.ndim == 1:
                    result[key][idx] = value
                else:
                    result[key][:, idx] = value
    return result
