"""The report and the plot of a tolerance analysis."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from rom.console import markdown_table
from studies.analyses.common import write_report


def report(folder, summary, table, env, limits) -> None:
    """Write the tolerance analysis' report.md: the yield and how it was estimated, the
    out-of-spec counts, the spread, the worst corner, the verification and the table.

    Parameters
    ----------
    folder : pathlib.Path or None
        The report's folder; None writes nothing.
    summary : dict
        The analysis' summary (``yield``, ``yield_ci95``, ``samples``, ...).
    table : dict
        The tolerances, ``{parameter: {"abs" | "rel": value, "dist": str}}``.
    env : Envelope
        The envelope of the analysis.
    limits : SpecLimits
        The spec's limits.
    """
    tol = pd.DataFrame([{"parameter": k, "tolerance": (f"+-{v['abs']:g}" if "abs" in v
                                                       else f"+-{100 * v['rel']:g} %"),
                         "distribution": v["dist"] + (" (sigma = tol/3)" if v["dist"] ==
                                                      "normal" else "")}
                        for k, v in table.items()])
    lo, hi = summary["yield_ci95"]
    n = summary["samples"]
    spread = pd.DataFrame([{"figure": "cracking pressure [MPa]", **summary["cracking_mpa"]},
                           {"figure": f"p_in at {limits.rated_flow_lpm:g} L/min, "
                                      f"{limits.rated_temp_c:g} degC [MPa]",
                            **summary["p_in_rated_mpa"]}])
    how = ("prediction-powered: the surrogate's mean P(pass) corrected by the physics on the "
           f"{summary['verified_samples']} verified samples, both errors in the interval"
           if "verified_samples" in summary else
           "surrogate only: Monte Carlo error of the mean P(pass); no physics verification")
    lines = [f"# Tolerance analysis: {summary['design']}", "",
             f"{n} Monte Carlo samples x {env.n} envelope points. A sample passes when it "
             "holds the spec (regulation, stroke reserve, cracking pressure: exact "
             f"equilibrium), is never hard-excited (P(hard) <= {limits.spec.p_hard_max:g}) "
             f"and its worst OASPL proxy is at most {summary['noise_limit_db']:.1f} dB "
             "(surrogate, with its predictive uncertainty).", "",
             f"**Yield {summary['yield']:.1%}** (95 %: {lo:.1%}-{hi:.1%}; {how}). "
             f"Surrogate alone: {summary['yield_surrogate_only']:.1%}.", "",
             f"Out of spec: {summary['out_of_spec_samples']} of {n} samples (regulation "
             f"{summary['out_of_regulation']}, stroke reserve "
             f"{summary['short_stroke_reserve']}, cracking pressure "
             f"{summary['cracking_out_of_band']}; band {limits.crack_lo_mpa:.3f}-"
             f"{limits.crack_hi_mpa:.3f} MPa).", "",
             "## Spread over the samples", "", markdown_table(spread), "",
             f"Worst corner of the tolerance box (exact ROM, every envelope point): minimum "
             f"margin {summary['worst_corner_margin']:+.4f} at "
             + ", ".join(f"{k} {s}" for k, s in summary["worst_corner"].items()) + ".", ""]
    if summary["untrained_parameters"]:
        lines += [f"**Held fixed in training:** {summary['untrained_parameters']}: the "
                  "surrogate does not know their effect on the noise (the spec and the "
                  "margin are exact); the physics verification does.", ""]
    if "verified_samples" in summary:
        a, b = summary["yield_simulated_ci95"]
        lines += [f"Physics verification of the first {summary['verified_samples']} samples "
                  f"({summary['physics_runs']} runs, opening transient included): predicted "
                  f"{summary['yield_predicted_on_verified']:.1%}, simulated "
                  f"{summary['yield_simulated_on_verified']:.1%} (Wilson 95 % {a:.1%}-"
                  f"{b:.1%}); verdicts agree on {summary['agreement']:.0%} of them "
                  "(verification.csv).", ""]
    lines += ["## Tolerance table", "", markdown_table(tol), "",
              "![samples](plots/tolerance.png)"]
    write_report(folder, lines)


def _finite(values) -> np.ndarray:
    """The finite values (a sample the model cannot predict is NaN; hist refuses NaN)."""
    v = np.asarray(values, dtype=float)
    return v[np.isfinite(v)]


def plot(samples: pd.DataFrame, limits, path) -> None:
    """Histograms of the samples' cracking pressure, rated p_in and worst predicted noise,
    the spec's limits dashed.

    Parameters
    ----------
    samples : pandas.DataFrame
        The samples (``cracking_pressure_mpa``, ``p_in_rated_mpa``, ``worst_noise_db``).
    limits : SpecLimits
        The spec's limits.
    path : str or path
        The image file to write (PNG).
    """
    fig = Figure(figsize=(13, 3.8), layout="constrained")
    a, b, c = fig.subplots(1, 3)
    a.hist(_finite(samples["cracking_pressure_mpa"]), bins=40)
    for x in (limits.crack_lo_mpa, limits.crack_hi_mpa):
        a.axvline(x, color="r", ls="--")
    a.set(xlabel="cracking pressure [MPa] (spec band dashed)", ylabel="samples")
    b.hist(_finite(samples["p_in_rated_mpa"]), bins=40)
    for x in (limits.p_in_lo_mpa, limits.p_in_hi_mpa):
        b.axvline(x, color="r", ls="--")
    b.set(xlabel=f"p_in at {limits.rated_flow_lpm:g} L/min [MPa] (regulation band dashed)")
    c.hist(_finite(samples["worst_noise_db"]), bins=40)
    if np.isfinite(limits.noise_limit_db):
        c.axvline(limits.noise_limit_db, color="r", ls="--",
                  label=f"limit {limits.noise_limit_db:.1f} dB")
        c.legend()
    c.set(xlabel="worst predicted OASPL proxy over the envelope [dB(A)]")
    fig.savefig(path, dpi=110)


__all__ = ["report", "plot"]
