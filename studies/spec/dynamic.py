"""Regulation as a bench sees it, from the physics rows of the envelope: the time-mean inlet
pressure of both attractors (the run from rest and the one released from the stroke limit)
within the regulation band, still or oscillating; the inlet pulsation (p_in peak-to-peak)
and the seat and stop impacts under their limits. Pressures are referred to the reference's
tank pressure (the band rides on the back pressure: studies.spec.robust)."""

from __future__ import annotations

import numpy as np
import pandas as pd


def _col(rows: pd.DataFrame, name: str) -> np.ndarray:
    if name not in rows.columns:
        return np.full(len(rows), np.nan)
    return pd.to_numeric(rows[name], errors="coerce").to_numpy(float)


def worst_pulsation(rows: pd.DataFrame) -> np.ndarray:
    """Per row, the larger p_in peak-to-peak of the two runs [MPa].

    Parameters
    ----------
    rows : pandas.DataFrame
        Physics rows (``p_in_pp_mpa``, ``released_p_in_pp_mpa``; a missing column: NaN).

    Returns
    -------
    numpy.ndarray
        One value per row, MPa (NaN where neither run gives one).

    Examples
    --------
    >>> import pandas as pd
    >>> rows = pd.DataFrame({"p_in_pp_mpa": [0.1, 0.4], "released_p_in_pp_mpa": [0.3, 0.2],
    ...                      "impacts": [0, 5], "released_impacts": [-1, 4]})
    >>> from studies.spec.dynamic import worst_pulsation
    >>> worst_pulsation(rows).tolist()
    [0.3, 0.4]
    """
    with np.errstate(invalid="ignore"):
        return np.fmax(_col(rows, "p_in_pp_mpa"), _col(rows, "released_p_in_pp_mpa"))


def worst_impacts(rows: pd.DataFrame) -> np.ndarray:
    """Per row, the larger impact count of the two runs per window of the run from rest
    (t_end/2: 0.1 s by default); the released run counts over t_end/4, so twice its count
    (-1, not run, left out).

    Parameters
    ----------
    rows : pandas.DataFrame
        Physics rows (``impacts``, ``released_impacts``).

    Returns
    -------
    numpy.ndarray
        One count per row (float; NaN where neither run counted).

    Examples
    --------
    >>> import pandas as pd
    >>> rows = pd.DataFrame({"p_in_pp_mpa": [0.1, 0.4], "released_p_in_pp_mpa": [0.3, 0.2],
    ...                      "impacts": [0, 5], "released_impacts": [-1, 4]})
    >>> from studies.spec.dynamic import worst_impacts
    >>> worst_impacts(rows).tolist()
    [0.0, 8.0]
    """
    a, b = _col(rows, "impacts"), _col(rows, "released_impacts")
    return np.fmax(np.where(a >= 0, a, np.nan), np.where(b >= 0, 2 * b, np.nan))


def mean_band(rows: pd.DataFrame, limits) -> tuple[np.ndarray, np.ndarray]:
    """Per row, the lower and upper time-mean p_in of the two runs, referred to the
    reference's tank pressure [MPa].

    Parameters
    ----------
    rows : pandas.DataFrame
        Physics rows (``p_in_mean_mpa``, ``released_p_in_mean_mpa``,
        ``tank_pressure_mpa``).
    limits : SpecLimits
        The limits (their reference's tank pressure).

    Returns
    -------
    lo, hi : numpy.ndarray
        Per row the lower and the upper time-mean p_in, MPa.

    Examples
    --------
    >>> import pandas as pd
    >>> from rom import Design
    >>> from studies.spec.config import SpecConfig
    >>> from studies.spec.dynamic import mean_band
    >>> from studies.spec.limits import resolve
    >>> limits = resolve(SpecConfig(transient=False), Design())
    >>> rows = pd.DataFrame({"p_in_mean_mpa": [1.9], "released_p_in_mean_mpa": [2.1],
    ...                      "tank_pressure_mpa": [Design().tank_pressure_mpa]})
    >>> [v.tolist() for v in mean_band(rows, limits)]
    [[1.9], [2.1]]
    """
    shift = _col(rows, "tank_pressure_mpa") - limits.reference.tank_pressure_mpa
    a, b = _col(rows, "p_in_mean_mpa") - shift, _col(rows, "released_p_in_mean_mpa") - shift
    with np.errstate(invalid="ignore"):
        return np.fmin(a, b), np.fmax(a, b)


