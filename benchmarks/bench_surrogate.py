"""Surrogate query speed of the champion, CPU: `Workbench.predict` at full fidelity (the
champion: learned model, exact ROM features and, for `released` inputs, the nonlinear runs near
the boundary) against fidelity="screen" (its screening student, no nonlinear runs), both in
one run on the same designs: p50/p99 per call and per design for batches of 1 to 100,000
random designs of the default space (fresh LHS designs per call), and the nominal design alone
(margin +0.02, near the boundary: the slow case).

    python benchmarks/bench_surrogate.py [--max-n 100000] [--repeats 200]

Targets (issue #27): nominal single query <= 3 ms, 100,000 random designs <= 4 s."""
import argparse
import sys
import time

import numpy as np
import pandas as pd
from champion import champion_or_skip

from data_gen.sampling import sample_designs
from rom import Design
from rom.config import load_config


def timed(call, repeats: int) -> np.ndarray:
    out = []
    for r in range(repeats):
        t0 = time.perf_counter()
        call(r)
        out.append(time.perf_counter() - t0)
    return np.array(out)


def row(query: str, fidelity: str, t: np.ndarray, n: int, digits: int, us_digits: int) -> dict:
    """A table row: p50/p99 per call [ms] and p50 per design [us] of call times t."""
    return {"query": query, "fidelity": fidelity, "calls": len(t),
            "p50 per call": f"{np.median(t) * 1e3:,.{digits}f} ms",
            "p99 per call": f"{np.quantile(t, 0.99) * 1e3:,.{digits}f} ms",
            "p50 per design": f"{np.median(t) / n * 1e6:,.{us_digits}f} us"}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--max-n", type=int, default=100_000)
    ap.add_argument("--repeats", type=int, default=200, help="repeats of the single queries")
    a, _ = ap.parse_known_args()
    wb = champion_or_skip()
    if wb is None:
        return 0
    print(wb)
    fids = ["full"] + (["screen"] if wb.surrogate.student is not None else [])
    if len(fids) == 1:
        print("  (no screening student in this version: full fidelity only)")
    pool = sample_designs(load_config().space, a.max_n, 27, "bench-surrogate",
                          optimization=None)
    for f in fids:  # compile and warm both paths
        wb.predict(pool.iloc[:500], warn=False, fidelity=f)
    rows = []
    for f in fids:
        t = timed(lambda r, f=f: wb.predict(Design(), fidelity=f), a.repeats)
        rows.append(row("nominal Design()", f, t, 1, 2, 0))
    sizes = [n for n in (1, 10, 100, 1_000, 10_000, 100_000) if n <= a.max_n]
    walls = {}
    for n in sizes:
        reps = max(2, min(a.repeats, 200_000 // n // 10))
        for f in fids:
            def call(r, n=n, f=f):
                lo = (r * n) % max(1, len(pool) - n + 1)
                wb.predict(pool.iloc[lo:lo + n], warn=False, fidelity=f)
            t = timed(call, reps)
            walls[(n, f)] = np.median(t)
            rows.append(row(f"{n:,} random", f, t, n, 1, 1))
    print(pd.DataFrame(rows).to_string(index=False))
    nom = {r["fidelity"]: r["p50 per call"] for r in rows if r["query"].startswith("nominal")}
    print(f"nominal single query: {nom} (target <= 3 ms)")
    big = max(sizes)
    line = f"{big:,} random designs: full {walls[(big, 'full')]:.2f} s"
    if "screen" in fids:
        line += (f", screen {walls[(big, 'screen')]:.2f} s, ratio "
                 f"{walls[(big, 'full')] / walls[(big, 'screen')]:.1f}x")
    print(line + " (target <= 4 s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
