"""A relief valve judged as a relief-valve engineer does: its set (cracking) pressure, its
accumulation (the overpressure at rated flow), and whether it is quiet over the flow range:
no self-excited point (the linear analysis' Hopf flows say where that changes), no chatter
on the seat (impacts counted), no second attractor released from the stop."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from rom.valves.dsrv.run import evaluate

if TYPE_CHECKING:
    from rom.valves.dsrv.design import DsrvDesign
    from rom.valves.dsrv.valve import DsrvValve

POINT_COLUMNS = ["flow_lpm", "fluid_temp_c", "p_in_mpa", "accumulation_pct", "x_eq_mm",
                 "stability_margin", "freq_hz", "self_excited", "x_pp_mm", "impacts",
                 "p_in_mean_mpa", "p_in_pp_mpa", "hard_excited", "status"]


def relief_check(design: DsrvDesign, valve: DsrvValve, flows_lpm: Iterable[float] | None = None,
                 temps_c: Iterable[float] | None = None, set_pressure_mpa: float = 0.0,
                 spec: Mapping[str, Any] | None = None, **options: Any) -> dict[str, Any]:
    """Per envelope point the physics (POINT_COLUMNS), the Hopf flows at each temperature,
    and the verdicts: accumulation at rated flow within the spec's limit, set pressure within
    its band of `set_pressure_mpa` (when given), stable, no chatter and no hard excitation
    at every point. `verdict` PASS only when every requirement passes. spec: the limits
    (default: the valve type's spec_defaults).

    Parameters
    ----------
    design : DsrvDesign
        The design; its flow and temperature are replaced by each point's.
    valve : DsrvValve
        The valve type (spec_defaults, envelope, hopf_flows_lpm).
    flows_lpm : sequence of float, optional
        The flows [L/min] (the rated flow is always added); None: the envelope's.
    temps_c : sequence of float, optional
        The fluid temperatures [degC]; None: the envelope's.
    set_pressure_mpa : float
        The set pressure the cracking pressure must meet [MPa]; 0 leaves it unchecked.
    spec : dict, optional
        Limits over the valve type's spec_defaults (``rated_flow_lpm``,
        ``accumulation_max_pct``, ``set_pressure_pct``).
    **options
        Passed to `rom.valves.dsrv.run.evaluate` (t_end_s, fs_hz, method, ...).

    Returns
    -------
    dict
        ``table`` (POINT_COLUMNS per point), ``cracking_pressure_mpa``,
        ``accumulation_pct`` (at rated flow), ``hopf`` ({temperature: Hopf points}),
        ``failures`` (messages), ``requirements`` (PASS / FAIL per requirement and
        ``verdict``), ``pulsation_max_mpa`` and a one-paragraph ``summary``.

    Raises
    ------
    InvalidOptionError
        An invalid option of `evaluate`.

    Examples
    --------
    The runs compile the dsrv kernel on first use (seconds), so they are not run here:

    >>> from rom.valves.dsrv.check import relief_check
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.valve import DSRV
    >>> r = relief_check(DsrvDesign(), DSRV, (10.0, 20.0), (40.0,), 8.0,
    ...                  t_end_s=0.05)  # doctest: +SKIP
    >>> r["requirements"]["verdict"], r["failures"]  # doctest: +SKIP
    ('FAIL', ['self-excited at 1 of 3 points (e.g. 10 L/min, 40 degC)'])
    """
    spec = {**valve.spec_defaults, **(spec or {})}
    flows = tuple(valve.envelope["flow_lpm"] if flows_lpm is None else flows_lpm)
    temps = tuple(valve.envelope["fluid_temp_c"] if temps_c is None else temps_c)
    rated = spec["rated_flow_lpm"]
    pts = [design.replace(flow_lpm=float(q), fluid_temp_c=float(t))
           for t in temps for q in sorted(set(flows) | {rated})]
    rows = evaluate(pts, **options)
    table = rows[POINT_COLUMNS]
    at_rated = table[table["flow_lpm"] == rated]
    crack = float(rows["cracking_pressure_mpa"].iloc[0])
    acc = float(at_rated["accumulation_pct"].max())
    hopf = {t: valve.hopf_flows_lpm(design.replace(fluid_temp_c=float(t)),
                                    lo_lpm=min(flows) / 10, hi_lpm=max(flows) * 2)
            for t in temps}
    excited = table[table["self_excited"].fillna(True).astype(bool)]
    chatter = table[table["impacts"].fillna(0) > 0]
    hard = table[table["hard_excited"].fillna(False).astype(bool)]
    failures = []
    if acc > spec["accumulation_max_pct"]:
        failures.append(f"accumulation {acc:.1f} % at {rated:g} L/min > "
                        f"{spec['accumulation_max_pct']:g} %")
    if set_pressure_mpa > 0:
        tol = spec["set_pressure_pct"] / 100
        if not (1 - tol) * set_pressure_mpa <= crack <= (1 + tol) * set_pressure_mpa:
            failures.append(f"set pressure {crack:.3g} MPa outside +-{100 * tol:g} % of "
                            f"{set_pressure_mpa:g} MPa")
    for what, bad in (("self-excited", excited), ("chatters on its seat", chatter),
                      ("hard-excited", hard)):
        if len(bad):
            r = bad.iloc[0]
            failures.append(f"{what} at {len(bad)} of {len(table)} points (e.g. "
                            f"{r['flow_lpm']:g} L/min, {r['fluid_temp_c']:g} degC)")
    verdicts = {"accumulation": not any(f.startswith("accumulation") for f in failures),
                "set pressure": not any(f.startswith("set pressure") for f in failures),
                "stable": not len(excited), "no chatter": not len(chatter),
                "no hard excitation": not len(hard)}
    words = {k: "PASS" if v else "FAIL" for k, v in verdicts.items()}
    words["verdict"] = "PASS" if all(verdicts.values()) else "FAIL"
    return {"table": table, "cracking_pressure_mpa": crack, "accumulation_pct": acc,
            "hopf": hopf, "failures": failures, "requirements": words,
            "pulsation_max_mpa": float(np.nanmax(table["p_in_pp_mpa"].to_numpy(float))),
            "summary": _summary(crack, acc, rated, hopf, words, failures)}


def _summary(crack: float, acc: float, rated: float, hopf: Mapping[float, list[dict[str, Any]]],
             words: Mapping[str, str], failures: Sequence[str]) -> str:
    h = "; ".join(f"{t:g} degC: " + (", ".join(f"{x['flow_lpm']:.2f} L/min ({x['kind']}, "
                                                f"{x['freq_hz']:.0f} Hz)" for x in hs)
                                     or "none") for t, hs in hopf.items())
    return (f"verdict {words['verdict']}" + (f": {'; '.join(failures)}" if failures else "")
            + f". Set (cracking) pressure {crack:.3f} MPa, accumulation {acc:.1f} % at "
            f"{rated:g} L/min. Hopf flows (exact linearization): {h}.")


__all__ = ["POINT_COLUMNS", "relief_check"]
