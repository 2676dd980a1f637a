"""Drawing-ready designs: every design field rounded to its manufacturing resolution, and the
function yield of the drawing as built, from the physics.

The function yield is the fraction of tolerance draws ([tolerances], around the drawing
values) that hold the functional spec as built: the regulation band over the envelope, the
stroke reserve and the cracking pressure over the installation (exact equilibrium,
studies.spec.robust) and the opening transient (the fast integrator, one run per draw).
Noise, pulsation and hard excitation need the full envelope runs (45 per draw); the
tolerance analysis estimates those on the surrogate."""

from __future__ import annotations

import math

import pandas as pd

from rom.design import FIELD_BY_NAME, Design
from studies.tolerances import resolutions, sample_designs


def _decimals(step: float) -> int:
    return max(0, -math.floor(math.log10(step) + 1e-9))


def round_design(design: Design, resolution: dict[str, float]) -> Design:
    """`design` with every design field rounded to its resolution (kept inside the field's
    valid range: a value on a closed bound stays there, an open bound rounds inwards)."""
    values = {}
    for name, step in resolution.items():
        f = FIELD_BY_NAME[name]
        v = getattr(design, name)
        r = round(round(v / step) * step, _decimals(step))
        lo_bad = r < f.lo or (f.lo_open and r <= f.lo)
        if lo_bad:
            r = round(math.ceil(v / step) * step, _decimals(step))
        if r > f.hi:
            r = round(math.floor(v / step) * step, _decimals(step))
        values[name] = int(r) if f.integer else r
    return design.replace(**values)


def drawing_rows(design: Design, resolution: dict[str, float], tolerances: dict) -> list[dict]:
    """The drawing: per design field its value at its resolution, the tolerance and the
    unit (fields without a tolerance read 'free', a general tolerance)."""
    out = []
    for name, step in resolution.items():
        f = FIELD_BY_NAME[name]
        v = getattr(design, name)
        tol = tolerances.get(name)
        if tol is None:
            text = "general"
        elif "abs" in tol:
            text = f"+-{tol['abs']:g} {f.unit}" + (" (normal, 3 sigma)"
                                                 if tol["dist"] == "normal" else "")
        else:
            text = f"+-{100 * tol['rel']:g} %" + (" (normal, 3 sigma)"
                                                 if tol["dist"] == "normal" else "")
        out.append({"field": name, "value": f"{v:.{_decimals(step)}f}", "unit": f.unit,
                    "tolerance": text, "resolution": f"{step:g}"})
    return out


def function_yield(design: Design, tolerances: dict, n: int, env, limits, box=None,
                   seed: int = 0, method: str = "fast") -> dict:
    """The physics function yield of `design` as built: n tolerance draws, each through the
    static spec over the envelope (and over the installation `box`, when given) and the
    opening transient. yield, its 95 % Wilson interval, the count failing each requirement
    and the samples (a frame with `passed` and `failures`)."""
    from studies.analyses.common import wilson_interval
    from studies.spec.check import static_check, transient_check
    from studies.spec.robust import robust_static

    samples = sample_designs(design, tolerances, n, seed)
    static = (robust_static(samples, env, limits, box) if box is not None else
              static_check(samples, env, limits))
    ok = static["static_ok"].to_numpy(bool).copy()
    fails = [list(f) for f in static["failures"]]
    if limits.spec.transient:
        tr = transient_check(samples, limits, method)
        ok &= tr["transient_ok"].to_numpy(bool)
        fails = [a + list(b) for a, b in zip(fails, tr["transient_failures"])]
    from studies.spec.verdict import failing_counts

    counts = dict(failing_counts(fails))
    k = int(ok.sum())
    table = samples[[c for c in tolerances if c in samples.columns]].assign(
        passed=ok, failures=["; ".join(m) for m in fails])
    return {"yield": k / n, "yield_ci95": wilson_interval(k, n), "samples": n,
            "failing": counts, "table": table}


def yield_text(y: dict) -> str:
    lo, hi = y["yield_ci95"]
    why = ", ".join(f"{k} {v}" for k, v in sorted(y["failing"].items(), key=lambda kv: -kv[1]))
    return (f"function yield {y['yield']:.3f} (95 % {lo:.3f}-{hi:.3f}, {y['samples']} physics "
            f"samples{'; failing: ' + why if why else ''})")


def as_frame(rows: list[dict]) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=["field", "value", "unit", "tolerance", "resolution"])



def choose_drawing(ranked: list[dict], problem, verify, min_yield: float, n: int,
                   resolution: dict[str, float] | None = None, limit: int = 5) -> dict | None:
    """The drawing of a search: the ranked verified-feasible candidates (best first), each
    rounded to the drawing resolution, verified with the physics (`verify`: a frame of full
    design rows -> verdict figures) and given its function yield (n physics samples); the
    first that stays feasible and reaches min_yield, else the one with the highest yield
    (`reached` False). None when no candidate is given."""
    resolution = resolutions() if resolution is None else resolution
    tried = []
    for c in ranked[:limit]:
        built = Design.from_dict({**problem.base.to_dict(), **c["design"]})
        d = round_design(built, resolution)
        fig = verify(pd.DataFrame([d.to_dict()]))[0]
        y = function_yield(d, problem.tolerances, n, problem.sc.envelope, problem.limits,
                           problem.box, seed=problem.sc.seed)
        entry = {"trial": c["trial"], "design": d, "verified": fig, "yield": y,
                 "rows": drawing_rows(d, resolution, problem.tolerances),
                 "reached": bool(fig["feasible"] and y["yield"] >= min_yield)}
        tried.append(entry)
        if entry["reached"]:
            break
    if not tried:
        return None
    best = next((t for t in tried if t["reached"]), None) or max(
        tried, key=lambda t: (t["verified"]["feasible"], t["yield"]["yield"]))
    best["tried"] = [{"trial": t["trial"], "feasible": t["verified"]["feasible"],
                      "yield": t["yield"]["yield"], "yield_ci95": t["yield"]["yield_ci95"],
                      "failing": t["yield"]["failing"]} for t in tried]
    return best


__all__ = ["round_design", "drawing_rows", "function_yield", "yield_text", "as_frame",
           "choose_drawing"]
