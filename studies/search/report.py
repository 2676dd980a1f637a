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

log = logging.getLogger(__name__)


def write_outputs(result, study, trials: pd.DataFrame, sc, rows: pd.DataFrame,
                  base_rows: pd.DataFrame) -> Path:
    folder = artifacts_dir() / "search" / result.study
    plots = folder / "plots"
    plots.mkdir(parents=True, exist_ok=True)
    out = result.to_dict()
    out["settings"] = {k: (list(v) if isinstance(v, tuple) else v)
                       for k, v in sc.__dict__.items()}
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
    if len(rows):
        rows.to_parquet(folder / "verified_rows.parquet", index=False)
        if result.verified is not None:
            best = rows[rows["candidate"] == _index_of(result)]
            _margin_map(best, sc, plots / "recommended_margin.png")
            _noise_over_envelope(best, base_rows, sc, plots / "noise_over_envelope.png")
    if result.recommended is not None:
        v = result.verified
        result.recommended.to_toml(
            folder / "recommended.toml",
            note=f"recommended by search {result.study} (trial {v['trial']}): verified worst "
                 f"OASPL {v['worst_oaspl_db']:.1f} dB, min margin {v['min_margin']:+.4f} over "
                 f"{sc.envelope.n} envelope points; operating point set by the envelope")
    (folder / "report.md").write_text(_markdown(result, sc))
    log.info("search outputs in %s", folder)
    return folder


def _index_of(result) -> int:
    return next(i for i, c in enumerate(result.candidates)
                if c["trial"] == result.verified["trial"])


def _markdown(result, sc) -> str:
    lines = [f"# Design search `{result.study}`", "", result.message, "",
             f"{result.n_trials} trials on the surrogate; envelope {sc.envelope.n} points "
             f"(flow {list(sc.flow_lpm)} L/min x temperature {list(sc.fluid_temp_c)} degC x "
             f"ripple {list(sc.ripple_freq_hz)} Hz); objective: quantile "
             f"{sc.objective_quantile} of the OASPL proxy over the envelope; constraint: "
             f"margin >= {sc.m_min} at every point ({sc.margin_source}"
             + (f", mean - {sc.k_std} std" if sc.margin_source == "surrogate" else "") + ").",
             "", f"Physics simulations: {result.physics_simulations}.", ""]
    if result.recommended is not None:
        edges = result.on_bounds()
        rec = pd.DataFrame([{"parameter": k, "value": getattr(result.recommended, k),
                             "searched range": "{:g}-{:g}".format(*result.bounds[k])
                             if k in result.bounds else "",
                             "on a bound": edges.get(k, "")} for k in sc.parameters])
        lines += ["## Recommended design (verified)", "", markdown_table(rec), "",
                  "Design file: [recommended.toml](recommended.toml) (`Design.from_toml`, or "
                  "pass it to `poppet check`).", ""]
        if edges:
            lines += [f"**{len(edges)} parameter(s) sit on a bound of the searched space** ("
                      + ", ".join(f"{k} {v}" for k, v in edges.items())
                      + "): the optimum may lie outside it. Widen `[space]` there (and "
                      "retrain) if the design allows.", ""]
    table = []
    for name, f in result.baselines.items():
        table.append({"design": name, **_fig_cells(f)})
    if result.verified is not None:
        table.append({"design": f"recommended (trial {result.verified['trial']})",
                      **_fig_cells(result.verified)})
    lines += ["## Verified over the envelope", "", markdown_table(pd.DataFrame(table)), ""]
    if result.candidates:
        cand = [{"trial": c["trial"], "predicted objective dB": c["predicted"]["objective_db"],
                 "verified objective dB": c["verified"]["objective_db"],
                 "predicted min margin": c["predicted"]["min_margin"],
                 "verified min margin": c["verified"]["min_margin"],
                 "self-excited points": c["verified"]["self_excited_points"],
                 "hard-excited points": c["verified"].get("hard_excited_points"),
                 "feasible": c["verified"]["feasible"],
                 **({"predicted yield": c["verified"].get("predicted_yield")}
                    if sc.min_yield > 0 else {})} for c in result.candidates]
        lines += ["## Candidates: predicted against verified", "",
                  markdown_table(pd.DataFrame(cand)), "",
                  "![predicted vs verified](plots/predicted_vs_verified.png)", ""]
    lines += ["![history](plots/history.png) ![importances](plots/importances.png)", ""]
    if result.verified is not None:
        lines += ["![margin over the envelope](plots/recommended_margin.png)",
                  "![noise over the envelope](plots/noise_over_envelope.png)", ""]
    if sc.multi_objective:
        lines += ["![Pareto front](plots/pareto.png)", ""]
    return "\n".join(lines)


def _fig_cells(f: dict) -> dict:
    return {"worst OASPL dB": f["worst_oaspl_db"], "objective dB": f["objective_db"],
            "min margin": f["min_margin"], "self-excited points": f["self_excited_points"],
            "hard-excited points": f.get("hard_excited_points"),
            "p_in at rated flow MPa": f["p_in_rated_mpa"], "feasible": f["feasible"]}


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
    b.axhline(sc.m_min, color="r", lw=0.8)
    a.set_title("green: verified feasible, red: not")
    fig.savefig(path, dpi=110)


def _pareto(trials: pd.DataFrame, cands: list[dict], path: Path) -> None:
    fig = Figure(figsize=(7, 4.5), layout="constrained")
    ax = fig.subplots()
    feas = trials["feasible"].to_numpy(bool)
    ax.scatter(trials["dp_rated_mpa"][feas], trials["objective_db"][feas], s=8, c="C0",
               label="feasible trials")
    f = trials[feas].sort_values("dp_rated_mpa")
    front = f[f["objective_db"] <= f["objective_db"].cummin()]
    ax.step(front["dp_rated_mpa"], front["objective_db"], "C3", where="post",
            label="Pareto front (predicted)")
    ax.set(xlabel="inlet pressure drop at rated flow [MPa]",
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
    ax.axhline(sc.m_min, color="r", ls="--", lw=1, label=f"m_min = {sc.m_min}")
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
