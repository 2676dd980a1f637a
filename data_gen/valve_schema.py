"""The columns a dataset of one valve type holds (rom.valves): its design columns, outputs
and bookkeeping, which are text, which are flags, which may be NaN in an ok row, its nominal
design and its validation. data_gen.verify checks every part against the schema of the
valve its manifest names."""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class DatasetSchema:
    """The columns of a dataset of one valve type (build it with ``schema_of``).

    Attributes
    ----------
    valve : str
        The valve type (``rom.valves``).
    design_columns : tuple of str
        Every design column: the numeric fields, then the text ones.
    numeric : tuple of str
        The numeric design fields.
    options : tuple of str
        The text design fields (the poppet's fluid and flow_force).
    field_by_name : dict
        ``rom.design.FieldSpec`` (unit, valid range, default) per numeric field.
    nominal : dict
        The nominal design's value per design column.
    required : tuple of str
        The columns every part must hold.
    known : frozenset of str
        Every column a part may hold.
    text : tuple of str
        The text columns.
    bools : tuple of str
        The flag (bool) outputs.
    nullable : frozenset of str
        The columns that may be NaN in an ok row by definition.
    validate : callable
        ``validation_messages(cols)``: per row '' or why the design is invalid.

    Examples
    --------
    >>> from data_gen.valve_schema import schema_of
    >>> schema = schema_of("poppet")
    >>> schema.valve, schema.options, "flow_lpm" in schema.design_columns
    ('poppet', ('fluid', 'flow_force'), True)
    """

    valve: str
    design_columns: tuple[str, ...]
    numeric: tuple[str, ...]  # the numeric design fields
    options: tuple[str, ...]  # the text design fields (the fluid)
    field_by_name: dict[str, Any]
    nominal: dict[str, Any]
    required: tuple[str, ...]
    known: frozenset[str]
    text: tuple[str, ...]
    bools: tuple[str, ...]
    nullable: frozenset[str]  # NaN in an ok row by definition
    validate: Callable  # validation_messages(cols) -> "" per valid row


@functools.cache
def schema_of(valve: str = "poppet") -> DatasetSchema:
    """The dataset schema of valve type `valve` (ValveTypeError when it is not registered)."""
    if valve == "poppet":
        return _poppet()
    from rom.valves import valve_type

    vt = valve_type(valve)
    numeric = tuple(f.name for f in vt.fields)
    options = tuple(c for c in vt.design_columns if c not in numeric)
    outputs = tuple(vt.outputs)
    book = ("sample_id", "valve", "status", "message", "eval_seconds")
    return DatasetSchema(
        valve, tuple(vt.design_columns), numeric, options, dict(vt.field_by_name),
        vt.design().to_dict(), ("sample_id", *vt.design_columns, *outputs, "status", "message"),
        frozenset((*book, *vt.design_columns, *outputs)),
        ("sample_id", "valve", "status", "message", "margin_mode", *options),
        tuple(c for c, (unit, _) in vt.outputs.items() if unit == "bool"),
        frozenset(getattr(vt, "nullable_outputs", ())) | {"eval_seconds"},
        vt.validation_messages)


def units_for(columns, valve: str = "poppet") -> dict[str, str]:
    """The unit of each column of a dataset of valve type `valve`.

    Parameters
    ----------
    columns : iterable of str
        Column names.
    valve : str
        The valve type (``rom.valves``).

    Returns
    -------
    dict of str to str
        Column -> unit ('' for a column the valve type does not know).

    Raises
    ------
    ValveTypeError
        A valve type that is not registered.

    Examples
    --------
    >>> from data_gen.valve_schema import units_for
    >>> units_for(["flow_lpm", "fluid_temp_c", "sample_id"])
    {'flow_lpm': 'L/min', 'fluid_temp_c': 'degC', 'sample_id': 'id'}
    """
    if valve == "poppet":
        from rom.schema import units_of

        return units_of(columns)
    from rom.valves import valve_type

    vt = valve_type(valve)
    known = {**{k: f.unit for k, f in vt.field_by_name.items()},
             **{k: u for k, (u, _) in vt.outputs.items()}, "sample_id": "id",
             "eval_seconds": "s", "status": "code", "message": "text", "valve": "name",
             "fluid": "name"}
    return {c: known.get(c, "") for c in columns}


def _poppet() -> DatasetSchema:
    from rom.design import (
        DESIGN_COLUMNS,
        FIELD_BY_NAME,
        NUMERIC_FIELDS,
        OPTION_FIELDS,
        Design,
        validation_messages,
    )
    from rom.schema import BOOKKEEPING_SCHEMA, OPTIONAL_COLUMNS, OUTPUT_COLUMNS, OUTPUT_SCHEMA

    # The spectrum and function columns are optional: datasets made before them still load.
    # NaN in ok rows by definition: the paper's ROM where its K2 <= 0, the runs released from
    # the stroke limit of linearly unstable designs (not run), the tone of designs that are
    # not self-excited; eval_seconds is absent from extra parts.
    nullable = frozenset(("paper_xi", "paper_omega_hz", "released_x_pp_mm",
                          "released_oaspl_db", "released_band_db", "released_p_in_mean_mpa",
                          "released_p_in_pp_mpa", "tone_freq_hz", "tone_h1_db", "tone_h2_db",
                          "tone_h3_db", "eval_seconds"))
    return DatasetSchema(
        "poppet", DESIGN_COLUMNS, NUMERIC_FIELDS, tuple(OPTION_FIELDS), FIELD_BY_NAME,
        Design().to_dict(),
        ("sample_id", *DESIGN_COLUMNS, *(c for c in OUTPUT_COLUMNS if c not in OPTIONAL_COLUMNS)),
        frozenset(("sample_id", *DESIGN_COLUMNS, *OUTPUT_COLUMNS, *BOOKKEEPING_SCHEMA)),
        ("sample_id", "status", "message", "margin_mode", *OPTION_FIELDS),
        tuple(c for c, (unit, _) in OUTPUT_SCHEMA.items() if unit == "bool"),
        nullable, validation_messages)


__all__ = ["DatasetSchema", "schema_of", "units_for"]
