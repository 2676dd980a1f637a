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

from rom.artifacts import safe_name
from rom.design import Design
from rom.errors import WorkbenchError
from rom.evaluation import evaluate
from studies.search.config import SearchConfig, envelope_from
from studies.search.objective import parse_objective
from studies.search.problem import (
    baseline_geometries,
    constraint_values,
    envelope_frame,
    quantile_over_points,
    rated_frame,
)
from studies.search.study import (
    SearchError,
    open_study,
    run_trials,
    study_lock,
    trials_frame,
)

log = logging.getLogger(__name__)


# The operating point: set by the envelope, not part of a recommended geometry.
OPERATING = ("flow_lpm", "fluid_temp_c", "ripple_freq_hz")


class SearchInfeasible(WorkbenchError, RuntimeError):
    """No design met the constraints (predicted, or verified); the message says how close."""


@dataclass
class SearchResult:
    study: str
    recommended: Design | None  # the best verified design (at the nominal operating point)
    verified: dict | None  # its verified figures over the envelope
    candidates: list[dict]  # the verified top-k
    baselines: dict  # nominal 1.8 mm and the 2.5 mm baseline, verified over the envelope
    n_trials: int
    physics_simulations: dict  # {"search": 0, "verification": k * points, ...}
    message: str
    folder: Path | None = None
    pareto: list[dict] = field(default_factory=list)
    timings: dict = field(default_factory=dict)  # search_s, verify_s, trials_run_now
    bounds: dict = field(default_factory=dict)  # searched parameter -> (lo, hi)

    def on_bounds(self, fraction: float = 0.01) -> dict[str, str]:
        """Recommended parameters within `fraction` of the span from a bound of the searched
        space: where an engineer asks to widen the space."""
        out = {}
        if self.recommended is None:
            return out
        for k, (lo, hi) in self.bounds.items():
            v, tol = getattr(self.recommended, k), fraction * (hi - lo)
            if v <= lo + tol:
                out[k] = f"at the lower bound {lo:g}"
            elif v >= hi - tol:
                out[k] = f"at the upper bound {hi:g}"
        return out

    def recommended_geometry(self) -> dict | None:
        """The recommended design's parameters without the operating point (the envelope
        sets flow, temperature and ripple frequency)."""
        if self.recommended is None:
            return None
        return {k: v for k, v in self.recommended.to_dict().items() if k not in OPERATING}

    def to_frame(self) -> pd.DataFrame:
        """The verified figures over the envelope: the baselines, the recommendation and
        every verified candidate, a row each."""
        rows = [{"design": name, **f} for name, f in self.baselines.items()]
        if self.verified is not None:
            rows.append({"design": f"recommended (trial {self.verified['trial']})",
                         **self.verified})
        rows += [{"design": f"candidate (trial {c['trial']})", **c["verified"]}
                 for c in self.candidates]
        cols = ["design", "worst_oaspl_db", "objective_db", "min_margin",
                "self_excited_points", "hard_excited_points", "failed_points",
                "p_in_rated_mpa", "feasible"]
        df = pd.DataFrame(rows).reindex(columns=cols)
        df.attrs["units"] = {"worst_oaspl_db": "dB(A) proxy", "objective_db": "dB(A) proxy",
                             "min_margin": "-", "p_in_rated_mpa": "MPa"}
        return df

    def __repr__(self) -> str:
        head = f"SearchResult(study={self.study!r}, {self.n_trials} trials"
        if self.verified is None:
            return f"{head}, nothing recommended; .message says why)"
        v = self.verified
        return (f"{head}; recommended {self.recommended!r}: worst OASPL "
                f"{v['worst_oaspl_db']:.1f} dB, min margin {v['min_margin']:+.4f}, hard-excited "
                f"at {v['hard_excited_points']} points; .to_frame() for the verified table"
                + (f", outputs in {self.folder})" if self.folder else ")"))

    def to_dict(self) -> dict:
        return {"study": self.study, "recommended": self.recommended_geometry(),
                "on_bounds": self.on_bounds(),
                "verified": self.verified,
                "candidates": self.candidates, "baselines": self.baselines,
                "n_trials": self.n_trials, "physics_simulations": self.physics_simulations,
                "message": self.message, "pareto": self.pareto}


