"""`tolerance`: what manufacturing tolerances do to a design. Monte Carlo over the tolerance
table at every envelope point: the spec (exact), the noise and hard excitation (surrogate,
with its uncertainty), a physics verification of a sample; the yield P(in spec, quiet, never
hard-excited) with an interval that holds the surrogate's error (prediction-powered
inference on the verified samples), the spread of the cracking pressure and of p_in at rated
flow, and the worst corner of the tolerance box (exact ROM)."""

from __future__ import annotations

import itertools
import warnings
from typing import Any

import numpy as np
import pandas as pd
from scipy.special import ndtr

from rom.design import Design
from rom.errors import seed_option
from rom.evaluation import evaluate
from rom.valves import valve_type
from studies.analyses.common import (
    AnalysisError,
    AnalysisResult,
    analysis_folder,
    as_design,
    at_envelope,
    design_label,
    envelope_of,
    settings,
    wilson_interval,
)
from studies.tolerances import clip_to_field, leaves_range, parse_tolerances, sample_designs
from studies.tolerances import half_width as _half_width

MAX_CORNER_PARAMETERS = 12  # 2^12 corners at every envelope point, exact ROM only


def tolerance_table(tolerances=None, cfg=None) -> dict[str, dict]:
    """The tolerance table, checked: given, else the config's [tolerances].

    Parameters
    ----------
    tolerances : dict, optional
        ``{parameter: {"abs" | "rel": value, "dist": "uniform" | "normal"}}``.
    cfg : Config, optional
        A loaded config; default the embedded one.

    Returns
    -------
    dict
        ``{parameter: {"abs" | "rel": value, "dist": ...}}``, each entry complete.

    Raises
    ------
    AnalysisError
        An unknown parameter (with suggestions), both or neither of abs and rel, a negative
        value or an unknown distribution.

    Examples
    --------
    >>> from studies.analyses import tolerance_table
    >>> tolerance_table({"seat_diameter_mm": {"abs": 0.01}})
    {'seat_diameter_mm': {'abs': 0.01, 'dist': 'uniform'}}
    """
    if tolerances is None:
        from rom.config import load_config

        return dict((cfg or load_config()).tolerances.table)
    return parse_tolerances(tolerances, AnalysisError)


def predicted_pass(wb, samples: pd.DataFrame, env, limits) -> pd.DataFrame:
    """Per sample: the static spec (exact equilibrium), the exact-ROM minimum margin, the
    predicted worst noise and its P(pass): P(no hard excitation) x P(worst point within the
    noise limit) (its predictive Gaussian), 0 out of the static spec, 0 where the spec
    requires stability and the exact margin is short; and the 0/1 verdict of the means
    (p_hard <= the spec's p_hard_max).

    Parameters
    ----------
    wb : Model
        A trained model (studies.protocol.Model) predicting the margin, the noise and
        ``p_hard``.
    samples : pandas.DataFrame
        Full design rows, one per sample.
    env : Envelope
        The envelope.
    limits : SpecLimits
        The spec's limits.

    Returns
    -------
    pandas.DataFrame
        `static_check`'s columns (no failures) and ``min_margin_rom``,
        ``worst_noise_db`` (dB), ``max_p_hard``, ``p_pass`` and ``passed``, a row per
        sample.

    Examples
    --------
    >>> from rom import Design, Workbench
    >>> from studies.common import Envelope
    >>> from studies.spec.config import SpecConfig
    >>> from studies.spec.limits import resolve
    >>> env = Envelope(flow_lpm=(7.0,), fluid_temp_c=(40.0,))
    >>> limits = resolve(SpecConfig(transient=False), Design(), env)
    >>> table = {"seat_diameter_mm": {"abs": 0.01, "dist": "uniform"}}
    >>> from studies.analyses.tolerance import predicted_pass
    >>> from studies.tolerances import sample_designs
    >>> r = predicted_pass(Workbench.load(), sample_designs(Design(), table, 4, 0), env, limits)
    >>> len(r), bool(r["p_pass"].between(0.0, 1.0).all())
    (4, True)
    """
    from studies.spec import static_check

    static = static_check(samples, env, limits, with_text=False)
    frame = at_envelope(samples, env)
    pred = wb.predict(frame.drop(columns="design_index"), warn=False, with_design=False)
    k = env.n
    margin = pred["stability_margin_rom"].to_numpy(float).reshape(-1, k)
    noise_col = "oaspl_worst_db" if "oaspl_worst_db_mean" in pred else "oaspl_proxy_db"
    mu = pred[f"{noise_col}_mean"].to_numpy(float).reshape(-1, k)
    sd = pred[f"{noise_col}_std"].to_numpy(float).reshape(-1, k)
    hard = (pred["p_hard"].to_numpy(float).reshape(-1, k) if "p_hard" in pred
            else np.zeros_like(mu))
    spec, limit = limits.spec, limits.noise_limit_db
    ok = np.isfinite(margin).all(1) & np.isfinite(mu).all(1)
    worst = np.nanargmax(np.where(np.isfinite(mu), mu, -np.inf), axis=1)
    rows = np.arange(len(mu))
    p_quiet = (ndtr((limit - mu[rows, worst]) / np.maximum(sd[rows, worst], 1e-6))
               if np.isfinite(limit) else np.ones(len(mu)))
    stable = (margin > spec.m_min).all(1) if spec.require_stable else np.ones(len(mu), bool)
    static_ok = static["static_ok"].to_numpy(bool)
    p_pass = np.where(ok & static_ok & stable, (1 - hard.max(1)) * p_quiet, 0.0)
    passed = (ok & static_ok & stable & (hard <= spec.p_hard_max).all(1)
              & ((mu <= limit).all(1) if np.isfinite(limit) else True))
    with warnings.catch_warnings():  # a sample on the stop everywhere has no margin: NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        least, loudest = np.nanmin(margin, 1), np.nanmax(mu, 1)
    return static.assign(min_margin_rom=least, worst_noise_db=loudest,
                         max_p_hard=hard.max(1), p_pass=p_pass, passed=passed)


