"""Whether designs hold the spec: the static part from the exact equilibrium at every
(flow, temperature) point of the envelope (cheap, batched: the search's constraints), the
opening transient from the physics (verification). Each failure is a sentence that names
the requirement, the point and the value, e.g. "p_in 11.1 MPa at 12 L/min, 40 degC > 2.18 MPa".
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from rom.batch import DesignColumns, prepare
from rom.physics.equilibrium import solve_equilibrium
from rom.physics.function import cracking_pressure
from rom.transient import opening_transient
from studies.common import Envelope, design_rows
from studies.spec.limits import SpecLimits

STATIC_COLUMNS = ("p_in_min_mpa", "p_in_max_mpa", "p_in_rated_mpa", "stroke_reserve_rated",
                  "cracking_pressure_mpa", "override_mpa", "on_stop_points", "regulation_ok",
                  "reserve_ok", "cracking_ok", "static_ok")


def _point(flow, temp) -> str:
    return f"{flow:g} L/min, {temp:g} degC"


def static_check(designs, env: Envelope, limits: SpecLimits, with_text: bool = True
                 ) -> pd.DataFrame:
    """One row per design: the regulation band over the envelope's (flow, temperature)
    points, the stroke reserve at rated flow (every envelope temperature), the cracking
    pressure, the pressure override (p_in at the top flow minus p_crack, worst temperature),
    the on-stop points, the verdicts, and the failures as sentences (`failures`, a list).

    Parameters
    ----------
    designs : Design, list of Design or pandas.DataFrame
        The designs.
    env : Envelope
        The operating envelope (its flows and temperatures).
    limits : SpecLimits
        The spec's limits.
    with_text : bool
        Add the ``failures`` column (the search leaves it out).

    Returns
    -------
    pandas.DataFrame
        One row per design, the columns of `STATIC_COLUMNS`: ``p_in_min_mpa``,
        ``p_in_max_mpa``, ``p_in_rated_mpa``, ``cracking_pressure_mpa``, ``override_mpa``
        (MPa), ``stroke_reserve_rated`` (-), ``on_stop_points``, the flags
        ``regulation_ok``, ``reserve_ok``, ``cracking_ok``, ``static_ok``; and ``failures``.
        An invalid design or one without equilibrium reads NaN and fails.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.common import Envelope
    >>> from studies.spec.config import SpecConfig
    >>> from studies.spec.limits import resolve
    >>> env = Envelope(flow_lpm=(2.0, 12.0), fluid_temp_c=(40.0,))
    >>> limits = resolve(SpecConfig(transient=False), Design(), env)
    >>> from studies.spec.check import static_check
    >>> row = static_check([Design()], env, limits).iloc[0]
    >>> bool(row["static_ok"]), row["failures"]  # the reference holds its own spec
    (True, [])
    """
    frame = design_rows(designs)
    n = len(frame)
    steady = env.steady_points()
    temps = sorted(set(env.fluid_temp_c) | {limits.rated_temp_c})
    rated = pd.DataFrame({"flow_lpm": limits.rated_flow_lpm, "fluid_temp_c": temps})
    pts = pd.concat([steady, rated], ignore_index=True)
    designs_batch = prepare(frame)  # the designs validated once; invalid rows stay NaN
    cols = DesignColumns({c: v for c, v in designs_batch.columns.items()})
    cols.validated = bool(designs_batch.valid.all())
    batch = prepare(cols.at_points({c: pts[c].to_numpy() for c in pts.columns}))
    k = len(pts)
    p1 = np.full(n * k, np.nan)
    x = np.full(n * k, np.nan)
    stop = np.zeros(n * k, dtype=bool)
    if batch.valid.any():
        eq = solve_equilibrium(batch.params)
        good = np.flatnonzero(batch.valid)
        p1[good] = np.where(eq.converged, eq.p1 / 1e6, np.nan)
        x[good] = np.where(eq.converged, eq.x / batch.params.X, np.nan)
        stop[good] = eq.on_stop & eq.converged
    p1, x, stop = p1.reshape(n, k), x.reshape(n, k), stop.reshape(n, k)
    ns = len(steady)
    p_st, stop_st = p1[:, :ns], stop[:, :ns]
    reserve = 1.0 - x[:, ns:]  # at rated flow, per temperature
    at_rated_temp = temps.index(limits.rated_temp_c)
    crack = np.full(n, np.nan)
    crack[designs_batch.valid] = cracking_pressure(designs_batch.params) / 1e6
    top = steady["flow_lpm"].to_numpy() == max(env.flow_lpm)
    with np.errstate(invalid="ignore"):
        finite = np.isfinite(p_st).all(axis=1)
        p_lo = np.where(finite, p_st.min(axis=1), np.nan)
        p_hi = np.where(finite, p_st.max(axis=1), np.nan)
        reg_ok = finite & (p_lo >= limits.p_in_lo_mpa) & (p_hi <= limits.p_in_hi_mpa)
        res_min = np.where(np.isfinite(reserve).all(axis=1), reserve.min(axis=1), np.nan)
        res_ok = res_min >= limits.spec.stroke_reserve_min
        crack_ok = (crack >= limits.crack_lo_mpa) & (crack <= limits.crack_hi_mpa)
        override = np.where(finite, p_st[:, top].max(axis=1) - crack, np.nan)
    out = pd.DataFrame({
        "p_in_min_mpa": p_lo, "p_in_max_mpa": p_hi,
        "p_in_rated_mpa": p1[:, ns + at_rated_temp], "stroke_reserve_rated": res_min,
        "cracking_pressure_mpa": crack, "override_mpa": override,
        "on_stop_points": stop_st.sum(axis=1), "regulation_ok": reg_ok,
        "reserve_ok": res_ok, "cracking_ok": crack_ok,
        "static_ok": reg_ok & res_ok & crack_ok})
    if with_text:
        out["failures"] = [_static_failures(i, p_st, steady, reserve, temps, crack, limits)
                           for i in range(n)]
    out.attrs["units"] = {"p_in_min_mpa": "MPa", "p_in_max_mpa": "MPa",
                          "p_in_rated_mpa": "MPa", "cracking_pressure_mpa": "MPa",
                          "override_mpa": "MPa", "stroke_reserve_rated": "-"}
    return out


def _static_failures(i, p_st, steady, reserve, temps, crack, limits) -> list[str]:
    out = []
    p = p_st[i]
    q, t = steady["flow_lpm"].to_numpy(), steady["fluid_temp_c"].to_numpy()
    if not np.isfinite(p).all():
        j = int(np.flatnonzero(~np.isfinite(p))[0])
        return [f"no equilibrium at {_point(q[j], t[j])}"]
    for sign, bad, lim in ((">", p > limits.p_in_hi_mpa, limits.p_in_hi_mpa),
                           ("<", p < limits.p_in_lo_mpa, limits.p_in_lo_mpa)):
        if bad.any():
            j = int(np.argmax(np.abs(p - lim) * bad))
            more = f" (and {bad.sum() - 1} more points)" if bad.sum() > 1 else ""
            out.append(f"p_in {p[j]:.3g} MPa at {_point(q[j], t[j])} {sign} {lim:.3g} MPa"
                       + more)
    r = reserve[i]
    if np.isfinite(r).all() and r.min() < limits.spec.stroke_reserve_min:
        j = int(np.argmin(r))
        where = "on its stroke limit" if r[j] <= 0 else f"stroke reserve {r[j]:.2f}"
        out.append(f"{where} at {_point(limits.rated_flow_lpm, temps[j])} (reserve must be "
                   f">= {limits.spec.stroke_reserve_min:g})")
    c = crack[i]
    if np.isfinite(c) and not limits.crack_lo_mpa <= c <= limits.crack_hi_mpa:
        sign, lim = (">", limits.crack_hi_mpa) if c > limits.crack_hi_mpa else \
            ("<", limits.crack_lo_mpa)
        out.append(f"cracking pressure {c:.3g} MPa {sign} {lim:.3g} MPa")
    return out


def static_constraints(static: pd.DataFrame, limits: SpecLimits) -> dict[str, np.ndarray]:
    """The static spec as constraint values (feasible when <= 0), each scaled to a fraction
    of its limit so that the search sees how far out a design is.

    Parameters
    ----------
    static : pandas.DataFrame
        A `static_check` result.
    limits : SpecLimits
        The spec's limits.

    Returns
    -------
    dict of str to numpy.ndarray
        ``regulation`` (as a fraction of the reference's rated p_in), ``stroke_reserve``
        and ``cracking`` (as a fraction of the reference's cracking pressure), one value per
        design; 1000 where the figure is not finite.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.common import Envelope
    >>> from studies.spec.config import SpecConfig
    >>> from studies.spec.limits import resolve
    >>> env = Envelope(flow_lpm=(2.0, 12.0), fluid_temp_c=(40.0,))
    >>> limits = resolve(SpecConfig(transient=False), Design(), env)
    >>> from studies.spec.check import static_check, static_constraints
    >>> g = static_constraints(static_check([Design()], env, limits, with_text=False), limits)
    >>> sorted(g), bool(max(v[0] for v in g.values()) <= 0)
    (['cracking', 'regulation', 'stroke_reserve'], True)
    """
    p_ref = limits.p_in_ref_mpa
    reg = np.fmax(static["p_in_max_mpa"] - limits.p_in_hi_mpa,
                  limits.p_in_lo_mpa - static["p_in_min_mpa"]).to_numpy(float) / p_ref
    res = (limits.spec.stroke_reserve_min - static["stroke_reserve_rated"]).to_numpy(float)
    c = static["cracking_pressure_mpa"]
    crack = np.fmax(c - limits.crack_hi_mpa, limits.crack_lo_mpa - c).to_numpy(float) \
        / limits.crack_ref_mpa
    return {k: np.where(np.isfinite(v), v, 1e3) for k, v in
            (("regulation", reg), ("stroke_reserve", res), ("cracking", crack))}


def transient_check(designs, limits: SpecLimits, method: str = "fast") -> pd.DataFrame:
    """The opening transient of each design at rated flow and temperature against the
    limits: overshoot_pct, settling_ms, settled, transient_ok and the failures.

    Parameters
    ----------
    designs : Design, list of Design or pandas.DataFrame
        The designs (their flow and temperature are replaced by the rated ones).
    limits : SpecLimits
        The spec's limits (overshoot and settling limits from the reference's transient).
    method : str
        The integrator, ``"fast"`` or ``"reference"``.

    Returns
    -------
    pandas.DataFrame
        One row per design: ``overshoot_pct`` (%), ``settling_ms`` (ms), ``settled``,
        ``rise_ms`` (ms), ``p1_peak_mpa`` (MPa), ``transient_ok`` and
        ``transient_failures`` (a list of sentences).

    Examples
    --------
    >>> from rom import Design
    >>> from studies.spec.config import SpecConfig
    >>> from studies.spec.limits import resolve
    >>> from studies.spec.check import transient_check
    >>> limits = resolve(SpecConfig(), Design())  # runs the reference's transient
    >>> t = transient_check([Design()], limits)
    >>> t.columns.tolist()[:3], len(t)
    (['overshoot_pct', 'settling_ms', 'settled'], 1)
    """
    frame = design_rows(designs).assign(flow_lpm=limits.rated_flow_lpm,
                                        fluid_temp_c=limits.rated_temp_c)
    f = opening_transient(frame, method=method).figures
    ok_run = f["status"].eq("ok").to_numpy()
    over = f["overshoot_pct"].to_numpy(float)
    settle = f["settling_ms"].to_numpy(float)
    settled = f["settled"].astype(bool).to_numpy()
    with np.errstate(invalid="ignore"):
        over_ok = over <= limits.overshoot_max_pct
        settle_ok = settled & (settle <= limits.settling_max_ms)
    failures = []
    where = _point(limits.rated_flow_lpm, limits.rated_temp_c)
    for i in range(len(f)):
        msgs = []
        if not ok_run[i]:
            msgs.append(f"opening transient failed at {where}: {f['message'].iloc[i]}")
        else:
            if not over_ok[i]:
                msgs.append(f"opening overshoot {over[i]:.0f} % at {where} > "
                            f"{limits.overshoot_max_pct:.0f} %")
            if not settled[i]:
                msgs.append(f"opening transient still oscillating at 100 ms ({where})")
            elif not settle_ok[i]:
                msgs.append(f"opening settling {settle[i]:.1f} ms at {where} > "
                            f"{limits.settling_max_ms:.1f} ms")
        failures.append(msgs)
    return pd.DataFrame({"overshoot_pct": over, "settling_ms": settle, "settled": settled,
                         "rise_ms": f["rise_ms"].to_numpy(float),
                         "p1_peak_mpa": f["p1_peak_mpa"].to_numpy(float),
                         "transient_ok": ok_run & over_ok & settle_ok,
                         "transient_failures": failures})


__all__ = ["STATIC_COLUMNS", "static_check", "static_constraints", "transient_check"]
