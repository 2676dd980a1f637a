"""Measured rig data: the file format of docs/measurements.md, read and written.

One CSV row per measured operating point. Columns are design fields and operating
conditions by their public names (absent ones take the base design's value; the base's valve
type names them), measured outputs (`p_in_mpa`, `tone_freq_hz`, `self_excited`, `spl_db`,
`toct_<f>hz_db`; a dsrv has the first three), their `<output>_sigma` (one standard deviation;
absent: `DEFAULT_SIGMA`), and the optional `point_id` and `note`; `_`-prefixed columns are
ignored. Anything else is an error naming the column and the nearest valid name.

    m = read_measurements("rig.csv", base=Design.from_toml("valve.toml"))
    m.designs, m.values, m.sigmas   # full design rows; measured outputs (NaN: not measured)
                                    # and their standard deviations (defaults filled in)
"""

from __future__ import annotations

import csv
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from rom.design import DESIGN_COLUMNS, Design
from rom.errors import WorkbenchError, closest_name, with_suggestions
from rom.physics.bands import BAND_COLUMNS

log = logging.getLogger(__name__)

LEVEL_OUTPUTS = ("spl_db", *BAND_COLUMNS)  # compared with the model plus the level offset
MEASURED_OUTPUTS = ("p_in_mpa", "tone_freq_hz", "self_excited", *LEVEL_OUTPUTS)
SIGMA_OUTPUTS = tuple(o for o in MEASURED_OUTPUTS if o != "self_excited")
# The evaluate() column each measured output is compared with (levels: plus the offset).
MODEL_COLUMN = {o: ("oaspl_proxy_db" if o == "spl_db" else o) for o in MEASURED_OUTPUTS}
UNITS = {"p_in_mpa": "MPa", "tone_freq_hz": "Hz", "self_excited": "0/1",
         **{o: "dB(A)" for o in LEVEL_OUTPUTS}}
# Default one-sigma uncertainty of an output whose <output>_sigma column is absent: a 0.25 %
# of 4 MPa transducer, a tone read to a few Hz, a class-1 sound level meter, 1/3-octave
# levels of a short record.
DEFAULT_SIGMA = {"p_in_mpa": 0.01, "tone_freq_hz": 5.0, "spl_db": 1.0,
                 **{b: 1.5 for b in BAND_COLUMNS}}
LABEL_COLUMNS = ("point_id", "note")
VALID_COLUMNS = (*DESIGN_COLUMNS, *MEASURED_OUTPUTS, *(f"{o}_sigma" for o in SIGMA_OUTPUTS),
                 *LABEL_COLUMNS)


def _schema(base) -> tuple[str, tuple, dict, tuple, tuple]:
    """(valve type, design columns, field specs, text fields, measured outputs) of the base
    design's type (data_gen.valve_schema): a type measures the MEASURED_OUTPUTS it gives."""
    from data_gen.valve_schema import schema_of
    from rom.valves import valve_of, valve_type

    sch = schema_of(valve_of(base))
    outs = set(valve_type(sch.valve).outputs) if sch.valve != "poppet" else MEASURED_OUTPUTS
    return (sch.valve, sch.design_columns, sch.field_by_name, sch.options,
            tuple(o for o in MEASURED_OUTPUTS if o in outs))


class MeasurementError(WorkbenchError, ValueError):
    """A measurement file or frame is malformed; the message names the file, the row (its
    line in the file and its point_id) and the column, the value and what is valid."""


