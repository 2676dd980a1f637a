"""Accept designs in the forms users have them: a Design, a list of them, a dict of overrides of
the nominal, or a DataFrame of design columns; produce validated columns."""

from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from rom.design import (
    DESIGN_COLUMNS,
    NUMERIC_FIELDS,
    OPTION_FIELDS,
    Design,
    DesignTypeError,
    InvalidDesignError,
    UnknownParameterError,
    number_message,
    validation_messages,
)
from rom.errors import with_suggestions
from rom.physics.params import ModelParams, model_params
from rom.schema import BOOKKEEPING_SCHEMA, OUTPUT_COLUMNS

# Non-design columns a frame of designs may carry (a dataset or an earlier evaluate() result).
PASSTHROUGH_COLUMNS = frozenset(OUTPUT_COLUMNS) | frozenset(BOOKKEEPING_SCHEMA)

_NOMINAL = Design().to_dict()


def check_frame_columns(df: pd.DataFrame,
                        allowed: Collection[str] = PASSTHROUGH_COLUMNS) -> None:
    """Duplicated columns, or columns that are neither design parameters nor `allowed`, are an
    error (a misspelt column would otherwise silently take the nominal value).

    Parameters
    ----------
    df : pandas.DataFrame
        A frame of designs, one row each.
    allowed : collection of str
        Non-design columns that are tolerated (default: the output columns of evaluate and the
        bookkeeping columns of a dataset).

    Raises
    ------
    InvalidDesignError
        A column appears more than once.
    UnknownParameterError
        A column is neither a design parameter nor in `allowed` (the message suggests the
        closest design parameter).

    Examples
    --------
    >>> import pandas as pd
    >>> from rom.batch import check_frame_columns
    >>> check_frame_columns(pd.DataFrame({"flow_lpm": [7.0]}))
    >>> check_frame_columns(pd.DataFrame({"flow_lmp": [7.0]}))
    Traceback (most recent call last):
    ...
    rom.design.UnknownParameterError: unknown column(s)...: 'flow_lmp' (did you mean 'flow_lpm'?)...
    """
    dup = df.columns[df.columns.duplicated()].unique().tolist()
    if dup:
        raise InvalidDesignError(f"the frame has duplicated column(s) {dup}: each design "
                                 "parameter must appear once")
    unknown = [c for c in df.columns if c not in DESIGN_COLUMNS and c not in allowed]
    if unknown:
        raise UnknownParameterError(
            f"unknown column(s) in the frame of designs: "
            f"{with_suggestions(unknown, DESIGN_COLUMNS)}; valid: the design "
            f"parameters {list(DESIGN_COLUMNS)} (and the output columns of evaluate, which are "
            "ignored); drop other columns first")


def design_frame(designs: Any) -> pd.DataFrame:
    """A DataFrame with exactly the design columns, in order; missing columns take the nominal.

    Output columns of an earlier evaluate() are ignored; unknown columns or keys are an error.
    The frame keeps the input frame's index.

    Parameters
    ----------
    designs : Design, dict, list or pandas.DataFrame
        A Design, a dict of overrides of the nominal, a list of those, or a frame of design
        columns.

    Returns
    -------
    pandas.DataFrame
        One row per design, one column per design parameter (DESIGN_COLUMNS, in their units).

    Raises
    ------
    UnknownParameterError
        An unknown column or key.
    DesignTypeError
        `designs` is not one of the accepted forms.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import design_frame
    >>> df = design_frame([Design(), Design(flow_lpm=3.0)])
    >>> df.shape, df["flow_lpm"].tolist()
    ((2, 33), [7.0, 3.0])
    """
    if isinstance(designs, pd.DataFrame):
        check_frame_columns(designs)
        df = pd.DataFrame(index=designs.index)
        for k in DESIGN_COLUMNS:
            df[k] = designs[k] if k in designs.columns else _NOMINAL[k]
        return df
    cols = design_columns(designs)
    return pd.DataFrame({k: cols[k] for k in DESIGN_COLUMNS})


