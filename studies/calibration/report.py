"""The files of a calibration under $ARTIFACTS_DIR/calibration/<name>/: samples.parquet,
summary.csv, predictive.csv (heldout.csv), surrogate_rounds.csv, calibrated.toml,
result.json, report.md and plots/."""

from __future__ import annotations

import logging
import math

import numpy as np
import pandas as pd

from rom.artifacts import write_json_atomic
from rom.console import markdown_table
from studies.calibration import plots
from studies.common import output_folder

log = logging.getLogger(__name__)

QUANTILES = {"q01": 0.01, "q05": 0.05, "q50": 0.5, "q95": 0.95, "q99": 0.99}


def summary_table(problem, samples: pd.DataFrame, theta_map, chain) -> pd.DataFrame:
    """Per parameter: posterior mean, sd, 1/5/50/95/99 % quantiles, the prior's 5-95 %
    interval, the posterior-to-prior 90 % width ratio, the least-squares fit, P(at the
    lower bound) for priors with a point mass there, and tau / ESS / R-hat.

    Parameters
    ----------
    problem : Problem
        The calibration problem (its ``names`` and ``priors``).
    samples : pandas.DataFrame
        Posterior samples, a column per parameter.
    theta_map : array_like
        The least-squares fit, one value per parameter.
    chain : Chain
        The MCMC run (its ``tau``, ``ess`` and ``rhat``).

    Returns
    -------
    pandas.DataFrame
        A row per parameter: ``parameter``, ``prior`` (in words), ``mean``, ``sd``, ``q01``,
        ``q05``, ``q50``, ``q95``, ``q99``, ``prior_q05``, ``prior_q95``, ``width_ratio``,
        ``least_squares``, ``tau``, ``ess``, ``rhat`` and, where a prior has a point mass,
        ``p_at_lower``.

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> from types import SimpleNamespace
    >>> from studies.calibration.priors import make_prior
    >>> from studies.calibration.report import summary_table
    >>> problem = SimpleNamespace(names=("discharge_coeff",),
    ...                           priors=[make_prior("discharge_coeff", "uniform", 0.5, 0.9)])
    >>> x = np.random.default_rng(0).normal(0.7, 0.01, 1000)
    >>> chain = SimpleNamespace(tau=[10.0], ess=[900.0], rhat=[1.0])
    >>> row = summary_table(problem, pd.DataFrame({"discharge_coeff": x}), [0.7], chain).iloc[0]
    >>> round(float(row["q50"]), 2), bool(row["width_ratio"] < 0.2)
    (0.7, True)
    """
    rows = []
    for j, name in enumerate(problem.names):
        p = problem.priors[j]
        x = samples[name].to_numpy(float)
        q = {k: float(np.quantile(x, v)) for k, v in QUANTILES.items()}
        plo, phi = p.interval(0.9)
        row = {"parameter": name, "prior": p.describe(), "mean": float(x.mean()),
               "sd": float(x.std(ddof=1)), **q, "prior_q05": plo, "prior_q95": phi,
               "width_ratio": (q["q95"] - q["q05"]) / (phi - plo) if phi > plo else math.nan,
               "least_squares": float(np.asarray(theta_map)[j]),
               "tau": float(chain.tau[j]), "ess": float(chain.ess[j]),
               "rhat": float(chain.rhat[j])}
        if p.p_zero:
            row["p_at_lower"] = float(np.mean(x <= p.lo))
        rows.append(row)
    return pd.DataFrame(rows)


def folder_of(name: str):
    """The folder of a calibration, $ARTIFACTS_DIR/calibration/<name>/ with its plots/,
    created.

    Parameters
    ----------
    name : str
        The calibration's name (a safe single path component).

    Returns
    -------
    pathlib.Path
        The folder.

    Raises
    ------
    InvalidNameError
        A name that is not a safe folder name.

    Examples
    --------
    >>> from studies.calibration.report import folder_of
    >>> folder_of("../elsewhere")
    Traceback (most recent call last):
    ...
    rom.errors.InvalidNameError: calibration name '../elsewhere' is not a valid name: ...
    >>> folder_of("bench-1")  # doctest: +SKIP
    PosixPath('.../artifacts/calibration/bench-1')
    """
    return output_folder("calibration", name, "calibration name")


