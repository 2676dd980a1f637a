"""`check` and `compare`: designs through the physics at every envelope point, judged against
the functional spec ([spec]: regulation, stroke reserve, cracking pressure, opening
transient, no hard excitation, the noise limit); a verdict per design whose FAIL names each
requirement, point and value; the datasheet (p-Q characteristic, opening transient); margin
and noise over the envelope and, for a comparison, the p3 spectra at each worst point."""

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
    envelope_of,
    labelled_designs,
    spec_limits,
    write_report,
)
from studies.common import design_rows, points_columns
from studies.spec.verdict import requirement_verdicts, verdicts

POINT_COLUMNS = ["design", "flow_lpm", "fluid_temp_c", "ripple_freq_hz", "stability_margin",
                 "margin_mode", "freq_hz", "self_excited", "hard_excited", "oaspl_worst_db",
                 "band_worst_db", "x_pp_mm", "p_in_mpa", "p_in_mean_mpa", "p_in_pp_mpa",
                 "released_p_in_mean_mpa", "released_p_in_pp_mpa", "impacts",
                 "released_impacts", "stroke_reserve", "status"]
VERDICT_COLUMNS = ["design", "verdict", "failures", "worst_oaspl_db", "worst_point",
                   "self_excited_points", "hard_excited_points", "on_stop_points",
                   "min_valve_margin", "p_in_min_mpa", "p_in_max_mpa", "p_in_rated_mpa",
                   "p_in_mean_min_mpa", "p_in_mean_max_mpa", "pulsation_max_mpa",
                   "impacts_max", "stroke_reserve_rated", "cracking_pressure_mpa",
                   "override_mpa",
                   "overshoot_pct", "settling_ms", "failed_points", "points"]


def _verdicts(rows: pd.DataFrame, designs: list[Design], labels: list[str], env,
              limits, method: str = "fast") -> tuple[pd.DataFrame, list[dict]]:
    figures = verdicts(design_rows(designs), rows.rename(columns={"design_index":
                                                                  "candidate"}), env, limits,
                       method=method)
    out = []
    for label, f in zip(labels, figures):
        out.append({"design": label,
                    **{k: f.get(k) for k in VERDICT_COLUMNS[3:]},
                    "verdict": requirement_verdicts(f)["verdict"],
                    "failures": "; ".join(f["failures"])})
    return pd.DataFrame(out).reindex(columns=VERDICT_COLUMNS), figures


def _run(designs_in, envelope, labels, name, kind, write, cfg=None, **evaluate_options):
    designs, labels = labelled_designs(designs_in, labels, kind)
    env = envelope_of(envelope, cfg)
    limits = spec_limits(env, cfg, **evaluate_options)
    cols, index = points_columns(designs, env.points())  # validated once
    rows = evaluate(cols, **evaluate_options)
    rows["design_index"] = index
    rows["design"] = [labels[i] for i in rows["design_index"]]
    table, figures = _verdicts(rows, designs, labels, env, limits,
                               evaluate_options.get("method", "fast"))
    folder = analysis_folder(kind, name, write)
    sheet = []
    if folder is not None:
        rows[POINT_COLUMNS].to_csv(folder / "points.csv", index=False)
        table.to_csv(folder / "verdicts.csv", index=False)
        for d, lab in zip(designs, labels):
            if len(designs) > 1:
                d.to_toml(folder / f"design-{labels.index(lab)}.toml", note=lab)
            else:
                d.to_toml(folder / "design.toml", note=lab)
        plot_envelope(rows, env, folder / "plots" / "envelope.png", limits.noise_limit_db)
        from studies.spec import datasheet

        sheet_designs, sheet_figs = dict(zip(labels, designs)), dict(zip(labels, figures))
        if limits.reference not in designs:
            sheet_designs = {limits.reference_label: limits.reference, **sheet_designs}
        sheet = datasheet.draw(sheet_designs, sheet_figs, limits, env, folder)
    return designs, labels, env, rows, table, folder, limits, sheet


