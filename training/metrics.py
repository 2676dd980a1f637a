"""Holdout metrics of a surrogate: per regression target R2, RMSE, MAE and the coverage of the
90 % predictive interval; RMSE of the margin in the deciding band; accuracy, balanced accuracy
and Brier score of `stable`."""

from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn.metrics import (
    accuracy_score,
    balanced_accuracy_score,
    brier_score_loss,
    mean_absolute_error,
    r2_score,
)

Z90 = 1.6448536269514722  # the 95th percentile of N(0, 1): a two-sided 90 % interval


def regression_metrics(y, mean, std) -> dict[str, float]:
    y, mean, std = (np.asarray(a, dtype=float) for a in (y, mean, std))
    return {"r2": float(r2_score(y, mean)), "rmse": float(np.sqrt(np.mean((y - mean) ** 2))),
            "mae": float(mean_absolute_error(y, mean)),
            "coverage90": float(np.mean(np.abs(y - mean) <= Z90 * std))}


def surrogate_metrics(pred: pd.DataFrame, truth: pd.DataFrame, targets,
                      band_halfwidth: float = 0.1) -> dict:
    """Metrics of predictions `pred` (Surrogate.predict columns) against dataset rows `truth`
    (same order). Rows the surrogate could not featurize count as `unpredicted`."""
    ok = pred[f"{targets[0]}_mean"].notna().to_numpy()
    out: dict = {"n": int(ok.sum()), "unpredicted": int((~ok).sum())}
    t = truth.loc[ok].reset_index(drop=True)
    p = pred.loc[ok].reset_index(drop=True)
    for name in targets:
        out[name] = regression_metrics(t[name], p[f"{name}_mean"], p[f"{name}_std"])
    margin = t["stability_margin"].to_numpy(float)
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
    return out


def flat_row(variant: str, metrics: dict, targets) -> dict:
    """One comparison-table row."""
    row = {"variant": variant, "n": metrics["n"]}
    for t in targets:
        row[f"{t} R2"] = metrics[t]["r2"]
        row[f"{t} RMSE"] = metrics[t]["rmse"]
        row[f"{t} cov90"] = metrics[t]["coverage90"]
    row["margin band RMSE"] = metrics["stability_margin"]["band_rmse"]
    row["stable acc"] = metrics["stable"]["accuracy"]
    row["stable bal acc"] = metrics["stable"]["balanced_accuracy"]
    row["stable Brier"] = metrics["stable"]["brier"]
    return row
