"""The design of a poppet valve: public parameter names (units in the name), nominal values of
docs/physics.md §9 (docs/outputs.md), roles, and validation: written once, vectorized over columns
(`validation_messages`), so that a single `Design` raises and a batch gets status rows."""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rom.errors import WorkbenchError, closest_name, with_suggestions  # noqa: F401
from rom.physics.fluid import FLUIDS
from rom.valves.design_files import DesignFileError  # noqa: F401  (re-exported)


class InvalidDesignError(WorkbenchError, ValueError):
    """A design parameter is outside what the model accepts; the message names the field,
    the value and the valid range."""


class UnknownParameterError(InvalidDesignError, TypeError):
    """A design parameter name that does not exist (with the closest valid name)."""


class DesignTypeError(InvalidDesignError, TypeError):
    """Designs given as something that is not a design (a string, a number, None)."""


@dataclass(frozen=True)
class FieldSpec:
    """One numeric design field: default, valid range, unit, symbol and description.

    Attributes
    ----------
    name : str
        The field's name (a Design attribute and a design column).
    default : float
        The nominal design's value.
    lo : float
        Lower end of the valid range.
    hi : float
        Upper end of the valid range (included).
    lo_open : bool
        `lo` itself is excluded.
    unit : str
        The unit ("-" for a dimensionless field).
    symbol : str
        The symbol in docs/physics.md.
    description : str
        What the field is.
    integer : bool
        Only whole numbers are valid.
    reason : str
        Why the range ends where it does, when it is not obvious ('' otherwise).

    Examples
    --------
    >>> from rom.design import FIELD_BY_NAME
    >>> spec = FIELD_BY_NAME["seat_diameter_mm"]
    >>> spec.default, spec.symbol, spec.range_text()
    (5.0, 'd1', '(0, 100] mm')
    """

    name: str
    default: float
    lo: float
    hi: float
    lo_open: bool  # lo itself is excluded
    unit: str
    symbol: str
    description: str
    integer: bool = False
    reason: str = ""  # why the range ends where it does, when it is not obvious

    def range_text(self) -> str:
        """'[lo, hi] unit', and the reason for the range where there is one.

        Returns
        -------
        str
            E.g. '(0, 1000] L/min', or '[0.01, 10000] g (a lighter spool ...)'.
        """
        left = "(" if self.lo_open else "["
        return (f"{left}{self.lo:g}, {self.hi:g}] {self.unit}"
                + (f" ({self.reason})" if self.reason else ""))


def _f(name: str, default: float, lo: float, hi: float, unit: str, symbol: str,
       description: str, lo_open: bool = True, integer: bool = False,
       reason: str = "") -> FieldSpec:
    return FieldSpec(name, default, lo, hi, lo_open, unit, symbol, description, integer,
                     reason)


