"""Peak RSS of one `evaluate` call on a large batch (default 10,000 designs, fast method).

    python benchmarks/bench_memory.py [--n 10000] [--t-end 0.2]
"""
import argparse
import resource
import time

from data_gen.sampling import sample_designs
from rom import evaluate
from rom.config import load_config


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--t-end", type=float, default=0.2)
    a = ap.parse_args()
    space = load_config().space
    base = sample_designs(space, 500, 11, "mem")
    frame = base.sample(a.n, replace=True, random_state=0).reset_index(drop=True)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    t0 = time.perf_counter()
    df = evaluate(frame, t_end_s=a.t_end)
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"evaluate(n={a.n}, t_end_s={a.t_end}): {wall:.0f} s, {a.n / wall:.1f} designs/s, "
          f"peak RSS {peak:.0f} MiB (before the call {before:.0f} MiB), "
          f"status counts {df['status'].value_counts().to_dict()}")


if __name__ == "__main__":
    main()
