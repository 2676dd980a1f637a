"""The physics verification of a search's candidates and baselines: the full model at every
envelope point (noise, margin, self- and hard-excited points), the static spec (exact
equilibrium) and the opening transient; and, for the feasible ones, a robustness run at
random installation conditions, manufacturing tolerances and operating points."""

from __future__ import annotations

import numpy as np
import pandas as pd

from rom.evaluation import evaluate
from studies.search.objective import parse_objective
from studies.search.problem import Problem, quantile_over_points
from studies.spec.verdict import physics_rows, verdicts

# Installation conditions a valve meets in service (the robustness run): a factor on the
# design's inlet volume, or a range in the parameter's unit.
INSTALLATION = {"inlet_volume_cm3": ("factor", 0.75, 1.25),
                "bulk_modulus_mpa": ("range", 800.0, 1600.0),
                "tank_pressure_mpa": ("range", 0.3, 0.7),
                "ripple_pct": ("range", 0.5, 5.0)}


def verify_physics(designs: pd.DataFrame, problem: Problem, **evaluate_options):
    """Per design (full design rows): its verified figures (studies.spec.verdict, with the
    search's objective) and the physics rows over the envelope (with `candidate`)."""
    sc = problem.sc
    rows = physics_rows(designs, sc.envelope, **evaluate_options)
    level = parse_objective(sc.objective).from_physics(rows).reshape(-1, sc.envelope.n)
    figures = verdicts(designs, rows, sc.envelope, problem.limits)
    for i, f in enumerate(figures):
        f["objective_db"] = (float(quantile_over_points(level[i:i + 1],
                                                        sc.objective_quantile)[0])
                             if f["failed_points"] == 0 else None)
    return figures, rows


def robustness(designs: pd.DataFrame, problem: Problem, n: int, tolerances: dict,
               seed: int = 0, **evaluate_options) -> list[dict]:
    """Per design: n physics runs, each at random installation conditions (INSTALLATION),
    a tolerance draw ([tolerances]) and a random operating point inside the envelope's box;
    the worst and the 95th-percentile noise, the self- and hard-excited counts."""
    from studies.tolerances import sample_designs

    env = problem.sc.envelope
    rng = np.random.default_rng(seed)
    parts = []
    for i in range(len(designs)):
        from rom.design import Design

        d = Design.from_dict(designs.iloc[i].to_dict())
        s = sample_designs(d, tolerances, n, seed + i) if tolerances else \
            pd.DataFrame([d.to_dict()] * n)
        for k, (kind, a, b) in INSTALLATION.items():
            u = rng.uniform(a, b, n)
            s[k] = u * getattr(d, k) if kind == "factor" else u
        for k in ("flow_lpm", "fluid_temp_c", "ripple_freq_hz"):
            vals = getattr(env, k)
            s[k] = rng.uniform(min(vals), max(vals), n)
        parts.append(s.assign(candidate=i))
    frame = pd.concat(parts, ignore_index=True)
    rows = evaluate(frame.drop(columns="candidate"), **evaluate_options)
    out = []
    for i in range(len(designs)):
        r = rows[frame["candidate"].to_numpy() == i]
        ok = r["status"].eq("ok")
        noise = r["oaspl_worst_db"].to_numpy(float)
        out.append({"samples": int(n), "failed": int((~ok).sum()),
                    "worst_db": float(np.nanmax(noise)) if ok.any() else None,
                    "p95_db": float(np.nanpercentile(noise, 95)) if ok.any() else None,
                    "self_excited": int(r["self_excited"].fillna(False).astype(bool).sum()),
                    "hard_excited": int(r["hard_excited"].fillna(False).astype(bool).sum())})
    return out
