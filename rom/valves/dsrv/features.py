"""What the applications read of dsrv designs by columns: the design columns of a query (a
design, a dict, a list, or a frame that may also carry outputs), their validation, and the
surrogate's physics inputs, all from one exact 3x3 linearization per design."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from rom.valves.dsrv.design import (
    DESIGN_COLUMNS,
    FIELD_DEFAULTS,
    NUMERIC_FIELDS,
    validation_messages,
)
from rom.valves.dsrv.model import (
    cracking_pressure,
    groups,
    linearize,
    open_lift,
    params_of,
    routh_hopf,
)
from rom.valves.dsrv.run import OUTPUTS

# Columns a frame of designs may carry besides the design (a dataset, an evaluate result).
PASSTHROUGH = frozenset(OUTPUTS) | {"valve", "sample_id", "eval_seconds", "status", "message"}
# The surrogate's `hybrid` inputs: the exact linearization's figures and the groups of §8.
HYBRID_FEATURES = ("stability_margin_rom", "freq_khz_rom", "growth_rate_rom", "x_eq_mm_rom",
                   "p_in_mpa_rom", "on_stop_rom", "accumulation_pct_rom", "log_kappa_rom",
                   "log_beta_rom", "log_delta_rom", "log_q_rom", "routh_hurwitz_rom")


def design_columns(designs: Any) -> dict[str, np.ndarray]:
    """The design columns (numeric float, `fluid` object) of dsrv designs in any query form;
    missing columns take the default design's value; unknown columns are an error.

    Parameters
    ----------
    designs : DsrvDesign, dict, list of those, or DataFrame
        The query; a frame (or a dict of columns) may also carry outputs (PASSTHROUGH).

    Returns
    -------
    dict of str to numpy.ndarray
        Every column of `DESIGN_COLUMNS`, one entry per design (not yet validated for a
        frame).

    Raises
    ------
    UnknownParameterError
        A frame column or dict key that is not a dsrv field.
    DesignTypeError
        An item that is neither a DsrvDesign nor a dict.
    InvalidDesignError
        A dict item with an invalid value.

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.features import design_columns
    >>> cols = design_columns([DsrvDesign(), {"flow_lpm": 30.0}])
    >>> cols["flow_lpm"], cols["fluid"]
    (array([20., 30.]), array(['skydrol_ld4', 'skydrol_ld4'], dtype=object))
    """
    from rom.design import DesignTypeError, UnknownParameterError
    from rom.errors import with_suggestions
    from rom.valves.dsrv.design import DsrvDesign

    if isinstance(designs, pd.DataFrame):
        unknown = [c for c in designs.columns if c not in DESIGN_COLUMNS
                   and c not in PASSTHROUGH]
        if unknown:
            raise UnknownParameterError(
                f"unknown column(s) in the frame of dsrv designs: "
                f"{with_suggestions(unknown, DESIGN_COLUMNS)}; valid: {list(DESIGN_COLUMNS)}")
        n = len(designs)
        cols = {k: (designs[k].to_numpy(float) if k in designs.columns
                    else np.full(n, float(FIELD_DEFAULTS[k]))) for k in NUMERIC_FIELDS}
        cols["fluid"] = (designs["fluid"].to_numpy(object) if "fluid" in designs.columns
                         else np.full(n, FIELD_DEFAULTS["fluid"], dtype=object))
        return cols
    if isinstance(designs, dict) and any(np.ndim(v) == 1 for v in designs.values()):
        return design_columns(pd.DataFrame(designs))  # a dict of columns
    items = designs if isinstance(designs, (list, tuple)) else [designs]
    rows = []
    for d in items:
        if isinstance(d, dict):
            d = DsrvDesign.from_dict(d)
        if not isinstance(d, DsrvDesign):
            raise DesignTypeError(f"expected a DsrvDesign or a dict of its fields, got "
                                  f"{type(d).__name__}")
        rows.append(d)
    cols = {k: np.array([getattr(d, k) for d in rows], dtype=float) for k in NUMERIC_FIELDS}
    cols["fluid"] = np.array([d.fluid for d in rows], dtype=object)
    return cols


def hybrid_features(cols: Mapping[str, Any]) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """HYBRID_FEATURES of valid design columns, and a mask of rows with a finite equilibrium.

    Parameters
    ----------
    cols : mapping
        Valid dsrv design columns (`design_columns`).

    Returns
    -------
    features : dict of str to numpy.ndarray
        One array per name of HYBRID_FEATURES.
    converged : numpy.ndarray of bool
        The rows whose equilibrium lift and pressure are finite.

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.features import design_columns, hybrid_features
    >>> feats, ok = hybrid_features(design_columns(DsrvDesign()))
    >>> round(float(feats["stability_margin_rom"][0]), 4), bool(ok[0])
    (0.0365, True)
    """
    p = params_of({k: np.asarray(cols[k]) for k in DESIGN_COLUMNS})
    eq, _, margin, freq, sigma = linearize(p)
    g = groups(p)
    pc = cracking_pressure(p)
    h, _ = routh_hopf(g["kappa"], g["beta"], g["delta"], open_lift(g["q"], g["delta"]))
    out = {"stability_margin_rom": margin, "freq_khz_rom": freq / 1e3,
           "growth_rate_rom": np.arcsinh(sigma / 100.0), "x_eq_mm_rom": eq.x * 1e3,
           "p_in_mpa_rom": eq.p / 1e6, "on_stop_rom": np.asarray(eq.on_stop, float),
           "accumulation_pct_rom": 100 * (eq.p - pc) / pc,
           "log_kappa_rom": np.log10(g["kappa"]), "log_beta_rom": np.log10(g["beta"]),
           "log_delta_rom": np.log10(g["delta"]), "log_q_rom": np.log10(g["q"]),
           "routh_hurwitz_rom": np.arcsinh(np.where(eq.on_stop, 0.0, h))}
    converged = np.isfinite(eq.x) & np.isfinite(eq.p)
    return out, converged


__all__ = ["HYBRID_FEATURES", "PASSTHROUGH", "design_columns", "hybrid_features",
           "validation_messages"]
