"""Holdout metrics of a surrogate: per regression target R2, RMSE, MAE and the coverage of the
90 % predictive interval, and the RMSE on the near-boundary designs (|margin| < band) and on
the near-boundary stable ones; RMSE of the margin in the deciding band; accuracy, balanced
accuracy and Brier score of `stable`; Brier score, AUC and reliability of `p_hard`."""

from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn.metrics import (
    accuracy_score,
    balanced_accuracy_score,
    brier_score_loss,
    mean_absolute_error,
    r2_score,
    roc_auc_score,
)

from rom.surrogate.estimator import Z90


def regression_metrics(y, mean, std) -> dict[str, float]:
    """R2, RMSE, MAE and the coverage of the 90 % interval of one target's predictions.

    Parameters
    ----------
    y : array-like
        The simulated values.
    mean, std : array-like
        The predictive mean and standard deviation, in the target's unit.

    Returns
    -------
    dict of str to float
        ``r2``, ``rmse``, ``mae`` and ``coverage90`` (the share of ``|y - mean|`` within
        ``Z90 * std``; NaN for an exact column, std 0 everywhere).

    Examples
    --------
    >>> from training.scoring import regression_metrics
    >>> m = regression_metrics([1.0, 2.0, 3.0], [1.1, 1.9, 3.0], [0.1, 0.1, 0.1])
    >>> round(m["r2"], 3), round(m["rmse"], 3), m["coverage90"]
    (0.99, 0.082, 1.0)
    """
    y, mean, std = (np.asarray(a, dtype=float) for a in (y, mean, std))
    return {"r2": float(r2_score(y, mean)), "rmse": float(np.sqrt(np.mean((y - mean) ** 2))),
            "mae": float(mean_absolute_error(y, mean)),
            # an exact column (std 0: Surrogate.exact_targets) has no interval to cover
            "coverage90": (float("nan") if len(std) and (std == 0).all()
                           else float(np.mean(np.abs(y - mean) <= Z90 * std)))}


def surrogate_metrics(pred: pd.DataFrame, truth: pd.DataFrame, targets,
                      band_halfwidth: float = 0.1) -> dict:
    """Metrics of predictions `pred` (Surrogate.predict columns) against dataset rows `truth`
    (same order). Rows the surrogate could not featurize count as `unpredicted`.

    Parameters
    ----------
    pred : pandas.DataFrame
        ``<target>_mean`` and ``<target>_std`` per target, ``p_stable``, optionally
        ``p_hard``.
    truth : pandas.DataFrame
        The dataset rows: the targets (``stability_margin`` among them), optionally
        ``hard_excited``.
    targets : sequence of str
        The regression targets; ``stability_margin`` must be one.
    band_halfwidth : float
        Half-width of the deciding band of the margin: ``rmse_near`` is over
        ``|margin| < band_halfwidth``, ``band_rmse`` over ``|margin| <= band_halfwidth``.

    Returns
    -------
    dict
        ``n``, ``unpredicted``; per target ``regression_metrics`` with ``rmse_near``,
        ``rmse_near_stable`` and ``max_abs_near_stable`` (the margin's also ``band_rmse``
        and ``band_n``); ``near`` (n, n_stable); ``stable`` (accuracy, balanced_accuracy,
        brier); ``hard`` (``hard_metrics``) when both sides have p_hard.

    Examples
    --------
    >>> import pandas as pd
    >>> from training.scoring import surrogate_metrics
    >>> truth = pd.DataFrame({"stability_margin": [-0.2, 0.05, 0.3, 0.08]})
    >>> pred = pd.DataFrame({"stability_margin_mean": [-0.18, 0.02, 0.31, 0.1],
    ...                      "stability_margin_std": [0.02] * 4,
    ...                      "p_stable": [0.1, 0.6, 0.99, 0.8]})
    >>> m = surrogate_metrics(pred, truth, ["stability_margin"])
    >>> m["n"], m["near"], m["stable"]["accuracy"]
    (4, {'n': 2, 'n_stable': 2}, 1.0)
    """
    ok = pred[[f"{t}_mean" for t in targets]].notna().all(axis=1).to_numpy()
    out: dict = {"n": int(ok.sum()), "unpredicted": int((~ok).sum())}
    t = truth.loc[ok].reset_index(drop=True)
    p = pred.loc[ok].reset_index(drop=True)
    margin = t["stability_margin"].to_numpy(float)
    near = np.abs(margin) < band_halfwidth
    near_stable = near & (margin > 0)
    for name in targets:
        out[name] = regression_metrics(t[name], p[f"{name}_mean"], p[f"{name}_std"])
        err = t[name].to_numpy(float) - p[f"{name}_mean"].to_numpy(float)
        out[name]["rmse_near"] = _rmse(err[near])
        out[name]["rmse_near_stable"] = _rmse(err[near_stable])
        out[name]["max_abs_near_stable"] = (float(np.abs(err[near_stable]).max())
                                            if near_stable.any() else float("nan"))
    out["near"] = {"n": int(near.sum()), "n_stable": int(near_stable.sum())}
    band = np.abs(margin) <= band_halfwidth
    mm = p["stability_margin_mean"].to_numpy(float)
    out["stability_margin"]["band_rmse"] = (float(np.sqrt(np.mean((mm[band] - margin[band])
                                                                  ** 2))) if band.any()
                                            else float("nan"))
    out["stability_margin"]["band_n"] = int(band.sum())
    label = margin > 0
    prob = np.clip(p["p_stable"].to_numpy(float), 0, 1)
    out["stable"] = {"accuracy": float(accuracy_score(label, prob > 0.5)),
                     "balanced_accuracy": float(balanced_accuracy_score(label, prob > 0.5)),
                     "brier": float(brier_score_loss(label, prob))}
    if "p_hard" in p.columns and "hard_excited" in t.columns:
        out["hard"] = hard_metrics(t["hard_excited"].fillna(False).astype(bool).to_numpy(),
                                   p["p_hard"].to_numpy(float), near_stable)
    return out


