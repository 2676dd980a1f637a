"""Latin hypercube sampling of the design space with stable sample ids."""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.stats import qmc

from data_gen.config import DesignSpace
from data_gen.valve_schema import schema_of
from data_gen.verify import sample_ids


def sample_designs(space: DesignSpace, n: int, seed: int, prefix: str,
                   optimization: str | None = "random-cd") -> pd.DataFrame:
    """n designs from an optimized Latin hypercube (scipy.stats.qmc), drawn all up front.

    Columns: sample_id ("<prefix>-<seed>-<i>"), then every design column (fixed and nominal
    values filled in). The same (space, n, seed) always gives the same frame.
    optimization=None skips qmc's space-filling optimization (it grows fast with n: use None
    for candidate pools of many thousands).

    Parameters
    ----------
    space : DesignSpace
        The sampled ranges and fixed values (``DesignSpace.parse``).
    n : int
        Number of designs.
    seed : int
        Seed of the hypercube.
    prefix : str
        First part of every sample_id (e.g. "train", "holdout").
    optimization : {"random-cd", "lloyd"} or None
        qmc's space-filling optimization; None draws a plain Latin hypercube.

    Returns
    -------
    pandas.DataFrame
        n rows: ``sample_id`` then the valve type's design columns; an integer parameter is
        rounded.

    Examples
    --------
    >>> from data_gen.config import DesignSpace
    >>> from data_gen.sampling import sample_designs
    >>> space = DesignSpace.parse({"flow_lpm": {"lo": 3.0, "hi": 9.0}})
    >>> df = sample_designs(space, 3, seed=0, prefix="train")
    >>> list(df["sample_id"])
    ['train-0-000000', 'train-0-000001', 'train-0-000002']
    >>> bool(df["flow_lpm"].between(3.0, 9.0).all())
    True
    """
    schema = schema_of(space.valve)
    names = space.names
    frame = pd.DataFrame({k: [v] * n for k, v in space.fixed.items()}, index=range(n))
    if names:
        lhs = qmc.LatinHypercube(d=len(names), rng=np.random.default_rng(seed),
                                 optimization=optimization)
        unit = lhs.random(n)
        for j, name in enumerate(names):
            r = space.ranges[name]
            if r.log:
                col = np.exp(np.log(r.lo) + unit[:, j] * (np.log(r.hi) - np.log(r.lo)))
            else:
                col = r.lo + unit[:, j] * (r.hi - r.lo)
            if schema.field_by_name[name].integer:
                col = np.round(col)
            frame[name] = col
    out = design_frame(frame, space.valve)
    out.insert(0, "sample_id", sample_ids(prefix, seed, 0, n))
    return out


def design_frame(frame: pd.DataFrame, valve: str = "poppet") -> pd.DataFrame:
    """Exactly the design columns of valve type `valve`, in order, the rest at nominal.

    Parameters
    ----------
    frame : pandas.DataFrame
        Rows with some of the design columns (other columns are dropped).
    valve : str
        The valve type (``rom.valves``).

    Returns
    -------
    pandas.DataFrame
        The design columns of that valve type, on frame's index; a missing column holds
        its nominal value.

    Examples
    --------
    >>> import pandas as pd
    >>> from data_gen.sampling import design_frame
    >>> df = design_frame(pd.DataFrame({"flow_lpm": [7.0], "note": ["x"]}))
    >>> float(df.loc[0, "flow_lpm"]), "note" in df.columns, "seat_diameter_mm" in df.columns
    (7.0, False, True)
    """
    schema = schema_of(valve)
    out = pd.DataFrame(index=frame.index)
    for k in schema.design_columns:
        out[k] = frame[k] if k in frame.columns else schema.nominal[k]
    return out


__all__ = ["sample_designs", "design_frame"]