# Physically admissible ranges (wider than the default design space of configs/default.toml).
FIELDS: tuple[FieldSpec, ...] = (
    _f("orifice_diameter_mm", 1.8, 0, 20, "mm", "d_or", "diameter of each return orifice"),
    _f("orifice_count", 4, 1, 32, "-", "n_or", "number of return orifices", False, True),
    _f("seat_diameter_mm", 5.0, 0, 100, "mm", "d1", "seat diameter"),
    _f("cone_half_angle_deg", 30.0, 1, 89, "deg", "alpha", "cone half angle", False),
    _f("spool_diameter_mm", 8.0, 0, 200, "mm", "d3", "spool (piston) diameter"),
    _f("spool_mass_g", 8.0, 0.01, 1e4, "g", "m", "spool mass plus 1/3 of the spring", False,
       reason="a lighter spool makes the contact ring faster than any solver step"),
    _f("spring_rate_n_per_mm", 8.0, 0, 1e4, "N/mm", "K", "spring rate"),
    _f("spring_preload_mm", 3.0, 0, 100, "mm", "x0", "spring pre-compression"),
    _f("max_stroke_mm", 1.0, 0, 50, "mm", "X", "stroke limit"),
    _f("radial_clearance_um", 6.0, 0, 1000, "um", "h", "radial clearance of the guide"),
    _f("guide_length_mm", 5.0, 0, 1000, "mm", "L2", "guide (cylindrical) length"),
    _f("damping_length_mm", 5.0, 0, 1000, "mm", "L", "damping length (transient flow force)",
       False),
    _f("inlet_volume_cm3", 8.0, 0, 1e4, "cm3", "V1", "inlet chamber volume"),
    _f("spool_top_volume_cm3", 0.05, 0, 1e3, "cm3", "V2", "spool-top chamber volume"),
    _f("return_volume_cm3", 10.0, 0, 1e4, "cm3", "V3", "spring/return chamber volume"),
    _f("return_line_diameter_mm", 6.0, 0, 200, "mm", "d", "return line inner diameter"),
    _f("return_line_length_m", 2.0, 0, 1000, "m", "l", "return line length"),
    _f("flow_lpm", 7.0, 0, 1000, "L/min", "Q0", "mean supply flow"),
    _f("tank_pressure_mpa", 0.5, 0, 50, "MPa", "p_t", "tank (compensator) pressure", False),
    _f("fluid_temp_c", 38.0, -40, 100, "degC", "T", "fluid temperature", False),
    _f("bulk_modulus_mpa", 1400.0, 10, 1e5, "MPa", "E", "effective bulk modulus", False,
       reason="below 10 MPa the liquid is mostly gas, outside the model; entrained air "
       "belongs in air_fraction_pct"),
    _f("ripple_pct", 2.0, 0, 50, "%", "eps", "supply flow ripple amplitude", False),
    _f("ripple_freq_hz", 600.0, 0, 1e5, "Hz", "f_r", "supply flow ripple frequency"),
    _f("discharge_coeff", 0.7, 0, 1, "-", "Cd_max", "seat discharge coefficient (turbulent)"),
    _f("orifice_coeff", 0.7, 0, 1, "-", "Cc_max", "return orifice discharge coefficient"),
    _f("critical_flow_number", 1000.0, 0, 1e6, "-", "lambda_crit", "critical flow number"),
    _f("jet_force_coeff", 0.5, 0, 5, "-", "k_jet", "jet (steady flow) force coefficient", False),
    _f("contact_stiffness_n_per_mm", 20000.0, 0, 1e8, "N/mm", "k_c", "stop contact stiffness"),
    _f("contact_damping_ratio", 0.3, 0, 10, "-", "zeta_c", "stop contact damping ratio", False),
    _f("coulomb_friction_n", 0.0, 0, 1e3, "N", "F_c", "Coulomb friction force", False),
    _f("air_fraction_pct", 0.0, 0, 50, "%", "a0", "entrained air at atmospheric pressure",
       False),
)
FIELD_BY_NAME: dict[str, FieldSpec] = {f.name: f for f in FIELDS}
NUMERIC_FIELDS: tuple[str, ...] = tuple(f.name for f in FIELDS)
FLOW_FORCE_MODELS = ("jet", "paper")
OPTION_FIELDS: dict[str, tuple[str, tuple[str, ...]]] = {
    "fluid": ("skydrol_ld4", tuple(FLUIDS)),
    "flow_force": ("jet", FLOW_FORCE_MODELS),
}
DESIGN_COLUMNS: tuple[str, ...] = NUMERIC_FIELDS + tuple(OPTION_FIELDS)
# Who sets each input: the valve maker ("design", the rest), the customer's system
# ("installation"), the duty cycle ("operating"), the model's own ("coefficient": calibrated).
ROLE_FIELDS: dict[str, tuple[str, ...]] = {
    "installation": ("inlet_volume_cm3", "bulk_modulus_mpa", "air_fraction_pct",
                     "tank_pressure_mpa", "ripple_pct", "ripple_freq_hz",
                     "return_line_diameter_mm", "return_line_length_m"),
    "operating": ("flow_lpm", "fluid_temp_c"), "coefficient": (
        "discharge_coeff", "orifice_coeff", "critical_flow_number", "jet_force_coeff",
        "contact_stiffness_n_per_mm", "contact_damping_ratio", "coulomb_friction_n")}