@dataclass
class Measurements:
    """Measured operating points: design rows, measured outputs and their sigmas, labels.

    Attributes
    ----------
    designs : pandas.DataFrame
        Every design column, one row per point (index 0..n-1).
    values : pandas.DataFrame
        The measured outputs the file gives (`MEASURED_OUTPUTS`, units in `UNITS`); NaN:
        not measured.
    sigmas : pandas.DataFrame
        One standard deviation of each output but ``self_excited``, in its unit.
    point_id : pandas.Series
        The points' labels (str).
    note : pandas.Series
        The points' notes (str, empty where none).
    conditions : tuple of str
        The design columns the file gives.
    sigma_given : tuple of str
        The outputs whose sigma came from the file.
    source : str
        Where the data came from (a file's path, or ``"frame"``).
    extra : dict
        Further data a caller attaches.
    valve : str
        The valve type of the designs (rom.valves).

    Examples
    --------
    >>> import pandas as pd
    >>> from studies.measurements import measurements_from_frame
    >>> m = measurements_from_frame(pd.DataFrame({"point_id": ["a", "b"],
    ...     "flow_lpm": [7.0, 9.5], "p_in_mpa": [4.1, 4.2], "spl_db": [70.0, None]}))
    >>> m.n, m.outputs, m.count("spl_db")
    (2, ('p_in_mpa', 'spl_db'), 1)
    """

    designs: pd.DataFrame  # every design column, one row per point (index 0..n-1)
    values: pd.DataFrame  # the measured outputs present in the file (NaN: not measured)
    sigmas: pd.DataFrame  # same columns less self_excited: one standard deviation
    point_id: pd.Series  # labels (str), kept through every output
    note: pd.Series
    conditions: tuple[str, ...] = ()  # the design columns the file gives
    sigma_given: tuple[str, ...] = ()  # outputs whose sigma came from the file
    source: str = "frame"
    extra: dict = field(default_factory=dict)
    valve: str = "poppet"  # the valve type of the designs (rom.valves)

    @property
    def n(self) -> int:
        return len(self.designs)

    @property
    def outputs(self) -> tuple[str, ...]:
        """The measured outputs with at least one value, in the format's order."""
        return tuple(o for o in MEASURED_OUTPUTS
                     if o in self.values.columns and self.values[o].notna().any())

    def count(self, output: str) -> int:
        """How many points measured `output`.

        Parameters
        ----------
        output : str
            A measured output's name.

        Returns
        -------
        int
            The number of its non-empty values (0 for an output the data lacks).
        """
        return int(self.values[output].notna().sum()) if output in self.values else 0

    def take(self, rows) -> Measurements:
        """The points at positions `rows` (renumbered 0..k-1).

        Parameters
        ----------
        rows : array_like of int
            Positions (0-based) of the points to keep.

        Returns
        -------
        Measurements
            Those points, with the same conditions, source and valve type.
        """
        rows = np.asarray(rows)

        def pick(df):
            return df.iloc[rows].reset_index(drop=True)

        return Measurements(pick(self.designs), pick(self.values), pick(self.sigmas),
                            pick(self.point_id), pick(self.note), self.conditions,
                            self.sigma_given, self.source, dict(self.extra), self.valve)

    def select(self, point_ids) -> tuple[Measurements, Measurements]:
        """(the points whose point_id is in `point_ids`, the rest); unknown ids are an error.

        Parameters
        ----------
        point_ids : iterable
            The labels to pick (compared as str).

        Returns
        -------
        selected, rest : Measurements
            The points named, and the others.

        Raises
        ------
        MeasurementError
            A label no point has.
        """
        ids = [str(p) for p in point_ids]
        unknown = [p for p in ids if p not in set(self.point_id)]
        if unknown:
            raise MeasurementError(f"{self.source}: point_id(s) {unknown} not found; the "
                                   f"points are {list(self.point_id)}")
        inside = self.point_id.isin(ids).to_numpy()
        return self.take(np.flatnonzero(inside)), self.take(np.flatnonzero(~inside))

    def to_frame(self) -> pd.DataFrame:
        """The file's columns: point_id, the conditions, the outputs with the sigmas that
        came from the file, the note.

        Returns
        -------
        pandas.DataFrame
            ``point_id``, the conditions, each output with values (and ``<output>_sigma``
            where the file gave one), and ``note`` where any point has one.
        """
        out = pd.DataFrame({"point_id": self.point_id})
        for c in self.conditions:
            out[c] = self.designs[c]
        for o in self.outputs:
            out[o] = self.values[o]
            if o in self.sigma_given:
                out[f"{o}_sigma"] = self.sigmas[o].where(self.values[o].notna())
        if self.note.astype(str).str.len().gt(0).any():
            out["note"] = self.note
        return out

    def long(self) -> pd.DataFrame:
        """One row per measured value: point, output, value, sigma (for tables and plots).

        Returns
        -------
        pandas.DataFrame
            Columns ``row``, ``point_id``, ``output``, ``measured`` and ``sigma`` (NaN for
            ``self_excited``), output by output.
        """
        rows = []
        for o in self.outputs:
            for i in np.flatnonzero(self.values[o].notna().to_numpy()):
                rows.append({"row": int(i), "point_id": self.point_id.iloc[i], "output": o,
                             "measured": float(self.values[o].iloc[i]),
                             "sigma": (float(self.sigmas[o].iloc[i]) if o in self.sigmas
                                       else math.nan)})
        return pd.DataFrame(rows, columns=["row", "point_id", "output", "measured", "sigma"])