def write_all(res):
    """Every file of `res`; returns the folder.

    Writes samples.parquet, summary.csv, predictive.csv, heldout.csv (with held-out points),
    surrogate_rounds.csv (with surrogate rounds), correlation.csv, calibrated.toml,
    result.json, report.md and the plots under $ARTIFACTS_DIR/calibration/<name>/.

    Parameters
    ----------
    res : CalibrationResult
        A finished calibration.

    Returns
    -------
    pathlib.Path
        The folder.

    Examples
    --------
    >>> from studies.calibration.report import write_all
    >>> write_all(res)  # doctest: +SKIP
    PosixPath('.../artifacts/calibration/bench-1')
    """
    folder = folder_of(res.name)
    res.samples.to_parquet(folder / "samples.parquet", index=False)
    res.summary.to_csv(folder / "summary.csv", index=False)
    res.predictive.to_csv(folder / "predictive.csv", index=False)
    if res.heldout is not None:
        res.heldout.to_csv(folder / "heldout.csv", index=False)
    if res.surrogate_rounds:
        pd.DataFrame([{k: v for k, v in r.items() if k != "text"}
                      for r in res.surrogate_rounds]).to_csv(folder / "surrogate_rounds.csv",
                                                             index=False)
    res.identifiability["correlation"].to_csv(folder / "correlation.csv")
    note = (f"calibrated to {res.measurements.source} ({res.measurements.n} points): "
            "posterior medians of " + ", ".join(n for n in res.names
                                                if n in res.design.to_dict()))
    res.design.to_toml(folder / "calibrated.toml", note=note)
    plots.corner(res.samples, list(res.names), folder / "plots" / "corner.png",
                 res.options.get("truth"))
    if res.chain is not None:
        plots.chains(res.chain, list(res.names), res.diagnostics["burn"],
                     folder / "plots" / "chains.png")
    outs = list(dict.fromkeys(res.predictive["output"]))
    for o in outs:
        if o.startswith("toct_"):
            continue
        plots.predictive(res.predictive, o, folder / "plots" / f"predictive_{o}.png")
        if res.heldout is not None and o in set(res.heldout["output"]):
            plots.predictive(res.heldout, o, folder / "plots" / f"heldout_{o}.png",
                             f"held-out points: {o}")
    if any(o.startswith("toct_") for o in outs):
        plots.spectra(res.predictive, folder / "plots" / "predictive_bands.png")
    write_json_atomic(folder / "result.json", _json(res))
    (folder / "report.md").write_text("\n".join(report_lines(res)) + "\n")
    log.info("calibration %s written to %s", res.name, folder)
    return folder


def _json(res) -> dict:
    return {"name": res.name, "measurements": res.measurements.source,
            "points": res.measurements.n, "outputs": list(res.measurements.outputs),
            "parameters": list(res.names),
            "priors": {n: p.describe() for n, p in res.priors.items()},
            "summary": res.summary.to_dict(orient="records"),
            "diagnostics": res.diagnostics, "physics_check": res.physics_check,
            "identifiability": {k: v for k, v in res.identifiability.items()
                                if k != "correlation"},
            "calibrated_design": res.design.changes(), "notes": res.notes,
            "timing_s": res.timing, "model_error": res.model_error,
            "options": {k: v for k, v in res.options.items() if k != "truth"},
            "surrogate_rounds": res.surrogate_rounds}


