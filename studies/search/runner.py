"""Design search: Optuna on the surrogate (or a grid sweep for one or two parameters) over the
operating envelope under the functional spec, then the top-k distinct candidates re-verified
with the physics (envelope, spec, opening transient, robustness). The recommendation is the
best verified in-spec design, never an unverified one; with none, the best compromise and the
requirement that binds."""

from __future__ import annotations

import logging
import time

import numpy as np
import pandas as pd

from rom.artifacts import safe_name
from rom.design import Design
from studies.common import as_design
from studies.installation import InstallationConfig, installation_box
from studies.search.config import SearchConfig, envelope_from
from studies.search.objective import parse_objective
from studies.search.problem import Problem, baseline_designs
from studies.search.recommend import recommend
from studies.search.result import OPERATING, SearchInfeasible, SearchResult
from studies.search.study import SearchError, open_study, run_trials, study_lock, trials_frame
from studies.search.verify import verify_physics
from studies.spec import SpecConfig, resolve

log = logging.getLogger(__name__)


def distinct_top(trials: pd.DataFrame, sc: SearchConfig, bounds: dict, k: int) -> pd.DataFrame:
    """Greedy: the best trials, each at least min_distance (unit cube, inf-norm) from those
    already taken.

    Parameters
    ----------
    trials : pandas.DataFrame
        The trials, best first, with a column per searched parameter.
    sc : SearchConfig
        The search settings (``parameters``, ``min_distance``).
    bounds : dict of str to (float, float)
        The searched ranges, which scale the unit cube.
    k : int
        The most trials taken.

    Returns
    -------
    pandas.DataFrame
        The picked trials, in order (index 0..k-1).

    Examples
    --------
    >>> import pandas as pd
    >>> from studies.search.config import SearchConfig
    >>> from studies.search.runner import distinct_top
    >>> sc = SearchConfig(parameters=("orifice_diameter_mm", "seat_diameter_mm"))
    >>> trials = pd.DataFrame({"number": [3, 7, 9], "orifice_diameter_mm": [1.8, 1.81, 2.2],
    ...                        "seat_diameter_mm": [5.0, 5.0, 5.5]})
    >>> bounds = {"orifice_diameter_mm": (1.4, 2.6), "seat_diameter_mm": (4.0, 6.0)}
    >>> [int(n) for n in distinct_top(trials, sc, bounds, 10)["number"]]
    [3, 9]
    """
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


def checked_settings(sc: SearchConfig, spec: SpecConfig, constraints) -> tuple:
    """(sc, spec) with `constraints` applied: keys of [search] or [spec], each checked by its
    section's schema (a ConfigError names the key, the value and what is valid).

    Parameters
    ----------
    sc : SearchConfig
        The [search] settings.
    spec : SpecConfig
        The [spec] settings.
    constraints : dict or None
        Keys of either section with their values; None changes nothing.

    Returns
    -------
    sc : SearchConfig
        With the [search] keys applied.
    spec : SpecConfig
        With the [spec] keys applied.

    Raises
    ------
    SearchError
        Not a dict, or a key of neither section ("did you mean").
    ConfigError
        A value the section's schema rejects.

    Examples
    --------
    >>> from studies.search.config import SearchConfig
    >>> from studies.spec import SpecConfig
    >>> from studies.search.runner import checked_settings
    >>> sc, spec = checked_settings(SearchConfig(), SpecConfig(),
    ...                             {"n_trials": 50, "require_stable": True})
    >>> sc.n_trials, spec.require_stable
    (50, True)
    """
    if constraints is None:
        return sc, spec
    if not isinstance(constraints, dict):
        raise SearchError(f"constraints must be a dict of [search] or [spec] settings, got "
                          f"{type(constraints).__name__}")
    from rom.errors import with_suggestions

    s_keys, p_keys = set(SearchConfig.model_fields), set(SpecConfig.model_fields)
    bad = sorted(set(constraints) - s_keys - p_keys)
    if bad:
        raise SearchError(f"unknown search setting(s) {with_suggestions(bad, s_keys | p_keys)}"
                          f"; valid: [search] {sorted(s_keys)}, [spec] {sorted(p_keys)}")
    return (sc.replace(**{k: v for k, v in constraints.items() if k in s_keys}),
            spec.replace(**{k: v for k, v in constraints.items() if k in p_keys}))


