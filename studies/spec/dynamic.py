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
    """Per row, the larger p_in peak-to-peak of the two runs [MPa]."""
    with np.errstate(invalid="ignore"):
        return np.fmax(_col(rows, "p_in_pp_mpa"), _col(rows, "released_p_in_pp_mpa"))


def worst_impacts(rows: pd.DataFrame) -> np.ndarray:
    """Per row, the larger impact count of the two runs per window of the run from rest
    (t_end/2: 0.1 s by default); the released run counts over t_end/4, so twice its count
    (-1, not run, left out)."""
    a, b = _col(rows, "impacts"), _col(rows, "released_impacts")
    return np.fmax(np.where(a >= 0, a, np.nan), np.where(b >= 0, 2 * b, np.nan))


def mean_band(rows: pd.DataFrame, limits) -> tuple[np.ndarray, np.ndarray]:
    """Per row, the lower and upper time-mean p_in of the two runs, referred to the
    reference's tank pressure [MPa]."""
    shift = _col(rows, "tank_pressure_mpa") - limits.reference.tank_pressure_mpa
    a, b = _col(rows, "p_in_mean_mpa") - shift, _col(rows, "released_p_in_mean_mpa") - shift
    with np.errstate(invalid="ignore"):
        return np.fmin(a, b), np.fmax(a, b)


def envelope_point(r) -> str:
    """An envelope row's point as text: flow, temperature, ripple frequency."""
    return f"{r['flow_lpm']:g} L/min, {r['fluid_temp_c']:g} degC, {r['ripple_freq_hz']:g} Hz"


def dynamic_figures(rows: pd.DataFrame, limits) -> tuple[dict, list[str]]:
    """One design's rows over the envelope: its time-mean p_in range, worst pulsation and
    impacts, and the failure sentences of the dynamic requirements (each naming the point
    and the value)."""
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
