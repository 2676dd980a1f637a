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
    cycles, and the bistable interval between them (empty where there is no fold)."""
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
    """The Hopf and fold curves over (field, flow), the bistable region between them shaded."""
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
