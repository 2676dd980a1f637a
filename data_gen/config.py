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
from rom.design import FIELD_BY_NAME
from rom.errors import ConfigError, closest_name
from rom.valves.poppet import DEFAULT_SPACE


class DatasetConfig(Section):
    """The dataset `poppet dataset` writes (make dataset N=... SEED=... NAME=...).

    Parameters
    ----------
    name : str
        Dataset name, a safe file name: the folder ``$ARTIFACTS_DIR/datasets/<name>/``.
    n : int
        Training designs, 1 to 10 000 000.
    holdout_fraction : float
        Holdout size as a fraction of ``n``, in [0, 1), drawn with its own seed.
    seed : int
        Sampling seed of the training designs, 0 to 2**32 - 1.
    holdout_seed : int
        Sampling seed of the holdout, 0 to 2**32 - 1.
    chunk_size : int
        Designs per Parquet part (the unit a resumed run redoes), 1 to 1 000 000; each part
        is computed as tasks of ``BLOCK_SIZE`` designs.
    scheduler : str
        '' for a LocalCluster on this machine, or the address of an existing Dask scheduler
        ('tcp://host:port').
    workers : int
        LocalCluster worker processes, 0 to 1024; 0 is one per core.
    in_process : bool
        True runs without Dask at all.
    valve : str
        Valve type (``rom.valves``): its fields, space and outputs; its own defaults of the
        other sections apply beneath a config's.

    Raises
    ------
    ConfigError
        From ``DatasetConfig.parse``: a value of the wrong type or outside its range, an
        unknown valve type, an unsafe name, a scheduler that is not an address.

    Examples
    --------
    >>> from data_gen.config import DatasetConfig
    >>> cfg = DatasetConfig.parse({"n": 200, "name": "demo"})
    >>> cfg.n, cfg.chunk_size, cfg.valve
    (200, 500, 'poppet')
    """

    section: ClassVar[str] = "dataset"
    order: ClassVar[int] = 10

    name: str = _f("default", "dataset name: $ARTIFACTS_DIR/datasets/<name>/", "name")
    n: int = _f(4000, "training designs", "count", ge=1, le=10_000_000)
    holdout_fraction: float = _f(0.25, "holdout size as a fraction of n, drawn with its own "
                                 "seed", "-", ge=0, lt=1)
    seed: int = _f(0, "sampling seed of the training designs", "-", ge=0, le=2**32 - 1)
    holdout_seed: int = _f(1000, "sampling seed of the holdout", "-", ge=0, le=2**32 - 1)
    chunk_size: int = _f(500, "designs per Parquet part (what a resumed run redoes)", "count", ge=1,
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
        """The sections' defaults of the valve type that raw's [dataset] valve names.

        Parameters
        ----------
        raw : dict
            The raw (unvalidated) config, all sections.

        Returns
        -------
        dict
            Section name -> {key: default} of that valve type (empty for the poppet).

        Raises
        ------
        ConfigError
            An unknown [dataset] valve.
        """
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
    """The rom.valves type a raw config's [dataset] valve names (the poppet by default).

    Parameters
    ----------
    raw : dict
        The raw (unvalidated) config, all sections; anything else gives the poppet.

    Returns
    -------
    ValveModel
        The valve type (``rom.valves.valve_type``).

    Raises
    ------
    ConfigError
        A [dataset] valve that is not a registered valve type.

    Examples
    --------
    >>> from data_gen.config import valve_of_config
    >>> valve_of_config({}).name
    'poppet'
    """
    from rom.valves import DEFAULT_VALVE, ValveTypeError, valve_type

    ds = raw.get("dataset") if isinstance(raw, dict) else None
    name = ds.get("valve", DEFAULT_VALVE) if isinstance(ds, dict) else DEFAULT_VALVE
    try:
        return valve_type(name)
    except ValveTypeError as exc:
        raise ConfigError(f"[dataset] valve: {exc}") from None


class SimulationConfig(Section):
    """How every design of a dataset is simulated (rom.evaluate).

    Parameters
    ----------
    method : {"fast", "reference"}
        "fast": the compiled ROS34PW2; "reference": scipy's LSODA.
    t_end_s : float
        End of the run from rest [s], 0.002 to 10; the metrics are taken over its second half.
    free_run_s : float
        Length of the ripple-free continuation that decides ``self_excited`` [s], 0.02 to 10.

    Raises
    ------
    ConfigError
        From ``SimulationConfig.parse``: a value of the wrong type or outside its range.

    Examples
    --------
    >>> from data_gen.config import SimulationConfig
    >>> SimulationConfig.parse({"t_end_s": 0.1}).method
    'fast'
    """

    section: ClassVar[str] = "simulation"
    order: ClassVar[int] = 11

    method: Literal["fast", "reference"] = _f("fast", "'fast' (compiled ROS34PW2) or "
                                              "'reference' (scipy LSODA)", "name")
    t_end_s: float = _f(0.2, "end of the run from rest (metrics over its second half)", "s",
                        ge=0.002, le=10)
    free_run_s: float = _f(0.05, "ripple-free continuation that decides self_excited", "s",
                           ge=0.02, le=10)

    def cross_check(self, cfg) -> None:
        """Check the run options against the loaded config's [dataset] chunk_size.

        Parameters
        ----------
        cfg : Config
            The loaded config (``rom.config.load_config``).

        Raises
        ------
        ConfigError
            Run options that ``rom.evaluation.check_run_options`` refuses.
        """
        from rom.evaluation import check_run_options
        from rom.physics.acoustics import SAMPLE_RATE_HZ

        try:
            check_run_options(self.t_end_s, SAMPLE_RATE_HZ, cfg.dataset.chunk_size,
                              self.free_run_s)
        except ValueError as exc:
            raise ConfigError(f"[simulation]/[dataset]: {exc}") from None


@dataclass(frozen=True)
class ParamRange:
    """A sampled parameter: uniform on [lo, hi], or log-uniform.

    Attributes
    ----------
    lo, hi : float
        The ends of the range, in the parameter's unit.
    log : bool
        True samples log-uniformly (needs lo > 0).

    Examples
    --------
    >>> from data_gen.config import ParamRange
    >>> ParamRange(2.0, 12.0)
    ParamRange(lo=2.0, hi=12.0, log=False)
    """

    lo: float
    hi: float
    log: bool = False


# the poppet's own: rom.valves.poppet.DEFAULT_SPACE


@dataclass(frozen=True)
class DesignSpace:
    """The design space: per public parameter a range { lo, hi, log = false } or a fixed
    value; what a config lists replaces that parameter's default (a partial table such as
    `{ lo = 1.5 }` changes that end of the default range), parameters in neither keep their
    nominal value (docs/physics.md §9).

    Attributes
    ----------
    ranges : dict of str to ParamRange
        The sampled parameters and their ranges.
    fixed : dict of str to float
        The parameters held at a fixed value.
    valve : str
        The valve type whose fields these are (``rom.valves``).

    Examples
    --------
    >>> from data_gen.config import DesignSpace
    >>> space = DesignSpace.parse({"flow_lpm": {"lo": 3.0, "hi": 9.0}, "seat_diameter_mm": 5.0})
    >>> space.ranges["flow_lpm"], space.fixed["seat_diameter_mm"]
    (ParamRange(lo=3.0, hi=9.0, log=False), 5.0)
    """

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
        """The space as a [space] table.

        Returns
        -------
        dict
            Per parameter ``{"lo", "hi", "log"}`` for a range, or the fixed value.
        """
        out: dict[str, Any] = {k: dataclasses.asdict(r) for k, r in self.ranges.items()}
        out.update(self.fixed)
        return out

    @classmethod
    def parse(cls, raw: dict | None, config: dict | None = None) -> DesignSpace:
        """The valve type's default space (the [dataset] valve of `config`, the whole raw
        config) with the raw [space] table's entries over it, parameter by parameter (a range
        samples it, a value fixes it).

        Parameters
        ----------
        raw : dict or None
            The [space] table; None keeps the default space.
        config : dict, optional
            The whole raw config, read for its [dataset] valve (default: the poppet).

        Returns
        -------
        DesignSpace
            The merged and checked space.

        Raises
        ------
        ConfigError
            A [space] that is not a table, or an entry that ``parse_space`` refuses.
        """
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
        """No checks against the other sections (``parse`` already read [dataset] valve).

        Parameters
        ----------
        cfg : Config
            The loaded config (unused).
        """
        pass

    @classmethod
    def documented(cls) -> list[tuple[str, Any, str]]:
        """The poppet's default space, for the config reference.

        Returns
        -------
        list of (str, object, str)
            Per parameter: its name, its default range (dict) or value, and a description
            ("sampled: ..." or "fixed: ...", with its unit).
        """
        out = []
        for k, v in DEFAULT_SPACE.items():  # the poppet's (the default valve type)
            f = FIELD_BY_NAME[k]
            kind = "sampled" if isinstance(v, dict) else "fixed"
            out.append((k, v, f"{kind}: {f.description} [{f.unit}]"))
        return out


def parse_space(table: dict[str, Any], valve=None) -> DesignSpace:
    """Build and check the design space of valve type `valve` (default: the poppet): names,
    lo <= hi, values its design accepts.

    Parameters
    ----------
    table : dict
        Per parameter a range ``{lo, hi[, log]}`` (numbers in its unit) or a fixed number.
    valve : ValveModel, optional
        The valve type (``rom.valves.valve_type``); None is the poppet.

    Returns
    -------
    DesignSpace
        The space; parameters not in `table` are neither sampled nor fixed here.

    Raises
    ------
    ConfigError
        Not a table, an unknown parameter, a malformed range, lo > hi, a log range with
        lo <= 0, or a value (an end of a range) that the nominal design refuses.

    Examples
    --------
    >>> from data_gen.config import parse_space
    >>> space = parse_space({"flow_lpm": {"lo": 2.0, "hi": 9.0}, "fluid_temp_c": 40.0})
    >>> space.names, space.fixed
    (['flow_lpm'], {'fluid_temp_c': 40.0})
    """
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
