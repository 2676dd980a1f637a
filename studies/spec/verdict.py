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
    """evaluate() of every design (full rows) at every envelope point, with `candidate`.

    Parameters
    ----------
    designs : pandas.DataFrame
        Full design rows (`studies.common.design_rows`).
    env : Envelope
        The operating envelope.
    **evaluate_options
        Passed to `rom.evaluate` (``method``, ``t_end_s``, ...).

    Returns
    -------
    pandas.DataFrame
        `rom.evaluate`'s columns, design-major (``env.n`` rows per design), and
        ``candidate`` (the design's row in `designs`).

    Raises
    ------
    InvalidDesignError
        A design value outside its valid range.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.common import Envelope, design_rows
    >>> from studies.spec.config import SpecConfig
    >>> from studies.spec.limits import resolve
    >>> env = Envelope(flow_lpm=(7.0,), fluid_temp_c=(40.0,), ripple_freq_hz=(600.0,))
    >>> limits = resolve(SpecConfig(transient=False), Design(), env)
    >>> from studies.spec.verdict import physics_rows
    >>> rows = physics_rows(design_rows([Design()]), env)
    >>> len(rows), rows["candidate"].tolist(), rows["status"].tolist()
    (1, [0], ['ok'])
    """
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
    check over the installation, studies.spec.robust).

    Parameters
    ----------
    designs : pandas.DataFrame
        Full design rows.
    rows : pandas.DataFrame
        Their physics rows at every envelope point, design-major (`physics_rows`).
    env : Envelope
        The envelope of `rows`.
    limits : SpecLimits
        The spec's limits.
    transient : bool
        Check the opening transient (where ``limits.spec.transient``).
    method : str
        The transient's integrator, ``"fast"`` or ``"reference"``.
    static : pandas.DataFrame, optional
        The static check to use instead of `static_check`.

    Returns
    -------
    list of dict
        One per design: the worst noise (``worst_oaspl_db``, dB) and its point, margins,
        excited, on-stop and failed point counts, the static and dynamic figures (MPa), the
        transient's (``overshoot_pct``, ``settling_ms``, ``settled``), and ``in_spec``,
        ``feasible``, ``quiet``, ``passed`` and ``failures``.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.common import Envelope, design_rows
    >>> from studies.spec.config import SpecConfig
    >>> from studies.spec.limits import resolve
    >>> env = Envelope(flow_lpm=(7.0,), fluid_temp_c=(40.0,), ripple_freq_hz=(600.0,))
    >>> limits = resolve(SpecConfig(transient=False), Design(), env)
    >>> from studies.spec.verdict import physics_rows, verdicts
    >>> designs = design_rows([Design()])
    >>> f = verdicts(designs, physics_rows(designs, env), env, limits)[0]
    >>> f["in_spec"], f["quiet"], f["failures"]  # no noise limit resolved: quiet is None
    (True, None, [])
    """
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
    """Judge verdicts made before the noise limit was known (in place).

    Parameters
    ----------
    figures : dict or list of dict
        `verdicts` figures; ``quiet``, ``passed`` and the noise failure are replaced.
    limit_db : float
        The limit on the worst OASPL proxy, dB; NaN leaves the figures as they are.

    Examples
    --------
    >>> from studies.spec.verdict import apply_noise_limit
    >>> f = {"worst_oaspl_db": 80.0, "worst_point": "7 L/min, 40 degC, 600 Hz",
    ...      "feasible": True, "failures": []}
    >>> apply_noise_limit(f, 75.0)
    >>> f["passed"], f["failures"]
    (False, ['worst OASPL proxy 80.0 dB at 7 L/min, 40 degC, 600 Hz > 75.0 dB'])
    """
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
    resolved), and `verdict`: PASS ("meets spec") only when every requirement passes, the
    noise included where a noise limit is resolved ('n/a' does not fail).

    Parameters
    ----------
    f : dict
        One design's `verdicts` figures (``failures``, ``quiet``, ``passed``).

    Returns
    -------
    dict of str to str
        ``"PASS"``, ``"FAIL"`` (or ``"n/a"`` for quiet) per requirement of
        `REQUIREMENT_WORDS`, and ``verdict``.

    Examples
    --------
    >>> from studies.spec.verdict import requirement_verdicts
    >>> v = requirement_verdicts({"failures": ["cracking pressure 2.1 MPa > 1.9 MPa"],
    ...                           "quiet": None, "passed": False})
    >>> v["cracking pressure"], v["regulation"], v["quiet"], v["verdict"]
    ('FAIL', 'PASS', 'n/a', 'FAIL')
    """
    out = {name: "FAIL" if any(s.startswith(words) for s in f.get("failures", [])) else
           "PASS" for name, words in REQUIREMENT_WORDS}
    if f.get("quiet") is None:
        out["quiet"] = "n/a"
    out["verdict"] = "PASS" if f.get("passed") else "FAIL"
    return out


def failing_counts(failures: list[list[str]], skip=()) -> Counter:
    """How many of the failure lists (one per design) fail each requirement, by the words
    their sentences begin with (REQUIREMENT_WORDS); `skip`: requirements not counted.

    Parameters
    ----------
    failures : list of list of str
        The failure sentences of each design.
    skip : iterable of str
        Requirement labels not counted.

    Returns
    -------
    collections.Counter
        ``{requirement: number of designs failing it}``.

    Examples
    --------
    >>> from studies.spec.verdict import failing_counts
    >>> dict(failing_counts([["p_in 2.3 MPa at 12 L/min, 40 degC > 2.2 MPa"],
    ...                      ["cracking pressure 2.1 MPa > 1.9 MPa"], []]))
    {'regulation': 1, 'cracking pressure': 1}
    """
    counts: Counter = Counter()
    for fails in failures:
        counts.update({label for label, words in REQUIREMENT_WORDS if label not in skip
                       and any(f.startswith(words) for f in fails)})
    return counts


__all__ = ["physics_rows", "verdicts", "apply_noise_limit", "REQUIREMENT_WORDS",
           "requirement_verdicts", "failing_counts"]