def read_measurements(path, base: Design | None = None,
                      default_sigma: dict | None = None) -> Measurements:
    """The measurement file at `path`, validated (MeasurementError names what is wrong).
    `base`: the design absent fields come from (default the nominal); `default_sigma`:
    {output: sigma} overriding DEFAULT_SIGMA where a file has no sigma column.

    Parameters
    ----------
    path : str or path
        The CSV file (docs/measurements.md).
    base : Design, optional
        The design the file's absent fields come from, and whose valve type names the
        columns; default the nominal.
    default_sigma : dict, optional
        ``{output: sigma}`` (positive, in the output's unit) for outputs without a sigma
        column.

    Returns
    -------
    Measurements
        The points; `source` is the path.

    Raises
    ------
    MeasurementError
        A missing, empty or unreadable file, a duplicated or unknown column, a value that is
        not a number or out of its range, or a point with no measured output.

    Examples
    --------
    >>> import os, tempfile
    >>> from studies.measurements import read_measurements
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "rig.csv")
    ...     with open(path, "w") as fh:
    ...         _ = fh.write("point_id,flow_lpm,p_in_mpa\\na,7,4.1\\nb,9.5,4.2\\n")
    ...     m = read_measurements(path)
    >>> m.n, m.sigmas["p_in_mpa"].tolist()  # the default sigma of p_in_mpa
    (2, [0.01, 0.01])
    """
    path = Path(path)
    try:
        frame = pd.read_csv(path, dtype=str, keep_default_na=False, skipinitialspace=True)
    except FileNotFoundError:
        raise MeasurementError(f"measurement file {path.resolve()} does not exist") from None
    except pd.errors.EmptyDataError:
        raise MeasurementError(f"measurement file {path}: empty (expected a header row and "
                               "one row per measured point)") from None
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise MeasurementError(f"measurement file {path}: not a comma-separated table "
                               f"({exc})") from None
    except OSError as exc:
        raise MeasurementError(f"measurement file {path} cannot be read "
                               f"({exc.strerror or exc})") from None
    with open(path, newline="", encoding="utf-8", errors="replace") as fh:
        header = [c.strip() for c in next(csv.reader(fh), [])]
    dup = sorted({c for c in header if header.count(c) > 1})
    if dup:  # pandas would rename the second one 'name.1'
        raise MeasurementError(f"measurement file {path}: duplicated column(s) {dup}")
    return measurements_from_frame(frame, base, default_sigma, source=str(path), first_line=2)