def check(design, envelope=None, name: str | None = None, write: bool = True, cfg=None,
          posterior=None, posterior_draws: int = 50, **evaluate_options) -> AnalysisResult:
    """The physics of one design at every envelope point, against the spec.

    The full model runs at each operating point of the envelope (flow, temperature, ripple and
    the installation's fields); the spec ([spec] of the config) judges every point and the
    datasheet (p-Q characteristic, cracking pressure, opening transient) of the design.

    Parameters
    ----------
    design : Design, dict or path
        A Design, a dict of overrides of the nominal, or a design file (.toml).
    envelope : Envelope or dict, optional
        The operating points: an Envelope, or ``{"flow_lpm": [...], ...}`` with the missing
        fields from the config's search envelope (the default).
    name : str, optional
        The report's folder name under ``$ARTIFACTS_DIR/analyses/``; default
        ``check-<local time>``.
    write : bool
        Write the report (report.md, plots/, design.toml); False computes only.
    cfg : Config, optional
        A loaded config for [spec] and [search]; default the embedded one.
    posterior : path or CalibrationResult, optional
        A calibration's samples: the verdict is also judged over `posterior_draws` plausible
        valves, and its probability added to the summary (``p_pass``, ``p_pass_ci95``, ...).
    posterior_draws : int
        Draws of the posterior, 2 to 10000.
    **evaluate_options
        Passed to `rom.evaluate` (``method="reference"`` for LSODA, ``t_end_s``, ...).

    Returns
    -------
    AnalysisResult
        ``summary``: the verdict (``"PASS"`` or ``"FAIL"``), ``failures`` (each failed
        requirement in words), the worst noise and its point, the inlet-pressure range, the
        stroke reserve, the cracking pressure and the opening transient's figures; ``table``:
        one row per envelope point (margin, regime, noise, p_in, stroke reserve, status).

    Raises
    ------
    AnalysisError
        A bad argument (named, with its valid range).
    InvalidDesignError
        A design value outside its valid range.

    Examples
    --------
    >>> from studies.analyses import check
    >>> r = check({"seat_diameter_mm": 5.0}, envelope={"flow_lpm": [7.0],
    ...           "fluid_temp_c": [40.0]}, write=False)
    >>> r.summary["verdict"] in ("PASS", "FAIL"), len(r.table)  # a row per ripple frequency
    (True, 3)
    """
    designs, labels, env, rows, table, folder, limits, sheet = _run(
        [design], envelope, None, name, "check", write, cfg, **evaluate_options)
    v = table.iloc[0].to_dict()
    post = []
    if posterior is not None:
        from studies.analyses.posterior import draws, posterior_verdicts

        if not isinstance(posterior_draws, int) or isinstance(posterior_draws, bool) \
                or not 2 <= posterior_draws <= 10_000:
            raise AnalysisError(f"posterior_draws={posterior_draws!r} must be an integer in "
                                "[2, 10000]")
        pv = posterior_verdicts(draws(posterior, designs[0], posterior_draws), env, limits,
                                **evaluate_options)
        v.update(pv["summary"])
        if folder is not None:
            pv["table"].to_csv(folder / "posterior_draws.csv", index=False)
        s = pv["summary"]
        post = ["## Under the calibration's uncertainty", "",
                f"{s['posterior_draws']} posterior draws of the calibrated coefficients, each "
                f"through the physics: **P(pass) = {s['p_pass']:.2f}** (95 % "
                f"{s['p_pass_ci95'][0]:.2f}-{s['p_pass_ci95'][1]:.2f}); P(in spec) "
                f"{s['p_in_spec']:.2f}, P(quiet) {s['p_quiet']:.2f}, P(never hard-excited) "
                f"{s['p_no_hard_excitation']:.2f}; worst noise 5/50/95 %: "
                + ", ".join(f"{x:.1f}" for x in s["worst_oaspl_db_p05_p50_p95"])
                + " dB. Per draw: posterior_draws.csv.", ""]
    lines = [f"# Envelope check: {labels[0]}", "", _criteria(env, limits), "", *post,
             f"**Verdict: {v['verdict']}**" + (f": {v['failures']}" if v["failures"] else ""),
             "", markdown_table(table.drop(columns=["design", "failures"])), "", *sheet,
             "## Every envelope point", "", markdown_table(rows[POINT_COLUMNS[1:]]), "",
             "![margin and noise over the envelope](plots/envelope.png)", "",
             "Design file: [design.toml](design.toml)."]
    write_report(folder, lines)
    return AnalysisResult("check", v, rows[POINT_COLUMNS], folder)


