"""What the data can and cannot tell: singular values of the Jacobian of the whitened
residuals in prior-width-scaled coordinates (at the least-squares fit), posterior
correlations, and the parameters held only by their prior or by a bound, each said in words
("bulk_modulus_mpa and air_fraction_pct are not separable from these data"); and, before a
fit, which parameters the measured outputs can inform at all (`check_data`)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from studies.calibration.priors import OFFSET, PriorError

CORRELATED = 0.9  # |posterior correlation| above this: a pair the data do not separate
PRIOR_HELD = 0.7  # posterior 90 % width / prior 90 % width above this: held by the prior
IDENTIFIED = 0.5  # ... below this: identified by the data
WEAK_SINGULAR = 1.0  # moving along the direction over the prior box moves the fit < 1 sigma
BOUND_ZONE = 0.02  # a 5 %/95 % quantile this close (of the width) to a bound: held by it


def analyze(problem, theta_map, jac, samples: pd.DataFrame, summary: pd.DataFrame) -> dict:
    """What the data tell about each parameter: the singular values and weak directions of
    the Jacobian, the posterior correlations, each parameter's status and the sentences that
    say it.

    Parameters
    ----------
    problem : Problem
        The calibration problem (its ``names`` and ``priors``).
    theta_map : numpy.ndarray
        The least-squares fit.
    jac : numpy.ndarray
        The Jacobian of the whitened residuals at it, in prior-width-scaled coordinates (the
        rows of the normal and lognormal priors last; they are dropped).
    samples : pandas.DataFrame
        The posterior samples.
    summary : pandas.DataFrame
        The posterior summary (`summary_table`).

    Returns
    -------
    dict
        ``singular_values`` (descending), ``directions`` (per singular value, ascending: the
        parameters' weights in it), ``correlated_pairs`` (|correlation| > CORRELATED),
        ``status`` ({parameter: "identified", "weakly identified", "not identified (prior)" or
        "held by a bound"}), ``sentences`` (list of str) and ``correlation`` (a DataFrame).

    Examples
    --------
    >>> from studies.calibration.identifiability import analyze
    >>> analyze(problem, theta_map, jac, samples, summary)["status"]  # doctest: +SKIP
    {'discharge_coeff': 'identified', ...}
    """
    names = list(problem.names)
    n_prior_rows = sum(p.kind != "uniform" for p in problem.priors)
    j = np.asarray(jac, float)
    j = j[: j.shape[0] - n_prior_rows] if n_prior_rows else j
    sv, vt = _svd(j, len(names))
    directions = []
    for k in np.argsort(sv):
        v = vt[k]
        top = np.argsort(-np.abs(v))[:3]
        directions.append({"singular_value": float(sv[k]),
                           "combination": {names[i]: round(float(v[i]), 3) for i in top
                                           if abs(v[i]) >= 0.2}})
    corr = samples[names].corr().to_numpy() if len(samples) > 2 else np.eye(len(names))
    corr = np.nan_to_num(corr)
    pairs = []
    for a in range(len(names)):
        for b in range(a + 1, len(names)):
            if abs(corr[a, b]) > CORRELATED:
                pairs.append({"a": names[a], "b": names[b], "corr": float(corr[a, b])})
    status, sentences = {}, []
    s = summary.set_index("parameter")
    for i, name in enumerate(names):
        p = problem.priors[i]
        row = s.loc[name]
        ratio = float(row["width_ratio"])
        width = p.hi - p.lo
        at_hi = row["q95"] >= p.hi - BOUND_ZONE * width
        at_lo = row["q05"] <= p.lo + BOUND_ZONE * width and not p.p_zero
        if at_hi or at_lo:
            where = f"upper bound {p.hi:g}" if at_hi else f"lower bound {p.lo:g}"
            status[name] = "held by a bound"
            sentences.append(f"{name} is held by its prior's {where}: the data push it "
                             "there, so the prior range (or the model) may be too narrow")
        elif ratio > PRIOR_HELD:
            status[name] = "not identified (prior)"
            sentences.append(f"{name} is held by its prior: the data narrow its 90 % "
                             f"interval to {ratio:.0%} of the prior's only; do not read its "
                             "posterior as a measurement")
        elif ratio > IDENTIFIED:
            status[name] = "weakly identified"
        else:
            status[name] = "identified"
        if p.p_zero:
            pz = float(row.get("p_at_lower", np.nan))
            sentences.append(f"P({name} = {p.lo:g} | data) = {pz:.2f} (prior {p.p_zero:.2f})")
    for pair in pairs:
        sentences.append(f"{pair['a']} and {pair['b']} are not separable from these data "
                         f"(posterior correlation {pair['corr']:+.2f}): the data fix a "
                         "combination of them")
        for n in (pair["a"], pair["b"]):
            if status[n] == "identified":
                status[n] = "weakly identified"
    for d in directions:
        if d["singular_value"] < WEAK_SINGULAR and len(d["combination"]) > 1:
            combo = " and ".join(d["combination"])
            if not any({x["a"], x["b"]} <= set(d["combination"]) for x in pairs):
                sentences.append(f"{combo} are not separable from these data: along "
                                 f"{_combo_text(d['combination'])} the fit changes by less "
                                 f"than one sigma over the whole prior box (singular value "
                                 f"{d['singular_value']:.2g})")
    return {"singular_values": sorted((float(x) for x in sv), reverse=True),
            "directions": directions, "correlated_pairs": pairs, "status": status,
            "sentences": sentences,
            "correlation": pd.DataFrame(corr, index=names, columns=names)}


def _svd(j: np.ndarray, d: int):
    if j.size == 0 or not np.isfinite(j).all():
        return np.zeros(d), np.eye(d)
    _, sv, vt = np.linalg.svd(j, full_matrices=False)
    if len(sv) < d:  # fewer residuals than parameters: the rest are null directions
        _, _, vt_full = np.linalg.svd(np.vstack([j, np.zeros((d - len(sv), d))]))
        sv = np.concatenate([sv, np.zeros(d - len(sv))])
        vt = vt_full
    return sv, vt


def _combo_text(combo: dict) -> str:
    return " ".join(f"{v:+.2f} {n}" for n, v in combo.items())



def check_data(meas, table: dict, explicit: set) -> tuple[dict, list[str]]:
    """The parameters the data can inform, and a note per default parameter left out. A
    parameter asked for explicitly without data is a PriorError.

    The level offset needs a measured level; a coefficient needs a dynamic output, or, with
    p_in only, an equilibrium p_in that moves with it (run at the prior's median and 90 %
    quantile).

    Parameters
    ----------
    meas : Measurements
        The measured points.
    table : dict of str to Prior
        The parameters asked for with their priors (`parameter_table`).
    explicit : set of str
        The names asked for explicitly.

    Returns
    -------
    keep : dict of str to Prior
        The parameters the data can inform, in order.
    notes : list of str
        One per default parameter left out.

    Raises
    ------
    PriorError
        A parameter that the file gives per point (a test condition), an explicit parameter
        without data, or no parameter left.

    Examples
    --------
    >>> import pandas as pd
    >>> from rom import Design
    >>> from studies.measurements import measurements_from_frame
    >>> from studies.calibration.priors import parameter_table
    >>> from studies.calibration.identifiability import check_data
    >>> meas = measurements_from_frame(pd.DataFrame({"flow_lpm": [5.0, 7.0],
    ...                                              "p_in_mpa": [1.0, 1.2]}), Design())
    >>> table, explicit = parameter_table("level_offset_db")
    >>> check_data(meas, table, explicit)
    Traceback (most recent call last):
    ...
    studies.calibration.priors.PriorError: no data for parameter level_offset_db: ...
    """
    from studies.calibration.physics import dynamic_outputs
    from studies.measurements import LEVEL_OUTPUTS

    outputs = meas.outputs
    given = [n for n in table if n in meas.conditions]
    if given:
        raise PriorError(f"{given} are given per point by the measurement file "
                         f"({meas.source}); a condition of the test cannot be calibrated")
    levels = [o for o in outputs if o in LEVEL_OUTPUTS]
    dynamic = dynamic_outputs(outputs)
    moves_p_in = _moves_p_in(meas, table) if "p_in_mpa" in outputs and not dynamic else {}
    keep, notes = {}, []
    for name, prior in table.items():
        if name == OFFSET:
            ok = bool(levels)
            need = "a measured level (spl_db or toct_<f>hz_db)"
        else:
            ok = bool(dynamic) or moves_p_in.get(name, False)
            need = ("a dynamic output (tone_freq_hz, self_excited, spl_db or toct_<f>hz_db): "
                    "the equilibrium p_in does not depend on it")
        if ok:
            keep[name] = prior
        elif name in explicit:
            raise PriorError(f"no data for parameter {name}: none of the measured outputs "
                             f"{list(outputs)} depends on it; it needs {need}")
        else:
            notes.append(f"{name} not calibrated: no data (it needs {need})")
    if not keep:
        raise PriorError(f"no parameter can be calibrated from the measured outputs "
                         f"{list(outputs)}: " + "; ".join(notes))
    return keep, notes


def _moves_p_in(meas, table: dict) -> dict[str, bool]:
    """Whether the equilibrium p_in at the measured points moves with each parameter."""
    from studies.calibration.physics import run_physics

    names = [n for n in table if n != OFFSET]
    if not names:
        return {}
    mid = np.array([table[n].ppf(0.5) for n in names], dtype=float)
    theta = [mid]
    for j, n in enumerate(names):
        t = mid.copy()
        t[j] = table[n].ppf(0.9)
        theta.append(t)
    runs = run_physics(meas, names, np.array(theta), ("p_in_mpa",))
    p = np.where(runs.ok, runs.values["p_in_mpa"], np.nan)
    return {n: bool(np.nanmax(np.abs(p[j + 1] - p[0])) > 1e-9) for j, n in enumerate(names)}


__all__ = ["CORRELATED", "PRIOR_HELD", "IDENTIFIED", "WEAK_SINGULAR", "BOUND_ZONE", "analyze",
           "check_data"]