class DesignColumns(dict[str, np.ndarray]):
    """design name -> array; `validated` is True when every row came from a Design (which
    validates itself on construction); `type_messages` holds, per row, why a cell is not a
    value of its column's type ('' where all cells are), for `prepare` to report.

    Attributes
    ----------
    validated : bool
        Every row is known to be valid (no need to validate again).
    type_messages : numpy.ndarray or None
        Per row, why a cell is not of its column's type ('' where all are); None when the
        columns did not come from a frame.
    index : pandas.Index or None
        The index of the frame the columns came from (None: 0..n-1).

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import design_columns
    >>> cols = design_columns([Design(), Design(flow_lpm=3.0)])
    >>> cols.validated, cols["flow_lpm"].tolist()
    (True, [7.0, 3.0])
    """

    validated: bool = False
    type_messages: np.ndarray | None = None
    index: pd.Index | None = None

    def at_points(self, points: Any) -> DesignColumns:
        """Every design (row) at every point (a frame or dict of design columns, K values
        each), design-major: n K rows. The proof of validation is kept when each point's
        values were checked alone (an Envelope's are): no cross-field rule of
        rom.design.validation_messages couples an operating field with a geometric one,
        except the fluid's temperature range, and a point's temperature is checked against
        the narrowest fluid range (skydrol_ld4's, 0-100 degC) before it is kept.

        Parameters
        ----------
        points : pandas.DataFrame or dict
            Design columns of K points (e.g. flow_lpm, fluid_temp_c), K values each; they replace
            those columns of every design.

        Returns
        -------
        DesignColumns
            n K rows: design 0 at every point, then design 1, ...
        """
        pts = {k: np.asarray(points[k]) for k in points}
        k = len(next(iter(pts.values())))
        n = len(self[NUMERIC_FIELDS[0]])
        out = DesignColumns({c: np.repeat(v, k) for c, v in self.items()})
        for c, v in pts.items():
            out[c] = np.tile(v.astype(out[c].dtype), n)
        out.validated = self.validated and _points_valid(pts)
        return out

    def copy(self) -> DesignColumns:
        """A copy that keeps what was checked (a plain dict(...) copy forgets it, and then
        `prepare` validates again: safe, only slower and with less precise messages).

        Returns
        -------
        DesignColumns
            Copies of the arrays, with the same `validated`, `type_messages` and `index`.
        """
        out = DesignColumns({k: v.copy() for k, v in self.items()})
        out.validated, out.type_messages, out.index = (self.validated, self.type_messages,
                                                       self.index)
        return out


def _points_valid(pts: dict[str, np.ndarray]) -> bool:
    """Each point's values valid on their own, temperatures within every fluid's range."""
    if any(k in OPTION_FIELDS for k in pts):
        return False
    cols = {k: np.full(len(next(iter(pts.values()))), v, dtype=object if k in OPTION_FIELDS
                       else float) for k, v in _NOMINAL.items()}
    cols.update({k: np.asarray(v, dtype=float) for k, v in pts.items()})
    return bool((validation_messages(cols) == "").all())


def checked_columns(designs: Any) -> DesignColumns:
    """The design columns of `designs` (any accepted form), validated once; an invalid row
    is an InvalidDesignError naming it. The result carries the proof (`validated`), so
    evaluate() and its expansions at envelope points do not validate again.

    Parameters
    ----------
    designs : Design, dict, list or pandas.DataFrame
        Designs in any form that `design_columns` accepts.

    Returns
    -------
    DesignColumns
        The columns, with `validated` True.

    Raises
    ------
    InvalidDesignError
        A row is invalid (the message names the row, the field and the range).
    UnknownParameterError
        A frame has an unknown column.
    DesignTypeError
        `designs` is not one of the accepted forms.

    Examples
    --------
    >>> import pandas as pd
    >>> from rom.batch import checked_columns
    >>> cols = checked_columns(pd.DataFrame({"flow_lpm": [5.0, 7.0]}))
    >>> cols.validated, cols["flow_lpm"].tolist()
    (True, [5.0, 7.0])
    """
    cols = design_columns(designs)
    if not cols.validated:
        batch = prepare(cols, strict=True)
        cols = DesignColumns({k: batch.columns[k] for k in DESIGN_COLUMNS})
        cols.validated = True
    return cols


