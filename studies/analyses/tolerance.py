"""`tolerance`: what manufacturing tolerances do to a design. Monte Carlo over the tolerance
table at every envelope point on the surrogate (the exact ROM for the margin), giving the
yield P(stable and not hard-excited and quiet at every point) with its confidence interval,
the worst corner of the tolerance box (exact ROM), and a physics verification of a sample
(predicted against simulated yield on the same designs)."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from scipy.stats import binomtest

from rom.console import markdown_table
from rom.design import FIELD_BY_NAME, Design
from rom.evaluation import evaluate
from studies.analyses.common import (
    AnalysisError,
    AnalysisResult,
    analysis_folder,
    as_design,
    at_envelope,
    check_parameter,
    design_label,
    envelope_of,
    settings,
    write_report,
)

DISTRIBUTIONS = ("uniform", "normal")
MAX_CORNER_PARAMETERS = 12  # 2^12 corners at every envelope point, exact ROM only


def tolerance_table(tolerances=None, cfg=None) -> dict[str, dict]:
    """{parameter: {"abs" | "rel": value, "dist": "uniform" | "normal"}}, checked; default
    the [tolerances] table of the config."""
    if tolerances is None:
        from data_gen.config import load_config

        tolerances = (cfg or load_config()).extra.get("tolerances", {})
    if not isinstance(tolerances, dict) or not tolerances:
        raise AnalysisError("the tolerance table is empty: give at least one parameter, e.g. "
                            "{'orifice_diameter_mm': {'abs': 0.02}}")
    out = {}
    for name, spec in tolerances.items():
        check_parameter(name, "tolerance of")
        if isinstance(spec, (int, float)) and not isinstance(spec, bool):
            spec = {"abs": float(spec)}
        if not isinstance(spec, dict):
            raise AnalysisError(f"tolerance of {name}: expected {{abs = x}} or {{rel = r}}, "
                                f"got {spec!r}")
        unknown = set(spec) - {"abs", "rel", "dist"}
        kinds = [k for k in ("abs", "rel") if k in spec]
        if unknown or len(kinds) != 1:
            raise AnalysisError(f"tolerance of {name} = {spec!r}: give exactly one of abs or "
                                "rel, and optionally dist")
        value = spec[kinds[0]]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
            raise AnalysisError(f"tolerance of {name}: {kinds[0]} = {value!r} must be a "
                                "positive number")
        dist = spec.get("dist", "uniform")
        if dist not in DISTRIBUTIONS:
            raise AnalysisError(f"tolerance of {name}: dist = {dist!r} must be one of "
                                f"{list(DISTRIBUTIONS)}")
        out[name] = {kinds[0]: float(value), "dist": dist}
    return out


def _half_width(design: Design, name: str, spec: dict) -> float:
    return spec["abs"] if "abs" in spec else spec["rel"] * abs(getattr(design, name))


def sample_designs(design: Design, table: dict, n: int, seed: int) -> pd.DataFrame:
    """n perturbed copies of `design` (uniform on +-tol, or normal with sigma = tol/3),
    clipped to each parameter's admissible range."""
    rng = np.random.default_rng(seed)
    base = design.to_dict()
    cols = {k: np.full(n, v, dtype=object if isinstance(v, str) else float)
            for k, v in base.items()}
    for name, spec in table.items():
        h = _half_width(design, name, spec)
        d = (rng.uniform(-h, h, n) if spec["dist"] == "uniform" else
             rng.normal(0.0, h / 3.0, n))
        f = FIELD_BY_NAME[name]
        lo = f.lo + (1e-9 * max(abs(f.lo), 1.0) if f.lo_open else 0.0)
        cols[name] = np.clip(base[name] + d, lo, f.hi)
    return pd.DataFrame(cols)


def _wilson(k: int, n: int) -> tuple[float, float]:
    ci = binomtest(k, n).proportion_ci(0.95, method="wilson")
    return float(ci.low), float(ci.high)


