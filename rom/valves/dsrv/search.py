"""The relief-valve question a search of dsrv designs answers: the widest stable flow range,
then the smallest limit cycle where it is not stable, under a spec of set (cracking)
pressure and accumulation (the overpressure at rated flow), at the worst installation.

A candidate is scored over a grid of operating points: flows from the spec's lowest flow to
the rated one (log-spaced), every envelope temperature, and the installation's reservoir
volumes (the ends and the geometric middle of the trained range). `score` reads a prediction
frame of the grid (the surrogate's, or the physics' own columns); `verify` runs the physics."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from rom.valves.dsrv.model import cracking_pressure, params_of

if TYPE_CHECKING:
    from rom.valves.dsrv.design import DsrvDesign
    from rom.valves.dsrv.valve import DsrvValve

GRID_FLOWS = 16  # log-spaced flows from min_flow_lpm to rated_flow_lpm
INSTALLATION = ("reservoir_volume_cm3",)
DERIVED = ("spring_preload_mm",)  # set by derive(), not searched


def derive(design: Mapping[str, Any], spec: Mapping[str, Any],
           ranges: Mapping[str, tuple[float, float]]) -> tuple[dict[str, Any], dict[str, float]]:
    """The preload that cracks the valve at the spec's set pressure, k x0 = p_set A, as the
    assembler sets it (shims) for the seat and spring the search chose; and its constraint:
    the preload inside its trained range (<= 0 there, in % of the range).

    Parameters
    ----------
    design : dict
        The candidate's fields; needs ``seat_diameter_mm`` and ``spring_rate_n_per_mm``.
    spec : dict
        The spec; needs ``set_pressure_mpa``.
    ranges : dict
        Trained ranges ``{field: (lo, hi)}``; without ``spring_preload_mm``: [0, inf).

    Returns
    -------
    design : dict
        The candidate with ``spring_preload_mm`` [mm] set.
    constraints : dict
        ``preload_outside_range_pct``: how far outside its range (<= 0 inside).

    Examples
    --------
    >>> from rom.valves.dsrv.search import derive
    >>> d, c = derive({"seat_diameter_mm": 4.0, "spring_rate_n_per_mm": 20.0},
    ...               {"set_pressure_mpa": 8.0}, {"spring_preload_mm": (2.0, 8.0)})
    >>> round(d["spring_preload_mm"], 3), c["preload_outside_range_pct"] <= 0
    (5.027, True)
    """
    area_mm2 = math.pi / 4 * design["seat_diameter_mm"] ** 2
    x0 = spec["set_pressure_mpa"] * area_mm2 / design["spring_rate_n_per_mm"]  # MPa mm2 = N
    out = {**design, "spring_preload_mm": float(x0)}
    lo, hi = ranges.get("spring_preload_mm", (0.0, math.inf))
    excess = 100 * max(lo - x0, x0 - hi) / max(hi - lo, 1e-300)
    return out, {"preload_outside_range_pct": float(excess)}


def flows_lpm(spec: Mapping[str, Any]) -> np.ndarray:
    """The grid's flows: GRID_FLOWS log-spaced from the spec's lowest to its rated flow.

    Parameters
    ----------
    spec : dict
        Needs ``min_flow_lpm`` and ``rated_flow_lpm`` [L/min].

    Returns
    -------
    numpy.ndarray
        The flows [L/min], both ends included.

    Examples
    --------
    >>> from rom.valves.dsrv.search import flows_lpm
    >>> q = flows_lpm({"min_flow_lpm": 2.0, "rated_flow_lpm": 60.0})
    >>> len(q), float(q[0]), float(q[-1])
    (16, 2.0, 60.0)
    """
    return np.geomspace(spec["min_flow_lpm"], spec["rated_flow_lpm"], GRID_FLOWS)


def installation_grid(ranges: dict[str, tuple[float, float]],
                      fixed: Mapping[str, Any]) -> list[dict[str, float]]:
    """The installations a design is judged over: per installation field the ends of its
    trained range and their geometric mean (its fixed value when the dataset held it).

    Parameters
    ----------
    ranges : dict
        Trained ranges ``{field: (lo, hi)}`` of the sampled fields.
    fixed : dict
        The values of the fields the dataset held fixed.

    Returns
    -------
    list of dict
        Every combination of the INSTALLATION fields' values.

    Examples
    --------
    >>> from rom.valves.dsrv.search import installation_grid
    >>> [i["reservoir_volume_cm3"] for i in
    ...  installation_grid({"reservoir_volume_cm3": (10.0, 1000.0)}, {})]
    [10.0, 100.0, 1000.0]
    """
    out: list[dict[str, float]] = [{}]
    for k in INSTALLATION:
        if k in ranges:
            lo, hi = ranges[k]
            values = sorted({lo, math.sqrt(lo * hi), hi})
        else:
            values = [fixed[k]]
        out = [{**o, k: float(v)} for o in out for v in values]
    return out


def grid(designs: list[dict[str, Any]], spec: Mapping[str, Any], temps_c: Sequence[float],
         installations: list[dict[str, Any]]) -> pd.DataFrame:
    """One row per (design, installation, temperature, flow); `candidate` numbers the
    design.

    Parameters
    ----------
    designs : list of dict
        The candidates' fields.
    spec : dict
        The spec (`flows_lpm`).
    temps_c : sequence of float
        The fluid temperatures [degC].
    installations : list of dict
        The installations (`installation_grid`).

    Returns
    -------
    pandas.DataFrame
        The design's fields, the installation's, ``fluid_temp_c``, ``flow_lpm`` and
        ``candidate`` (the design's index).

    Examples
    --------
    >>> from rom.valves.dsrv.search import grid
    >>> g = grid([{"seat_diameter_mm": 4.0}], {"min_flow_lpm": 2.0, "rated_flow_lpm": 60.0},
    ...          (20.0, 60.0), [{"reservoir_volume_cm3": 50.0}])
    >>> len(g), list(g.columns)
    (32, ['seat_diameter_mm', 'reservoir_volume_cm3', 'fluid_temp_c', 'flow_lpm', 'candidate'])
    """
    q = flows_lpm(spec)
    rows = [{**d, **inst, "fluid_temp_c": float(t), "flow_lpm": float(f), "candidate": i}
            for i, d in enumerate(designs) for inst in installations for t in temps_c
            for f in q]
    return pd.DataFrame(rows)


def set_pressure_mpa(design: Mapping[str, Any]) -> float:
    """k x0 / A of one design (its fields as a dict; the default design's elsewhere).

    Parameters
    ----------
    design : dict
        Some dsrv fields; the others take the default design's.

    Returns
    -------
    float
        The set (cracking) pressure [MPa], gauge.

    Examples
    --------
    >>> from rom.valves.dsrv.search import set_pressure_mpa
    >>> round(set_pressure_mpa({}), 3), round(set_pressure_mpa({"spring_preload_mm": 2.5}), 3)
    (7.958, 3.979)
    """
    from rom.valves.dsrv.design import DESIGN_COLUMNS, FIELD_DEFAULTS

    cols = {k: np.array([design.get(k, FIELD_DEFAULTS[k])]) for k in DESIGN_COLUMNS}
    return float(cracking_pressure(params_of(cols))[0] / 1e6)


def score(points: pd.DataFrame, p_stable: npt.ArrayLike, p_hard: npt.ArrayLike,
          x_pp_mm: npt.ArrayLike, accumulation_pct: npt.ArrayLike, spec: Mapping[str, Any],
          max_stroke_mm: float) -> dict[str, float]:
    """One candidate's figures from its grid points (one frame, `points`) and per point the
    predicted P(stable), P(hard excitation), lift peak-to-peak and accumulation.

    quiet(point) = P(stable) (1 - P(hard)); the stable range at one installation and
    temperature is the share of the flow grid that is quiet; the objective (minimized) is
    1 - the worst such share, plus a tenth of the mean lift swing (per stroke) of the points
    that are not quiet, so that among equally narrow ranges the smaller limit cycle wins.
    Constraint: accumulation at rated flow <= accumulation_max_pct (set pressure is the
    design's own, checked by the caller).

    Parameters
    ----------
    points : pandas.DataFrame
        The candidate's grid points (`grid`): ``flow_lpm``, ``fluid_temp_c`` and the
        installation fields.
    p_stable : array_like
        P(stable) per point.
    p_hard : array_like
        P(hard excitation) per point (NaN counts as 0).
    x_pp_mm : array_like
        The lift peak-to-peak per point [mm].
    accumulation_pct : array_like
        The accumulation per point [%].
    spec : dict
        Needs ``rated_flow_lpm`` and ``accumulation_max_pct``.
    max_stroke_mm : float
        The stroke [mm] the swing is measured in.

    Returns
    -------
    dict
        ``objective``, ``stable_share_worst``, ``loud_swing_per_stroke``,
        ``accumulation_pct`` (the highest at rated flow) and ``accumulation_excess_pct``
        (<= 0 meets the spec).

    Examples
    --------
    >>> import numpy as np
    >>> from rom.valves.dsrv.search import grid, score
    >>> spec = {"min_flow_lpm": 2.0, "rated_flow_lpm": 60.0, "accumulation_max_pct": 20.0}
    >>> g = grid([{}], spec, (40.0,), [{"reservoir_volume_cm3": 50.0}])
    >>> n = len(g)
    >>> s = score(g, np.ones(n), np.zeros(n), np.zeros(n), np.full(n, 12.0), spec, 2.0)
    >>> s["objective"], s["accumulation_excess_pct"]
    (0.0, -8.0)
    """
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


def stable_range_lpm(hopf: list[dict[str, Any]], lo_lpm: float, hi_lpm: float,
                     stable_at_lo: bool) -> tuple[float, float] | None:
    """The widest flow interval inside [lo, hi] with a stable equilibrium, from the ordered
    Hopf flows and the verdict at lo; None when there is none.

    Parameters
    ----------
    hopf : list of dict
        The Hopf points, ordered by ``flow_lpm`` (`DsrvValve.hopf_flows_lpm`).
    lo_lpm : float
        The interval's low end [L/min], > 0.
    hi_lpm : float
        Its high end [L/min].
    stable_at_lo : bool
        Whether the equilibrium is stable at lo_lpm.

    Returns
    -------
    tuple of float or None
        ``(from_lpm, to_lpm)`` of the widest stable interval (widest by ratio), or None.

    Examples
    --------
    >>> from rom.valves.dsrv.search import stable_range_lpm
    >>> stable_range_lpm([{"flow_lpm": 11.7}], 2.0, 60.0, stable_at_lo=False)
    (11.7, 60.0)
    """
    edges = [lo_lpm, *[h["flow_lpm"] for h in hopf if lo_lpm < h["flow_lpm"] < hi_lpm],
             hi_lpm]
    best: tuple[float, float] | None
    best, stable = None, stable_at_lo
    for a, b in zip(edges[:-1], edges[1:]):
        if stable and (best is None or b / a > best[1] / best[0]):
            best = (a, b)
        stable = not stable
    return best


def verify(design: DsrvDesign, valve: DsrvValve, spec: Mapping[str, Any],
           installations: list[dict[str, Any]], temps_c: Sequence[float]) -> dict[str, Any]:
    """The physics of one design at every installation: the relief check over the grid's
    flows and the temperatures (runs from the equilibrium and released from the stop,
    impacts counted), the exact Hopf flows and the stable flow range, the verdicts.

    Parameters
    ----------
    design : DsrvDesign
        The design.
    valve : DsrvValve
        The valve type.
    spec : dict
        The full spec (the valve type's spec_defaults and the user's).
    installations : list of dict
        The installations (`installation_grid`).
    temps_c : sequence of float
        The fluid temperatures [degC].

    Returns
    -------
    dict
        ``summary`` (a frame per installation and temperature: the stable range, Hopf
        flows, counts of self-excited and hard-excited points, impacts, verdict),
        ``table`` (every point of the checks), ``verdict`` ("PASS" or "FAIL"),
        ``stable_from_worst_lpm``, ``cracking_pressure_mpa``, ``accumulation_pct`` and
        ``failures``.

    Examples
    --------
    A run of the checks over the whole grid (seconds):

    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.search import verify
    >>> from rom.valves.dsrv.valve import DSRV
    >>> r = verify(DsrvDesign(), DSRV, DSRV.spec_defaults,
    ...            [{"reservoir_volume_cm3": 50.0}], (40.0,))  # doctest: +SKIP
    >>> r["verdict"]  # doctest: +SKIP
    'FAIL'
    """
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
