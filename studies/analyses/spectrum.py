"""`spectrum`: the predicted 1/3-octave spectrum of one design (the spectrum model of the
champion, 5-95 % intervals) against the simulated one (the physics, run from rest), with the
cockpit band and the OASPL of both; a table and a plot. A design outside the trained space is
an extrapolation: the summary, the report and the log say so; a simulated band outside its
predicted interval is flagged in the table."""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from rom.console import markdown_table
from rom.physics.bands import BAND_COLUMNS, NOMINAL_HZ
from studies.analyses.common import AnalysisResult, analysis_folder, as_design

log = logging.getLogger(__name__)

LEVELS = ("band_200_800_db", "oaspl_proxy_db")


def spectrum(wb, design, simulate: bool = True, name: str | None = None,
             write: bool = True) -> AnalysisResult:
    """Predicted (and, with `simulate`, simulated) 1/3-octave band levels of one design.

    Parameters
    ----------
    wb : Workbench
        The loaded model, with a spectrum model.
    design : Design or dict
        A Design or a dict of overrides of the nominal.
    simulate : bool
        Also run the physics and put the simulated bands beside the predicted ones.
    name : str, optional
        The report's folder under ``$ARTIFACTS_DIR/analyses/``.
    write : bool
        Write the report; False computes only.

    Returns
    -------
    AnalysisResult
        ``table``: a row per band (``band_hz``, ``predicted_db`` with ``p05_db`` and
        ``p95_db``; simulated, ``simulated_db`` and a ``flag`` where it falls outside the
        5-95 % interval); ``summary``: the cockpit band and OASPL proxy, predicted and
        simulated, ``in_domain`` and a ``warning`` when the design is outside the trained space
        or the model cannot predict it.

    Raises
    ------
    RegistryError
        A model without a spectrum model.
    InvalidDesignError
        A design value outside its valid range.

    Examples
    --------
    >>> from rom import Workbench
    >>> from studies.analyses import spectrum
    >>> r = spectrum(Workbench.load(), {"seat_diameter_mm": 5.0}, simulate=False,
    ...              write=False)
    >>> list(r.table.columns[:2])
    ['band_hz', 'predicted_db']
    """
    d = as_design(design)
    pred = wb.predict(d, spectrum=True, warn=False, with_design=False).iloc[0]
    table = pd.DataFrame({"band_hz": NOMINAL_HZ,
                          "predicted_db": [pred[f"{c}_mean"] for c in BAND_COLUMNS],
                          "p05_db": [pred[f"{c}_p05"] for c in BAND_COLUMNS],
                          "p95_db": [pred[f"{c}_p95"] for c in BAND_COLUMNS]})
    summary = {"p_self_excited": float(pred["p_self_excited"]),
               "tone_freq_hz_predicted": float(pred["tone_freq_hz_mean"])}
    for t in LEVELS:
        summary[f"{t}_predicted"] = float(pred[f"{t}_mean"])
    summary["in_domain"] = bool(pred.get("in_domain", True))
    warning = _warning(pred, summary["in_domain"], simulate)
    if simulate:
        sim = wb.verify(d).iloc[0]
        table["simulated_db"] = [float(sim[c]) for c in BAND_COLUMNS]
        for t in LEVELS:
            summary[f"{t}_simulated"] = float(sim[t])
        summary["self_excited"] = bool(sim["self_excited"])
        summary["tone_freq_hz_simulated"] = float(sim["tone_freq_hz"])
        sim_db = table["simulated_db"].to_numpy(float)
        with np.errstate(invalid="ignore"):
            table["flag"] = np.where(sim_db > table["p95_db"].to_numpy(float), "above p95",
                                     np.where(sim_db < table["p05_db"].to_numpy(float),
                                              "below p05", ""))
        summary["bands_outside_interval"] = int((table["flag"] != "").sum())
    if warning:
        summary["warning"] = warning
        log.warning("spectrum of %s: %s", d, warning)
    folder = analysis_folder("spectrum", name, write)
    if folder is not None:
        table.to_csv(folder / "spectrum.csv", index=False)
        plot_spectrum(table, summary, folder / "plots" / "spectrum.png")
        lines = ["# Predicted 1/3-octave spectrum", ""]
        if warning:
            lines += [f"> **Warning:** {warning}", ""]
        lines += [f"Design: {d.describe()}", "",
                  *(f"- {k}: {v:.4g}" if isinstance(v, float) else f"- {k}: {v}"
                    for k, v in summary.items() if k != "warning"), "",
                  "## Band levels [dB]", "",
                  "Predicted mean and 5-95 % interval" + (", simulated (run from rest); "
                                                          "`flag`: the simulated level "
                                                          "outside the interval"
                                                          if simulate else "") + ".", "",
                  markdown_table(table, ".1f"), "",
                  "![spectrum](plots/spectrum.png)", ""]
        (folder / "report.md").write_text("\n".join(lines))
    return AnalysisResult("spectrum", summary, table, folder)


