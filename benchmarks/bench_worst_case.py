"""The worst-case levels of the default query against predict(spectrum=True) (issue #27,
studies.workbench.worst_from_rest), on the dataset's holdout: RMSE on all, self-excited and
near-boundary stable designs, and the 90 % coverage, both queries in one run.

    python benchmarks/bench_worst_case.py

Needs the dataset and the champion of `make all` (ARTIFACTS_DIR); about 20 s."""
import numpy as np
import pandas as pd
from champion import champion_or_skip

from rom.config import load_config
from training.config import training_config
from training.data import load_training_data
from training.scoring import regression_metrics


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
            y, mean, sd = (a.to_numpy(float) for a in (hold[t], pred[f"{t}_mean"],
                                                        pred[f"{t}_std"]))
            ok = np.isfinite(mean)
            met = {name: regression_metrics(y[sel & ok], mean[sel & ok], sd[sel & ok])
                   for name, sel in parts.items()}
            rows.append({"query": query, "target": t,
                         **{f"RMSE {name} [dB]": round(m["rmse"], 2) for name, m in met.items()},
                         "cov90": round(met["all"]["coverage90"], 3)})
    print(pd.DataFrame(rows).to_string(index=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
