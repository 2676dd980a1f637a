"""Configuration: TOML files override defaults held in frozen dataclasses; unknown keys are
errors, raised before any work starts."""

from __future__ import annotations

import dataclasses
import re
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from rom.artifacts import safe_name
from rom.design import (
    FIELD_BY_NAME,
    NUMERIC_FIELDS,
    Design,
    closest_name,
    validation_messages,
    with_suggestions,
)
from rom.errors import ConfigError

# The embedded defaults ship inside the package (`poppet config` prints them).
DEFAULT_CONFIG_NAME = "default.toml"


def default_config_text() -> str:
    """The embedded default config (package data), as text."""
    return resources.files("rom.config").joinpath(DEFAULT_CONFIG_NAME).read_text(
        encoding="utf-8")


@dataclass(frozen=True)
class DatasetConfig:
    name: str = "default"
    n: int = 4000
    holdout_fraction: float = 0.25
    seed: int = 0
    holdout_seed: int = 1000
    chunk_size: int = 500
    scheduler: str = ""
    workers: int = 0
    in_process: bool = False


@dataclass(frozen=True)
class SimulationConfig:
    method: str = "fast"
    t_end_s: float = 0.2
    free_run_s: float = 0.05


@dataclass(frozen=True)
class ParamRange:
    """A sampled parameter: uniform on [lo, hi], or log-uniform."""

    lo: float
    hi: float
    log: bool = False


@dataclass(frozen=True)
class DesignSpace:
    """Sampled ranges and fixed values, by public parameter name."""

    ranges: dict[str, ParamRange] = field(default_factory=dict)
    fixed: dict[str, Any] = field(default_factory=dict)

    @property
    def names(self) -> list[str]:
        return list(self.ranges)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {k: dataclasses.asdict(r) for k, r in self.ranges.items()}
        out.update(self.fixed)
        return out


@dataclass(frozen=True)
class Config:
    dataset: DatasetConfig = DatasetConfig()
    simulation: SimulationConfig = SimulationConfig()
    space: DesignSpace = DesignSpace()
    extra: dict[str, Any] = field(default_factory=dict)  # sections owned by `training`

    def to_dict(self) -> dict[str, Any]:
        return {"dataset": dataclasses.asdict(self.dataset),
                "simulation": dataclasses.asdict(self.simulation),
                "space": self.space.to_dict(), **self.extra}


def typed_section(section: str, cls, values: dict[str, Any]):
    known = {f.name: f for f in dataclasses.fields(cls)}
    unknown = set(values) - set(known)
    if unknown:
        raise ConfigError(f"unknown key(s) {with_suggestions(sorted(unknown), known)} in "
                          f"[{section}]; "
                          f"valid keys: {sorted(known)}")
    default = cls()
    out = {}
    for k, v in values.items():
        want = type(getattr(default, k))
        if want is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        if not isinstance(v, want) or (want is int and isinstance(v, bool)) or (
                want is float and isinstance(v, bool)):
            raise ConfigError(f"[{section}] {k} = {v!r} must be of type {want.__name__}")
        out[k] = v
    return dataclasses.replace(default, **out)


def parse_space(table: dict[str, Any]) -> DesignSpace:
    """Build and check the design space (names, lo <= hi, values Design accepts)."""
    ranges, fixed = {}, {}
    if not isinstance(table, dict):
        raise ConfigError(f"[space] must be a table of parameters, got {table!r}")
    for name, spec in table.items():
        if name not in FIELD_BY_NAME:
            hint = closest_name(name, NUMERIC_FIELDS)
            raise ConfigError(f"unknown design parameter {name!r} in [space]"
                              + (f" (did you mean {hint!r}?)" if hint else "")
                              + f"; valid names: {list(NUMERIC_FIELDS)}")
        fs = FIELD_BY_NAME[name]
        if isinstance(spec, dict):
            bad = set(spec) - {"lo", "hi", "log"}
            if bad or not {"lo", "hi"} <= set(spec):
                raise ConfigError(f"[space] {name} must be a value or {{ lo = .., hi = .., "
                                  f"log = false }}; got {spec!r}")
            for key in ("lo", "hi"):
                v = spec[key]
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    raise ConfigError(f"[space] {name}.{key} = {v!r} must be a number "
                                      f"({fs.unit})")
            log = spec.get("log", False)
            if not isinstance(log, bool):
                raise ConfigError(f"[space] {name}.log = {log!r} must be true or false "
                                  "(a TOML boolean, not a string)")
            lo, hi = float(spec["lo"]), float(spec["hi"])
            if not lo <= hi:
                raise ConfigError(f"[space] {name}: lo = {lo:g} is above hi = {hi:g}")
            if log and lo <= 0:
                raise ConfigError(f"[space] {name}: a log range needs lo > 0, got {lo:g}")
            for end in (lo, hi):
                _check_value(name, end, fs)
            ranges[name] = ParamRange(lo, hi, log)
        else:
            _check_value(name, spec, fs)
            fixed[name] = spec
    return DesignSpace(ranges, fixed)