def envelope_point(r) -> str:
    """An envelope row's point as text: flow, temperature, ripple frequency.

    Parameters
    ----------
    r : mapping
        A row with ``flow_lpm``, ``fluid_temp_c`` and ``ripple_freq_hz``.

    Returns
    -------
    str
        The point with units.

    Examples
    --------
    >>> from studies.spec.dynamic import envelope_point
    >>> envelope_point({"flow_lpm": 7.0, "fluid_temp_c": 40.0, "ripple_freq_hz": 600.0})
    '7 L/min, 40 degC, 600 Hz'
    """
    return f"{r['flow_lpm']:g} L/min, {r['fluid_temp_c']:g} degC, {r['ripple_freq_hz']:g} Hz"


def dynamic_figures(rows: pd.DataFrame, limits) -> tuple[dict, list[str]]:
    """One design's rows over the envelope: its time-mean p_in range, worst pulsation and
    impacts, and the failure sentences of the dynamic requirements (each naming the point
    and the value).

    Parameters
    ----------
    rows : pandas.DataFrame
        The design's physics rows over the envelope (`rom.evaluate` columns and the point).
    limits : SpecLimits
        The limits (the band, the pulsation and impacts limits, ``dynamic_regulation``).

    Returns
    -------
    figures : dict
        ``p_in_mean_min_mpa``, ``p_in_mean_max_mpa``, ``pulsation_max_mpa`` (MPa) and
        ``impacts_max`` (each None where no row gives one).
    failures : list of str
        One sentence per failed dynamic requirement.

    Examples
    --------
    >>> import pandas as pd
    >>> from rom import Design
    >>> from studies.spec.config import SpecConfig
    >>> from studies.spec.dynamic import dynamic_figures
    >>> from studies.spec.limits import resolve
    >>> limits = resolve(SpecConfig(transient=False), Design())
    >>> rows = pd.DataFrame({"flow_lpm": [12.0], "fluid_temp_c": [40.0],
    ...                      "ripple_freq_hz": [600.0], "p_in_mean_mpa": [9.0],
    ...                      "released_p_in_mean_mpa": [9.0],
    ...                      "tank_pressure_mpa": [Design().tank_pressure_mpa]})
    >>> fig, fails = dynamic_figures(rows, limits)
    >>> fig["p_in_mean_max_mpa"], fails
    (9.0, ['time-mean p_in 9 MPa at 12 L/min, 40 degC, 600 Hz > ... MPa'])
    """
    lo, hi = mean_band(rows, limits)
    pul, imp = worst_pulsation(rows), worst_impacts(rows)
    fig = {"p_in_mean_min_mpa": float(np.nanmin(lo)) if np.isfinite(lo).any() else None,
           "p_in_mean_max_mpa": float(np.nanmax(hi)) if np.isfinite(hi).any() else None,
           "pulsation_max_mpa": float(np.nanmax(pul)) if np.isfinite(pul).any() else None,
           "impacts_max": int(np.nanmax(imp)) if np.isfinite(imp).any() else None}
    fails = []
    with np.errstate(invalid="ignore"):
        if limits.spec.dynamic_regulation:
            for sign, bad, lim, v in ((">", hi > limits.p_in_hi_mpa, limits.p_in_hi_mpa, hi),
                                      ("<", lo < limits.p_in_lo_mpa, limits.p_in_lo_mpa, lo)):
                if bad.any():
                    j = int(np.argmax(np.where(bad, np.abs(v - lim), -1)))
                    more = f" (and {bad.sum() - 1} more points)" if bad.sum() > 1 else ""
                    fails.append(f"time-mean p_in {v[j]:.3g} MPa at {envelope_point(rows.iloc[j])} "
                                 f"{sign} {lim:.3g} MPa{more}")
        for what, v, lim, fmt in (("inlet pulsation", pul, limits.pulsation_limit_mpa,
                                   "{:.3g} MPa"), ("impacts", imp, limits.impacts_limit,
                                                   "{:.0f}")):
            bad = v > lim + 1e-12
            if np.isfinite(lim) and bad.any():
                j = int(np.nanargmax(np.where(bad, v, -np.inf)))
                fails.append(f"{what} {fmt.format(v[j])} at {envelope_point(rows.iloc[j])} > "
                             f"{fmt.format(lim)}"
                             + (f" (and {bad.sum() - 1} more points)" if bad.sum() > 1
                                else ""))
    return fig, fails


__all__ = ["worst_pulsation", "worst_impacts", "mean_band", "envelope_point", "dynamic_figures"]
