"""The design of a direct spring-operated relief valve on a compressible reservoir (`dsrv`,
docs/physics.md "The second valve type"): its public fields (units in the names), their
valid ranges and roles, validation by columns, and the frozen `DsrvDesign`."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rom.design import FieldSpec, InvalidDesignError, UnknownParameterError, number_message
from rom.errors import with_suggestions
from rom.physics.fluid import FLUIDS

VALVE = "dsrv"


def _f(name: str, default: float, lo: float, hi: float, unit: str, symbol: str,
       description: str, lo_open: bool = True, reason: str = "") -> FieldSpec:
    return FieldSpec(name, default, lo, hi, lo_open, unit, symbol, description, False, reason)


# The default valve: a 4 mm seat set by 100 N of preload (7.96 MPa cracking) on a 50 cm3
# reservoir; damped too little to be stable just above cracking (kappa = 5 < beta sqrt(delta)
# = 9.1): it chatters below its Hopf flow, 11.7 L/min, and is stable above.
FIELDS: tuple[FieldSpec, ...] = (
    _f("seat_diameter_mm", 4.0, 0, 100, "mm", "D", "seat bore diameter"),
    _f("poppet_mass_g", 5.0, 0.01, 1e4, "g", "m", "poppet mass plus 1/3 of the spring", False),
    _f("damping_n_s_per_m", 50.0, 0, 1e6, "N s/m", "c", "viscous damping of the poppet",
       False),
    _f("spring_rate_n_per_mm", 20.0, 0, 1e4, "N/mm", "k", "spring rate"),
    _f("spring_preload_mm", 5.0, 0, 100, "mm", "x0", "spring pre-compression"),
    _f("max_stroke_mm", 2.0, 0, 50, "mm", "X", "stroke limit"),
    _f("reservoir_volume_cm3", 50.0, 0, 1e6, "cm3", "V", "reservoir (upstream) volume"),
    _f("bulk_modulus_mpa", 1400.0, 10, 1e5, "MPa", "E", "effective bulk modulus", False),
    _f("discharge_coeff", 0.65, 0, 1, "-", "C_d", "seat discharge coefficient"),
    _f("flow_lpm", 20.0, 0, 1e4, "L/min", "Q", "pump flow into the reservoir"),
    _f("fluid_temp_c", 40.0, -40, 100, "degC", "T", "fluid temperature (density)", False),
    _f("contact_stiffness_n_per_mm", 20000.0, 0, 1e8, "N/mm", "k_c",
       "seat and stop contact stiffness (penalty)"),
    _f("contact_damping_ratio", 0.3, 0, 10, "-", "zeta_c", "contact damping ratio", False),
)
FIELD_BY_NAME: dict[str, FieldSpec] = {f.name: f for f in FIELDS}
NUMERIC_FIELDS: tuple[str, ...] = tuple(f.name for f in FIELDS)
OPTION_FIELDS = {"fluid": ("skydrol_ld4", tuple(FLUIDS))}
DESIGN_COLUMNS: tuple[str, ...] = NUMERIC_FIELDS + tuple(OPTION_FIELDS)
ROLE_FIELDS = {"installation": ("reservoir_volume_cm3", "bulk_modulus_mpa"),
               "operating": ("flow_lpm", "fluid_temp_c"),
               "coefficient": ("discharge_coeff", "contact_stiffness_n_per_mm",
                               "contact_damping_ratio")}
ROLE_OF: dict[str, str] = {f.name: next((r for r, names in ROLE_FIELDS.items()
                                         if f.name in names), "design") for f in FIELDS}
FIELD_DEFAULTS: dict[str, Any] = {**{f.name: f.default for f in FIELDS},
                                  **{k: d for k, (d, _) in OPTION_FIELDS.items()}}


def validation_messages(cols: Mapping[str, Any]) -> np.ndarray:
    """"" per valid row, else a message naming the field, the value and the valid range.

    Parameters
    ----------
    cols : mapping
        Every column of `DESIGN_COLUMNS`: numbers (or arrays of one length) and ``fluid``.

    Returns
    -------
    numpy.ndarray of str
        One message per row: ``""``, a field outside its range or not finite, an unknown
        fluid, or a temperature outside the fluid's validity.

    Examples
    --------
    >>> from rom.valves.dsrv.design import FIELD_DEFAULTS, validation_messages
    >>> cols = {**FIELD_DEFAULTS, "seat_diameter_mm": [4.0, -1.0]}
    >>> list(validation_messages(cols))
    ['', 'seat_diameter_mm=-1 is outside the valid range (0, 100] mm']
    """
    n = len(np.atleast_1d(cols[NUMERIC_FIELDS[0]]))
    msgs = np.full(n, "", dtype=object)
    i: int | np.signedinteger[Any]  # the loops below bind it
    for spec in FIELDS:
        v = np.broadcast_to(np.atleast_1d(np.asarray(cols[spec.name], dtype=float)), (n,))
        with np.errstate(invalid="ignore"):
            bad = ~np.isfinite(v) | (v <= spec.lo if spec.lo_open else v < spec.lo) \
                | (v > spec.hi)
        for i in np.flatnonzero(bad & (msgs == "")):
            msgs[i] = (f"{spec.name}={v[i]:g} is outside the valid range {spec.range_text()}"
                       if np.isfinite(v[i]) else
                       f"{spec.name}={float(v[i])!r} is not a finite number; valid range "
                       f"{spec.range_text()}")
    fluid = np.broadcast_to(np.atleast_1d(np.asarray(cols["fluid"], dtype=object)), (n,))
    temp = np.broadcast_to(np.atleast_1d(np.asarray(cols["fluid_temp_c"], dtype=float)), (n,))
    for i in range(n):
        if msgs[i]:
            continue
        if fluid[i] not in FLUIDS:
            msgs[i] = f"fluid={fluid[i]!r} is not one of {list(FLUIDS)}"
            continue
        lo, hi = FLUIDS[fluid[i]].valid_temp_c
        if not lo <= temp[i] <= hi:
            msgs[i] = (f"fluid_temp_c={temp[i]:g} is outside the validity of fluid "
                       f"{fluid[i]!r}: [{lo:g}, {hi:g}] degC (no extrapolation)")
    return msgs


@dataclass(frozen=True)
class DsrvDesign:
    """One direct spring-operated relief valve (`valve = "dsrv"`); every field carries its
    unit in its name.

    Attributes
    ----------
    seat_diameter_mm : float
        Seat bore diameter D [mm], in (0, 100].
    poppet_mass_g : float
        Poppet mass plus 1/3 of the spring m [g], in [0.01, 1e4].
    damping_n_s_per_m : float
        Viscous damping of the poppet c [N s/m], in [0, 1e6].
    spring_rate_n_per_mm : float
        Spring rate k [N/mm], in (0, 1e4].
    spring_preload_mm : float
        Spring pre-compression x0 [mm], in (0, 100].
    max_stroke_mm : float
        Stroke limit X [mm], in (0, 50].
    reservoir_volume_cm3 : float
        Reservoir (upstream) volume V [cm3], in (0, 1e6].
    bulk_modulus_mpa : float
        Effective bulk modulus E [MPa], in [10, 1e5].
    discharge_coeff : float
        Seat discharge coefficient C_d [-], in (0, 1].
    flow_lpm : float
        Pump flow into the reservoir Q [L/min], in (0, 1e4].
    fluid_temp_c : float
        Fluid temperature [degC], in [-40, 100] and within the fluid's validity (density).
    contact_stiffness_n_per_mm : float
        Seat and stop penalty contact stiffness k_c [N/mm], in (0, 1e8].
    contact_damping_ratio : float
        Contact damping ratio zeta_c [-], in [0, 10].
    fluid : str
        The fluid (a key of rom.physics.fluid.FLUIDS).

    Raises
    ------
    InvalidDesignError
        A value that is not a finite number, outside its range, an unknown fluid or a
        temperature outside the fluid's validity.

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> DsrvDesign().replace(damping_n_s_per_m=80.0).damping_n_s_per_m
    80.0
    """

    seat_diameter_mm: float = 4.0
    poppet_mass_g: float = 5.0
    damping_n_s_per_m: float = 50.0
    spring_rate_n_per_mm: float = 20.0
    spring_preload_mm: float = 5.0
    max_stroke_mm: float = 2.0
    reservoir_volume_cm3: float = 50.0
    bulk_modulus_mpa: float = 1400.0
    discharge_coeff: float = 0.65
    flow_lpm: float = 20.0
    fluid_temp_c: float = 40.0
    contact_stiffness_n_per_mm: float = 20000.0
    contact_damping_ratio: float = 0.3
    fluid: str = "skydrol_ld4"

    valve = VALVE  # the valve type (a class attribute: not a field)

    def __post_init__(self) -> None:
        for k in NUMERIC_FIELDS:
            if msg := number_message(k, getattr(self, k)):
                raise InvalidDesignError(msg)
        cols: dict[str, list[float | str]] = {k: [float(getattr(self, k))]
                                              for k in NUMERIC_FIELDS}
        cols["fluid"] = [self.fluid]
        if msg := validation_messages(cols)[0]:
            raise InvalidDesignError(msg)

    def replace(self, **changes: Any) -> DsrvDesign:
        """A copy with some fields changed, validated again.

        Parameters
        ----------
        **changes
            ``field=value`` for any design field.

        Returns
        -------
        DsrvDesign
            The new design.

        Raises
        ------
        UnknownParameterError
            A name that is not a field.
        InvalidDesignError
            A value outside its valid range.
        """
        unknown = set(changes) - set(DESIGN_COLUMNS)
        if unknown:
            raise UnknownParameterError(_unknown(unknown))
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Every field and its value.

        Returns
        -------
        dict
            ``{field: value}`` of all fields (`from_dict` builds the design back).
        """
        return dataclasses.asdict(self)

    def changes(self) -> dict[str, Any]:
        """The values that differ from the default design.

        Returns
        -------
        dict
            ``{field: value}`` of the fields whose value is not the default.
        """
        return {k: v for k, v in self.to_dict().items() if v != FIELD_DEFAULTS[k]}

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> DsrvDesign:
        """From public names (a `valve` entry, if any, must say dsrv); unknown keys are an
        error naming them.

        Parameters
        ----------
        values : mapping
            Field names to values, and optionally ``valve = "dsrv"``.

        Returns
        -------
        DsrvDesign
            The design.

        Raises
        ------
        InvalidDesignError
            A ``valve`` other than dsrv, or an invalid value.
        UnknownParameterError
            A name that is not a field.
        """
        values = dict(values)
        v = values.pop("valve", VALVE)
        if v != VALVE:
            raise InvalidDesignError(f"valve={v!r}: these are the fields of a {VALVE} design")
        if unknown := set(values) - set(DESIGN_COLUMNS):
            raise UnknownParameterError(_unknown(unknown))
        return cls(**values)

    def to_toml(self, path: str | Path, note: str = "") -> Path:
        """Write the values that differ from the default to a design file (TOML).

        Parameters
        ----------
        path : str or Path
            The file to write (its folder is created).
        note : str
            Lines for the file's header.

        Returns
        -------
        Path
            The file written (`rom.valves.design_files.write_design`).

        Raises
        ------
        OutputError
            The file cannot be written.
        """
        from rom.valves.design_files import write_design

        return write_design(self, path, note)

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v:.6g}" if isinstance(v, float) else f"{k}={v!r}"
                         for k, v in self.changes().items())
        return f"DsrvDesign({args})"


def _unknown(names: Iterable[str]) -> str:
    return (f"unknown {VALVE} design parameter(s): "
            f"{with_suggestions(sorted(names), DESIGN_COLUMNS)}; valid names: "
            f"{list(DESIGN_COLUMNS)}")


__all__ = ["VALVE", "FIELDS", "FIELD_BY_NAME", "NUMERIC_FIELDS", "OPTION_FIELDS", "DESIGN_COLUMNS",
           "ROLE_FIELDS", "ROLE_OF", "FIELD_DEFAULTS", "validation_messages", "DsrvDesign"]