def make_problem(wb, sc: SearchConfig, spec: SpecConfig, base=None,
                 tolerances: dict | None = None, installation=None,
                 reference: str | None = None) -> Problem:
    """The problem of this search: the base design (its unsearched parameters must lie in the
    trained space), the spec resolved on its reference, the trained ranges, the installation
    ([installation], or an InstallationConfig or a dict of its keys) resolved on them.
    reference: 'base' (the base design's limits: a retrofit's default), 'nominal', a design
    file, or None ([spec] reference).

    Parameters
    ----------
    wb : Workbench
        The loaded surrogate (its trained ranges and fixed values).
    sc : SearchConfig
        The [search] settings.
    spec : SpecConfig
        The [spec] settings.
    base : Design, dict or path, optional
        The base design; default [search] base, else the nominal.
    tolerances : dict, optional
        The [tolerances] table; default the config's.
    installation : InstallationConfig or dict, optional
        The installation; default the config's [installation].
    reference : str, optional
        Whose figures the relative limits are taken on (see above).

    Returns
    -------
    Problem
        The search problem.

    Raises
    ------
    SearchError
        A searched parameter held fixed in training, a base design outside the trained space,
        [search] ranges outside it or of an unsearched parameter, a spec that cannot be
        resolved, or a bad installation.

    Examples
    --------
    >>> from studies.search.runner import make_problem
    >>> problem = make_problem(wb, sc, spec)  # doctest: +SKIP
    """
    ranges = wb.trained_ranges
    missing = [p for p in sc.parameters if p not in ranges]
    if missing:
        raise SearchError(f"parameters {missing} were held fixed in training (model "
                          f"{wb.name!r}); searchable: {sorted(ranges)}")
    base_d = as_design(base if base is not None else (sc.base or Design()), "base design",
                       SearchError)
    for k, (lo, hi) in ranges.items():
        v = getattr(base_d, k)
        if k not in sc.parameters and k not in OPERATING and not lo <= v <= hi:
            raise SearchError(f"the base design's {k} = {v:g} is outside the trained range "
                              f"[{lo:g}, {hi:g}]: the surrogate would extrapolate; search it "
                              "(--vary) or retrain over a wider [space]")
    bounds = {p: ranges[p] for p in sc.parameters}
    for k, (lo, hi) in sc.ranges.items():
        if k not in bounds:
            raise SearchError(f"[search] ranges names {k!r}, which is not searched; searched: "
                              f"{list(sc.parameters)}")
        if lo < ranges[k][0] or hi > ranges[k][1]:
            raise SearchError(f"[search] ranges: {k} [{lo:g}, {hi:g}] leaves the trained "
                              f"[{ranges[k][0]:g}, {ranges[k][1]:g}]")
        bounds[k] = (float(lo), float(hi))
    try:
        if reference not in (None, "base"):
            spec = spec.replace(reference=str(reference))
        limits = resolve(spec, base_d if reference == "base" else None, sc.envelope)
    except ValueError as exc:
        raise SearchError(f"the spec cannot be resolved: {exc}") from None
    if tolerances is None:
        from rom.config import load_config

        tolerances = dict(load_config().tolerances.table)
    ic = installation_config(installation)
    box = installation_box(ic, ranges, base_d, SearchError, wb.fixed_values)
    return Problem(sc, limits, base_d, bounds, tolerances, box, box.inner(sc.seed, ic.samples),
                   ic)