def verify_physics(geometries: pd.DataFrame, sc: SearchConfig, **evaluate_options):
    """Physics over the envelope for each geometry: per-candidate figures and the rows."""
    n_pts = sc.envelope.n
    frame = envelope_frame(geometries, sc)
    rows = evaluate(frame.drop(columns="candidate"), **evaluate_options)
    rows["candidate"] = frame["candidate"].to_numpy()
    ok = (rows["status"] == "ok").to_numpy().reshape(-1, n_pts)
    oaspl = rows["oaspl_worst_db"].to_numpy(float).reshape(-1, n_pts)
    level = parse_objective(sc.objective).from_physics(rows).reshape(-1, n_pts)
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
            "objective_db": float(quantile_over_points(level[i:i + 1],
                                                       sc.objective_quantile)[0])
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


def optimize(wb, envelope=None, n_trials: int = 200, constraints: dict | None = None,
             study: str | None = None, storage: str = "", sc: SearchConfig | None = None,
             progress: bool | None = None, write: bool = True, dataset: str | None = None,
             **evaluate_options) -> SearchResult:
    """Search on the surrogate, verify the top-k with the physics, write the outputs.

    envelope: an Envelope or {"flow_lpm": [...], ...}; constraints: overrides of the search
    settings ({"m_min": 0.1, "p_in_max_mpa": 3.0, "margin_source": "surrogate", ...})."""

    sc = sc or SearchConfig()
    changes: dict = {"n_trials": n_trials, **_checked_constraints(constraints)}
    if envelope is not None:
        env = envelope_from(envelope, error=SearchError)
        changes.update(flow_lpm=env.flow_lpm, fluid_temp_c=env.fluid_temp_c,
                       ripple_freq_hz=env.ripple_freq_hz)
    import dataclasses

    sc = dataclasses.replace(sc, **changes)
    objective = parse_objective(sc.objective, SearchError)
    if objective.bands is not None and wb.surrogate.spectrum is None:
        raise SearchError(f"objective = {sc.objective!r} needs the spectrum model, which model "
                          f"{wb.name!r} version {wb.version} lacks; retrain with `make train` "
                          "or use objective = 'oaspl'")
    # default name: one study per model version and problem (another envelope or constraint
    # starts its own study; the same problem resumes)
    name = safe_name(study or sc.study or f"{wb.name}-{wb.version}-{sc.problem_key()[:8]}",
                     "study name")
    with study_lock(name):
        return _optimize_locked(wb, name, sc, storage, progress, write, dataset,
                                evaluate_options)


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
    """Search (resuming the study), verify the baselines and the distinct top-k, recommend."""
    from studies.search.report import write_outputs

    bounds = {p: wb.surrogate.features.ranges[p] for p in sc.parameters}
    t0 = time.perf_counter()
    st = open_study(name, sc, storage or sc.storage, {"model_version": wb.version})
    ran = run_trials(wb, st, sc, bounds, progress)
    trials = trials_frame(st, sc)
    search_s = time.perf_counter() - t0
    feasible = trials[trials["feasible"]].sort_values("objective_db") if len(trials) else trials
    n_pts = sc.envelope.n
    log.info("search %s: %d trials done in %.1f s; physics of the 2 baselines at %d envelope "
             "points", name, len(trials), search_s, n_pts)
    base_fig, base_rows = verify_physics(baseline_geometries(sc), sc, **evaluate_options)
    baselines = dict(zip(("nominal_1.8mm", "baseline_2.5mm"), base_fig))
    sims = {"search": 0, "baselines": 2 * n_pts, "verification": 0}
    if feasible.empty:
        msg = _none_predicted_feasible(trials, sc)
        result = SearchResult(name, None, None, [], baselines, len(trials), sims, msg,
                              bounds=bounds)
        if write:
            result.folder = write_outputs(result, st, trials, sc, pd.DataFrame(), base_rows)
        raise SearchInfeasible(msg)
    pool = feasible
    if sc.multi_objective:  # the Pareto front first
        pareto_ids = {t.number for t in st.best_trials}
        pool = pd.concat([feasible[feasible["trial"].isin(pareto_ids)],
                          feasible[~feasible["trial"].isin(pareto_ids)]])
    top = distinct_top(pool, sc, bounds, sc.top_k)
    t1 = time.perf_counter()
    log.info("search %s: verifying the top %d distinct candidates with the physics (%d runs)",
             name, len(top), len(top) * n_pts)
    figures, rows = verify_physics(top[list(sc.parameters)], sc, **evaluate_options)
    log.info("search %s: verified in %.1f s", name, time.perf_counter() - t1)
    sims["verification"] = len(top) * n_pts
    candidates = _candidates(top, figures, sc)
    if sc.min_yield > 0:
        _add_yields(wb, candidates, sc)
    recommended, verified, msg = _recommend(candidates, n_pts, sc.min_yield,
                                            parse_objective(sc.objective).text)
    result = SearchResult(name, recommended, verified, candidates, baselines, len(trials),
                          sims, msg, pareto=candidates if sc.multi_objective else [],
                          timings={"search_s": round(search_s, 2),
                                   "verify_s": round(time.perf_counter() - t1, 2),
                                   "trials_run_now": ran}, bounds=bounds)
    if write:
        result.folder = write_outputs(result, st, trials, sc, rows, base_rows)
        if dataset:
            _save_verified_rows(dataset, name, rows)
    if recommended is None:
        raise SearchInfeasible(msg)
    return result


