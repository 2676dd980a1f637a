"""Valve types: the `ValveModel` protocol and its registry.

A valve type owns what is particular to one kind of valve: its design fields (unit, valid
range, default, role), its states, right-hand side and Jacobian, its equilibrium and
linearization, its outputs and its evaluation, its default space, envelope, spec defaults,
tolerances and calibration priors. Types register under the entry-point group
`poppet_workbench.valves` (pyproject.toml), as config sections and commands do; the poppet
is the default type. This module imports no valve: a type is loaded when first asked for."""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from importlib.metadata import entry_points
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from rom.errors import WorkbenchError, with_suggestions

if TYPE_CHECKING:
    from importlib.metadata import EntryPoint

    import numpy as np
    import numpy.typing as npt
    import pandas as pd

    from rom.design import FieldSpec

GROUP = "poppet_workbench.valves"
DEFAULT_VALVE = "poppet"


class ValveTypeError(WorkbenchError, ValueError):
    """An unknown valve type, or designs of one valve type given where another is expected
    (a model trained on one valve asked about another)."""


@runtime_checkable
class ValveModel(Protocol):
    """What a valve type gives the workbench (rom.valves.poppet and rom.valves.dsrv are the
    two implementations): the attributes below, and the methods.

    Attributes
    ----------
    name : str
        The type's name: a design file's and a frame's ``valve``.
    description, states, design_class, fields, field_by_name, roles, outputs
        What it is, its state vector (with units), its frozen design class, its numeric
        fields (`rom.design.FieldSpec`: unit, valid range, default) and their roles
        (design, installation, operating, coefficient), its output columns (unit, meaning).
    default_space, envelope, spec_defaults, tolerances, priors
        Its sampled ranges, operating envelope, spec, tolerance table and calibration
        priors.
    design_columns, option_fields
        Every design column (numeric fields, then the text ones), and each text field's
        default and allowed values.
    targets, class_target, config_defaults
        What its surrogates learn, the bool output its classifier learns, and its config
        sections' defaults.
    """

    name: str  # the type's name: a design file's and a frame's `valve`
    description: str
    states: tuple[str, ...]  # the state vector's entries, with units

    # read-only members (properties: the poppet's are, importing rom.design when first read)
    @property  # the frozen design dataclass
    def design_class(self) -> type[Any]: ...

    @property  # rom.design.FieldSpec per numeric field
    def fields(self) -> tuple[FieldSpec, ...]: ...

    @property
    def field_by_name(self) -> dict[str, FieldSpec]: ...

    @property  # field -> design | installation | operating | coefficient
    def roles(self) -> dict[str, str]: ...

    @property  # output column -> (unit, meaning)
    def outputs(self) -> dict[str, tuple[str, str]]: ...

    default_space: dict[str, Any]  # the sampled (dataset) ranges: {lo, hi[, log]} or a value
    envelope: dict[str, tuple[float, ...]]  # the operating points a design is judged over
    spec_defaults: dict[str, Any]
    tolerances: dict[str, dict[str, Any]]
    priors: dict[str, str]  # calibration priors of the coefficients

    @property  # every design column (numeric fields, then options)
    def design_columns(self) -> tuple[str, ...]: ...

    @property  # text field -> (default, allowed)
    def option_fields(self) -> dict[str, tuple[str, tuple[str, ...]]]: ...

    targets: tuple[str, ...]  # what its surrogates learn; the first is stability_margin
    class_target: str  # the bool output its classifier learns (p_hard)
    config_defaults: dict[str, dict[str, Any]]  # config sections' defaults for it (a config wins)

    def columns(self, designs: Any) -> dict[str, np.ndarray]:
        """The design columns of a query, defaults filled.

        Parameters
        ----------
        designs : design, dict, list of those, or DataFrame
            The query, in any form `rom.evaluate` takes.

        Returns
        -------
        dict
            ``{column: numpy array}`` for every entry of `design_columns`.
        """
        ...

    def validation_messages(self, cols: Mapping[str, Any]) -> np.ndarray:
        """Why each row of a query is not a valid design.

        Parameters
        ----------
        cols : dict
            Design columns, as `columns` gives them.

        Returns
        -------
        numpy.ndarray of str
            ``""`` for each valid row, else the message naming the field, its value and
            its valid range.
        """
        ...

    def design(self, **values: Any) -> Any:
        """A design of this type.

        Parameters
        ----------
        **values
            Any of its fields by name; the others take their defaults.

        Returns
        -------
        design_class
            The frozen, validated design.
        """
        ...

    def design_from_dict(self, values: Mapping[str, Any]) -> Any:
        """A design of this type from a mapping (a design file's, a frame row's).

        Parameters
        ----------
        values : mapping
            Field names to values; unknown names are an error.

        Returns
        -------
        design_class
            The design.
        """
        ...

    def params(self, designs: Any) -> Any:
        """The SI model parameters of valid designs: what `rhs` and `jacobian` take.

        Parameters
        ----------
        designs : design, dict, list of those, or DataFrame
            The designs.

        Returns
        -------
        object
            The type's batched parameters, one entry per design.

        Raises
        ------
        InvalidDesignError
            An invalid design.
        """
        ...

    def autonomous(self, design: Any) -> tuple[Callable[[np.ndarray], np.ndarray], np.ndarray,
                                               np.ndarray, Callable[[np.ndarray], np.ndarray]]:
        """One design's autonomous field, the ripple off: what the continuation
        (`rom.dynamics`) shoots periodic orbits of.

        Parameters
        ----------
        design : design_class
            The design, at its flow.

        Returns
        -------
        f : callable
            ``f(y) -> dy/dt`` of one state vector.
        y_eq : numpy.ndarray
            The equilibrium.
        scale : numpy.ndarray
            Each state's scale (the shooting works in scaled states).
        jac : callable
            ``jac(y)``, the exact Jacobian of `f`.
        """
        ...

    def rhs(self, t: float, y: npt.ArrayLike, params: Any) -> np.ndarray:
        """The right-hand side of the model's ODE, dy/dt.

        Parameters
        ----------
        t : float
            Time [s].
        y : numpy.ndarray
            The states of the n designs in `params`, (n, k) (`states`).
        params : object
            The model's batched SI parameters (`params`).

        Returns
        -------
        numpy.ndarray
            dy/dt, (n, k).
        """
        ...

    def jacobian(self, t: float, y: npt.ArrayLike, params: Any) -> np.ndarray:
        """The exact Jacobian of `rhs` with respect to the state.

        Parameters
        ----------
        t, y, params
            As `rhs`.

        Returns
        -------
        numpy.ndarray
            d(dy/dt)/dy, (n, k, k).
        """
        ...

    def equilibrium(self, design: Any) -> Any:
        """The steady state of a design at its operating point.

        Parameters
        ----------
        design : design_class
            The design.

        Returns
        -------
        object
            The equilibrium state, its pressures and lift, and whether it is on a stop.
        """
        ...

    def linear_stability(self, design: Any) -> Any:
        """The eigenvalues of the Jacobian at the equilibrium.

        Parameters
        ----------
        design : design_class
            The design.

        Returns
        -------
        object
            The stability margin (the least damping ratio, the minimum over the
            eigenvalues of -Re(lambda) / |lambda|), its frequency and the eigenvalues.
        """
        ...

    def simulate(self, design: Any, *args: Any, **options: Any) -> Any:
        """A time run of the nonlinear model from rest.

        Parameters
        ----------
        design : design_class
            The design.
        **options
            The run's length, sample rate and solver.

        Returns
        -------
        object
            The time series of the states and the derived signals.
        """
        ...

    def evaluate(self, designs: Any, **options: Any) -> pd.DataFrame:
        """Every output of this type for a batch of designs: one row per design.

        Parameters
        ----------
        designs : design, dict, list of those, or DataFrame
            The batch.
        **options
            As `rom.evaluate`.

        Returns
        -------
        pandas.DataFrame
            The design columns and `outputs`, a ``status`` per row.
        """
        ...


