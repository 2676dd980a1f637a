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

log = logging.getLogger(__name__)


class SearchError(WorkbenchError, ValueError):
    """A study cannot be opened (bad storage URL, damaged journal, another problem)."""


def studies_dir() -> Path:
    """The folder of the study journals, $ARTIFACTS_DIR/studies/ (not created here).

    Returns
    -------
    pathlib.Path
        The folder, absolute.

    Examples
    --------
    >>> from studies.search.study import studies_dir
    >>> studies_dir().name
    'studies'
    """
    return artifacts_dir() / "studies"


def journal_path(name: str) -> Path:
    """The JournalStorage file of a study, $ARTIFACTS_DIR/studies/<name>.log.

    Parameters
    ----------
    name : str
        The study's name (a safe single path component).

    Returns
    -------
    pathlib.Path
        The journal file (not created here).

    Raises
    ------
    InvalidNameError
        A name that is not a safe file name.

    Examples
    --------
    >>> from studies.search.study import journal_path
    >>> journal_path("quiet-1").name
    'quiet-1.log'
    """
    return studies_dir() / f"{safe_name(name, 'study name')}.log"


def study_lock(name: str):
    """One search per study at a time (the journal's RUNNING trials are then known stale).

    Parameters
    ----------
    name : str
        The study's name.

    Returns
    -------
    contextlib.AbstractContextManager
        Holds $ARTIFACTS_DIR/studies/.<name>.lock while entered.

    Raises
    ------
    InvalidNameError
        A name that is not a safe file name (at the call).
    LockedError
        Another process holds the study (on entering; the message names it).

    Examples
    --------
    >>> from studies.search.study import study_lock
    >>> study_lock("../other")
    Traceback (most recent call last):
    ...
    rom.errors.InvalidNameError: study name '../other' is not a valid name: ...
    >>> with study_lock("quiet-1"):  # doctest: +SKIP
    ...     pass
    """
    return writer_lock(studies_dir() / f".{safe_name(name, 'study name')}.lock",
                       f"study {name!r}")


def open_study(name: str, sc: SearchConfig, key: str, storage: str = "",
               extra_attrs: dict | None = None):
    """Create or resume the study; a study made for another problem is refused. Trials left
    RUNNING by a search that died are marked FAIL (call it holding `study_lock`).

    Parameters
    ----------
    name : str
        The study's name.
    sc : SearchConfig
        The search settings (``seed`` of the TPE sampler; two objectives with
        ``multi_objective``).
    key : str
        The problem key (`study_key`), stored in a new study and compared with a resumed one.
    storage : str
        An Optuna storage URL; '' is the JournalStorage file `journal_path`.
    extra_attrs : dict, optional
        User attributes stored in a new study.

    Returns
    -------
    optuna.Study
        The study.

    Raises
    ------
    InvalidNameError
        A name that is not a safe file name.
    SearchError
        A storage or journal that cannot be opened, or a study of another problem key.

    Examples
    --------
    >>> from studies.search.study import open_study, study_lock
    >>> with study_lock("quiet-1"):  # doctest: +SKIP
    ...     study = open_study("quiet-1", sc, study_key(problem))
    """
    import optuna
    from optuna.storages import JournalStorage

    from rom.console import route_optuna_logging

    route_optuna_logging()
    from optuna.storages.journal import JournalFileBackend

    safe_name(name, "study name")
    where = storage or str(journal_path(name))
    directions = ["minimize", "minimize"] if sc.multi_objective else ["minimize"]
    sampler = optuna.samplers.TPESampler(seed=sc.seed, multivariate=True)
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
    stored = study.user_attrs.get("problem_key")
    if stored is None:
        study.set_user_attr("problem_key", key)
        for k, v in (extra_attrs or {}).items():
            study.set_user_attr(k, v)
    elif stored != key:
        raise SearchError(f"study {name!r} exists for a different problem (key {stored} != "
                          f"{key}); name another study (--study NEW, or study=...) or "
                          "restore the [search] and [spec] settings it was made with")
    if not storage:
        _fail_stale_trials(study)
    return study