FIELD_DEFAULTS: dict[str, Any] = {**{f.name: f.default for f in FIELDS},
                                  **{k: d for k, (d, _) in OPTION_FIELDS.items()}}
ROLE_OF: dict[str, str] = {f.name: next((r for r, names in ROLE_FIELDS.items()
                                         if f.name in names), "design") for f in FIELDS}
# the ranges as column vectors (field x 1), for validating every field of a batch at once
_LO, _HI = (np.array([[getattr(f, k)] for f in FIELDS], dtype=float) for k in ("lo", "hi"))
_LO_OPEN, _INTEGER = (np.array([[getattr(f, k)] for f in FIELDS]) for k in ("lo_open",
                                                                             "integer"))


def validation_messages(cols: Mapping[str, Any]) -> np.ndarray:
    """Validate design columns (arrays of equal length, every field present).

    Returns an object array of messages, "" where the row is valid; each message names the
    field, the value and what is valid.

    Parameters
    ----------
    cols : Mapping of str to array_like
        Every design column (DESIGN_COLUMNS), numeric fields as floats, options as strings.
        Besides each field's range, the cross-field rules are checked: the spool wider than
        the seat, the stroke below where the seat area stops growing, the return volume
        above twice the swept volume, and the temperature within the fluid's range.

    Returns
    -------
    numpy.ndarray
        One message per row (object array), '' for a valid row; the first failing check
        names the row.

    Examples
    --------
    >>> import numpy as np
    >>> from rom import Design
    >>> from rom.batch import design_columns
    >>> from rom.design import validation_messages
    >>> cols = dict(design_columns([Design(), Design()]))
    >>> cols["flow_lpm"] = np.array([7.0, -1.0])
    >>> validation_messages(cols).tolist()
    ['', 'flow_lpm=-1 is outside the valid range (0, 1000] L/min']
    """
    n = len(np.atleast_1d(cols[NUMERIC_FIELDS[0]]))
    msgs = np.full(n, "", dtype=object)

    def flag(bad: np.ndarray, text_of: Callable[..., str]) -> None:
        if not bad.any():
            return
        for i in np.flatnonzero(bad & (msgs == "")):
            msgs[i] = text_of(i)

    num = {k: np.atleast_1d(np.asarray(cols[k], dtype=float)) for k in NUMERIC_FIELDS}
    same = all(len(v) == n for v in num.values())
    values = np.vstack(list(num.values()) if same else np.broadcast_arrays(*num.values()))
    with np.errstate(invalid="ignore"):  # every field at once; messages only where one fails
        nonfinite = ~np.isfinite(values)
        outside = (np.where(_LO_OPEN, values <= _LO, values < _LO) | (values > _HI)
                   | (_INTEGER & (values != np.round(values))))
    if (nonfinite | outside).any():
        for j, spec in enumerate(FIELDS):  # field order: the first failing check names a row
            v = num[spec.name]
            flag(nonfinite[j], lambda i, s=spec, v=v: (
                f"{s.name}={float(v[i])!r} is not a finite number; valid range "
                f"{s.range_text()}"))
            flag(outside[j], lambda i, s=spec, v=v: (
                f"{s.name}={v[i]:g} is outside the valid range {s.range_text()}"
                + (" (an integer)" if s.integer else "")))
    for key, (_, allowed) in OPTION_FIELDS.items():
        opt = np.atleast_1d(np.asarray(cols[key], dtype=object))
        bad = np.array([o not in allowed for o in opt])
        flag(bad, lambda i, k=key, o=opt, a=allowed: f"{k}={o[i]!r} is not one of {list(a)}")

    d1, d3 = num["seat_diameter_mm"], num["spool_diameter_mm"]
    flag(d3 <= d1, lambda i: (
        f"spool_diameter_mm={d3[i]:g} must be larger than seat_diameter_mm={d1[i]:g} "
        "(p2 acts on the annulus As - A1)"))
    alpha = np.radians(num["cone_half_angle_deg"])
    with np.errstate(divide="ignore", invalid="ignore"):
        x_max = num["seat_diameter_mm"] / (2 * np.sin(alpha) * np.cos(alpha))
    stroke = num["max_stroke_mm"]
    flag(stroke >= x_max, lambda i: (
        f"max_stroke_mm={stroke[i]:g} must be below {x_max[i]:.3g} mm, where the frustum "
        "seat area of Eq. (4) stops growing with the opening"))
    with np.errstate(over="ignore", invalid="ignore"):  # out-of-range rows are flagged above
        v3 = num["return_volume_cm3"] * 1e3  # mm^3
        swept = math.pi / 4 * d3**2 * stroke
    flag(v3 <= 2 * swept, lambda i: (
        f"return_volume_cm3={num['return_volume_cm3'][i]:g} must exceed twice the volume the "
        f"spool sweeps over its stroke ({2 * swept[i] / 1e3:.3g} cm3)"))
    temp = num["fluid_temp_c"]
    fluid = np.atleast_1d(np.asarray(cols["fluid"], dtype=object))
    for name, fl in FLUIDS.items():
        t_lo, t_hi = fl.valid_temp_c
        bad = (fluid == name) & ((temp < t_lo) | (temp > t_hi))
        flag(bad, lambda i, n=name, lo=t_lo, hi=t_hi: (
            f"fluid_temp_c={temp[i]:g} is outside the validity of fluid {n!r}: [{lo:g}, {hi:g}] "
            "degC (no extrapolation)"))
    return msgs


