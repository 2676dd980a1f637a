"""The physics verification of a search's candidates and baselines at the nominal
installation: the full model at every envelope point (noise, margin, self- and hard-excited
points), the static spec over the installation (studies.spec.robust) and the opening
transient. The worst case over the installation is studies.search.adversary's."""

from __future__ import annotations

import pandas as pd

from studies.search.objective import parse_objective
from studies.search.problem import Problem, quantile_over_points
from studies.spec.verdict import physics_rows, verdicts


def verify_physics(designs: pd.DataFrame, problem: Problem, **evaluate_options):
    """Per design (full design rows): its verified figures (studies.spec.verdict, with the
    search's objective) and the physics rows over the envelope (with `candidate`).

    Parameters
    ----------
    designs : pandas.DataFrame
        Full design rows (`Problem.designs`).
    problem : Problem
        The search problem (its envelope, limits, installation box and objective).
    **evaluate_options
        Passed to `rom.evaluate` (``method="reference"`` for LSODA, ...).

    Returns
    -------
    figures : list of dict
        Per design, the verdict's figures plus ``objective_db`` (the objective's quantile over
        the envelope, dB(A); None when a point failed).
    rows : pandas.DataFrame
        The physics rows, design-major over the envelope's points.

    Examples
    --------
    >>> from studies.search.verify import verify_physics
    >>> figures, rows = verify_physics(problem.designs(geometries), problem)  # doctest: +SKIP
    """
    from studies.spec.robust import robust_static

    sc = problem.sc
    rows = physics_rows(designs, sc.envelope, **evaluate_options)
    level = parse_objective(sc.objective).from_physics(rows).reshape(-1, sc.envelope.n)
    static = robust_static(designs, sc.envelope, problem.limits, problem.box)
    figures = verdicts(designs, rows, sc.envelope, problem.limits, static=static,
                       method=evaluate_options.get("method", "fast"))
    for i, f in enumerate(figures):
        f["objective_db"] = (float(quantile_over_points(level[i:i + 1],
                                                        sc.objective_quantile)[0])
                             if f["failed_points"] == 0 else None)
    return figures, rows


__all__ = ["verify_physics"]
