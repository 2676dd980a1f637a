"""Accept designs in the forms users have them: a Design, a list of them, a dict of overrides of
the nominal, or a DataFrame of design columns; produce validated columns."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd

from rom.design import (
    DESIGN_COLUMNS,
    NUMERIC_FIELDS,
    OPTION_FIELDS,
    Design,
    InvalidDesignError,
    validation_messages,
)
from rom.params import ModelParams, model_params

_NOMINAL = Design().to_dict()


def design_frame(designs) -> pd.DataFrame:
    """A DataFrame with exactly the design columns, in order; missing columns take the nominal.

    Non-design columns of a DataFrame are ignored. Unknown keys of a dict are an error."""
    if isinstance(designs, pd.DataFrame):
        df = pd.DataFrame(index=designs.index)
        for k in DESIGN_COLUMNS:
            df[k] = designs[k] if k in designs.columns else _NOMINAL[k]
        return df.reset_index(drop=True)
    cols = design_columns(designs)
    return pd.DataFrame({k: cols[k] for k in DESIGN_COLUMNS})


class DesignColumns(dict):
    """design name -> array; `validated` is True when every row came from a Design (which
    validates itself on construction)."""

    validated: bool = False


def design_columns(designs) -> DesignColumns:
    """The design columns as arrays (numeric fields float, options object), the fast form of
    design_frame for queries: no DataFrame is built for a Design, a dict or a list."""
    if isinstance(designs, pd.DataFrame):
        n = len(designs)
        cols = DesignColumns()
        for k in NUMERIC_FIELDS:
            cols[k] = (pd.to_numeric(designs[k], errors="coerce").to_numpy(dtype=float)
                       if k in designs.columns else np.full(n, float(_NOMINAL[k])))
        for k in OPTION_FIELDS:
            cols[k] = (designs[k].to_numpy(dtype=object) if k in designs.columns
                       else np.full(n, _NOMINAL[k], dtype=object))
        return cols
    if isinstance(designs, Mapping):
        designs = Design.from_dict(dict(designs))
    if isinstance(designs, Design):
        designs = [designs]
    if not isinstance(designs, (list, tuple)):
        raise TypeError("designs must be a Design, a dict of overrides, a list of those, or a "
                        f"DataFrame of design columns; got {type(designs).__name__}")
    rows = []
    for d in designs:
        if isinstance(d, Mapping):
            d = Design.from_dict(dict(d))
        if not isinstance(d, Design):
            raise TypeError(f"expected Design or dict of overrides, got {type(d).__name__}")
        rows.append(d)
    cols = DesignColumns({k: np.array([getattr(d, k) for d in rows], dtype=float)
                          for k in NUMERIC_FIELDS})
    cols.update({k: np.array([getattr(d, k) for d in rows], dtype=object)
                 for k in OPTION_FIELDS})
    cols.validated = True
    return cols


@dataclass
class DesignBatch:
    """Validated designs: the columns, per-row validity messages, and SI params of valid rows."""

    columns: dict[str, np.ndarray]
    messages: np.ndarray  # "" for valid rows
    valid: np.ndarray  # bool mask
    params: ModelParams  # of the valid rows only

    @property
    def frame(self) -> pd.DataFrame:
        return pd.DataFrame({k: self.columns[k] for k in DESIGN_COLUMNS})


def prepare(designs, strict: bool = False) -> DesignBatch:
    """Validate designs; with strict=True the first invalid row raises InvalidDesignError."""
    cols = designs if isinstance(designs, dict) and _is_columns(designs) else \
        design_columns(designs)
    n = len(cols[NUMERIC_FIELDS[0]])
    msgs = (np.full(n, "", dtype=object) if getattr(cols, "validated", False)
            else validation_messages(cols))
    valid = msgs == ""
    if strict and not valid.all():
        i = int(np.flatnonzero(~valid)[0])
        raise InvalidDesignError(f"design row {i}: {msgs[i]}")
    sub = cols if valid.all() else {k: v[valid] for k, v in cols.items()}
    return DesignBatch(cols, msgs, valid, model_params(sub))


def _is_columns(d: dict) -> bool:
    """A dict already in design_columns form (every column an array)."""
    return all(isinstance(d.get(k), np.ndarray) for k in DESIGN_COLUMNS)
