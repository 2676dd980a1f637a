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
    valid range: a value on a closed bound stays there, an open bound rounds inwards).

    Parameters
    ----------
    design : Design
        The design.
    resolution : dict of str to float
        ``{field: step}`` in the field's unit (`studies.tolerances.resolutions`).

    Returns
    -------
    Design
        The rounded design (a count as an int).

    Examples
    --------
    >>> from rom import Design
    >>> from studies.drawing import round_design
    >>> round_design(Design(seat_diameter_mm=5.004), {"seat_diameter_mm": 0.01}).seat_diameter_mm
    5.0
    """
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
    unit (fields without a tolerance read 'general', a general tolerance).

    Parameters
    ----------
    design : Design
        The (rounded) design.
    resolution : dict of str to float
        ``{field: step}``: the fields drawn and their decimals.
    tolerances : dict
        ``{field: {"abs" | "rel": value, "dist": str}}`` (`parse_tolerances`).

    Returns
    -------
    list of dict
        Per field ``field``, ``value`` (text at its resolution), ``unit``, ``tolerance``
        (text; a normal distribution noted as 3 sigma) and ``resolution`` (text).

    Examples
    --------
    >>> from rom import Design
    >>> from studies.drawing import drawing_rows
    >>> drawing_rows(Design(seat_diameter_mm=5.0), {"seat_diameter_mm": 0.01},
    ...              {"seat_diameter_mm": {"abs": 0.01, "dist": "uniform"}})
    [{'field': 'seat_diameter_mm', 'value': '5.00', 'unit': 'mm', 'tolerance': '+-0.01 mm', \
'resolution': '0.01'}]
    """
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
    and the samples (a frame with `passed` and `failures`).

    Parameters
    ----------
    design : Design
        The drawing's design.
    tolerances : dict
        ``{field: {"abs" | "rel": value, "dist": str}}`` (`parse_tolerances`).
    n : int
        The number of tolerance draws.
    env : Envelope
        The operating envelope of the static spec.
    limits : SpecLimits
        The spec's limits; the transient is checked where ``limits.spec.transient``.
    box : InstallationBox, optional
        The installation the static spec must also hold over (`robust_static`).
    seed : int
        The draws' seed.
    method : str
        The transient's integrator, ``"fast"`` or ``"reference"``.

    Returns
    -------
    dict
        ``yield`` (fraction passing), ``yield_ci95`` (Wilson interval, a (lo, hi) tuple),
        ``samples`` (n), ``failing`` ({requirement: count}) and ``table`` (the toleranced
        fields of each draw, ``passed`` and ``failures``).

    Examples
    --------
    >>> from rom import Design
    >>> from studies.common import Envelope
    >>> from studies.drawing import function_yield
    >>> from studies.spec.config import SpecConfig
    >>> from studies.spec.limits import resolve
    >>> env = Envelope(flow_lpm=(7.0,), fluid_temp_c=(40.0,))
    >>> limits = resolve(SpecConfig(transient=False), Design(), env)
    >>> y = function_yield(Design(), {"seat_diameter_mm": {"abs": 0.01, "dist": "uniform"}},
    ...                    8, env, limits)
    >>> 0.0 <= y["yield"] <= 1.0, len(y["table"])
    (True, 8)
    """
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
    """A function yield in words, the most failed requirement first.

    Parameters
    ----------
    y : dict
        A `function_yield` result (``yield``, ``yield_ci95``, ``samples``, ``failing``).

    Returns
    -------
    str
        The yield, its 95 % interval, the sample count and the failing counts.

    Examples
    --------
    >>> from studies.drawing import yield_text
    >>> yield_text({"yield": 0.75, "yield_ci95": (0.41, 0.93), "samples": 8,
    ...             "failing": {"regulation": 2}})
    'function yield 0.750 (95 % 0.410-0.930, 8 physics samples; failing: regulation 2)'
    """
    lo, hi = y["yield_ci95"]
    why = ", ".join(f"{k} {v}" for k, v in sorted(y["failing"].items(), key=lambda kv: -kv[1]))
    return (f"function yield {y['yield']:.3f} (95 % {lo:.3f}-{hi:.3f}, {y['samples']} physics "
            f"samples{'; failing: ' + why if why else ''})")


def as_frame(rows: list[dict]) -> pd.DataFrame:
    """The drawing's rows (`drawing_rows`) as a table.

    Parameters
    ----------
    rows : list of dict
        The drawing's rows.

    Returns
    -------
    pandas.DataFrame
        Columns ``field``, ``value``, ``unit``, ``tolerance``, ``resolution``.

    Examples
    --------
    >>> from studies.drawing import as_frame
    >>> as_frame([]).columns.tolist()
    ['field', 'value', 'unit', 'tolerance', 'resolution']
    """
    return pd.DataFrame(rows, columns=["field", "value", "unit", "tolerance", "resolution"])



def choose_drawing(ranked: list[dict], problem, verify, min_yield: float, n: int,
                   resolution: dict[str, float] | None = None, limit: int = 5) -> dict | None:
    """The drawing of a search: the ranked verified-feasible candidates (best first), each
    rounded to the drawing resolution, verified with the physics (`verify`: a frame of full
    design rows -> verdict figures) and given its function yield (n physics samples); the
    first that stays feasible and reaches min_yield, else the one with the highest yield
    (`reached` False). None when no candidate is given.

    Parameters
    ----------
    ranked : list of dict
        The candidates, best first: each with ``trial`` and ``design`` (its searched
        values).
    problem : object
        The search problem: ``base`` (Design), ``tolerances``, ``sc`` (its envelope and
        seed), ``limits`` and ``box``.
    verify : callable
        A frame of full design rows -> a list of verdict figures (each with ``feasible``).
    min_yield : float
        The function yield a drawing must reach, 0 to 1.
    n : int
        Physics samples of each function yield.
    resolution : dict of str to float, optional
        ``{field: step}``; default `studies.tolerances.resolutions()`.
    limit : int
        At most this many candidates are tried.

    Returns
    -------
    dict or None
        The chosen entry: ``trial``, ``design`` (rounded), ``verified``, ``yield``
        (`function_yield`), ``rows`` (`drawing_rows`), ``reached`` and ``tried`` (a summary
        of each candidate tried); None for no candidate.

    Examples
    --------
    >>> from studies.drawing import choose_drawing
    >>> choose_drawing([], problem=None, verify=None, min_yield=0.9, n=20) is None
    True
    """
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
