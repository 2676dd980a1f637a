"""The relief-valve question a search of dsrv designs answers: the widest stable flow range,
then the smallest limit cycle where it is not stable, under a spec of set (cracking)
pressure and accumulation (the overpressure at rated flow), at the worst installation.

A candidate is scored over a grid of operating points: flows from the spec's lowest flow to
the rated one (log-spaced), every envelope temperature, and the installation's reservoir
volumes (the ends and the geometric middle of the trained range). `score` reads a prediction
frame of the grid (the surrogate's, or the physics' own columns); `verify` runs the physics."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from rom.valves.dsrv.model import cracking_pressure, params_of

GRID_FLOWS = 16  # log-spaced flows from min_flow_lpm to rated_flow_lpm
INSTALLATION = ("reservoir_volume_cm3",)
DERIVED = ("spring_preload_mm",)  # set by derive(), not searched


def derive(design: dict, spec: dict, ranges: dict) -> tuple[dict, dict]:
    """The preload that cracks the valve at the spec's set pressure, k x0 = p_set A, as the
    assembler sets it (shims) for the seat and spring the search chose; and its constraint:
    the preload inside its trained range (<= 0 there, in % of the range)."""
    area_mm2 = math.pi / 4 * design["seat_diameter_mm"] ** 2
    x0 = spec["set_pressure_mpa"] * area_mm2 / design["spring_rate_n_per_mm"]  # MPa mm2 = N
    out = {**design, "spring_preload_mm": float(x0)}
    lo, hi = ranges.get("spring_preload_mm", (0.0, math.inf))
    excess = 100 * max(lo - x0, x0 - hi) / max(hi - lo, 1e-300)
    return out, {"preload_outside_range_pct": float(excess)}


def flows_lpm(spec: dict) -> np.ndarray:
    return np.geomspace(spec["min_flow_lpm"], spec["rated_flow_lpm"], GRID_FLOWS)


def installation_grid(ranges: dict[str, tuple[float, float]], fixed: dict) -> list[dict]:
    """The installations a design is judged over: per installation field the ends of its
    trained range and their geometric mean (its fixed value when the dataset held it)."""
    out = [{}]
    for k in INSTALLATION:
        if k in ranges:
            lo, hi = ranges[k]
            values = sorted({lo, math.sqrt(lo * hi), hi})
        else:
            values = [fixed[k]]
        out = [{**o, k: float(v)} for o in out for v in values]
    return out


def grid(designs: list[dict], spec: dict, temps_c, installations: list[dict]) -> pd.DataFrame:
    """One row per (design, installation, temperature, flow); `candidate` numbers the
    design."""
    q = flows_lpm(spec)
    rows = [{**d, **inst, "fluid_temp_c": float(t), "flow_lpm": float(f), "candidate": i}
            for i, d in enumerate(designs) for inst in installations for t in temps_c
            for f in q]
    return pd.DataFrame(rows)


def set_pressure_mpa(design: dict) -> float:
    """k x0 / A of one design (its fields as a dict; the default design's elsewhere)."""
    from rom.valves.dsrv.design import DESIGN_COLUMNS, FIELD_DEFAULTS

    cols = {k: np.array([design.get(k, FIELD_DEFAULTS[k])]) for k in DESIGN_COLUMNS}
    return float(cracking_pressure(params_of(cols))[0] / 1e6)


def score(points: pd.DataFrame, p_stable, p_hard, x_pp_mm, accumulation_pct,
          spec: dict, max_stroke_mm: float) -> dict:
    """One candidate's figures from its grid points (one frame, `points`) and per point the
    predicted P(stable), P(hard excitation), lift peak-to-peak and accumulation.

    quiet(point) = P(stable) (1 - P(hard)); the stable range at one installation and
    temperature is the share of the flow grid that is quiet; the objective (minimized) is
    1 - the worst such share, plus a tenth of the mean lift swing (per stroke) of the points
    that are not quiet, so that among equally narrow ranges the smaller limit cycle wins.
    Constraint: accumulation at rated flow <= accumulation_max_pct (set pressure is the
    design's own, checked by the caller)."""
    quiet = np.asarray(p_stable, float) * (1 - np.nan_to_num(np.asarray(p_hard, float)))
    keys = [k for k in (*INSTALLATION, "fluid_temp_c") if k in points.columns]
    share = pd.Series(quiet, index=points.index).groupby([points[k] for k in keys]).mean()
    worst = float(share.min())
    loud = quiet < 0.5
    swing = float(np.mean(np.clip(np.asarray(x_pp_mm, float)[loud], 0, None))
                  / max_stroke_mm) if loud.any() else 0.0
    rated = np.isclose(points["flow_lpm"].to_numpy(float), spec["rated_flow_lpm"])
    acc = float(np.nanmax(np.asarray(accumulation_pct, float)[rated]))
    return {"objective": 1 - worst + 0.1 * swing, "stable_share_worst": worst,
            "loud_swing_per_stroke": swing, "accumulation_pct": acc,
            "accumulation_excess_pct": acc - spec["accumulation_max_pct"]}


def stable_range_lpm(hopf: list[dict], lo_lpm: float, hi_lpm: float,
                     stable_at_lo: bool) -> tuple[float, float] | None:
    """The widest flow interval inside [lo, hi] with a stable equilibrium, from the ordered
    Hopf flows and the verdict at lo; None when there is none."""
    edges = [lo_lpm, *[h["flow_lpm"] for h in hopf if lo_lpm < h["flow_lpm"] < hi_lpm],
             hi_lpm]
    best, stable = None, stable_at_lo
    for a, b in zip(edges[:-1], edges[1:]):
        if stable and (best is None or b / a > best[1] / best[0]):
            best = (a, b)
        stable = not stable
    return best


def verify(design, valve, spec: dict, installations: list[dict], temps_c) -> dict:
    """The physics of one design at every installation: the relief check over the grid's
    flows and the temperatures (runs from the equilibrium and released from the stop,
    impacts counted), the exact Hopf flows and the stable flow range, the verdicts."""
    from rom.valves.dsrv.check import relief_check

    q = flows_lpm(spec)
    out, tables, failures = [], [], []
    for inst in installations:
        d = design.replace(**inst)
        r = relief_check(d, valve, q, temps_c, spec["set_pressure_mpa"], spec=spec)
        t = r["table"].assign(**inst)
        tables.append(t)
        failures += [f"{f} at {', '.join(f'{k}={v:g}' for k, v in inst.items())}"
                     for f in r["failures"]]
        for temp in temps_c:
            at = t[t["fluid_temp_c"] == temp].sort_values("flow_lpm")
            stable_lo = bool(at["stability_margin"].iloc[0] > 0)
            rng = stable_range_lpm(r["hopf"][temp], float(q[0]), float(q[-1]), stable_lo)
            out.append({**inst, "fluid_temp_c": temp,
                        "stable_from_lpm": rng[0] if rng else float("nan"),
                        "stable_to_lpm": rng[1] if rng else float("nan"),
                        "hopf_lpm": ", ".join(f"{h['flow_lpm']:.2f}" for h in
                                              r["hopf"][temp]) or "none",
                        "self_excited_points": int(at["self_excited"].fillna(True)
                                                   .astype(bool).sum()),
                        "impacts": int(at["impacts"].fillna(0).sum()),
                        "hard_excited_points": int(at["hard_excited"].fillna(False)
                                                   .astype(bool).sum()),
                        "x_pp_max_mm": float(at["x_pp_mm"].max()),
                        "verdict": r["requirements"]["verdict"]})
        out[-1]["cracking_pressure_mpa"] = r["cracking_pressure_mpa"]
        out[-1]["accumulation_pct"] = r["accumulation_pct"]
    summary = pd.DataFrame(out)
    return {"summary": summary, "table": pd.concat(tables, ignore_index=True),
            "verdict": "PASS" if (summary["verdict"] == "PASS").all() else "FAIL",
            "stable_from_worst_lpm": float(summary["stable_from_lpm"].max()),
            "cracking_pressure_mpa": float(summary["cracking_pressure_mpa"].dropna().iloc[0]),
            "accumulation_pct": float(summary["accumulation_pct"].max()),
            "failures": failures}


__all__ = ["DERIVED", "GRID_FLOWS", "INSTALLATION", "derive", "flows_lpm", "grid",
           "installation_grid", "score", "set_pressure_mpa", "stable_range_lpm", "verify"]
