"""Compare a replayed tuning (and replayed experiment data) with the recorded one.

Replay on the same code reproduces a recording to rounding; the tolerances below say how far a
value may move before it counts as a regression. They are sized to what matters on the
vehicle, far above numerical noise (BLAS or scipy versions), well below what a change of the
algorithms gives: the deadband to 0.2 % of V_max, K to 1 %, tau to 2 %, the delay to 5 ms, the
controller gains to 1 %, and integers (order, delay samples) and flags exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.experiments import RECORD_FIELDS

__all__ = ["Tolerance", "Deviation", "TOLERANCES", "compare_summaries", "compare_data",
           "parse_tolerance", "summary_value"]


@dataclass(frozen=True)
class Tolerance:
    """How far a value may move: ``|new - old| <= abs + rel * |old|``; exact if both are 0."""

    abs: float = 0.0
    rel: float = 0.0

    def allows(self, old, new) -> bool:
        if isinstance(old, bool) or isinstance(new, bool) or isinstance(old, str):
            return old == new
        old, new = float(old), float(new)
        if math.isnan(old) or math.isnan(new):
            return math.isnan(old) and math.isnan(new)
        return abs(new - old) <= self.abs + self.rel * abs(old)

    def __str__(self) -> str:
        parts = ([f"{self.abs:g}"] if self.abs else []) + \
            ([f"{100 * self.rel:g}%"] if self.rel else [])
        return " + ".join(parts) or "exact"


TOLERANCES = {
    "deadband.d_pos": Tolerance(abs=0.002),
    "deadband.d_neg": Tolerance(abs=0.002),
    "deadband.d_stop_pos": Tolerance(abs=0.002),
    "deadband.d_stop_neg": Tolerance(abs=0.002),
    "deadband.delay_shift_samples": Tolerance(),
    "deadband.lag_samples": Tolerance(rel=0.02),
    "plant.K": Tolerance(rel=0.01),
    "plant.tau": Tolerance(rel=0.02),
    "plant.theta": Tolerance(abs=0.005),
    "controller.order": Tolerance(),
    "controller.b0": Tolerance(rel=0.01),
    "controller.omega_cl": Tolerance(rel=0.01),
    "controller.k_eso": Tolerance(rel=0.01),
    "controller.half_gain": Tolerance(),
    "controller.input_delay": Tolerance(),
    "controller.deadband_pos": Tolerance(abs=0.002),
    "controller.deadband_neg": Tolerance(abs=0.002),
    "controller.deadband_stop_pos": Tolerance(abs=0.002),
    "controller.deadband_stop_neg": Tolerance(abs=0.002),
    "controller.g": Tolerance(),
    "controller.gain_scale_pos": Tolerance(rel=0.01),
    "controller.gain_scale_neg": Tolerance(rel=0.01),
    "search.from_rule": Tolerance(),
    "search.deadband_scale": Tolerance(abs=1e-9),
    "rule": Tolerance(),
}
"""Compared value (``section.key`` of the tuner summary) -> tolerance."""

DATA_TOLERANCE = 1e-9
"""Replayed experiment data must equal the recorded data (same samples, same commands)."""


@dataclass(frozen=True)
class Deviation:
    """One compared value."""

    name: str
    recorded: object
    replayed: object
    tolerance: Tolerance
    ok: bool

    def describe(self) -> str:
        mark = "ok  " if self.ok else "MOVED"
        moved = ""
        if not self.ok and _numeric(self.recorded) and _numeric(self.replayed):
            delta = float(self.replayed) - float(self.recorded)
            rel = f", {100 * delta / abs(float(self.recorded)):+.2f}%" \
                if float(self.recorded) else ""
            moved = f"  moved by {delta:+.6g}{rel}"
        return (f"{mark} {self.name:30s} recorded {_fmt(self.recorded):>12s}  replayed "
                f"{_fmt(self.replayed):>12s}  tolerance {self.tolerance}{moved}")


def _numeric(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _fmt(value) -> str:
    if value is None:
        return "missing"
    if _numeric(value) and not isinstance(value, int):
        return f"{value:.6g}"
    return str(value)


def summary_value(summary: dict, name: str):
    """The value at dotted `name` (e.g. ``plant.K``), None where a level is missing or not a
    mapping."""
    value = summary
    for part in name.split("."):
        if not isinstance(value, dict) or part not in value:
            return None
        value = value[part]
    return value


def compare_summaries(recorded: dict, replayed: dict,
                      tolerances: dict | None = None) -> list[Deviation]:
    """Compare every value of `tolerances` present in the recorded summary.

    A value the recording has and the replay lacks is a deviation; values the recording lacks
    (older bags, no hysteresis) are skipped.
    """
    tolerances = TOLERANCES if tolerances is None else tolerances
    out = []
    for name, tol in tolerances.items():
        old = summary_value(recorded, name)
        if old is None:
            continue
        new = summary_value(replayed, name)
        out.append(Deviation(name, old, new, tol, new is not None and tol.allows(old, new)))
    return out


def compare_data(name: str, recorded: np.ndarray, replayed) -> list[Deviation]:
    """Compare replayed experiment data with the recorded array, column by column."""
    if replayed is None:
        return [Deviation(f"{name}.samples", int(len(recorded)), None, Tolerance(), False)]
    replayed = np.asarray(replayed, dtype=float)
    out = [Deviation(f"{name}.samples", int(len(recorded)), int(len(replayed)), Tolerance(),
                     len(recorded) == len(replayed))]
    if len(recorded) != len(replayed):
        return out
    for i, column in enumerate(RECORD_FIELDS):
        old, new = recorded[:, i], replayed[:, i]
        both_nan = np.isnan(old) & np.isnan(new)   # u_lti is NaN where it does not apply
        diff = np.where(both_nan, 0.0, np.abs(old - new))
        worst = float(np.max(np.nan_to_num(diff, nan=np.inf))) if len(old) else 0.0
        tol = Tolerance(abs=DATA_TOLERANCE)
        out.append(Deviation(f"{name}.{column} (max |diff|)", 0.0, worst, tol,
                             worst <= DATA_TOLERANCE))
    return out


def parse_tolerance(text: str) -> tuple[str, Tolerance]:
    """Parse ``name=ABS`` or ``name=REL%`` (command-line override)."""
    name, sep, value = text.partition("=")
    if not sep or name not in TOLERANCES:
        raise ValueError(f"tolerance must be NAME=VALUE or NAME=VALUE% with NAME one of "
                         f"{', '.join(TOLERANCES)}; got {text!r}")
    try:
        if value.endswith("%"):
            tol = Tolerance(rel=float(value[:-1]) / 100.0)
        else:
            tol = Tolerance(abs=float(value))
    except ValueError:
        raise ValueError(f"tolerance value of {name} is not a number: {value!r}") from None
    if not (math.isfinite(tol.abs) and math.isfinite(tol.rel)) or tol.abs < 0 or tol.rel < 0:
        raise ValueError(f"tolerance of {name} must be finite and >= 0")
    return name, tol
