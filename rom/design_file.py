"""Design files: a `Design` as TOML (only the values that differ from nominal, unit-suffixed
keys, a provenance header), to hand a design to a colleague and load it back."""

from __future__ import annotations

import json
import math
import time
import tomllib
from pathlib import Path

from rom.design import DESIGN_COLUMNS, Design, InvalidDesignError, unknown_text
from rom.errors import WorkbenchError


class DesignFileError(WorkbenchError, ValueError):
    """A design file is missing, not TOML, or holds an unknown or invalid parameter."""


def _value(v) -> str:
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a valid TOML basic string
    if isinstance(v, float):
        if not math.isfinite(v):
            raise DesignFileError(f"cannot write the non-finite value {v!r}")
        return repr(v)  # round-trips exactly
    return str(v)


def write_design(design: Design, path, note: str = "") -> Path:
    from rom import __version__
    from rom.artifacts import atomic_write_bytes
    from rom.design import FIELD_BY_NAME

    path = Path(path)
    lines = ["# Poppet valve design (load with rom.Design.from_toml, or pass the file to any",
             "# `poppet` analysis). Parameters not listed take the nominal value.",
             f"# written {time.strftime('%Y-%m-%d %H:%M:%S')} by poppet-workbench "
             f"{__version__}"]
    lines += [f"# {line}" for line in note.splitlines() if line.strip()]
    lines += ["", "[design]"]
    for k, v in design.changes().items():
        spec = FIELD_BY_NAME.get(k)
        unit = "" if not spec or spec.unit == "-" else f" {spec.unit}"
        tail = f"  # {spec.description}, nominal {spec.default:g}{unit}" if spec else ""
        lines.append(f"{k} = {_value(v)}{tail}")
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())
    return path


def read_design(path) -> Design:
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise DesignFileError(f"design file {path.resolve()} does not exist") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise DesignFileError(f"design file {path}: not valid TOML ({exc})") from None
    except OSError as exc:
        raise DesignFileError(f"design file {path} cannot be read ({exc.strerror})") from None
    extra = set(raw) - {"design"}
    if extra or not isinstance(raw.get("design", {}), dict):
        raise DesignFileError(f"design file {path}: expected one [design] table of parameters, "
                              f"found {sorted(raw)}")
    values = raw.get("design", {})
    unknown = set(values) - set(DESIGN_COLUMNS)
    if unknown:
        raise DesignFileError(f"design file {path}: {unknown_text(unknown)}")
    try:
        return Design.from_dict(values)
    except InvalidDesignError as exc:
        raise DesignFileError(f"design file {path}: {exc}") from None
