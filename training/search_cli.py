"""`make search`: load the champion, search, verify, print the recommendation."""

from __future__ import annotations

import sys

from data_gen.config import Config
from rom.workbench import Workbench
from training.config import training_config
from training.envelope import search_config
from training.search import SearchInfeasible, optimize


def run_search(cfg: Config, trials: int | None = None, storage: str | None = None,
               study: str | None = None, multi_objective: bool = False) -> int:
    tc = training_config(cfg)
    sc = search_config(cfg, {"n_trials": trials, "storage": storage, "study": study,
                             "multi_objective": multi_objective or None})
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


def _db(v) -> str:
    return "n/a" if v is None else f"{v:.1f} dB"


def _num(v) -> str:
    return "n/a" if v is None else f"{v:+.4f}"
