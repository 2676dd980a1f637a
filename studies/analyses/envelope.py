"""`check` and `compare`: designs through the physics at every envelope point; a verdict per
design (minimum margin, self- and hard-excited points, worst noise, inlet pressure at rated
flow), plots of margin and noise over the envelope and, for a comparison, the p3 spectra of
each design at its worst point."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from rom.console import markdown_table
from rom.design import Design
from rom.evaluation import evaluate
from studies.analyses.common import (
    AnalysisError,
    AnalysisResult,
    analysis_folder,
    as_design,
    at_envelope,
    design_label,
    envelope_of,
    settings,
    write_report,
)

RATED_FLOW_LPM = 7.0
POINT_COLUMNS = ["design", "flow_lpm", "fluid_temp_c", "ripple_freq_hz", "stability_margin",
                 "freq_hz", "self_excited", "hard_excited", "oaspl_worst_db", "band_worst_db",
                 "x_pp_mm", "p_in_mpa", "status"]


def _verdicts(rows: pd.DataFrame, designs: list[Design], labels: list[str], limit_db: float,
              m_min: float) -> pd.DataFrame:
    rated = evaluate([d.replace(flow_lpm=RATED_FLOW_LPM) for d in designs], simulate=False)
    out = []
    for i, label in enumerate(labels):
        r = rows[rows["design_index"] == i]
        ok = r["status"].eq("ok")
        worst = r.loc[r["oaspl_worst_db"].idxmax()] if ok.any() else None
        se = int(r["self_excited"].fillna(True).astype(bool).sum())
        he = int(r["hard_excited"].fillna(False).astype(bool).sum())
        m = float(r["stability_margin"].min())
        noise = float(r["oaspl_worst_db"].max())
        passed = bool(ok.all() and m > m_min and se == 0 and he == 0 and noise <= limit_db)
        out.append({"design": label, "verdict": "PASS" if passed else "FAIL",
                    "min_margin": m, "self_excited_points": se, "hard_excited_points": he,
                    "worst_oaspl_db": noise,
                    "worst_point": ("" if worst is None else
                                    f"{worst['flow_lpm']:g} L/min, {worst['fluid_temp_c']:g} "
                                    f"degC, {worst['ripple_freq_hz']:g} Hz"),
                    "p_in_rated_mpa": float(rated["p_in_mpa"].iloc[i]),
                    "failed_points": int((~ok).sum()), "points": len(r)})
    return pd.DataFrame(out)


def _run(designs_in, envelope, labels, name, kind, write, **evaluate_options):
    if not isinstance(designs_in, (list, tuple)) or not designs_in:
        raise AnalysisError(f"{kind}: give at least one design (a Design, a dict or a design "
                            "file)")
    designs = [as_design(d, f"{kind} design {i}") for i, d in enumerate(designs_in)]
    labels = list(labels) if labels else [design_label(v, d)
                                          for v, d in zip(designs_in, designs)]
    if len(labels) != len(designs):
        raise AnalysisError(f"labels: {len(labels)} for {len(designs)} designs")
    if len(set(labels)) != len(labels):
        labels = [f"{i}: {lab}" for i, lab in enumerate(labels)]
    env = envelope_of(envelope)
    s = settings()
    frame = at_envelope(designs, env)
    rows = evaluate(frame.drop(columns="design_index"), **evaluate_options)
    rows["design_index"] = frame["design_index"].to_numpy()
    rows["design"] = [labels[i] for i in rows["design_index"]]
    verdicts = _verdicts(rows, designs, labels, s.noise_limit_db, s.m_min)
    folder = analysis_folder(kind, name, write)
    if folder is not None:
        rows[POINT_COLUMNS].to_csv(folder / "points.csv", index=False)
        verdicts.to_csv(folder / "verdicts.csv", index=False)
        for d, lab in zip(designs, labels):
            if len(designs) > 1:
                d.to_toml(folder / f"design-{labels.index(lab)}.toml", note=lab)
            else:
                d.to_toml(folder / "design.toml", note=lab)
        plot_envelope(rows, env, folder / "plots" / "envelope.png", s.noise_limit_db, s.m_min)
    return designs, labels, env, rows, verdicts, folder, s


def check(design, envelope=None, name: str | None = None, write: bool = True,
          **evaluate_options) -> AnalysisResult:
    """The physics of one design at every envelope point (default: the search envelope): the
    table per point, a verdict and the plot of margin and noise over the envelope."""
    designs, labels, env, rows, verdicts, folder, s = _run(
        [design], envelope, None, name, "check", write, **evaluate_options)
    v = verdicts.iloc[0].to_dict()
    lines = [f"# Envelope check: {labels[0]}", "", _criteria(env, s), "",
             f"**Verdict: {v['verdict']}**", "", markdown_table(verdicts.drop(columns="design")),
             "", "## Every envelope point", "", markdown_table(rows[POINT_COLUMNS[1:]]), "",
             "![margin and noise over the envelope](plots/envelope.png)", "",
             "Design file: [design.toml](design.toml)."]
    write_report(folder, lines)
    return AnalysisResult("check", v, rows[POINT_COLUMNS], folder)


def compare(designs, envelope=None, labels=None, name: str | None = None, write: bool = True,
            **evaluate_options) -> AnalysisResult:
    """Several designs side by side over the envelope, and their p3 spectra at each one's
    worst point on one plot."""
    designs, labels, env, rows, verdicts, folder, s = _run(
        designs, envelope, labels, name, "compare", write, **evaluate_options)
    if folder is not None:
        plot_spectra(designs, labels, rows, folder / "plots" / "spectra.png")
    lines = [f"# Comparison over the envelope: {', '.join(labels)}", "", _criteria(env, s), "",
             markdown_table(verdicts), "",
             "![margin and noise over the envelope](plots/envelope.png)", "",
             "![p3 spectra at each design's worst point](plots/spectra.png)", "",
             "Per-point figures: points.csv; design files: design-<i>.toml."]
    write_report(folder, lines)
    return AnalysisResult("compare", {"designs": labels,
                                      "best": verdicts.sort_values("worst_oaspl_db")
                                      ["design"].iloc[0]},
                          verdicts, folder, {"points": rows[POINT_COLUMNS]})


def _criteria(env, s) -> str:
    return (f"Physics (fast simulator, both attractors) at {env.n} envelope points: flow "
            f"{list(env.flow_lpm)} L/min x temperature {list(env.fluid_temp_c)} degC x ripple "
            f"{list(env.ripple_freq_hz)} Hz. PASS = every point ok, margin > {s.m_min:g}, "
            f"neither self- nor hard-excited, worst OASPL proxy <= {s.noise_limit_db:g} dB "
            f"([analyses] of the config). Inlet pressure at {RATED_FLOW_LPM:g} L/min.")


def plot_envelope(rows: pd.DataFrame, env, path, limit_db: float, m_min: float) -> None:
    """Margin (top) and worst noise (bottom) over flow, a panel per temperature (worst over
    ripple frequency), a line per design; open markers: self- or hard-excited."""
    temps = list(env.fluid_temp_c)
    fig = Figure(figsize=(4.2 * len(temps), 6.5), layout="constrained")
    axes = fig.subplots(2, len(temps), sharey="row", squeeze=False)
    for j, t in enumerate(temps):
        for k, (label, r) in enumerate(rows[rows["fluid_temp_c"] == t].groupby(
                "design", sort=False)):
            excited = (r["self_excited"].fillna(True).astype(bool)
                       | r["hard_excited"].fillna(False).astype(bool))
            g = r.assign(excited=excited).groupby("flow_lpm")
            margin = g["stability_margin"].min()
            noise = g["oaspl_worst_db"].max()
            bad = g["excited"].any()
            for ax, y in ((axes[0, j], margin), (axes[1, j], noise)):
                ax.plot(y.index, y.to_numpy(), "-", color=f"C{k}", label=label)
                ax.plot(y.index[~bad], y[~bad], "o", color=f"C{k}")
                ax.plot(y.index[bad], y[bad], "o", mfc="none", color=f"C{k}")
        axes[0, j].axhline(m_min, color="k", lw=0.8)
        axes[1, j].axhline(limit_db, color="r", ls="--", lw=0.8, label=f"limit {limit_db:g} dB")
        axes[0, j].set_title(f"{t:g} degC")
        axes[1, j].set_xlabel("flow [L/min]")
        for ax in axes[:, j]:
            ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("stability margin (min over ripple)")
    axes[1, 0].set_ylabel("worst OASPL proxy [dB(A)]")
    axes[1, -1].plot([], [], "ko", mfc="none", label="self- or hard-excited")
    axes[1, -1].legend(fontsize=7)
    fig.savefig(path, dpi=110)


def plot_spectra(designs, labels, rows, path) -> None:
    """A-weighted p3 PSD of each design at its worst envelope point (run from rest, the
    window of the metrics)."""
    from rom.physics.acoustics import a_weighting_db, psd
    from rom.simulate import simulate

    fig = Figure(figsize=(7.5, 4.5), layout="constrained")
    ax = fig.subplots()
    for i, (d, label) in enumerate(zip(designs, labels)):
        r = rows[rows["design_index"] == i]
        if not r["status"].eq("ok").any():
            continue
        w = r.loc[r["oaspl_worst_db"].idxmax()]
        tr = simulate(d.replace(flow_lpm=float(w["flow_lpm"]),
                                fluid_temp_c=float(w["fluid_temp_c"]),
                                ripple_freq_hz=float(w["ripple_freq_hz"])), t_end_s=0.2)
        window = tr.t >= tr.t[-1] / 2
        f, pxx = psd(tr.states[window, 4], 1.0 / (tr.t[1] - tr.t[0]))
        sel = (f >= 20) & (f <= 10_000)
        with np.errstate(divide="ignore"):
            level = 10 * np.log10(pxx[sel] / 20e-6**2) + a_weighting_db(f[sel])
        ax.semilogx(f[sel], level, lw=0.9,
                    label=f"{label} at {w['flow_lpm']:g} L/min, {w['fluid_temp_c']:g} degC")
    ax.axvspan(178, 891, color="0.92", zorder=0, label="200-800 Hz bands")
    ax.set(xlabel="frequency [Hz]", ylabel="A-weighted PSD of p3 [dB re (20 uPa)^2/Hz]",
           title="p3 spectra at each design's worst envelope point (run from rest)")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    fig.savefig(path, dpi=110)
