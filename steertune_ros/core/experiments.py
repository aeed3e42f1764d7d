"""Standstill experiments as sample-driven state machines: the ramp (3.4.2.1) and the step (3.6.1).

Each experiment is fed one angle sample at a time and answers with the normalised valve command
``u_valve / V_max`` in ``[-1, 1]`` to hold until the next sample. The same objects run inside the
ROS experiment nodes (one call per angle frame) and in offline simulation against the synthetic
plant, so what is tested here is exactly what moves the vehicle.

Every experiment is bounded: an angle window (the mechanical range minus a margin) that no command
may drive past, a maximum duration, a check that the vehicle is at standstill before it starts, a
"no motion" check, and an abort to zero on a non-finite angle. After each direction the vehicle is
brought back toward the angle it started from.
"""

from __future__ import annotations

import collections
import enum
import math
import numbers
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from . import detection
from .checks import real_number
from .plant_id import lag_standard_errors

__all__ = [
    "ExperimentError",
    "Phase",
    "Segment",
    "Record",
    "SafetyConfig",
    "RampConfig",
    "StepConfig",
    "RampExperiment",
    "StepExperiment",
    "records_to_array",
    "records_from_array",
    "array_from_message",
    "RECORD_FIELDS",
    "RETURN_BASE_MAX",
    "MAX_STEP_REPEATS",
]


class ExperimentError(ValueError):
    """Invalid experiment configuration or input."""


class Phase(str, enum.Enum):
    """Where an experiment is."""

    IDLE = "idle"
    SETTLE = "settle"
    PROBE = "probe"
    RAMP_UP = "ramp_up"
    RAMP_DOWN = "ramp_down"
    STEP = "step"
    WAVE = "wave"
    HOLD = "hold"
    RETURN = "return"
    DONE = "done"
    ABORTED = "aborted"


class Segment(enum.IntEnum):
    """Kind of a recorded sample, stored numerically in the experiment data."""

    BASELINE = 0
    RAMP_UP = 1
    RAMP_DOWN = 2
    STEP = 3
    WAVE = 4


STANDSTILL_Z = 3.0
"""The standstill window is made long enough that its drift estimate has a standard error of at
most ``standstill_rate / STANDSTILL_Z`` at the measured noise."""

MAX_RAMP_RETRIES = 2
"""Slow ramps restarted lower per direction when one started too close to the deadband."""

RETURN_BASE_MAX = 0.95
"""Largest base command of a return; reaching it without motion aborts."""

RECORD_FIELDS = ("t", "u_valve", "angle", "segment", "direction", "u_lti")
"""Columns of the flat experiment data array (one row per recorded sample)."""


@dataclass
class Record:
    """Samples recorded in one direction of an experiment."""

    segment: Segment
    direction: int
    u_lti: float = float("nan")  # nominal useful actuation of a step; NaN for ramps
    t: list = field(default_factory=list)
    u_valve: list = field(default_factory=list)
    angle: list = field(default_factory=list)

    def append(self, t: float, u_valve: float, angle: float) -> None:
        self.t.append(t)
        self.u_valve.append(u_valve)
        self.angle.append(angle)

    def __len__(self) -> int:
        return len(self.t)

    def arrays(self):
        """Return ``(t, u_valve, angle)`` as float arrays."""
        return (np.asarray(self.t, float), np.asarray(self.u_valve, float),
                np.asarray(self.angle, float))

    def held_actuation(self) -> np.ndarray:
        """The useful actuation held from each sample: the record's amplitude `u_lti` with the
        sign of the valve command sent there, zero where the valve was closed (a square wave's
        input, as `plant_id.fit_steps` takes it)."""
        _, u, _ = self.arrays()
        return np.sign(u) * abs(self.u_lti)

    def close_time(self) -> float:
        """Time [s] of a step's first zero valve command after its onset: the valve closed
        there and the samples after it are the coast. ``inf`` if the record ends with the valve
        open."""
        t, u, _ = self.arrays()
        closed = np.flatnonzero((t > 0.0) & (u == 0.0))
        return float(t[closed[0]]) if closed.size else math.inf


def records_to_array(records) -> np.ndarray:
    """Stack records into an ``(N, 6)`` array with columns `RECORD_FIELDS`."""
    rows = []
    for rec in records:
        t, u, y = rec.arrays()
        n = len(t)
        rows.append(np.column_stack([t, u, y, np.full(n, float(rec.segment)),
                                     np.full(n, float(rec.direction)), np.full(n, rec.u_lti)]))
    if not rows:
        return np.zeros((0, len(RECORD_FIELDS)))
    return np.vstack(rows)


def array_from_message(msg) -> np.ndarray:
    """Unpack experiment data packed as a std_msgs/Float64MultiArray (raises ExperimentError).

    `msg` is anything with ``layout.dim`` and ``data`` as that message has them: an rclpy
    message, or one decoded from a bag by mcap_ros2. The layout must be
    ``[sample, RECORD_FIELDS]``.
    """
    dims = msg.layout.dim
    if len(dims) != 2 or dims[1].label != ",".join(RECORD_FIELDS):
        raise ExperimentError("experiment data layout must be [sample, "
                              f"{','.join(RECORD_FIELDS)}]")
    data = np.asarray(msg.data, dtype=float)
    if data.size != dims[0].size * dims[1].size:
        raise ExperimentError(f"experiment data holds {data.size} values, layout says "
                              f"{dims[0].size} x {dims[1].size}")
    return data.reshape(dims[0].size, dims[1].size)


def records_from_array(data) -> list:
    """Split an ``(N, 6)`` array with columns `RECORD_FIELDS` back into records.

    Consecutive rows with the same segment and direction form one record; time running
    backwards also starts a new one (two records of the same kind back to back).
    """
    data = np.asarray(data, dtype=float)
    if data.ndim != 2 or data.shape[1] != len(RECORD_FIELDS):
        raise ExperimentError(
            f"experiment data must have shape (N, {len(RECORD_FIELDS)}), got {data.shape}")
    if not np.all(np.isfinite(data[:, :5])):
        raise ExperimentError("experiment data holds non-finite t, u_valve, angle or labels")
    records = []
    current = None
    for row in data:
        key = (int(row[3]), int(row[4]))
        if (current is None or key != (int(current.segment), current.direction)
                or row[0] <= current.t[-1]):
            try:
                segment = Segment(key[0])
            except ValueError:
                raise ExperimentError(f"unknown segment code {key[0]}") from None
            if key[1] not in (-1, 1):
                raise ExperimentError(f"direction must be +1 or -1, got {key[1]}")
            current = Record(segment, key[1], float(row[5]))
            records.append(current)
        current.append(float(row[0]), float(row[1]), float(row[2]))
    return records


def _real(x) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def _check_directions(directions) -> None:
    try:
        items = tuple(directions)
    except TypeError:
        raise ExperimentError(f"directions must be a sequence of +1/-1, got {directions!r}") \
            from None
    if not items or any(isinstance(d, bool) or not isinstance(d, (int, np.integer))
                        or d not in (1, -1) for d in items):
        raise ExperimentError(f"directions must be a non-empty list of +1/-1, got "
                              f"{directions!r}")
    if len(set(items)) != len(items):
        raise ExperimentError(f"directions must not repeat (records are keyed by direction), "
                              f"got {directions!r}")


def _check_safety(safety) -> None:
    if not isinstance(safety, SafetyConfig):
        raise ExperimentError(f"safety must be a SafetyConfig, got {safety!r}")
    safety.validate()


def _check(name, value, lo=None, hi=None, lo_open=False):
    return real_number(name, value, ExperimentError, lo=lo, hi=hi, lo_open=lo_open)


