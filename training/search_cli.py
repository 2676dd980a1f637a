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
    for name, f in r.baselines.items():
        print(f"  {name:<16} worst OASPL {f['worst_oaspl_db']:.1f} dB, min margin "
              f"{f['min_margin']:+.4f}, self-excited at {f['self_excited_points']} points")
    v = r.verified
    print(f"  {'recommended':<16} worst OASPL {v['worst_oaspl_db']:.1f} dB, min margin "
          f"{v['min_margin']:+.4f}, self-excited at {v['self_excited_points']} points")
    print(f"  physics simulations {r.physics_simulations}; outputs in {r.folder}")
    return 0
