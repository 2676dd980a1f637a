"""The recommendation of a search: the best verified in-spec candidate (never hard-excited
over the installation, then the lowest worst case over it), its message; with none, the best
compromise and the requirement that binds."""

from __future__ import annotations

import numpy as np
import pandas as pd

from rom.design import Design
from studies.installation import point_text
from studies.search.objective import parse_objective
from studies.search.problem import Problem
from studies.search.result import OPERATING
from studies.spec.verdict import failing_counts, requirement_verdicts


def binding_requirement(failures: list[list[str]]) -> str:
    """The requirement most candidates fail, by the words of their failure sentences.

    Parameters
    ----------
    failures : list of list of str
        Each candidate's failure sentences (the noise limit, "quiet", is not counted: it is
        the objective).

    Returns
    -------
    str
        ``"<requirement> (<k> of <n> candidates fail it)"``, or ``"none"``.

    Examples
    --------
    >>> from studies.search.recommend import binding_requirement
    >>> binding_requirement([["cracking pressure 2.1 MPa below 2.2"], ["cracking ..."],
    ...                      ["p_in 1.9 MPa above 1.8"]])
    'cracking pressure (2 of 3 candidates fail it)'
    >>> binding_requirement([[]])
    'none'
    """
    counts = failing_counts(failures, skip=("quiet",))  # quiet is the objective
    if not counts:
        return "none"
    label, k = counts.most_common(1)[0]
    return f"{label} ({k} of {len(failures)} candidates fail it)"


def _robust_rank(c: dict) -> tuple:
    """Rank of a feasible candidate: never hard-excited over the installation first, then
    its worst noise over the installation (the physics), then its verified objective; one
    whose installation was not searched comes last."""
    r = c["verified"].get("installation")
    if not r:  # not searched over the installation: after every one that was
        return (2, 1e9, c["verified"]["objective_db"])
    worst = r.get("worst_db")
    return (int(r.get("hard_excited", 0) > 0), worst if worst is not None else 1e9,
            c["verified"]["objective_db"])


def ranked_feasible(candidates: list[dict], first_trial=None) -> list[dict]:
    """The verified-feasible candidates, best first (`first_trial` ahead of the rest).

    Best: never hard-excited over the installation, then the lowest worst noise over it, then
    the lowest verified objective; a candidate not searched over the installation comes last.

    Parameters
    ----------
    candidates : list of dict
        Verified candidates (``trial`` and ``verified``, with ``feasible``,
        ``objective_db`` and, when searched, ``installation``).
    first_trial : int, optional
        The trial put first when it is feasible (the drawing's).

    Returns
    -------
    list of dict
        The feasible candidates, ranked.

    Examples
    --------
    >>> from studies.search.recommend import ranked_feasible
    >>> c = [{"trial": t, "verified": {"feasible": True, "objective_db": 70.0,
    ...                                "installation": {"worst_db": w}}}
    ...      for t, w in ((1, 80.0), (2, 75.0))]
    >>> [x["trial"] for x in ranked_feasible(c)], [x["trial"] for x in ranked_feasible(c, 1)]
    ([2, 1], [1, 2])
    """
    ok = sorted((c for c in candidates if c["verified"]["feasible"]), key=_robust_rank)
    return sorted(ok, key=lambda c: c["trial"] != first_trial)


