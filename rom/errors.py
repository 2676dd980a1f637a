"""The workbench's error base, and the one check of numeric options that raises its errors.
Every error it raises on purpose derives from `WorkbenchError` and keeps its built-in base
(`ValueError`, `RuntimeError`, ...), so both kinds of `except` work. `number_option` checks the
numeric options of the public functions (evaluate, simulate, the CLIs) with one message form
naming the option, the value and the valid range."""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable
from typing import Any


class WorkbenchError(Exception):
    """Base of the errors the workbench raises on purpose; file-related ones name the file."""


class InvalidNameError(WorkbenchError, ValueError):
    """A dataset, model, study, version or tag name that could escape its folder."""


class RegistryError(WorkbenchError, RuntimeError):
    """A registry file is missing, corrupted or does not match its manifest (names the file),
    or a model version lacks a part a query asks for (a screening student, a spectrum model)."""


class LockedError(WorkbenchError, RuntimeError):
    """Another process holds the writer lock of a dataset, model registry or study."""

class OutputError(WorkbenchError, OSError):
    """A folder or file the workbench must write cannot be written; names it."""


class ConfigError(WorkbenchError, ValueError):
    """A configuration key or value is wrong; the message says which and what is valid."""


class InvalidOptionError(WorkbenchError, ValueError):
    """An option is of the wrong type, outside its range or not one of its choices."""


class FitError(WorkbenchError, ValueError):
    """A fit that cannot be made from what it was given (too few or non-finite rows), or
    that failed from every start."""


class SpecError(WorkbenchError, ValueError):
    """A spec that cannot be resolved for a design (its reference has no equilibrium, its
    opening transient does not settle); the message says which limit to give instead."""


