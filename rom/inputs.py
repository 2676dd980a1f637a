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
    if isinstance(designs, Design):
        rows = [designs.to_dict()]
        return pd.DataFrame(rows, columns=list(DESIGN_COLUMNS))
    if isinstance(designs, Mapping):
        return design_frame(Design.from_dict(dict(designs)))
    if isinstance(designs, pd.DataFrame):
        df = pd.DataFrame(index=designs.index)
        for k in DESIGN_COLUMNS:
            df[k] = designs[k] if k in designs.columns else _NOMINAL[k]
        return df.reset_index(drop=True)
    if isinstance(designs, (list, tuple)):
        rows = []
        for d in designs:
            if isinstance(d, Mapping):
                d = Design.from_dict(dict(d))
            if not isinstance(d, Design):
                raise TypeError(f"expected Design or dict of overrides, got {type(d).__name__}")
            rows.append(d.to_dict())
        return pd.DataFrame(rows, columns=list(DESIGN_COLUMNS))
    raise TypeError("designs must be a Design, a dict of overrides, a list of those, or a "
                    f"DataFrame of design columns; got {type(designs).__name__}")


@dataclass
class DesignBatch:
    """Validated designs: the frame, per-row validity messages, and SI params of valid rows."""

    frame: pd.DataFrame
    messages: np.ndarray  # "" for valid rows
    valid: np.ndarray  # bool mask
    params: ModelParams  # of the valid rows only


def prepare(designs, strict: bool = False) -> DesignBatch:
    """Validate designs; with strict=True the first invalid row raises InvalidDesignError."""
    frame = design_frame(designs)
    cols = {}
    for k in NUMERIC_FIELDS:
        col = pd.to_numeric(frame[k], errors="coerce")
        cols[k] = col.to_numpy(dtype=float)
    for k in OPTION_FIELDS:
        cols[k] = frame[k].to_numpy(dtype=object)
    msgs = validation_messages(cols)
    valid = msgs == ""
    if strict and not valid.all():
        i = int(np.flatnonzero(~valid)[0])
        raise InvalidDesignError(f"design row {i}: {msgs[i]}")
    sub = {k: v[valid] for k, v in cols.items()}
    return DesignBatch(frame, msgs, valid, model_params(sub))
