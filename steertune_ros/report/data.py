"""What a run report shows, taken from a bag's own topics (no rclpy, no re-simulation).

`load_report_data` reads a bag the recorder wrote (any run: tuned, validated, failed or
interrupted) into a `ReportData`: the verdict, the tuner's summary and the validation result
as recorded, every ramp and step as the experiments recorded them, the sweep as the controller
published it, the last diagnostics (with the CAN bridge's control-step latency histogram) and
the vehicle the bridge was configured for. The figures and the tests take their arrays from
here, so a report made later from the bag equals the one made at the end of the run.

Model curves beside the measurements are the recorded identification evaluated, not a
simulation: the A-pos hinge at the recorded half-width (`deadband_id.apos_fitted`) and each
step's fitted response (`plant_id.step_response` with the recorded K, tau and theta).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..bag.reader import BagReader, load_yaml
from ..bag.writer import BagError
from ..canbus import latency
from ..core.deadband_id import DeadbandIdentificationError, apos_fitted
from ..core.experiments import (ExperimentError, Segment, array_from_message,
                                records_from_array)
from ..core.metrics import validation_misses
from ..core.pipeline import keyed_step_records
from ..core.plant_id import step_response
from ..core.reference import SineSweep
from ..replay.inspect_bag import last_message, phases
from ..replay.recording import (EXPERIMENTS, TUNED_STATUSES, ReplayError, check_config,
                                check_summary, check_validation)
from ..topics import (BRIDGE_CONFIG_TOPIC, BRIDGE_STATUS_NAME, CONTROLLER_OUTPUT_TOPIC,
                      RAMP_DATA_TOPIC, STEP_DATA_TOPIC, TUNER_STATUS_TOPIC,
                      TUNER_SUMMARY_TOPIC, VALIDATION_TOPIC, TunerStatus)

__all__ = ["Verdict", "RampSeries", "StepSeries", "SweepSeries", "SearchSeries", "ReportData",
           "load_report_data"]

DIAGNOSTICS_TOPIC = "/diagnostics"


@dataclass(frozen=True)
class Verdict:
    """The run's outcome: `kind` one of ``validated``, ``not_validated``, ``tuned`` (no
    sweep ran), ``not_tuned``; `text` one line; `reason` why it is not better."""

    kind: str
    text: str
    reason: str = ""


@dataclass(frozen=True)
class RampSeries:
    """One ramp record: the valve command (normalised, signed) and the angle, as recorded.

    `shift` is the delay in samples the tuner paired the angle with the command by, `lag`
    the lag it fitted the hinge through; `half_width` the recorded half-width of this record
    (None if the tuner had none) and `fitted` the A-pos model at it, aligned with
    ``angle[shift:]`` against ``u_valve[:len(u_valve) - shift]`` (None without a half-width).
    """

    kind: str                     # "start" (ramp up) or "stop" (ramp back down)
    direction: int
    t: np.ndarray
    u_valve: np.ndarray
    angle: np.ndarray
    shift: int = 0
    lag: float = 0.0
    half_width: Optional[float] = None
    half_width_se: Optional[float] = None
    fitted: Optional[np.ndarray] = None

    def paired(self):
        """``(u_valve, angle)`` with the angle paired to the command that caused it."""
        m = self.shift if 0 < self.shift < self.u_valve.size else 0
        return (self.u_valve[:self.u_valve.size - m], self.angle[m:])


@dataclass(frozen=True)
class StepSeries:
    """One step record: time from the onset, command and angle, and the fitted response
    (``angle[t <= 0]``'s mean plus `plant_id.step_response`) where the tuner fitted it."""

    key: str
    direction: int
    u_lti: float
    t: np.ndarray
    u_valve: np.ndarray
    angle: np.ndarray
    fit: dict = field(default_factory=dict)
    model: Optional[np.ndarray] = None


@dataclass(frozen=True)
class SweepSeries:
    """The validation sweep as the controller published it (``/controller/output``)."""

    t: np.ndarray
    reference: np.ndarray
    angle: np.ndarray
    u_comp: np.ndarray
    u_valve: np.ndarray
    f_ref_max: float


@dataclass(frozen=True)
class SearchSeries:
    """The tuning search as the tuner recorded it (`tuning_search.SearchResult`): the nominal
    NRMSE over the (k_ESO, omega_CL) grid (NaN where every candidate saturated), and the rows
    ``omega_cl, k_eso, nrmse_nominal, nrmse_mean, nrmse_worst, qualified`` of the tunings
    checked on the perturbed plants (the rule's first); `chosen` the applied (omega_CL,
    k_ESO)."""

    omega_cl: np.ndarray
    k_eso: np.ndarray
    nrmse: np.ndarray
    checked: np.ndarray
    chosen: tuple


@dataclass(frozen=True)
class ReportData:
    """Everything a report shows, from one bag (`bridge`: the CAN bridge's parameters as
    recorded; `latency`: its control-step latency histogram from the last diagnostics)."""

    path: str
    duration: float
    verdict: Verdict
    summary: Optional[dict]
    validation: Optional[dict]
    phases: dict
    ramps: tuple
    steps: tuple
    sweep: Optional[SweepSeries]
    diagnostics: dict
    search: Optional[SearchSeries] = None
    notes: tuple = ()
    vehicle: str = ""
    start: float = 0.0            # the first message's log time [s on the recording clock]
    bridge: dict = field(default_factory=dict)
    latency: Optional[latency.LatencyHistogram] = None


def _records(reader: BagReader, topic: str, notes: list) -> list:
    _, msg = last_message(reader, topic)
    if msg is None:
        return []
    try:
        return records_from_array(array_from_message(msg))
    except ExperimentError as exc:
        notes.append(f"{topic}: {exc}")
        return []


def _fits(summary: Optional[dict], section: str) -> dict:
    fits = ((summary or {}).get(section) or {}).get("fits") or {}
    return fits if isinstance(fits, dict) else {}


def _number(value) -> Optional[float]:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _ramps(records, summary: Optional[dict], notes: list) -> tuple:
    deadband = (summary or {}).get("deadband") or {}
    shift = int(_number(deadband.get("delay_shift_samples")) or 0)
    lag = _number(deadband.get("lag_samples")) or 0.0
    fits = _fits(summary, "deadband")
    out = []
    for rec in records:
        if rec.segment not in (Segment.RAMP_UP, Segment.RAMP_DOWN):
            continue
        kind = "start" if rec.segment is Segment.RAMP_UP else "stop"
        t, u, y = rec.arrays()
        fit = fits.get(f"{kind}_{'pos' if rec.direction > 0 else 'neg'}") or {}
        d, se = _number(fit.get("d_hat")), _number(fit.get("d_se"))
        series = RampSeries(kind, rec.direction, t, u, y, shift, lag, d, se)
        fitted = None
        if d is not None and d > 0:
            pu, py = series.paired()
            try:
                fitted = apos_fitted(pu, py, d, lag=lag)
            except DeadbandIdentificationError as exc:
                notes.append(f"{kind} ramp {rec.direction:+d}: no model curve ({exc})")
        out.append(RampSeries(kind, rec.direction, t, u, y, shift, lag, d, se, fitted))
    return tuple(out)


def _steps(records, summary: Optional[dict], notes: list) -> tuple:
    fits = _fits(summary, "plant")
    out = []
    for key, _, rec in keyed_step_records(records):
        t, u, y = rec.arrays()
        fit = fits.get(key) or {}
        values = {k: _number(fit.get(k)) for k in ("K", "tau", "theta")}
        model = None
        if values["K"] is not None and values["tau"] and values["tau"] > 0:
            y0 = float(np.mean(y[t <= 0])) if np.any(t <= 0) else float(y[0])
            try:
                model = y0 + step_response(t, values["K"], values["tau"], rec.u_lti,
                                           max(values["theta"] or 0.0, 0.0), rec.close_time())
            except ValueError as exc:
                notes.append(f"step {key}: no model curve ({exc})")
        out.append(StepSeries(key, rec.direction, float(rec.u_lti), t, u, y,
                              {k: v for k, v in fit.items() if _number(v) is not None},
                              model))
    return tuple(out)


def _sweep(reader: BagReader, validation: Optional[dict], t_validation: Optional[float]):
    """The controller's output over the sweep the validation result scored."""
    if validation is None or t_validation is None or CONTROLLER_OUTPUT_TOPIC not in reader.topics:
        return None
    duration = _number(validation.get("duration"))
    if duration is None or duration <= 0:
        return None
    rows = []
    for bag_msg, msg in reader.decoded(CONTROLLER_OUTPUT_TOPIC):
        if bag_msg.log_time_ns * 1e-9 > t_validation:
            break
        data = list(msg.data)
        if len(data) >= 5:
            rows.append(data[:5])
    if not rows:
        return None
    a = np.asarray(rows, dtype=float)
    a = a[np.all(np.isfinite(a), axis=1)]
    a = a[a[:, 0] >= a[-1, 0] - duration - 1e-9] if a.size else a
    if a.shape[0] < 2:
        return None
    f_ref_max = _number(validation.get("f_ref_max")) or SineSweep().f_ref_max
    return SweepSeries(a[:, 0] - a[0, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], f_ref_max)


def _search(summary: Optional[dict], notes: list) -> Optional[SearchSeries]:
    """The recorded search, checked for shape (an older tuner recorded none)."""
    search = (summary or {}).get("search") or {}
    land = search.get("landscape") or {}
    if not land or "checked" not in search:
        return None
    try:
        omega = np.asarray(land["omega_cl"], dtype=float)
        k_eso = np.asarray(land["k_eso"], dtype=float)
        nrmse = np.asarray([[np.nan if v is None else v for v in row] for row in land["nrmse"]],
                           dtype=float)
        checked = np.asarray(search["checked"], dtype=float).reshape(-1, 6)
        controller = summary.get("controller") or {}
        chosen = (float(controller["omega_cl"]), float(controller["k_eso"]))
    except (KeyError, TypeError, ValueError) as exc:
        notes.append(f"tuning search: not plotted ({type(exc).__name__}: the recorded search "
                     "does not have the tuner's structure)")
        return None
    if nrmse.shape != (k_eso.size, omega.size) or not checked.size:
        notes.append("tuning search: not plotted (the grid does not match its axes)")
        return None
    return SearchSeries(omega, k_eso, nrmse, checked, chosen)


def _diagnostics(reader: BagReader) -> dict:
    """Name -> {key: value} of each status in the last /diagnostics array that named it."""
    out: dict = {}
    if DIAGNOSTICS_TOPIC not in reader.topics:
        return out
    for _, msg in reader.decoded(DIAGNOSTICS_TOPIC):
        for status in msg.status:
            out[str(status.name)] = {"level": int(status.level),   # a byte decodes as int
                                     "message": str(status.message),
                                     **{str(kv.key): str(kv.value) for kv in status.values}}
    return out


def _bridge_parameters(reader: BagReader, notes: list) -> Optional[dict]:
    """The CAN bridge's parameters as it recorded them (None if the bag has none)."""
    _, msg = last_message(reader, BRIDGE_CONFIG_TOPIC)
    if msg is None:
        return None
    try:
        config = check_config(load_yaml(msg.data, BRIDGE_CONFIG_TOPIC), BRIDGE_CONFIG_TOPIC,
                              started=False)
    except (BagError, ReplayError) as exc:
        notes.append(str(exc))
        return None
    if config.get("parameters") is None:
        notes.append(f"{BRIDGE_CONFIG_TOPIC} has no parameters")
        return None
    return dict(config["parameters"])


def _vehicle(bridge: Optional[dict]) -> str:
    """The bridge's ``vehicle_name``, else what bus it ran on."""
    if bridge is None:
        return "not recorded (no readable bridge configuration in the bag)"
    name = bridge.get("vehicle_name")
    if isinstance(name, str) and name.strip():
        return name.strip()
    return (f"unnamed (can_bridge vehicle_name not set), on {bridge.get('interface', '?')} "
            f"channel {bridge.get('channel', '?')}")


def _latency(diagnostics: dict, notes: list):
    """The bridge's control-step latency histogram from its last diagnostics."""
    text = (diagnostics.get(BRIDGE_STATUS_NAME) or {}).get(latency.HISTOGRAM_KEY)
    if text is None:
        return None
    try:
        histogram = latency.decode(text)
    except ValueError as exc:
        notes.append(f"control-step latency: not plotted ({exc})")
        return None
    return histogram if histogram.total else None


def _verdict(summary, validation, run_phases, tuner_message, controlled: bool) -> Verdict:
    status = (summary or {}).get("status")
    if status not in TUNED_STATUSES:
        reason = (summary or {}).get("reason") or ""
        if not reason:
            for name in EXPERIMENTS:
                for _, phase, _, why in run_phases.get(name, []):
                    if phase == "aborted" and why:
                        reason = f"{name}: {why}"
        if not reason and (summary or {}).get("stage") == "deadband" and status == TunerStatus.OK:
            reason = "the run ended after the ramp (deadband identified) before the steps' result"
        if not reason:
            reason = tuner_message or "the run ended before the tuner reported a result"
        return Verdict("not_tuned", "not tuned", reason)
    applied = status == TunerStatus.APPLIED
    why = "" if applied else (summary.get("reason") or status.replace("_", " "))
    if validation is None:
        if controlled:
            return Verdict("tuned", "tuned, validation sweep not finished",
                           why or "the run ended while the controller ran the sweep")
        return Verdict("tuned", "tuned" + ("" if applied else ", not applied")
                       + ", no validation sweep", why)
    misses = validation_misses(validation)
    if not misses:
        return Verdict("validated", "tuned and validated", why)
    return Verdict("not_validated", "tuned, validation missed", "; ".join(misses))


def load_report_data(path, *, recover: bool = False) -> ReportData:
    """Read the bag at `path` into a `ReportData`.

    Raises
    ------
    BagError
        The bag cannot be read, or its tuner summary does not have the structure the nodes
        write (reason ``"invalid"``).
    """
    reader = BagReader(path, recover=recover)
    notes: list = []
    _, summary_msg = last_message(reader, TUNER_SUMMARY_TOPIC)
    t_validation, validation_msg = last_message(reader, VALIDATION_TOPIC)
    try:
        summary = None if summary_msg is None else \
            check_summary(load_yaml(summary_msg.data, TUNER_SUMMARY_TOPIC))
        validation = None if validation_msg is None else \
            check_validation(load_yaml(validation_msg.data, VALIDATION_TOPIC))
    except ReplayError as exc:
        raise BagError(str(exc), "invalid") from None
    run_phases = {name: phases(reader, name) for name in EXPERIMENTS}
    _, tuner_status = last_message(reader, TUNER_STATUS_TOPIC)
    tuner_message = str(tuner_status.message) if tuner_status is not None else ""
    ramps = _ramps(_records(reader, RAMP_DATA_TOPIC, notes), summary, notes)
    steps = _steps(_records(reader, STEP_DATA_TOPIC, notes), summary, notes)
    diagnostics = _diagnostics(reader)
    bridge = _bridge_parameters(reader, notes)
    step_latency = _latency(diagnostics, notes)
    search = _search(summary, notes)
    return ReportData(
        path=str(path), duration=reader.duration * 1e-9,
        verdict=_verdict(summary, validation, run_phases, tuner_message,
                         reader.message_counts.get(CONTROLLER_OUTPUT_TOPIC, 0) > 0),
        summary=summary, validation=validation, phases=run_phases, ramps=ramps, steps=steps,
        sweep=_sweep(reader, validation, t_validation), diagnostics=diagnostics,
        search=search, vehicle=_vehicle(bridge), start=(reader.start_ns or 0) * 1e-9,
        bridge=bridge or {}, latency=step_latency,
        notes=tuple(notes))