@functools.cache
def _registered() -> dict[str, EntryPoint]:
    return {ep.name: ep for ep in entry_points(group=GROUP)}


def valve_names() -> tuple[str, ...]:
    """The registered valve types.

    Returns
    -------
    tuple of str
        Their names, sorted (the entry points of the group `GROUP`).

    Examples
    --------
    >>> from rom.valves import valve_names
    >>> {"poppet", "dsrv"} <= set(valve_names())
    True
    """
    return tuple(sorted(_registered()))


@functools.cache
def valve_type(name: str) -> ValveModel:
    """The registered valve type `name`.

    Parameters
    ----------
    name : str
        A registered type: ``"poppet"``, ``"dsrv"`` (`valve_names` lists them).

    Returns
    -------
    ValveModel
        The type (loaded from its entry point on first use).

    Raises
    ------
    ValveTypeError
        An unknown name; the message lists the registered ones.

    Examples
    --------
    >>> from rom.valves import valve_type
    >>> valve_type("dsrv").states
    ('x [m]', 'v [m/s]', 'p [Pa]')
    """
    eps = _registered()
    if not isinstance(name, str) or name not in eps:
        raise ValveTypeError(f"valve={name!r} is not a registered valve type "
                             f"({with_suggestions([str(name)], list(eps))} is unknown); "
                             f"registered: {list(valve_names())}")
    valve: ValveModel = eps[name].load()
    return valve


