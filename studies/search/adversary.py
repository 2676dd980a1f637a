"""The worst case over the installation, found on the physics: for each design an
adversarial search over the installation box and the operating envelope's box (flow,
temperature). It starts at the installation's corners (each at the operating points the
surrogate finds worst there), adds the points the surrogate ranks worst in a Latin-hypercube
cloud of the whole box, then refines the worst physics points locally (coordinate steps,
halved each round). Random installations with manufacturing tolerances are added on top,
the same draws for every design, so designs can be compared sample by sample."""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd

from studies.common import design_rows

log = logging.getLogger(__name__)
OPERATING_BOX = ("flow_lpm", "fluid_temp_c")
CLOUD = 2048  # surrogate-ranked points per design
OPS_PER_CORNER = 2  # operating points per installation corner (the surrogate's worst)
STARTS = 5  # worst physics points refined locally
FIRST_STEP = 0.25  # of each range, halved every round


def _noise(rows: pd.DataFrame, obj) -> np.ndarray:
    """The search objective's level of physics rows [dB(A)]; NaN where a run failed."""
    v = obj.from_physics(rows) if len(rows) else np.zeros(0)
    return np.where(rows["status"].eq("ok").to_numpy(), v, np.nan)


def _physics(frame: pd.DataFrame, scheduler: str, **options) -> pd.DataFrame:
    from data_gen.remote import evaluate_on

    return evaluate_on(frame.reset_index(drop=True), scheduler, **options)


def _op_box(problem) -> dict[str, tuple[float, float]]:
    env = problem.sc.envelope
    return {k: (float(min(getattr(env, k))), float(max(getattr(env, k)))) for k in
            OPERATING_BOX}


def _predicted(wb, frame: pd.DataFrame) -> np.ndarray:
    if wb is None:
        return np.zeros(len(frame))
    from studies.search.objective import parse_objective

    obj = parse_objective("oaspl")
    return obj.from_prediction(obj.predicted(wb, frame), wb)


def _with(design: dict, points: pd.DataFrame) -> pd.DataFrame:
    rows = pd.DataFrame([design] * len(points))
    for c in points.columns:
        rows[c] = points[c].to_numpy()
    return rows


def adversarial_worst(wb, designs: pd.DataFrame, problem, random_samples: int = 0,
                      scheduler: str = "", seed: int = 0, **evaluate_options) -> list[dict]:
    """Per design (full rows): the physics' worst noise over the installation box and the
    envelope's box, where it is, and the self-/hard-excited counts over every point run;
    `points` holds every physics point (the installation, operating point and noise).

    The noise searched on the physics is the search's objective (``[search] objective``:
    the OASPL proxy, or a band's level from the simulated bands), as the verification reads
    it. The surrogate ranks the candidate points by its OASPL proxy (its band levels would
    need the spectrum model's runs for thousands of points); the physics then judges them.

    Parameters
    ----------
    wb : Workbench or None
        The surrogate that ranks the candidate points; None ranks none (the corners' first
        operating points and the cloud's first points are run).
    designs : pandas.DataFrame
        Full design rows.
    problem : Problem
        The search problem (its installation box and settings, envelope and tolerances).
    random_samples : int
        Random installations with manufacturing tolerances added per design (0: none).
    scheduler : str
        A Dask scheduler address for the physics; '' runs here.
    seed : int
        Seeds the cloud, the random installations and the tolerance draws.
    **evaluate_options
        Passed to `rom.evaluate`.

    Returns
    -------
    list of dict
        Per design: ``objective`` (the level searched: ``"oaspl"`` or ``"band:LO-HI"``),
        ``runs``, ``searched_runs``, ``random_runs``, ``failed``, ``worst_db``,
        ``searched_worst_db``, ``random_worst_db`` (that level in dB(A); None without a run
        that succeeded), ``worst_at`` ({variable: value}), ``self_excited``, ``hard_excited``
        (run counts) and ``points`` (a DataFrame of every physics point with its
        ``objective_db``, ``random`` marking the random ones).

    Raises
    ------
    DatasetError
        The Dask scheduler cannot be reached.

    Examples
    --------
    >>> from studies.search.adversary import adversarial_worst
    >>> worst = adversarial_worst(wb, problem.designs(geometries), problem,
    ...                           random_samples=64)  # doctest: +SKIP
    >>> worst[0]["worst_db"]  # doctest: +SKIP
    """
    from studies.search.objective import parse_objective

    obj = parse_objective(problem.sc.objective)
    ic, box = problem.installation_settings, problem.box
    ops = _op_box(problem)
    dims = {**box.ranges, **ops}
    frame = design_rows(designs)
    samples = _random_samples(problem, random_samples, seed)
    # the same candidate points for every design: each installation corner at every
    # (flow, temperature) point of the envelope, and a Latin-hypercube cloud of the box
    corners = box.corners()
    steady = problem.sc.envelope.steady_points()
    grid = corners.loc[corners.index.repeat(len(steady))].reset_index(drop=True)
    grid[list(steady.columns)] = np.tile(steady.to_numpy(), (len(corners), 1))
    corner_of = np.repeat(np.arange(len(corners)), len(steady))
    cloud = box.sample(CLOUD, seed + 17)
    rng = np.random.default_rng(seed)
    for k, (lo, hi) in ops.items():
        cloud[k] = rng.uniform(lo, hi, CLOUD)
    out = []
    for i in range(len(frame)):
        d = frame.iloc[i].to_dict()
        ran = []  # physics rows
        pred = _predicted(wb, _with(d, pd.concat([grid, cloud], ignore_index=True)))
        first = grid.assign(pred=pred[:len(grid)], c=corner_of).sort_values(
            "pred", ascending=False).groupby("c").head(OPS_PER_CORNER)
        ranked = cloud.assign(pred=pred[len(grid):]).sort_values(
            "pred", ascending=False).head(ic.adversarial_points)
        start = pd.concat([first.drop(columns="c"), ranked], ignore_index=True).drop(
            columns="pred")
        ran.append(_physics(_with(d, start), scheduler, **evaluate_options))
        for r in range(ic.refine_rounds):
            done = pd.concat(ran, ignore_index=True)
            best = done.iloc[np.argsort(-np.nan_to_num(_noise(done, obj), nan=-1e9))[:STARTS]]
            step = FIRST_STEP / 2 ** r
            moves = []
            for _, b in best.iterrows():
                for k, (lo, hi) in dims.items():
                    for sgn in (-1, 1):
                        m = b[list(dims)].astype(float).copy()
                        m[k] = float(np.clip(m[k] + sgn * step * (hi - lo), lo, hi))
                        moves.append(m)
            trial = _new(pd.DataFrame(moves), ran, dims)
            if len(trial):
                ran.append(_physics(_with(d, trial), scheduler, **evaluate_options))
                pattern = _new(_combined(best, ran[-1], dims, obj), ran, dims)
                if len(pattern):
                    ran.append(_physics(_with(d, pattern), scheduler, **evaluate_options))
        searched = pd.concat(ran, ignore_index=True)
        rand = _physics(_tolerant(d, samples, problem, seed), scheduler,
                        **evaluate_options) if len(samples) else searched.iloc[:0]
        out.append(_summary(searched, rand, dims, obj))
    return out