def yield_interval(p_pass: np.ndarray, verified: np.ndarray | None = None,
                   simulated: np.ndarray | None = None, z: float = 1.96):
    """The yield and its 95 % interval. Surrogate only: the mean of the per-sample P(pass),
    with its Monte Carlo error. With physics verdicts on some samples (`verified` indices,
    `simulated` 0/1), prediction-powered inference (Angelopoulos et al. 2023): the mean
    P(pass) of the other samples plus the mean of (simulated - P(pass)) on the verified
    ones, the variances of both terms added: the interval then holds the surrogate's own
    error, not only the sampling.

    Parameters
    ----------
    p_pass : numpy.ndarray
        The surrogate's P(pass) of each sample.
    verified : numpy.ndarray, optional
        Indices of the samples the physics verified.
    simulated : numpy.ndarray, optional
        Their physics verdicts, 0/1, in the order of `verified`.
    z : float
        The normal quantile of the interval (1.96: 95 %).

    Returns
    -------
    yield : float
        The estimate, clipped to [0, 1].
    interval : tuple of float
        (low, high), clipped to [0, 1].

    Examples
    --------
    >>> import numpy as np
    >>> from studies.analyses.tolerance import yield_interval
    >>> est, (lo, hi) = yield_interval(np.array([0.9, 0.8, 1.0, 0.7]))
    >>> round(est, 3), lo < est < hi
    (0.85, True)
    >>> # verified: samples 0 and 1, the physics passed the first only
    >>> round(yield_interval(np.array([0.9, 0.8, 1.0, 0.7]), [0, 1], [1, 0])[0], 3)
    0.5
    """
    p = np.asarray(p_pass, dtype=float)
    if verified is None or not len(verified):
        est, var = p.mean(), p.var(ddof=1) / len(p) if len(p) > 1 else 0.0
    else:
        rest = np.setdiff1d(np.arange(len(p)), verified)
        f = p[rest] if len(rest) else p
        r = np.asarray(simulated, dtype=float) - p[verified]
        est = f.mean() + r.mean()
        var = (f.var(ddof=1) / len(f) if len(f) > 1 else 0.0) + \
            (r.var(ddof=1) / len(r) if len(r) > 1 else 0.25)
    half = z * np.sqrt(var)
    return float(np.clip(est, 0, 1)), (float(np.clip(est - half, 0, 1)),
                                       float(np.clip(est + half, 0, 1)))


