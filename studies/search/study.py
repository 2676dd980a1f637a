"""The Optuna side of the design search: studies in a JournalStorage file (or a database URL),
one search per study at a time, resume, stale trials, the trial loop and its table."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd

from rom.artifacts import artifacts_dir, safe_name, writer_lock
from rom.console import Progress
from rom.errors import WorkbenchError
from studies.search.config import SearchConfig
from studies.search.problem import constraint_values, score_surrogate

log = logging.getLogger(__name__)


class SearchError(WorkbenchError, ValueError):
    """A study cannot be opened (bad storage URL, damaged journal, another problem)."""


def studies_dir() -> Path:
    return artifacts_dir() / "studies"


def journal_path(name: str) -> Path:
    return studies_dir() / f"{safe_name(name, 'study name')}.log"


def study_lock(name: str):
    """One search per study at a time (the journal's RUNNING trials are then known stale)."""
    return writer_lock(studies_dir() / f".{safe_name(name, 'study name')}.lock",
                       f"study {name!r}")


def open_study(name: str, sc: SearchConfig, storage: str = "", extra_attrs: dict | None = None):
    """Create or resume the study; a study made for another problem is refused. Trials left
    RUNNING by a search that died are marked FAIL (call it holding `study_lock`)."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    safe_name(name, "study name")
    where = storage or str(journal_path(name))
    directions = ["minimize", "minimize"] if sc.multi_objective else ["minimize"]
    sampler = optuna.samplers.TPESampler(seed=sc.seed)
    try:
        if storage:
            store = storage
        else:
            studies_dir().mkdir(parents=True, exist_ok=True)
            store = JournalStorage(JournalFileBackend(where))
        study = optuna.create_study(study_name=name, storage=store, sampler=sampler,
                                    directions=directions, load_if_exists=True)
    except Exception as exc:  # sqlalchemy, json and optuna errors share no base class
        kind = "storage URL" if storage else "study journal"
        raise SearchError(f"cannot open study {name!r} from the {kind} {where} "
                          f"({type(exc).__name__}: {str(exc).splitlines()[0][:300]})") from None
    key = study.user_attrs.get("problem_key")
    if key is None:
        study.set_user_attr("problem_key", sc.problem_key())
        for k, v in (extra_attrs or {}).items():
            study.set_user_attr(k, v)
    elif key != sc.problem_key():
        raise SearchError(f"study {name!r} exists for a different problem (key {key} != "
                          f"{sc.problem_key()}); name another study (--study NEW, or "
                          "study=...) or restore the [search] settings it was made with")
    if not storage:
        _fail_stale_trials(study)
    return study


def _fail_stale_trials(study) -> int:
    """RUNNING trials in a journal no live search holds: left by a search that was killed."""
    import optuna

    stale = [t for t in study.get_trials(deepcopy=False)
             if t.state == optuna.trial.TrialState.RUNNING]
    for t in stale:
        study._storage.set_trial_state_values(t._trial_id, optuna.trial.TrialState.FAIL)
    if stale:
        log.warning("study %s: %d trial(s) left RUNNING by an interrupted search marked FAIL",
                    study.study_name, len(stale))
    return len(stale)


def run_trials(wb, study, sc: SearchConfig, bounds: dict, progress: bool | None = None) -> int:
    """Run trials until the study holds sc.n_trials finished ones (a resumed study continues);
    returns how many ran now."""
    import optuna

    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    todo = sc.n_trials - len(done)
    if todo <= 0:
        return 0
    if not done and sc.prescreen > 0:
        _enqueue_prescreened(wb, study, sc, bounds)

    best = {"db": float("inf"), "feasible": 0}

    def objective(trial):
        g = {p: trial.suggest_float(p, *bounds[p]) for p in sc.parameters}
        s = score_surrogate(wb, pd.DataFrame([g]), sc).iloc[0]
        c = constraint_values(s["min_margin"], s["p_in_rated_mpa"], sc, s["max_p_hard"])
        for k, v in c.items():
            trial.set_constraint(k, float(v))
        if all(v <= 0 for v in c.values()):
            best["feasible"] += 1
            best["db"] = min(best["db"], float(s["objective_db"]))
        for k in ("min_margin", "p_in_rated_mpa", "max_p_hard", "usable"):
            trial.set_user_attr(k, float(s[k]) if k != "usable" else bool(s[k]))
        if sc.multi_objective:
            return float(s["objective_db"]), float(s["dp_rated_mpa"])
        return float(s["objective_db"])

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    bar = Progress(todo, f"search {study.study_name}", "trials", enabled=progress)

    def tick(_study, _trial):
        found = (f"best predicted-feasible {best['db']:.1f} dB, {best['feasible']} feasible"
                 if best["feasible"] else "none predicted feasible yet")
        bar.update(1, found)

    with bar:
        study.optimize(objective, n_trials=todo, callbacks=[tick])
    return todo


def _enqueue_prescreened(wb, study, sc: SearchConfig, bounds: dict) -> None:
    """Score a seeded LHS of candidates with the surrogate (batched) and start the study from
    the best feasible ones (or the closest to feasible)."""
    from scipy.stats import qmc

    u = qmc.LatinHypercube(d=len(sc.parameters), rng=np.random.default_rng(sc.seed)).random(
        sc.prescreen)
    geoms = pd.DataFrame({p: bounds[p][0] + u[:, j] * (bounds[p][1] - bounds[p][0])
                          for j, p in enumerate(sc.parameters)})
    log.info("prescreen: scoring %d candidates x %d envelope points on the surrogate",
             sc.prescreen, sc.envelope.n)
    s = score_surrogate(wb, geoms, sc)
    viol = (s["min_margin"].rsub(sc.m_min).clip(lower=0)
            + (s["max_p_hard"] - sc.p_hard_max).clip(lower=0))
    order = np.lexsort((s["objective_db"].to_numpy(), viol.to_numpy()))
    for i in order[:sc.enqueue]:
        study.enqueue_trial({p: float(geoms[p][i]) for p in sc.parameters})
    log.info("prescreen: %d candidates, %d predicted feasible; enqueued %d", sc.prescreen,
             int((viol == 0).sum()), min(sc.enqueue, len(order)))


def trials_frame(study, sc: SearchConfig) -> pd.DataFrame:
    import optuna

    rows = []
    for t in study.trials:
        if t.state != optuna.trial.TrialState.COMPLETE:
            continue
        cons = t.constraints or {}
        cons = list(cons.values()) if isinstance(cons, dict) else list(cons)
        rows.append({"trial": t.number, **t.params,
                     "objective_db": t.values[0],
                     "dp_rated_mpa": t.values[1] if len(t.values) > 1 else np.nan,
                     "min_margin": t.user_attrs.get("min_margin", np.nan),
                     "p_in_rated_mpa": t.user_attrs.get("p_in_rated_mpa", np.nan),
                     "max_p_hard": t.user_attrs.get("max_p_hard", np.nan),
                     "feasible": bool(cons) and all(c <= 0 for c in cons)})
    return pd.DataFrame(rows)


