"""The explorer's figures for a design of another valve type (rom.valves, e.g. the dsrv), in
the page's own data classes: its exact linearization (margin, frequency, Hopf flows), its
equilibrium against its spec (set pressure, accumulation at rated flow), the learned margin
where a model of its type is loaded, its stability map and p-Q characteristic, and its own
physics check (the type's `check`)."""

from __future__ import annotations

import math
import time

import numpy as np
import pandas as pd

from studies.explorer.predictions import ROW_COLUMNS, Limits, Predictions, _row, fmt
from studies.explorer.verify import Verification
from studies.explorer.views import HardBand, MapData, axis_range

MAP_GRID = 41


def limits_of(vt) -> Limits:
    """The type's spec as the page draws it: the rated point, and a band from the set
    pressure's lower tolerance to its upper tolerance plus the allowed accumulation.

    Parameters
    ----------
    vt : ValveModel
        The valve type (`rom.valves.valve_type`, e.g. the dsrv).

    Returns
    -------
    Limits
        The rated flow, the envelope's median temperature as the rated one, the band
        [MPa], p_hard_max 1 (no P(hard) criterion), the envelope's flows and temperatures.

    Examples
    --------
    >>> from rom.valves import valve_type
    >>> from studies.explorer import other
    >>> vt = valve_type("dsrv")
    >>> lim = other.limits_of(vt)
    >>> lim.rated_flow_lpm, round(lim.p_in_lo_mpa, 2), round(lim.p_in_hi_mpa, 2)
    (60.0, 7.2, 10.56)
    """
    s, env = vt.spec_defaults, vt.envelope
    set_p, tol = s["set_pressure_mpa"], s["set_pressure_pct"] / 100
    temps = tuple(float(t) for t in env["fluid_temp_c"])
    return Limits(float(s["rated_flow_lpm"]), float(np.median(temps)), set_p * (1 - tol),
                  set_p * (1 + tol) * (1 + s["accumulation_max_pct"] / 100), 1.0,
                  tuple(float(q) for q in env["flow_lpm"]), temps)


def _exact(vt, design, **at) -> pd.Series:
    return vt.evaluate([design.replace(**at) if at else design], simulate=False).iloc[0]


def predict(vt, wb, design, limits: Limits) -> Predictions:
    """The figures of `design`: learned (a model of its type) and exact.

    Parameters
    ----------
    vt : ValveModel
        The valve type (`rom.valves.valve_type`, e.g. the dsrv).
    wb : Workbench or None
        A model of the type; None: the exact figures only.
    design : Design
        A design of the type.
    limits : Limits
        The type's spec as drawn (`limits_of`).

    Returns
    -------
    Predictions
        Rows margin, p_stable, x_pp_mm, p_in_pp_mpa (those a model predicts), margin_rom,
        freq, hopf, cracking, accumulation_rated, p_in_rated; no spectrum.

    Examples
    --------
    >>> from rom.valves import valve_type
    >>> from studies.explorer import other
    >>> vt = valve_type("dsrv")
    >>> pred = other.predict(vt, None, vt.design(), other.limits_of(vt))
    >>> list(pred.rows.index)
    ['margin_rom', 'freq', 'hopf', 'cracking', 'accumulation_rated', 'p_in_rated']
    """
    rows: dict[str, dict] = {}
    notes = []
    ex = _exact(vt, design)
    if wb is not None:
        p = wb.predict(design, warn=False).iloc[0]
        m, s = float(p["stability_margin_mean"]), float(p["stability_margin_std"])
        rows["margin"] = _row("stability margin", m, m - s, m + s, "-", "surrogate",
                              flag="unstable" if m < 0 else "")
        if "p_stable" in p:
            rows["p_stable"] = _row("P(stable)", p["p_stable"], unit="probability",
                                    source="surrogate", digits=3)
        for t, what, unit in (("x_pp_mm", "lift peak-to-peak", "mm"),
                              ("p_in_pp_mpa", "pressure pulsation", "MPa")):
            if f"{t}_mean" in p:
                m, s = float(p[f"{t}_mean"]), float(p[f"{t}_std"])
                rows[t] = _row(what, m, m - s, m + s, unit, "surrogate")
    else:
        notes.append(f"no {vt.name} model loaded: the figures are the exact linearization's "
                     f"(`make all VALVE={vt.name}` trains one)")
    margin = float(ex["stability_margin"])
    rows["margin_rom"] = _row("stability margin (exact linearization)", margin, unit="-",
                              source="exact linearization", flag="unstable" if margin < 0
                              else "")
    rows["freq"] = _row("frequency of the least damped mode", ex["freq_hz"], unit="Hz",
                        source="exact linearization")
    hopf = vt.hopf_flows_lpm(design)
    rows["hopf"] = _row("Hopf flows (margin changes sign)", hopf[0]["flow_lpm"] if hopf
                        else math.nan, unit="L/min", source="exact linearization",
                        flag=", ".join(f"{h['flow_lpm']:.3g} ({h['kind']})" for h in hopf)
                        or "none below full lift")
    rows["cracking"] = _row("set (cracking) pressure", ex["cracking_pressure_mpa"], unit="MPa",
                            source="k x0 / A")
    rated = _exact(vt, design, flow_lpm=limits.rated_flow_lpm,
                   fluid_temp_c=limits.rated_temp_c)
    acc_max = vt.spec_defaults["accumulation_max_pct"]
    rows["accumulation_rated"] = _row(
        f"accumulation at {limits.rated_flow_lpm:g} L/min", rated["accumulation_pct"],
        unit="%", source="exact equilibrium", digits=3,
        flag=f"above the spec's {acc_max:g} %" if rated["accumulation_pct"] > acc_max else "")
    p_in = float(rated["p_in_mpa"])
    ok = limits.p_in_lo_mpa <= p_in <= limits.p_in_hi_mpa
    rows["p_in_rated"] = _row(f"reservoir pressure at {limits.rated_flow_lpm:g} L/min, "
                              f"{limits.rated_temp_c:g} degC", p_in, unit="MPa",
                              source="exact equilibrium", flag="" if ok else
                              f"outside {limits.p_in_lo_mpa:.3f}-{limits.p_in_hi_mpa:.3f} MPa")
    table = pd.DataFrame.from_dict(rows, orient="index").reindex(columns=ROW_COLUMNS)
    return Predictions(design, table, None, _outside(wb, design), tuple(notes),
                       wb is not None, "")