def recommend(candidates: list[dict], trials: pd.DataFrame, problem: Problem,
              chosen_trial: int | None = None):
    """(recommended design, its verified figures, compromise, message); chosen_trial: that
    feasible candidate instead of the best-ranked (the drawing's).

    Parameters
    ----------
    candidates : list of dict
        The verified candidates.
    trials : pandas.DataFrame
        The study's trials (``violation``: the message when nothing was scored).
    problem : Problem
        The search problem.
    chosen_trial : int, optional
        Recommend that feasible candidate instead of the best-ranked.

    Returns
    -------
    design : Design or None
        The recommended geometry in the base design; None when no candidate is feasible.
    verified : dict or None
        Its verified figures with ``trial``.
    compromise : dict or None
        With no feasible candidate: the one with the fewest failures (None when there were
        no candidates).
    message : str
        The recommendation, or the binding requirement, in words.

    Examples
    --------
    >>> from studies.search.recommend import recommend
    >>> design, verified, compromise, message = recommend(candidates, trials,
    ...                                                   problem)  # doctest: +SKIP
    """
    sc, n_pts = problem.sc, problem.sc.envelope.n
    ok = [c for c in candidates if c["verified"]["feasible"]]
    if not ok:
        return (None, None, *_compromise(candidates, trials, problem))
    best = next((c for c in ok if c["trial"] == chosen_trial), None) or min(ok,
                                                                           key=_robust_rank)
    v = best["verified"]
    objective = parse_objective(sc.objective).text
    level = ("" if objective == "oaspl" else
             f"objective {objective} {v['objective_db']:.1f} dB (run from rest), ")
    lim = problem.limits
    quiet = ("" if not np.isfinite(lim.noise_limit_db) or v["worst_oaspl_db"]
             <= lim.noise_limit_db else f" > the spec's {lim.noise_limit_db:.1f} dB")
    failed = [k for k, x in requirement_verdicts(v).items() if x == "FAIL" and k != "verdict"]
    verdict = ("meets spec: every requirement PASS" if v.get("passed") else
               f"FAIL: {', '.join(failed)}; every other requirement PASS")
    robust = v.get("installation")
    unsearched = ("" if robust else "; its worst case over the installation was NOT searched "
                  "(none of the candidates searched there passed)")
    searched = parse_objective((robust or {}).get("objective", "oaspl")).label
    rob = (f"; over the installation ({problem.box.describe()}) worst {searched} "
           f"{robust['worst_db']:.1f} dB at {point_text(robust['worst_at'])} ({robust['runs']} "
           f"physics runs: corners, the surrogate's worst points, local refinement and "
           f"{robust['random_runs']} random installations with tolerances), hard-excited "
           f"{robust['hard_excited']} times"
           + (" (NOT robust: no verified candidate is free of hard excitation over the "
              "installation)" if robust.get("hard_excited") else "")
           if robust and robust.get("worst_db") is not None else unsearched)
    msg = (f"recommended trial {best['trial']} ({verdict}): "
           f"{level}verified worst-case OASPL proxy {v['worst_oaspl_db']:.1f} dB at the "
           f"nominal installation (both attractors){quiet}; p_in "
           f"{v['p_in_min_mpa']:.2f}-{v['p_in_max_mpa']:.2f} MPa over the envelope, stroke "
           f"reserve {v['stroke_reserve_rated']:.2f} at rated flow, cracking "
           f"{v['cracking_pressure_mpa']:.2f} MPa"
           + (f", opening overshoot {v['overshoot_pct']:.0f} % settling in "
              f"{v['settling_ms']:.1f} ms" if "overshoot_pct" in v else "")
           + f"; self-excited at {v['self_excited_points']} and hard-excited at none of "
           f"{n_pts} envelope points{rob} ({len(ok)} of {len(candidates)} candidates verified "
           "feasible)")
    geometry = {k: val for k, val in {**problem.base.to_dict(), **best["design"]}.items()
                if k not in OPERATING}
    return Design.from_dict(geometry), {**v, "trial": best["trial"]}, None, msg


def _compromise(candidates, trials, problem):
    """(compromise, message) when no verified candidate holds the spec."""
    if not candidates:
        best_v = trials["violation"].min() if len(trials) else float("nan")
        return None, (f"no design was scored in {len(trials)} trials: the smallest "
                      f"static-spec violation was {best_v:.3g}; relax [spec], widen the space "
                      "or search more parameters. Nothing is recommended.")
    fails = [c["verified"]["failures"] for c in candidates]
    best = min(candidates, key=lambda c: (len(c["verified"]["failures"]),
                                          c["verified"]["objective_db"] or 1e9))
    binding = binding_requirement(fails)
    pred = sum(c["predicted"]["feasible"] for c in candidates)
    msg = (f"no verified design holds the spec: {pred} of the {len(candidates)} verified "
           f"candidates were predicted feasible. The binding requirement is {binding}. Best "
           f"compromise: trial {best['trial']} ("
           + "; ".join(best["verified"]["failures"][:4]) + "). Nothing is recommended: relax "
           "[spec] there, search more parameters or widen the space.")
    return best, msg


__all__ = ["binding_requirement", "ranked_feasible", "recommend"]