def installation_config(installation) -> InstallationConfig:
    """[installation] of the config (None), an InstallationConfig, or a dict of its keys
    (checked by its schema: a ConfigError names the key and what is valid).

    Parameters
    ----------
    installation : None, InstallationConfig or dict
        The installation.

    Returns
    -------
    InstallationConfig
        The section (an InstallationConfig given is returned as is).

    Raises
    ------
    SearchError
        Neither None, an InstallationConfig nor a dict.
    ConfigError
        A key or value the schema rejects.

    Examples
    --------
    >>> from studies.search.runner import installation_config
    >>> ic = installation_config({})
    >>> installation_config(ic) is ic
    True
    """
    if installation is None:
        from rom.config import load_config

        return load_config().installation
    if isinstance(installation, InstallationConfig):
        return installation
    if not isinstance(installation, dict):
        raise SearchError(f"installation must be a dict of [installation] keys, got "
                          f"{type(installation).__name__}")
    return InstallationConfig.parse(installation)


def study_key(problem: Problem) -> str:
    """What decides a study's landscape: [search], the spec's limits and the base design; a
    study resumes only under the same key.

    The installation box and its risk set are part of it too.

    Parameters
    ----------
    problem : Problem
        The search problem.

    Returns
    -------
    str
        16 hex digits (`SearchConfig.problem_key`).

    Examples
    --------
    >>> from studies.search.runner import study_key
    >>> study_key(problem)  # doctest: +SKIP
    '5200bb52d0045a3b'
    """
    return problem.sc.problem_key({"limits": [r["limit"] for r in problem.limits.rows()],
                                   "base": problem.base.changes(),
                                   "spec": problem.limits.spec.model_dump(),
                                   "installation": problem.box.to_dict(),
                                   "inner": problem.inner.round(9).to_dict("list")})


def optimize(wb, envelope=None, n_trials: int | None = None, constraints: dict | None = None,
             study: str | None = None, storage: str = "", sc: SearchConfig | None = None,
             spec: SpecConfig | None = None, base=None, vary=None,
             tolerances: dict | None = None, progress: bool | None = None,
             write: bool = True, dataset: str | None = None, installation=None,
             reference: str | None = None, **evaluate_options) -> SearchResult:
    """Search on the surrogate for a quiet, stable design that holds the spec, then verify it.

    Optuna (multi-objective, with the spec's requirements as constraints) searches the
    surrogate; the top candidates are re-run with the full physics over the envelope and the
    customer's installation, and judged against the spec; the best verified one is the
    recommendation, at its drawing resolution. A study is stored and resumes.

    Parameters
    ----------
    wb : Workbench
        The loaded model the search runs on.
    envelope : Envelope or dict, optional
        The operating points, ``{"flow_lpm": [...], ...}``; default [search] envelope.
    n_trials : int, optional
        Optuna trials; default [search] n_trials.
    constraints : dict, optional
        Overrides of [search] or [spec] settings, e.g. ``{"require_stable": True,
        "p_in_max_mpa": 2.1}``.
    study : str, optional
        The study's name (resumed when it exists); default one per model version and problem.
    storage : str
        An Optuna storage URL; default the study's SQLite file under ``$ARTIFACTS_DIR``.
    sc, spec : SearchConfig, SpecConfig, optional
        Loaded [search] and [spec] sections; default the embedded config's.
    base : Design, dict or path, optional
        The design the unsearched parameters come from.
    vary : str or list of str, optional
        The parameters to search (a retrofit); default [search] parameters.
    tolerances : dict, optional
        The tolerance table of the robustness run; default the config's.
    progress : bool, optional
        A progress bar; default when the output is a terminal.
    write : bool
        Write the outputs (recommended.toml, the report, the Pareto front).
    dataset : str, optional
        A dataset whose designs seed the study.
    installation : dict or InstallationConfig, optional
        The customer's installation the answer must hold over ([installation] keys); default
        the config's.
    reference : str, optional
        Whose figures the relative limits are taken on: ``"base"`` (a retrofit's default),
        ``"nominal"`` or a design file; default [spec] reference.
    **evaluate_options
        Passed to `rom.evaluate` for the verification.

    Returns
    -------
    SearchResult
        ``recommended`` (a Design), its ``verified`` figures over the envelope, the verified
        ``candidates``, the ``baselines`` (nominal and 2.5 mm valves), the ``pareto`` front,
        the ``spec`` as numbers, the ``drawing`` and the physics runs spent.

    Raises
    ------
    SearchInfeasible
        No verified design holds the spec; ``.result`` holds the closest compromise.
    SearchError
        A bad setting (named, with its valid range), or a model that cannot predict the
        objective.

    Examples
    --------
    >>> from rom import Workbench
    >>> from studies.search import optimize
    >>> r = optimize(Workbench.load(), n_trials=200)  # doctest: +SKIP
    >>> r.recommended.to_toml("recommended.toml")     # doctest: +SKIP
    """
    sc = sc or SearchConfig()
    spec = spec or SpecConfig()
    changes: dict = {"n_trials": n_trials}
    if vary is not None:
        changes["parameters"] = tuple([vary] if isinstance(vary, str) else vary)
    if envelope is not None:
        env = envelope_from(envelope, error=SearchError)
        changes.update(env.__dict__)
    sc = sc.replace(**{k: v for k, v in changes.items() if v is not None})
    sc, spec = checked_settings(sc, spec, constraints)
    objective = parse_objective(sc.objective, SearchError)
    if objective.bands is not None and not wb.has_spectrum:
        raise SearchError(f"objective = {sc.objective!r} needs the spectrum model, which model "
                          f"{wb.name!r} version {wb.version} lacks; retrain with `make train` "
                          "or use objective = 'oaspl'")
    if reference is None and vary is not None:  # a retrofit is judged by its base's limits
        reference = "base"
    problem = make_problem(wb, sc, spec, base, tolerances, installation, reference)
    key = study_key(problem)
    # default name: one study per model version and problem (another envelope, spec or base
    # starts its own study; the same problem resumes)
    name = safe_name(study or sc.study or f"{wb.name}-{wb.version}-{key[:8]}", "study name")
    with study_lock(name):
        return _optimize_locked(wb, name, problem, key, storage, progress, write, dataset,
                                evaluate_options)


