"""Outputs of a design search: $ARTIFACTS_DIR/search/<study>/ with result.json, report.md,
the trials, the verified rows and the plots."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from data_gen.store import write_json_atomic
from rom.artifacts import artifacts_dir
from rom.console import markdown_table
from studies.spec.verdict import requirement_verdicts

log = logging.getLogger(__name__)


def write_outputs(result, study, trials: pd.DataFrame, problem, rows: pd.DataFrame,
                  base_rows: pd.DataFrame) -> Path:
    """Write a search's files under $ARTIFACTS_DIR/search/<study>/: result.json, trials.csv,
    verified_rows.parquet, recommended.toml, drawing.csv and yield_samples.csv (with a
    drawing), report.md and the plots.

    Parameters
    ----------
    result : SearchResult
        The finished search.
    study : optuna.Study
        Its study (the parameter importances).
    trials : pandas.DataFrame
        The study's trials (`trials_frame`).
    problem : Problem
        The search problem.
    rows : pandas.DataFrame
        The physics rows of the verified candidates (with ``candidate``).
    base_rows : pandas.DataFrame
        The physics rows of the baseline designs.

    Returns
    -------
    pathlib.Path
        The folder.

    Examples
    --------
    >>> from studies.search.report import write_outputs
    >>> write_outputs(result, study, trials, problem, rows, base_rows)  # doctest: +SKIP
    PosixPath('.../artifacts/search/...')
    """
    sc = problem.sc
    folder = artifacts_dir() / "search" / result.study
    plots = folder / "plots"
    plots.mkdir(parents=True, exist_ok=True)
    out = result.to_dict()
    out["settings"] = {"search": sc.model_dump(), "spec": problem.limits.spec.model_dump(),
                       "installation": problem.installation_settings.model_dump()}
    out["timings"] = result.timings
    write_json_atomic(folder / "result.json", out)
    if len(trials):
        trials.to_csv(folder / "trials.csv", index=False)
        _history(trials, sc, plots / "history.png")
        _importances(study, plots / "importances.png")
    if result.candidates:
        _predicted_vs_verified(result.candidates, sc, plots / "predicted_vs_verified.png")
    if sc.multi_objective and len(trials):
        _pareto(trials, result.candidates, plots / "pareto.png")
    chosen = result.verified or (result.compromise or {}).get("verified")
    if len(rows):
        rows.to_parquet(folder / "verified_rows.parquet", index=False)
        if chosen is not None:
            best = rows[rows["candidate"] == _index_of(result)]
            _margin_map(best, sc, plots / "recommended_margin.png")
            _noise_over_envelope(best, base_rows, sc, plots / "noise_over_envelope.png")
    if result.recommended is not None:
        v = result.verified
        result.recommended.to_toml(
            folder / "recommended.toml",
            note=f"recommended by search {result.study} (trial {v['trial']}): verified worst "
                 f"OASPL {v['worst_oaspl_db']:.1f} dB, p_in {v['p_in_min_mpa']:.2f}-"
                 f"{v['p_in_max_mpa']:.2f} MPa over {sc.envelope.n} envelope points, verdict "
                 f"{requirement_verdicts(v)['verdict']}; the design fields at their drawing "
                 "resolution"
                 + (f", function yield {v['drawing_yield']:.3f}" if "drawing_yield" in v
                    else "") + "; "
                 + (f"worst over the installation ({problem.box.describe()}) "
                    f"{v['installation']['worst_db']:.1f} dB; " if v.get("installation")
                    and v["installation"].get("worst_db") is not None else "")
                 + "the installation values below are the base design's, the operating "
                 "point is set by the envelope")
    if result.drawing is not None:
        result.drawing_frame().to_csv(folder / "drawing.csv", index=False)
        result.drawing["table"].to_csv(folder / "yield_samples.csv", index=False)
    sheet = _datasheet(result, problem, folder)
    from studies.search.robust_report import installation_section

    sheet = installation_section(result, problem, plots) + sheet
    (folder / "report.md").write_text(_markdown(result, sc, problem, sheet))
    log.info("search outputs in %s", folder)
    return folder


def _chosen(result):
    """(label, Design, figures) of the recommendation, or of the best compromise."""
    from rom.design import Design

    if result.recommended is not None:
        return (f"recommended (trial {result.verified['trial']})", result.recommended,
                result.verified)
    if result.compromise is not None:
        c = result.compromise
        d = Design.from_dict({**(result.base or Design()).to_dict(), **c["design"]})
        return f"best compromise (trial {c['trial']})", d, c["verified"]
    return None


def _datasheet(result, problem, folder) -> list[str]:
    from studies.search.problem import baseline_designs
    from studies.spec import datasheet

    designs = dict(baseline_designs(problem.base))
    figures = dict(result.baselines)
    chosen = _chosen(result)
    if chosen is not None:
        designs[chosen[0]] = chosen[1]
        figures[chosen[0]] = chosen[2]
    return datasheet.draw(designs, figures, problem.limits, problem.sc.envelope, folder)


def _index_of(result) -> int:
    trial = (result.verified or result.compromise)["trial"]
    return next(i for i, c in enumerate(result.candidates) if c["trial"] == trial)


def _markdown(result, sc, problem, sheet: list[str]) -> str:
    lim = problem.limits
    base = ("" if result.base is None or not result.base.changes() else
            " Unsearched parameters from the base design: "
            + ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                        for k, v in result.base.changes().items()) + ".")
    kind = "grid points" if len(sc.parameters) <= sc.sweep_max_parameters else "trials"
    lines = [f"# Design search `{result.study}`", "", result.message, "",
             f"{result.n_trials} {kind} "
             f"on the surrogate over {list(sc.parameters)}; envelope {sc.envelope.n} points "
             f"(flow {list(sc.flow_lpm)} L/min x temperature {list(sc.fluid_temp_c)} degC x "
             f"ripple {list(sc.ripple_freq_hz)} Hz); objective: quantile "
             f"{sc.objective_quantile} of the noise over the envelope ({sc.objective}).{base}",
             "", f"The spec's reference (its relative limits): {lim.reference_label}"
             + (" (a retrofit is judged by its base design's own figures)"
                if lim.reference_label == "base" else "") + ".", "",
             f"Physics simulations: {result.physics_simulations}.", "",
             "## The spec (`[spec]`)", "", markdown_table(pd.DataFrame(result.spec)), "",
             "The static parts constrain the search (exact equilibrium); the opening transient "
             "and the absence of hard excitation are checked in the verification. "
             f"Self-excited points are counted{' and refused' if lim.spec.require_stable else ''}"
             "; their noise is in the objective.", ""]
    if result.recommended is not None:
        edges = result.on_bounds()
        rec = pd.DataFrame([{"parameter": k, "value": getattr(result.recommended, k),
                             "base / nominal": getattr(result.base, k) if result.base else "",
                             "searched range": "{:g}-{:g}".format(*result.bounds[k])
                             if k in result.bounds else "",
                             "on a bound": edges.get(k, "")} for k in sc.parameters])
        lines += ["## Recommended design (verified)", "", markdown_table(rec), "",
                  "Design file: [recommended.toml](recommended.toml) (`Design.from_toml`, or "
                  "pass it to `poppet check`).", ""]
        if result.drawing is not None:
            lines += _drawing_lines(result, sc)
        if edges:
            lines += [f"**{len(edges)} parameter(s) sit on a bound of the searched space** ("
                      + ", ".join(f"{k} {v}" for k, v in edges.items())
                      + "): the optimum may lie outside it. Widen `[space]` there (and "
                      "retrain) if the design allows.", ""]
    elif result.compromise is not None:
        lines += ["## Best compromise (verified, NOT in spec)", "",
                  *[f"- {f}" for f in result.compromise["verified"]["failures"]], ""]
    table = [{"design": name, **_fig_cells(f)} for name, f in result.baselines.items()]
    chosen = _chosen(result)
    if chosen is not None:
        table.append({"design": chosen[0], **_fig_cells(chosen[2])})
    lines += ["## Verified over the envelope", "", markdown_table(pd.DataFrame(table)), ""]
    lines += sheet
    if result.candidates:
        cand = [{"trial": c["trial"], "predicted objective dB": c["predicted"]["objective_db"],
                 "verified objective dB": c["verified"]["objective_db"],
                 "self-excited points": c["verified"]["self_excited_points"],
                 "hard-excited points": c["verified"].get("hard_excited_points"),
                 "p_in MPa": f"{c['verified']['p_in_min_mpa']:.2f}-"
                             f"{c['verified']['p_in_max_mpa']:.2f}",
                 "worst over installation dB":
                     (c["verified"].get("installation") or {}).get("worst_db"),
                 "hard-excited over installation":
                     (c["verified"].get("installation") or {}).get("hard_excited"),
                 "verdict": _fig_cells(c["verified"])["verdict"],
                 "fails": "; ".join(c["verified"]["failures"][:2])}
                for c in result.candidates]
        lines += ["## Candidates: predicted against verified", "",
                  markdown_table(pd.DataFrame(cand)), "",
                  "Over the installation: the physics' worst case found by the adversarial "
                  "search (corners, the surrogate's worst points, local refinement, random "
                  "installations with [tolerances] draws) over "
                  f"{problem.box.describe()} and the envelope's box.", "",
                  "![predicted vs verified](plots/predicted_vs_verified.png)", ""]
    lines += ["![history](plots/history.png) ![importances](plots/importances.png)", ""]
    if chosen is not None and result.candidates:
        lines += ["![margin over the envelope](plots/recommended_margin.png)",
                  "![noise over the envelope](plots/noise_over_envelope.png)", ""]
    if sc.multi_objective:
        lines += ["![Pareto front](plots/pareto.png)", ""]
    return "\n".join(lines)


def _fig_cells(f: dict) -> dict:
    from studies.spec.verdict import requirement_verdicts

    return {"verdict": requirement_verdicts(f)["verdict"],
            "worst OASPL dB": f["worst_oaspl_db"], "objective dB": f["objective_db"],
            "self-excited points": f["self_excited_points"],
            "hard-excited points": f.get("hard_excited_points"),
            "p_in MPa": f"{f['p_in_min_mpa']:.2f}-{f['p_in_max_mpa']:.2f}",
            "time-mean p_in MPa": _span(f.get("p_in_mean_min_mpa"), f.get("p_in_mean_max_mpa")),
            "pulsation MPa": f.get("pulsation_max_mpa"),
            "stroke reserve": f["stroke_reserve_rated"],
            "overshoot %": f.get("overshoot_pct"), "settling ms": f.get("settling_ms"),
            **{k: v for k, v in requirement_verdicts(f).items() if k != "verdict"}}


def _span(lo, hi) -> str:
    return "" if lo is None or hi is None else f"{lo:.2f}-{hi:.2f}"


def _drawing_lines(result, sc) -> list[str]:
    """The drawing: values at their resolution with their tolerances, and its function
    yield from the physics."""
    from studies.drawing import yield_text

    d = result.drawing
    tried = "; ".join(f"trial {t['trial']}: {t['yield']:.3f}" for t in d["tried"])
    return ["## Drawing", "", f"Trial {d['trial']} at its manufacturing resolution "
            f"([tolerances] resolution), verified with the physics: "
            f"{'in spec' if result.verified['feasible'] else 'NOT in spec'}; "
            f"{yield_text(d['yield'])} against min_yield {sc.min_yield:g} "
            f"({'reached' if d['reached'] else 'NOT reached'}). A draw passes when, built "
            "within the tolerances, it holds the regulation band, the stroke reserve and the "
            "cracking pressure over the installation and the opening transient (drawings "
            f"tried: {tried}).", "", markdown_table(result.drawing_frame()), "",
            "Files: [drawing.csv](drawing.csv), the draws [yield_samples.csv]"
            "(yield_samples.csv).", ""]


def _history(trials: pd.DataFrame, sc, path: Path) -> None:
    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    feas = trials["feasible"].to_numpy(bool)
    obj = trials["objective_db"].to_numpy(float)
    ax.scatter(trials["trial"][~feas], obj[~feas], s=8, c="0.7", label="infeasible")
    ax.scatter(trials["trial"][feas], obj[feas], s=10, c="C0", label="feasible")
    best = np.minimum.accumulate(np.where(feas, obj, np.inf))
    ax.step(trials["trial"], np.where(np.isfinite(best), best, np.nan), "C3", where="post",
            label="best feasible")
    ax.set(xlabel="trial", ylabel="predicted objective [dB(A)]", title="optimization history",
           ylim=(np.nanmin(obj) - 2, min(np.nanmax(obj), 130) + 2))
    ax.legend()
    fig.savefig(path, dpi=110)


def _importances(study, path: Path) -> None:
    import warnings

    import optuna

    try:
        with warnings.catch_warnings():  # PED-ANOVA's note that low target values are sought
            warnings.simplefilter("ignore", UserWarning)
            imp = optuna.importance.get_param_importances(study, target=lambda t: t.values[0])
    except (ValueError, RuntimeError, ZeroDivisionError) as exc:
        log.warning("parameter importances unavailable: %s", exc)
        return
    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    names = list(imp)[::-1]
    ax.barh(names, [imp[n] for n in names])
    ax.set(xlabel="importance (objective)", title="parameter importances")
    fig.savefig(path, dpi=110)


def _predicted_vs_verified(cands: list[dict], sc, path: Path) -> None:
    fig = Figure(figsize=(10, 4.2), layout="constrained")
    a, b = fig.subplots(1, 2)
    for c in cands:
        v = c["verified"]
        if v["objective_db"] is None:
            continue
        col = "C2" if v["feasible"] else "C3"
        a.scatter(c["predicted"]["objective_db"], v["objective_db"], c=col)
        b.scatter(c["predicted"]["min_margin"], v["min_margin"], c=col)
    for ax, label in ((a, "objective [dB(A)]"), (b, "min margin over envelope")):
        lo, hi = ax.get_xlim()
        ax.plot([lo, hi], [lo, hi], "k--", lw=1)
        ax.set(xlabel=f"predicted {label}", ylabel=f"verified {label}")
    b.axhline(0.0, color="r", lw=0.8)
    a.set_title("green: verified feasible, red: not")
    fig.savefig(path, dpi=110)


def _pareto(trials: pd.DataFrame, cands: list[dict], path: Path) -> None:
    fig = Figure(figsize=(7, 4.5), layout="constrained")
    ax = fig.subplots()
    feas = trials["feasible"].to_numpy(bool)
    ax.scatter(trials["p_in_spread_mpa"][feas], trials["objective_db"][feas], s=8, c="C0",
               label="feasible trials")
    f = trials[feas].sort_values("p_in_spread_mpa")
    front = f[f["objective_db"] <= f["objective_db"].cummin()]
    ax.step(front["p_in_spread_mpa"], front["objective_db"], "C3", where="post",
            label="Pareto front (predicted)")
    ax.set(xlabel="regulation spread: p_in max - min over the envelope [MPa]",
           ylabel="predicted objective [dB(A)]")
    ax.legend()
    fig.savefig(path, dpi=110)


def _margin_map(rows: pd.DataFrame, sc, path: Path) -> None:
    """Verified margin of the recommended design over flow, one line per temperature
    (worst over ripple frequency: the margin does not depend on it)."""
    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    for t in sc.fluid_temp_c:
        sub = rows[rows["fluid_temp_c"] == t].groupby("flow_lpm")["stability_margin"].min()
        ax.plot(sub.index, sub.to_numpy(), "o-", label=f"{t:g} degC")
    ax.axhline(0.0, color="r", ls="--", lw=1, label="stability boundary")
    ax.set(xlabel="flow [L/min]", ylabel="stability margin (verified)",
           title="recommended design over the envelope")
    ax.legend()
    fig.savefig(path, dpi=110)


def _noise_over_envelope(best: pd.DataFrame, base_rows: pd.DataFrame, sc, path: Path) -> None:
    """Verified worst-attractor OASPL proxy over flow, recommendation against the two
    baselines: one panel per temperature, the worst over ripple frequency; open markers where
    the valve is self- or hard-excited."""
    designs = [("recommended", best, "C2")]
    if len(base_rows):
        designs += [("nominal 1.8 mm", base_rows[base_rows["candidate"] == 0], "C0"),
                    ("baseline 2.5 mm", base_rows[base_rows["candidate"] == 1], "C3")]
    temps = list(sc.fluid_temp_c)
    fig = Figure(figsize=(4.2 * len(temps), 3.8), layout="constrained")
    axes = fig.subplots(1, len(temps), sharey=True, squeeze=False)[0]
    for ax, t in zip(axes, temps):
        for name, rows, color in designs:
            sub = rows[rows["fluid_temp_c"] == t]
            excited = (sub["self_excited"].fillna(True).astype(bool)
                       | sub["hard_excited"].fillna(True).astype(bool))
            g = sub.assign(excited=excited).groupby("flow_lpm")
            level = g["oaspl_worst_db"].max()
            bad = g["excited"].any()
            ax.plot(level.index, level.to_numpy(), "-", color=color, label=name)
            ax.plot(level.index[~bad], level[~bad], "o", color=color)
            ax.plot(level.index[bad], level[bad], "o", mfc="none", color=color)
        ax.set(xlabel="flow [L/min]", title=f"{t:g} degC")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("worst OASPL proxy, both attractors [dB(A)]")
    axes[-1].plot([], [], "ko", mfc="none", label="self- or hard-excited")
    axes[-1].legend(fontsize=8)
    fig.suptitle("verified noise over the envelope (worst over ripple frequency)", fontsize=10)
    fig.savefig(path, dpi=110)


__all__ = ["write_outputs"]
