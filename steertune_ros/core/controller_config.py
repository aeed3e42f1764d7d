"""The controller the node runs, built from its parameter values (no rclpy).

`controller_from_parameters` maps the controller node's parameters (names as it declares them;
`TuningReport.controller_parameters` gives the tuned ones) to the ADRC parameters and the
deadband compensator: the practical inverse (3.5), or the direction-aware hysteresis inverse,
after the per-direction gain scaling. The node, the benches and the replay build it here, so a
simulation runs the compensator the vehicle runs.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, Mapping

from .adrc import AdrcParams
from .deadband import Deadband, HysteresisInverse, direction_gain

__all__ = ["G_MIN", "ScaledInverse", "adrc_params", "compensator",
           "controller_from_parameters"]

G_MIN = 1e-3     # narrowest practical-inverse window (for a deadband of about zero)

_ADRC_DEFAULTS = {f.name: f.default for f in dataclasses.fields(AdrcParams)
                  if f.default is not dataclasses.MISSING}


class ScaledInverse:
    """The deadband inverse after `direction_gain` (a valve whose gain differs by direction)."""

    def __init__(self, inverse, scale_pos: float, scale_neg: float):
        self.inverse, self.scales = inverse, (scale_pos, scale_neg)

    def reset(self) -> None:
        if hasattr(self.inverse, "reset"):
            self.inverse.reset()

    def __call__(self, u: float) -> float:
        return float(self.inverse(direction_gain(u, *self.scales)))


def adrc_params(values: Mapping[str, Any]) -> AdrcParams:
    """The ADRC parameters of `values` (``order``, ``b0``, ``omega_cl``, ``k_eso``,
    ``half_gain``, ``input_delay``; ``Ts``, ``u_min``, ``u_max`` default as in `AdrcParams`).

    Raises
    ------
    AdrcError
        A value `AdrcParams` refuses.
    """
    v = {**_ADRC_DEFAULTS, **values}
    return AdrcParams(order=int(v["order"]), b0=float(v["b0"]), omega_cl=float(v["omega_cl"]),
                      k_eso=float(v["k_eso"]), Ts=float(v["Ts"]),
                      half_gain=bool(v["half_gain"]), u_min=float(v["u_min"]),
                      u_max=float(v["u_max"]), input_delay=int(v["input_delay"]))


def compensator(values: Mapping[str, Any]) -> Callable[[float], float]:
    """The deadband compensator of `values`: ``deadband_pos``, ``deadband_neg``, ``g``; the
    stop half-widths ``deadband_stop_pos``/``_neg`` (0 or absent: the start ones),
    ``hysteresis_compensation`` (default true: the direction-aware inverse), and
    ``gain_scale_pos``/``_neg`` (default 1).

    Raises
    ------
    DeadbandError
        A half-width or window `Deadband` refuses.
    """
    start = Deadband(float(values["deadband_pos"]), float(values["deadband_neg"]), 1.0)
    stop = Deadband(float(values.get("deadband_stop_pos") or start.d_pos),
                    float(values.get("deadband_stop_neg") or start.d_neg), 1.0)
    # (3.5) with a window wider than the deadband adds a deadband of its own (at d = 0 it
    # maps |u| <= g to zero); narrowing the window to the deadband keeps the map linear.
    g = min(float(values["g"]), max(min(start.d_pos, start.d_neg), G_MIN))
    if bool(values.get("hysteresis_compensation", True)):
        inverse = HysteresisInverse(start, stop, g)
    else:
        inverse = lambda u: float(start.practical_inverse(u, g))  # noqa: E731
    scales = (float(values.get("gain_scale_pos", 1.0)), float(values.get("gain_scale_neg", 1.0)))
    if scales == (1.0, 1.0):
        return inverse
    return ScaledInverse(inverse, *scales)


def controller_from_parameters(values: Mapping[str, Any]):
    """``(AdrcParams, compensator)`` of the controller node's parameter `values`."""
    return adrc_params(values), compensator(values)