def _check_value(name, value, fs) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"[space] {name} = {value!r} is not a number")
    cols = {k: [v] for k, v in Design().to_dict().items()}
    cols[name] = [float(value)]
    msg = validation_messages(cols)[0]
    if msg:
        raise ConfigError(f"[space] {name} = {value:g}: {msg}")


def _apply_set(raw: dict[str, Any], assignment: str) -> None:
    """Apply one `section.key=value` override (value parsed as TOML, else a string)."""
    if "=" not in assignment or "." not in assignment.split("=", 1)[0]:
        raise ConfigError(f"--set {assignment!r}: expected section.key=value")
    path, text = assignment.split("=", 1)
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        value = text
    *sections, key = path.strip().split(".")
    node = raw
    for s in sections:
        node = node.setdefault(s, {})
        if not isinstance(node, dict):
            raise ConfigError(f"--set {assignment!r}: {s} is not a section")
    node[key] = value


# A new assignment starts where whitespace (or ';') is followed by `section.key=`.
_ASSIGNMENT_START = re.compile(r"(?:\s*;\s*|\s+)(?=[A-Za-z_][\w-]*(?:\.[\w-]+)+\s*=)")


def split_assignments(text: str) -> list[str]:
    """Split `SET="a.b=1 c.d={ lo = 1, hi = 2 }"` into its `section.key=value` assignments.

    A value may contain spaces (an inline table, a list); a new assignment starts only at a
    dotted key followed by '='. ';' also separates."""
    parts = _ASSIGNMENT_START.split(text.strip().strip(";"))
    return [p.strip() for p in parts if p.strip()]


def load_config(path: str | Path | None = None, overrides: list[str] | None = None) -> Config:
    """Read the TOML config (default: the embedded data_gen/default.toml), apply --set
    overrides, validate."""
    if path:
        path = Path(path)
        if not path.exists():
            raise ConfigError(f"config file {path.resolve()} does not exist")
        if not path.is_file():
            raise ConfigError(f"config file {path.resolve()} is not a file")
    try:
        if path:
            text = path.read_text()
        else:
            text, path = default_config_text(), Path("<embedded default.toml>")
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"config file {path} is not UTF-8 text (a binary file?)") from None
    except OSError as exc:
        raise ConfigError(f"config file {path} cannot be read ({exc.strerror})") from None
    for assignment in overrides or []:
        _apply_set(raw, assignment)
    known = {"dataset", "simulation", "space", "training", "search", "nightly", "analyses",
             "tolerances", "spec"}
    unknown = set(raw) - known
    if unknown:
        raise ConfigError(f"unknown section(s) {sorted(unknown)} in {path}; valid: "
                          f"{sorted(known)}")
    ds = typed_section("dataset", DatasetConfig, raw.get("dataset", {}))
    sim = typed_section("simulation", SimulationConfig, raw.get("simulation", {}))
    for k, v in (("n", ds.n), ("chunk_size", ds.chunk_size)):
        if v < 1:
            raise ConfigError(f"[dataset] {k} = {v} must be at least 1")
    if not 0 <= ds.holdout_fraction < 1:
        raise ConfigError(f"[dataset] holdout_fraction = {ds.holdout_fraction} must be in [0, 1)")
    if sim.method not in ("fast", "reference"):
        raise ConfigError(f"[simulation] method = {sim.method!r} must be 'fast' or 'reference'")
    from rom.evaluation import check_run_options
    from rom.physics.acoustics import SAMPLE_RATE_HZ

    try:
        check_run_options(sim.t_end_s, SAMPLE_RATE_HZ, ds.chunk_size, sim.free_run_s)
    except ValueError as exc:
        raise ConfigError(f"[simulation]/[dataset]: {exc}") from None
    try:
        safe_name(ds.name, "[dataset] name")
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    space = parse_space(raw.get("space", {}))
    extra = {k: raw[k] for k in ("training", "search", "nightly", "analyses", "tolerances",
                                 "spec") if k in raw}
    return Config(ds, sim, space, extra)
