"""Design files: a design as TOML, to hand it to a colleague and load it back. The values
that differ from the valve type's nominal, unit-suffixed keys, a provenance header; a design
of a valve type other than the poppet says so (`valve = "dsrv"`)."""

from __future__ import annotations

import json
import math
import re
import time
from pathlib import Path
from typing import Any

from rom.errors import WorkbenchError


class DesignFileError(WorkbenchError, ValueError):
    """A design file is missing, not TOML, or holds an unknown or invalid parameter."""


def _toml_value(v: object) -> str:
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a valid TOML basic string
    if isinstance(v, float):
        if not math.isfinite(v):
            raise DesignFileError(f"cannot write the non-finite value {v!r}")
        return repr(v)  # round-trips exactly
    return str(v)


def design_text(design: Any, note: str = "") -> str:
    """The text of `design`'s file (a Design, or another valve type's design): the values
    that differ from nominal, unit-suffixed keys, a provenance header.

    Parameters
    ----------
    design : Design or another valve type's design
        The design; its ``valve`` attribute (default ``"poppet"``) names its type.
    note : str
        Lines for the header (e.g. the study); blank lines are dropped.

    Returns
    -------
    str
        The TOML text: ``#`` header lines, then a ``[design]`` table of the changed fields
        (and ``valve`` for a type other than the poppet), each with its meaning and nominal.

    Raises
    ------
    DesignFileError
        A non-finite float value.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.valves.design_files import design_text
    >>> print(design_text(Design(flow_lpm=9.0)).split("[design]")[1].strip())
    flow_lpm = 9.0  # ...nominal 7 L/min
    """
    from rom.artifacts import package_version
    from rom.valves import valve_type

    kind = getattr(design, "valve", "poppet")
    fields = valve_type(kind).field_by_name
    title = "Poppet valve" if kind == "poppet" else f"{kind} valve"
    lines = [f"# {title} design (load with rom.Design.from_toml, or pass the file to any",
             "# `poppet` analysis). Parameters not listed take the nominal value.",
             f"# written {time.strftime('%Y-%m-%d %H:%M:%S')} by poppet-workbench "
             f"{package_version()}"]
    lines += [f"# {line}" for line in note.splitlines() if line.strip()]
    lines += ["", "[design]"]
    if kind != "poppet":
        lines.append(f"valve = {json.dumps(kind)}  # the valve type (rom.valves)")
    for k, v in design.changes().items():
        spec = fields.get(k)
        unit = "" if not spec or spec.unit == "-" else f" {spec.unit}"
        tail = f"  # {spec.description}, nominal {spec.default:g}{unit}" if spec else ""
        lines.append(f"{k} = {_toml_value(v)}{tail}")
    return "\n".join(lines) + "\n"


def write_design(design: Any, path: str | Path, note: str = "") -> Path:
    """The design file of `design` at `path` (design_text; Design.to_toml).

    Parameters
    ----------
    design : Design or another valve type's design
        The design to write.
    path : str or Path
        The file; its folder is created, and the file is written atomically.
    note : str
        Lines for the file's header.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    OutputError
        The file or its folder cannot be written.
    DesignFileError
        A non-finite float value.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from rom import Design
    >>> from rom.valves.design_files import read_design, write_design
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = write_design(Design(flow_lpm=9.0), pathlib.Path(tmp) / "v.toml")
    ...     read_design(path) == Design(flow_lpm=9.0)
    True
    """
    from rom.artifacts import atomic_write_bytes
    from rom.errors import OutputError

    path = Path(path)
    text = design_text(design, note).encode()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(path, text)
    except OutputError:
        raise
    except OSError as exc:
        above = next((q for q in path.parents if q.exists()), None)
        why = (f"{above} is a file, not a folder" if above is not None and not above.is_dir()
               else exc.strerror or str(exc))
        raise OutputError(f"cannot write the design file {path}: {why}") from None
    return path


MAX_DESIGN_KEYS = 200  # a design has a few dozen fields
_KEY = re.compile(rb"^[ \t]*([A-Za-z0-9_-]+)[ \t]*=", re.MULTILINE)


def _count_keys(path: Path) -> None:
    """A file of more keys than a design can have is refused before it is parsed (a
    100,000-key file in milliseconds), naming its first unknown keys."""
    from rom.config.toml_text import MAX_TOML_BYTES
    from rom.errors import with_suggestions
    from rom.valves import valve_names, valve_type

    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_TOML_BYTES + 1)
    except OSError:
        return  # read_toml says why
    if data.count(b"=") <= MAX_DESIGN_KEYS:
        return
    keys = [k.decode() for k in _KEY.findall(data)]
    if len(keys) <= MAX_DESIGN_KEYS:
        return
    valid = {"valve", *(c for v in valve_names() for c in valve_type(v).design_columns)}
    unknown = [k for k in keys if k not in valid]
    raise DesignFileError(f"design file {path}: {len(keys):,} keys, more than a design has "
                          f"(at most {MAX_DESIGN_KEYS} are read); unknown: "
                          f"{with_suggestions(unknown, sorted(valid))}")


def read_design(path: str | Path) -> Any:
    """The design of a design file (Design.from_toml): a Design, or the design of the valve
    type the file names; unknown keys: "did you mean".

    Parameters
    ----------
    path : str or Path
        A design file: one ``[design]`` table (`write_design` writes one).

    Returns
    -------
    Design or another valve type's design
        The design of the type its ``valve`` key names (the poppet without one).

    Raises
    ------
    DesignFileError
        A missing or unreadable file, not TOML, more keys than a design has, anything but
        one ``[design]`` table, or an unknown valve type, field or invalid value.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from rom.valves.design_files import read_design
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = pathlib.Path(tmp) / "v.toml"
    ...     _ = path.write_text('[design]\\nvalve = "dsrv"\\nflow_lpm = 30.0\\n')
    ...     read_design(path)
    DsrvDesign(flow_lpm=30)
    """
    from rom.artifacts import read_toml

    path = Path(path)
    _count_keys(path)
    raw = read_toml(path, DesignFileError, "design file")
    extra = set(raw) - {"design"}
    if extra or not isinstance(raw.get("design", {}), dict):
        raise DesignFileError(f"design file {path}: expected one [design] table of parameters, "
                              f"found {sorted(raw)}")
    values = raw.get("design", {})
    from rom.valves import DEFAULT_VALVE, valve_type

    try:
        kind = values.get("valve", DEFAULT_VALVE) if isinstance(values, dict) else None
        return valve_type(kind).design_from_dict(values)
    except WorkbenchError as exc:  # an unknown valve type, field or value
        raise DesignFileError(f"design file {path}: {exc}") from None


__all__ = ["DesignFileError", "design_text", "write_design", "MAX_DESIGN_KEYS", "read_design"]
