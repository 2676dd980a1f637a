"""The sections data generation owns: [dataset], [simulation] and [space] (the design space:
a range or a fixed value per public parameter, of the valve type [dataset] names). The loader
is rom.config's (`from rom.config import load_config`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

from pydantic import field_validator

from rom.artifacts import safe_name
from rom.config.loader import KEY_PATH
from rom.config.section import Section
from rom.config.section import key as _f
from rom.design import (
    FIELD_BY_NAME,
    closest_name,
)
from rom.errors import ConfigError
from rom.valves.poppet import DEFAULT_SPACE


class DatasetConfig(Section):
    """The dataset `poppet dataset` writes (make dataset N=... SEED=... NAME=...)."""

    section: ClassVar[str] = "dataset"
    order: ClassVar[int] = 10

    name: str = _f("default", "dataset name: $ARTIFACTS_DIR/datasets/<name>/", "name")
    n: int = _f(4000, "training designs", "count", ge=1, le=10_000_000)
    holdout_fraction: float = _f(0.25, "holdout size as a fraction of n, drawn with its own "
                                 "seed", "-", ge=0, lt=1)
    seed: int = _f(0, "sampling seed of the training designs", "-", ge=0, le=2**32 - 1)
    holdout_seed: int = _f(1000, "sampling seed of the holdout", "-", ge=0, le=2**32 - 1)
    chunk_size: int = _f(500, "designs per task and Parquet part", "count", ge=1,
                         le=1_000_000)
    scheduler: str = _f("", "'' = a LocalCluster on this machine; 'tcp://host:port' = an "
                        "existing Dask scheduler", "URL")
    workers: int = _f(0, "LocalCluster worker processes; 0 = one per core", "count", ge=0,
                      le=1024)
    in_process: bool = _f(False, "true = no Dask at all", "bool")
    valve: str = _f("poppet", "valve type (rom.valves): its fields, space and outputs; "
                    "its own defaults of the other sections apply beneath a config's",
                    "name")

    @classmethod
    def defaults_for(cls, raw: dict) -> dict:
        """The sections' defaults of the valve type that raw's [dataset] valve names."""
        return valve_of_config(raw).config_defaults

    @field_validator("valve")
    @classmethod
    def _valve(cls, v):
        from rom.valves import ValveTypeError, valve_type

        try:
            valve_type(v)
        except ValveTypeError as exc:
            raise ValueError(str(exc)) from None
        return v

    @field_validator("name")
    @classmethod
    def _name(cls, v):
        safe_name(v, "[dataset] name")
        return v

    @field_validator("scheduler")
    @classmethod
    def _scheduler(cls, v):
        if v and "://" not in v:
            raise ValueError("an address such as tcp://host:8786, or '' for a LocalCluster")
        return v


def valve_of_config(raw: dict):
    """The rom.valves type a raw config's [dataset] valve names (the poppet by default)."""
    from rom.valves import DEFAULT_VALVE, ValveTypeError, valve_type

    ds = raw.get("dataset") if isinstance(raw, dict) else None
    name = ds.get("valve", DEFAULT_VALVE) if isinstance(ds, dict) else DEFAULT_VALVE
    try:
        return valve_type(name)
    except ValveTypeError as exc:
        raise ConfigError(f"[dataset] valve: {exc}") from None


class SimulationConfig(Section):
    """How every design of a dataset is simulated (rom.evaluate)."""

    section: ClassVar[str] = "simulation"
    order: ClassVar[int] = 11

    method: Literal["fast", "reference"] = _f("fast", "'fast' (compiled ROS34PW2) or "
                                              "'reference' (scipy LSODA)", "name")
    t_end_s: float = _f(0.2, "end of the run from rest (metrics over its second half)", "s",
                        ge=0.002, le=10)
    free_run_s: float = _f(0.05, "ripple-free continuation that decides self_excited", "s",
                           ge=0.02, le=10)

    def cross_check(self, cfg) -> None:
        from rom.evaluation import check_run_options
        from rom.physics.acoustics import SAMPLE_RATE_HZ

        try:
            check_run_options(self.t_end_s, SAMPLE_RATE_HZ, cfg.dataset.chunk_size,
                              self.free_run_s)
        except ValueError as exc:
            raise ConfigError(f"[simulation]/[dataset]: {exc}") from None


