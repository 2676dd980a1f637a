"""Can a student distilled from the champion replace its nonlinear runs (issue #27)? The
100,000-design query at full fidelity is the released runs of the designs near the boundary;
a network on the run-free `hybrid` inputs would answer in the screening path's time. This
labels N random designs of the default space with the champion (full fidelity: means and
p_hard), fits the champion's estimator on their hybrid inputs to those answers (first N/4,
then all N rows) and scores it on the dataset's holdout against the truth, next to the
champion and the screening student (the same estimator on the 4,000 true training rows).
The gate that decides: worst-case-noise RMSE on near-boundary stable designs <= 3 dB.

    python benchmarks/bench_distilled_student.py [--n 100000] [--epochs 80]

Needs the dataset and the champion of `make all` (ARTIFACTS_DIR); about 3 min for 100,000."""
import argparse
import copy
import time

import numpy as np
import pandas as pd
from champion import champion_or_skip, gate_figures

from data_gen.sampling import sample_designs
from rom.config import load_config
from rom.surrogate.ensemble import MLPEnsemble
from training.config import training_config
from training.data import load_training_data
from training.train import evaluate_surrogate


def scores(name: str, sur, holdout: pd.DataFrame, tc, **extra) -> dict:
    met, _ = evaluate_surrogate(sur, holdout, tc)
    return {"model": name, **extra, **gate_figures(met)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100_000, help="designs labelled by the champion")
    ap.add_argument("--epochs", type=int, default=80)
    a, _ = ap.parse_known_args()
    wb = champion_or_skip()
    if wb is None:
        return 0
    champ, student = wb.surrogate, wb.surrogate.student
    if student is None:
        print("skipped: this champion has no screening student (no hybrid inputs to distil on)")
        return 0
    cfg = load_config()
    tc = training_config(cfg)
    data = load_training_data(cfg, tc)
    pool = sample_designs(cfg.space, a.n, 101, "bench-distil", optimization=None)
    t0 = time.perf_counter()
    labels = wb.predict(pool, warn=False, with_design=False)
    print(f"{a.n:,} designs labelled by the champion in {time.perf_counter() - t0:.1f} s")
    x, _, usable, _ = student.features.transform(pool)
    y = labels[[f"{t}_mean" for t in champ.targets]].to_numpy(float)
    p_hard = labels["p_hard"].to_numpy(float)
    ok = np.flatnonzero(usable & np.isfinite(y).all(axis=1) & np.isfinite(p_hard))
    rows = [scores("champion (released runs)", champ, data.holdout, tc),
            scores("screening student (4,000 true rows)", student, data.holdout, tc)]
    for n in (len(ok) // 4, len(ok)):
        est = MLPEnsemble(**{**student.estimator.get_params(), "epochs": a.epochs,
                             "batch_size": 512, "patience": 15, "device": "cpu",
                             "progress": False})
        est.target_names = list(champ.targets)
        t0 = time.perf_counter()
        est.fit(x[ok[:n]], y[ok[:n]], p_hard[ok[:n]])  # soft labels: the champion's P(hard)
        distilled = copy.copy(student)
        distilled.estimator = est
        rows.append(scores(f"distilled on {n:,} champion answers", distilled, data.holdout, tc,
                           **{"fit [s]": round(time.perf_counter() - t0)}))
        print(rows[-1], flush=True)
    print(pd.DataFrame(rows).to_string(index=False))
    print("gate: worst RMSE near stable <= 3 dB; the hybrid inputs hold the exact margin, so "
          "margin R2 and stable accuracy are not what is in question")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
