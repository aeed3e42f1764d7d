"""The standstill auto-tuning pipeline: experiment records -> deadband, plant, ADRC settings.

This is the logic of the tuner node, kept free of ROS so it can be tested and benchmarked
directly, and so that a bag replay derives exactly what the vehicle derived:

1. Deadband (thesis 3.4): A-pos on each ramp direction gives the start half-widths; the ramp back
   down gives the stop half-widths (hysteresis, thesis 4.5.4).
2. Plant (thesis 3.6.1, extended): the step in each direction is fitted with the delay-aware model
   ``K e^{-theta s} / (s (tau s + 1))`` so the transport delay is not folded into ``tau``
   (the thesis's Chapter 4 failure); the directions are combined by inverse-variance weighting.
   Once ``theta`` is known the ramp fits are repeated with the command shifted by the delay.
3. Tuning: the thesis rule (Table 3.2) or the delay-aware extension, optionally refined by a
   robust closed-loop search on the identified plant (`tuning_search`).

Every stage checks plausibility and raises `PipelineError` with the stage and a reason, so a
tuner can refuse to publish and keep the previous good tuning.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Callable, Optional

import numpy as np

from . import tuning_rule, tuning_search
from .deadband import PRACTICAL_G, Deadband
from .deadband_id import DeadbandIdentificationError, identify_apos, identify_flow_line
from .experiments import (MAX_STEP_REPEATS, RampConfig, RampExperiment, Segment, StepConfig,
                          StepExperiment)
from .plant import PlantConfig, SteeringPlant
from .plant_id import THETA_MAX, PlantIdentificationError, fit_step, fit_steps
from .tuning_rule import AdrcTuning, TuningError
from .tuning_search import SearchConfig, SearchResult, Uncertainty, compensated

__all__ = [
    "PipelineError",
    "DeadbandResult",
    "PlantResult",
    "TuningReport",
    "RULES",
    "deadband_from_ramp",
    "identify_plant",
    "deadband_from_steps",
    "refine_deadband",
    "identify_standstill",
    "tune",
    "search_model",
    "ramp_response_model",
    "keyed_step_records",
    "significant_delay",
    "run_experiment",
    "identify_offline",
    "identify_standstill_offline",
]

HYSTERESIS_TOL = 0.005
"""Stop half-widths within this of the start half-widths count as no hysteresis [V_max], however
precisely measured: a smaller difference is not worth a second compensator map."""

SIGNIFICANCE_Z = 3.0
"""Two half-widths differ (hysteresis, a flow line off the ramp's value) when they are more than
this many standard errors of their difference apart."""

GAIN_ASYMMETRY_TOL = 0.05
"""Gains of the two directions closer than this fraction of K are taken as one."""

RAMP_DEADBAND_SE = 0.0033
"""Standard error of a ramp half-width [V_max] whose A-pos fit gives none (its spread over 24
ramps of the 4.5.2 plant, ``bench/bench_delay_oracle.py`` section 3a); A-pos fits carry their
own (`deadband_id.profile_se`)."""

RULES = ("thesis", "delay_aware")
"""Names of the tuning rules `tune` accepts."""


class PipelineError(ValueError):
    """A pipeline stage could not produce a trustworthy result.

    Attributes
    ----------
    stage : str
        ``"deadband"``, ``"plant"`` or ``"tuning"``.
    reason : str
        What went wrong, for the operator.
    """

    def __init__(self, stage: str, reason: str):
        super().__init__(f"{stage}: {reason}")
        self.stage = stage
        self.reason = reason


# ------------------------------------------------------------------------------------ deadband
@dataclass(frozen=True)
class DeadbandResult:
    """Identified deadband in normalised valve units (``v_max = 1``).

    Attributes
    ----------
    start : Deadband
        Break-away half-widths (the thesis's deadband).
    stop : Deadband or None
        Release half-widths from the ramp back down, clamped to ``<= start``; None when the
        experiment did not ramp down.
    fits : dict
        The individual A-pos fits keyed ``"start_pos"``, ``"start_neg"``, ``"stop_pos"``,
        ``"stop_neg"``.
    delay_shift : int
        Samples by which the command was shifted against the angle (the identified delay).
    lag_samples : float
        The lag ``tau / Ts`` the A-pos hinge was fitted through (`identify_apos`); 0 where the
        shift also took the lag out (`ramp_response_model`).
    flow_lines : dict
        `FlowLineFit` of the steps per side (``"pos"``/``"neg"``) fused into the half-widths
        (`refine_deadband`); empty when the ramp's values stand alone.
    se : dict
        Standard errors of the half-widths, keyed like `fits`; a missing key counts as
        `RAMP_DEADBAND_SE`.
    """

    start: Deadband
    stop: Optional[Deadband]
    fits: dict = field(default_factory=dict)
    delay_shift: int = 0
    flow_lines: dict = field(default_factory=dict)
    se: dict = field(default_factory=dict)
    lag_samples: float = 0.0

    def standard_error(self, key: str) -> float:
        """Standard error of the half-width `key` (``"start_pos"``, ``"stop_neg"``, ...)."""
        se = self.se.get(key, math.nan)
        return float(se) if math.isfinite(se) and se > 0 else RAMP_DEADBAND_SE

    def hysteresis_on(self, side: str) -> bool:
        """True if the stop half-width of `side` (``"pos"``/``"neg"``) lies significantly below
        its start half-width: by more than `HYSTERESIS_TOL` and `SIGNIFICANCE_Z` standard errors
        of the difference."""
        if self.stop is None:
            return False
        start = self.start.d_pos if side == "pos" else self.start.d_neg
        stop = self.stop.d_pos if side == "pos" else self.stop.d_neg
        se = math.hypot(self.standard_error(f"start_{side}"), self.standard_error(f"stop_{side}"))
        return start - stop > max(HYSTERESIS_TOL, SIGNIFICANCE_Z * se)

    @property
    def hysteresis(self) -> bool:
        """True if a stop deadband was measured and lies significantly below the start
        deadband on either side (`hysteresis_on`)."""
        return self.hysteresis_on("pos") or self.hysteresis_on("neg")

    @property
    def effective_stop(self) -> Deadband:
        """Stop half-widths where the hysteresis is significant (`hysteresis_on`), the start
        half-widths elsewhere: what the compensator and the search model use."""
        pos = self.stop.d_pos if self.hysteresis_on("pos") else self.start.d_pos
        neg = self.stop.d_neg if self.hysteresis_on("neg") else self.start.d_neg
        return Deadband(min(pos, self.start.d_pos), min(neg, self.start.d_neg), 1.0)

    def as_dict(self) -> dict:
        out = {"d_pos": self.start.d_pos, "d_neg": self.start.d_neg,
               "delay_shift_samples": self.delay_shift, "lag_samples": self.lag_samples}
        if self.stop is not None:
            out.update(d_stop_pos=self.stop.d_pos, d_stop_neg=self.stop.d_neg)
        out["fits"] = {k: {"d_hat": f.d_hat, "d_se": f.d_se, "rmse": f.rmse,
                           "n_samples": f.n_samples} for k, f in self.fits.items()}
        out["se"] = {k: self.standard_error(k) for k in ("start_pos", "start_neg", "stop_pos",
                                                         "stop_neg")}
        if self.flow_lines:
            out["flow_lines"] = {side: {"d_hat": f.d_hat, "d_se": f.d_se, "K": f.K,
                                        "K_se": f.K_se, "n_levels": f.n_levels}
                                 for side, f in self.flow_lines.items()}
        return out


def _plain(value):
    """Convert numpy scalars and containers to plain Python for YAML."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _shift(u: np.ndarray, y: np.ndarray, m: int):
    """Pair angle sample ``k + m`` with command ``k``: the angle answers the command m late."""
    if m <= 0:
        return u, y
    if m >= len(u) - 20:
        raise PipelineError("deadband", f"delay shift of {m} samples leaves too few ramp samples")
    return u[:-m], y[m:]


def deadband_from_ramp(records, *, delay_samples: int = 0, lag_samples: float = 0.0,
                       min_segment: int = 10) -> DeadbandResult:
    """Identify start (and stop) half-widths from ramp records (thesis 3.4.2, Appendix B).

    Parameters
    ----------
    records : sequence of Record
        Output of `RampExperiment`; needs one ``RAMP_UP`` record per direction (+1 and -1).
        A direction that is missing takes the other direction's value (symmetric deadband), and
        says so through the fit keys.
    delay_samples : int
        Transport delay in samples; the command is shifted by it before the fit, so the
        identified current is the one that caused the motion, not the one applied when the motion
        became visible.
    lag_samples : float
        The plant's lag ``tau / Ts``: A-pos fits its hinge through the lag (`identify_apos`).
        0 fits the bare hinge.
    min_segment : int
        Smallest number of samples on each side of a breakpoint.

    Raises
    ------
    PipelineError
        With stage ``"deadband"`` if no ramp is usable or a fit fails.
    """
    fits: dict = {}
    for rec in records:
        if rec.segment not in (Segment.RAMP_UP, Segment.RAMP_DOWN):
            continue
        kind = "start" if rec.segment is Segment.RAMP_UP else "stop"
        key = f"{kind}_{'pos' if rec.direction > 0 else 'neg'}"
        _, u, y = rec.arrays()
        # a missing stop current (a ramp back down too short for the shift, or without a
        # breakpoint) only disables the hysteresis compensation
        try:
            u, y = _shift(u, y, int(delay_samples))
        except PipelineError:
            if kind == "start":
                raise
            continue
        try:
            fits[key] = identify_apos(u, y, min_segment=min_segment, lag=lag_samples)
        except DeadbandIdentificationError as exc:
            if kind == "start":
                raise PipelineError("deadband", f"ramp in direction "
                                    f"{rec.direction:+d}: {exc}") from None
            continue
    if "start_pos" not in fits and "start_neg" not in fits:
        raise PipelineError("deadband", "no ramp-up record in the experiment data")
    d_pos = fits.get("start_pos", fits.get("start_neg")).d_hat
    d_neg = fits.get("start_neg", fits.get("start_pos")).d_hat
    for name, d in (("positive", d_pos), ("negative", d_neg)):
        if not 0.0 <= d < 0.95:
            raise PipelineError("deadband", f"implausible {name} half-width {d:.4f} of V_max")
    start = Deadband(d_pos, d_neg, 1.0)
    stop = None
    if "stop_pos" in fits or "stop_neg" in fits:
        # a direction whose ramp back down gave no fit takes the other direction's stop/start
        # ratio, as a missing ramp up takes the other direction's start half-width
        s_pos = min(fits["stop_pos"].d_hat, d_pos) if "stop_pos" in fits else None
        s_neg = min(fits["stop_neg"].d_hat, d_neg) if "stop_neg" in fits else None
        if s_pos is None:
            s_pos = d_pos * (s_neg / d_neg if d_neg > 0 else 1.0)
        if s_neg is None:
            s_neg = d_neg * (s_pos / d_pos if d_pos > 0 else 1.0)
        stop = Deadband(s_pos, s_neg, 1.0)
    return DeadbandResult(start, stop, fits, int(delay_samples),
                          se={k: f.d_se for k, f in fits.items()},
                          lag_samples=float(lag_samples))


# --------------------------------------------------------------------------------------- plant
@dataclass(frozen=True)
class PlantResult:
    """Identified plant ``K e^{-theta s} / (s (tau s + 1))``, directions combined.

    Attributes
    ----------
    K, tau, theta : float
        Inverse-variance weighted estimates over the steps.
    K_se, tau_se, theta_se : float
        Their standard errors.
    fits : dict
        The `StepFit` of each step combined (`_usable_fits`), keyed ``"pos"``/``"neg"`` for
        the first step in each direction and ``"pos_2"``, ``"neg_2"``, ... for the repeats
        (`StepConfig.repeats`).
    notes : tuple of str
        What the fit had to decide (e.g. a direction whose delay and lag were not separable).
    side_gains : dict
        ``{"pos": (K, se), "neg": (K, se)}`` from the steps' flow lines, where they set `K`.
    lag_sum_se : float
        Standard error of ``theta + tau``.
    split_resolved : bool
        False where ``tau`` (and with it the split of ``theta + tau`` into delay and lag) is
        more uncertain than `identify_plant` accepts but the sum is not: the plant is usable
        only by a tuning that is checked across the split's range (`tune` with a search).
    """

    K: float
    tau: float
    theta: float
    K_se: float
    tau_se: float
    theta_se: float
    fits: dict = field(default_factory=dict)
    notes: tuple = ()
    side_gains: dict = field(default_factory=dict)
    lag_sum_se: float = float("nan")
    split_resolved: bool = True

    @property
    def K_by_side(self) -> dict:
        """``{"pos": (K, se), "neg": (K, se)}``: the gain of each direction, from the steps'
        flow lines where they set `K` (`refine_deadband`), else its steps' fits combined (a
        direction without steps is absent)."""
        if self.side_gains:
            return dict(self.side_gains)
        return {side: _combine_fits([f for k, f in self.fits.items() if _side(k) == side], "K")
                for side in sorted({_side(k) for k in self.fits})}

    @property
    def gain_scales(self) -> tuple:
        """``(K / K_+, K / K_-)`` where the gains differ significantly by direction (by more
        than `GAIN_ASYMMETRY_TOL` of K and `SIGNIFICANCE_Z` standard errors), else ``(1, 1)``:
        the command scaling (`deadband.direction_gain`) under which the valve has gain K both
        ways."""
        sides = self.K_by_side
        if set(sides) != {"pos", "neg"}:
            return 1.0, 1.0
        (k_pos, se_pos), (k_neg, se_neg) = sides["pos"], sides["neg"]
        se = math.hypot(se_pos, se_neg) if math.isfinite(se_pos) and math.isfinite(se_neg) \
            else math.inf
        if not abs(k_pos - k_neg) > max(GAIN_ASYMMETRY_TOL * self.K, SIGNIFICANCE_Z * se):
            return 1.0, 1.0
        return self.K / k_pos, self.K / k_neg

    def as_dict(self) -> dict:
        return {"K": self.K, "tau": self.tau, "theta": self.theta, "K_se": self.K_se,
                "tau_se": self.tau_se, "theta_se": self.theta_se,
                "lag_sum_se": self.lag_sum_se, "split_resolved": self.split_resolved,
                "fits": {k: f.as_dict() for k, f in self.fits.items()}}


def _side(key: str) -> str:
    """Direction ``"pos"``/``"neg"`` of a `PlantResult.fits` key (``"pos"``, ``"neg_3"``...)."""
    return key.split("_")[0]


def keyed_step_records(records):
    """``(key, label, record)`` of the step records, keyed as `PlantResult.fits`."""
    seen: dict = {}
    for rec in records:
        if rec.segment is not Segment.STEP:
            continue
        side = "pos" if rec.direction > 0 else "neg"
        seen[side] = repeat = seen.get(side, 0) + 1
        label = f"step in direction {rec.direction:+d}" + (f" (repeat {repeat})"
                                                             if repeat > 1 else "")
        yield (side if repeat == 1 else f"{side}_{repeat}"), label, rec


def wave_input(rec) -> tuple:
    """``(t, y, u)`` of a ``WAVE`` record as `plant_id.fit_steps` takes it: the useful
    actuation held from each sample, the record's amplitude with the sign of the valve
    command (zero where it was closed)."""
    t, _, y = rec.arrays()
    return t, y, rec.held_actuation()


def _combine_fits(fits, name: str):
    """Inverse-variance combination of the StepFit attribute `name` over `fits`: (value, se)."""
    fits = list(fits)
    return _combine([getattr(f, name) for f in fits], [getattr(f, name + "_se") for f in fits])


def _combine(values, ses):
    values = np.asarray(values, float)
    ses = np.asarray(ses, float)
    if len(values) == 1 or not np.all(np.isfinite(ses)) or np.any(ses <= 0):
        return float(np.mean(values)), float(np.max(ses)) if np.all(np.isfinite(ses)) else \
            float("nan")
    w = 1.0 / ses ** 2
    return float(np.sum(w * values) / np.sum(w)), float(1.0 / math.sqrt(np.sum(w)))


def _usable_fits(fits: dict, steps: dict, notes: list) -> dict:
    """The fits whose standard errors are finite and positive (a fit at a parameter bound has
    none); the others are left out of the combination with a note. All of them if none is."""
    def usable(f):
        ses = [f.K_se, f.tau_se] + ([f.theta_se] if f.model == "lag_delay" else [])
        return all(math.isfinite(se) and se > 0 for se in ses)

    kept = {k: f for k, f in fits.items() if usable(f)}
    if not kept:
        return fits
    for key in fits.keys() - kept.keys():
        f = fits[key]
        notes.append(f"{steps[key][0]}: left out of the combination (no standard error: the "
                     f"fit ended at a bound, K {f.K:.4g}, tau {f.tau:.4g} s, theta "
                     f"{f.theta:.3f} s)")
    return kept


SPLIT_FALLBACK_MAX = 0.1
"""Largest delay + lag [s] whose unresolved split falls back to the lag-only fit."""


LAG_SE_FLOOR_SAMPLES = 2
"""A lag (or delay plus lag) is resolved with a standard error of this many samples, whatever
its relative error: below a few samples it cannot be resolved better than about a sample, and
only matters there through the order split."""


def _se_limit(value: float, max_rel_se: float, floor: float) -> float:
    """Largest standard error of `value` accepted: `max_rel_se` of it, or `floor` if larger."""
    return max(max_rel_se * abs(value), floor)


def _known(value: float, se: float, max_rel_se: float, floor: float) -> bool:
    """True if `se` is finite and within `_se_limit`."""
    return math.isfinite(se) and se <= _se_limit(value, max_rel_se, floor)


def _uncertain(fit, max_rel_se: float, Ts: float) -> list:
    """``(name, value, se, floor)`` of the estimates of `fit` whose standard error is too
    large (`floor` as `_se_limit` takes it: `LAG_SE_FLOOR_SAMPLES` for tau)."""
    return [(name, val, se, floor)
            for name, val, se, floor in (("K", fit.K, fit.K_se, 0.0),
                                         ("tau", fit.tau, fit.tau_se, LAG_SE_FLOOR_SAMPLES * Ts))
            if not _known(val, se, max_rel_se, floor)]


def _resolved(fit, max_rel_se: float, Ts: float) -> bool:
    return not _uncertain(fit, max_rel_se, Ts)


def _sum_resolved(plant, max_rel_se: float, Ts: float) -> bool:
    """True if the delay plus lag ``theta + tau`` is known to `max_rel_se` (or
    `LAG_SE_FLOOR_SAMPLES`)."""
    return _known(plant.theta + plant.tau, plant.lag_sum_se, max_rel_se,
                  LAG_SE_FLOOR_SAMPLES * Ts)


def identify_plant(records, *, fit_delay: bool = True, theta_max: float = THETA_MAX,
                   Ts: float = 0.01, max_rel_se: float = 0.25) -> PlantResult:
    """Fit ``K``, ``tau`` (and ``theta``) to the step records.

    With the delay (the default), one lag and one delay are fitted to all steps together, a
    gain per step (`plant_id.fit_steps`), each step with the coast after its valve closed
    (`Record.close_time`), and ``K`` is the steps' gains combined. Without it, each step up to
    its close is fitted alone by the thesis's (3.16)-(3.18) and the fits are combined by
    inverse variance.

    Parameters
    ----------
    records : sequence of Record
        Output of `StepExperiment`; ``STEP`` records carry the nominal useful actuation. A
        ``WAVE`` record (the square wave, `StepConfig.wave`) is fitted with the steps where
        the delay is (`plant_id.fit_steps`): it narrows the lag and delay, its gains are not
        combined into ``K``; the thesis's fit leaves it out.
    fit_delay : bool
        Fit the transport delay (default); False reproduces the thesis's fit (3.16)-(3.18).
    theta_max : float
        Largest delay searched [s].
    Ts : float
        Sample time [s] (delay grid).
    max_rel_se : float
        Reject a plant whose ``K`` standard error exceeds this fraction of the estimate. The
        same bound applies to ``tau`` (or two samples, if larger); with the delay fitted, a
        ``tau`` beyond it is accepted where ``theta + tau`` is within it: the split between
        delay and lag is then reported as unresolved (`PlantResult.split_resolved`), and only a
        tuning search that checks its tuning across the split's range may use the plant.

    Raises
    ------
    PipelineError
        With stage ``"plant"``.
    """
    steps = {}                          # key -> (label, t, y, u_lti, close time)
    for key, label, rec in keyed_step_records(records):
        t, _, y = rec.arrays()
        steps[key] = (label, t, y, rec.u_lti, rec.close_time())
    if not steps:
        raise PipelineError("plant", "no step record in the experiment data")
    waves = [wave_input(rec) for rec in records if rec.segment is Segment.WAVE]

    def check_sides(fitted, failed):
        # A step that cannot be fitted is left out with a note; a direction none of whose steps
        # can be fitted rejects the plant, with its first step's reason.
        for key, reason in failed.items():
            if not any(_side(k) == _side(key) for k in fitted):
                raise PipelineError("plant", reason)
        return [f"left out the {reason}" for reason in failed.values()]

    if not fit_delay:
        fits, failed = {}, {}
        for key, (label, t, y, u, t_close) in steps.items():
            try:
                fits[key] = fit_step(t, y, u, fit_delay=False, theta_max=theta_max, Ts=Ts,
                                     t_close=t_close)
            except PlantIdentificationError as exc:
                failed[key] = f"{label} ({exc.reason}): {exc}"
        notes = check_sides(fits, failed)
        usable = _usable_fits(fits, steps, notes)
        K, K_se = _combine_fits(usable.values(), "K")
        tau, tau_se = _combine_fits(usable.values(), "tau")
        result = PlantResult(K, tau, 0.0, K_se, tau_se, float("nan"), usable, tuple(notes),
                             lag_sum_se=tau_se)
        return _accepted(result, steps, max_rel_se, Ts)

    keys = list(steps)

    def fit_shared(with_delay):
        try:
            joint = fit_steps([step[1:] for step in steps.values()], waves=waves,
                              fit_delay=with_delay, theta_max=theta_max, Ts=Ts)
        except PlantIdentificationError as exc:
            what = "the steps' fit" if exc.step is None else steps[keys[exc.step]][0]
            raise PipelineError("plant", f"{what} ({exc.reason}): {exc}") from None
        fits = {keys[i]: f for i, f in zip(joint.fitted, joint.fits)}
        notes = check_sides(fits, {keys[i]: f"{steps[keys[i]][0]} ({exc.reason}): {exc}"
                                   for i, exc in joint.excluded})
        K, K_se = joint.combined_gain()
        f = joint.fits[0]
        if joint.wave_note:
            notes.append(joint.wave_note)
        return PlantResult(K, f.tau, f.theta, K_se, f.tau_se, f.theta_se, fits, tuple(notes),
                           lag_sum_se=joint.lag_sum_se)

    result = fit_shared(True)
    if result.theta + result.tau <= SPLIT_FALLBACK_MAX and not _resolved(result, max_rel_se, Ts):
        # The split of a short total lag into lag and delay is not identifiable (the lag at its
        # lower bound, or delay and lag trading off within their errors): describe the response
        # by the lag alone, which fits it as well, and say so. Only for short totals: folding a
        # long delay into the lag is the thesis's Chapter 4 failure.
        lag = fit_shared(False)
        if _resolved(lag, max_rel_se, Ts):
            result = replace(lag, notes=lag.notes + (
                f"delay and lag not separable (delay fit theta {result.theta:.3f} s, tau "
                f"{result.tau:.4f} s); used the lag-only fit, tau {lag.tau:.3f} s",))
    return _accepted(result, steps, max_rel_se, Ts)


def _accepted(result: PlantResult, steps: dict, max_rel_se: float, Ts: float) -> PlantResult:
    """`result` if its estimates are resolved (`identify_plant`), else PipelineError."""
    uncertain = _uncertain(result, max_rel_se, Ts)
    if [name for name, *_ in uncertain] == ["tau"] and math.isfinite(result.theta_se) \
            and _sum_resolved(result, max_rel_se, Ts):
        return replace(result, split_resolved=False, notes=result.notes + (
            f"delay and lag not separated: theta {result.theta:.3f} s (standard error "
            f"{result.theta_se:.3f} s) and tau {result.tau:.3f} s (standard error "
            f"{result.tau_se:.3g} s) trade off; their sum {result.theta + result.tau:.3f} s "
            f"(standard error {result.lag_sum_se:.3f} s) is resolved",))
    for name, val, se, floor in uncertain:
        n = len(result.fits)
        over = f" over {n} steps" if n > 1 else f" ({steps[next(iter(result.fits))][0]})"
        if name == "tau" and math.isfinite(result.theta_se):
            name, val, se = "theta + tau", result.theta + result.tau, result.lag_sum_se
        limit = _se_limit(val, max_rel_se, floor)
        raise PipelineError("plant", f"{name} = {val:.4g} is too uncertain{over} (standard "
                            f"error {se:.3g}, at most {limit:.3g} accepted): "
                            + _more_signal(se, limit, result.fits))
    return result


def _more_signal(se: float, limit: float, fits: dict) -> str:
    """What would bring a standard error `se` from the steps `fits` down to `limit`: it falls
    as one over the square root of the steps, so the repeats that would do it, where
    `StepConfig` allows them, else a larger step or a quieter sensor."""
    sides = max(1, len({_side(k) for k in fits}))
    per_side = len(fits) / sides
    if not (math.isfinite(se) and limit > 0):
        needed = math.inf
    else:
        needed = math.ceil(per_side * (se / limit) ** 2)
    if needed <= MAX_STEP_REPEATS:
        return (f"step_experiment repeats {needed} (steps per direction, now "
                f"{per_side:g}) would bring it within that")
    return (f"more than the {MAX_STEP_REPEATS} steps per direction step_experiment repeats "
            "allows would be needed: a larger u_step (the signal grows with it) or a quieter "
            "sensor")


def deadband_from_steps(records, plant: PlantResult) -> dict:
    """Return the valve flow line of each side whose steps ran at two or more currents.

    A step record holds the valve current it sent and, through its fit in `plant`, the steady
    rate it reached: ``K_fit * |u_lti|`` (the fit's gain is per unit of the useful actuation
    the step assumed). `identify_flow_line` puts the line ``rate = a (v - d)`` through them.
    Sides with a single current, a fit without a standard error, or a line without a root below
    the currents are left out.
    """
    rows: dict = {}
    for key, _, rec in keyed_step_records(records):
        fit = plant.fits.get(key)
        if fit is None or not (math.isfinite(fit.K_se) and fit.K_se > 0):
            continue
        t, u, _ = rec.arrays()
        on = (t > 0) & (t < rec.close_time())
        if not np.any(on):
            continue
        u_lti = abs(rec.u_lti)
        rows.setdefault(_side(key), []).append(
            (float(np.median(np.abs(u[on]))), fit.K * u_lti, fit.K_se * u_lti))
    lines = {}
    for side, values in rows.items():
        try:
            lines[side] = identify_flow_line(*zip(*values))
        except DeadbandIdentificationError:
            continue
    return lines


def refine_deadband(deadband: DeadbandResult, plant: PlantResult, lines: dict,
                    z: float = SIGNIFICANCE_Z):
    """Fuse the steps' flow lines with the ramp's half-widths where both agree.

    The flow line starts where the valve passes flow while open: the stop (release) half-width
    of the hysteresis model, the deadband itself without hysteresis. Per side, against the
    ramp's stop half-width where the ramp found hysteresis on that side, else its start one:

    * within `z` standard errors of their difference: one quantity, fused by inverse
      variance (a line ten times as precise as the ramp all but replaces it); without
      hysteresis the fused value is start and stop, with it the stop;
    * significantly below the ramp's start half-width (and no hysteresis found by the ramp):
      the valve releases below where it starts, hysteresis the ramp back down missed; the
      line is the stop half-width;
    * otherwise (above it): the flow is not linear past the deadband; the ramp's value is kept,
      with a note.

    When every side with steps has its line used, ``K`` becomes the lines' rate at full
    valve, ``a (1 - d)`` (the step fits' gains assumed the ramp's half-widths). Returns
    ``(deadband, plant)``.
    """
    if not lines:
        return deadband, plant
    start = {"pos": deadband.start.d_pos, "neg": deadband.start.d_neg}
    stop = ({"pos": deadband.stop.d_pos, "neg": deadband.stop.d_neg}
            if deadband.stop is not None else dict(start))
    se = {k: deadband.standard_error(k) for k in ("start_pos", "start_neg", "stop_pos",
                                                  "stop_neg")}
    used, notes = {}, []
    for side, line in sorted(lines.items()):
        kind = "stop" if deadband.hysteresis_on(side) else "start"
        ramp, ramp_se = (stop if kind == "stop" else start)[side], se[f"{kind}_{side}"]
        gap = line.d_hat - ramp
        limit = z * math.hypot(ramp_se, line.d_se)
        if abs(gap) <= limit:
            fused, fused_se = _combine([ramp, line.d_hat], [ramp_se, line.d_se])
            fused = max(0.0, fused)
            if kind == "stop":
                stop[side], se[f"stop_{side}"] = min(fused, start[side]), fused_se
            else:
                start[side] = stop[side] = fused
                se[f"start_{side}"] = se[f"stop_{side}"] = fused_se
        elif gap < 0 and line.d_hat >= 0.0:
            notes.append(f"{side} side: the steps' flow line starts at {line.d_hat:.4f} of V_max, "
                         f"significantly below the ramp's start half-width {ramp:.4f}: the "
                         "valve releases below where it starts (hysteresis); used as the stop "
                         "half-width")
            stop[side], se[f"stop_{side}"] = line.d_hat, line.d_se
        else:
            notes.append(f"{side} side: the steps' flow line starts at {line.d_hat:.4f} of V_max "
                         f"and the ramp gives {ramp:.4f}, {abs(gap) / limit * z:.1f} standard "
                         "errors apart; kept the ramp's (flow not linear past the deadband?)")
            continue
        used[side] = line
    if not used:
        return deadband, replace(plant, notes=plant.notes + tuple(notes))
    refined = replace(deadband, start=Deadband(start["pos"], start["neg"], 1.0),
                      stop=Deadband(stop["pos"], stop["neg"], 1.0), flow_lines=used, se=se)
    sides = sorted({_side(k) for k in plant.fits})
    if set(sides) <= set(used):
        K, K_se = _combine([used[s].K for s in sides], [used[s].K_se for s in sides])
        plant = replace(plant, K=K, K_se=K_se,
                        side_gains={s: (used[s].K, used[s].K_se) for s in sides})
    return refined, replace(plant, notes=plant.notes + tuple(notes))


def identify_standstill(ramp_records, step_records, *, fit_delay: bool = True,
                        Ts: float = 0.01, deadband: Optional[DeadbandResult] = None):
    """Identify deadband and plant from the ramp and step experiments: what the tuner runs.

    The steps (compensated with the ramp's first half-widths, `deadband` if given) give the
    plant; the ramp is re-fitted with the command shifted by the identified response lag; the
    steps' flow lines then refine the half-widths (`refine_deadband`). ``fit_delay=False`` is
    the thesis's pipeline: no flow line (its lag-only fit of a delayed plant mis-states the
    rates of steps of different length). Returns ``(DeadbandResult, PlantResult)``; raises
    `PipelineError`.
    """
    plant = identify_plant(step_records, fit_delay=fit_delay, Ts=Ts)
    shift, lag = ramp_response_model(plant, Ts)
    if shift > 0 or lag > 0:
        deadband = deadband_from_ramp(ramp_records, delay_samples=shift, lag_samples=lag)
    elif deadband is None:
        deadband = deadband_from_ramp(ramp_records)
    if not fit_delay:
        return deadband, plant
    return refine_deadband(deadband, plant, deadband_from_steps(step_records, plant))


# -------------------------------------------------------------------------------------- tuning
@dataclass(frozen=True)
class TuningReport:
    """Everything the pipeline derived, and the controller settings it implies."""

    deadband: DeadbandResult
    plant: PlantResult
    tuning: AdrcTuning
    rule: str
    g: float = PRACTICAL_G
    Ts: float = 0.01
    warnings: tuple = ()
    search: Optional[SearchResult] = None

    @property
    def deadband_scale(self) -> float:
        """Compensator half-widths over identified half-widths (1 unless the search chose)."""
        return self.search.deadband_scale if self.search is not None else 1.0

    def controller_parameters(self) -> dict:
        """Return the controller node's parameter values (names as the node declares them).

        The compensator half-widths are the identified ones times `deadband_scale`. The stop
        half-widths differ from the start ones only where the hysteresis is significant
        (`DeadbandResult.effective_stop`): switching between two nearly equal maps would only add
        high-frequency steps to the valve current. The output limits ``u_min``/``u_max`` are
        the user's and not tuned: the controller keeps a side scaled up by the gain scaling
        where its command opens the valve fully (`controller_config.adrc_params`).
        """
        stop = self.deadband.effective_stop
        c = self.deadband_scale
        return {
            "order": int(self.tuning.order),
            "b0": float(self.tuning.b0),
            "omega_cl": float(self.tuning.omega_cl),
            "k_eso": float(self.tuning.k_eso),
            "half_gain": bool(self.tuning.half_gain),
            "input_delay": int(getattr(self.tuning, "input_delay", 0)),
            "deadband_pos": float(compensated(self.deadband.start.d_pos, c)),
            "deadband_neg": float(compensated(self.deadband.start.d_neg, c)),
            "deadband_stop_pos": float(compensated(stop.d_pos, c)),
            "deadband_stop_neg": float(compensated(stop.d_neg, c)),
            "g": float(self.g),
            "gain_scale_pos": float(self.plant.gain_scales[0]),
            "gain_scale_neg": float(self.plant.gain_scales[1]),
        }

    def as_dict(self) -> dict:
        """Return a plain, YAML-ready summary."""
        out = {"rule": self.rule, "deadband": self.deadband.as_dict(),
               "plant": self.plant.as_dict(), "controller": self.controller_parameters(),
               "warnings": list(self.warnings)}
        if self.search is not None:
            out["search"] = self.search.as_dict()
        return _plain(out)


def tune(deadband: DeadbandResult, plant: PlantResult, *, rule: str = "delay_aware",
         g: float = PRACTICAL_G, Ts: float = 0.01, search: Optional[SearchConfig] = None,
         noise_sigma: Optional[float] = None,
         search_runner: Optional[Callable[..., SearchResult]] = None) -> TuningReport:
    """Apply a tuning rule to the identified plant, and optionally refine it by search.

    Parameters
    ----------
    rule : {"thesis", "delay_aware"}
        ``"thesis"`` is Table 3.2 on ``(K, tau)`` alone; ``"delay_aware"`` also respects
        ``theta`` and feeds the ESO the delayed command (docs/delay_aware_tuning.md).
    search : SearchConfig, optional
        Refine the rule's tuning by :func:`tuning_search.search_tuning` on the identified plant
        (its deadband, hysteresis, delay, and the noise level), robust to the identification
        uncertainty (three standard errors, at least `Uncertainty()`); None: the rule alone.
    noise_sigma : float, optional
        Sensor noise standard deviation [rad] for the search; default the step fits' residual
        RMS.
    search_runner : callable, optional
        Runs the search, with the signature of `tuning_search.search_tuning` (the default);
        e.g. `tuning_search.search_tuning_in_subprocess` to keep it out of the caller's process.

    Raises
    ------
    PipelineError
        With stage ``"tuning"``.
    """
    if rule not in RULES:
        raise PipelineError("tuning", f"unknown rule {rule!r}; choose one of {RULES}")
    if not plant.split_resolved and search is None:
        raise PipelineError("tuning", f"the split of delay plus lag ({plant.theta:.3f} s + "
                            f"{plant.tau:.3f} s) is unresolved and only the tuning search "
                            "checks a tuning across it: run with the search, or more steps "
                            "(step_experiment repeats) to resolve it")
    warnings = list(plant.notes)
    try:
        if rule == "thesis":
            tuning = tuning_rule.thesis_rule(plant.K, plant.tau)
            if plant.theta > 2 * Ts:
                warnings.append(f"the thesis rule ignores the identified delay of "
                                f"{plant.theta:.3f} s")
        else:
            theta = significant_delay(plant, Ts)
            if theta == 0.0 and plant.theta > 0.0:
                warnings.append(f"identified delay {plant.theta:.3f} s (standard error "
                                f"{plant.theta_se:.3f} s) is not significant; tuned as 0")
            tuning = tuning_rule.delay_aware_rule(plant.K, plant.tau, theta, Ts=Ts)
    except TuningError as exc:
        raise PipelineError("tuning", str(exc)) from None
    scale_pos, scale_neg = plant.gain_scales
    if (scale_pos, scale_neg) != (1.0, 1.0):
        k_side = plant.K_by_side
        warnings.append(f"gain differs by direction (K+ {k_side['pos'][0]:.4g}, K- "
                        f"{k_side['neg'][0]:.4g}); the command is scaled by {scale_pos:.3f} / "
                        f"{scale_neg:.3f} so the valve has gain {plant.K:.4g} both ways")
    result = None
    if search is not None:
        result = _search(deadband, plant, tuning, rule, g, Ts, search, noise_sigma,
                         search_runner or tuning_search.search_tuning)
        if result.from_rule:
            warnings.append(f"tuning search kept the rule's tuning: {result.reason}")
        tuning = result.tuning
    return TuningReport(deadband, plant, tuning, rule, g, Ts, tuple(warnings), result)


def search_model(deadband: DeadbandResult, plant: PlantResult, Ts: float,
                 noise_sigma: Optional[float] = None) -> PlantConfig:
    """Return the identified plant as a `PlantConfig` (normalised valve) for simulation."""
    if noise_sigma is None:
        rmse = [f.rmse for f in plant.fits.values() if math.isfinite(f.rmse)]
        noise_sigma = float(np.sqrt(np.mean(np.square(rmse)))) if rmse else 0.0
    stop = {}
    if deadband.hysteresis:
        stop = {"d_stop_pos": deadband.effective_stop.d_pos,
                "d_stop_neg": deadband.effective_stop.d_neg}
    scale_pos, scale_neg = plant.gain_scales
    gains = {} if scale_pos == scale_neg == 1.0 else {"K": plant.K / scale_pos,
                                                      "K_neg": plant.K / scale_neg}
    return PlantConfig(**{"K": plant.K, **gains}, tau=plant.tau,
                       delay=significant_delay(plant, Ts), d_pos=deadband.start.d_pos,
                       d_neg=deadband.start.d_neg, noise_sigma=noise_sigma, Ts=Ts, **stop)


def _search(deadband, plant, tuning, rule, g, Ts, config, noise_sigma, runner) -> SearchResult:
    try:
        model = search_model(deadband, plant, Ts, noise_sigma)
        unc = Uncertainty.from_fit(plant.K, plant.K_se, plant.theta_se,
                                   lag_sum_se=plant.lag_sum_se)
        n = int(round(model.delay / Ts)) if rule != "thesis" else 0
        extra = {} if plant.gain_scales == (1.0, 1.0) else {"gain_scales": plant.gain_scales}
        return runner(model, tuning, delay_samples=n, g=g, uncertainty=unc, config=config,
                      **extra)
    except ValueError as exc:       # SearchError, and PlantError from the model's values
        raise PipelineError("tuning", f"tuning search failed: {exc}") from None


def significant_delay(plant: PlantResult, Ts: float) -> float:
    """Return the identified delay, or 0 where it is within noise of zero.

    A delay below one sample or below twice its standard error is indistinguishable from none;
    compensating it would only detune a delay-free plant.
    """
    se = plant.theta_se if math.isfinite(plant.theta_se) else 0.0
    return plant.theta if plant.theta >= max(Ts, 2.0 * se) else 0.0


def ramp_response_model(plant: PlantResult, Ts: float) -> tuple:
    """How the ramp's angle answers its command: ``(delay_samples, lag_samples)`` for A-pos.

    The response of ``K e^{-theta s}/(s (tau s + 1))`` to a ramp trails the ramp of the delay-
    free integrator by ``theta + tau`` once the lag transient has decayed (Appendix B.1), but
    a breakpoint lies where that transient starts. Where the split of ``theta + tau`` is
    known and the lag is a sample or more, the command is shifted by the delay and the hinge
    fitted through the lag (`identify_apos`); otherwise (a lag below a sample, a split the
    steps cannot tell, or no delay fitted, the thesis's pipeline whose ``tau`` holds the
    delay) the command is shifted by ``theta + tau``, which removes the bias
    ``alpha (theta + tau)`` of A-pos up to a fraction of ``alpha tau``.
    """
    lag = plant.tau / Ts
    if plant.split_resolved and math.isfinite(plant.theta_se) and lag >= 1.0:
        return int(round(plant.theta / Ts)), float(lag)
    return int(round((plant.theta + plant.tau) / Ts)), 0.0


# ----------------------------------------------------------------------------- offline running
def run_experiment(plant: SteeringPlant, experiment, *, Ts: float = 0.01, t0: float = 0.0,
                   max_samples: int = 10_000_000):
    """Run an experiment against a simulated plant, one sample at a time, as the node does.

    Returns the experiment's records; raises `PipelineError` if it aborted.
    """
    y = plant.measure()
    for k in range(max_samples):
        u = experiment.update(t0 + k * Ts, y)
        if experiment.finished:
            break
        y = plant.step(u)
    if not experiment.done:
        raise PipelineError("experiment", experiment.reason or "did not finish")
    return experiment.records


def identify_offline(plant, *, ramp: RampConfig = RampConfig(),
                     step: StepConfig = StepConfig(), rule: str = "delay_aware",
                     fit_delay: bool = True, seed: Optional[int] = None,
                     g: float = PRACTICAL_G, search: Optional[SearchConfig] = None) -> TuningReport:
    """Run the whole standstill pipeline against a synthetic plant (valve normalised to 1):
    `identify_standstill_offline`, then the rule (and the `search`) gives the controller
    settings. `plant` as there."""
    plant = _simulated(plant)
    deadband, plant_result = identify_standstill_offline(plant, ramp=ramp, step=step,
                                                         fit_delay=fit_delay, seed=seed)
    return tune(deadband, plant_result, rule=rule, g=g, Ts=plant.config.Ts, search=search)


def _simulated(plant) -> SteeringPlant:
    """`plant`, or a `SteeringPlant` of it if it is a `PlantConfig`."""
    return SteeringPlant(plant) if isinstance(plant, PlantConfig) else plant


def identify_standstill_offline(plant, *, ramp: RampConfig = RampConfig(),
                                step: StepConfig = StepConfig(), fit_delay: bool = True,
                                seed: Optional[int] = None):
    """Run the experiments against a synthetic plant and identify it, as the tuner does.

    The ramp identifies the deadband, the steps (compensated with it) identify the plant, the
    ramp is re-fitted with the identified delay, the steps' flow lines refine the half-widths
    (`identify_standstill`). `plant` is a `PlantConfig` (a `SteeringPlant` of it is built) or a
    plant object like `SteeringPlant` (``config``, ``reset(seed=)``, ``measure()``,
    ``step(u)``), which the experiments then drive; `seed` resets it first. Returns
    ``(DeadbandResult, PlantResult)``.
    """
    plant = _simulated(plant)
    if plant.config.v_max != 1.0:
        raise PipelineError("experiment", "identify_offline expects a normalised valve "
                            f"(v_max = 1), got {plant.config.v_max}")
    if seed is not None:
        plant.reset(seed=seed)
    Ts = plant.config.Ts
    ramp_records = run_experiment(plant, RampExperiment(ramp), Ts=Ts)
    deadband = deadband_from_ramp(ramp_records)
    step = StepConfig(**{**step.__dict__, "d_pos": deadband.start.d_pos,
                         "d_neg": deadband.start.d_neg})
    step_records = run_experiment(plant, StepExperiment(step), Ts=Ts)
    return identify_standstill(ramp_records, step_records, fit_delay=fit_delay, Ts=Ts,
                               deadband=deadband)