def _rmse(err: np.ndarray) -> float:
    return float(np.sqrt(np.mean(err**2))) if len(err) else float("nan")


def hard_metrics(label: np.ndarray, prob: np.ndarray, near_stable: np.ndarray) -> dict:
    """Brier score, AUC and log loss of p_hard; the same Brier on the near-boundary stable
    designs, where hard excitation lives; base rates.

    Parameters
    ----------
    label : numpy.ndarray of bool
        Whether each design is hard-excited (simulated).
    prob : numpy.ndarray of float
        The predicted p_hard (clipped to [0, 1]).
    near_stable : numpy.ndarray of bool
        The near-boundary stable designs.

    Returns
    -------
    dict
        n_hard, base_rate, brier, brier_base_rate (the Brier of the base rate), auc,
        log_loss, brier_near_stable, auc_near_stable, n_hard_near_stable; an AUC is NaN
        where one class is absent.

    Examples
    --------
    >>> import numpy as np
    >>> from training.scoring import hard_metrics
    >>> m = hard_metrics(np.array([False, True, True, False]), np.array([0.1, 0.9, 0.6, 0.2]),
    ...                  np.array([True, True, False, False]))
    >>> m["n_hard"], m["auc"], round(m["brier"], 3)
    (2, 1.0, 0.055)
    """
    prob = np.clip(prob, 0, 1)
    both = label.any() and not label.all()
    ns_both = label[near_stable].any() and not label[near_stable].all()
    eps = 1e-6
    return {"n_hard": int(label.sum()), "base_rate": float(label.mean()),
            "brier": float(brier_score_loss(label, prob)),
            "brier_base_rate": float(brier_score_loss(label, np.full(len(label),
                                                                     label.mean()))),
            "auc": float(roc_auc_score(label, prob)) if both else float("nan"),
            "log_loss": float(-np.mean(label * np.log(prob + eps)
                                       + (1 - label) * np.log(1 - prob + eps))),
            "brier_near_stable": (float(brier_score_loss(label[near_stable],
                                                         prob[near_stable]))
                                  if near_stable.any() else float("nan")),
            "auc_near_stable": (float(roc_auc_score(label[near_stable], prob[near_stable]))
                                if ns_both else float("nan")),
            "n_hard_near_stable": int(label[near_stable].sum())}