def _outside(wb, design) -> tuple[str, ...]:
    from studies.explorer.predictions import outside_domain

    return outside_domain(wb, design)


def _axis(vt, name, design, ranges) -> np.ndarray:
    r = axis_range(name, design, ranges)
    if r is None:
        v = float(getattr(design, name))
        r = (0.5 * v, 1.5 * v) if v else (0.0, 1.0)
    return np.linspace(*r, MAP_GRID)


def margin_map(vt, design, x: str, y: str, ranges) -> MapData:
    """The exact linearization's margin over x and y (NaN on the stroke limit), its zero
    line interpolated along x in each row.

    Parameters
    ----------
    vt : ValveModel
        The valve type (`rom.valves.valve_type`, e.g. the dsrv).
    design : Design
        The base design.
    x, y : str
        The map's parameters.
    ranges : dict of str to (float, float)
        The axes' ranges (`views.axis_range`); a parameter without one spans 0.5 to 1.5
        times the design's value.

    Returns
    -------
    MapData
        `MAP_GRID` points a side, source "rom".

    Examples
    --------
    >>> from rom.valves import valve_type
    >>> from studies.explorer import other
    >>> vt = valve_type("dsrv")
    >>> m = other.margin_map(vt, vt.design(), "seat_diameter_mm", "poppet_mass_g", {})
    >>> m.margin.shape
    (41, 41)
    """
    xs, ys = _axis(vt, x, design, ranges), _axis(vt, y, design, ranges)
    gx, gy = np.meshgrid(xs, ys)
    base = design.to_dict()
    rows = pd.DataFrame([{**base, x: a, y: b} for a, b in zip(gx.ravel(), gy.ravel())])
    ev = vt.evaluate(rows.assign(valve=vt.name), simulate=False)
    shape = gx.shape
    stop = ev["on_stop"].fillna(False).to_numpy(bool).reshape(shape)
    m = np.where(stop, np.nan, ev["stability_margin"].to_numpy(float).reshape(shape))
    edge = []
    for j in range(len(ys)):
        row = m[j]
        for i in np.flatnonzero(np.sign(row[:-1]) * np.sign(row[1:]) < 0):
            t = row[i] / (row[i] - row[i + 1])
            edge.append((xs[i] + t * (xs[i + 1] - xs[i]), ys[j]))
    boundary = pd.DataFrame(edge, columns=["x_boundary", "y"])
    valid = np.isfinite(m)
    frac = float(np.mean(m[valid] > 0)) if valid.any() else math.nan
    return MapData(x, y, xs, ys, m, stop, boundary, frac, "rom")