def _warning(pred, in_domain: bool, simulate: bool) -> str:
    """'' or why the prediction is not to be trusted: no prediction at all, or an
    extrapolation outside the trained space."""
    reason = str(pred.get("invalid_reason", "") or "")
    if not np.isfinite(pred["band_200_800_db_mean"]):
        return f"the model cannot predict this design ({reason or 'NaN predictions'})"
    if in_domain:
        return ""
    return (f"the surrogate extrapolates: the design lies outside the space it was trained on "
            f"({reason or 'in_domain is False'}); the predicted levels and intervals there are "
            "not backed by data" + ("; compare with the simulated levels" if simulate else
                                    "; run without --no-simulate to check them"))


def plot_spectrum(table: pd.DataFrame, summary: dict, path) -> None:
    """Band levels: predicted with their 5-95 % interval, and simulated.

    Parameters
    ----------
    table : pandas.DataFrame
        The spectrum's table: a row per band with ``predicted_db``, ``p05_db``, ``p95_db``
        (and ``simulated_db`` where the physics ran).
    summary : dict
        The spectrum's summary (``band_200_800_db_predicted``, ``oaspl_proxy_db_predicted``,
        ...).
    path : str or path
        The image file to write (PNG).
    """
    fig = Figure(figsize=(8, 4.2), layout="constrained")
    ax = fig.subplots()
    x = np.arange(len(table))
    mid = table["predicted_db"].to_numpy(float)
    err = np.vstack([mid - table["p05_db"].to_numpy(float),
                     table["p95_db"].to_numpy(float) - mid])
    ax.errorbar(x, mid, yerr=np.maximum(err, 0), fmt="o", ms=4, capsize=2,
                label=f"predicted (5-95 %): cockpit band {summary['band_200_800_db_predicted']:.1f}"
                      f", OASPL {summary['oaspl_proxy_db_predicted']:.1f} dB")
    if "simulated_db" in table:
        ax.plot(x, table["simulated_db"], "k_", ms=14, mew=2,
                label=f"simulated: cockpit band {summary['band_200_800_db_simulated']:.1f}, "
                      f"OASPL {summary['oaspl_proxy_db_simulated']:.1f} dB")
    cockpit = [i for i, f in enumerate(NOMINAL_HZ) if 200 <= f <= 800]
    ax.axvspan(cockpit[0] - 0.5, cockpit[-1] + 0.5, color="0.92", zorder=0,
               label="200-800 Hz bands")
    ax.set_xticks(x, [f"{f:g}" for f in NOMINAL_HZ], rotation=60)
    ax.set(xlabel="1/3-octave band [Hz]", ylabel="A-weighted p3 proxy level [dB]",
           title=f"1/3-octave spectrum (P(self-excited) {summary['p_self_excited']:.2f})")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=110)


__all__ = ["LEVELS", "spectrum", "plot_spectrum"]
