"""The controller the node runs, built from its parameter values (no rclpy).

`controller_from_parameters` maps the controller node's parameters (names as it declares them;
`TuningReport.controller_parameters` gives the tuned ones) to the ADRC parameters and the
deadband compensator: the practical inverse (3.5), or the direction-aware hysteresis inverse,
after the per-direction gain scaling; `tunings_of` maps them to a column of
`simulate.batch_closed_loop`. The node, the benches and the replay build it here, so a
simulation runs the compensator the vehicle runs.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, Mapping

from .adrc import AdrcParams
from .deadband import (G_MIN, Deadband, HysteresisInverse, direction_gain, direction_gain_limits,
                       effective_window)
from .simulate import Tunings

__all__ = ["G_MIN", "ScaledInverse", "adrc_params", "compensator", "controller_from_parameters",
           "tunings_of"]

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

    ``u_min``/``u_max`` are the user's output limits. The controller runs within them and within
    the range its direction scaling passes unclipped (``gain_scale_pos``/``_neg``,
    `deadband.direction_gain_limits`): on a side scaled up, a command beyond ``1 / scale``
    would open the valve fully without the anti-windup (2.36) or the observer knowing.

    Raises
    ------
    AdrcError
        A value `AdrcParams` refuses.
    """
    v = {**_ADRC_DEFAULTS, **values}
    low, high = direction_gain_limits(*_gain_scales(values))
    return AdrcParams(order=int(v["order"]), b0=float(v["b0"]), omega_cl=float(v["omega_cl"]),
                      k_eso=float(v["k_eso"]), Ts=float(v["Ts"]),
                      half_gain=bool(v["half_gain"]), u_min=max(float(v["u_min"]), low),
                      u_max=min(float(v["u_max"]), high), input_delay=int(v["input_delay"]))


def _gain_scales(values: Mapping[str, Any]) -> tuple:
    """``(gain_scale_pos, gain_scale_neg)`` of `values` (default 1: no scaling)."""
    return float(values.get("gain_scale_pos", 1.0)), float(values.get("gain_scale_neg", 1.0))


def _compensator_settings(values: Mapping[str, Any]):
    """``(start, stop, g, hysteresis, scales)`` of the compensator parameters in `values`."""
    start = Deadband(float(values["deadband_pos"]), float(values["deadband_neg"]), 1.0)
    stop = Deadband(float(values.get("deadband_stop_pos") or start.d_pos),
                    float(values.get("deadband_stop_neg") or start.d_neg), 1.0)
    g = float(effective_window(float(values["g"]), start.d_pos, start.d_neg))
    hysteresis = bool(values.get("hysteresis_compensation", True))
    return start, stop, g, hysteresis, _gain_scales(values)


def compensator(values: Mapping[str, Any]) -> Callable[[float], float]:
    """The deadband compensator of `values`: ``deadband_pos``, ``deadband_neg``, ``g`` (run
    narrowed to the deadband, `deadband.effective_window`); the stop half-widths
    ``deadband_stop_pos``/``_neg`` (0 or absent: the start ones), ``hysteresis_compensation``
    (default true: the direction-aware inverse), and ``gain_scale_pos``/``_neg`` (default 1).

    Raises
    ------
    DeadbandError
        A half-width or window `Deadband` refuses.
    """
    start, stop, g, hysteresis, scales = _compensator_settings(values)
    if hysteresis:
        inverse = HysteresisInverse(start, stop, g)
    else:
        inverse = lambda u: float(start.practical_inverse(u, g))  # noqa: E731
    if scales == (1.0, 1.0):
        return inverse
    return ScaledInverse(inverse, *scales)


def tunings_of(values: Mapping[str, Any]) -> Tunings:
    """The controller of `values` as one column of `simulate.batch_closed_loop`: the ADRC of
    `adrc_params` and the compensator of `compensator` (valve normalised to 1)."""
    p = adrc_params(values)
    start, stop, g, hysteresis, scales = _compensator_settings(values)
    stops = {"d_stop": stop.d_pos, "d_stop_neg": stop.d_neg} if hysteresis else {}
    return Tunings(order=p.order, b0=p.b0, omega_cl=p.omega_cl, k_eso=p.k_eso,
                   half_gain=p.half_gain, input_delay=p.input_delay, u_min=p.u_min,
                   u_max=p.u_max, d_hat=start.d_pos, d_hat_neg=start.d_neg, g=g,
                   scale_pos=scales[0], scale_neg=scales[1], **stops)


def controller_from_parameters(values: Mapping[str, Any]):
    """``(AdrcParams, compensator)`` of the controller node's parameter `values`."""
    return adrc_params(values), compensator(values)
