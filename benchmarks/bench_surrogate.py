"""Surrogate query speed: single-design latency and 100,000-design throughput of
`Workbench.predict` on the champion (learned model + exact ROM features), CPU.

    python benchmarks/bench_surrogate.py [--n 100000] [--repeats 300]
"""
import argparse
import statistics
import sys
import time

import pandas as pd

from data_gen.config import load_config
from data_gen.sampling import sample_designs
from rom import Design, Workbench
from rom.surrogate.model import RegistryError


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--repeats", type=int, default=300)
    a, _ = ap.parse_known_args()
    try:
        wb = Workbench.load(device="cpu")
    except RegistryError as exc:
        print(f"skipped: {exc}")
        return 0
    print(wb)
    for label, query in (("Design()", Design()),
                         ("dict of overrides", {"orifice_diameter_mm": 2.5, "flow_lpm": 4.0})):
        wb.predict(query)
        times = []
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            wb.predict(query)
            times.append(time.perf_counter() - t0)
        print(f"single query ({label}): median {statistics.median(times) * 1e3:.2f} ms, "
              f"p90 {sorted(times)[int(0.9 * len(times))] * 1e3:.2f} ms (target <= 2 ms)")
    base = sample_designs(load_config().space, 2000, 5, "bench", optimization=None)
    big = pd.concat([base] * (a.n // len(base) + 1), ignore_index=True).iloc[:a.n]
    wb.predict(big.iloc[:1000])
    walls = []
    for _ in range(3):
        t0 = time.perf_counter()
        out = wb.predict(big, warn=False)
        walls.append(time.perf_counter() - t0)
    wall = statistics.median(walls)
    print(f"batch of {a.n}: median {wall:.2f} s of 3 (first {walls[0]:.2f} s), "
          f"{a.n / wall:,.0f} designs/s (target <= 2 s); "
          f"{int(out['stability_margin_mean'].notna().sum())} predicted")
    return 0


if __name__ == "__main__":
    sys.exit(main())