@dataclass(frozen=True)
class Design:
    """One poppet-valve design, frozen and validated.

    Parameters
    ----------
    **fields
        Any design field by its public name; every name carries its unit
        (`orifice_diameter_mm`, `spool_mass_g`, ...: docs/outputs.md lists them,
        `Design().describe()` prints them). A field left out takes its nominal value.

    Raises
    ------
    InvalidDesignError
        An unknown name ("did you mean"), or a value outside the field's valid range (the
        message names the field, the value and the range).

    Examples
    --------
    >>> Design().replace(orifice_diameter_mm=2.0).orifice_diameter_mm
    2.0
    >>> Design(orifice_diameter_mm=-1)
    Traceback (most recent call last):
    ...
    rom.design.InvalidDesignError: orifice_diameter_mm=-1 is outside the valid range (0, 20] mm
    """

    orifice_diameter_mm: float = 1.8
    orifice_count: int = 4
    seat_diameter_mm: float = 5.0
    cone_half_angle_deg: float = 30.0
    spool_diameter_mm: float = 8.0
    spool_mass_g: float = 8.0
    spring_rate_n_per_mm: float = 8.0
    spring_preload_mm: float = 3.0
    max_stroke_mm: float = 1.0
    radial_clearance_um: float = 6.0
    guide_length_mm: float = 5.0
    damping_length_mm: float = 5.0
    inlet_volume_cm3: float = 8.0
    spool_top_volume_cm3: float = 0.05
    return_volume_cm3: float = 10.0
    return_line_diameter_mm: float = 6.0
    return_line_length_m: float = 2.0
    flow_lpm: float = 7.0
    tank_pressure_mpa: float = 0.5
    fluid_temp_c: float = 38.0
    bulk_modulus_mpa: float = 1400.0
    ripple_pct: float = 2.0
    ripple_freq_hz: float = 600.0
    discharge_coeff: float = 0.7
    orifice_coeff: float = 0.7
    critical_flow_number: float = 1000.0
    jet_force_coeff: float = 0.5
    contact_stiffness_n_per_mm: float = 20000.0
    contact_damping_ratio: float = 0.3
    coulomb_friction_n: float = 0.0
    air_fraction_pct: float = 0.0
    fluid: str = "skydrol_ld4"
    flow_force: str = "jet"

    def __post_init__(self) -> None:
        cols: dict[str, list[Any]] = {}
        for k in NUMERIC_FIELDS:
            value = getattr(self, k)
            if msg := number_message(k, value):
                raise InvalidDesignError(msg)
            cols[k] = [float(value)]
        for k, (_, allowed) in OPTION_FIELDS.items():
            value = getattr(self, k)
            if not isinstance(value, str):
                raise InvalidDesignError(f"{k}={value!r} must be a string, one of {list(allowed)}")
            cols[k] = [value]
        if msg := validation_messages(cols)[0]:
            raise InvalidDesignError(msg)

    def replace(self, **changes: Any) -> Design:
        """A copy with some fields changed, validated again.

        Parameters
        ----------
        **changes
            ``field=value`` for any design field.

        Returns
        -------
        Design
            The new design (this one is unchanged: designs are frozen).

        Raises
        ------
        InvalidDesignError
            An unknown field or a value outside its valid range.

        Examples
        --------
        >>> Design().replace(orifice_diameter_mm=2.5).changes()
        {'orifice_diameter_mm': 2.5}
        """
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Every field and its value.

        Returns
        -------
        dict
            ``{field: value}`` of all fields (`from_dict` builds the design back).

        Examples
        --------
        >>> Design.from_dict(Design().to_dict()) == Design()
        True
        """
        return dataclasses.asdict(self)

    def changes(self) -> dict[str, Any]:
        """The values that differ from the nominal design.

        Returns
        -------
        dict
            ``{field: value}`` of the fields whose value is not the nominal's.

        Examples
        --------
        >>> Design(spool_mass_g=9.0).changes()
        {'spool_mass_g': 9.0}
        """
        return {k: v for k, v in self.to_dict().items() if v != FIELD_DEFAULTS[k]}

    def describe(self) -> str:
        """Every parameter as a table: name, symbol, value, unit, nominal, valid range, meaning.

        Returns
        -------
        str
            One line per field; ``*`` marks the values that differ from the nominal.

        Examples
        --------
        >>> Design(orifice_diameter_mm=2.0).describe().splitlines()[1].split()[:6]
        ['*', 'orifice_diameter_mm', 'd_or', '2', 'mm', '1.8']
        """
        rows = []
        for spec in FIELDS:
            v = getattr(self, spec.name)
            left = "(" if spec.lo_open else "["
            rows.append((spec.name, spec.symbol, f"{v:g}", spec.unit, f"{spec.default:g}",
                         f"{left}{spec.lo:g}, {spec.hi:g}]", ROLE_OF[spec.name],
                         spec.description, "*" if v != spec.default else ""))
        rows += [(key, "", getattr(self, key), "", default, "|".join(allowed), "design",
                  f"{key} model", "*" if getattr(self, key) != default else "")
                 for key, (default, allowed) in OPTION_FIELDS.items()]
        head = ("parameter", "symbol", "value", "unit", "nominal", "valid range", "role",
                "meaning", "")
        w = [max(len(str(r[j])) for r in [head, *rows]) for j in range(8)]
        return "\n".join(f"{r[8]:1} " + "  ".join(str(c).ljust(w[j]) for j, c in
                                                 enumerate(r[:8])).rstrip()
                         for r in [head, *rows])

    def to_toml(self, path: str | Path, note: str = "") -> Path:
        """Write the values that differ from the nominal to a design file (TOML).

        Parameters
        ----------
        path : str or Path
            The file to write (its folder is created).
        note : str
            A line for the file's header (e.g. the study and its verified figures); the header
            also says what wrote the file and when.

        Returns
        -------
        Path
            The file written; `from_toml` reads it back to an equal design.

        Raises
        ------
        OutputError
            The file cannot be written.

        Examples
        --------
        >>> import tempfile, pathlib
        >>> path = pathlib.Path(tempfile.mkdtemp()) / "design.toml"
        >>> d = Design(orifice_diameter_mm=2.2)
        >>> Design.from_toml(d.to_toml(path)) == d
        True
        """
        from rom.valves.design_files import write_design

        return write_design(self, path, note)

    @classmethod
    def from_toml(cls, path: str | Path) -> Any:
        """Read a design file (what `to_toml` and the search write).

        Parameters
        ----------
        path : str or Path
            The file (TOML, unit-suffixed keys; bounded in size, depth and key count).

        Returns
        -------
        Design
            The design; a file that names another valve type (``valve = "dsrv"``) gives that
            type's design.

        Raises
        ------
        DesignFileError
            The file cannot be read, is not valid TOML, or has an unknown key (named, with
            "did you mean") or a value outside its valid range.
        """
        from rom.valves.design_files import read_design

        return read_design(path)

    def __repr__(self) -> str:
        """Design() for the nominal; otherwise only what differs from it, numbers to 6
        significant digits (`to_dict()` keeps every digit)."""
        args = ", ".join(f"{k}={v:.6g}" if isinstance(v, float) else f"{k}={v!r}"
                         for k, v in self.changes().items())
        return f"Design({args})"

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> Any:
        """Build a design from a mapping of field names.

        Parameters
        ----------
        values : mapping
            ``{field: value}``; the missing fields take their nominal values, numpy scalars are
            accepted, and a ``valve`` entry naming another valve type gives that type's design.

        Returns
        -------
        Design
            The design.

        Raises
        ------
        InvalidDesignError
            An unknown name ("did you mean") or a value outside its valid range.
        """
        if values.get("valve", "poppet") != "poppet":
            from rom.valves import valve_type

            return valve_type(values["valve"]).design_from_dict(values)
        values = {k: v for k, v in values.items() if k != "valve"}
        if unknown := set(values) - set(DESIGN_COLUMNS):
            raise UnknownParameterError(unknown_text(unknown))
        kwargs = {}
        for k, v in values.items():
            if k in FIELD_BY_NAME and isinstance(v, (np.integer, np.floating)):
                v = v.item()
            if k == "orifice_count" and isinstance(v, float) and v.is_integer():
                v = int(v)
            kwargs[k] = v
        return cls(**kwargs)


_dataclass_init = Design.__init__


@functools.wraps(_dataclass_init)
def _checked_init(self: Design, *args: Any, **kwargs: Any) -> None:
    if unknown := set(kwargs) - set(DESIGN_COLUMNS):
        raise UnknownParameterError(unknown_text(unknown))
    _dataclass_init(self, *args, **kwargs)


# an unknown keyword gets "did you mean", not a bare TypeError (a deliberate method patch)
Design.__init__ = _checked_init  # type: ignore[method-assign]


def number_message(name: str, value: Any) -> str:
    """'' if `value` is a real number (not a bool, complex or string) that fits a float;
    otherwise the message naming the field, the value and the valid range.

    Parameters
    ----------
    name : str
        A numeric design field (a key of FIELD_BY_NAME).
    value : object
        The value given for it.

    Returns
    -------
    str
        '' for a real number, else the message (the range is not checked here).

    Examples
    --------
    >>> from rom.design import number_message
    >>> number_message("flow_lpm", 7), number_message("flow_lpm", True)
    ('', 'flow_lpm=True is not a real number (bool); valid range (0, 1000] L/min')
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(
            value, (int, float, np.integer, np.floating)):
        return (f"{name}={value!r} is not a real number ({type(value).__name__}); "
                f"valid range {FIELD_BY_NAME[name].range_text()}")
    try:
        float(value)
    except OverflowError:
        return f"{name}={value!r} is too large for a float; valid range " \
            f"{FIELD_BY_NAME[name].range_text()}"
    return ""


def unknown_text(unknown: Iterable[object]) -> str:
    """The message for unknown design parameter names: each with its closest valid name.

    Parameters
    ----------
    unknown : iterable
        The unknown names (sorted by str in the message).

    Returns
    -------
    str
        The names, their suggestions and the list of valid names.

    Examples
    --------
    >>> from rom.design import unknown_text
    >>> unknown_text({"flow_lmp"})
    "unknown design parameter(s): 'flow_lmp' (did you mean 'flow_lpm'?); valid names: [...]"
    """
    names = with_suggestions(sorted(unknown, key=str), DESIGN_COLUMNS)
    return f"unknown design parameter(s): {names}; valid names: {list(DESIGN_COLUMNS)}"


# design files (any valve type): rom.valves.design_files


__all__ = ["InvalidDesignError", "UnknownParameterError", "DesignTypeError", "FieldSpec", "FIELDS",
           "FIELD_BY_NAME", "NUMERIC_FIELDS", "FLOW_FORCE_MODELS", "OPTION_FIELDS",
           "DESIGN_COLUMNS", "ROLE_FIELDS", "FIELD_DEFAULTS", "ROLE_OF", "validation_messages",
           "Design", "number_message", "unknown_text"]
