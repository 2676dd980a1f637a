"""python -m training {train,search,nightly} [options]

    train    fit, evaluate and register the surrogates (promoted when there is no champion)
    search   Optuna design search on the surrogate, re-verified with the physics
    nightly  one nightly round: grow the data, train a challenger, gated promotion
"""

from __future__ import annotations

import argparse
import logging
import sys

from data_gen.config import load_config
from rom.errors import LockedError, WorkbenchError


def _common(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--config", help="TOML config (default configs/default.toml)")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")


def cmd_train(args) -> int:
    from training.train import train

    cfg = load_config(args.config, args.set)
    s = train(cfg)
    folder = f"models/{s['model_name']}/versions/{s['version']}"
    print(f"registered {s['variant']} as version {s['version']} "
          f"({'promoted to champion' if s['promoted'] else 'not promoted: a champion exists'}); "
          f"report: $ARTIFACTS_DIR/{folder}/report.md")
    for row in s["comparison"]:
        print(f"  {row['variant']:<16} margin R2 {row['stability_margin R2']:.4f}  band RMSE "
              f"{row['margin band RMSE']:.4f}  OASPL R2 "
              f"{row.get('oaspl_proxy_db R2', float('nan')):.4f}"
              f"  stable acc {row['stable acc']:.4f}  fit {row['fit_s']} s")
    return 0


def cmd_search(args) -> int:
    from training.search_cli import run_search

    cfg = load_config(args.config, args.set)
    return run_search(cfg, trials=args.trials, storage=args.storage, study=args.study,
                      multi_objective=args.multi_objective)


def cmd_nightly(args) -> int:
    from training.nightly import run_nightly_cli

    cfg = load_config(args.config, args.set)
    return run_nightly_cli(cfg, n=args.n)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m training", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="stage", required=True)
    p = sub.add_parser("train", help="fit, evaluate, register")
    _common(p)
    p.set_defaults(fn=cmd_train)
    p = sub.add_parser("search", help="design search on the surrogate")
    _common(p)
    p.add_argument("--trials", type=int, help="Optuna trials (search.n_trials)")
    p.add_argument("--storage", help="Optuna storage URL (default: a JournalStorage file)")
    p.add_argument("--study", help="study name (search.study)")
    p.add_argument("--multi-objective", action="store_true",
                   help="noise proxy against inlet pressure: a Pareto front")
    p.set_defaults(fn=cmd_search)
    p = sub.add_parser("nightly", help="one nightly retraining round")
    _common(p)
    p.add_argument("--n", type=int, help="new designs this round (nightly.n)")
    p.set_defaults(fn=cmd_nightly)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    try:
        return args.fn(args)
    except LockedError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 3
    except (WorkbenchError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