@dataclass(frozen=True)
class SafetyConfig:
    """Bounds shared by the experiments.

    Attributes
    ----------
    angle_min, angle_max : float
        Mechanical articulation range [rad].
    margin : float
        Distance kept from the mechanical range [rad].
    max_duration : float
        Hard time limit of the whole experiment [s].
    settle_time : float
        Shortest zero-valve time before each direction, used to check standstill, measure the
        sensor noise and record a baseline [s]. The window grows as the noise requires
        (`STANDSTILL_Z`).
    standstill_rate : float
        Largest angle drift rate (least-squares slope over the standstill window) that still
        counts as standstill [rad/s].
    standstill_timeout : float
        Longest wait for standstill before a direction; past it the experiment aborts [s].
    return_tol : float
        The return to the start angle ends within this distance [rad].
    return_timeout : float
        Longest time allowed for a return [s].
    return_gain : float
        Useful actuation per rad of distance to the start angle during a return [1/rad]. The
        push saturates at 0.5 beyond ``0.5 / return_gain`` rad; below that the approach slows
        exponentially. At 2 a 0.3 rad return on the 4.5.2 plant takes 7.6 s, most of it creeping
        over the last few centimetres. At 8 it took 5.1 s, but the vehicle was still coasting
        when the next step began (its standstill check allows 0.002 rad/s): the delay estimate
        over 12 seeds moved from 0.170 to 0.166 s, so the slow approach is kept.
    return_slope : float
        Rate at which the return raises its base command while the angle does not approach the
        start angle (the deadband on the return side may still be unknown) [1/s].
    brake_time : float
        The return closes the valve while the angle would coast to the target within this time
        at its current rate; an upper bound of lag plus delay [s].
    max_rate : float
        Largest angle rate the vehicle can physically make [rad/s].
    jump_margin : float
        Sensor-noise allowance on top of ``max_rate * dt``: an angle change between two samples
        larger than both together is a sensor fault and aborts the experiment [rad].
    """

    angle_min: float = -0.7
    angle_max: float = 0.7
    margin: float = 0.1
    max_duration: float = 300.0
    settle_time: float = 1.0
    standstill_rate: float = 0.002
    standstill_timeout: float = 10.0
    return_tol: float = 0.01
    return_timeout: float = 30.0
    return_gain: float = 2.0
    return_slope: float = 0.05
    brake_time: float = 1.0
    max_rate: float = 1.0
    jump_margin: float = 0.05

    def validate(self) -> None:
        _check("angle_min", self.angle_min)
        _check("angle_max", self.angle_max)
        _check("margin", self.margin, 0.0)
        if self.angle_max - self.margin <= self.angle_min + self.margin:
            raise ExperimentError(
                f"angle window [{self.angle_min}+{self.margin}, {self.angle_max}-{self.margin}] "
                "is empty")
        _check("max_duration", self.max_duration, 0.0, lo_open=True)
        _check("settle_time", self.settle_time, 0.0)
        _check("standstill_rate", self.standstill_rate, 0.0, lo_open=True)
        _check("standstill_timeout", self.standstill_timeout, self.settle_time)
        _check("return_tol", self.return_tol, 0.0, lo_open=True)
        _check("return_timeout", self.return_timeout, 0.0, lo_open=True)
        _check("return_gain", self.return_gain, 0.0, lo_open=True)
        _check("return_slope", self.return_slope, 0.0, lo_open=True)
        _check("brake_time", self.brake_time, 0.0)
        _check("max_rate", self.max_rate, 0.0, lo_open=True)
        _check("jump_margin", self.jump_margin, 0.0)

    @property
    def window(self):
        """Angle window ``(low, high)`` no command may drive past."""
        return self.angle_min + self.margin, self.angle_max - self.margin


@dataclass(frozen=True)
class RampConfig:
    """Slow valve ramp (3.4.2.1) in each direction, up until motion and back down until it stops.

    Attributes
    ----------
    directions : tuple of int
        Ramp directions, each +1 or -1, run in order.
    start : float
        Highest normalised valve command the slow ramp starts from (the thesis vehicle test
        started at 220 of 550 mA, 0.4); with `probe` the ramp starts lower where the probe
        found motion onset below ``start + probe_backoff``.
    slope : float
        Ramp slope alpha [1/s] in normalised valve units.
    probe : bool
        Before the slow ramp of each direction, find the motion onset with a fast ramp from 0
        (`probe_slope`), so the slow ramp starts below the deadband on any vehicle.
    probe_slope : float
        Slope of the probe [1/s]; its onset lies above the deadband by about ``probe_slope``
        times lag, delay and detection time.
    probe_backoff : float
        The slow ramp starts at most this far below the probe's onset [V_max]. Should the slow
        ramp then find motion less than `min_rest` seconds of ramp after its start (lag and
        delay taken out, as estimated from the two onsets), it is restarted this much lower
        (at most `MAX_RAMP_RETRIES` times).
    min_rest : float
        Ramp time at rest needed below the deadband [s].
    u_end : float
        Largest normalised valve command the ramp may reach; reaching it without motion aborts
        with "no motion".
    motion_threshold : float
        Angle change from the baseline that counts as motion [rad].
    active_travel : float
        Angle travel recorded past the motion threshold before the ramp turns down [rad].
    ramp_down : bool
        Ramp back down after the active part, to measure the stop current (hysteresis, 4.5.4).
    rest_rate : float
        Angle rate below which the vehicle counts as stopped on the way down [rad/s], estimated
        as the least-squares slope over a window of `rest_window` seconds, or longer where the
        measured sensor noise needs it for a standard error of at most
        ``rest_rate / STANDSTILL_Z``. The ramp then goes on down for one more such window, and
        at least as far as the rate it could still have had there allows (`RampExperiment`).
    rest_window : float
        Shortest length of that slope window [s].
    safety : SafetyConfig
    """

    directions: tuple = (1, -1)
    start: float = 0.3
    slope: float = 0.015
    probe: bool = True
    probe_slope: float = 0.1
    probe_backoff: float = 0.3
    min_rest: float = 2.0
    u_end: float = 1.0
    motion_threshold: float = 0.01
    active_travel: float = 0.05
    ramp_down: bool = True
    rest_rate: float = 0.003
    rest_window: float = 1.0
    safety: SafetyConfig = SafetyConfig()

    def validate(self) -> None:
        _check_directions(self.directions)
        if not isinstance(self.ramp_down, bool):
            raise ExperimentError(f"ramp_down must be a bool, got {self.ramp_down!r}")
        if not isinstance(self.probe, bool):
            raise ExperimentError(f"probe must be a bool, got {self.probe!r}")
        _check("start", self.start, 0.0, 1.0)
        _check("slope", self.slope, 0.0, 1.0, lo_open=True)
        _check("probe_slope", self.probe_slope, self.slope if self.probe else 0.0, 1.0,
               lo_open=True)
        _check("probe_backoff", self.probe_backoff, 0.0, 1.0, lo_open=True)
        _check("min_rest", self.min_rest, 0.0)
        _check("u_end", self.u_end, self.start, 1.0, lo_open=True)
        _check("motion_threshold", self.motion_threshold, 0.0, lo_open=True)
        _check("active_travel", self.active_travel, 0.0, lo_open=True)
        _check("rest_rate", self.rest_rate, 0.0, lo_open=True)
        _check("rest_window", self.rest_window, 0.05, lo_open=True)
        _check_safety(self.safety)


MAX_STEP_REPEATS = 10
"""Most steps per direction a `StepConfig` accepts."""

COAST_LAG_FACTOR = 1.7
"""A step's delay plus lag, read as the time-axis intercept of its tangent, is at least this
fraction short of the truth while the rate still builds up (``theta + 0.58 tau`` one lag after
the delay): the coast it predicts is scaled up by it."""

DELAY_SHARES = (0.25, 0.5, 0.75)
"""Shares of the delay plus lag taken as delay where a step experiment predicts the delay's
standard error before any fit has split them; the least favourable one counts (the error grows
with the share, steeply only beyond these, where the split is unresolved anyway)."""

ROUND_TIME_MARGIN = 1.5
"""A step experiment adds a round only if this many times the mean round so far still ends
within `SafetyConfig.max_duration` (the limit aborts the whole experiment)."""

WAVE_THRESHOLD_LAGS = 0.5
"""The square wave reverses where the angle has passed its centre by this many times the steps'
rate times their delay plus lag: a half-period of about twice the delay plus lag, which tells
the most about the lag per second (``bench/bench_excitation_information.py``)."""

WAVE_NOISE_Z = 5.0
"""The square wave's reversal threshold is at least this many standard deviations of the
sensor noise (and `StepConfig.motion_threshold`): where the travel limit leaves less, the
experiment runs rounds of steps instead."""

WAVE_SWITCH_SAMPLES = 3
"""The square wave reverses on the mean of this many recent angle samples, not on one."""

