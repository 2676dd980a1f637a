"""The plots of a calibration (matplotlib Figure, no pyplot): the corner plot, the
posterior predictive against every measured output (credible and prediction intervals
apart), the measured band spectra, and the chains."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from studies.measurements import LEVEL_OUTPUTS, UNITS

CRED = "tab:blue"
PRED = "tab:orange"


def corner(samples: pd.DataFrame, names, path, truths: dict | None = None,
           bins: int = 30) -> None:
    """The corner plot of the posterior: each parameter's histogram with its 5/50/95 %
    quantiles on the diagonal, the pairs' 2-D histograms below it.

    Parameters
    ----------
    samples : pandas.DataFrame
        Posterior samples, a column per parameter.
    names : list of str
        The parameters to plot, in order.
    path : str or pathlib.Path
        The PNG to write (its folder must exist).
    truths : dict of str to float, optional
        True values to mark in red (a synthetic test).
    bins : int
        Histogram bins per axis.
    """
    d = len(names)
    fig = Figure(figsize=(2.1 * d + 1, 2.1 * d + 1), layout="constrained")
    axes = np.atleast_2d(fig.subplots(d, d, squeeze=False))
    x = samples[list(names)].to_numpy(float)
    for i in range(d):
        for j in range(d):
            ax = axes[i, j]
            if j > i:
                ax.set_visible(False)
                continue
            if i == j:
                ax.hist(x[:, i], bins=bins, color=CRED, histtype="stepfilled", alpha=0.6)
                for q in np.quantile(x[:, i], [0.05, 0.5, 0.95]):
                    ax.axvline(q, color="k", lw=0.8, ls="--" if q != np.median(x[:, i])
                               else "-")
                ax.set_yticks([])
            else:
                ax.hist2d(x[:, j], x[:, i], bins=bins, cmap="Blues", cmin=1)
            if truths:
                if names[j] in truths:
                    ax.axvline(truths[names[j]], color="tab:red", lw=1)
                if i != j and names[i] in truths:
                    ax.axhline(truths[names[i]], color="tab:red", lw=1)
            if i == d - 1:
                ax.set_xlabel(names[j], fontsize=8)
            else:
                ax.set_xticklabels([])
            if j == 0 and i > 0:
                ax.set_ylabel(names[i], fontsize=8)
            elif j > 0:
                ax.set_yticklabels([])
            ax.tick_params(labelsize=7)
    fig.suptitle("posterior (5/50/95 % dashed" + (", truth red)" if truths else ")"))
    fig.savefig(path, dpi=90)


def predictive(table: pd.DataFrame, output: str, path, title: str = "") -> None:
    """One measured output at every point: the measurement with its 1-sigma bar, the
    predictive median, the 90 % credible interval of the model (thick, blue) and the 90 %
    prediction interval of a new measurement (thin, orange), side by side.

    For ``self_excited`` the bars are the probabilities instead (``cred_lo``: the model
    self-excited; ``pred_lo``: the rig reports it).

    Parameters
    ----------
    table : pandas.DataFrame
        The predictive table (`predictive_table`): ``point_id``, ``output``, ``measured``,
        ``sigma``, ``median``, ``cred_lo``, ``cred_hi``, ``pred_lo``, ``pred_hi``.
    output : str
        The output to plot.
    path : str or pathlib.Path
        The PNG to write (its folder must exist).
    title : str
        The title; default ``"posterior predictive: <output>"``.
    """
    t = table[table["output"] == output].reset_index(drop=True)
    fig = Figure(figsize=(max(6, 0.45 * len(t) + 2), 4), layout="constrained")
    ax = fig.subplots()
    x = np.arange(len(t))
    if output == "self_excited":
        ax.bar(x - 0.2, t["cred_lo"], 0.4, color=CRED, label="P(model self-excited)")
        ax.bar(x + 0.2, t["pred_lo"], 0.4, color=PRED, label="P(rig reports it)")
        ax.plot(x, t["measured"], "kx", ms=8, label="measured")
        ax.set_ylim(-0.05, 1.05)
    else:
        ax.vlines(x - 0.12, t["cred_lo"], t["cred_hi"], color=CRED, lw=5,
                  label="90 % credible (model)")
        ax.vlines(x + 0.12, t["pred_lo"], t["pred_hi"], color=PRED, lw=1.5,
                  label="90 % prediction (new measurement)")
        ax.plot(x, t["median"], "_", color="k", ms=14, label="predictive median")
        m = t["measured"].notna()
        ax.errorbar(x[m], t.loc[m, "measured"], yerr=t.loc[m, "sigma"], fmt="o",
                    color="tab:red", ms=4, capsize=2, label="measured +- 1 sigma")
    ax.set_xticks(x, t["point_id"].astype(str), rotation=60, fontsize=7)
    ax.set(xlabel="point", ylabel=f"{output} [{UNITS.get(output, '')}]",
           title=title or f"posterior predictive: {output}")
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=100)


def spectra(table: pd.DataFrame, path, max_points: int = 20) -> None:
    """Measured band levels of each point against the predictive (credible band filled,
    prediction band dashed).

    Parameters
    ----------
    table : pandas.DataFrame
        The predictive table (`predictive_table`); its 1/3-octave band rows are plotted and
        nothing is written when it has none.
    path : str or pathlib.Path
        The PNG to write (its folder must exist).
    max_points : int
        The most points (panels), the first in the table.
    """
    from rom.physics.bands import BAND_COLUMNS, NOMINAL_HZ

    t = table[table["output"].isin([b for b in LEVEL_OUTPUTS if b != "spl_db"])]
    points = list(dict.fromkeys(t["point_id"]))[:max_points]
    if not points:
        return
    cols = min(4, len(points))
    rows = -(-len(points) // cols)
    fig = Figure(figsize=(3.2 * cols, 2.6 * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    freq = dict(zip(BAND_COLUMNS, NOMINAL_HZ))
    for ax, pid in zip(axes, points):
        g = t[t["point_id"] == pid].copy()
        g["f"] = g["output"].map(freq)
        g = g.sort_values("f")
        ax.fill_between(g["f"], g["cred_lo"], g["cred_hi"], color=CRED, alpha=0.4)
        ax.plot(g["f"], g["pred_lo"], "--", color=PRED, lw=0.8)
        ax.plot(g["f"], g["pred_hi"], "--", color=PRED, lw=0.8)
        ax.plot(g["f"], g["measured"], "o", color="tab:red", ms=3)
        ax.set_xscale("log")
        ax.set_title(str(pid), fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes[len(points):]:
        ax.set_visible(False)
    fig.suptitle("1/3-octave bands [dB(A)]: measured (red), 90 % credible (blue), 90 % "
                 "prediction (dashed)")
    fig.savefig(path, dpi=90)


def chains(chain: np.ndarray, names, burn: int, path, walkers: int = 8) -> None:
    """The trace of each parameter's walkers, with the burn-in marked.

    Parameters
    ----------
    chain : numpy.ndarray
        Latent samples, shape (steps, walkers, D).
    names : list of str
        The D parameters.
    burn : int
        The burn-in, in steps (dashed line).
    path : str or pathlib.Path
        The PNG to write (its folder must exist).
    walkers : int
        How many walkers to draw (the first).
    """
    d = len(names)
    fig = Figure(figsize=(9, 1.6 * d + 0.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(d, 1, sharex=True, squeeze=False)).ravel()
    for j, ax in enumerate(axes):
        ax.plot(chain[:, :walkers, j], lw=0.4, alpha=0.7)
        ax.axvline(burn, color="k", ls="--", lw=0.8)
        ax.set_ylabel(names[j], fontsize=7)
        ax.tick_params(labelsize=7)
    axes[-1].set_xlabel("step (latent coordinates; burn-in dashed)")
    fig.savefig(path, dpi=90)


__all__ = ["CRED", "PRED", "corner", "predictive", "spectra", "chains"]