def _optimize_locked(wb, name, problem, key, storage, progress, write, dataset,
                     evaluate_options):
    from studies.search.report import write_outputs

    sc = problem.sc
    t0 = time.perf_counter()
    st = open_study(name, sc, key, storage or sc.storage, {"model_version": wb.version})
    ran = run_trials(wb, st, problem, progress)
    trials = trials_frame(st, sc)
    search_s = time.perf_counter() - t0
    n_pts = sc.envelope.n
    base_designs = baseline_designs(problem.base)
    log.info("search %s: %d trials done in %.1f s; physics of the %d baselines at %d envelope "
             "points", name, len(trials), search_s, len(base_designs), n_pts)
    base_frame = pd.DataFrame([d.to_dict() for d in base_designs.values()])
    all_options = evaluate_options
    evaluate_options = {k: v for k, v in evaluate_options.items() if k != "scheduler"}
    problem = _with_reference_physics(problem, evaluate_options)
    base_fig, base_rows = verify_physics(base_frame, problem, **evaluate_options)
    baselines = dict(zip(base_designs, base_fig))
    sims = {"search": 0, "baselines": len(base_designs) * n_pts, "verification": 0}
    feasible = trials[trials["feasible"]].sort_values("objective_db") if len(trials) else trials
    pool = feasible
    if feasible.empty and len(trials):  # verify the closest ones: a real compromise
        pool = trials.sort_values(["violation", "objective_db"])
    elif sc.multi_objective:  # the Pareto front first
        pareto_ids = {t.number for t in st.best_trials}
        pool = pd.concat([feasible[feasible["trial"].isin(pareto_ids)],
                          feasible[~feasible["trial"].isin(pareto_ids)]])
    if len(sc.parameters) <= sc.sweep_max_parameters:  # a sweep: neighbours are distinct
        sc_top = sc.replace(min_distance=min(sc.min_distance, 0.5 / (sc.sweep_points - 1)))
    else:
        sc_top = sc
    top = distinct_top(pool, sc_top, problem.bounds, sc.top_k) if len(pool) else pool
    t1 = time.perf_counter()
    candidates, rows = [], pd.DataFrame()
    if len(top):
        log.info("search %s: verifying the top %d distinct candidates with the physics (%d "
                 "runs, and the opening transient)", name, len(top), len(top) * n_pts)
        figures, rows = verify_physics(problem.designs(top), problem, **evaluate_options)
        sims["verification"] = len(top) * n_pts
        candidates = _candidates(top, figures, sc)
        # over the installation: the feasible candidates, or the closest one to the spec
        todo = sorted([c for c in candidates if c["verified"]["feasible"]],
                      key=lambda c: c["verified"]["objective_db"])[
            :problem.installation_settings.candidates] or [min(
                candidates, key=lambda c: (len(c["verified"]["failures"]),
                                           c["verified"]["objective_db"] or 1e9))]
        sims["installation"] = _add_installation_worst(
            wb, [c["verified"] for c in todo],
            problem.designs(pd.DataFrame([c["design"] for c in todo])), problem, all_options)
        sims["installation"] += _add_installation_worst(
            wb, list(baselines.values()), base_frame, problem, all_options)
    log.info("search %s: verified in %.1f s", name, time.perf_counter() - t1)
    recommended, verified, compromise, msg = recommend(candidates, trials, problem)
    drawing = None
    if recommended is not None:
        recommended, verified, msg, drawing = _drawing(candidates, trials, problem, verified,
                                                       msg, evaluate_options, sims)
    if problem.limits.reference_label == "base":
        msg = ("a retrofit judged by its base design's own limits (the spec's reference is "
               "the base; --reference nominal judges it by the nominal's): " + msg)
    result = SearchResult(name, recommended, verified, candidates, baselines, len(trials),
                          sims, msg, pareto=candidates if sc.multi_objective else [],
                          timings={"search_s": round(search_s, 2),
                                   "verify_s": round(time.perf_counter() - t1, 2),
                                   "trials_run_now": ran}, bounds=problem.bounds,
                          compromise=compromise, spec=problem.limits.rows(), base=problem.base,
                          drawing=drawing)
    if write:
        result.folder = write_outputs(result, st, trials, problem, rows, base_rows)
        if dataset and sc.append_verified and len(rows):
            _save_verified_rows(dataset, name, rows)
    if recommended is None:
        raise SearchInfeasible(msg, result)
    return result