def design_columns(designs: Any) -> DesignColumns:
    """The design columns as arrays (numeric fields float, options object), the fast form of
    design_frame for queries: no DataFrame is built for a Design, a dict or a list.

    Parameters
    ----------
    designs : Design, dict, list, DesignColumns or pandas.DataFrame
        A Design, a dict of overrides of the nominal, a list of those, a frame of design
        columns, or columns already in this form (returned as they are).

    Returns
    -------
    DesignColumns
        One array per design parameter; `validated` is True where every row came from a Design.

    Raises
    ------
    DesignTypeError
        `designs`, or an item of the list, is not one of the accepted forms.
    UnknownParameterError
        A dict or a frame names an unknown parameter.
    InvalidDesignError
        A dict of overrides is invalid (a Design validates itself).

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import design_columns
    >>> cols = design_columns({"flow_lpm": 3.0})
    >>> cols["flow_lpm"].tolist(), cols["fluid"].tolist()
    ([3.0], ['skydrol_ld4'])
    """
    if isinstance(designs, DesignColumns):
        return designs
    if isinstance(designs, pd.DataFrame):
        return _frame_columns(designs)
    if isinstance(designs, Mapping):
        designs = Design.from_dict(dict(designs))
    if isinstance(designs, Design):
        designs = [designs]
    if not isinstance(designs, (list, tuple)):
        raise DesignTypeError("designs must be a Design, a dict of overrides, a list of those, "
                              f"or a DataFrame of design columns; got {type(designs).__name__}")
    rows = []
    for d in designs:
        if isinstance(d, Mapping):
            d = Design.from_dict(dict(d))
        if not isinstance(d, Design):
            raise DesignTypeError(f"expected a Design or a dict of overrides, got "
                                  f"{type(d).__name__} {d!r:.60}")
        rows.append(d)
    cols = DesignColumns({k: np.array([getattr(d, k) for d in rows], dtype=float)
                          for k in NUMERIC_FIELDS})
    cols.update({k: np.array([getattr(d, k) for d in rows], dtype=object)
                 for k in OPTION_FIELDS})
    cols.validated = True
    return cols


def _frame_columns(df: pd.DataFrame) -> DesignColumns:
    """Columns of a DataFrame, cell types checked: a bool, complex, string or other object in
    a numeric column (or a non-string option) makes that row invalid, with a message."""
    check_frame_columns(df)
    n = len(df)
    cols = DesignColumns()
    msgs = np.full(n, "", dtype=object)
    for k in NUMERIC_FIELDS:
        if k not in df.columns:
            cols[k] = np.full(n, float(_NOMINAL[k]))
            continue
        s = df[k]
        if pd.api.types.is_float_dtype(s) or (pd.api.types.is_integer_dtype(s)
                                              and not pd.api.types.is_bool_dtype(s)):
            cols[k] = s.to_numpy(dtype=float)
            continue
        values = s.to_numpy(dtype=object)
        out = np.full(n, np.nan)
        for i, v in enumerate(values):
            m = number_message(k, v)
            if m:
                msgs[i] = msgs[i] or m
            else:
                out[i] = float(v)
        cols[k] = out
    for k, (_, allowed) in OPTION_FIELDS.items():
        if k not in df.columns:
            cols[k] = np.full(n, _NOMINAL[k], dtype=object)
            continue
        s = df[k]
        if isinstance(s.dtype, pd.StringDtype) and not s.isna().any():  # strings only
            cols[k] = s.to_numpy(dtype=object, copy=True)  # never the frame's own buffer
            continue
        values = np.empty(n, dtype=object)
        values[:] = list(s)
        for i, v in enumerate(values):
            if not isinstance(v, str):
                msgs[i] = msgs[i] or f"{k}={v!r} must be a string, one of {list(allowed)}"
                values[i] = _NOMINAL[k]  # the row is invalid anyway; keeps the column 1-D str
        cols[k] = values
    cols.type_messages = msgs
    cols.index = df.index
    return cols