def _none_predicted_feasible(trials: pd.DataFrame, sc: SearchConfig) -> str:
    best = trials["min_margin"].max() if len(trials) else float("nan")
    p_hard = trials["max_p_hard"].min() if len(trials) else float("nan")
    return (f"no design is predicted feasible in {len(trials)} trials: the largest minimum "
            f"margin over the envelope was {best:.4f} (m_min = {sc.m_min}) and the smallest "
            f"worst-point p_hard {p_hard:.3f} (p_hard_max = {sc.p_hard_max}); lower m_min, "
            "raise p_hard_max, relax the inlet-pressure bounds or widen the space. Nothing is "
            "recommended.")


def _candidates(top: pd.DataFrame, figures: list[dict], sc: SearchConfig) -> list[dict]:
    """Each verified candidate: its trial, design, predicted and verified figures."""
    return [{"trial": int(top["trial"][i]),
             "design": {p: float(top[p][i]) for p in sc.parameters},
             "predicted": {"objective_db": float(top["objective_db"][i]),
                           "min_margin": float(top["min_margin"][i]),
                           "p_in_rated_mpa": float(top["p_in_rated_mpa"][i])},
             "verified": f} for i, f in enumerate(figures)]


def _add_yields(wb, candidates: list[dict], sc: SearchConfig) -> None:
    """The predicted tolerance yield of each verified-feasible candidate (surrogate Monte
    Carlo over the [tolerances] table at every envelope point)."""
    from studies.analyses.common import settings
    from studies.analyses.tolerance import predicted_yield, tolerance_table

    table, s = tolerance_table(), settings()
    for c in candidates:
        if c["verified"]["feasible"]:
            d = Design.from_dict({k: v for k, v in c["design"].items() if k not in OPERATING})
            c["verified"]["predicted_yield"] = predicted_yield(
                wb, d, table, sc.yield_samples, sc.envelope, s.noise_limit_db, s.m_min,
                sc.seed)
    log.info("tolerance yields of the feasible candidates: %s",
             [round(c["verified"].get("predicted_yield", float("nan")), 3) for c in candidates])


def _recommend(candidates: list[dict], n_pts: int, min_yield: float = 0.0,
               objective: str = "oaspl"):
    """(recommended design, its verified figures, message): the best verified-feasible one
    (with min_yield > 0: among those whose predicted tolerance yield reaches it)."""
    ok = [c for c in candidates if c["verified"]["feasible"]]
    if min_yield > 0:
        ok = [c for c in ok if c["verified"].get("predicted_yield", 0.0) >= min_yield]
    if not ok:
        why = (f" with a predicted tolerance yield of at least {min_yield:g}"
               if min_yield > 0 else "")
        return None, None, (
            f"none of the {len(candidates)} predicted-feasible candidates held up in the "
            f"physics{why} (margin, self- or hard excitation, failed points or yield); nothing "
            "is recommended: more trials, a larger top_k, a lower min_yield or "
            "margin_source='surrogate' with a larger k_std")
    best = min(ok, key=lambda c: c["verified"]["objective_db"])
    v = best["verified"]
    level = ("" if objective == "oaspl" else
             f"objective {objective} {v['objective_db']:.1f} dB (run from rest), ")
    msg = (f"recommended trial {best['trial']}: {level}verified worst-case OASPL proxy "
           f"{v['worst_oaspl_db']:.1f} dB (both attractors), minimum margin "
           f"{v['min_margin']:.4f}, hard-excited at none of {n_pts} envelope points "
           f"({len(ok)} of {len(candidates)} candidates verified feasible)")
    geometry = {k: v for k, v in best["design"].items() if k not in OPERATING}
    return Design.from_dict(geometry), {**v, "trial": best["trial"]}, msg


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
