"""Hard excitation, fast against reference, on a seeded set of linearly stable designs near the
stability boundary (issue "coexisting attractors"), in one run.

The set: designs of the default space (LHS, seed 11) that are linearly stable, off the stop,
with margin < 0.15: half below 0.05, half in [0.05, 0.15). Both solvers run the full
`evaluate` (from rest, the free run and the two runs released from the stroke limit). Prints:
- hard_excited agreement where margin > 0.01 (gate >= 95 %) and the hard-excited designs the
  fast solver misses there (gate: none), and the same over the whole set;
- oaspl_worst_db: median |fast - reference| (gate <= 0.5 dB) and the share within 2 dB
  (gate >= 90 %);
- designs/s of each solver and their ratio. The reference runs on both cores (two processes).

    python benchmarks/bench_attractors.py [--n 120] [--seed 11]
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pandas as pd

from data_gen.sampling import sample_designs
from rom import evaluate
from rom.config import load_config
from rom.design import DESIGN_COLUMNS


def near_boundary_set(n: int, seed: int) -> pd.DataFrame:
    """n linearly stable designs off the stop: n/2 with margin < 0.05, n/2 in [0.05, 0.15)."""
    pool = sample_designs(load_config().space, 20 * n, seed, "attr", optimization=None)
    lin = evaluate(pool[list(DESIGN_COLUMNS)], simulate=False)
    m = lin["stability_margin"].to_numpy(float)
    ok = (lin["status"] == "ok").to_numpy() & ~lin["on_stop"].astype(bool).to_numpy()
    rng = np.random.default_rng(seed)
    low = np.flatnonzero(ok & (m > 0) & (m < 0.05))
    high = np.flatnonzero(ok & (m >= 0.05) & (m < 0.15))
    if len(low) < n // 2 or len(high) < n - n // 2:
        raise SystemExit(f"pool too small: {len(low)} below 0.05, {len(high)} in 0.05-0.15")
    pick = np.concatenate([rng.choice(low, n // 2, replace=False),
                           rng.choice(high, n - n // 2, replace=False)])
    return pool.iloc[np.sort(pick)][list(DESIGN_COLUMNS)].reset_index(drop=True)


def _reference(frame: pd.DataFrame) -> pd.DataFrame:
    return evaluate(frame, method="reference")


def reference_parallel(frame: pd.DataFrame, workers: int = 2) -> pd.DataFrame:
    parts = np.array_split(np.arange(len(frame)), workers)
    with ProcessPoolExecutor(workers) as ex:
        outs = list(ex.map(_reference, [frame.iloc[i] for i in parts]))
    return pd.concat(outs).sort_index()


def compare(fast: pd.DataFrame, ref: pd.DataFrame) -> dict:
    ok = (fast["status"] == "ok") & (ref["status"] == "ok")
    m = fast["stability_margin"].to_numpy(float)
    hf = fast["hard_excited"].astype(bool).to_numpy()
    hr = ref["hard_excited"].astype(bool).to_numpy()
    out = {"n": int(ok.sum()), "failed": int((~ok).sum())}
    for name, sel in (("margin > 0.01", ok.to_numpy() & (m > 0.01)), ("all", ok.to_numpy())):
        out[name] = {"n": int(sel.sum()), "agree": float((hf[sel] == hr[sel]).mean()),
                     "hard_ref": int(hr[sel].sum()), "hard_fast": int(hf[sel].sum()),
                     "missed": int((hr[sel] & ~hf[sel]).sum()),
                     "extra": int((hf[sel] & ~hr[sel]).sum())}
    d = np.abs(fast["oaspl_worst_db"] - ref["oaspl_worst_db"]).to_numpy(float)[ok.to_numpy()]
    out["oaspl_worst"] = {"median_abs_db": float(np.median(d)),
                          "within_2db": float((d <= 2).mean()), "max_abs_db": float(d.max())}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=120)
    ap.add_argument("--seed", type=int, default=11)
    a, _ = ap.parse_known_args(argv)
    frame = near_boundary_set(a.n, a.seed)
    evaluate(frame.iloc[:2])  # compile / load the kernels outside the timing
    t0 = time.perf_counter()
    fast = evaluate(frame)
    t_fast = time.perf_counter() - t0
    t0 = time.perf_counter()
    ref = reference_parallel(frame)
    t_ref = time.perf_counter() - t0
    r = compare(fast, ref)
    print(f"near-boundary stable set: {len(frame)} designs (seed {a.seed}), "
          f"{int((fast['stability_margin'] < 0.05).sum())} with margin < 0.05; failed rows "
          f"{r['failed']}")
    print(f"fast {len(frame) / t_fast:.1f} designs/s ({t_fast:.1f} s), reference (2 processes) "
          f"{len(frame) / t_ref:.2f} designs/s ({t_ref:.0f} s): ratio {t_ref / t_fast:.0f}x")
    for name in ("margin > 0.01", "all"):
        s = r[name]
        gate = (f" (gates: >= 95 %, none missed: "
                f"{'met' if s['agree'] >= 0.95 and s['missed'] == 0 else 'NOT met'})"
                if name == "margin > 0.01" else "")
        print(f"hard_excited, {name}: agreement {s['agree']:.1%} of {s['n']}; hard-excited "
              f"reference {s['hard_ref']}, fast {s['hard_fast']}; missed {s['missed']}, extra "
              f"{s['extra']}{gate}")
    w = r["oaspl_worst"]
    met = w["median_abs_db"] <= 0.5 and w["within_2db"] >= 0.9
    print(f"oaspl_worst_db fast vs reference: median |diff| {w['median_abs_db']:.3f} dB, "
          f"within 2 dB {w['within_2db']:.1%}, max {w['max_abs_db']:.2f} dB (gates <= 0.5 dB, "
          f">= 90 %: {'met' if met else 'NOT met'})")
    bad = fast["hard_excited"].astype(bool) != ref["hard_excited"].astype(bool)
    if bad.any():
        cols = ["orifice_diameter_mm", "flow_lpm", "max_stroke_mm"]
        show = frame.loc[bad, cols].assign(
            margin=fast.loc[bad, "stability_margin"],
            released_x_pp_fast=fast.loc[bad, "released_x_pp_mm"],
            released_x_pp_ref=ref.loc[bad, "released_x_pp_mm"])
        print("disagreements:\n" + show.round(4).to_string())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