@dataclass
class DesignBatch:
    """Validated designs: the columns, per-row validity messages, and SI params of valid rows.

    Attributes
    ----------
    columns : dict of str to numpy.ndarray
        The design columns of every row, valid or not.
    messages : numpy.ndarray
        Per row, why it is invalid ('' for a valid row).
    valid : numpy.ndarray
        Boolean mask of the valid rows.
    params : ModelParams
        The SI model parameters of the valid rows only.
    index : pandas.Index or None
        The input frame's index (None: 0..n-1).

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> batch = prepare([Design(), {"flow_lpm": 3.0}])
    >>> batch.valid.tolist(), batch.frame.shape
    ([True, True], (2, 33))
    """

    columns: dict[str, np.ndarray]
    messages: np.ndarray  # "" for valid rows
    valid: np.ndarray  # bool mask
    params: ModelParams  # of the valid rows only
    index: pd.Index | None = None  # the input frame's index (None: 0..n-1)

    @property
    def frame(self) -> pd.DataFrame:
        return pd.DataFrame({k: self.columns[k] for k in DESIGN_COLUMNS}, index=self.index)


def prepare(designs: Any, strict: bool = False) -> DesignBatch:
    """Validate designs; with strict=True the first invalid row raises InvalidDesignError.

    Parameters
    ----------
    designs : Design, dict, list, DesignColumns or pandas.DataFrame
        Designs in any form that `design_columns` accepts.
    strict : bool
        Raise on the first invalid row; by default invalid rows are only marked in the
        result's `valid` and `messages`.

    Returns
    -------
    DesignBatch
        The columns, per-row messages and validity, and the SI `params` of the valid rows.

    Raises
    ------
    InvalidDesignError
        With `strict`, a row is invalid (the message names the row).
    UnknownParameterError
        A frame or a dict names an unknown parameter.
    DesignTypeError
        `designs` is not one of the accepted forms.

    Examples
    --------
    >>> import pandas as pd
    >>> from rom.batch import prepare
    >>> batch = prepare(pd.DataFrame({"flow_lpm": [7.0, -1.0]}))
    >>> batch.valid.tolist(), batch.messages[1]
    ([True, False], 'flow_lpm=-1 is outside the valid range (0, 1000] L/min')
    >>> batch.params.Q0  # m^3/s, of the valid row only
    array([0.000116...])
    >>> prepare(pd.DataFrame({"flow_lpm": [-1.0]}), strict=True)
    Traceback (most recent call last):
    ...
    rom.design.InvalidDesignError: design row 0: flow_lpm=-1 is outside the valid range ...
    """
    cols = designs if isinstance(designs, dict) and _is_columns(designs) else \
        design_columns(designs)
    n = len(cols[NUMERIC_FIELDS[0]])
    msgs = (np.full(n, "", dtype=object) if getattr(cols, "validated", False)
            else validation_messages(cols))
    typed = getattr(cols, "type_messages", None)
    if typed is not None:
        msgs = np.where(typed != "", typed, msgs)
    valid = msgs == ""
    if strict and not valid.all():
        i = int(np.flatnonzero(~valid)[0])
        raise InvalidDesignError(f"design row {i}: {msgs[i]}")
    sub = cols if valid.all() else {k: v[valid] for k, v in cols.items()}
    return DesignBatch(cols, msgs, valid, model_params(sub), getattr(cols, "index", None))


def _is_columns(d: dict[str, Any]) -> bool:
    """A dict already in design_columns form (every column an array)."""
    return all(isinstance(d.get(k), np.ndarray) for k in DESIGN_COLUMNS)


__all__ = ["PASSTHROUGH_COLUMNS", "check_frame_columns", "design_frame", "DesignColumns",
           "checked_columns", "design_columns", "DesignBatch", "prepare"]