WAVE_HALF_LIMIT = 5.0
"""A half-period of the square wave that lasts this many times what the steps' rate and delay
plus lag plan for it ends the wave (a vehicle that has stopped answering one way)."""

WAVE_MIN_PERIODS = 4
"""A square wave runs only where `SafetyConfig.max_duration` leaves room for this many of its
periods (each about four times the steps' delay plus lag) besides the return."""

WAVE_RESERVE = 2.0
"""The square wave ends where the time left in `SafetyConfig.max_duration` falls below this
many times the longest coast and return after a step (its own coast and return follow)."""

STEP_REST_FRACTION = 0.01
"""Before a step, the drift must be below this fraction of the slowest step rate seen."""

SPAN_LAGS = 4.0
"""A step runs past `StepConfig.duration` (up to `duration_max`) until it has lasted this many
times its own delay plus lag (the time-axis intercept of its tangent, ``t - travel / rate``):
K and tau are then separable."""


@dataclass(frozen=True)
class StepConfig:
    """Step to ``u_step`` of useful actuation and back to zero (3.6.1) in each direction.

    The step is applied through the ideal deadband inverse (3.4) with the identified half-widths,
    so the LTI core sees exactly ``u_step`` when the deadband estimate is right.

    Attributes
    ----------
    directions : tuple of int
    repeats : int
        Steps per direction, run in turn (``+ - + - ...`` for the default directions). The
        split of the response into delay and lag is read off the first few tenths of a second
        after each onset and after each close (the coast), so each further step adds both and
        narrows that split: its standard error falls as ``1/sqrt(steps)``
        (``bench/bench_delay_oracle.py``, section 3a, on the 4.5.2 plant). The tuning search
        checks its tuning against delays three standard errors away, so a tighter delay buys
        bandwidth. The default 4 is the first step at `u_step_low` and three at `u_step`. These
        are the fewest steps: more follow, a round at a time, while the delay's standard error
        the steps so far predict exceeds `delay_se` (up to `repeats_max`).
    repeats_max : int
        Most steps per direction, in ``[repeats, MAX_STEP_REPEATS]``; `repeats` runs exactly
        that many.
    delay_se : float
        Standard error of the transport delay the steps aim for [s], > 0. After each round
        (one step per direction) beyond `repeats`, the experiment predicts it for the steps
        so far (`plant_id.lag_standard_errors`: the Cramer-Rao bound at the noise measured at
        standstill, each step's gain from its rate and the delay plus lag its tangent showed,
        the least favourable of `DELAY_SHARES` of it as delay), and runs one more round while
        the prediction exceeds `delay_se`, `repeats_max` allows and the rounds so far say
        another ends within `SafetyConfig.max_duration` (`ROUND_TIME_MARGIN`); where it stops
        short of `delay_se`, it says so in `warnings`. A quiet sensor runs `repeats`.
    wave : bool
        After the `repeats` steps, where the delay's predicted standard error still exceeds
        `delay_se`, run a square wave across the deadband instead of more rounds of steps:
        the useful actuation `u_step` one way, then the other, reversed each time the angle
        has passed the start angle by `WAVE_THRESHOLD_LAGS` times the steps' rate times their
        delay plus lag (within `travel_limit`, their coasts allowed for), until the steps and
        the wave so far predict `delay_se` and `lag_rse`, or `SafetyConfig.max_duration`
        leaves only the return (`WAVE_RESERVE`). Each reversal shows the delay and the lag
        as an onset and a close do, at twice the rate change and with no return or standstill
        in between: on the robustness family's plants it tells several times more about them
        per second than the steps (``bench/bench_excitation_information.py``). It is recorded as one
        ``WAVE`` record and fitted with the steps (`plant_id.fit_steps`). Where the travel
        limit leaves no room for it (`WAVE_NOISE_Z`), or ``wave`` is False, rounds of steps
        run as above.
    lag_rse : float
        Standard error of the lag, over the lag, that the square wave aims for besides
        `delay_se`, in (0, 1]: it runs on until both are predicted (a lag error of 5 % at two
        standard errors for the default 0.025).
    u_step : float
        Step amplitude in normalised useful actuation, in (0, 1].
    u_step_low : float
        Amplitude of the first repeat (``u_step_low, u_step, ..., u_step``), in ``[0, u_step)``;
        the slower first step shows the coast after closing at half the rate, before the
        full steps need it;
        0 runs every step at `u_step`. Steps at two amplitudes pin the valve's flow line: the
        steady rates ``K (v - d)/(1 - d)`` at two valve currents ``v`` give the half-width
        ``d`` at which the flow line starts, 5x more precisely than the ramp on the 4.5.2 plant
        (`pipeline.deadband_from_steps`; section 3a of the same bench).
    duration : float
        Length [s] of a step at `u_step`; a step at ``u`` lasts ``duration * u_step / u`` (the
        same nominal travel). A step ends earlier at `travel_limit`, or where the angle would
        coast past the window (its rate times the coast time the previous steps showed,
        `SafetyConfig.brake_time` before the first); a slow response runs on (`SPAN_LAGS`).
    duration_max : float
        Longest step at `u_step` [s] (scaled like `duration`).
    pre_time : float
        Zero-valve samples kept before the onset for the initial angle [s].
    post_time : float
        Shortest zero-valve hold after the step [s]; the hold lasts until the rate has fallen to
        a tenth of the rate at the close. Its samples end the step's record (the coast, with a
        zero valve command, `Record.close_time`).
    d_pos, d_neg : float
        Identified deadband half-widths in normalised valve units.
    travel_limit : float
        Largest angle travel from the start angle a step may cause [rad] (besides the window).
    motion_threshold : float
        A step that moves the angle less than this over its whole duration aborts with
        "no motion" [rad].
    safety : SafetyConfig
    """

    directions: tuple = (1, -1)
    repeats: int = 4
    repeats_max: int = MAX_STEP_REPEATS
    delay_se: float = 0.005
    wave: bool = True
    lag_rse: float = 0.025
    u_step: float = 0.8
    u_step_low: float = 0.4
    duration: float = 2.5
    duration_max: float = 10.0
    pre_time: float = 0.5
    post_time: float = 0.5
    d_pos: float = 0.0
    d_neg: float = 0.0
    travel_limit: float = 0.3
    motion_threshold: float = 0.01
    safety: SafetyConfig = SafetyConfig()

    def validate(self) -> None:
        _check_directions(self.directions)
        if isinstance(self.repeats, bool) or not isinstance(self.repeats, (int, np.integer)) \
                or not 1 <= self.repeats <= MAX_STEP_REPEATS:
            raise ExperimentError(f"repeats must be an integer in [1, {MAX_STEP_REPEATS}], "
                                  f"got {self.repeats!r}")
        if isinstance(self.repeats_max, bool) or \
                not isinstance(self.repeats_max, (int, np.integer)) \
                or not self.repeats <= self.repeats_max <= MAX_STEP_REPEATS:
            raise ExperimentError(f"repeats_max must be an integer in [repeats={self.repeats}, "
                                  f"{MAX_STEP_REPEATS}], got {self.repeats_max!r}")
        _check("delay_se", self.delay_se, 0.0, lo_open=True)
        if not isinstance(self.wave, (bool, np.bool_)):
            raise ExperimentError(f"wave must be True or False, got {self.wave!r}")
        _check("lag_rse", self.lag_rse, 0.0, 1.0, lo_open=True)
        _check("u_step", self.u_step, 0.0, 1.0, lo_open=True)
        if not 0.0 <= _check("u_step_low", self.u_step_low, 0.0, 1.0) < self.u_step:
            raise ExperimentError(f"u_step_low must be 0 or below u_step={self.u_step}, got "
                                  f"{self.u_step_low}")
        _check("duration", self.duration, 0.0, lo_open=True)
        _check("duration_max", self.duration_max, self.duration)
        _check("pre_time", self.pre_time, 0.0)
        _check("post_time", self.post_time, 0.0)
        _check("d_pos", self.d_pos, 0.0, 0.99)
        _check("d_neg", self.d_neg, 0.0, 0.99)
        _check("travel_limit", self.travel_limit, 0.0, lo_open=True)
        _check("motion_threshold", self.motion_threshold, 0.0, lo_open=True)
        _check_safety(self.safety)