def reliability_table(label: np.ndarray, prob: np.ndarray, bins: int = 10) -> pd.DataFrame:
    """Predicted against observed frequency in equal-width bins of predicted probability.

    Parameters
    ----------
    label : array-like of bool
        The observed outcomes.
    prob : array-like of float
        The predicted probabilities (clipped to [0, 1]).
    bins : int
        Equal-width bins on [0, 1].

    Returns
    -------
    pandas.DataFrame
        One row per non-empty bin: ``bin`` ("lo-hi"), ``n``, ``mean predicted``,
        ``observed``.

    Examples
    --------
    >>> from training.scoring import reliability_table
    >>> reliability_table([False, True, True, False], [0.05, 0.95, 0.85, 0.15], bins=2)
           bin  n  mean predicted  observed
    0  0.0-0.5  2             0.1       0.0
    1  0.5-1.0  2             0.9       1.0
    """
    prob = np.clip(np.asarray(prob, float), 0, 1)
    label = np.asarray(label, bool)
    edges = np.linspace(0, 1, bins + 1)
    k = np.clip(np.digitize(prob, edges[1:-1]), 0, bins - 1)
    rows = []
    for b in range(bins):
        sel = k == b
        if sel.any():
            rows.append({"bin": f"{edges[b]:.1f}-{edges[b + 1]:.1f}", "n": int(sel.sum()),
                         "mean predicted": float(prob[sel].mean()),
                         "observed": float(label[sel].mean())})
    return pd.DataFrame(rows)


def flat_row(variant: str, metrics: dict, targets) -> dict:
    """One comparison-table row.

    Parameters
    ----------
    variant : str
        The variant (``"<estimator>:<inputs>"``).
    metrics : dict
        ``surrogate_metrics``'s result.
    targets : sequence of str
        The regression targets.

    Returns
    -------
    dict
        variant, n, per target "R2", "RMSE", "cov90", the margin's band RMSE, the stable
        accuracy, balanced accuracy and Brier, per target "RMSE near" and "RMSE near
        stable", and the p_hard Brier and AUC when scored.

    Examples
    --------
    >>> import pandas as pd
    >>> from training.scoring import flat_row, surrogate_metrics
    >>> truth = pd.DataFrame({"stability_margin": [-0.2, 0.05, 0.3, 0.08]})
    >>> pred = pd.DataFrame({"stability_margin_mean": [-0.18, 0.02, 0.31, 0.1],
    ...                      "stability_margin_std": [0.02] * 4,
    ...                      "p_stable": [0.1, 0.6, 0.99, 0.8]})
    >>> row = flat_row("ensemble:params", surrogate_metrics(pred, truth, ["stability_margin"]),
    ...                ["stability_margin"])
    >>> row["variant"], row["n"], row["stable acc"]
    ('ensemble:params', 4, 1.0)
    """
    row = {"variant": variant, "n": metrics["n"]}
    for t in targets:
        row[f"{t} R2"] = metrics[t]["r2"]
        row[f"{t} RMSE"] = metrics[t]["rmse"]
        row[f"{t} cov90"] = metrics[t]["coverage90"]
    row["margin RMSE |m|<0.1"] = metrics["stability_margin"]["band_rmse"]
    row["stable acc"] = metrics["stable"]["accuracy"]
    row["stable bal acc"] = metrics["stable"]["balanced_accuracy"]
    row["stable Brier"] = metrics["stable"]["brier"]
    for t in targets:
        row[f"{t} RMSE near"] = metrics[t]["rmse_near"]
        row[f"{t} RMSE near stable"] = metrics[t]["rmse_near_stable"]
    if "hard" in metrics:
        row["p_hard Brier"] = metrics["hard"]["brier"]
        row["p_hard Brier near stable"] = metrics["hard"]["brier_near_stable"]
        row["p_hard AUC"] = metrics["hard"]["auc"]
    return row


__all__ = ["regression_metrics", "surrogate_metrics", "hard_metrics", "reliability_table",
           "flat_row"]
