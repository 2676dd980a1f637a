"""The bistable region over two parameters: the flow and one design field.

For each value of the field, the diagram along the flow (rom.dynamics.diagram) gives the
Hopf points with their criticality and the fold of cycles. The Hopf curve and the fold curve
over (field, flow) bound the region where a stable equilibrium coexists with a large cycle:
the region that the stability maps shade from the surrogate's P(hard), computed here from
the physics. One diagram per value (tens of seconds each), not a continuation of the curves
themselves."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd


def bistable_region(design: Any, field: str, values: Iterable[float], lo_lpm: float,
                    hi_lpm: float,
                    steps: int = 30) -> pd.DataFrame:
    """Per value of `field`: the last Hopf flow in [lo, hi] and its criticality, the fold of
    cycles, and the bistable interval between them (empty where there is no fold).

    Parameters
    ----------
    design : design of any valve type
        The design the field is varied on.
    field : str
        A numeric design field other than ``flow_lpm``.
    values : iterable of float
        The field's values, one diagram each (`rom.dynamics.diagram.bifurcation`).
    lo_lpm : float
        The lowest flow [L/min].
    hi_lpm : float
        The highest flow [L/min].
    steps : int
        The continuation steps of each branch of cycles.

    Returns
    -------
    pandas.DataFrame
        One row per value: `field`, ``hopf_lpm``, ``criticality``, ``fold_lpm``,
        ``bistable_from_lpm``, ``bistable_to_lpm`` (NaN where there is none) and
        ``seconds``.

    Raises
    ------
    InvalidOptionError
        `field` is ``flow_lpm`` or not a field of the design.

    Examples
    --------
    One diagram per value takes seconds, so the call is not run here:

    >>> from rom.dynamics.region import bistable_region
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> r = bistable_region(DsrvDesign(), "damping_n_s_per_m", [40.0, 60.0],
    ...                     5.0, 30.0)  # doctest: +SKIP
    >>> list(r.columns)[:3]  # doctest: +SKIP
    ['damping_n_s_per_m', 'hopf_lpm', 'criticality']
    """
    from rom.dynamics.diagram import bifurcation
    from rom.errors import InvalidOptionError

    if field == "flow_lpm" or field not in design.to_dict():
        raise InvalidOptionError(f"field={field!r}: the second parameter is a numeric design "
                                 "field other than flow_lpm")
    rows = []
    for v in values:
        r = bifurcation(design.replace(**{field: float(v)}), lo_lpm, hi_lpm, steps=steps)
        h = r.hopf[-1] if r.hopf else None
        fold = r.fold_lpm()
        lo, hi = r.bistable_lpm() or (np.nan, np.nan)
        rows.append({field: float(v), "hopf_lpm": h.flow_lpm if h else np.nan,
                     "criticality": h.criticality if h else "", "fold_lpm":
                     np.nan if fold is None else fold, "bistable_from_lpm": lo,
                     "bistable_to_lpm": hi, "seconds": r.seconds})
    return pd.DataFrame(rows)


def plot_region(region: pd.DataFrame, field: str, path: str | Path) -> None:
    """The Hopf and fold curves over (field, flow), the bistable region between them shaded.

    Parameters
    ----------
    region : pandas.DataFrame
        `bistable_region`'s frame.
    field : str
        Its field (the x axis).
    path : str or Path
        The image file to write (its format from the suffix).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import pandas as pd
    >>> from rom.dynamics.region import plot_region

    Drawing needs matplotlib (its import takes seconds), so it is not run here:

    >>> region = pd.DataFrame({"damping_n_s_per_m": [40.0, 60.0], "hopf_lpm": [14.0, 9.0],
    ...                        "fold_lpm": [16.0, 10.0], "bistable_from_lpm": [14.0, 9.0],
    ...                        "bistable_to_lpm": [16.0, 10.0]})
    >>> with tempfile.TemporaryDirectory() as tmp:  # doctest: +SKIP
    ...     plot_region(region, "damping_n_s_per_m", pathlib.Path(tmp) / "region.png")
    ...     (pathlib.Path(tmp) / "region.png").exists()
    True
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5, 4.2), layout="constrained")
    ax = fig.add_subplot()
    v = region[field]
    ax.plot(v, region["hopf_lpm"], "r-o", ms=4, label="Hopf")
    ax.plot(v, region["fold_lpm"], "b-s", ms=4, label="fold of cycles")
    ax.fill_between(v, region["bistable_from_lpm"], region["bistable_to_lpm"],
                    color="C1", alpha=0.3, label="bistable (computed)")
    ax.set_xlabel(field)
    ax.set_ylabel("flow [L/min]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=110)


__all__ = ["bistable_region", "plot_region"]
