"""Valve types: the `ValveModel` protocol and its registry.

A valve type owns what is particular to one kind of valve: its design fields (unit, valid
range, default, role), its states, right-hand side and Jacobian, its equilibrium and
linearization, its outputs and its evaluation, its default space, envelope, spec defaults,
tolerances and calibration priors. Types register under the entry-point group
`poppet_workbench.valves` (pyproject.toml), as config sections and commands do; the poppet
is the default type. This module imports no valve: a type is loaded when first asked for."""

from __future__ import annotations

import functools
from importlib.metadata import entry_points
from typing import Any, Protocol, runtime_checkable

from rom.errors import WorkbenchError, with_suggestions

GROUP = "poppet_workbench.valves"
DEFAULT_VALVE = "poppet"


class ValveTypeError(WorkbenchError, ValueError):
    """An unknown valve type, or designs of one valve type given where another is expected
    (a model trained on one valve asked about another)."""


@runtime_checkable
class ValveModel(Protocol):
    """What a valve type gives the workbench (rom.valves.poppet and rom.valves.dsrv are the
    two implementations)."""

    name: str  # the type's name: a design file's and a frame's `valve`
    description: str
    states: tuple[str, ...]  # the state vector's entries, with units
    design_class: type  # the frozen design dataclass
    fields: tuple  # rom.design.FieldSpec per numeric field
    field_by_name: dict
    roles: dict[str, str]  # field -> design | installation | operating | coefficient
    outputs: dict[str, tuple[str, str]]  # output column -> (unit, meaning)
    default_space: dict[str, Any]  # the sampled (dataset) ranges: {lo, hi[, log]} or a value
    envelope: dict[str, tuple[float, ...]]  # the operating points a design is judged over
    spec_defaults: dict[str, Any]
    tolerances: dict[str, dict]
    priors: dict[str, dict]  # calibration priors of the coefficients
    design_columns: tuple[str, ...]  # every design column (numeric fields, then options)
    targets: tuple[str, ...]  # what its surrogates learn; the first is stability_margin
    class_target: str  # the bool output its classifier learns (p_hard)
    config_defaults: dict[str, dict]  # config sections' defaults for it (a config wins)

    def columns(self, designs) -> dict: ...  # design columns of a query, defaults filled

    def validation_messages(self, cols) -> Any: ...  # "" per valid row, else why not

    def design(self, **values) -> Any: ...

    def design_from_dict(self, values) -> Any: ...

    def rhs(self, t: float, y, params) -> Any: ...

    def jacobian(self, t: float, y, params) -> Any: ...

    def equilibrium(self, design) -> Any: ...

    def linear_stability(self, design) -> Any: ...

    def simulate(self, design, **options) -> Any: ...

    def evaluate(self, designs, **options) -> Any: ...


@functools.cache
def _registered() -> dict[str, Any]:
    return {ep.name: ep for ep in entry_points(group=GROUP)}


def valve_names() -> tuple[str, ...]:
    """The registered valve types."""
    return tuple(sorted(_registered()))


@functools.cache
def valve_type(name: str) -> ValveModel:
    """The registered valve type `name` (ValveTypeError names the registered ones)."""
    eps = _registered()
    if not isinstance(name, str) or name not in eps:
        raise ValveTypeError(f"valve={name!r} is not a registered valve type "
                             f"({with_suggestions([str(name)], list(eps))} is unknown); "
                             f"registered: {list(valve_names())}")
    return eps[name].load()


def valve_of(designs) -> str:
    """The valve type of designs: a design object's `valve`, a frame's or a dict's `valve`
    column (one type per call: a mix is a ValveTypeError), the poppet otherwise."""
    import numpy as np
    import pandas as pd

    if isinstance(designs, pd.DataFrame):
        if "valve" not in designs.columns:
            return DEFAULT_VALVE
        kinds = pd.unique(designs["valve"].fillna(DEFAULT_VALVE).astype(str))
    elif isinstance(designs, dict):
        v = designs.get("valve", DEFAULT_VALVE)
        kinds = pd.unique(np.atleast_1d(np.asarray(v, dtype=object)).astype(str))
    elif isinstance(designs, (list, tuple)):  # a set, not a call per item: lists are long
        kinds = list({str(d.get("valve", DEFAULT_VALVE)) if isinstance(d, dict) else
                      str(getattr(d, "valve", DEFAULT_VALVE)) for d in designs}
                     or [DEFAULT_VALVE])
    else:
        return getattr(designs, "valve", DEFAULT_VALVE)
    if len(kinds) > 1:
        raise ValveTypeError(f"designs of several valve types in one call: {sorted(kinds)}; "
                             "give each type its own call")
    return str(kinds[0]) if len(kinds) else DEFAULT_VALVE


def require_valve(designs, expected: str, what: str) -> None:
    """ValveTypeError unless `designs` are of valve type `expected` (e.g. a model trained on
    the poppet asked about a dsrv)."""
    got = valve_of(designs)
    if got != expected:
        raise ValveTypeError(f"{what} is for valve type {expected!r}; these designs are "
                             f"{got!r}")
