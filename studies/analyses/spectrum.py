"""`spectrum`: the predicted 1/3-octave spectrum of one design (the spectrum model of the
champion, 5-95 % intervals) against the simulated one (the physics, run from rest), with the
cockpit band and the OASPL of both; a table and a plot."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from rom.physics.bands import BAND_COLUMNS, NOMINAL_HZ
from studies.analyses.common import AnalysisResult, analysis_folder, as_design

LEVELS = ("band_200_800_db", "oaspl_proxy_db")


def spectrum(wb, design, simulate: bool = True, name: str | None = None,
             write: bool = True) -> AnalysisResult:
    """Predicted (and, with `simulate`, simulated) band levels of `design` (a Design or a
    dict of overrides); summary: the cockpit band and OASPL, predicted and simulated."""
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
    sim = None
    if simulate:
        sim = wb.verify(d).iloc[0]
        table["simulated_db"] = [float(sim[c]) for c in BAND_COLUMNS]
        for t in LEVELS:
            summary[f"{t}_simulated"] = float(sim[t])
        summary["self_excited"] = bool(sim["self_excited"])
        summary["tone_freq_hz_simulated"] = float(sim["tone_freq_hz"])
    folder = analysis_folder("spectrum", name, write)
    if folder is not None:
        table.to_csv(folder / "spectrum.csv", index=False)
        plot_spectrum(table, summary, folder / "plots" / "spectrum.png")
        lines = ["# Predicted 1/3-octave spectrum", "", f"Design: {d.describe()}", "",
                 *(f"- {k}: {v:.4g}" if isinstance(v, float) else f"- {k}: {v}"
                   for k, v in summary.items()), "",
                 "![spectrum](plots/spectrum.png)", ""]
        (folder / "report.md").write_text("\n".join(lines))
    return AnalysisResult("spectrum", summary, table, folder)


def plot_spectrum(table: pd.DataFrame, summary: dict, path) -> None:
    """Band levels: predicted with their 5-95 % interval, and simulated."""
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
