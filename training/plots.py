"""Plots of a trained surrogate (matplotlib Figure objects, no pyplot state)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from rom.schema import OUTPUT_UNITS as UNITS
from rom.surrogate.estimator import Z90


def parity_and_residuals(pred: pd.DataFrame, truth: pd.DataFrame, targets, path: Path) -> Path:
    """Top row: predicted against simulated, with 90 % error bars; bottom: residual / std.

    Parameters
    ----------
    pred : pandas.DataFrame
        ``Surrogate.predict`` columns: ``<target>_mean`` and ``<target>_std`` per target.
    truth : pandas.DataFrame
        The dataset rows, in the same order.
    targets : sequence of str
        The targets, one column of panels each.
    path : path-like
        The PNG to write.

    Returns
    -------
    pathlib.Path
        `path`.

    Examples
    --------
    >>> from training.plots import parity_and_residuals
    >>> parity_and_residuals(pred, holdout, ["stability_margin"], "parity.png")  # doctest: +SKIP
    'parity.png'
    """
    fig = Figure(figsize=(4 * len(targets), 7.5), layout="constrained")
    axes = fig.subplots(2, len(targets), squeeze=False)
    for j, t in enumerate(targets):
        y = truth[t].to_numpy(float)
        mu = pred[f"{t}_mean"].to_numpy(float)
        sd = pred[f"{t}_std"].to_numpy(float)
        ok = np.isfinite(mu) & np.isfinite(y)
        ax = axes[0, j]
        ax.errorbar(y[ok], mu[ok], yerr=Z90 * sd[ok], fmt=".", ms=2, alpha=0.4, lw=0.5)
        lo, hi = np.nanmin(y), np.nanmax(y)
        pad = 0.08 * (hi - lo if hi > lo else 1.0)
        ax.plot([lo, hi], [lo, hi], "k--", lw=1)
        # the axes follow the data, not the widest error bar (a few +-100 dB intervals of
        # designs near a band edge would squash everything else)
        ax.set_xlim(lo - pad, hi + pad)
        ax.set_ylim(min(lo, np.nanmin(mu[ok])) - pad, max(hi, np.nanmax(mu[ok])) + pad)
        rmse = float(np.sqrt(np.mean((mu[ok] - y[ok]) ** 2))) if ok.any() else np.nan
        ax.set(xlabel=f"simulated {t} [{UNITS.get(t, '')}]", ylabel="predicted (90 % bars)",
               title=f"{t}: RMSE {rmse:.3g}")
        ax = axes[1, j]
        if ok.any() and (sd[ok] == 0).all():  # an exact column: no spread to scale by
            ax.text(0.5, 0.5, f"{t}: the exact ROM value (std 0)", ha="center",
                    transform=ax.transAxes)
            ax.set_axis_off()
            continue
        ax.scatter(mu[ok], (y[ok] - mu[ok]) / np.maximum(sd[ok], 1e-12), s=3, alpha=0.4)
        ax.axhline(Z90, color="r", lw=0.8)
        ax.axhline(-Z90, color="r", lw=0.8)
        ax.set(xlabel=f"predicted {t}", ylabel="residual / std", ylim=(-6, 6))
    fig.savefig(path, dpi=110)
    return path


def learning_curve(rows: list[dict], path: Path, gates: dict | None = None) -> Path:
    """Holdout metrics against training size.

    Parameters
    ----------
    rows : list of dict
        One per training size: ``n_train`` and any of "stability_margin R2",
        "oaspl_proxy_db R2", "stable acc" (one panel each).
    path : path-like
        The PNG to write.
    gates : dict, optional
        Metric -> gate, drawn as a dashed line on its panel.

    Returns
    -------
    pathlib.Path
        `path`.

    Examples
    --------
    >>> from training.plots import learning_curve
    >>> rows = [{"n_train": 500, "stable acc": 0.90}, {"n_train": 1000, "stable acc": 0.93}]
    >>> learning_curve(rows, "curve.png", gates={"stable acc": 0.92})  # doctest: +SKIP
    'curve.png'
    """
    df = pd.DataFrame(rows)
    cols = [c for c in ("stability_margin R2", "oaspl_proxy_db R2", "stable acc")
            if c in df.columns]
    fig = Figure(figsize=(5 * len(cols), 3.8), layout="constrained")
    axes = fig.subplots(1, len(cols), squeeze=False)[0]
    from matplotlib.ticker import NullFormatter

    for ax, c in zip(axes, cols):
        ax.semilogx(df["n_train"], df[c], "o-")
        ax.set_xticks(df["n_train"], [f"{n:,}" for n in df["n_train"]], rotation=30)
        ax.xaxis.set_minor_formatter(NullFormatter())
        if gates and c in gates:
            ax.axhline(gates[c], color="r", ls="--", lw=1, label=f"gate {gates[c]}")
            ax.legend()
        ax.set(xlabel="training designs", ylabel=c, title=c)
        ax.grid(True, which="both", alpha=0.3)
    fig.savefig(path, dpi=110)
    return path


def nightly_rounds(df: pd.DataFrame, path: Path) -> Path:
    """Holdout metrics of champion and challenger across nightly rounds.

    Parameters
    ----------
    df : pandas.DataFrame
        One row per round (``write_nightly_report``'s table): ``round``, ``promoted``, and
        the champion's and challenger's margin band RMSE, stable accuracy and OASPL RMSE.
    path : path-like
        The PNG to write.

    Returns
    -------
    pathlib.Path
        `path`.

    Examples
    --------
    >>> from training.plots import nightly_rounds
    >>> nightly_rounds(rounds, "rounds.png")  # doctest: +SKIP
    'rounds.png'
    """
    pairs = [("margin RMSE |m|<0.1", "champion margin RMSE |m|<0.1",
              "challenger margin RMSE |m|<0.1"),
             ("stable acc", "champion stable acc", "challenger stable acc"),
             ("OASPL RMSE [dB]", "champion OASPL RMSE", "challenger OASPL RMSE")]
    fig = Figure(figsize=(14, 3.8), layout="constrained")
    axes = fig.subplots(1, 3)
    for ax, (title, a, b) in zip(axes, pairs):
        ax.plot(df["round"], df[a], "o-", label="champion")
        ax.plot(df["round"], df[b], "s--", label="challenger")
        promoted = df["promoted"].to_numpy(bool)
        ax.scatter(df["round"][promoted], df[b][promoted], s=90, facecolors="none",
                   edgecolors="C2", label="promoted")
        ax.set(xlabel="round", title=title)
        ax.legend()
    fig.savefig(path, dpi=110)
    return path


def reliability(table: pd.DataFrame, path: Path, title: str = "p_hard") -> Path:
    """Reliability (calibration) diagram: observed frequency against mean predicted
    probability per bin, marker area by count.

    Parameters
    ----------
    table : pandas.DataFrame
        ``training.scoring.reliability_table``'s bins: n, mean predicted, observed.
    path : path-like
        The PNG to write.
    title : str
        The probability's name, for the labels.

    Returns
    -------
    pathlib.Path
        `path`.

    Examples
    --------
    >>> from training.plots import reliability
    >>> from training.scoring import reliability_table
    >>> table = reliability_table([False, True, True, False], [0.05, 0.95, 0.85, 0.15])
    >>> reliability(table, "reliability.png")  # doctest: +SKIP
    'reliability.png'
    """
    fig = Figure(figsize=(4.8, 4.5), layout="constrained")
    ax = fig.subplots()
    ax.plot([0, 1], [0, 1], "k--", lw=1, label="perfectly calibrated")
    if len(table):
        ax.scatter(table["mean predicted"], table["observed"],
                   s=20 + 200 * table["n"] / table["n"].max(), alpha=0.7, label="holdout bins")
        ax.plot(table["mean predicted"], table["observed"], "-", lw=0.8)
        for _, r in table.iterrows():
            ax.annotate(str(int(r["n"])), (r["mean predicted"], r["observed"]), fontsize=7,
                        xytext=(4, -8), textcoords="offset points")
    ax.set(xlabel=f"predicted {title}", ylabel="observed frequency", xlim=(0, 1),
           ylim=(-0.02, 1.02), title=f"reliability of {title} (n per bin)")
    ax.legend(loc="upper left")
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=110)
    return path


__all__ = ["parity_and_residuals", "learning_curve", "nightly_rounds", "reliability"]