def measurements_from_frame(frame: pd.DataFrame, base: Design | None = None,
                            default_sigma: dict | None = None, source: str = "frame",
                            first_line: int | None = None) -> Measurements:
    """The same validation as read_measurements, for a frame in the file's columns (cells
    may be strings, as read from the CSV, or numbers).

    Parameters
    ----------
    frame : pandas.DataFrame
        The file's columns, one row per point.
    base : Design, optional
        The design absent fields come from; default the nominal.
    default_sigma : dict, optional
        ``{output: sigma}`` overriding `DEFAULT_SIGMA`.
    source : str
        The data's name in messages and in the result.
    first_line : int, optional
        The file line of the first row, for messages; default: name rows by position.

    Returns
    -------
    Measurements
        The validated points (a plausibility warning is logged for a poppet's odd values).

    Raises
    ------
    MeasurementError
        An unknown or duplicated column or point_id, an invalid value, or a point with no
        measured output.

    Examples
    --------
    >>> import pandas as pd
    >>> from studies.measurements import measurements_from_frame
    >>> m = measurements_from_frame(pd.DataFrame({"flow_lpm": ["7", "9.5"],
    ...                                           "p_in_mpa": ["4.1", "4.2"],
    ...                                           "spl_db": ["70", ""]}))
    >>> m.point_id.tolist(), m.count("spl_db"), m.conditions
    (['1', '2'], 1, ('flow_lpm',))
    """
    base = base or Design()
    schema = _schema(base)
    valve, columns, _, _, measured_outputs = schema
    sigma_default = _default_sigmas(default_sigma, source)
    frame = _checked_columns(frame, source, schema)
    if frame.empty:
        raise MeasurementError(f"{source}: no rows (expected one row per measured point)")
    n = len(frame)
    ids = (frame["point_id"].astype(str).str.strip() if "point_id" in frame
           else pd.Series([str(i + 1) for i in range(n)]))
    ids = ids.where(ids != "", pd.Series([str(i + 1) for i in range(n)]))
    dup = ids[ids.duplicated()].unique().tolist()
    if dup:
        raise MeasurementError(f"{source}: duplicated point_id(s) {dup}: each point needs its "
                               "own label")

    def where(i: int) -> str:
        line = f"line {i + first_line}, " if first_line is not None else f"row {i}, "
        return f"{source}: {line}point_id {ids.iloc[i]!r}"

    conditions = tuple(c for c in columns if c in frame.columns)
    designs = _design_rows(frame, conditions, base, where, schema)
    outputs = [o for o in measured_outputs if o in frame.columns]
    values = pd.DataFrame({o: _numbers(frame[o], o, where) for o in outputs})
    if "self_excited" in values:
        se = values["self_excited"]
        bad = se.notna() & ~se.isin([0.0, 1.0])
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise MeasurementError(f"{where(i)}: self_excited={frame['self_excited'].iloc[i]!r}"
                                   " must be 0 or 1 (or empty: not observed)")
    _check_values(values, where)
    from studies.plausibility import plausibility_warnings

    for msg in plausibility_warnings(values, designs, where) if valve == "poppet" else ():
        log.warning(msg)
    sigmas, given = {}, []
    for o in (o for o in outputs if o != "self_excited"):
        col = f"{o}_sigma"
        if col in frame.columns:
            given.append(o)
            s = _numbers(frame[col], col, where)
            for i in np.flatnonzero(values[o].notna().to_numpy()):
                v = s.iloc[i]
                if not (math.isfinite(v) and v > 0):
                    raise MeasurementError(f"{where(i)}: {col}={frame[col].iloc[i]!r} must be "
                                           f"a positive finite number ({UNITS[o]}; one "
                                           f"standard deviation of {o})")
            sigmas[o] = s.where(values[o].notna())
        else:
            sigmas[o] = pd.Series(np.where(values[o].notna(), sigma_default[o], np.nan))
    measured = values.notna().any(axis=1) if len(values.columns) else pd.Series(False, range(n))
    if not measured.all():
        i = int(np.flatnonzero(~measured.to_numpy())[0])
        raise MeasurementError(f"{where(i)}: no measured output (give at least one of "
                               f"{list(measured_outputs[:4])})")
    note = (frame["note"].astype(str) if "note" in frame
            else pd.Series([""] * n)).reset_index(drop=True)
    m = Measurements(designs, values.reset_index(drop=True),
                     pd.DataFrame(sigmas).reset_index(drop=True), ids.reset_index(drop=True),
                     note, conditions, tuple(given), source, valve=valve)
    log.debug("%s: %d points, outputs %s", source, m.n, m.outputs)
    return m


