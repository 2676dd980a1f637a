"""python -m data_gen: generate (or resume) a dataset.

    python -m data_gen [--n N] [--seed S] [--name NAME] [--config F] [--set k=v ...]
                       [--scheduler tcp://host:port] [--in-process] [--overwrite]
"""

from __future__ import annotations

import argparse
import logging
import sys

from data_gen.config import load_config
from data_gen.generate import generate
from rom.errors import LockedError, WorkbenchError


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m data_gen", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, help="training samples (dataset.n)")
    ap.add_argument("--seed", type=int, help="sampling seed (dataset.seed)")
    ap.add_argument("--name", help="dataset name (dataset.name)")
    ap.add_argument("--config", help="TOML config (default configs/default.toml)")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    ap.add_argument("--scheduler", help="Dask scheduler address (dataset.scheduler)")
    ap.add_argument("--workers", type=int, help="LocalCluster workers (dataset.workers)")
    ap.add_argument("--in-process", action="store_true", help="no Dask")
    ap.add_argument("--overwrite", action="store_true", help="replace an existing dataset")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    import distributed  # noqa: F401  (its import installs its own INFO handlers; quiet them)

    for noisy in ("distributed", "tornado"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    sets = list(args.set)
    for key, val in (("n", args.n), ("seed", args.seed), ("workers", args.workers)):
        if val is not None:
            sets.append(f"dataset.{key}={val}")
    if args.name:
        sets.append(f'dataset.name="{args.name}"')
    if args.scheduler:
        sets.append(f'dataset.scheduler="{args.scheduler}"')
    if args.in_process:
        sets.append("dataset.in_process=true")
    try:
        cfg = load_config(args.config, sets)
        m = generate(cfg, overwrite=args.overwrite)
    except LockedError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 3
    except WorkbenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    run = m["last_run"]
    print(f"dataset {m['name']}: rows {m['rows']}, by status {m['counts_by_status']}, "
          f"stable fraction {m['stable_fraction']}, computed {run['designs_computed']} designs "
          f"in {run['wall_s']} s ({run['designs_per_s']} designs/s)")
    return 0 if m["complete"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
