"""The worst-case levels of the default query against predict(spectrum=True) (issue #27,
studies.workbench.worst_from_rest), on the dataset's holdout: RMSE on all, self-excited and
near-boundary stable designs, and the 90 % coverage, both queries in one run.

    python benchmarks/bench_worst_case.py

Needs the dataset and the champion of `make all` (ARTIFACTS_DIR); about 20 s."""
import numpy as np
import pandas as pd
from champion import champion_or_skip

from rom.config import load_config
from rom.surrogate.estimator import Z90
from training.config import training_config
from training.train import load_training_data


def main():
    wb = champion_or_skip()
    if wb is None:
        return 0
    if not wb.has_spectrum or "oaspl_worst_db" not in wb.targets:
        print("skipped: this champion has no spectrum model or no worst-case targets")
        return 0
    cfg = load_config()
    hold = load_training_data(cfg, training_config(cfg)).holdout
    margin = hold["stability_margin"].to_numpy(float)
    parts = {"all": np.ones(len(hold), bool),
             "self-excited": hold["self_excited"].fillna(False).astype(bool).to_numpy(),
             "near-boundary stable": (margin > 0) & (margin < 0.1)}
    rows = []
    for query, kw in (("default", {}), ("spectrum=True", {"spectrum": True})):
        pred = wb.predict(hold, warn=False, **kw)
        for t in ("oaspl_worst_db", "band_worst_db"):
            if f"{t}_mean" not in pred:
                continue
            err = hold[t].to_numpy(float) - pred[f"{t}_mean"].to_numpy(float)
            sd = pred[f"{t}_std"].to_numpy(float)
            row = {"query": query, "target": t}
            for name, sel in parts.items():
                row[f"RMSE {name} [dB]"] = round(float(np.sqrt(np.nanmean(err[sel] ** 2))), 2)
            row["cov90"] = round(float(np.nanmean(np.abs(err) <= Z90 * sd)), 3)
            rows.append(row)
    print(pd.DataFrame(rows).to_string(index=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