def valve_of(designs: Any) -> str:
    """The valve type of designs: a design object's `valve`, a frame's or a dict's `valve`
    column (one type per call: a mix is a ValveTypeError), the poppet otherwise.

    Parameters
    ----------
    designs : design, dict, list of those, or pandas.DataFrame
        The designs, in any form `rom.evaluate` takes.

    Returns
    -------
    str
        The type's registered name (`DEFAULT_VALVE` where nothing names one).

    Raises
    ------
    ValveTypeError
        Designs of more than one type.

    Examples
    --------
    >>> import pandas as pd
    >>> from rom import Design
    >>> from rom.valves import valve_of
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> valve_of(Design()), valve_of([DsrvDesign()]), valve_of(pd.DataFrame({"flow_lpm": [7.0]}))
    ('poppet', 'dsrv', 'poppet')
    >>> valve_of([Design(), DsrvDesign()])
    Traceback (most recent call last):
    ...
    rom.valves.ValveTypeError: designs of several valve types in one call: ['dsrv', 'poppet']...
    """
    import numpy as np
    import pandas as pd

    kinds: Any  # an array or a list of the type names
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
        return str(getattr(designs, "valve", DEFAULT_VALVE))
    if len(kinds) > 1:
        raise ValveTypeError(f"designs of several valve types in one call: {sorted(kinds)}; "
                             "give each type its own call")
    return str(kinds[0]) if len(kinds) else DEFAULT_VALVE


def require_valve(designs: Any, expected: str, what: str) -> None:
    """ValveTypeError unless `designs` are of valve type `expected` (e.g. a model trained on
    the poppet asked about a dsrv).

    Parameters
    ----------
    designs : design, dict, list of those, or pandas.DataFrame
        The designs (`valve_of`).
    expected : str
        The valve type they must be.
    what : str
        What asks, for the message (e.g. "model 'default'").

    Raises
    ------
    ValveTypeError
        The designs are of another type (or of several).

    Examples
    --------
    >>> from rom import Design
    >>> from rom.valves import require_valve
    >>> require_valve(Design(), "poppet", "this model")
    >>> require_valve(Design(), "dsrv", "this model")
    Traceback (most recent call last):
    ...
    rom.valves.ValveTypeError: this model is for valve type 'dsrv'; these designs are 'poppet'
    """
    got = valve_of(designs)
    if got != expected:
        raise ValveTypeError(f"{what} is for valve type {expected!r}; these designs are "
                             f"{got!r}")


__all__ = ["GROUP", "DEFAULT_VALVE", "ValveTypeError", "ValveModel", "valve_names", "valve_type",
           "valve_of", "require_valve"]
