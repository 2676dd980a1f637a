"""`sensitivity`: global sensitivity of the surrogate's predictions over the trained design
space with SALib: Sobol first-order and total indices with bootstrap confidence intervals
(Saltelli sampling), or Morris elementary effects (mu*, sigma)."""

from __future__ import annotations

import time

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from rom.batch import design_frame
from rom.console import markdown_table
from rom.errors import seed_option
from studies.analyses.common import (
    AnalysisError,
    AnalysisResult,
    analysis_folder,
    write_report,
)

METHODS = ("sobol", "morris")


EXACT = {"p_in_mpa": "p_in_mpa_rom", "stability_margin_rom": "stability_margin_rom"}


def _column(t: str, wb) -> str:
    """The predict() column of target t: a learned target's mean, a probability, or an
    exact-ROM column (p_in_mpa: the exact equilibrium's inlet pressure)."""
    if t in wb.targets:
        return f"{t}_mean"
    return EXACT.get(t, t)


def _targets(wb, targets) -> list[str]:
    valid = [*wb.targets, "p_hard", "p_stable", *EXACT]
    if not isinstance(targets, (str, list, tuple)):
        raise AnalysisError(f"targets={targets!r} must be a target name or a list of them; "
                            f"choose from {valid}")
    targets = [targets] if isinstance(targets, str) else list(targets)
    if not targets:
        raise AnalysisError(f"targets is empty; choose from {valid}")
    from rom.errors import with_suggestions

    bad = [t for t in targets if t not in valid]
    if bad:
        raise AnalysisError(f"target(s) {with_suggestions(bad, valid)} are not predicted by "
                            f"this model; valid: {valid}")
    dup = sorted({t for t in targets if targets.count(t) > 1})
    if dup:
        raise AnalysisError(f"target(s) {dup} listed twice")
    return targets


MAX_N = 2**20  # base samples: beyond, hours of surrogate calls and tens of GB