def report_lines(res) -> list[str]:
    """The lines of a calibration's report.md: the posterior table, convergence,
    identifiability, the physics check, held-out points and the predictive plots.

    Parameters
    ----------
    res : CalibrationResult
        A finished calibration.

    Returns
    -------
    list of str
        Markdown lines, without line ends.

    Examples
    --------
    >>> from studies.calibration.report import report_lines
    >>> report_lines(res)[0]  # doctest: +SKIP
    '# Calibration bench-1'
    """
    d, chk, ident = res.diagnostics, res.physics_check, res.identifiability
    cols = ["parameter", "mean", "sd", "q05", "q50", "q95", "q01", "q99", "width_ratio",
            "ess", "rhat"]
    table = res.summary[cols].copy()
    table.insert(1, "status", [ident["status"].get(n, "") for n in table["parameter"]])
    lines = [f"# Calibration {res.name}", "",
             f"{res.measurements.n} measured points from `{res.measurements.source}` "
             f"(outputs: {', '.join(res.measurements.outputs)}); parameters "
             f"{', '.join(res.names)}; route: {res.options.get('route')} "
             f"({res.options.get('method')} physics). Wall time "
             f"{res.timing.get('total_s', float('nan')):.0f} s.", ""]
    lines += [f"- {n}" for n in res.notes]
    lines += ["", "## Posterior", "", markdown_table(table, ".4g"), "",
              "width_ratio: posterior 90 % interval width over the prior's (1: the data say "
              "nothing). q01-q99 is the 98 % interval.", "",
              "Priors: " + "; ".join(f"{n} {p.describe()}" for n, p in res.priors.items()),
              "", "![corner](plots/corner.png)", "",
              "## Convergence", "",
              f"emcee, {d['walkers']} walkers x {d['steps']} steps (burn-in {d['burn']}, "
              f"thinned by {d['thin']}), acceptance {d['acceptance']:.2f}; integrated "
              f"autocorrelation time max {max(d['tau'].values()):.0f} steps; ESS min "
              f"{min(d['ess'].values()):.0f}; split R-hat max {max(d['rhat'].values()):.3f}"
              f" -> {'converged' if d['converged'] else 'NOT converged: run longer'}.",
              "", "![chains](plots/chains.png)", "", "## Identifiability", "",
              "Singular values of the whitened-residual Jacobian in prior-width-scaled "
              "coordinates (at the least-squares fit): "
              + ", ".join(f"{s:.3g}" for s in ident["singular_values"]) + ".", ""]
    lines += [f"- {s}" for s in ident["sentences"]] or ["- every parameter is identified"]
    lines += ["", "## Physics check", ""]
    if "surrogate_rms_over_sigma" in chk:
        rel = ", ".join(f"{k} {v:.2f}" for k, v in chk["surrogate_rms_over_sigma"].items())
        lines += [f"The physics at {chk['draws']} posterior draws ({chk['physics_runs']} runs) "
                  f"against the surrogate: rms error / sigma {rel}; regime misclassified "
                  f"{(chk.get('regime_misclassified') or 0):.1%}; importance-weight efficiency "
                  f"{chk['importance_efficiency']:.2f} (1: the surrogate's posterior is the "
                  "physics'). The predictive below is the physics itself.", ""]
    else:
        lines += [f"Posterior predictive from the physics at {chk['draws']} draws.", ""]
    within = res.predictive.dropna(subset=["measured"])
    if len(within):
        lines += [f"Calibration points: predictive median within 2 sigma for "
                  f"{within['within_2sigma'].astype(bool).mean():.0%} of "
                  f"{len(within)} measured values.", ""]
    if res.heldout is not None:
        h = chk.get("heldout", {})
        lines += ["## Held-out points", "",
                  f"{h.get('values', 0)} measured values: predictive median within 2 sigma "
                  f"for {h.get('within_2sigma', float('nan')):.0%} ("
                  + ", ".join(f"{k} {v:.0%}" for k, v in h.get("by_output", {}).items())
                  + "). heldout.csv", ""]
    lines += ["## Posterior predictive", "",
              "Blue: 90 % credible interval of the model (the coefficients' uncertainty). "
              "Orange: 90 % prediction interval of a new measurement (plus its sigma and "
              "the model error). Do not read one for the other.", ""]
    lines += [f"![{o}](plots/predictive_{o}.png)"
              for o in dict.fromkeys(res.predictive["output"]) if not o.startswith("toct_")]
    if res.surrogate_rounds:
        lines += ["", "## Surrogate rounds (out-of-sample error / sigma at posterior draws)",
                  ""] + [f"- round {r['round']}: {r['text']}" for r in res.surrogate_rounds]
    lines += ["", f"Calibrated design (posterior medians): `calibrated.toml` "
              f"{res.design!r}.", "",
              "Propagate the uncertainty, not the median: `studies.calibration."
              "posterior_designs(samples.parquet, design, n)` gives design rows for the "
              "physics (docs/calibration.md)."]
    return lines


__all__ = ["QUANTILES", "summary_table", "folder_of", "write_all", "report_lines"]