def hard_band(vt) -> HardBand:
    """No P(hard) band: another type's hard excitation and chatter are in its physics check.

    Parameters
    ----------
    vt : ValveModel
        The valve type (`rom.valves.valve_type`, e.g. the dsrv).

    Returns
    -------
    HardBand
        An empty band with a note saying so.

    Examples
    --------
    >>> from rom.valves import valve_type
    >>> from studies.explorer import other
    >>> vt = valve_type("dsrv")
    >>> other.hard_band(vt).p_hard is None
    True
    """
    empty = np.array([])
    return HardBand(empty, empty, None, 1.0, f"a {vt.name}'s hard excitation and chatter "
                    "are in its physics check (verify with physics)")


def pq_data(vt, design, saved: dict, limits: Limits) -> pd.DataFrame:
    """The steady reservoir pressure over flow: the design at every envelope temperature
    ('current'), each saved design at the rated temperature.

    Parameters
    ----------
    vt : ValveModel
        The valve type (`rom.valves.valve_type`, e.g. the dsrv).
    design : Design
        The current design.
    saved : dict of str to Design
        The saved designs by slot.
    limits : Limits
        The type's spec as drawn: 40 flows up to the envelope's largest.

    Returns
    -------
    pandas.DataFrame
        design, flow_lpm, fluid_temp_c, p_in_mpa [MPa], on_stop.

    Examples
    --------
    >>> from rom.valves import valve_type
    >>> from studies.explorer import other
    >>> vt = valve_type("dsrv")
    >>> other.pq_data(vt, vt.design(), {}, other.limits_of(vt)).shape
    (80, 5)
    """
    flows = np.linspace(max(limits.env_flows) / 60, max(limits.env_flows), 40)
    parts = []
    for label, d, temps in [("current", design, limits.env_temps),
                            *((k, v, (limits.rated_temp_c,)) for k, v in saved.items())]:
        pts = [d.replace(flow_lpm=float(q), fluid_temp_c=float(t)) for t in temps
               for q in flows]
        ev = vt.evaluate(pts, simulate=False)
        parts.append(pd.DataFrame({"design": label, "flow_lpm": ev["flow_lpm"],
                                   "fluid_temp_c": ev["fluid_temp_c"],
                                   "p_in_mpa": ev["p_in_mpa"],
                                   "on_stop": ev["on_stop"].fillna(False).astype(bool)}))
    return pd.concat(parts, ignore_index=True)


def verify(vt, design, pred: Predictions | None) -> Verification:
    """The type's own check over its envelope, and the runs at the design's point beside
    the page's figures.

    Parameters
    ----------
    vt : ValveModel
        The valve type (`rom.valves.valve_type`, e.g. the dsrv).
    design : Design
        A design of the type.
    pred : Predictions or None
        The page's figures of it (`predict`); None: "n/a".

    Returns
    -------
    Verification
        The type's verdict and failures, the point and envelope tables; no spectrum.

    Examples
    --------
    >>> from rom.valves import valve_type
    >>> from studies.explorer import other
    >>> vt = valve_type("dsrv")
    >>> other.verify(vt, vt.design(), None).verdict  # doctest: +SKIP
    """
    t0 = time.perf_counter()
    res = vt.check(design)
    sim = vt.evaluate([design]).iloc[0]
    shown = pred.rows if pred is not None else pd.DataFrame()

    def said(key):
        return pred.text(key) if key in shown.index else "n/a"

    se = sim["self_excited"]
    point = pd.DataFrame([
        ("stability margin (exact linearization)", said("margin_rom"),
         fmt(sim["stability_margin"]), "-"),
        ("stable (P(stable) / simulated)", said("p_stable"),
         "n/a" if se is None else ("no" if bool(se) else "yes"), ""),
        ("lift peak-to-peak", said("x_pp_mm"), fmt(sim["x_pp_mm"], 3), "mm"),
        ("pressure pulsation", said("p_in_pp_mpa"), fmt(sim["p_in_pp_mpa"], 3), "MPa"),
        ("seat and stop impacts in the window", "n/a", fmt(sim["impacts"], 3), "count")],
        columns=["quantity", "predicted", "simulated", "unit"])
    req = res["requirements"]
    env = pd.DataFrame([("verdict", req["verdict"]),
                        *((k, v) for k, v in req.items() if k != "verdict"),
                        ("set (cracking) pressure [MPa]", fmt(res["cracking_pressure_mpa"])),
                        ("accumulation at rated flow [%]", fmt(res["accumulation_pct"], 3)),
                        ("largest pulsation [MPa]", fmt(res["pulsation_max_mpa"], 3)),
                        ("summary", res["summary"])], columns=["figure", "value"])
    return Verification(design, req["verdict"], tuple(res["failures"]), point, env,
                        pd.DataFrame(columns=["freq_hz", "level_db"]), len(res["table"]),
                        time.perf_counter() - t0)


__all__ = ["MAP_GRID", "limits_of", "predict", "margin_map", "hard_band", "pq_data", "verify"]
