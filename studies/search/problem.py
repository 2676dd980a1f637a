"""The design-search problem on the surrogate: every geometry at every envelope point, the
predicted objective (worst-case noise) and the constraint values (margin, p_hard, inlet
pressure)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from rom.batch import design_frame
from rom.design import Design
from rom.evaluation import evaluate
from studies.search.config import SearchConfig
from studies.search.objective import parse_objective

PENALTY_DB = 200.0  # objective of a candidate the model cannot evaluate (invalid geometry)


def envelope_frame(geometries: pd.DataFrame, sc: SearchConfig) -> pd.DataFrame:
    """Every geometry (rows) at every envelope point: len(geometries) * n_points design rows,
    candidate-major; fields neither searched nor in the envelope take the nominal."""
    pts = sc.envelope.points()
    g = geometries.reset_index(drop=True)
    rows = pd.DataFrame({k: np.repeat(g[k].to_numpy(), len(pts)) for k in sc.parameters})
    for k in pts.columns:
        rows[k] = np.tile(pts[k].to_numpy(), len(g))
    rows = design_frame(rows)
    rows["candidate"] = np.repeat(np.arange(len(g)), len(pts))
    return rows


def rated_frame(geometries: pd.DataFrame, sc: SearchConfig) -> pd.DataFrame:
    """Each geometry at the rated flow (nominal temperature and ripple)."""
    rows = geometries[list(sc.parameters)].reset_index(drop=True).assign(
        flow_lpm=sc.rated_flow_lpm)
    return design_frame(rows)


def quantile_over_points(values: np.ndarray, q: float) -> np.ndarray:
    """Quantile along axis 1 (q = 1: the max); NaN anywhere gives NaN."""
    return np.quantile(values, q, axis=1) if q < 1 else values.max(axis=1)


def score_surrogate(wb, geometries: pd.DataFrame, sc: SearchConfig) -> pd.DataFrame:
    """Predicted objective and constraints of each geometry over the envelope (batched)."""
    n_pts = sc.envelope.n
    objective = parse_objective(sc.objective)
    pred = objective.predicted(wb, envelope_frame(geometries, sc).drop(columns="candidate"))
    oaspl = objective.from_prediction(pred, wb).reshape(-1, n_pts)
    p_hard = (pred["p_hard"].to_numpy(float).reshape(-1, n_pts).max(axis=1)
              if "p_hard" in pred.columns else np.zeros(len(geometries)))
    if sc.margin_source == "rom":
        margin = pred["stability_margin_rom"].to_numpy(float)
    else:
        margin = (pred["stability_margin_mean"] - sc.k_std * pred["stability_margin_std"]
                  ).to_numpy(float)
    margin = margin.reshape(-1, n_pts)
    # the inlet pressure at rated flow is the equilibrium's: the exact linear analysis, no
    # surrogate (with `released` inputs a predict would also run the nonlinear band runs)
    p_in = evaluate(rated_frame(geometries, sc), simulate=False)["p_in_mpa"].to_numpy(float)
    usable = np.isfinite(oaspl).all(axis=1) & np.isfinite(margin).all(axis=1)
    objective = quantile_over_points(oaspl, sc.objective_quantile)
    return pd.DataFrame({"objective_db": np.where(usable, objective, PENALTY_DB),
                         "min_margin": np.where(usable, margin.min(axis=1), -1.0),
                         "p_in_rated_mpa": p_in,
                         "dp_rated_mpa": p_in - Design().tank_pressure_mpa,
                         "max_p_hard": np.where(usable, p_hard, 1.0),
                         "usable": usable})


def constraint_values(min_margin: float, p_in: float, sc: SearchConfig,
                      max_p_hard: float = 0.0) -> dict[str, float]:
    """Optuna constraint values (feasible when <= 0)."""
    c = {"margin": sc.m_min - min_margin, "p_hard": max_p_hard - sc.p_hard_max}
    p = p_in if np.isfinite(p_in) else 1e3
    if sc.p_in_max_mpa > 0:
        c["p_in_max"] = p - sc.p_in_max_mpa
    if sc.p_in_min_mpa > 0:
        c["p_in_min"] = sc.p_in_min_mpa - p
    return c


def baseline_geometries(sc: SearchConfig) -> pd.DataFrame:
    nominal = Design().to_dict()
    rows = [{**{p: nominal[p] for p in sc.parameters}, "orifice_diameter_mm": d}
            for d in (1.8, 2.5)]
    return pd.DataFrame(rows, index=["nominal_1.8mm", "baseline_2.5mm"])


