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
    nan = float("nan")
    for row in s["comparison"]:
        print(f"  {row['variant']:<16} margin R2 {row['stability_margin R2']:.4f}  margin RMSE "
              f"|m|<0.1 {row['margin band RMSE']:.4f}  OASPL R2 "
              f"{row.get('oaspl_proxy_db R2', nan):.4f}  worst OASPL RMSE near-boundary stable "
              f"{row.get('oaspl_worst_db RMSE near stable', nan):.2f} dB  p_hard Brier "
              f"{row.get('p_hard Brier', nan):.4f}  stable acc {row['stable acc']:.4f}  fit "
              f"{row['fit_s']} s")
    return 0


def cmd_search(args) -> int:
    from rom.workbench import Workbench
    from training.config import training_config
    from training.search import SearchInfeasible, optimize, search_config

    cfg = load_config(args.config, args.set)
    tc = training_config(cfg)
    sc = search_config(cfg, {"n_trials": args.trials, "storage": args.storage,
                             "study": args.study,
                             "multi_objective": args.multi_objective or None})
    wb = Workbench.load(tc.model_name)
    try:
        r = optimize(wb, n_trials=sc.n_trials, sc=sc, study=sc.study or None,
                     storage=sc.storage, dataset=tc.dataset or cfg.dataset.name)
    except SearchInfeasible as exc:
        print(f"search ended without a recommendation: {exc}", file=sys.stderr)
        return 1
    print(r.message)
    for name, f in [*r.baselines.items(), ("recommended", r.verified)]:
        print(f"  {name:<16} worst OASPL {_db(f['worst_oaspl_db'])} (both attractors), min "
              f"margin {_num(f['min_margin'])}, self-excited at {f['self_excited_points']} "
              f"and hard-excited at {f.get('hard_excited_points', '?')} points")
    print(f"  physics simulations {r.physics_simulations}; outputs in {r.folder}")
    return 0


def cmd_nightly(args) -> int:
    from training.config import training_config
    from training.nightly import nightly_dir, run_round

    cfg = load_config(args.config, args.set)
    entry = run_round(cfg, args.n)
    d = entry["decision"]
    print(f"nightly round {entry['round']}: {'PROMOTED' if d['promote'] else 'kept champion'} "
          f"({d['reason']}); challenger {entry['challenger']}, champion was "
          f"{entry['champion']}; report {nightly_dir(training_config(cfg).model_name)}/report.md")
    for c in d["checks"]:
        print(f"  {c['metric']:<28} champion {c['champion']:.5g}  challenger "
              f"{c['challenger']:.5g}  {'ok' if c['passed'] else 'REGRESSED'}")
    return 0


def _db(v) -> str:
    return "n/a" if v is None else f"{v:.1f} dB"


def _num(v) -> str:
    return "n/a" if v is None else f"{v:+.4f}"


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
