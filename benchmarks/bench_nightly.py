"""Active learning against plain LHS: from a 1,000-design start (the first rows of the default
dataset's training split), three rounds of 500 designs chosen by the nightly rule against three
rounds of 500 fresh LHS designs; holdout RMSE of stability_margin near the boundary
(|margin| < 0.05) and stable accuracy, round by round.

    python benchmarks/bench_nightly.py [--inputs params] [--start 1000] [--rounds 3] [--n 500]
                                       [--repeats 3]
"""
import argparse
import json
import sys
import time
from dataclasses import replace

import numpy as np
import pandas as pd

from data_gen.generate import load_dataset
from data_gen.sampling import sample_designs
from data_gen.store import DatasetError, DatasetStore
from rom.config import load_config
from rom.design import DESIGN_COLUMNS
from rom.evaluation import evaluate
from training.acquisition import select_designs
from training.config import training_config
from training.train import evaluate_surrogate, fit_surrogate


def figures(sur, hold, tc):
    m, pred = evaluate_surrogate(sur, hold, tc)
    y = hold["stability_margin"].to_numpy(float)
    mu = pred["stability_margin_mean"].to_numpy(float)
    near = np.abs(y) < 0.05
    return {"near_rmse": float(np.sqrt(np.mean((mu[near] - y[near]) ** 2))),
            "near_n": int(near.sum()), "accuracy": m["stable"]["accuracy"]}


def simulate(frame, cfg):
    sim = cfg.simulation
    rows = evaluate(frame[list(DESIGN_COLUMNS)], method=sim.method, t_end_s=sim.t_end_s,
                    free_run_s=sim.free_run_s)
    rows.insert(0, "sample_id", frame["sample_id"].to_numpy())
    return rows[rows["status"] == "ok"]


def one_repeat(rep, a, cfg, tc, base, hold, space, variant) -> list[dict]:
    """Start model, then `a.rounds` rounds of each arm; seeds shifted by the repeat."""
    sur0 = fit_surrogate(variant, base, space, tc, progress=False)
    start = figures(sur0, hold, tc)
    print(f"[repeat {rep}] start ({len(base)} designs, {variant}): near-boundary margin RMSE "
          f"{start['near_rmse']:.4f} (n={start['near_n']}), stable accuracy "
          f"{start['accuracy']:.4f}", flush=True)
    arms = {"active": (base, sur0), "lhs": (base, sur0)}
    rows = [{"repeat": rep, "round": 0, "arm": arm, "designs": len(base), **start}
            for arm in arms]
    for r in range(1, a.rounds + 1):
        for arm, (data, sur) in arms.items():
            if arm == "active":
                pool = sample_designs(cfg.space, a.pool, 9000 + 100 * rep + r, f"al{rep}-{r}",
                                      optimization=None)
                new = select_designs(sur, pool, a.n)
            else:
                new = sample_designs(cfg.space, a.n, 8000 + 100 * rep + r, f"lhs{rep}-{r}")
            data = pd.concat([data, simulate(new, cfg)], ignore_index=True)
            sur = fit_surrogate(variant, data, space, tc, progress=False)
            f = figures(sur, hold, tc)
            arms[arm] = (data, sur)
            rows.append({"repeat": rep, "round": r, "arm": arm, "designs": len(data), **f})
            print(f"[repeat {rep}] round {r} {arm:>6}: {len(data)} designs, near-boundary "
                  f"margin RMSE {f['near_rmse']:.4f}, stable accuracy {f['accuracy']:.4f}",
                  flush=True)
    return rows


def main():
    ap = argparse.ArgumentParser()
    # params only: a hybrid model's margin is the exact linearization (std 0), so its margin
    # RMSE and stable accuracy are 0 and 1 by construction whatever the data
    ap.add_argument("--inputs", default="params", choices=["params"])
    ap.add_argument("--start", type=int, default=1000)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--pool", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=3,
                    help="repeats with other sampling and training seeds")
    a, _ = ap.parse_known_args()
    cfg = load_config()
    tc = training_config(cfg)
    try:
        train = load_dataset("default", "train")
        hold = load_dataset("default", "holdout")
    except DatasetError as exc:
        print(f"skipped: {exc}")
        return 0
    space = DatasetStore("default").read_manifest()["config"]["space"]
    base = train[train["sample_id"].str.startswith("train-")].iloc[:a.start]
    base = base[base["status"] == "ok"]
    hold = hold[hold["status"] == "ok"].reset_index(drop=True)
    variant = f"ensemble:{a.inputs}"
    t0 = time.perf_counter()
    rows = []
    for rep in range(a.repeats):
        rows += one_repeat(rep, a, cfg, replace(tc, seed=tc.seed + rep), base, hold, space,
                           variant)
    df = pd.DataFrame(rows)
    table = df.groupby(["round", "arm"])[["near_rmse", "accuracy"]].agg(["mean", "std"])
    print(f"\nover {a.repeats} repeats (sampling and training seeds), mean and std:")
    print(table.unstack("arm").round(4).to_string())
    wins = (df.pivot_table(index=["repeat", "round"], columns="arm", values="near_rmse")
            .query("round > 0"))
    print(f"active-learning near-boundary RMSE below LHS in {int((wins.active < wins.lhs).sum())}"
          f" of {len(wins)} (repeat, round) pairs")
    print(f"wall {time.perf_counter() - t0:.0f} s")
    print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