def _show(value: Any) -> str:
    """repr(value), cut to 60 characters (a 400-digit integer is not a message)."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_real(value: Any) -> bool:
    """A real number as Design takes one (rom.design.number_message): an int, a float, or a
    numpy integer or float scalar; never a bool, a complex of any kind (np.complex64 too:
    float() would drop its imaginary part), a string, an array, a Fraction or a Decimal."""
    import numpy as np

    if isinstance(value, (bool, np.bool_)):
        return False
    return isinstance(value, (int, float, np.integer, np.floating))


def number_option(name: str, value: Any, lo: float, hi: float = math.inf, *,
                  integer: bool = False, lo_open: bool = False, unit: str = "") -> float | int:
    """`value` as a float (int when `integer`) if it is a finite real number in [lo, hi]
    ((lo, hi] when lo_open); otherwise InvalidOptionError.

    Parameters
    ----------
    name : str
        The option's name, for the message.
    value : object
        The value given (an int, a float or a numpy real scalar; never a bool or a string).
    lo : float
        Lower end of the valid range (included unless `lo_open`).
    hi : float
        Upper end of the valid range (included; default unbounded).
    integer : bool
        Only whole numbers are valid; the result is then an int.
    lo_open : bool
        `lo` itself is excluded.
    unit : str
        Unit (or any text) shown after the range in the message.

    Returns
    -------
    float or int
        The checked value.

    Raises
    ------
    InvalidOptionError
        `value` is not a real number, not finite, not whole when `integer`, or outside the
        range; the message names the option, the value and the range.

    Examples
    --------
    >>> from rom.errors import number_option
    >>> number_option("fs_hz", 50_000, 20_000, 2e6, unit="Hz")
    50000.0
    >>> number_option("chunk_size", 3.0, 1, integer=True)
    3
    >>> number_option("fs_hz", 10, 20_000, 2e6, unit="Hz")
    Traceback (most recent call last):
    ...
    rom.errors.InvalidOptionError: fs_hz=10 is outside the valid range [20000, 2e+06] Hz
    """
    left = "(" if lo_open else "["
    valid = f"{left}{lo:g}, {hi:g}]" + (f" {unit}" if unit else "")
    kind = "a whole number" if integer else "a finite number"
    if not _is_real(value):
        raise InvalidOptionError(f"{name}={_show(value)} must be {kind} in {valid} (got "
                                 f"{type(value).__name__})")
    try:
        x = float(value)
    except (OverflowError, TypeError, ValueError):
        raise InvalidOptionError(f"{name}={_show(value)} must be {kind} in {valid}") from None
    if not math.isfinite(x) or (integer and x != round(x)):
        raise InvalidOptionError(f"{name}={_show(value)} must be {kind} in {valid}")
    if x < lo or (lo_open and x == lo) or x > hi:
        raise InvalidOptionError(f"{name}={_show(value)} is outside the valid range {valid}")
    return int(round(x)) if integer else x


def seed_option(seed: Any, name: str = "seed") -> int:
    """A random seed: a whole number in [0, 2**32 - 1] (numpy's range), else
    InvalidOptionError.

    Parameters
    ----------
    seed : object
        The seed given (an integral number, not a bool).
    name : str
        The option's name, for the message.

    Returns
    -------
    int
        The seed.

    Raises
    ------
    InvalidOptionError
        `seed` is not a whole number in [0, 2**32 - 1].

    Examples
    --------
    >>> from rom.errors import seed_option
    >>> seed_option(42)
    42
    >>> seed_option(-1)
    Traceback (most recent call last):
    ...
    rom.errors.InvalidOptionError: seed=-1 must be a whole number from 0 to 4294967295 (2**32 - 1)
    """
    import numbers

    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) \
            or not 0 <= int(seed) <= 2**32 - 1:
        raise InvalidOptionError(f"{name}={_show(seed)} must be a whole number from 0 to "
                                 "4294967295 (2**32 - 1)")
    return int(seed)


def closest_name(name: str, names: Iterable[str]) -> str | None:
    """The valid name a typo most likely meant (case-insensitive first).

    Parameters
    ----------
    name : str
        The name given.
    names : iterable of str
        The valid names.

    Returns
    -------
    str or None
        The valid name that matches ignoring case, else the closest by difflib (cutoff 0.6),
        else None.

    Examples
    --------
    >>> from rom.errors import closest_name
    >>> closest_name("FLOW_LPM", ["flow_lpm"]), closest_name("flow_lmp", ["flow_lpm"])
    ('flow_lpm', 'flow_lpm')
    >>> closest_name("zzz", ["flow_lpm"]) is None
    True
    """
    names = list(names)
    lower = {n.lower(): n for n in names}
    if str(name).lower() in lower:
        return lower[str(name).lower()]
    close = difflib.get_close_matches(str(name).lower(), names, n=1, cutoff=0.6)
    return close[0] if close else None


SUGGESTED = 5  # unknown names listed (each with its closest valid one)


def with_suggestions(names: Iterable[object], valid: Iterable[str]) -> str:
    """"'a' (did you mean 'b'?), 'c'": each unknown name with its closest valid one.

    Parameters
    ----------
    names : iterable
        The unknown names; only the first SUGGESTED are listed, the rest counted.
    valid : iterable of str
        The valid names.

    Returns
    -------
    str
        The names, comma-separated, each with its suggestion where there is one.

    Examples
    --------
    >>> from rom.errors import with_suggestions
    >>> with_suggestions(["flow_lmp", "zzz"], ["flow_lpm", "seat_diameter_mm"])
    "'flow_lmp' (did you mean 'flow_lpm'?), 'zzz'"
    """
    names, valid = list(names), list(valid)
    parts = []
    for k in names[:SUGGESTED]:  # the first few: a file of 100,000 keys is refused fast
        close = closest_name(str(k), valid)
        parts.append(f"{k!r}" + (f" (did you mean {close!r}?)" if close else ""))
    more = f" and {len(names) - SUGGESTED:,} more" if len(names) > SUGGESTED else ""
    return ", ".join(parts) + more


__all__ = ["WorkbenchError", "InvalidNameError", "RegistryError", "LockedError", "OutputError",
           "ConfigError", "InvalidOptionError", "FitError", "SpecError", "number_option",
           "seed_option", "closest_name", "SUGGESTED", "with_suggestions"]