def sensitivity(wb, targets=("stability_margin", "oaspl_worst_db"), method: str = "sobol",
                n: int = 512, seed: int = 0, name: str | None = None,
                write: bool = True) -> AnalysisResult:
    """Sensitivity indices of each target over the trained design space, on the surrogate.

    Every parameter the model sampled varies over its trained range; the ones it held fixed
    stay at their trained values.

    Parameters
    ----------
    wb : Workbench
        The loaded model (`Workbench.load`) whose predictions are analysed.
    targets : str or sequence of str
        Predicted targets, e.g. ``"stability_margin"``, ``"oaspl_worst_db"``, ``"p_hard"``.
    method : {"sobol", "morris"}
        Sobol first and total indices (S1, ST) or Morris elementary effects (mu*, sigma).
    n : int
        Sobol base samples (a power of 2: ``n (D + 2)`` surrogate calls) or Morris
        trajectories (``n (D + 1)`` calls).
    seed : int
        The sampling seed (a non-negative integer).
    name : str, optional
        The report's folder under ``$ARTIFACTS_DIR/analyses/``.
    write : bool
        Write the report; False computes only.

    Returns
    -------
    AnalysisResult
        ``table``: a row per (target, parameter) with its indices and their confidence;
        ``summary``: the method, the number of surrogate calls, the ``top`` parameters of
        each target (the first five by index) and the sum of the first-order indices.

    Raises
    ------
    AnalysisError
        An unknown or repeated target, a bad method, or an n out of range (not a power of 2
        for Sobol).

    Examples
    --------
    >>> from rom import Workbench
    >>> from studies.analyses import sensitivity
    >>> r = sensitivity(Workbench.load(), targets="stability_margin", n=16, write=False)
    >>> sorted(set(r.table["target"]))
    ['stability_margin']
    """
    from SALib.analyze import morris as morris_analyze
    from SALib.analyze import sobol as sobol_analyze
    from SALib.sample import morris as morris_sample
    from SALib.sample import sobol as sobol_sample

    if method not in METHODS:
        raise AnalysisError(f"method={method!r} must be one of {list(METHODS)}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 4 <= n <= MAX_N:
        raise AnalysisError(f"n={n!r} must be an integer of at least 4 and at most {MAX_N:,} "
                            "(n (D + 2) surrogate calls)")
    if method == "sobol" and n & (n - 1):
        raise AnalysisError(f"n={n} must be a power of 2 for Sobol sampling (e.g. 256, 512)")
    seed = seed_option(seed)
    targets = _targets(wb, targets)
    ranges = wb.trained_ranges
    names = list(ranges)
    problem = {"num_vars": len(names), "names": names,
               "bounds": [list(ranges[k]) for k in names]}
    if method == "sobol":
        X = sobol_sample.sample(problem, int(n), calc_second_order=False, seed=seed)
    else:
        X = morris_sample.sample(problem, int(n), num_levels=4, seed=seed)
    frame = design_frame(pd.DataFrame(X, columns=names).assign(**wb.fixed_values))
    t0 = time.perf_counter()
    pred = wb.predict(frame, warn=False, with_design=False)
    wall = time.perf_counter() - t0
    rows, invalid = [], {}
    for t in targets:
        if _column(t, wb) not in pred.columns:
            raise AnalysisError(f"target {t!r}: the model's predictions have no column "
                                f"{_column(t, wb)!r}")
        yv = pred[_column(t, wb)].to_numpy(float)
        bad = ~np.isfinite(yv)
        invalid[t] = int(bad.sum())
        yv = np.where(bad, np.nanmean(yv), yv)  # rows the model cannot featurize
        if method == "sobol":
            si = sobol_analyze.analyze(problem, yv, calc_second_order=False, seed=seed)
            for j, k in enumerate(names):
                rows.append({"target": t, "parameter": k, "S1": si["S1"][j],
                             "S1_conf": si["S1_conf"][j], "ST": si["ST"][j],
                             "ST_conf": si["ST_conf"][j]})
        else:
            si = morris_analyze.analyze(problem, X, yv, num_levels=4, seed=seed)
            for j, k in enumerate(names):
                rows.append({"target": t, "parameter": k, "mu_star": si["mu_star"][j],
                             "mu_star_conf": si["mu_star_conf"][j], "sigma": si["sigma"][j]})
    table = pd.DataFrame(rows)
    key = "ST" if method == "sobol" else "mu_star"
    table = table.sort_values(["target", key], ascending=[True, False]).reset_index(drop=True)
    ranking = {t: list(table[table["target"] == t]["parameter"][:5]) for t in targets}
    summary = {"method": method, "surrogate_calls": len(X), "seconds": round(wall, 2),
               "top": ranking, "invalid_rows": invalid}
    if method == "sobol":
        summary["S1_sum"] = {t: float(table[table["target"] == t]["S1"].sum())
                             for t in targets}
    folder = analysis_folder(f"sensitivity-{method}", name, write)
    if folder is not None:
        table.to_csv(folder / "indices.csv", index=False)
        lines = [f"# Global sensitivity ({method}) on the surrogate", "",
                 f"Model `{wb.name}` version {wb.version} ({wb.kind}); {len(names)} "
                 "parameters over their trained ranges; "
                 f"{len(X):,} surrogate calls in {wall:.1f} s (SALib "
                 + ("Saltelli/Sobol sampling, 95 % bootstrap intervals" if method == "sobol"
                    else "Morris, 4 levels") + ").", ""]
        for t in targets:
            sub = table[table["target"] == t]
            _bars(sub, t, method, folder / "plots" / f"{t}.png")
            extra = (f" First-order indices sum to {sub['S1'].sum():.3f}."
                     if method == "sobol" else "")
            lines += [f"## {t}", "", f"Most influential: {', '.join(ranking[t])}.{extra}", "",
                      markdown_table(sub.drop(columns="target"), ".3g"), "",
                      f"![{t}](plots/{t}.png)", ""]
        write_report(folder, lines)
    return AnalysisResult("sensitivity", summary, table, folder)


def _bars(sub: pd.DataFrame, target: str, method: str, path) -> None:
    fig = Figure(figsize=(7, 0.32 * len(sub) + 1.4), layout="constrained")
    ax = fig.subplots()
    sub = sub.iloc[::-1]
    pos = np.arange(len(sub))
    if method == "sobol":
        ax.barh(pos + 0.2, sub["ST"], 0.4, xerr=sub["ST_conf"], label="total ST")
        ax.barh(pos - 0.2, sub["S1"], 0.4, xerr=sub["S1_conf"], label="first-order S1")
        ax.set_xlabel("Sobol index (95 % interval)")
    else:
        ax.barh(pos, sub["mu_star"], 0.6, xerr=sub["mu_star_conf"], label="mu*")
        ax.plot(sub["sigma"], pos, "k|", ms=10, label="sigma")
        ax.set_xlabel("Morris mu* (95 % interval) and sigma")
    ax.set_yticks(pos, sub["parameter"], fontsize=8)
    ax.set_title(f"sensitivity of {target}")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="x")
    fig.savefig(path, dpi=110)


__all__ = ["METHODS", "EXACT", "MAX_N", "sensitivity"]