class _Experiment:
    """Common sequencing: settle, run one direction, return to the start angle, next direction."""

    def __init__(self, safety: SafetyConfig, directions):
        self._safety = safety
        self._directions = list(directions)
        self.phase = Phase.IDLE
        self.reason = ""
        self.records: list = []
        self._t0 = None
        self._t_phase = 0.0
        self._dir_index = 0
        self._u = 0.0
        self._home = 0.0
        self._settle = collections.deque()
        self._return_base = 0.0
        self.noise_sigma = 0.0  # sensor noise measured at the last standstill [rad]
        self._last = None  # (t, angle) of the previous sample
        self._recent_samples = collections.deque(maxlen=20)
        self.warnings: list = []

    # -- public API -------------------------------------------------------------------------
    @property
    def done(self) -> bool:
        """True once the experiment finished successfully."""
        return self.phase is Phase.DONE

    @property
    def finished(self) -> bool:
        """True once the experiment ended, successfully or not."""
        return self.phase in (Phase.DONE, Phase.ABORTED)

    @property
    def direction(self) -> int:
        """Direction of the current part (+1/-1), or 0 when not running."""
        if self.finished or self.phase is Phase.IDLE:
            return 0
        return self._directions[min(self._dir_index, len(self._directions) - 1)]

    @property
    def command(self) -> float:
        """Normalised valve command of the last sample."""
        return self._u

    def progress(self) -> float:
        """Fraction of the experiment completed, in [0, 1]."""
        if self.phase is Phase.DONE:
            return 1.0
        if self.phase is Phase.IDLE:
            return 0.0
        n = len(self._directions)
        return min(0.999, (self._dir_index + self._part_progress()) / n)

    def abort(self, reason: str) -> float:
        """Stop now with `reason`; the command becomes zero."""
        if not self.finished:
            self.phase = Phase.ABORTED
            self.reason = reason
        self._u = 0.0
        return 0.0

    def update(self, t: float, angle: float) -> float:
        """Advance one sample taken at time `t` [s] with measured `angle` [rad]; return the command.

        A non-finite sample, a sample older than the previous one, or leaving the angle window
        aborts the experiment and returns 0.
        """
        if self.finished:
            self._u = 0.0
            return 0.0
        if not _real(t) or not math.isfinite(t):
            return self.abort(f"non-finite sample time {t!r}")
        if not _real(angle):
            return self.abort(f"angle must be a real number, got {angle!r}")
        if not math.isfinite(angle):
            return self.abort(f"non-finite angle {angle!r}")
        t, angle = float(t), float(angle)
        if self._last is not None and t <= self._last[0]:
            return self.abort(f"sample time went backwards ({t} after {self._last[0]})")
        low, high = self._safety.window
        if not (self._safety.angle_min <= angle <= self._safety.angle_max):
            return self.abort(f"angle {angle:.4f} rad outside the mechanical range "
                              f"[{self._safety.angle_min}, {self._safety.angle_max}]")
        if self._last is not None:
            jump = abs(angle - self._last[1])
            limit = self._jump_limit(t - self._last[0])
            if jump > limit:
                return self.abort(f"implausible angle jump from {self._last[1]:.4f} to "
                                  f"{angle:.4f} rad in {t - self._last[0]:.3f} s (more than "
                                  f"{limit:.4f} rad): sensor fault")
        if self._t0 is None:
            self._t0 = t
            self._home = angle
            self._enter(Phase.SETTLE, t)
        if t - self._t0 > self._safety.max_duration:
            return self.abort(f"time limit of {self._safety.max_duration} s exceeded")
        self._recent_samples.append((t, angle))
        u = self._advance(t, angle)
        # Never push further out of the window: only commands toward the centre pass there.
        if (angle >= high and u > 0) or (angle <= low and u < 0):
            recording = self._recording()
            if recording is not None and recording.t and recording.t[-1] == t:
                recording.u_valve[-1] = 0.0  # the sample is recorded with what was sent
            u = self._on_window(t, angle) if self.phase is not Phase.RETURN else 0.0
        self._last = (t, angle)
        self._u = float(np.clip(u, -1.0, 1.0))
        return self._u

    def _jump_limit(self, dt: float) -> float:
        """Largest change between two samples `dt` apart that is not a sensor fault [rad]:
        `SafetyConfig.max_rate` times `dt`, plus `SafetyConfig.jump_margin` or, where larger,
        what the noise of two samples reaches once over the longest experiment (`critical_z`
        over every sample pair). The noise is the last standstill's, before the first one
        that of the recent samples about their line."""
        s = self._safety
        sigma = self.noise_sigma
        if sigma <= 0.0 and len(self._recent_samples) >= 10:
            sigma = detection.noise_at_rest(*zip(*self._recent_samples))
        n_pairs = int(round(s.max_duration / max(dt, 1e-9)))
        noise = detection.critical_z(n_pairs) * math.sqrt(2.0) * sigma
        return s.max_rate * dt + max(s.jump_margin, noise)

    # -- sequencing ---------------------------------------------------------------------------
    def _enter(self, phase: Phase, t: float) -> None:
        self.phase = phase
        self._t_phase = t
        if phase is Phase.SETTLE:
            self._settle = collections.deque()

    def _settle_step(self, t, angle) -> Optional[float]:
        """Hold zero until the recent samples show no drift; None once settled.

        Drift is the least-squares slope of the angle over the window, which averages out white
        sensor noise. The window lasts `settle_time`, or longer where the noise measured over
        the last `settle_time` needs it for a drift estimate with a standard error of at most
        ``standstill_rate / STANDSTILL_Z``. Once settled, `noise_sigma` holds that noise. A
        vehicle still drifting after ``standstill_timeout`` aborts the experiment: it is not at
        standstill.
        """
        s = self._safety
        settle = self._settle
        settle.append((t, angle))
        if t - self._t_phase < s.settle_time:
            return 0.0
        n = len(settle)
        if n < 3:
            return 0.0
        dt = (t - settle[0][0]) / (n - 1)
        n_short = sum(1 for ts, _ in settle if ts > t - s.settle_time - 1e-9)
        recent = np.array(list(settle)[n - n_short:]).T
        sigma = detection.noise_at_rest(recent[0], recent[1])
        rest_rate = self._standstill_rate(sigma, dt)
        needed = max(n_short, detection.samples_for_slope(sigma, rest_rate / STANDSTILL_Z,
                                                          dt, s.standstill_timeout))
        while len(settle) > needed:
            settle.popleft()
        if len(settle) < needed:
            if t - self._t_phase >= s.standstill_timeout:
                self.abort(f"not at standstill: the sensor noise ({sigma:.4f} rad) needs more "
                           f"than standstill_timeout = {s.standstill_timeout} s to tell a drift "
                           f"of {rest_rate:.4g} rad/s from none")
            return 0.0
        ts, angles = np.array(settle).T
        drift = abs(float(np.polyfit(ts - ts[-1], angles, 1)[0])) if len(ts) > 2 else 0.0
        if drift <= rest_rate:
            self.noise_sigma = sigma
            return None
        if t - self._t_phase >= s.standstill_timeout:
            self.abort(f"not at standstill: the angle drifts at {drift:.4f} rad/s with zero "
                       f"valve command after {s.standstill_timeout} s")
        return 0.0

    def _standstill_rate(self, sigma: float, dt: float) -> float:
        """Largest drift that counts as standstill [rad/s] at noise `sigma` and sample time
        `dt`: `SafetyConfig.standstill_rate`."""
        return self._safety.standstill_rate

    def _start_return(self, t: float, base: float, angle: float) -> None:
        """Begin driving back to the start angle from a base command just past the deadband."""
        self._return_base = min(abs(base), RETURN_BASE_MAX)
        self._enter(Phase.RETURN, t)

    def _return_step(self, t, angle) -> float:
        """Drive toward the start angle without overshooting it; raise the base if stuck.

        The command is ``base + clip(gain * |error|, 0.05, 0.5) * (1 - base)``: the base jumps
        the (estimated) deadband and the proportional part slows the approach. While the angle
        already moves toward the target fast enough to coast there within ``brake_time`` (the
        lag and delay keep it moving after the valve closes) the valve is closed.
        """
        s = self._safety
        error = self._home - angle
        if abs(error) <= s.return_tol:
            return self._next_direction(t)
        if t - self._t_phase > s.return_timeout:
            self.warnings.append(f"return to {self._home:.3f} rad incomplete after "
                                 f"{s.return_timeout} s (angle {angle:.3f} rad)")
            return self._next_direction(t)
        toward = math.copysign(1.0, error) * self._rate()
        brake_time = self._coast_time_after_close(-math.copysign(1.0, error))
        if toward * brake_time >= abs(error):
            return 0.0
        if toward < s.return_tol / max(brake_time, 1e-6):
            if self._return_base >= RETURN_BASE_MAX:
                return self.abort(f"return: the angle does not move toward {self._home:.3f} rad "
                                  f"at {RETURN_BASE_MAX} of V_max (valve or sensor fault)")
            dt = t - self._last[0]
            self._return_base = min(RETURN_BASE_MAX, self._return_base + s.return_slope * dt)
        push = float(np.clip(s.return_gain * abs(error), 0.05, 0.5))
        return math.copysign(self._return_base + push * (1.0 - self._return_base), error)

    def _coast_time_after_close(self, direction: int) -> float:
        """How long the angle goes on moving in `direction` after the valve closes [s]: the
        prior `SafetyConfig.brake_time` (an experiment that measures coasts replaces it)."""
        return self._safety.brake_time

    def _rate(self, samples=None) -> float:
        """Least-squares angle rate over `samples` [rad/s], default the recent samples (0 until
        enough samples)."""
        samples = self._recent_samples if samples is None else samples
        if len(samples) < 5:
            return 0.0
        ts, ys = np.array(samples).T
        return float(np.polyfit(ts - ts[-1], ys, 1)[0])

    def _next_direction(self, t) -> float:
        self._dir_index += 1
        if self._dir_index >= len(self._directions):
            self.phase = Phase.DONE
        else:
            self._enter(Phase.SETTLE, t)
        return 0.0

    def _recording(self):
        """The record the current phase appends to, if any."""
        return None

    def _on_window(self, t, angle) -> float:  # pragma: no cover - overridden
        return self.abort(f"angle {angle:.4f} rad reached the window edge")

    def _advance(self, t, angle) -> float:  # pragma: no cover - overridden
        raise NotImplementedError

    def _part_progress(self) -> float:  # pragma: no cover - overridden
        return 0.0