def write_measurements(frame, path, base: Design | None = None) -> Path:
    """Write a frame of derived figures (or a Measurements) as a measurement file. The frame
    holds the file's columns (design fields, outputs, <output>_sigma, point_id, note;
    `_`-prefixed columns are dropped); it is validated as read_measurements would, and design
    columns equal to `base` (default nominal) on every row are left out.

    Parameters
    ----------
    frame : pandas.DataFrame or Measurements
        The points.
    path : str or path
        The CSV file to write (atomically; replaced if it exists).
    base : Design, optional
        The design the frame is validated against; default the nominal.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    MeasurementError
        A `frame` of another type, or one `measurements_from_frame` refuses.

    Examples
    --------
    >>> import os, tempfile
    >>> import pandas as pd
    >>> from studies.measurements import write_measurements
    >>> frame = pd.DataFrame({"point_id": ["a"], "flow_lpm": [9.5], "p_in_mpa": [4.1]})
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     print(write_measurements(frame, os.path.join(tmp, "m.csv")).read_text())
    point_id,flow_lpm,p_in_mpa
    a,9.5,4.1
    <BLANKLINE>
    """
    from rom.artifacts import atomic_write_bytes

    if isinstance(frame, Measurements):
        out = frame.to_frame()
    else:
        if not isinstance(frame, pd.DataFrame):
            raise MeasurementError(f"write_measurements: expected a DataFrame or Measurements,"
                                   f" got {type(frame).__name__}")
        m = measurements_from_frame(frame.reset_index(drop=True), base, source="frame")
        out = frame.reset_index(drop=True)[[c for c in frame.columns
                                            if not str(c).startswith("_")]].copy()
        base_row = (base or Design()).to_dict()
        keep = [c for c in out.columns if c not in _schema(m.designs)[1]
                or not (m.designs[c] == base_row[c]).all()]
        out = out[keep]
        if "point_id" not in out:
            out.insert(0, "point_id", m.point_id)
        if "self_excited" in out:
            out["self_excited"] = m.values["self_excited"].map(
                lambda v: "" if pd.isna(v) else str(int(v)))
    path = Path(path)
    atomic_write_bytes(path, out.to_csv(index=False, float_format="%.10g").encode())
    return path


def _default_sigmas(default_sigma, source: str) -> dict:
    out = dict(DEFAULT_SIGMA)
    for k, v in (default_sigma or {}).items():
        if k not in DEFAULT_SIGMA:
            raise MeasurementError(f"default sigma for {with_suggestions([k], SIGMA_OUTPUTS)}: "
                                   "not a measured output with a sigma; valid: p_in_mpa, "
                                   "tone_freq_hz, spl_db, toct_<f>hz_db")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                math.isfinite(v) and v > 0):
            raise MeasurementError(f"default sigma {k}={v!r} must be a positive finite "
                                   f"number ({UNITS[k]})")
        out[k] = float(v)
    return out


def _checked_columns(frame: pd.DataFrame, source: str, schema) -> pd.DataFrame:
    cols = [str(c).strip() for c in frame.columns]
    frame = frame.copy()
    frame.columns = cols
    dup = sorted({c for c in cols if cols.count(c) > 1})
    if dup:
        raise MeasurementError(f"{source}: duplicated column(s) {dup}")
    keep = [c for c in cols if not c.startswith("_")]
    valve, columns, _, _, outputs = schema
    valid = VALID_COLUMNS if valve == "poppet" else (
        *columns, *outputs, *(f"{o}_sigma" for o in outputs if o != "self_excited"),
        *LABEL_COLUMNS)
    unknown = [c for c in keep if c not in valid]
    if unknown:
        from studies.plausibility import unit_hint

        c = unknown[0]
        close = closest_name(c, valid)
        hint = unit_hint(c) or (f"; did you mean {close!r}?" if close else "")
        why = (" (self_excited has no sigma)" if c == "self_excited_sigma" else "")
        raise MeasurementError(
            f"{source}: unknown column {c!r}{why}{hint} Valid: the {valve}'s design fields and "
            "operating conditions by their public names (`poppet describe design`), the "
            f"measured outputs {list(outputs[:4])}"
            f"{' and toct_<f>hz_db' if valve == 'poppet' else ''}, <output>_sigma, "
            "point_id, note; columns starting with '_' are ignored"
            + (f" (other unknown columns: {unknown[1:]})" if len(unknown) > 1 else ""))
    return frame[keep].reset_index(drop=True)


