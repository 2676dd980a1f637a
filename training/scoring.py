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
    y, mean, std = (np.asarray(a, dtype=float) for a in (y, mean, std))
    return {"r2": float(r2_score(y, mean)), "rmse": float(np.sqrt(np.mean((y - mean) ** 2))),
            "mae": float(mean_absolute_error(y, mean)),
            # an exact column (std 0: Surrogate.exact_targets) has no interval to cover
            "coverage90": (float("nan") if len(std) and (std == 0).all()
                           else float(np.mean(np.abs(y - mean) <= Z90 * std)))}


def surrogate_metrics(pred: pd.DataFrame, truth: pd.DataFrame, targets,
                      band_halfwidth: float = 0.1) -> dict:
    """Metrics of predictions `pred` (Surrogate.predict columns) against dataset rows `truth`
    (same order). Rows the surrogate could not featurize count as `unpredicted`."""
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
    designs, where hard excitation lives; base rates."""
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
    """Predicted against observed frequency in equal-width bins of predicted probability."""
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
    """One comparison-table row."""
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
