"""Whether designs are working, quiet valves, from the physics at every envelope point: one
verdict per design that the search's verification and the analyses share. It holds the spec
(static and transient), the noise against the spec's limit, the self-, hard-excited and
on-stop points, and every failure as a sentence naming the requirement, point and value."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pandas as pd

from studies.common import points_columns
from studies.spec.check import static_check, transient_check
from studies.spec.dynamic import dynamic_figures, envelope_point
from studies.spec.limits import SpecLimits


def physics_rows(designs: pd.DataFrame, env, **evaluate_options) -> pd.DataFrame:
    """evaluate() of every design (full rows) at every envelope point, with `candidate`."""
    from rom.evaluation import evaluate

    cols, index = points_columns(designs, env.points())  # validated once
    rows = evaluate(cols, **evaluate_options)
    rows["candidate"] = index
    return rows


def verdicts(designs: pd.DataFrame, rows: pd.DataFrame, env, limits: SpecLimits,
             transient: bool = True, method: str = "fast",
             static: pd.DataFrame | None = None) -> list[dict]:
    """Per design: its figures over the envelope and `failures` (sentences); `in_spec`
    (function), `quiet` (worst noise within the limit, None when no limit is resolved),
    `feasible` (in spec, never hard-excited, every point simulated, and stable where the
    spec requires it) and `passed` (feasible and quiet). `static`: the static check to use
    (default: static_check at the designs' own installation; a robust search gives its
    check over the installation, studies.spec.robust)."""
    n_pts = env.n
    ok = (rows["status"] == "ok").to_numpy().reshape(-1, n_pts)
    noise = rows["oaspl_worst_db"].to_numpy(float).reshape(-1, n_pts)
    margin = rows["stability_margin"].to_numpy(float).reshape(-1, n_pts)
    excited = rows["self_excited"].fillna(True).to_numpy(bool).reshape(-1, n_pts)
    hard = rows["hard_excited"].fillna(True).to_numpy(bool).reshape(-1, n_pts)
    contact = (rows["margin_mode"] == "contact").to_numpy().reshape(-1, n_pts)
    static = static_check(designs, env, limits) if static is None else static
    trans = transient_check(designs, limits, method) if transient and limits.spec.transient \
        else None
    spec, limit = limits.spec, limits.noise_limit_db
    out = []
    for i in range(len(designs)):
        all_ok = bool(ok[i].all())
        r = rows.iloc[i * n_pts:(i + 1) * n_pts]
        s = static.iloc[i]
        fails = list(s["failures"])
        worst = r.iloc[int(np.nanargmax(noise[i]))] if np.isfinite(noise[i]).any() else None
        valve = np.where(contact[i], np.nan, margin[i])
        f = {"worst_oaspl_db": float(np.nanmax(noise[i])) if all_ok else None,
             "worst_point": "" if worst is None else envelope_point(worst),
             "min_margin": float(np.nanmin(margin[i])) if all_ok else None,
             "min_valve_margin": float(np.nanmin(valve)) if all_ok and np.isfinite(
                 valve).any() else None,
             "self_excited_points": int(excited[i].sum()),
             "hard_excited_points": int(hard[i].sum()),
             "on_stop_points": int(contact[i].sum()),
             "failed_points": int((~ok[i]).sum()), "points": n_pts,
             "p_in_rated_mpa": float(s["p_in_rated_mpa"]),
             "p_in_min_mpa": float(s["p_in_min_mpa"]), "p_in_max_mpa": float(s["p_in_max_mpa"]),
             "stroke_reserve_rated": float(s["stroke_reserve_rated"]),
             "cracking_pressure_mpa": float(s["cracking_pressure_mpa"]),
             "override_mpa": float(s["override_mpa"]), "in_spec": bool(s["static_ok"])}
        dyn, dyn_fails = dynamic_figures(r, limits)
        f.update(dyn)
        f["in_spec"] = f["in_spec"] and not dyn_fails and all_ok
        fails += dyn_fails
        if trans is not None:
            t = trans.iloc[i]
            f.update({"overshoot_pct": float(t["overshoot_pct"]),
                      "settling_ms": float(t["settling_ms"]), "settled": bool(t["settled"])})
            f["in_spec"] = f["in_spec"] and bool(t["transient_ok"])
            fails += list(t["transient_failures"])
        if f["hard_excited_points"]:
            h = r[hard[i]].iloc[0]
            fails.append(f"hard-excited at {f['hard_excited_points']} envelope points (e.g. "
                         f"{envelope_point(h)})")
        if not all_ok:
            bad = r[~ok[i]].iloc[0]
            fails.append(f"the physics failed at {f['failed_points']} envelope points (e.g. "
                         f"{envelope_point(bad)}: {bad['status']})")
        stable_ok = not spec.require_stable or (all_ok and f["min_margin"] > spec.m_min)
        if not stable_ok and all_ok:
            fails.append(f"margin {f['min_margin']:+.3f} <= m_min {spec.m_min:g} (self-excited "
                         f"at {f['self_excited_points']} points)")
        f["feasible"] = bool(all_ok and f["in_spec"] and not f["hard_excited_points"]
                             and stable_ok)
        f["quiet"] = (None if not np.isfinite(limit) or f["worst_oaspl_db"] is None
                      else bool(f["worst_oaspl_db"] <= limit))
        if f["quiet"] is False:
            fails.append(f"worst OASPL proxy {f['worst_oaspl_db']:.1f} dB at {f['worst_point']}"
                         f" > {limit:.1f} dB")
        f["passed"] = bool(f["feasible"] and f["quiet"] is not False)
        f["failures"] = fails
        out.append(f)
    return out


def apply_noise_limit(figures: list[dict] | dict, limit_db: float) -> None:
    """Judge verdicts made before the noise limit was known (in place)."""
    for f in figures if isinstance(figures, list) else [figures]:
        if f.get("worst_oaspl_db") is None or not np.isfinite(limit_db):
            continue
        f["quiet"] = bool(f["worst_oaspl_db"] <= limit_db)
        f["failures"] = [x for x in f["failures"] if not x.startswith("worst OASPL proxy")]
        if not f["quiet"]:
            f["failures"].append(f"worst OASPL proxy {f['worst_oaspl_db']:.1f} dB at "
                                 f"{f['worst_point']} > {limit_db:.1f} dB")
        f["passed"] = bool(f["feasible"] and f["quiet"])


# The requirements of a verdict and the words their failure sentences begin with.
REQUIREMENT_WORDS = (("regulation", ("p_in", "no equilibrium")),
                     ("regulation while running", ("time-mean p_in",)),
                     ("inlet pulsation", ("inlet pulsation",)), ("impacts", ("impacts",)),
                     ("stroke reserve", ("on its stroke limit", "stroke reserve")),
                     ("cracking pressure", ("cracking",)), ("opening transient", ("opening",)),
                     ("no hard excitation", ("hard-excited",)),
                     ("linear stability", ("margin",)), ("simulations", ("the physics",)),
                     ("quiet", ("worst OASPL",)))


def requirement_verdicts(f: dict) -> dict[str, str]:
    """One vocabulary for every report: PASS or FAIL per requirement of one design's
    verdict figures (read from its failure sentences; 'n/a' for a noise limit not
    resolved), and `verdict`: PASS ("meets spec") only when every requirement, the noise
    included, passes."""
    out = {name: "FAIL" if any(s.startswith(words) for s in f.get("failures", [])) else
           "PASS" for name, words in REQUIREMENT_WORDS}
    if f.get("quiet") is None:
        out["quiet"] = "n/a"
    out["verdict"] = "PASS" if f.get("passed") else "FAIL"
    return out


def failing_counts(failures: list[list[str]], skip=()) -> Counter:
    """How many of the failure lists (one per design) fail each requirement, by the words
    their sentences begin with (REQUIREMENT_WORDS); `skip`: requirements not counted."""
    counts: Counter = Counter()
    for fails in failures:
        counts.update({label for label, words in REQUIREMENT_WORDS if label not in skip
                       and any(f.startswith(words) for f in fails)})
    return counts


__all__ = ["physics_rows", "verdicts", "apply_noise_limit", "REQUIREMENT_WORDS",
           "requirement_verdicts", "failing_counts"]