def predicted_yield(wb, design: Design, table: dict, n: int, env, limits,
                    seed: int = 0) -> float:
    """The surrogate's yield alone (what the search's tolerance option ranks by).

    Parameters
    ----------
    wb : Model
        A trained model (`predicted_pass`).
    design : Design
        The nominal design.
    table : dict
        The tolerances (`tolerance_table`).
    n : int
        Monte Carlo samples.
    env : Envelope
        The envelope.
    limits : SpecLimits
        The spec's limits.
    seed : int
        The samples' seed.

    Returns
    -------
    float
        The mean predicted P(pass) over the samples, 0 to 1.

    Examples
    --------
    >>> from rom import Design, Workbench
    >>> from studies.common import Envelope
    >>> from studies.spec.config import SpecConfig
    >>> from studies.spec.limits import resolve
    >>> env = Envelope(flow_lpm=(7.0,), fluid_temp_c=(40.0,))
    >>> limits = resolve(SpecConfig(transient=False), Design(), env)
    >>> table = {"seat_diameter_mm": {"abs": 0.01, "dist": "uniform"}}
    >>> from studies.analyses.tolerance import predicted_yield
    >>> 0.0 <= predicted_yield(Workbench.load(), Design(), table, 20, env, limits) <= 1.0
    True
    """
    r = predicted_pass(wb, sample_designs(design, table, n, seed), env, limits)
    return float(r["p_pass"].mean())


def _worst_corner(design: Design, table: dict, env):
    """The corner of the tolerance box with the lowest exact-ROM margin over the envelope."""
    names = list(table)[:MAX_CORNER_PARAMETERS]
    signs = np.array(list(itertools.product((-1.0, 1.0), repeat=len(names))))
    base = design.to_dict()
    corners = pd.DataFrame([base] * len(signs))
    fields = valve_type(getattr(design, "valve", "poppet")).field_by_name
    for j, k in enumerate(names):  # clipped to the field's range, as the samples are
        corners[k] = clip_to_field(base[k] + signs[:, j] * _half_width(design, k, table[k]),
                                   fields[k])
    r = evaluate(at_envelope(corners, env).drop(columns="design_index"), simulate=False)
    m = r["stability_margin"].to_numpy(float).reshape(len(corners), env.n)
    if not np.isfinite(m).any():  # no corner has a margin anywhere (each one on a stop)
        return {}, float("nan"), float("nan"), len(corners)
    worst = int(np.nanargmin(np.nanmin(m, 1)))
    return ({k: ("+" if signs[worst, j] > 0 else "-") for j, k in enumerate(names)},
            float(np.nanmin(m[worst])), float(np.nanmin(m)), len(corners))


def _posterior_yield(d, table, posterior, n, seed, env, limits, evaluate_options) -> dict:
    """The yield over n valves drawn with both uncertainties: a tolerance draw and a
    posterior draw of the calibrated coefficients each, through the physics."""
    from studies.analyses.posterior import draws, posterior_verdicts

    if not isinstance(n, int) or isinstance(n, bool) or not 2 <= n <= 10_000:
        raise AnalysisError(f"posterior_draws={n!r} must be an integer in [2, 10000]")
    tol = sample_designs(d, table, n, seed + 1)

    def perturb(rows):
        for k in table:
            rows[k] = tol[k].to_numpy()
        return rows

    s = posterior_verdicts(draws(posterior, d, n, seed, perturb), env, limits,
                           **evaluate_options)["summary"]
    return {"yield_posterior": s["p_pass"], "yield_posterior_ci95": s["p_pass_ci95"],
            "posterior_draws": n, "posterior_p_in_spec": s["p_in_spec"]}


def _spread(values: np.ndarray) -> dict:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    q = np.percentile(v, [1, 5, 50, 95, 99]) if len(v) else [np.nan] * 5
    return {"mean": float(v.mean()) if len(v) else np.nan,
            "sd": float(v.std(ddof=1)) if len(v) > 1 else np.nan,
            **{f"p{p:02d}": float(x) for p, x in zip((1, 5, 50, 95, 99), q)}}


