"""The workbench's error base, and the one check of numeric options that raises its errors.
Every error it raises on purpose derives from `WorkbenchError` and keeps its built-in base
(`ValueError`, `RuntimeError`, ...), so both kinds of `except` work. `number_option` checks the
numeric options of the public functions (evaluate, simulate, the CLIs) with one message form
naming the option, the value and the valid range."""

from __future__ import annotations

import difflib
import math
from typing import Any


class WorkbenchError(Exception):
    """Base of the errors the workbench raises on purpose; file-related ones name the file."""


class InvalidNameError(WorkbenchError, ValueError):
    """A dataset, model, study, version or tag name that could escape its folder."""


class RegistryError(WorkbenchError, RuntimeError):
    """A registry file is missing, corrupted or does not match its manifest; names the file."""


class LockedError(WorkbenchError, RuntimeError):
    """Another process holds the writer lock of a dataset, model registry or study."""

class ConfigError(WorkbenchError, ValueError):
    """A configuration key or value is wrong; the message says which and what is valid."""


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


def closest_name(name: str, names) -> str | None:
    """The valid name a typo most likely meant (case-insensitive first)."""
    names = list(names)
    lower = {n.lower(): n for n in names}
    if str(name).lower() in lower:
        return lower[str(name).lower()]
    close = difflib.get_close_matches(str(name).lower(), names, n=1, cutoff=0.6)
    return close[0] if close else None


def with_suggestions(names, valid) -> str:
    """"'a' (did you mean 'b'?), 'c'": each unknown name with its closest valid one."""
    parts = []
    for k in names:
        close = closest_name(k, valid)
        parts.append(f"{k!r}" + (f" (did you mean {close!r}?)" if close else ""))
    return ", ".join(parts)
