"""Design search: Optuna on the surrogate over the operating envelope, then the top-k distinct
feasible designs re-verified with the physics (fast simulator). The recommendation is the best
verified design, never an unverified one."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from rom.artifacts import artifacts_dir, safe_name, writer_lock
from rom.design import Design
from rom.errors import WorkbenchError
from rom.evaluation import evaluate
from training.envelope import SearchConfig

log = logging.getLogger(__name__)
PENALTY_DB = 200.0  # objective of a candidate the model cannot evaluate (invalid geometry)


class SearchInfeasible(WorkbenchError, RuntimeError):
    """No design met the constraints (predicted, or verified); the message says how close."""


class SearchError(WorkbenchError, ValueError):
    """A study cannot be opened (bad storage URL, damaged journal, another problem)."""


@dataclass
class SearchResult:
    study: str
    recommended: dict | None  # design parameters (public names) of the best verified design
    verified: dict | None  # its verified figures over the envelope
    candidates: list[dict]  # the verified top-k
    baselines: dict  # nominal 1.8 mm and the 2.5 mm baseline, verified over the envelope
    n_trials: int
    physics_simulations: dict  # {"search": 0, "verification": k * points, ...}
    message: str
    folder: Path | None = None
    pareto: list[dict] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"study": self.study, "recommended": self.recommended, "verified": self.verified,
                "candidates": self.candidates, "baselines": self.baselines,
                "n_trials": self.n_trials, "physics_simulations": self.physics_simulations,
                "message": self.message, "pareto": self.pareto}


# ---- the problem --------------------------------------------------------------------------
def envelope_frame(geometries: pd.DataFrame, sc: SearchConfig) -> pd.DataFrame:
    """Every geometry (rows) at every envelope point: len(geometries) * n_points design rows,
    candidate-major; fields neither searched nor in the envelope take the nominal."""
    pts = sc.envelope.points()
    nominal = Design().to_dict()
    g = geometries.reset_index(drop=True)
    rows = pd.DataFrame({k: np.repeat(g[k].to_numpy(), len(pts)) for k in sc.parameters})
    for k in pts.columns:
        rows[k] = np.tile(pts[k].to_numpy(), len(g))
    for k, v in nominal.items():
        if k not in rows.columns:
            rows[k] = v
    rows["candidate"] = np.repeat(np.arange(len(g)), len(pts))
    return rows


def rated_frame(geometries: pd.DataFrame, sc: SearchConfig) -> pd.DataFrame:
    """Each geometry at the rated flow (nominal temperature and ripple)."""
    nominal = Design().to_dict()
    rows = geometries[list(sc.parameters)].reset_index(drop=True).copy()
    for k, v in nominal.items():
        if k not in rows.columns:
            rows[k] = v
    rows["flow_lpm"] = sc.rated_flow_lpm
    return rows


def _quantile(values: np.ndarray, q: float) -> np.ndarray:
    """Quantile along axis 1 (q = 1: the max); NaN anywhere gives NaN."""
    return np.quantile(values, q, axis=1) if q < 1 else values.max(axis=1)


def score_surrogate(wb, geometries: pd.DataFrame, sc: SearchConfig) -> pd.DataFrame:
    """Predicted objective and constraints of each geometry over the envelope (batched)."""
    n_pts = sc.envelope.n
    pred = wb.predict(envelope_frame(geometries, sc).drop(columns="candidate"), warn=False)
    oaspl = pred[f"{noise_target(wb)}_mean"].to_numpy(float).reshape(-1, n_pts)
    p_hard = (pred["p_hard"].to_numpy(float).reshape(-1, n_pts).max(axis=1)
              if "p_hard" in pred.columns else np.zeros(len(geometries)))
    if sc.margin_source == "rom":
        margin = pred["stability_margin_rom"].to_numpy(float)
    else:
        margin = (pred["stability_margin_mean"] - sc.k_std * pred["stability_margin_std"]
                  ).to_numpy(float)
    margin = margin.reshape(-1, n_pts)
    rated = wb.predict(rated_frame(geometries, sc), warn=False)
    p_in = rated["p_in_mpa_rom"].to_numpy(float)
    usable = np.isfinite(oaspl).all(axis=1) & np.isfinite(margin).all(axis=1)
    return pd.DataFrame({"objective_db": np.where(usable, _quantile(oaspl, sc.objective_quantile),
                                                  PENALTY_DB),
                         "min_margin": np.where(usable, margin.min(axis=1), -1.0),
                         "p_in_rated_mpa": p_in,
                         "dp_rated_mpa": p_in - Design().tank_pressure_mpa,
                         "max_p_hard": np.where(usable, p_hard, 1.0),
                         "usable": usable})


def noise_target(wb) -> str:
    """The noise the search minimizes: the worst case over both attractors when the model
    learned it (oaspl_worst_db), else the run from rest (models trained before it existed)."""
    return "oaspl_worst_db" if "oaspl_worst_db" in wb.targets else "oaspl_proxy_db"


def constraint_values(min_margin: float, p_in: float, sc: SearchConfig,
                      max_p_hard: float = 0.0) -> dict[str, float]:
    """Optuna constraint values (feasible when <= 0)."""
    c = {"margin": sc.m_min - min_margin, "p_hard": max_p_hard - sc.p_hard_max}
    p = p_in if np.isfinite(p_in) else 1e3
    if sc.p_in_max_mpa > 0:
        c["p_in_max"] = p - sc.p_in_max_mpa
    if sc.p_in_min_mpa > 0:
        c["p_in_min"] = sc.p_in_min_mpa - p
    return c


def verify_physics(geometries: pd.DataFrame, sc: SearchConfig, **evaluate_options):
    """Physics over the envelope for each geometry: per-candidate figures and the rows."""
    n_pts = sc.envelope.n
    frame = envelope_frame(geometries, sc)
    rows = evaluate(frame.drop(columns="candidate"), **evaluate_options)
    rows["candidate"] = frame["candidate"].to_numpy()
    ok = (rows["status"] == "ok").to_numpy().reshape(-1, n_pts)
    oaspl = rows["oaspl_worst_db"].to_numpy(float).reshape(-1, n_pts)
    margin = rows["stability_margin"].to_numpy(float).reshape(-1, n_pts)
    excited = rows["self_excited"].fillna(True).to_numpy(bool).reshape(-1, n_pts)
    hard = rows["hard_excited"].fillna(True).to_numpy(bool).reshape(-1, n_pts)
    rated = evaluate(rated_frame(geometries, sc), simulate=False)
    p_in = rated["p_in_mpa"].to_numpy(float)
    figures = []
    for i in range(len(geometries)):
        all_ok = bool(ok[i].all())
        c = constraint_values(float(np.nanmin(margin[i])) if all_ok else -1.0, p_in[i], sc)
        feasible = (all_ok and not excited[i].any() and not hard[i].any()
                    and all(v <= 0 for v in c.values()))
        figures.append({
            "worst_oaspl_db": float(np.nanmax(oaspl[i])) if all_ok else None,
            "objective_db": float(_quantile(oaspl[i:i + 1], sc.objective_quantile)[0])
            if all_ok else None,
            "min_margin": float(np.nanmin(margin[i])) if all_ok else None,
            "self_excited_points": int(excited[i].sum()),
            "hard_excited_points": int(hard[i].sum()),
            "failed_points": int((~ok[i]).sum()),
            "p_in_rated_mpa": float(p_in[i]),
            "feasible": bool(feasible)})
    return figures, rows


def distinct_top(trials: pd.DataFrame, sc: SearchConfig, bounds: dict, k: int) -> pd.DataFrame:
    """Greedy: the best trials, each at least min_distance (unit cube, inf-norm) from those
    already taken."""
    picked, units = [], []
    lo = np.array([bounds[p][0] for p in sc.parameters])
    span = np.array([bounds[p][1] - bounds[p][0] for p in sc.parameters])
    span = np.where(span > 0, span, 1.0)
    for _, row in trials.iterrows():
        u = (row[list(sc.parameters)].to_numpy(float) - lo) / span
        if all(np.max(np.abs(u - v)) >= sc.min_distance for v in units):
            picked.append(row)
            units.append(u)
        if len(picked) == k:
            break
    return pd.DataFrame(picked).reset_index(drop=True)


def baseline_geometries(sc: SearchConfig) -> pd.DataFrame:
    nominal = Design().to_dict()
    rows = [{**{p: nominal[p] for p in sc.parameters}, "orifice_diameter_mm": d}
            for d in (1.8, 2.5)]
    return pd.DataFrame(rows, index=["nominal_1.8mm", "baseline_2.5mm"])


# ---- Optuna -------------------------------------------------------------------------------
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

    def objective(trial):
        g = {p: trial.suggest_float(p, *bounds[p]) for p in sc.parameters}
        s = score_surrogate(wb, pd.DataFrame([g]), sc).iloc[0]
        for k, v in constraint_values(s["min_margin"], s["p_in_rated_mpa"], sc,
                                      s["max_p_hard"]).items():
            trial.set_constraint(k, float(v))
        for k in ("min_margin", "p_in_rated_mpa", "max_p_hard", "usable"):
            trial.set_user_attr(k, float(s[k]) if k != "usable" else bool(s[k]))
        if sc.multi_objective:
            return float(s["objective_db"]), float(s["dp_rated_mpa"])
        return float(s["objective_db"])

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study.optimize(objective, n_trials=todo, show_progress_bar=progress is not False
                   and _is_tty())
    return todo


def _enqueue_prescreened(wb, study, sc: SearchConfig, bounds: dict) -> None:
    """Score a seeded LHS of candidates with the surrogate (batched) and start the study from
    the best feasible ones (or the closest to feasible)."""
    from scipy.stats import qmc

    u = qmc.LatinHypercube(d=len(sc.parameters), rng=np.random.default_rng(sc.seed)).random(
        sc.prescreen)
    geoms = pd.DataFrame({p: bounds[p][0] + u[:, j] * (bounds[p][1] - bounds[p][0])
                          for j, p in enumerate(sc.parameters)})
    s = score_surrogate(wb, geoms, sc)
    viol = (s["min_margin"].rsub(sc.m_min).clip(lower=0)
            + (s["max_p_hard"] - sc.p_hard_max).clip(lower=0))
    order = np.lexsort((s["objective_db"].to_numpy(), viol.to_numpy()))
    for i in order[:sc.enqueue]:
        study.enqueue_trial({p: float(geoms[p][i]) for p in sc.parameters})
    log.info("prescreen: %d candidates, %d predicted feasible; enqueued %d", sc.prescreen,
             int((viol == 0).sum()), min(sc.enqueue, len(order)))


def _is_tty() -> bool:
    import sys

    return sys.stderr.isatty()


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


def optimize(wb, envelope=None, n_trials: int = 200, constraints: dict | None = None,
             study: str | None = None, storage: str = "", sc: SearchConfig | None = None,
             progress: bool | None = None, write: bool = True, dataset: str | None = None,
             **evaluate_options) -> SearchResult:
    """Search on the surrogate, verify the top-k with the physics, write the outputs.

    envelope: an Envelope or {"flow_lpm": [...], ...}; constraints: overrides of the search
    settings ({"m_min": 0.1, "p_in_max_mpa": 3.0, "margin_source": "surrogate", ...})."""
    from training.envelope import Envelope

    sc = sc or SearchConfig()
    changes: dict = {"n_trials": n_trials, **_checked_constraints(constraints)}
    if envelope is not None:
        env = envelope if isinstance(envelope, Envelope) else _envelope_from(envelope)
        changes.update(flow_lpm=env.flow_lpm, fluid_temp_c=env.fluid_temp_c,
                       ripple_freq_hz=env.ripple_freq_hz)
    import dataclasses

    sc = dataclasses.replace(sc, **changes)
    # default name: one study per model version and problem (another envelope or constraint
    # starts its own study; the same problem resumes)
    name = safe_name(study or sc.study or f"{wb.name}-{wb.version}-{sc.problem_key()[:8]}",
                     "study name")
    with study_lock(name):
        return _optimize_locked(wb, name, sc, storage, progress, write, dataset,
                                evaluate_options)


def _envelope_from(envelope):
    from training.envelope import ENVELOPE_FIELDS, Envelope

    if not isinstance(envelope, dict):
        raise SearchError(f"envelope must be an Envelope or a dict of {list(ENVELOPE_FIELDS)}, "
                          f"got {type(envelope).__name__}")
    bad = [k for k in envelope if k not in ENVELOPE_FIELDS]
    if bad:
        import difflib

        hints = {k: difflib.get_close_matches(k, ENVELOPE_FIELDS, n=1, cutoff=0.4) for k in bad}
        text = ", ".join(f"{k!r}" + (f" (did you mean {h[0]!r}?)" if h else "")
                         for k, h in hints.items())
        raise SearchError(f"envelope key(s) {text} unknown; valid keys: "
                          f"{list(ENVELOPE_FIELDS)}")
    out = {}
    for k, v in envelope.items():
        vals = np.atleast_1d(np.asarray(v, dtype=object))
        if vals.size == 0 or not all(isinstance(x, (int, float, np.number))
                                     and not isinstance(x, bool) and np.isfinite(x)
                                     for x in vals):
            raise SearchError(f"envelope {k} = {v!r} must be a non-empty list of numbers")
        for x in vals:
            try:
                Design(**{k: float(x)})
            except ValueError as exc:
                raise SearchError(f"envelope {k}: {exc}") from None
        out[k] = tuple(float(x) for x in vals)
    return Envelope(**out)


def _checked_constraints(constraints) -> dict:
    import dataclasses

    if constraints is None:
        return {}
    if not isinstance(constraints, dict):
        raise SearchError(f"constraints must be a dict of [search] settings, got "
                          f"{type(constraints).__name__}")
    known = {f.name for f in dataclasses.fields(SearchConfig)}
    bad = sorted(set(constraints) - known)
    if bad:
        raise SearchError(f"unknown search setting(s) {bad}; valid: {sorted(known)}")
    return dict(constraints)


def _optimize_locked(wb, name, sc, storage, progress, write, dataset, evaluate_options):
    from training.search_report import write_outputs

    spec = wb.surrogate.features
    bounds = {p: spec.ranges[p] for p in sc.parameters}
    t0 = time.perf_counter()
    st = open_study(name, sc, storage or sc.storage, {"model_version": wb.version})
    ran = run_trials(wb, st, sc, bounds, progress)
    trials = trials_frame(st, sc)
    search_s = time.perf_counter() - t0
    feasible = trials[trials["feasible"]].sort_values("objective_db") if len(trials) else trials
    n_pts = sc.envelope.n
    base_fig, base_rows = verify_physics(baseline_geometries(sc), sc, **evaluate_options)
    baselines = {k: f for k, f in zip(("nominal_1.8mm", "baseline_2.5mm"), base_fig)}
    sims = {"search": 0, "baselines": 2 * n_pts}
    if feasible.empty:
        best = trials["min_margin"].max() if len(trials) else float("nan")
        msg = (f"no design is predicted feasible in {len(trials)} trials: the largest minimum "
               f"margin over the envelope was {best:.4f}, below m_min = {sc.m_min}; lower m_min, "
               "relax the inlet-pressure bounds or widen the space. Nothing is recommended.")
        result = SearchResult(name, None, None, [], baselines, len(trials),
                              {**sims, "verification": 0}, msg)
        if write:
            result.folder = write_outputs(result, st, trials, sc, pd.DataFrame(), base_rows)
        raise SearchInfeasible(msg)
    pool = feasible
    if sc.multi_objective:
        pareto_ids = {t.number for t in st.best_trials}
        pool = pd.concat([feasible[feasible["trial"].isin(pareto_ids)],
                          feasible[~feasible["trial"].isin(pareto_ids)]])
    top = distinct_top(pool, sc, bounds, sc.top_k)
    t1 = time.perf_counter()
    figures, rows = verify_physics(top[list(sc.parameters)], sc, **evaluate_options)
    verify_s = time.perf_counter() - t1
    sims["verification"] = len(top) * n_pts
    candidates = []
    for i, f in enumerate(figures):
        candidates.append({"trial": int(top["trial"][i]),
                           "design": {p: float(top[p][i]) for p in sc.parameters},
                           "predicted": {"objective_db": float(top["objective_db"][i]),
                                         "min_margin": float(top["min_margin"][i]),
                                         "p_in_rated_mpa": float(top["p_in_rated_mpa"][i])},
                           "verified": f})
    ok = [c for c in candidates if c["verified"]["feasible"]]
    pareto = [c for c in candidates if sc.multi_objective]
    if ok:
        best = min(ok, key=lambda c: c["verified"]["objective_db"])
        msg = (f"recommended trial {best['trial']}: verified worst-case OASPL proxy "
               f"{best['verified']['worst_oaspl_db']:.1f} dB (both attractors), minimum margin "
               f"{best['verified']['min_margin']:.4f}, hard-excited at none of {n_pts} "
               "envelope points "
               f"({len(ok)} of {len(candidates)} candidates verified feasible)")
        recommended = {**Design().to_dict(), **best["design"]}
        for k in ("flow_lpm", "fluid_temp_c", "ripple_freq_hz"):
            recommended.pop(k, None)
        verified = {**best["verified"], "trial": best["trial"]}
    else:
        msg = (f"none of the {len(candidates)} predicted-feasible candidates held up in the "
               "physics (margin, self- or hard excitation, or failed points); nothing is "
               "recommended: "
               "more trials, a larger top_k or margin_source='surrogate' with a larger k_std")
        recommended, verified = None, None
    result = SearchResult(name, recommended, verified, candidates, baselines, len(trials),
                          sims, msg, pareto=pareto)
    result.timings = {"search_s": round(search_s, 2), "verify_s": round(verify_s, 2),
                      "trials_run_now": ran}
    if write:
        result.folder = write_outputs(result, st, trials, sc, rows, base_rows)
        if dataset:
            _save_verified_rows(dataset, name, rows)
    if recommended is None:
        raise SearchInfeasible(msg)
    return result


def _save_verified_rows(dataset: str, study: str, rows: pd.DataFrame) -> None:
    """Verified points become a training-split part (the next training can use them)."""
    from data_gen.store import DatasetStore
    from rom.errors import LockedError

    store = DatasetStore(dataset)
    if not store.exists():
        log.warning("dataset %s not found: verified points not saved", dataset)
        return
    try:
        with store.writing(wait_s=30):
            _write_verified_part(store, study, rows)
    except LockedError as exc:
        log.warning("verified points not saved to the dataset: %s", exc)


def _write_verified_part(store, study: str, rows: pd.DataFrame) -> None:
    from rom.design import DESIGN_COLUMNS
    from rom.evaluation import OUTPUT_COLUMNS

    out = rows[list(DESIGN_COLUMNS) + list(OUTPUT_COLUMNS)].copy()
    key = pd.util.hash_pandas_object(out[list(DESIGN_COLUMNS)], index=False)
    out.insert(0, "sample_id", [f"search-{study}-{h:016x}" for h in key.to_numpy()])
    out = out.drop_duplicates("sample_id")
    tag = f"search-{study}-{len(out)}-{int(time.time())}"
    path = store.write_extra_part("train", tag, out)
    if path is not None:
        store.register_extra("train", path, "search", study=study)
        log.info("verified points written to %s", path)