def _new(points: pd.DataFrame, ran: list, dims: dict) -> pd.DataFrame:
    """The points not yet run (a move clipped back onto its start is not run again)."""
    cols = list(dims)
    done = {tuple(np.round(r, 9)) for part in ran for r in part[cols].to_numpy(float)}
    keep = [tuple(np.round(r, 9)) not in done for r in points[cols].to_numpy(float)]
    return points[keep].drop_duplicates().reset_index(drop=True)


def _combined(starts: pd.DataFrame, tried: pd.DataFrame, dims: dict, obj) -> pd.DataFrame:
    """Per start, the pattern step: every coordinate moved the way its single move raised
    the noise (clipped into the box)."""
    cols = list(dims)
    noise = _noise(tried, obj)
    start_noise = _noise(starts, obj)
    x = tried[cols].to_numpy(float)
    out = []
    for i, (_, b) in enumerate(starts.iterrows()):
        s0 = b[cols].to_numpy(float)
        m = s0.copy()
        for j in range(len(cols)):
            near = np.flatnonzero((np.abs(np.delete(x - s0, j, axis=1)) < 1e-12).all(axis=1)
                                  & (np.abs(x[:, j] - s0[j]) > 1e-12))
            if near.size and np.nanmax(noise[near]) > start_noise[i]:
                m[j] = x[near[int(np.nanargmax(noise[near]))], j]
        out.append(dict(zip(cols, m)))
    return pd.DataFrame(out).drop_duplicates()


def _random_samples(problem, n: int, seed: int) -> pd.DataFrame:
    """n random installations of the box at random operating points (the same for every
    design: a fixed seed)."""
    if n <= 0:
        return pd.DataFrame()
    rng = np.random.default_rng(seed + 101)
    s = problem.box.sample(n, seed + 101)
    for k, (lo, hi) in _op_box(problem).items():
        s[k] = rng.uniform(lo, hi, n)
    return s


def _tolerant(design: dict, samples: pd.DataFrame, problem, seed: int) -> pd.DataFrame:
    from rom.design import Design
    from studies.tolerances import sample_designs

    d = Design.from_dict(design)
    s = sample_designs(d, problem.tolerances, len(samples), seed) if problem.tolerances \
        else pd.DataFrame([d.to_dict()] * len(samples))
    for c in samples.columns:
        s[c] = samples[c].to_numpy()
    return s


def _summary(searched: pd.DataFrame, rand: pd.DataFrame, dims: dict, obj) -> dict:
    both = pd.concat([searched, rand], ignore_index=True)
    noise = _noise(both, obj)
    ok = np.isfinite(noise)
    cols = list(dims)
    worst = both.iloc[int(np.nanargmax(noise))] if ok.any() else None
    n_search = len(searched)
    return {
        "objective": obj.text,
        "runs": int(len(both)), "searched_runs": int(n_search), "random_runs": int(len(rand)),
        "failed": int((~ok).sum()),
        "worst_db": float(np.nanmax(noise)) if ok.any() else None,
        "searched_worst_db": float(np.nanmax(noise[:n_search])) if ok[:n_search].any()
        else None,
        "random_worst_db": float(np.nanmax(noise[n_search:])) if ok[n_search:].any()
        else None,
        "worst_at": {} if worst is None else {k: round(float(worst[k]), 4) for k in cols},
        "self_excited": int(both["self_excited"].fillna(False).astype(bool).sum()),
        "hard_excited": int(both["hard_excited"].fillna(False).astype(bool).sum()),
        "points": both[cols + ["oaspl_worst_db", "self_excited", "hard_excited",
                               "status"]].assign(objective_db=noise,
                                                 random=np.arange(len(both)) >= n_search),
    }


__all__ = ["OPERATING_BOX", "CLOUD", "OPS_PER_CORNER", "STARTS", "FIRST_STEP", "adversarial_worst"]