@dataclass(frozen=True)
class ParamRange:
    """A sampled parameter: uniform on [lo, hi], or log-uniform."""

    lo: float
    hi: float
    log: bool = False


# the poppet's own: rom.valves.poppet.DEFAULT_SPACE


@dataclass(frozen=True)
class DesignSpace:
    """The design space: per public parameter a range { lo, hi, log = false } or a fixed
    value; what a config lists replaces that parameter's default (a partial table such as
    `{ lo = 1.5 }` changes that end of the default range), parameters in neither keep their
    nominal value (docs/physics.md §9)."""

    ranges: dict[str, ParamRange] = field(default_factory=dict)
    fixed: dict[str, Any] = field(default_factory=dict)
    valve: str = "poppet"  # whose fields these are (rom.valves)
    section: ClassVar[str] = "space"
    order: ClassVar[int] = 12
    reads_config: ClassVar[bool] = True  # parse() reads [dataset] valve

    @property
    def names(self) -> list[str]:
        return list(self.ranges)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {k: dataclasses.asdict(r) for k, r in self.ranges.items()}
        out.update(self.fixed)
        return out

    @classmethod
    def parse(cls, raw: dict | None, config: dict | None = None) -> DesignSpace:
        """The valve type's default space (the [dataset] valve of `config`, the whole raw
        config) with the raw [space] table's entries over it, parameter by parameter (a range
        samples it, a value fixes it)."""
        if raw is not None and not isinstance(raw, dict):
            raise ConfigError(f"[space] must be a table of parameters, got {raw!r}")
        valve = valve_of_config(config or {})
        default_space = valve.default_space
        merged = dict(default_space)
        for name, spec in (raw or {}).items():
            default = default_space.get(name)
            # `--set space.x.lo=1.2` changes one end of the default range, keeping the other;
            # a table written whole (`x = { lo = 1 }`) must give both
            if isinstance(spec, dict) and spec.get(KEY_PATH):
                spec = {k: v for k, v in spec.items() if k != KEY_PATH}
                if isinstance(default, dict):
                    spec = {**default, **spec}
            merged[name] = spec
        return parse_space(merged, valve)

    def cross_check(self, cfg) -> None:
        pass

    @classmethod
    def documented(cls) -> list[tuple[str, Any, str]]:
        out = []
        for k, v in DEFAULT_SPACE.items():  # the poppet's (the default valve type)
            f = FIELD_BY_NAME[k]
            kind = "sampled" if isinstance(v, dict) else "fixed"
            out.append((k, v, f"{kind}: {f.description} [{f.unit}]"))
        return out


def parse_space(table: dict[str, Any], valve=None) -> DesignSpace:
    """Build and check the design space of valve type `valve` (default: the poppet): names,
    lo <= hi, values its design accepts."""
    if valve is None:
        from rom.valves import valve_type

        valve = valve_type("poppet")
    field_by_name = valve.field_by_name
    names = tuple(f.name for f in valve.fields)
    ranges, fixed = {}, {}
    if not isinstance(table, dict):
        raise ConfigError(f"[space] must be a table of parameters, got {table!r}")
    for name, spec in table.items():
        if name not in field_by_name:
            hint = closest_name(name, names)
            raise ConfigError(f"unknown design parameter {name!r} in [space]"
                              + (f" (did you mean {hint!r}?)" if hint else "")
                              + f"; valid names of the {valve.name} valve: {list(names)}")
        fs = field_by_name[name]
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
                _check_value(name, end, valve)
            ranges[name] = ParamRange(lo, hi, log)
        else:
            _check_value(name, spec, valve)
            fixed[name] = spec
    return DesignSpace(ranges, fixed, valve.name)


def _check_value(name, value, valve) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"[space] {name} = {value!r} is not a number")
    cols = {k: [v] for k, v in valve.design().to_dict().items()}
    cols[name] = [float(value)]
    msg = valve.validation_messages(cols)[0]
    if msg:
        raise ConfigError(f"[space] {name} = {value:g}: {msg}")


__all__ = ["DatasetConfig", "DesignSpace", "ParamRange", "SimulationConfig", "parse_space",
           "valve_of_config"]