def predicted_pass(wb, samples: pd.DataFrame, env, limit_db: float, m_min: float):
    """Per sample: passes at every envelope point (exact ROM margin > m_min, p_hard < 0.5,
    predicted worst noise <= limit), its min margin and worst predicted noise."""
    frame = at_envelope(samples, env)
    pred = wb.predict(frame.drop(columns="design_index"), warn=False, with_design=False)
    k = env.n
    margin = pred["stability_margin_rom"].to_numpy(float).reshape(-1, k)
    noise_col = ("oaspl_worst_db_mean" if "oaspl_worst_db_mean" in pred
                 else "oaspl_proxy_db_mean")
    noise = pred[noise_col].to_numpy(float).reshape(-1, k)
    hard = (pred["p_hard"].to_numpy(float).reshape(-1, k) if "p_hard" in pred
            else np.zeros_like(noise))
    ok = np.isfinite(margin).all(1) & np.isfinite(noise).all(1)
    passed = ok & (margin > m_min).all(1) & (hard < 0.5).all(1) & (noise <= limit_db).all(1)
    return passed, np.nanmin(margin, 1), np.nanmax(noise, 1)


def predicted_yield(wb, design: Design, table: dict, n: int, env, limit_db: float,
                    m_min: float, seed: int = 0) -> float:
    """The surrogate's yield alone (what the search's tolerance option ranks by)."""
    passed, _, _ = predicted_pass(wb, sample_designs(design, table, n, seed), env, limit_db,
                                  m_min)
    return float(passed.mean())


def _worst_corner(design: Design, table: dict, env):
    """The corner of the tolerance box with the lowest exact-ROM margin over the envelope."""
    names = list(table)[:MAX_CORNER_PARAMETERS]
    signs = np.array(list(itertools.product((-1.0, 1.0), repeat=len(names))))
    base = design.to_dict()
    corners = pd.DataFrame([base] * len(signs))
    for j, k in enumerate(names):
        corners[k] = base[k] + signs[:, j] * _half_width(design, k, table[k])
    r = evaluate(at_envelope(corners, env).drop(columns="design_index"), simulate=False)
    m = r["stability_margin"].to_numpy(float).reshape(len(corners), env.n)
    worst = int(np.nanargmin(np.nanmin(m, 1)))
    return ({k: ("+" if signs[worst, j] > 0 else "-") for j, k in enumerate(names)},
            float(np.nanmin(m[worst])), float(np.nanmin(m)), len(corners))


