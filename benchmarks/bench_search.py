"""Surrogate route against the direct route: the same objective and spec optimised by Optuna
(TPE, same seed) on the surrogate (then top-k verified) and directly on the physics (each
trial verified like a candidate: envelope, spec, opening transient).

    python benchmarks/bench_search.py [--trials 200] [--batch 8]

Prints the best verified objective of both routes and the physics simulations each spent.
Needs a champion (`make train`).
"""
import argparse
import os
import sys
import tempfile
import time

import numpy as np
import pandas as pd
from champion import champion_or_skip

from studies.search.config import SearchConfig
from studies.search.runner import make_problem, optimize
from studies.search.verify import verify_physics
from studies.spec import SpecConfig


def direct(prob, trials: int, batch: int):
    import optuna

    sc, bounds = prob.sc, prob.bounds
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=sc.seed,
                                                                   multivariate=True))
    best, sims = np.inf, 0
    done = 0
    while done < trials:
        ts = [study.ask() for _ in range(min(batch, trials - done))]
        geoms = pd.DataFrame([{p: t.suggest_float(p, *bounds[p]) for p in sc.parameters}
                              for t in ts])
        figs, _ = verify_physics(prob.designs(geoms), prob)
        sims += len(ts) * sc.envelope.n
        for t, f in zip(ts, figs):
            t.set_constraint("spec", 0.0 if f["feasible"] else float(len(f["failures"])))
            obj = f["objective_db"] if f["objective_db"] is not None else 200.0
            study.tell(t, obj)
            if f["feasible"]:
                best = min(best, obj)
        done += len(ts)
        print(f"  direct: {done}/{trials} trials, best feasible {best:.2f} dB", flush=True)
    return best, sims


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--batch", type=int, default=8)
    a, _ = ap.parse_known_args()
    wb = champion_or_skip()
    if wb is None:
        return 0
    sc = SearchConfig(n_trials=a.trials)
    prob = make_problem(wb, sc, SpecConfig())
    os.environ["ARTIFACTS_DIR"] = tempfile.mkdtemp(prefix="bench-search-")
    t0 = time.perf_counter()
    r = optimize(wb, n_trials=a.trials, sc=sc, study="bench", write=False)
    t_sur = time.perf_counter() - t0
    sur_best = r.verified["objective_db"]
    sur_sims = r.physics_simulations["search"] + r.physics_simulations["verification"]
    print(f"surrogate route: {a.trials} trials in {t_sur:.0f} s; best verified objective "
          f"{sur_best:.2f} dB; physics simulations: {r.physics_simulations['search']} at "
          f"search time + {r.physics_simulations['verification']} verification")
    t0 = time.perf_counter()
    dir_best, dir_sims = direct(prob, a.trials, a.batch)
    t_dir = time.perf_counter() - t0
    print(f"direct route: {a.trials} trials in {t_dir:.0f} s; best verified objective "
          f"{dir_best:.2f} dB; physics simulations {dir_sims}")
    print(f"surrogate - direct = {sur_best - dir_best:+.2f} dB (aim <= +0.5 dB); physics "
          f"simulations direct / surrogate (verification included) = "
          f"{dir_sims / max(sur_sims, 1):.1f}x (aim >= 20x); wall {t_dir / t_sur:.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
