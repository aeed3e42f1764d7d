"""The safety parameters every node that moves or guards the valve declares alike.

The articulation window is one source for three parameters (``angle_min``, ``angle_max``,
``margin``): the bridge's hard window, the controller's angle and reference plausibility and the
experiments' window all read them, and one ``/**`` block of the parameter file sets them for
every node. They are read-only: a running stack cannot be talked into a wider window. The
safety timeouts (the bridge's ``cmd_timeout`` and ``sensor_timeout``, the commanders'
``angle_timeout``) may only be lowered at run time (`loosened`).
"""

from __future__ import annotations

import math


from ..canbus.supervisor import Window
from .base import float_descriptor

__all__ = ["ANGLE_TIMEOUT", "V_MAX_MA", "WINDOW_PARAMS", "declare_window", "loosened", "window_of"]

ANGLE_TIMEOUT = 0.1
"""Age [s] past which a commander (controller, experiment) no longer trusts the angle: ten
sensor periods at 100 Hz (parameter ``angle_timeout``)."""

V_MAX_MA = 550.0
"""Valve current of a normalised command of 1 [mA] unless ``v_max_ma`` says otherwise (the
thesis vehicle's; a real vehicle's goes in the parameter file)."""

WINDOW_PARAMS = {
    "angle_min": (-0.7, "Mechanical articulation range, lower end [rad]", -3.2, 0.0),
    "angle_max": (0.7, "Mechanical articulation range, upper end [rad]", 0.0, 3.2),
    "margin": (0.1, "Distance kept from the mechanical range [rad]", 0.0, 1.0),
}


def declare_window(node) -> None:
    """Declare the window parameters on `node` (read-only, with ranges)."""
    for name, (default, description, lo, hi) in WINDOW_PARAMS.items():
        node.declare_parameter(name, default, float_descriptor(description, lo, hi,
                                                               read_only=True))


def window_of(node) -> Window:
    """The window `node` was started with (raises ValueError if it leaves no room)."""
    return Window(*(float(node.get_parameter(name).value) for name in WINDOW_PARAMS))


def loosened(node, params, names) -> str:
    """Why a run-time change of `params` would loosen a safety timeout in `names` ('' if none).

    A non-finite value counts as loosening.
    """
    for param in params:
        if param.name not in names:
            continue
        current = node.get_parameter(param.name).value
        if not math.isfinite(param.value) or param.value > current:
            return (f"{param.name} is a safety timeout: it may only be lowered at run time "
                    f"(now {current} s, asked {param.value})")
    return ""
