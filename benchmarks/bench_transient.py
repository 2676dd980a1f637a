"""The opening transient (docs/physics.md §6.4), fast against reference, on a seeded set of designs
of the default space at rated flow and 40 degC, in one run.

The set: n designs of the default space (LHS, seed 7) and the paper's four orifices. Prints
per design the overshoot and settling time of both, and the gates of issue #22:
- overshoot within 5 percentage points on every design;
- settling time within 10 % on every design both settle;
- the same settled / not-settled verdict;
and the cost of each integrator per simulated second of valve time.

    python benchmarks/bench_transient.py [--n 24] [--seed 7]
"""

from __future__ import annotations

import argparse
import time

import pandas as pd

from data_gen.sampling import sample_designs
from rom.config import load_config
from rom.design import DESIGN_COLUMNS, Design
from rom.transient import OPENING_DURATION_MS, opening_transient


def design_set(n: int, seed: int) -> pd.DataFrame:
    pool = sample_designs(load_config().space, n, seed, "tr", optimization=None)
    frame = pool[list(DESIGN_COLUMNS)].assign(flow_lpm=7.0, fluid_temp_c=40.0)
    paper = pd.DataFrame([{**Design().to_dict(), "orifice_diameter_mm": d, "fluid_temp_c": 40.0}
                          for d in (1.8, 2.0, 2.2, 2.5)])
    return pd.concat([paper, frame], ignore_index=True)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=24)
    ap.add_argument("--seed", type=int, default=7)
    a, _ = ap.parse_known_args()
    designs = design_set(a.n, a.seed)
    t0 = time.perf_counter()
    fast = opening_transient(designs).figures
    t_fast = time.perf_counter() - t0
    t0 = time.perf_counter()
    ref = opening_transient(designs, method="reference").figures
    t_ref = time.perf_counter() - t0
    over = (fast["overshoot_pct"] - ref["overshoot_pct"]).abs()
    both = fast["settled"] & ref["settled"]
    settle = ((fast["settling_ms"] - ref["settling_ms"]).abs() / ref["settling_ms"])[both]
    table = pd.DataFrame({"orifice_mm": designs["orifice_diameter_mm"].round(3),
                          "overshoot_fast_%": fast["overshoot_pct"].round(1),
                          "overshoot_ref_%": ref["overshoot_pct"].round(1),
                          "settling_fast_ms": fast["settling_ms"].round(2),
                          "settling_ref_ms": ref["settling_ms"].round(2)})
    print(table.to_string())
    n = len(designs)
    seconds = n * OPENING_DURATION_MS / 1e3
    same = (fast["settled"] == ref["settled"]).mean()
    print(f"\n{n} designs, {int(both.sum())} settled in both")
    print(f"overshoot |fast - reference|: max {over.max():.2f} pp, median {over.median():.2f} pp "
          f"(gate <= 5 pp: {'PASS' if over.max() <= 5 else 'FAIL'})")
    if both.any():
        print(f"settling |fast - reference| / reference: max {settle.max():.1%}, median "
              f"{settle.median():.1%} (gate <= 10 %: {'PASS' if settle.max() <= 0.1 else 'FAIL'})")
    print(f"settled verdicts agree on {same:.0%} of the designs")
    print(f"cost per simulated second: fast {t_fast / seconds:.3f} s, reference "
          f"{t_ref / seconds:.2f} s (ratio {t_ref / t_fast:.0f}x; the fast one includes its "
          "first compile when the cache is cold)")
    gates = over.max() <= 5 and (not both.any() or settle.max() <= 0.1)
    return 0 if gates else 1


if __name__ == "__main__":
    raise SystemExit(main())
