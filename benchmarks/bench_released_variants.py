"""What cheaper `released` inputs would cost in accuracy (issue #27): the 100,000-design query
at full fidelity is the two 80 ms runs of every design with 0 < margin < 0.1, so this measures
run plans with fewer or shorter runs, one after the other on the same data:
- the feature time on 20,000 random designs of the default space (x 5 for 100,000),
- the holdout figures of the `ensemble:released` variant refitted on those inputs (the gates:
  worst-case-noise RMSE on near-boundary stable designs <= 3 dB, margin R2 >= 0.99, OASPL R2
  >= 0.97, stable accuracy >= 0.98; p_hard's Brier score there, which the search reads),
and, for a first tier that skips the runs, the champion against its screening student per
design (the student where it is sure: P(hard) outside [lo, 1 - lo] and its worst-noise std
below a limit): the share of band designs that still run and the near-stable RMSE.

    python benchmarks/bench_released_variants.py [--plans base,on40] [--no-gate]

Needs the dataset and the champion of `make all` (ARTIFACTS_DIR); prints a table."""
import argparse
import time

import numpy as np
import pandas as pd
from champion import champion_or_skip, gate_figures

import rom.surrogate.features as features
from data_gen.sampling import sample_designs
from rom.batch import prepare
from rom.config import load_config
from rom.physics.acoustics import SAMPLE_RATE_HZ, psd
from rom.physics.attractors import released_state
from rom.physics.stability import linearize
from rom.solvers import integrate_fast
from rom.surrogate.released import (
    RELEASED_FEATURES,
    RUN_CHUNK,
    level_features,
    swing_features,
)
from training.config import training_config
from training.data import load_training_data
from training.train import evaluate_surrogate, fit_surrogate

# band: the margin below which designs run; off/on: the ripple-off / ripple-on run's length
# [s] (None: not run); the ripple-on levels are read over its last half (at most 40 ms)
PLANS = {
    "base": {"band": 0.10, "off": 0.08, "on": 0.08},  # today's inputs, computed here
    "band 0.05": {"band": 0.05, "off": 0.08, "on": 0.08},
    "both 40 ms": {"band": 0.10, "off": 0.04, "on": 0.04},
    "ripple-on 80 ms only": {"band": 0.10, "off": None, "on": 0.08},
    "ripple-on 40 ms only": {"band": 0.10, "off": None, "on": 0.04},
    "band 0.05 + ripple-on 40 ms only": {"band": 0.05, "off": None, "on": 0.04},
}


def planned_features(plan: dict):
    """A released_features() stand-in that runs `plan` (zeros where it runs nothing), its
    features read as rom.surrogate.released reads them."""
    def released(p, lin, spectral=False):
        out = {k: np.zeros(p.n) for k in RELEASED_FEATURES}
        near = np.flatnonzero(lin.eq.converged & (lin.margin > 0) & (lin.margin < plan["band"]))
        fs = SAMPLE_RATE_HZ
        for s in range(0, len(near), RUN_CHUNK):
            rows = near[s:s + RUN_CHUNK]
            q, eq = p.take(rows), lin.eq.take(rows)
            for ripple, t1 in ((False, plan["off"]), (True, plan["on"])):
                if t1 is None:
                    continue
                qq = q if ripple else q.without_ripple()
                window = min(0.04, t1 / 2) if ripple else 0.01
                run = integrate_fast(qq, released_state(qq, eq), 0.0, t1, fs,
                                     record_from=t1 - window)
                sfx = "on" if ripple else "off"
                out[f"released_sustain_{sfx}"][rows], out[f"released_decay_{sfx}"][rows] = \
                    swing_features(run.y[:, :, 0], run.t, t1, q.X, fs)
                if ripple:
                    out["released_oaspl_on"][rows], out["released_band_on"][rows] = \
                        level_features(psd(run.y[:, :, 4], fs))
        for v in out.values():
            v[~np.isfinite(v)] = 0.0
        return out
    return released


def gate_rows(wb, holdout: pd.DataFrame) -> list[dict]:
    """The champion where the student is unsure, the student elsewhere, on the holdout."""
    full = wb.predict(holdout, warn=False)
    screen = wb.predict(holdout, warn=False, fidelity="screen")
    m = holdout["stability_margin"].to_numpy(float)
    near_stable = (np.abs(m) < 0.1) & (m > 0)
    m_rom = full["stability_margin_rom"].to_numpy(float)
    band = (m_rom > 0) & (m_rom < 0.1)
    y = holdout["oaspl_worst_db"].to_numpy(float)
    p_hard, sd = screen["p_hard"].to_numpy(float), screen["oaspl_worst_db_std"].to_numpy(float)
    rows = []
    for lo in (0.02, 0.05, 0.1, 0.2):
        for sd_max in (2.0, 3.0, np.inf):
            unsure = band & (((p_hard > lo) & (p_hard < 1 - lo)) | (sd > sd_max))
            mix = np.where(unsure, full["oaspl_worst_db_mean"], screen["oaspl_worst_db_mean"])
            rows.append({"student sure where": f"P(hard) outside [{lo:g}, {1 - lo:g}], "
                                               f"std <= {sd_max:g} dB",
                         "band designs that run": f"{unsure.sum() / max(band.sum(), 1):.0%}",
                         "worst-noise RMSE near stable [dB]":
                             round(float(np.sqrt(np.mean((y - mix)[near_stable] ** 2))), 2)})
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--plans", default=",".join(PLANS), help=f"comma-separated, of {list(PLANS)}")
    ap.add_argument("--no-gate", action="store_true", help="skip the first-tier measurement")
    a, _ = ap.parse_known_args()
    wb = champion_or_skip()
    if wb is None:
        return 0
    cfg = load_config()
    tc = training_config(cfg)
    data = load_training_data(cfg, tc)
    pool = sample_designs(cfg.space, 20_000, 27, "bench-released", optimization=None)
    p = prepare(pool).params
    lin = linearize(p)
    in_band = int(((lin.margin > 0) & (lin.margin < 0.1)).sum())
    print(f"{len(data.holdout)} holdout designs; {in_band} of 20,000 random designs lie in "
          "0 < margin < 0.1")
    original = features.released_features
    rows = []
    try:
        for name in (n.strip() for n in a.plans.split(",")):
            feats = planned_features(PLANS[name])
            features.released_features = feats
            feats(p.take(np.arange(4)), linearize(p.take(np.arange(4))))  # compile, warm
            t0 = time.perf_counter()
            feats(p, lin)
            t_feat = time.perf_counter() - t0
            sur = fit_surrogate("ensemble:released", data.train, data.space, tc, False)
            met, _ = evaluate_surrogate(sur, data.holdout, tc)
            rows.append({"plan": name, "features, 20k designs [s]": round(t_feat, 2),
                         **gate_figures(met)})
            print(rows[-1], flush=True)
    finally:
        features.released_features = original
    print(pd.DataFrame(rows).to_string(index=False))
    base = next((r for r in rows if r["plan"] == "base"), None)
    if base:
        key = "features, 20k designs [s]"
        for r in rows:
            print(f"{r['plan']}: features {base[key] / r[key]:.1f}x cheaper than base, worst "
                  f"RMSE {r['worst RMSE near stable [dB]']} dB (gate <= 3)")
    if not a.no_gate and wb.surrogate.student is not None:
        print(pd.DataFrame(gate_rows(wb, data.holdout)).to_string(index=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
