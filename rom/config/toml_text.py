"""TOML text: plain values (str, bool, int, float, lists, tables) written for the generated
config (`poppet config`), which tomllib reads back to the same values; and TOML read with
bounds checked before parsing (`bounded_toml`): the file's size, its nesting depth, a UTF-8
byte-order mark (some Windows editors write one) dropped."""

from __future__ import annotations

import json
import math
import re
from typing import Any

MAX_TOML_BYTES = 1_000_000  # a design, prior or config file is a few kilobytes
MAX_TOML_DEPTH = 32  # nested arrays and inline tables (the deepest config value: 3)
_TOKENS = re.compile(r'"""|\'\'\'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|#[^\n]*|[\[\]{}]')


def nesting_depth(text: str) -> int:
    """The deepest nesting of [ ] and { } outside strings and comments (a table header
    [a] counts 1, [[a]] 2).

    Parameters
    ----------
    text : str
        TOML text (a whole file, or one ``--set`` value).

    Returns
    -------
    int
        The deepest nesting found; 0 for none.

    Examples
    --------
    >>> from rom.config.toml_text import nesting_depth
    >>> nesting_depth('x = [[1, 2], { a = "[[[" }]  # [[[')
    2
    """
    depth = deepest = 0
    in_multi = None
    for m in _TOKENS.finditer(text):
        tok = m.group()
        if in_multi:
            in_multi = None if tok == in_multi else in_multi
            continue
        if tok in ('"""', "'''"):
            in_multi = tok
        elif tok in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif tok in "]}":
            depth = max(depth - 1, 0)
    return deepest


def bounded_toml(data: bytes, source: str, error: type[Exception]) -> dict[str, Any]:
    r"""The TOML document in `data`, refused as an `error` naming `source` when it is larger
    than MAX_TOML_BYTES, nests deeper than MAX_TOML_DEPTH or is not UTF-8 TOML.

    A UTF-8 byte-order mark at the start is dropped.

    Parameters
    ----------
    data : bytes
        The file's bytes.
    source : str
        What the bytes are ("config file my.toml"), for the message.
    error : type of Exception
        The error class raised (a WorkbenchError subclass, e.g. ConfigError).

    Returns
    -------
    dict
        The parsed document.

    Raises
    ------
    WorkbenchError
        (`error`) Too large, nested too deep, not UTF-8, or not valid TOML.

    Examples
    --------
    >>> from rom.config.toml_text import bounded_toml
    >>> from rom.errors import ConfigError
    >>> bounded_toml(b"\xef\xbb\xbf[run]\nseed = 1\n", "demo", ConfigError)
    {'run': {'seed': 1}}
    >>> bounded_toml(b"x = " + b"[" * 40 + b"]" * 40, "demo", ConfigError)
    Traceback (most recent call last):
    ...
    rom.errors.ConfigError: demo: arrays or tables nested 40 deep; at most 32 are read
    """
    import tomllib

    if len(data) > MAX_TOML_BYTES:
        raise error(f"{source}: more than the {MAX_TOML_BYTES:,} bytes a TOML file may have "
                    "here (a design or config file is a few kilobytes)")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise error(f"{source} is not UTF-8 text (a binary file?)") from None
    depth = nesting_depth(text)
    if depth > MAX_TOML_DEPTH:
        raise error(f"{source}: arrays or tables nested {depth} deep; at most "
                    f"{MAX_TOML_DEPTH} are read")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{source}: not valid TOML ({exc})") from None
    except RecursionError:  # a nesting the scan above missed
        raise error(f"{source}: nested too deep to read") from None


def toml_value(v: object) -> str:
    """The TOML text of a plain value: str, bool, int, float (nan and inf too), a list or
    tuple, or a dict (an inline table), nested.

    Parameters
    ----------
    v : object
        The value.

    Returns
    -------
    str
        Its TOML form, which tomllib reads back to the same value (tuples as lists).

    Raises
    ------
    TypeError
        A value of another type (None, an object): not a WorkbenchError, a programming error.

    Examples
    --------
    >>> from rom.config.toml_text import toml_value
    >>> toml_value({"lo": 1.0, "hi": float("inf"), "names": ("a", "b"), "on": True})
    '{ lo = 1.0, hi = inf, names = ["a", "b"], on = true }'
    """
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a valid TOML basic string
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {toml_value(x)}" for k, x in v.items()) + " }" \
            if v else "{}"
    raise TypeError(f"no TOML form for {v!r} ({type(v).__name__})")


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else json.dumps(k)


__all__ = ["MAX_TOML_BYTES", "MAX_TOML_DEPTH", "nesting_depth", "bounded_toml", "toml_value"]