def compare(designs, envelope=None, labels=None, name: str | None = None, write: bool = True,
            cfg=None, **evaluate_options) -> AnalysisResult:
    """Several designs side by side over the envelope, against the spec.

    Each design runs through `check`'s physics at every envelope point; the report adds their
    datasheets and their p3 spectra at each one's worst point on one plot.

    Parameters
    ----------
    designs : list of Design, dict or path
        Two or more designs (a Design, a dict of overrides of the nominal, a design file).
    envelope : Envelope or dict, optional
        As `check`: default the config's search envelope.
    labels : list of str, optional
        A label per design for the tables and plots; default each one's changes from the
        nominal.
    name : str, optional
        The report's folder under ``$ARTIFACTS_DIR/analyses/``; default
        ``compare-<local time>``.
    write : bool
        Write the report; False computes only.
    cfg : Config, optional
        A loaded config for [spec] and [search]; default the embedded one.
    **evaluate_options
        Passed to `rom.evaluate`.

    Returns
    -------
    AnalysisResult
        ``table``: one row per design with `check`'s summary (verdict, failures, worst noise,
        p_in range, ...); ``summary``: the ``designs`` and the ``best`` (the quietest that
        passes, else the quietest).

    Raises
    ------
    AnalysisError
        A bad argument (named, with its valid range), or labels that do not match the designs.

    Examples
    --------
    >>> from studies.analyses import compare
    >>> r = compare([{}, {"seat_diameter_mm": 5.5}], envelope={"flow_lpm": [7.0],
    ...             "fluid_temp_c": [40.0]}, write=False)
    >>> len(r.table)
    2
    """
    designs, labels, env, rows, table, folder, limits, sheet = _run(
        designs, envelope, labels, name, "compare", write, cfg, **evaluate_options)
    if folder is not None:
        plot_spectra(designs, labels, rows, folder / "plots" / "spectra.png")
    lines = [f"# Comparison over the envelope: {', '.join(labels)}", "",
             _criteria(env, limits), "", markdown_table(table), "", *sheet,
             "![margin and noise over the envelope](plots/envelope.png)", "",
             "![p3 spectra at each design's worst point](plots/spectra.png)", "",
             "Per-point figures: points.csv; design files: design-<i>.toml."]
    write_report(folder, lines)
    best = table[table["verdict"] == "PASS"]
    best = (best if len(best) else table).sort_values("worst_oaspl_db")["design"].iloc[0]
    return AnalysisResult("compare", {"designs": labels, "best": best}, table, folder,
                          {"points": rows[POINT_COLUMNS]})


def _criteria(env, limits) -> str:
    req = "; ".join(f"{r['requirement']}: {r['limit']}" for r in limits.rows())
    return (f"Physics (fast simulator, both attractors) at {env.n} envelope points: "
            f"{env.describe()}. PASS = every point simulated and every requirement of "
            f"[spec] held ({req}). Self-excited points are counted"
            + (" and refused." if limits.spec.require_stable else
               "; they fail through the noise limit, and through regulation while running, "
               "the inlet pulsation and the impacts (time-mean and peak-to-peak p_in of both "
               "attractors).")
            + f" Relative limits are taken on {limits.reference_label}.")


def plot_envelope(rows: pd.DataFrame, env, path, limit_db: float) -> None:
    """Margin (top) and worst noise (bottom) over flow, a panel per temperature (worst over
    ripple frequency), a line per design; open markers: self- or hard-excited.

    Parameters
    ----------
    rows : pandas.DataFrame
        The physics rows of every design at every envelope point, with ``design`` (label).
    env : Envelope
        The envelope (a panel per temperature).
    path : str or path
        The image file to write (PNG).
    limit_db : float
        The noise limit drawn, dB (NaN: none).
    """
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
        axes[0, j].axhline(0.0, color="k", lw=0.8)
        if np.isfinite(limit_db):
            axes[1, j].axhline(limit_db, color="r", ls="--", lw=0.8,
                               label=f"limit {limit_db:.1f} dB")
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
    window of the metrics).

    Parameters
    ----------
    designs : list of Design
        The designs (each simulated again, 0.2 s, at its worst point).
    labels : list of str
        Their labels.
    rows : pandas.DataFrame
        Their physics rows at every envelope point, with ``design_index``.
    path : str or path
        The image file to write (PNG).
    """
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


__all__ = ["POINT_COLUMNS", "VERDICT_COLUMNS", "check", "compare", "plot_envelope", "plot_spectra"]