def tolerance(wb, design, tolerances=None, n: int | None = None, envelope=None,
              noise_limit_db: float | None = None, verify: int | None = None, seed: int = 0,
              name: str | None = None, write: bool = True, cfg=None, posterior=None,
              posterior_draws: int = 50, **evaluate_options) -> AnalysisResult:
    """Monte Carlo yield of a design under its manufacturing tolerances.

    A sample passes when it holds the spec (regulation, stroke reserve and cracking pressure,
    from the exact equilibrium) and is quiet and never hard-excited (the surrogate, with its
    uncertainty). `verify` of the samples re-run with the physics (the full verdict, opening
    transient included), and correct the estimate by prediction-powered inference. The worst
    corner of the tolerance box comes from the exact ROM.

    Parameters
    ----------
    wb : Workbench
        The loaded model.
    design : Design, dict or path
        The nominal design of the batch.
    tolerances : dict, optional
        ``{parameter: {"abs" | "rel": value, "dist": "uniform" | "normal"}}``; default the
        config's [tolerances] (see `tolerance_table`).
    n : int, optional
        Monte Carlo samples; default [analyses] tolerance_samples.
    envelope : Envelope or dict, optional
        As `check`: default the config's search envelope.
    noise_limit_db : float, optional
        The noise limit; default the spec's.
    verify : int, optional
        Samples re-run with the physics; default [analyses] verify_samples.
    seed : int
        The sampling seed (a non-negative integer).
    name : str, optional
        The report's folder under ``$ARTIFACTS_DIR/analyses/``.
    write : bool
        Write the report; False computes only.
    cfg : Config, optional
        A loaded config; default the embedded one.
    posterior, posterior_draws
        As `check`: the yield under a calibration's uncertainty too.
    **evaluate_options
        Passed to `rom.evaluate` for the verified samples.

    Returns
    -------
    AnalysisResult
        ``summary``: ``yield`` with ``yield_ci95``, the surrogate-only yield, the reasons
        samples fail (out of regulation, short stroke reserve, cracking out of band), the
        spread of the cracking pressure and of p_in at rated flow, the worst corner and its
        margin; ``table``: one row per sample.

    Raises
    ------
    AnalysisError
        A tolerance on a parameter that is not a design field, or that the model held fixed
        in training (its predictions cannot move with it), a count tolerance that is not
        whole, a bad n, verify, seed or noise limit.

    Examples
    --------
    >>> from rom import Workbench
    >>> from studies.analyses import tolerance
    >>> r = tolerance(Workbench.load(), {}, n=50, verify=0, write=False)
    >>> 0.0 <= r.summary["yield"] <= 1.0, len(r.table)
    (True, 50)
    """
    from studies.analyses.common import spec_limits
    from studies.analyses.tolerance_report import plot, report
    from studies.spec.verdict import physics_rows, verdicts

    s = settings(cfg)
    d = as_design(design)
    table = tolerance_table(tolerances, cfg)
    n = s.tolerance_samples if n is None else n
    verify = s.verify_samples if verify is None else verify
    for key, v, lo, hi in (("n", n, 10, 10_000_000), ("verify", verify, 0, 100_000)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
            raise AnalysisError(f"{key}={v!r} must be an integer of at least {lo} and at most "
                                f"{hi:,} (the bounds of [analyses] tolerance_samples and "
                                "verify_samples)")
    if noise_limit_db is not None and not (isinstance(noise_limit_db, (int, float))
                                           and not isinstance(noise_limit_db, bool)
                                           and 0 < noise_limit_db < 200):
        raise AnalysisError(f"noise_limit_db={noise_limit_db!r} must be a level in (0, 200) "
                            "dB")
    verify = min(verify, n)
    env = envelope_of(envelope, cfg)
    limits = spec_limits(env, cfg, spec_overrides={"noise_limit_db": noise_limit_db},
                         **evaluate_options)
    seed = seed_option(seed)
    untrained = [k for k in table if k not in wb.trained_ranges]
    if untrained:  # its predictions cannot move with them: a yield would be the nominal's
        fixed = getattr(wb.surrogate.features, "fixed", {})
        raise AnalysisError(
            f"tolerance over {untrained}: model {wb.name!r} held "
            + ", ".join(f"{k} fixed at {fixed.get(k, getattr(d, k))!r}" for k in untrained)
            + " in training, so its predictions do not move with them. Give tolerances of "
            f"the parameters it was trained over ({list(wb.trained_ranges)}), or retrain "
            "with these in [space], or judge them with the physics (`poppet check` at the "
            "tolerance corners)")
    notes = [f"the tolerance box of {k} leaves its valid range: the samples and corners are "
             "clipped to it" for k in table if leaves_range(d, k, table[k])]
    samples = sample_designs(d, table, n, seed)
    pred = predicted_pass(wb, samples, env, limits)
    summary: dict[str, Any] = {"design": design_label(design, d)}
    ver = pd.DataFrame()
    verified = simulated = None
    if verify:
        sub = samples.iloc[:verify].reset_index(drop=True)
        figs = verdicts(sub, physics_rows(sub, env, **evaluate_options), env, limits,
                        method=evaluate_options.get("method", "fast"))
        simulated = np.array([f["passed"] for f in figs], dtype=float)
        verified = np.arange(verify)
        ver = pd.DataFrame({"sample": verified, "predicted_p_pass": pred["p_pass"][:verify],
                            "predicted_pass": pred["passed"][:verify],
                            "simulated_pass": simulated.astype(bool),
                            "predicted_worst_db": pred["worst_noise_db"][:verify],
                            "simulated_worst_db": [f["worst_oaspl_db"] for f in figs],
                            "simulated_failures": ["; ".join(f["failures"]) for f in figs]})
    est, ci = yield_interval(pred["p_pass"].to_numpy(), verified, simulated)
    if posterior is not None:  # the physics, the calibrated coefficients from their posterior
        summary.update(_posterior_yield(d, table, posterior, posterior_draws, seed, env,
                                        limits, evaluate_options))
    corner, corner_m, _, _ = _worst_corner(d, table, env)
    static = pred
    summary.update({
        "yield": est, "yield_ci95": ci, "samples": n, "envelope_points": env.n,
        "yield_surrogate_only": float(pred["p_pass"].mean()),
        "out_of_spec_samples": int((~pred["static_ok"]).sum()),
        "out_of_regulation": int((~pred["regulation_ok"]).sum()),
        "short_stroke_reserve": int((~pred["reserve_ok"]).sum()),
        "cracking_out_of_band": int((~pred["cracking_ok"]).sum()),
        "cracking_mpa": _spread(static["cracking_pressure_mpa"]),
        "p_in_rated_mpa": _spread(static["p_in_rated_mpa"]),
        "worst_corner_margin": corner_m, "worst_corner": corner,
        "noise_limit_db": limits.noise_limit_db, "p_hard_max": limits.spec.p_hard_max,
        "untrained_parameters": untrained, "notes": notes})
    if verify:
        summary.update({"verified_samples": verify,
                        "yield_predicted_on_verified": float(pred["p_pass"][:verify].mean()),
                        "yield_simulated_on_verified": float(simulated.mean()),
                        "yield_simulated_ci95": wilson_interval(int(simulated.sum()), verify),
                        "agreement": float((pred["passed"][:verify].to_numpy()
                                            == simulated.astype(bool)).mean()),
                        "physics_runs": verify * env.n})
    table_df = pd.concat([samples[list(table)].reset_index(drop=True),
                          pred[["cracking_pressure_mpa", "p_in_rated_mpa", "p_in_min_mpa",
                                "p_in_max_mpa", "stroke_reserve_rated", "static_ok",
                                "min_margin_rom", "worst_noise_db", "max_p_hard", "p_pass",
                                "passed"]].reset_index(drop=True)], axis=1)
    folder = analysis_folder("tolerance", name, write)
    if folder is not None:
        table_df.to_csv(folder / "samples.csv", index=False)
        if len(ver):
            ver.to_csv(folder / "verification.csv", index=False)
        d.to_toml(folder / "design.toml", note=summary["design"])
        plot(table_df, limits, folder / "plots" / "tolerance.png")
        report(folder, summary, table, env, limits)
    return AnalysisResult("tolerance", summary, table_df, folder, {"verification": ver})


__all__ = ["MAX_CORNER_PARAMETERS", "tolerance_table", "predicted_pass", "yield_interval",
           "predicted_yield", "tolerance"]