def tolerance(wb, design, tolerances=None, n: int | None = None, envelope=None,
              noise_limit_db: float | None = None, m_min: float | None = None,
              verify: int | None = None, seed: int = 0, name: str | None = None,
              write: bool = True, **evaluate_options) -> AnalysisResult:
    """Monte Carlo yield of `design` under the tolerance table, verified on `verify` samples
    with the physics (the defaults come from [analyses] and [tolerances] of the config)."""
    s = settings()
    d = as_design(design)
    table = tolerance_table(tolerances)
    n = s.tolerance_samples if n is None else n
    verify = s.verify_samples if verify is None else verify
    limit = s.noise_limit_db if noise_limit_db is None else float(noise_limit_db)
    m_min = s.m_min if m_min is None else float(m_min)
    for key, v, lo in (("n", n, 10), ("verify", verify, 0)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise AnalysisError(f"{key}={v!r} must be an integer of at least {lo}")
    verify = min(verify, n)
    env = envelope_of(envelope)
    samples = sample_designs(d, table, n, seed)
    passed, min_m, worst_db = predicted_pass(wb, samples, env, limit, m_min)
    k = int(passed.sum())
    lo, hi = _wilson(k, n)
    corner, corner_m, _, n_corners = _worst_corner(d, table, env)
    summary = {"design": design_label(design, d), "yield_predicted": k / n,
               "yield_ci95": (lo, hi), "samples": n, "envelope_points": env.n,
               "worst_corner_margin": corner_m, "worst_corner": corner,
               "noise_limit_db": limit, "m_min": m_min}
    ver = pd.DataFrame()
    if verify:
        sub = samples.iloc[:verify]
        rows = evaluate(at_envelope(sub, env).drop(columns="design_index"), **evaluate_options)
        kk = env.n
        sim_ok = rows["status"].eq("ok").to_numpy().reshape(-1, kk).all(1)
        sim_pass = (sim_ok
                    & (rows["stability_margin"].to_numpy(float).reshape(-1, kk) > m_min).all(1)
                    & ~rows["self_excited"].fillna(True).astype(bool).to_numpy()
                    .reshape(-1, kk).any(1)
                    & ~rows["hard_excited"].fillna(False).astype(bool).to_numpy()
                    .reshape(-1, kk).any(1)
                    & (rows["oaspl_worst_db"].to_numpy(float).reshape(-1, kk)
                       <= limit).all(1))
        ver = pd.DataFrame({"sample": np.arange(verify), "predicted_pass": passed[:verify],
                            "simulated_pass": sim_pass,
                            "predicted_worst_db": worst_db[:verify],
                            "simulated_worst_db": np.nanmax(
                                rows["oaspl_worst_db"].to_numpy(float).reshape(-1, kk), 1)})
        summary.update({"verified_samples": verify,
                        "yield_predicted_on_verified": float(passed[:verify].mean()),
                        "yield_simulated_on_verified": float(sim_pass.mean()),
                        "yield_simulated_ci95": _wilson(int(sim_pass.sum()), verify),
                        "agreement": float((passed[:verify] == sim_pass).mean()),
                        "physics_runs": verify * env.n})
    table_df = samples[list(table)].assign(min_margin_rom=min_m, worst_noise_db=worst_db,
                                           passed=passed)
    folder = analysis_folder("tolerance", name, write)
    if folder is not None:
        table_df.to_csv(folder / "samples.csv", index=False)
        if len(ver):
            ver.to_csv(folder / "verification.csv", index=False)
        d.to_toml(folder / "design.toml", note=summary["design"])
        _plot(table_df, limit, m_min, folder / "plots" / "tolerance.png")
        _report(folder, summary, table, env)
    return AnalysisResult("tolerance", summary, table_df, folder, {"verification": ver})


def _report(folder, summary, table, env) -> None:
    tol = pd.DataFrame([{"parameter": k, "tolerance": (f"+-{v['abs']:g}" if "abs" in v
                                                       else f"+-{100 * v['rel']:g} %"),
                         "distribution": v["dist"] + (" (sigma = tol/3)" if v["dist"] ==
                                                      "normal" else "")}
                        for k, v in table.items()])
    lo, hi = summary["yield_ci95"]
    lines = [f"# Tolerance analysis: {summary['design']}", "",
             f"{summary['samples']} Monte Carlo samples x {env.n} envelope points on the "
             "surrogate. A sample passes when at every point the exact-ROM margin exceeds "
             f"{summary['m_min']:g}, the predicted P(hard) is below 0.5 and the predicted "
             f"worst OASPL proxy is at most {summary['noise_limit_db']:g} dB.", "",
             f"**Predicted yield {summary['yield_predicted']:.1%}** (95 % Wilson interval "
             f"{lo:.1%}-{hi:.1%}).", "",
             f"Worst corner of the tolerance box (exact ROM, every envelope point): minimum "
             f"margin {summary['worst_corner_margin']:+.4f} at "
             + ", ".join(f"{k} {s}" for k, s in summary["worst_corner"].items()) + ".", ""]
    if "verified_samples" in summary:
        a, b = summary["yield_simulated_ci95"]
        lines += [f"Physics verification of the first {summary['verified_samples']} samples "
                  f"({summary['physics_runs']} runs): predicted yield "
                  f"{summary['yield_predicted_on_verified']:.1%}, simulated "
                  f"{summary['yield_simulated_on_verified']:.1%} (95 % {a:.1%}-{b:.1%}); "
                  f"verdicts agree on {summary['agreement']:.0%} of them "
                  "(verification.csv).", ""]
    lines += ["## Tolerance table", "", markdown_table(tol), "",
              "![samples](plots/tolerance.png)"]
    write_report(folder, lines)


def _plot(samples: pd.DataFrame, limit: float, m_min: float, path) -> None:
    fig = Figure(figsize=(10, 3.8), layout="constrained")
    a, b = fig.subplots(1, 2)
    a.hist(samples["min_margin_rom"], bins=40)
    a.axvline(m_min, color="r", ls="--")
    a.set(xlabel="min margin over the envelope (exact ROM)", ylabel="samples")
    b.hist(samples["worst_noise_db"], bins=40)
    b.axvline(limit, color="r", ls="--", label=f"limit {limit:g} dB")
    b.set(xlabel="worst predicted OASPL proxy over the envelope [dB(A)]")
    b.legend()
    fig.savefig(path, dpi=110)