def _numbers(col: pd.Series, name: str, where) -> pd.Series:
    """A column as floats, empty cells NaN; a cell that is not a number is an error."""
    out = np.full(len(col), np.nan)
    for i, v in enumerate(col.tolist()):
        if v is None or (isinstance(v, float) and math.isnan(v)):
            continue
        if isinstance(v, (bool, np.bool_)):
            out[i] = float(v)
            continue
        text = str(v).strip()
        if text == "":
            continue
        low = text.lower()
        if name == "self_excited" and low in ("true", "false"):
            out[i] = float(low == "true")
            continue
        try:
            out[i] = float(text)
        except ValueError:
            raise MeasurementError(f"{where(i)}: {name}={text!r} is not a number") from None
        if not math.isfinite(out[i]):
            raise MeasurementError(f"{where(i)}: {name}={text!r} is not a finite number")
    return pd.Series(out)


def _check_values(values: pd.DataFrame, where) -> None:
    for o, what in (("p_in_mpa", "an inlet pressure in MPa"), ("tone_freq_hz", "a frequency")):
        if o in values:
            _positive(values[o], o, what, where)
    if "tone_freq_hz" in values and "self_excited" in values:
        clash = values["tone_freq_hz"].notna() & (values["self_excited"] == 0)
        if clash.any():
            i = int(np.flatnonzero(clash)[0])
            raise MeasurementError(f"{where(i)}: tone_freq_hz is given where self_excited = 0 "
                                   "(a tone is the fundamental of a sustained oscillation: "
                                   "leave it empty when quiet)")


def _positive(col: pd.Series, name: str, what: str, where) -> None:
    if (bad := col.notna() & ~(col > 0)).any():
        i = int(np.flatnonzero(bad)[0])
        raise MeasurementError(f"{where(i)}: {name}={col.iloc[i]:g} must be positive ({what})")


def _design_rows(frame: pd.DataFrame, conditions, base: Design, where,
                 schema) -> pd.DataFrame:
    """Full design rows: the base design with each row's conditions; every row validated as
    a design of the base's type (the message names the row and the field)."""
    valve, columns, fields, options, _ = schema
    base_row = base.to_dict()
    rows = []
    for i in range(len(frame)):
        row = dict(base_row)
        for c in conditions:
            text = frame[c].iloc[i]
            text = "" if text is None else str(text).strip()
            if text == "" or text.lower() == "nan":
                continue  # empty: the base design's value
            if c in options:
                row[c] = text
                continue
            try:
                value = float(text)
            except ValueError:
                raise MeasurementError(f"{where(i)}: {c}={text!r} is not a number; valid "
                                       f"range {fields[c].range_text()}") from None
            row[c] = int(value) if fields[c].integer and value.is_integer() else value
        try:
            type(base).from_dict(row)
        except ValueError as exc:
            raise MeasurementError(f"{where(i)}: {exc}") from None
        rows.append(row)
    out = pd.DataFrame(rows, columns=list(columns))
    if valve != "poppet":  # rom.evaluate answers with the type these rows name
        out["valve"] = valve
    return out


def as_measurements(measured, base: Design | None = None, default_sigma=None) -> Measurements:
    """A Measurements as it is, or the measurement file at `measured` read.

    Parameters
    ----------
    measured : Measurements, str or path
        The data, or its file.
    base : Design, optional
        For a file: the design its absent fields come from; default the nominal.
    default_sigma : dict, optional
        For a file: ``{output: sigma}`` overriding `DEFAULT_SIGMA`.

    Returns
    -------
    Measurements
        The points.

    Raises
    ------
    MeasurementError
        A file `read_measurements` refuses.

    Examples
    --------
    >>> import pandas as pd
    >>> from studies.measurements import as_measurements, measurements_from_frame
    >>> m = measurements_from_frame(pd.DataFrame({"p_in_mpa": [4.1]}))
    >>> as_measurements(m) is m
    True
    """
    if isinstance(measured, Measurements):
        return measured
    return read_measurements(Path(measured), base, default_sigma)


__all__ = ["LEVEL_OUTPUTS", "MEASURED_OUTPUTS", "SIGMA_OUTPUTS", "MODEL_COLUMN", "UNITS",
           "DEFAULT_SIGMA", "LABEL_COLUMNS", "VALID_COLUMNS", "MeasurementError", "Measurements",
           "read_measurements", "measurements_from_frame", "write_measurements", "as_measurements"]
