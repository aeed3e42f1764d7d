"""Argument checks shared by the core modules: a number is a real number, finite, in range; a
noise seed is a non-negative integer; a config mapping names only fields of its dataclass.

Each module raises its own error type (``PlantError``, ``TuningError``, ...), so the caller
passes it; the message is one line naming the argument and the value given.
"""

from __future__ import annotations

import dataclasses
import math
from numbers import Integral
from typing import Any, Callable, Collection, Mapping, Optional

__all__ = ["real_number", "noise_seed", "fields_from_mapping"]


def real_number(name: str, value: Any, error: Callable[[str], Exception], *,
                lo: Optional[float] = None,
                hi: Optional[float] = None, lo_open: bool = False,
                allow_inf: bool = False) -> float:
    """Return `value` as a float, or raise `error` saying why it is not an admissible `name`.

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    value : object
        A real number (Python or numpy scalar, 0-d array); not a bool, not a string.
    error : callable
        Exception class (or factory) called with the one-line message; the result is raised.
    lo, hi : float, optional
        Bounds: ``value >= lo`` (``> lo`` with `lo_open`) and ``value <= hi``.
    allow_inf : bool
        Accept an infinite value (NaN is never accepted).
    """
    if isinstance(value, (bool, str, bytes)):
        raise error(f"{name} must be a real number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise error(f"{name} must be a real number, got {value!r}") from None
    if math.isnan(v) or (math.isinf(v) and not allow_inf):
        raise error(f"{name} must be finite, got {value!r}")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise error(f"{name} must be {'>' if lo_open else '>='} {lo:g}, got {value!r}")
    if hi is not None and v > hi:
        raise error(f"{name} must be <= {hi:g}, got {value!r}")
    return v


def noise_seed(value: Any, error: Callable[[str], Exception], name: str = "seed") -> int:
    """Return `value` as an int, or raise `error`: a noise seed is a non-negative integer
    (Python or numpy), not a bool."""
    if isinstance(value, bool) or not isinstance(value, Integral) or value < 0:
        raise error(f"{name} must be a non-negative int, got {value!r}")
    return int(value)


def fields_from_mapping(cls, data: Any, error: Callable[[str], Exception], what: str, *,
                        as_is: Collection[str] = (), optional: Collection[str] = ()) -> dict:
    """The keyword arguments of dataclass `cls` in `data` (e.g. parsed YAML), each a
    `real_number` unless named in `as_is` (passed on for the dataclass to check) or in
    `optional` and None; raise `error` for a non-mapping or a key `cls` has no field for.

    `what` names the config in the messages (``"plant config"``: "unknown plant config keys
    [...]; valid keys are [...]").
    """
    if not isinstance(data, Mapping):
        raise error(f"{what} must be a mapping, got {type(data).__name__}")
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise error(f"unknown {what} keys {unknown}; valid keys are {sorted(names)}")
    return {key: value if key in as_is or (key in optional and value is None)
            else real_number(key, value, error) for key, value in data.items()}
