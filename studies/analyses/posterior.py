"""Verdicts under a calibration's uncertainty (`check --posterior`, `tolerance --posterior`):
the design with its calibrated coefficients drawn from the posterior (studies.calibration:
samples.parquet), each draw one plausible valve through the physics at every envelope point;
a verdict's frequency over the draws is its posterior probability. The physics, not the
surrogate: the calibrated coefficients are held fixed in the trained space."""

from __future__ import annotations

import numpy as np
import pandas as pd

from studies.analyses.common import wilson_interval
from studies.spec.verdict import physics_rows, verdicts

REQUIREMENT_WORDS = {"regulation": "p_in", "stroke reserve": "stroke", "cracking": "cracking",
                     "opening transient": "opening", "hard excitation": "hard-excited",
                     "quiet": "OASPL"}


def draws(posterior, design, n: int, seed: int = 0, perturb=None) -> pd.DataFrame:
    """n design rows with posterior coefficients (and, with `perturb(rows) -> rows`, the
    tolerance draws on top)."""
    from studies.calibration import posterior_designs

    rows = posterior_designs(posterior, design, n, seed)
    return perturb(rows) if perturb is not None else rows


def posterior_verdicts(rows: pd.DataFrame, env, limits, **evaluate_options) -> dict:
    """The verdict of every draw (rows: full design rows) and the probabilities: P(pass),
    P(in spec), P(quiet), P(never hard-excited), and each requirement's failure frequency,
    with 95 % Wilson intervals; the worst noise's 5/50/95 % over the draws."""
    figs = verdicts(rows, physics_rows(rows, env, **evaluate_options), env, limits,
                    method=evaluate_options.get("method", "fast"))
    n = len(figs)
    passed = sum(f["passed"] for f in figs)
    noise = np.array([f["worst_oaspl_db"] if f["worst_oaspl_db"] is not None else np.nan
                      for f in figs])
    summary = {"posterior_draws": n, "p_pass": passed / n,
               "p_pass_ci95": wilson_interval(passed, n),
               "p_in_spec": float(np.mean([f["in_spec"] for f in figs])),
               "p_quiet": float(np.mean([f["quiet"] is not False for f in figs])),
               "p_no_hard_excitation": float(np.mean([not f["hard_excited_points"]
                                                      for f in figs])),
               "worst_oaspl_db_p05_p50_p95": tuple(float(v) for v in
                                                   np.nanpercentile(noise, [5, 50, 95]))}
    for req, word in REQUIREMENT_WORDS.items():
        summary[f"p_fails_{req.replace(' ', '_')}"] = float(np.mean(
            [any(word in x for x in f["failures"]) for f in figs]))
    table = pd.DataFrame([{"draw": i, "passed": f["passed"], "in_spec": f["in_spec"],
                           "worst_oaspl_db": f["worst_oaspl_db"],
                           "p_in_min_mpa": f["p_in_min_mpa"], "p_in_max_mpa": f["p_in_max_mpa"],
                           "failures": "; ".join(f["failures"])} for i, f in enumerate(figs)])
    coeffs = [c for c in ("discharge_coeff", "orifice_coeff", "jet_force_coeff",
                          "bulk_modulus_mpa", "air_fraction_pct", "coulomb_friction_n")
              if c in rows and rows[c].nunique() > 1]
    return {"summary": summary, "table": pd.concat([rows[coeffs].reset_index(drop=True),
                                                   table], axis=1)}


__all__ = ["REQUIREMENT_WORDS", "draws", "posterior_verdicts"]