def _fail_stale_trials(study) -> int:
    """RUNNING trials in a journal no live search holds: left by a search that was killed."""
    import optuna

    stale = [t for t in study.get_trials(deepcopy=False)
             if t.state == optuna.trial.TrialState.RUNNING]
    for t in stale:
        study.tell(t.number, state=optuna.trial.TrialState.FAIL)  # public: Study.tell
    if stale:
        log.warning("study %s: %d trial(s) left RUNNING by an interrupted search marked FAIL",
                    study.study_name, len(stale))
    return len(stale)


def run_trials(wb, study, problem, progress: bool | None = None) -> int:
    """Run trials until the study holds sc.n_trials finished ones (a resumed study continues);
    returns how many ran now. A search of sweep_max_parameters parameters or fewer is a grid
    sweep instead, scored in one batch and stored as the study's trials.

    A new study starts with the best prescreened candidates (``prescreen`` > 0).

    Parameters
    ----------
    wb : Workbench
        The surrogate that scores the trials.
    study : optuna.Study
        The study (`open_study`).
    problem : Problem
        The search problem.
    progress : bool, optional
        None: a bar on a terminal, progress lines otherwise; False: silent.

    Returns
    -------
    int
        Trials run now (the grid's points for a sweep; 0 when the study already holds them).

    Examples
    --------
    >>> from studies.search.study import run_trials
    >>> run_trials(wb, study, problem, progress=False)  # doctest: +SKIP
    200
    """
    import optuna

    sc, bounds = problem.sc, problem.bounds
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    if len(sc.parameters) <= sc.sweep_max_parameters:
        return 0 if done else _sweep(wb, study, problem)
    todo = sc.n_trials - len(done)
    if todo <= 0:
        return 0
    if not done and sc.prescreen > 0:
        _enqueue_prescreened(wb, study, problem)

    best = {"db": float("inf"), "feasible": 0}

    def objective(trial):
        g = {p: trial.suggest_float(p, *bounds[p]) for p in sc.parameters}
        s = problem.score(wb, pd.DataFrame([g]))
        c = problem.constraints(s).iloc[0]
        s = s.iloc[0]
        for k, v in c.items():
            trial.set_constraint(k, float(v))
        if (c <= 0).all():
            best["feasible"] += 1
            best["db"] = min(best["db"], float(s["objective_db"]))
        _set_attrs(trial, s)
        if sc.multi_objective:
            return float(s["objective_db"]), float(s["p_in_spread_mpa"])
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


USER_ATTRS = ("min_margin", "p_in_rated_mpa", "p_in_min_mpa", "p_in_max_mpa",
              "stroke_reserve_rated", "cracking_pressure_mpa", "max_p_hard", "violation")


def _set_attrs(trial, s) -> None:
    for k in USER_ATTRS:
        trial.set_user_attr(k, float(s[k]))
    trial.set_user_attr("in_static_spec", bool(s["static_ok"]))


def _sweep(wb, study, problem) -> int:
    """A grid over the searched parameters (sweep_points each), scored in one batch and
    added to the study as completed trials (with their constraints)."""
    import itertools

    import optuna

    sc, bounds = problem.sc, problem.bounds
    axes = [np.linspace(*bounds[p], sc.sweep_points) for p in sc.parameters]
    geoms = pd.DataFrame(list(itertools.product(*axes)), columns=list(sc.parameters))
    log.info("sweep: %d grid points of %s x %d envelope points", len(geoms),
             list(sc.parameters), sc.envelope.n)
    s = problem.score(wb, geoms)
    c = problem.constraints(s)
    dist = {p: optuna.distributions.FloatDistribution(*bounds[p]) for p in sc.parameters}
    trials = []
    for i in range(len(geoms)):
        values = [float(s["objective_db"].iloc[i])]
        if sc.multi_objective:
            values.append(float(s["p_in_spread_mpa"].iloc[i]))
        t = optuna.trial.create_trial(
            params={p: float(geoms[p].iloc[i]) for p in sc.parameters}, distributions=dist,
            values=values, constraints={k: float(v) for k, v in c.iloc[i].items()},
            user_attrs={**{k: float(s[k].iloc[i]) for k in USER_ATTRS},
                        "in_static_spec": bool(s["static_ok"].iloc[i])})
        trials.append(t)
    study.add_trials(trials)
    log.info("sweep: %d of %d grid points predicted feasible", int(s["feasible"].sum()),
             len(geoms))
    return len(trials)