def _with_reference_physics(problem, evaluate_options):
    """The spec's relative limits on the reference's physics over the envelope: its worst
    noise, inlet pulsation and impacts."""
    from dataclasses import replace

    from studies.spec.limits import reference_figures

    lim = problem.limits
    return replace(problem, limits=lim.with_reference_figures(reference_figures(
        lim.reference, problem.sc.envelope, **evaluate_options)))


def _candidates(top: pd.DataFrame, figures: list[dict], sc: SearchConfig) -> list[dict]:
    """Each verified candidate: its trial, design, predicted and verified figures."""
    return [{"trial": int(top["trial"][i]),
             "design": {p: float(top[p][i]) for p in sc.parameters},
             "predicted": {"objective_db": float(top["objective_db"][i]),
                           "min_margin": float(top["min_margin"][i]),
                           "max_p_hard": float(top["max_p_hard"][i]),
                           "p_in_rated_mpa": float(top["p_in_rated_mpa"][i]),
                           "feasible": bool(top["feasible"][i])},
             "verified": f} for i, f in enumerate(figures)]


def _add_installation_worst(wb, figures: list[dict], designs: pd.DataFrame,
                            problem: Problem, evaluate_options) -> int:
    """The physics' worst case over the installation (studies.search.adversary) of each
    design, into its figures ("installation", with the points it ran under "_points");
    returns the physics runs."""
    from studies.search.adversary import adversarial_worst

    if not figures:
        return 0
    options = {k: v for k, v in evaluate_options.items() if k != "scheduler"}
    scheduler = evaluate_options.get("scheduler", "")
    log.info("worst case over the installation (%s): %d designs, corners then the "
             "surrogate's worst points then local refinement, on the physics",
             problem.box.describe(), len(figures))
    found = adversarial_worst(wb, designs, problem, problem.sc.robustness_samples,
                              scheduler, problem.sc.seed, **options)
    runs = 0
    for f, r in zip(figures, found):
        f["_points"] = r.pop("points")
        f["installation"] = r
        f["worst_installation_db"] = r["worst_db"]
        runs += r["runs"]
    return runs