class RampExperiment(_Experiment):
    """Slow valve ramp in each direction: identifies start (and stop) currents of the deadband.

    Per direction: standstill (noise and baseline), with `RampConfig.probe` a fast probe ramp
    from zero until motion (`probe_onsets`), standstill again, then the slow ramp from below the
    probe's onset up until motion and `active_travel`, back down until the angle stops (decided
    at the measured noise) and on past the stop current (`_margin_past_rest`), and the return to
    the start angle. Motion and polarity are decided on a `detection.MOTION_WINDOW`
    sample mean against the standstill baseline, at a threshold sized by the measured noise.
    """

    def __init__(self, config: RampConfig = RampConfig()):
        config.validate()
        super().__init__(config.safety, config.directions)
        self.config = config
        self._baseline = 0.0
        self._n_baseline = 1
        self._threshold = config.motion_threshold
        self._u_motion = None
        self._record = None
        self._down = None
        self._down_start = 0.0           # the command the ramp back down starts from
        self._recent = collections.deque(maxlen=detection.MOTION_WINDOW)
        self._ramp_start = config.start
        self._retries = 0
        self._restart = False
        self._home_set = False
        self._window = collections.deque()
        self._t_stopped = None           # when the ramp back down found the angle at rest
        self._u_stopped = 0.0            # and the command then
        self._rest_time = config.rest_window
        self._rest_margin = 0.0
        self._dt = 0.01                  # sample time measured at the last standstill [s]
        self.probe_onsets: dict = {}     # direction -> valve command at the probe's onset
        self.ramp_starts: dict = {}      # direction -> the slow ramp's start command

    def _part_progress(self) -> float:
        c = self.config
        if self.phase is Phase.PROBE:
            return 0.05
        if self.phase is Phase.RAMP_UP:
            span = max(c.u_end - self._ramp_start, 1e-9)
            return 0.1 + 0.6 * min(1.0, abs(self._u - self._ramp_start) / span)
        if self.phase is Phase.RAMP_DOWN:
            return 0.75
        if self.phase is Phase.RETURN:
            return 0.9
        return 0.05

    def _settled(self) -> None:
        """Take the baseline and the motion threshold from the standstill just measured."""
        c, s = self.config, self._safety
        angles = [a for _, a in self._settle]
        self._baseline = float(np.mean(angles))
        self._n_baseline = len(angles)
        dt = (self._settle[-1][0] - self._settle[0][0]) / max(len(angles) - 1, 1) or 0.01
        self._dt = dt
        self._threshold = detection.motion_threshold(
            self.noise_sigma, detection.MOTION_WINDOW, self._n_baseline, s.max_duration, dt,
            floor=c.motion_threshold)
        self._recent.clear()
        self._u_motion = None

    def _moved(self, angle) -> Optional[float]:
        """Travel of the recent mean from the baseline in the ramp direction, once the window
        is full; None before."""
        self._recent.append(angle)
        if len(self._recent) < self._recent.maxlen:
            return None
        return self.direction * (float(np.mean(self._recent)) - self._baseline)

    def _against(self, sign) -> float:
        return self.abort(f"angle moved against the command in direction {sign:+d} (more than "
                          f"{self._threshold:.4f} rad, at noise {self.noise_sigma:.4f} rad): "
                          "check the valve polarity")

    def _advance(self, t, angle) -> float:
        c = self.config
        sign = self.direction
        if self.phase is Phase.SETTLE:
            u = self._settle_step(t, angle)
            if u is not None:
                return u
            self._settled()
            if not self._home_set:
                self._home, self._home_set = self._baseline, True
            if c.probe and sign not in self.probe_onsets:
                self._enter(Phase.PROBE, t)
                return 0.0
            self._ramp_start = self._start_for(sign)
            self.ramp_starts[sign] = self._ramp_start
            self._record = Record(Segment.RAMP_UP, sign)
            self.records.append(self._record)
            self._enter(Phase.RAMP_UP, t)
        if self.phase is Phase.PROBE:
            mag = c.probe_slope * (t - self._t_phase)
            if mag > c.u_end:
                return self.abort(f"no motion: the probe reached {c.u_end:.3f} of V_max in "
                                  f"direction {sign:+d} and the angle moved less than "
                                  f"{self._threshold:.4f} rad")
            moved = self._moved(angle)
            if moved is not None and moved < -self._threshold:
                return self._against(sign)
            if moved is not None and moved > self._threshold:
                self.probe_onsets[sign] = mag
                self._enter(Phase.SETTLE, t)
                return 0.0
            return sign * mag
        if self.phase is Phase.RAMP_UP:
            mag = self._ramp_start + c.slope * (t - self._t_phase)
            if mag > c.u_end:
                if self._u_motion is None:
                    return self.abort(f"no motion: the valve reached {c.u_end:.3f} of V_max in "
                                      f"direction {sign:+d} and the angle moved less than "
                                      f"{self._threshold:.4f} rad")
                return self._turn_down(t, angle)
            moved = self._moved(angle)
            if moved is not None and self._u_motion is None:
                if moved < -self._threshold:
                    return self._against(sign)
                if moved > self._threshold:
                    self._u_motion = mag
                    if self._too_close(sign, mag):
                        self.records.remove(self._record)
                        self._retries += 1
                        self._ramp_start = max(0.0, self._ramp_start - c.probe_backoff)
                        self.ramp_starts[sign] = self._ramp_start
                        self._restart = True
                        self._enter(Phase.SETTLE, t)
                        return 0.0
            u = sign * mag
            self._record.append(t, u, angle)
            if self._u_motion is not None and moved > self._threshold + c.active_travel \
                    and mag - self._u_motion >= 2.0 * c.slope * self._lag(sign):
                return self._turn_down(t, angle, start=mag)
            return u
        if self.phase is Phase.RAMP_DOWN:
            mag = self._down_start - c.slope * (t - self._t_phase)
            self._window.append((t, angle))
            while t - self._window[0][0] > self._rest_time:
                self._window.popleft()
            if self._t_stopped is None and t - self._window[0][0] >= 0.9 * self._rest_time:
                tw, aw = np.array(self._window).T
                if sign * np.polyfit(tw - tw[-1], aw, 1)[0] < c.rest_rate:
                    self._t_stopped, self._u_stopped = t, mag
            # past the stop, one more rest window at rest gives A-pos its flat segment
            if mag <= 0.0 or (self._t_stopped is not None
                              and t - self._t_stopped >= self._rest_time - 1e-9
                              and mag <= self._u_stopped - self._rest_margin):
                self._start_return(t, self._u_motion, angle)
                return 0.0
            u = sign * mag
            self._down.append(t, u, angle)
            return u
        if self.phase is Phase.RETURN:
            return self._return_step(t, angle)
        return 0.0

    def _start_for(self, sign) -> float:
        """Start of the slow ramp: `start`, or `probe_backoff` below the probe's onset."""
        c = self.config
        if self._restart:
            self._restart = False
            return self._ramp_start
        self._retries = 0
        onset = self.probe_onsets.get(sign)
        if onset is None:
            return c.start
        return min(c.start, max(0.0, onset - c.probe_backoff))

    def _too_close(self, sign, u_motion) -> bool:
        """True if the slow ramp met the deadband less than `min_rest` after its start.

        Onsets lie above the deadband by the ramp slope times what the response needs to show
        (lag, delay, detection): ``u_on = d + slope L``. The probe's onset and this one give
        ``L = (u_probe - u_motion) / (probe_slope - slope)`` and so ``d``.
        """
        c = self.config
        if sign not in self.probe_onsets or self._ramp_start <= 0.0 \
                or self._retries >= MAX_RAMP_RETRIES:
            return False
        d_est = u_motion - c.slope * self._lag(sign)
        return d_est - self._ramp_start < c.slope * c.min_rest

    def _lag(self, sign) -> float:
        """Time the response takes to show on the slow ramp, from the two onsets [s] (0 without
        a probe or before motion). The A-pos fit is repeated with the command shifted by the
        response lag, so the ramp records at least twice this past motion."""
        c = self.config
        onset = self.probe_onsets.get(sign)
        if onset is None or self._u_motion is None:
            return 0.0
        return max(0.0, (onset - self._u_motion) / (c.probe_slope - c.slope))

    def _recording(self):
        if self.phase is Phase.RAMP_UP:
            return self._record
        if self.phase is Phase.RAMP_DOWN:
            return self._down
        return None

    def _turn_down(self, t, angle, start=None) -> float:
        c = self.config
        if not c.ramp_down:
            self._start_return(t, self._u_motion, angle)
            return 0.0
        self._down_start = abs(self._u) if start is None else start
        self._window = collections.deque()
        self._t_stopped = None
        n = detection.samples_for_slope(self.noise_sigma, c.rest_rate / STANDSTILL_Z, self._dt,
                                        self._down_start / c.slope)
        self._rest_time = max(c.rest_window, n * self._dt)
        self._rest_margin = self._margin_past_rest()
        self._down = Record(Segment.RAMP_DOWN, self.direction)
        self.records.append(self._down)
        self._enter(Phase.RAMP_DOWN, t)
        return self.direction * self._down_start

    def _margin_past_rest(self) -> float:
        """How far the ramp back down goes on past where the angle is found at rest [V_max].

        The rate falls as ``a (u - d_stop)`` toward the stop half-width, so a rate below
        `rest_rate` is reached up to ``rest_rate / a`` above it: on a slow vehicle several
        hundredths of V_max, more than a rest window of ramp. At the turn the rate was
        ``a (u - d_stop) <= a u`` (``d_stop >= 0``, the response lagging the command), so
        ``rest_rate u / rate`` covers ``rest_rate / a`` on any vehicle. The rate at the turn is
        the least-squares slope over the last rest window of the ramp up; where it is not
        `STANDSTILL_Z` standard errors from zero, the ramp goes on down to zero.
        """
        c = self.config
        t, _, angle = self._record.arrays()
        if t.size < 3:
            return math.inf
        recent = t >= t[-1] - self._rest_time
        n = int(np.count_nonzero(recent))
        if n < 3:
            return math.inf
        rate = self.direction * float(np.polyfit(t[recent] - t[-1], angle[recent], 1)[0])
        se = detection.slope_standard_error(self.noise_sigma, n, self._dt)
        if not rate > STANDSTILL_Z * se:
            return math.inf
        return c.rest_rate * self._down_start / rate

    def _on_window(self, t, angle) -> float:
        if self._u_motion is None:
            return self.abort(f"angle {angle:.4f} rad reached the window edge before motion "
                              "was detected")
        self._start_return(t, self._u_motion, angle)
        return 0.0