def _enqueue_prescreened(wb, study, problem) -> None:
    """A seeded LHS of `prescreen` candidates against the static spec (exact equilibria,
    cheap); the statically feasible ones ranked by the exact linear analysis' instability
    (Problem.instability); the best `prescreen_scored` scored on the surrogate (batched); the
    best `enqueue` of those (or, with none feasible, the closest to feasible) start the
    study."""
    from scipy.stats import qmc

    from studies.spec import static_constraints

    sc, bounds = problem.sc, problem.bounds
    u = qmc.LatinHypercube(d=len(sc.parameters), rng=np.random.default_rng(sc.seed)).random(
        sc.prescreen)
    geoms = pd.DataFrame({p: bounds[p][0] + u[:, j] * (bounds[p][1] - bounds[p][0])
                          for j, p in enumerate(sc.parameters)})
    static = problem.static(geoms)
    viol = pd.DataFrame(static_constraints(static, problem.search_limits)).clip(lower=0).sum(
        axis=1).to_numpy()
    ok = np.flatnonzero(viol == 0)
    rank = np.full(len(geoms), np.inf)
    if ok.size:
        rank[ok] = problem.instability(geoms.iloc[ok])
    order = np.lexsort((rank, viol))
    pick = order[:max(sc.prescreen_scored, sc.enqueue)]
    log.info("prescreen: %d candidates, %d in the static spec; the %d least unstable (exact "
             "linear analysis) scored on the surrogate (x %d points: the envelope's flows and "
             "temperatures at %d installations)", sc.prescreen, ok.size, len(pick),
             len(problem.robust_points), len(problem.inner))
    s = problem.score(wb, geoms.iloc[pick].reset_index(drop=True))
    best = np.lexsort((s["objective_db"].to_numpy(), s["violation"].to_numpy()))
    for i in best[:sc.enqueue]:
        study.enqueue_trial({p: float(geoms[p].iloc[pick[i]]) for p in sc.parameters})
    log.info("prescreen: %d predicted feasible of %d scored; enqueued %d, best predicted "
             "%.1f dB", int(s["feasible"].sum()), len(pick), min(sc.enqueue, len(best)),
             float(s["objective_db"].iloc[best[0]]) if len(best) else float("nan"))


def trials_frame(study, sc: SearchConfig) -> pd.DataFrame:
    """The completed trials: parameters, objective(s), the stored figures, feasibility.

    Parameters
    ----------
    study : optuna.Study
        The study.
    sc : SearchConfig
        The search settings (not read).

    Returns
    -------
    pandas.DataFrame
        A row per completed trial: ``trial``, the searched parameters, ``objective_db``
        (dB(A)), ``p_in_spread_mpa`` (NaN unless multi-objective), the USER_ATTRS figures,
        ``in_static_spec`` and ``feasible`` (every constraint <= 0).

    Examples
    --------
    >>> from studies.search.study import trials_frame
    >>> trials_frame(study, sc).columns[:2].tolist()  # doctest: +SKIP
    ['trial', 'orifice_diameter_mm']
    """
    import optuna

    rows = []
    for t in study.trials:
        if t.state != optuna.trial.TrialState.COMPLETE:
            continue
        cons = t.constraints or {}
        cons = list(cons.values()) if isinstance(cons, dict) else list(cons)
        rows.append({"trial": t.number, **t.params,
                     "objective_db": t.values[0],
                     "p_in_spread_mpa": t.values[1] if len(t.values) > 1 else np.nan,
                     **{k: t.user_attrs.get(k, np.nan) for k in USER_ATTRS},
                     "in_static_spec": bool(t.user_attrs.get("in_static_spec", False)),
                     "feasible": bool(cons) and all(c <= 0 for c in cons)})
    return pd.DataFrame(rows)


__all__ = ["SearchError", "studies_dir", "journal_path", "study_lock", "open_study", "run_trials",
           "USER_ATTRS", "trials_frame"]
