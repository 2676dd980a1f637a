"""Dataset throughput: the same designs in-process against a 2-worker LocalCluster.

    python benchmarks/bench_dataset.py [--n 2000] [--chunk 1000]
"""
import argparse
import tempfile
import time
from pathlib import Path

from data_gen import generate
from rom.config import load_config


def run(n, chunk, extra, root):
    cfg = load_config(None, [f"dataset.n={n}", f"dataset.chunk_size={chunk}",
                             "dataset.holdout_fraction=0.0", *extra])
    t0 = time.perf_counter()
    generate(cfg, progress=False, root=root)
    return n / (time.perf_counter() - t0)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--chunk", type=int, default=1000)
    a, _ = ap.parse_known_args()
    with tempfile.TemporaryDirectory() as tmp:
        r_in = run(a.n, a.chunk, ["dataset.in_process=true", 'dataset.name="a"'], Path(tmp))
        r_dask = run(a.n, a.chunk, ["dataset.workers=2", 'dataset.name="b"'], Path(tmp))
    print(f"in-process: {r_in:.2f} designs/s; LocalCluster(2 workers): {r_dask:.2f} designs/s "
          f"(incl. cluster start); ratio {r_dask / r_in:.2f}x on the same {a.n} designs")


if __name__ == "__main__":
    main()
