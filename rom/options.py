"""Checks of the numeric options of the public functions (evaluate, simulate, the CLIs):
one message form naming the option, the value and the valid range."""

from __future__ import annotations

import math
from typing import Any

from rom.errors import WorkbenchError


class InvalidOptionError(WorkbenchError, ValueError):
    """A numeric option is of the wrong type or outside its range."""


def number_option(name: str, value: Any, lo: float, hi: float = math.inf, *,
                  integer: bool = False, lo_open: bool = False, unit: str = "") -> float | int:
    """`value` as a float (int when `integer`) if it is a finite real number in [lo, hi]
    ((lo, hi] when lo_open); otherwise InvalidOptionError."""
    left = "(" if lo_open else "["
    valid = f"{left}{lo:g}, {hi:g}]" + (f" {unit}" if unit else "")
    kind = "a whole number" if integer else "a finite number"
    if isinstance(value, bool) or not isinstance(value, (int, float)) and not hasattr(
            value, "__float__") or isinstance(value, complex):
        raise InvalidOptionError(f"{name}={value!r} must be {kind} in {valid}")
    try:
        x = float(value)
    except (OverflowError, TypeError, ValueError):
        raise InvalidOptionError(f"{name}={value!r} must be {kind} in {valid}") from None
    if not math.isfinite(x) or (integer and x != round(x)):
        raise InvalidOptionError(f"{name}={value!r} must be {kind} in {valid}")
    if x < lo or (lo_open and x == lo) or x > hi:
        raise InvalidOptionError(f"{name}={value!r} is outside the valid range {valid}")
    return int(round(x)) if integer else x
