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
    tolerance draws on top).

    Parameters
    ----------
    posterior : pandas.DataFrame, path or CalibrationResult
        The posterior samples (a calibration's ``samples.parquet``).
    design : Design, dict or path
        The design the coefficients go into.
    n : int
        The number of draws.
    seed : int
        The draws' seed.
    perturb : callable, optional
        ``perturb(rows) -> rows``, applied to the drawn rows (e.g. tolerance draws).

    Returns
    -------
    pandas.DataFrame
        `n` full design rows, one plausible valve each.

    Examples
    --------
    >>> import pandas as pd
    >>> from rom import Design
    >>> from studies.analyses.posterior import draws
    >>> posterior = pd.DataFrame({"discharge_coeff": [0.60, 0.62, 0.65, 0.66]})
    >>> rows = draws(posterior, Design(), 3)
    >>> len(rows), bool(rows["discharge_coeff"].isin(posterior["discharge_coeff"]).all())
    (3, True)
    """
    from studies.calibration import posterior_designs

    rows = posterior_designs(posterior, design, n, seed)
    return perturb(rows) if perturb is not None else rows


def posterior_verdicts(rows: pd.DataFrame, env, limits, **evaluate_options) -> dict:
    """The verdict of every draw (rows: full design rows) and the probabilities: P(pass),
    P(in spec), P(quiet), P(never hard-excited), and each requirement's failure frequency,
    with 95 % Wilson intervals; the worst noise's 5/50/95 % over the draws.

    Parameters
    ----------
    rows : pandas.DataFrame
        Full design rows, one per draw (`draws`).
    env : Envelope
        The envelope each draw runs at.
    limits : SpecLimits
        The spec's limits.
    **evaluate_options
        Passed to `rom.evaluate` (``method`` also the transient's).

    Returns
    -------
    dict
        ``summary``: ``posterior_draws``, ``p_pass``, ``p_pass_ci95``, ``p_in_spec``,
        ``p_quiet``, ``p_no_hard_excitation``, ``worst_oaspl_db_p05_p50_p95`` (dB) and
        ``p_fails_<requirement>``; ``table``: a row per draw (its varied coefficients,
        ``passed``, ``in_spec``, ``worst_oaspl_db``, the p_in range in MPa, ``failures``).

    Examples
    --------
    >>> import pandas as pd
    >>> from rom import Design
    >>> from studies.analyses.posterior import draws, posterior_verdicts
    >>> from studies.common import Envelope
    >>> from studies.spec.config import SpecConfig
    >>> from studies.spec.limits import resolve
    >>> env = Envelope(flow_lpm=(7.0,), fluid_temp_c=(40.0,), ripple_freq_hz=(600.0,))
    >>> limits = resolve(SpecConfig(transient=False), Design(), env)
    >>> rows = draws(pd.DataFrame({"discharge_coeff": [0.60, 0.65]}), Design(), 2)
    >>> out = posterior_verdicts(rows, env, limits)
    >>> out["summary"]["posterior_draws"], 0.0 <= out["summary"]["p_pass"] <= 1.0
    (2, True)
    """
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