def _drawing(candidates, trials, problem, verified, msg, evaluate_options, sims):
    """The recommendation made drawing-ready (studies.drawing): rounded to the drawing
    resolution, verified with the physics, its function yield from [search] yield_samples
    physics draws; the next candidate when it does not reach min_yield."""
    from studies.drawing import choose_drawing, yield_text
    from studies.search.recommend import ranked_feasible

    sc = problem.sc
    ranked = ranked_feasible(candidates, verified["trial"])
    d = choose_drawing(ranked, problem, lambda f: verify_physics(f, problem,
                                                                 **evaluate_options)[0],
                       sc.min_yield, sc.yield_samples)
    sims["drawing"] = len(d["tried"]) * (sc.envelope.n + sc.yield_samples)
    note = (f"; drawing (values at their manufacturing resolution) of trial {d['trial']}: "
            f"{'in spec' if d['verified']['feasible'] else 'NOT in spec'}, "
            f"{yield_text(d['yield'])}")
    if d["trial"] != verified["trial"]:
        note += (f" (trial {verified['trial']}'s drawing yields "
                 f"{d['tried'][0]['yield']:.3f} < min_yield {sc.min_yield:g})")
    elif not d["reached"]:
        note += f" < min_yield {sc.min_yield:g}"
    log.info("search: drawing %s", note)
    fig = {**d["verified"], "trial": d["trial"], "drawing_yield": d["yield"]["yield"],
           "drawing_yield_ci95": d["yield"]["yield_ci95"]}
    chosen = next(c["verified"] for c in candidates if c["trial"] == d["trial"])
    for k in ("installation", "worst_installation_db", "_points"):  # searched unrounded
        if k in chosen:
            fig[k] = chosen[k]
    if fig["feasible"]:  # the message's figures: the drawing's, not the unrounded trial's
        drawn = [{**c, "verified": fig} if c["trial"] == d["trial"] else c
                 for c in candidates]
        msg = recommend(drawn, trials, problem, d["trial"])[3]
    out = {k: v for k, v in d.items() if k not in ("verified", "design")}
    out["yield"] = {k: v for k, v in d["yield"].items() if k != "table"}
    return d["design"], fig, msg + note, {**out, "table": d["yield"]["table"]}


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
    from data_gen.extras import register_extra, write_extra_part
    from rom.design import DESIGN_COLUMNS
    from rom.schema import OUTPUT_COLUMNS

    out = rows[list(DESIGN_COLUMNS) + list(OUTPUT_COLUMNS)].copy()
    key = pd.util.hash_pandas_object(out[list(DESIGN_COLUMNS)], index=False)
    out.insert(0, "sample_id", [f"search-{study}-{h:016x}" for h in key.to_numpy()])
    out = out.drop_duplicates("sample_id")
    tag = f"search-{study}-{len(out)}-{int(time.time())}"
    path = write_extra_part(store, "train", tag, out)
    if path is not None:
        register_extra(store, "train", path, "search", study=study)
        log.info("verified points written to %s", path)


__all__ = ["distinct_top", "checked_settings", "make_problem", "installation_config", "study_key",
           "optimize"]