@dataclass
class _Wave:
    """The square wave of a `StepExperiment`: its plan, then its state."""

    threshold: float            # reversal where the angle passed the centre by this [rad]
    rate: dict                  # direction -> the steps' rate at u_step [rad/s]
    lag: float                  # the steps' delay plus lag [s]
    reserve: float              # time kept for the coast and return after it [s]
    record: Optional[Record] = field(default=None, repr=False)
    onset: float = 0.0
    t_switch: float = 0.0       # last reversal (or the onset) [s]
    centre: float = 0.0
    sign: int = 1
    checked: bool = False       # the prediction made in this period
    ending: bool = False        # the prediction met delay_se: close on the next sample
    seconds: float = 0.0        # how long it ran [s]


class StepExperiment(_Experiment):
    """Step to ``u_step`` of useful actuation and back in each direction (thesis 3.6.1)."""

    def __init__(self, config: StepConfig = StepConfig()):
        config.validate()
        super().__init__(config.safety, tuple(config.directions) * int(config.repeats))
        self.config = config
        self._amps = self.amplitudes()
        self._record = None
        self._onset = 0.0
        self._start_angle = 0.0
        self._close = None               # (travel, rate, amplitude factor) at a step's close
        self._peak = 0.0                 # largest travel since then
        self._coast_time: dict = {}      # direction -> coast time learnt from the steps [s]
        self._scale: dict = {}           # direction -> amplitude factor learnt from the steps
        self._hold_samples = collections.deque(maxlen=50)
        self._slowest = None             # slowest rate a step closed at [rad/s]
        self._shapes: list = []          # (rate [rad/s], delay plus lag [s]) at each close
        self._t_close = None             # when the last step closed [s]
        self._after_close = 0.0          # longest coast and return after a step [s]
        self._wave: Optional[_Wave] = None   # the square wave, once planned
        self._wave_planned = False       # whether the steps' end has considered it

    def amplitudes(self) -> list:
        """Planned useful-actuation amplitude of each step, in the order the steps run.

        A direction whose step reached the travel limit (or its coast the window) before it had
        lasted `SPAN_LAGS` times its delay plus lag runs its later steps smaller, by the factor
        that would have let it (at least 0.25 a step): a response with a long lag needs a long
        step, and a long step a small rate.
        """
        c = self.config
        n = len(tuple(c.directions))
        low = c.u_step_low > 0 and c.repeats > 1
        return [c.u_step_low if low and i // n == 0 else c.u_step
                for i in range(n * c.repeats)]

    def _amplitude(self) -> float:
        return self._amps[min(self._dir_index, len(self._amps) - 1)] * \
            self._scale.get(self.direction, 1.0)

    def _duration(self) -> float:
        c = self.config
        return c.duration * c.u_step / self._amplitude()

    def valve_for(self, direction: int, u_step: Optional[float] = None) -> float:
        """Return the normalised valve command giving `u_step` (default: the current step's
        amplitude) past the deadband (3.4)."""
        c = self.config
        u = self._amplitude() if u_step is None else u_step
        d = c.d_pos if direction > 0 else c.d_neg
        return direction * (d + u * (1.0 - d))

    def _part_progress(self) -> float:
        w = self._wave
        if self.phase is Phase.WAVE and self._last is not None:
            budget = self._safety.max_duration - (w.onset - self._t0) - w.reserve
            return 0.1 + 0.7 * min(1.0, (self._last[0] - w.onset) / max(budget, 1e-9))
        if self.phase is Phase.STEP and self._last is not None:
            return 0.1 + 0.7 * min(1.0, (self._last[0] - self._onset) / self._duration())
        if self.phase is Phase.HOLD:
            return 0.8
        if self.phase is Phase.RETURN:
            return 0.9
        return 0.05

    def _advance(self, t, angle) -> float:
        c = self.config
        sign = self.direction
        if self.phase is Phase.SETTLE:
            u = self._settle_step(t, angle)
            if u is not None:
                return u
            if self._wave is not None:
                return self._start_wave(t, angle)
            # The settled samples just before the onset give the fit its initial angle (t <= 0).
            self._onset = t
            pre = [(ts, a) for ts, a in self._settle if ts > t - c.pre_time - 1e-9] or \
                [self._settle[-1]]
            self._record = Record(Segment.STEP, sign, sign * self._amplitude())
            self.records.append(self._record)
            for ts, a in pre:
                self._record.append(ts - t, 0.0, a)
            self._start_angle = float(np.mean([a for _, a in pre]))
            self._enter(Phase.STEP, t)
        if self.phase is Phase.STEP:
            travel = sign * (angle - self._start_angle)
            low, high = self._safety.window
            elapsed = t - self._onset
            rate, lag = self._tangent(elapsed, sign)
            coast = max(rate, 0.0) * max(self._coast_time_after_close(sign),
                                         COAST_LAG_FACTOR * lag)
            edge = (high - angle) if sign > 0 else (angle - low)
            # (1e-9: sample times are sums of periods; a later step must not gain a sample)
            duration = self._duration()
            building = (rate > 0 and elapsed < c.duration_max * c.u_step / self._amplitude()
                        and elapsed < SPAN_LAGS * lag)
            if (elapsed >= duration - 1e-9 and not building) or travel >= c.travel_limit \
                    or coast >= edge:
                if travel < c.motion_threshold:
                    return self.abort(f"no motion: the step in direction {sign:+d} moved the "
                                      f"angle only {travel:.4f} rad in {elapsed:g} s")
                short = elapsed < SPAN_LAGS * lag and elapsed < duration - 1e-9
                factor = (elapsed - lag) / ((SPAN_LAGS - 1.0) * lag) if short else 1.0
                self._close = (travel, rate, factor)
                self._shapes.append((rate, lag))
                self._peak = travel
                self._t_close = t
                self._hold_samples.clear()
                self._record.append(elapsed, 0.0, angle)
                self._enter(Phase.HOLD, t)
                return 0.0
            u = self.valve_for(sign)
            if t > self._onset:
                self._record.append(elapsed, u, angle)
            return u
        if self.phase is Phase.WAVE:
            return self._wave_step(t, angle)
        if self.phase is Phase.HOLD and self._wave is not None:
            return self._wave_hold(t, angle)
        if self.phase is Phase.HOLD:
            # The coast after the close shows the delay and the lag once more (the fit uses it).
            self._record.append(t - self._onset, 0.0, angle)
            travel = sign * (angle - self._start_angle)
            self._peak = max(self._peak, travel)
            self._hold_samples.append((t, angle))
            rate = sign * self._rate(self._hold_samples)
            held = t - self._t_phase
            if held >= c.post_time - 1e-9 and (rate <= 0.1 * self._close[1]
                                              or held >= self._safety.return_timeout):
                self._learn(sign)
                d = c.d_pos if sign > 0 else c.d_neg
                self._start_return(t, d, angle)
            return 0.0
        if self.phase is Phase.RETURN:
            return self._return_step(t, angle)
        return 0.0

    def _next_direction(self, t) -> float:
        if self._t_close is not None and self._wave is None:
            self._after_close = max(self._after_close, t - self._t_close)
        if self._dir_index + 1 >= len(self._directions) and self._wave is None:
            wave = None if self._wave_planned else self._plan_wave(t)
            self._wave_planned = True
            if wave is not None:
                self._wave = wave
                self._directions.append(1)
                self._amps.append(self.config.u_step)
            elif self._another_round(t):
                n = len(tuple(self.config.directions))
                self._directions.extend(self._directions[-n:])
                self._amps.extend([self.config.u_step] * n)
        return super()._next_direction(t)

    # -- the square wave ----------------------------------------------------------------------
    def _plan_wave(self, t: float) -> "Optional[_Wave]":
        """The square wave to run after the steps (`StepConfig.wave`), or None: not enabled,
        not needed, no room in the travel limit (a warning) or in the time left."""
        c = self.config
        if not c.wave or not self.predicted_delay_se() > c.delay_se:
            return None
        rates = {}
        lags = []
        for rec, gain, lag in self._closed_steps():
            rates.setdefault(rec.direction, []).append(gain * c.u_step)
            lags.append(lag)
        if set(rates) != {1, -1}:
            return None
        rate = {sign: float(np.median(r)) for sign, r in rates.items()}
        lag = float(np.median(lags))
        overshoot = max(rate[sign] * self._coast_time_after_close(sign) for sign in rate)
        floor = max(c.motion_threshold, WAVE_NOISE_Z * self.noise_sigma)
        room = c.travel_limit - overshoot
        if room < floor:
            self.warnings.append(
                f"no room for the square wave: its coast ({overshoot:.3f} rad) leaves "
                f"{room:.3f} rad of travel_limit = {c.travel_limit:g} rad for its threshold, "
                f"below {floor:.3f} rad; rounds of steps instead")
            return None
        threshold = min(max(WAVE_THRESHOLD_LAGS * 0.5 * (rate[1] + rate[-1]) * lag, floor),
                        room)
        reserve = WAVE_RESERVE * self._after_close
        left = self._safety.max_duration - (t - self._t0) - reserve
        if left < WAVE_MIN_PERIODS * 4.0 * lag + self._safety.settle_time:
            return None
        return _Wave(threshold=threshold, rate=rate, lag=lag, reserve=reserve)

    def _start_wave(self, t: float, angle: float) -> float:
        c, w = self.config, self._wave
        pre = [(ts, a) for ts, a in self._settle if t - c.pre_time - 1e-9 < ts < t] or \
            [self._settle[-1]]
        w.record = Record(Segment.WAVE, 1, c.u_step)
        self.records.append(w.record)
        for ts, a in pre:
            w.record.append(ts - t, 0.0, a)
        w.onset, w.t_switch, w.sign = t, t, 1
        w.centre = float(np.mean([a for _, a in pre]))
        self._enter(Phase.WAVE, t)
        return self._wave_step(t, angle)

    def _wave_step(self, t: float, angle: float) -> float:
        """Reverse where the angle has passed the centre by the threshold (`WAVE_SWITCH_SAMPLES`
        samples); end at the travel limit, where a half-period runs past `WAVE_HALF_LIMIT` of
        what the steps' rate plans, at the reserve of time, or where the prediction meets
        `StepConfig.delay_se` and `StepConfig.lag_rse`. The prediction is made once a period,
        a delay plus lag after its first reversal, while the command stays as it is; a wave it
        ends closes on the next sample, so the time it takes delays no switch of the valve."""
        c, w = self.config, self._wave
        elapsed = t - w.onset
        if w.ending:
            return self._end_wave(t, angle)
        if abs(angle - w.centre) >= c.travel_limit:
            return self._end_wave(t, angle, f"the square wave reached travel_limit = "
                                               f"{c.travel_limit:g} rad after {elapsed:.0f} s")
        if self._safety.max_duration - (t - self._t0) <= w.reserve:
            return self._end_wave(t, angle)
        planned = 2.0 * w.threshold / w.rate[w.sign] + 2.0 * w.lag
        if t - w.t_switch > WAVE_HALF_LIMIT * planned:
            return self._end_wave(t, angle, f"a half-period of the square wave in direction "
                                            f"{w.sign:+d} lasted {t - w.t_switch:.1f} s, "
                                            f"{WAVE_HALF_LIMIT:g} x the {planned:.2f} s the "
                                            f"steps' rate plans")
        recent = [a for _, a in list(self._recent_samples)[-WAVE_SWITCH_SAMPLES:]]
        if w.sign * (float(np.mean(recent)) - w.centre) >= w.threshold:
            w.sign, w.t_switch = -w.sign, t
            w.checked = w.checked and w.sign < 0
        elif w.sign > 0 and not w.checked and t - w.t_switch >= w.lag:
            w.checked = True
            lag_rse, delay_se = self.predicted_errors()
            w.ending = not (delay_se > c.delay_se or lag_rse > c.lag_rse)
        u = self.valve_for(w.sign, c.u_step)
        w.record.append(elapsed, u, angle)
        return u

    def _end_wave(self, t: float, angle: float, why: str = "", record: bool = True) -> float:
        """Close the valve and coast (`_wave_hold`), with a warning that says `why` if given."""
        w = self._wave
        if record:
            w.record.append(t - w.onset, 0.0, angle)
        w.seconds = t - w.onset
        if why:
            self.warnings.append(f"{why}; the wave ended there")
        self._hold_samples.clear()
        self._enter(Phase.HOLD, t)
        return 0.0

    def _wave_hold(self, t: float, angle: float) -> float:
        """The coast after the square wave, recorded as its end; then the return, and a warning
        where the delay's predicted error is still above `StepConfig.delay_se`."""
        c, w = self.config, self._wave
        w.record.append(t - w.onset, 0.0, angle)
        self._hold_samples.append((t, angle))
        held = t - self._t_phase
        if held >= c.post_time - 1e-9 and (
                abs(self._rate(self._hold_samples)) <= 0.1 * w.rate[w.sign]
                or held >= self._safety.return_timeout):
            lag_rse, delay_se = self.predicted_errors()
            short = [f"{what} is about {value:.{digits}f} {unit}, above {name} = {target:g} "
                     f"{unit}" for what, value, digits, unit, name, target in (
                         ("the delay's standard error", 1e3 * delay_se, 1, "ms", "delay_se",
                          1e3 * c.delay_se),
                         ("the lag's relative standard error", 100 * lag_rse, 1, "%",
                          "lag_rse", 100 * c.lag_rse))
                     if value > target]
            if short:
                self.warnings.append(f"after the steps and {w.seconds:.0f} s of square wave "
                                     + " and ".join(short))
            self._start_return(t, c.d_pos if angle < self._home else c.d_neg, angle)
        return 0.0

    def _another_round(self, t: float) -> bool:
        """True if one more round of steps is due (`StepConfig.delay_se`); a warning where the
        delay's error stays above it."""
        c = self.config
        rounds = len(self._directions) // len(tuple(c.directions))
        se = self.predicted_delay_se()
        if not se > c.delay_se:
            return False
        round_time = (t - self._t0) / rounds
        if rounds >= c.repeats_max:
            why = f"repeats_max = {c.repeats_max} steps per direction"
        elif t - self._t0 + ROUND_TIME_MARGIN * round_time > self._safety.max_duration:
            why = (f"max_duration = {self._safety.max_duration:g} s leaves no time for another "
                   f"round ({round_time:.0f} s each)")
        else:
            return True
        self.warnings.append(f"the delay's standard error is about {1e3 * se:.1f} ms after "
                             f"{rounds} steps per direction, above delay_se = "
                             f"{1e3 * c.delay_se:g} ms: {why}")
        return False

    def predicted_delay_se(self) -> float:
        """Standard error [s] of the delay the steps (and the square wave) recorded so far let
        the fit reach (`StepConfig.delay_se`); 0 on a noiseless sensor, ``inf`` before a step
        closed."""
        return self.predicted_errors()[1]

    def predicted_errors(self) -> tuple:
        """``(lag_rse, delay_se)``: the standard error of the lag, over the lag, and that of
        the delay [s], that the steps (and the square wave) recorded so far let the fit reach
        (`plant_id.lag_standard_errors`; the least favourable of `DELAY_SHARES` of the delay
        plus lag the steps' tangents showed as delay); ``(0, 0)`` on a noiseless sensor,
        ``(inf, inf)`` before a step closed."""
        sigma = self.noise_sigma
        if sigma <= 0.0:
            return 0.0, 0.0
        steps, lags = [], []
        for rec, gain, lag in self._closed_steps():
            steps.append((np.asarray(rec.t), gain, rec.u_lti, rec.close_time()))
            lags.append(lag)
        if not steps:
            return math.inf, math.inf
        waves = []
        w = self._wave
        if w is not None and w.record is not None and len(w.record) > 1:
            rec = w.record
            waves.append((np.asarray(rec.t), rec.held_actuation(), w.rate[1] / rec.u_lti,
                          w.rate[-1] / rec.u_lti))
        total = float(np.median(lags))
        errors = [(tau_se / ((1.0 - share) * total), theta_se)
                  for share in DELAY_SHARES
                  for tau_se, theta_se in [lag_standard_errors(
                      steps, (1.0 - share) * total, share * total, sigma, waves)]]
        return max(e[0] for e in errors), max(e[1] for e in errors)

    def _closed_steps(self):
        """``(record, gain, delay plus lag)`` of each step whose close showed a rate: its rate
        per unit of useful actuation and the time-axis intercept of its tangent."""
        for rec, (rate, lag) in zip(self.records, self._shapes):
            if rate > 0.0 and lag > 0.0:
                yield rec, rate / abs(rec.u_lti), lag

    def _standstill_rate(self, sigma: float, dt: float) -> float:
        """`SafetyConfig.standstill_rate`, and at most `STEP_REST_FRACTION` of the slowest
        rate a step reached so far: a creep left at the onset reads as an early start of the
        response, a delay biased low (`plant_id.fit_steps` fits what is left). Never below
        what the noise lets half the standstill timeout resolve (`STANDSTILL_Z` standard
        errors of the drift), so a noisy sensor waits longer, not forever."""
        s = self._safety
        rate = s.standstill_rate
        if self._slowest is not None:
            n = max(3, int(0.5 * s.standstill_timeout / max(dt, 1e-9)))
            resolvable = STANDSTILL_Z * detection.slope_standard_error(sigma, n, dt)
            rate = min(rate, max(STEP_REST_FRACTION * self._slowest, resolvable))
        return rate

    def _tangent(self, elapsed, sign):
        """Rate [rad/s] and delay plus lag [s] of the step so far, from a least-squares line
        through its last third (at least 20 samples): the rate is its slope, the delay plus lag
        where it crosses the start angle. ``(0, 0)`` before there are enough samples."""
        rec = self._record
        n = len(rec.t)
        k = max(20, n // 3)
        if n < k + 1:
            return 0.0, 0.0
        ts = np.asarray(rec.t[-k:])
        ys = sign * (np.asarray(rec.angle[-k:]) - self._start_angle)
        tm, ym = float(ts.mean()), float(ys.mean())
        tc = ts - tm
        rate = float(tc @ (ys - ym)) / float(tc @ tc)
        if not rate > 0:
            return 0.0, 0.0
        return rate, min(max(tm - ym / rate, 0.0), elapsed)

    def _coast_time_after_close(self, direction: int) -> float:
        """The coast time the steps in `direction` showed; before the first of them, the
        longest any direction showed where that exceeds the prior `SafetyConfig.brake_time`
        (the lag and delay are the vehicle's, whichever way it steers). Also what a return
        allows: a slow vehicle closes the valve earlier instead of overshooting the start
        angle by its coast."""
        own = self._coast_time.get(direction)
        if own is not None:
            return own
        return max([self._safety.brake_time, *self._coast_time.values()])

    def _learn(self, sign) -> None:
        """Keep the longest coast time seen in this direction (travel after the valve closed
        over the rate at closing: delay plus lag, with a 20 % allowance; it replaces the prior
        `SafetyConfig.brake_time`), and shrink the later steps of a step that ended too soon
        (`amplitudes`)."""
        travel, rate, factor = self._close
        self._scale[sign] = self._scale.get(sign, 1.0) * min(1.0, max(0.25, factor))
        if rate > 0:
            self._slowest = rate if self._slowest is None else min(self._slowest, rate)
            seen = 1.2 * (self._peak - travel) / rate
            self._coast_time[sign] = max(self._coast_time.get(sign, 0.0), seen)

    def _recording(self):
        if self._wave is not None and self._wave.record is not None:
            return self._wave.record if self.phase in (Phase.WAVE, Phase.HOLD) else None
        return self._record if self.phase in (Phase.STEP, Phase.HOLD) else None

    def _on_window(self, t, angle) -> float:
        if self.phase is Phase.WAVE:
            # (the sample is recorded already, with the zero sent)
            return self._end_wave(t, angle, f"the square wave reached the window at "
                                            f"{angle:.3f} rad", record=False)
        if self.phase is Phase.STEP:
            self._close, self._peak = (0.0, 0.0, 1.0), 0.0
            self._shapes.append((0.0, 0.0))         # no rate to plan with
            self._hold_samples.clear()
        self._enter(Phase.HOLD, t)
        return 0.0
