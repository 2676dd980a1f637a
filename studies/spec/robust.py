"""The static spec over an installation: the exact equilibrium at every corner of the
installation variables that move it (tank pressure, return line, air). A direct-acting
valve's inlet pressure rides on its back pressure, so the regulation and cracking bands are
stated at the reference's tank pressure and move with the installation's: a design is
judged at each corner against the bands shifted by (p_t - p_t of the reference), and its
pressures are reported referred to the reference's tank pressure."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd

from studies.common import Envelope, design_rows
from studies.installation import STATIC_VARIABLES
from studies.spec.check import static_check
from studies.spec.limits import SpecLimits

_SHIFTED = ("p_in_min_mpa", "p_in_max_mpa", "p_in_rated_mpa", "cracking_pressure_mpa")


def shifted_limits(limits: SpecLimits, tank_pressure_mpa: float) -> SpecLimits:
    """The bands of `limits` moved to a tank pressure (they are stated at the
    reference's).

    Parameters
    ----------
    limits : SpecLimits
        The limits, stated at the reference's tank pressure.
    tank_pressure_mpa : float
        The tank pressure to move them to, MPa.

    Returns
    -------
    SpecLimits
        The regulation and cracking bands shifted by the difference of tank pressures.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.spec.config import SpecConfig
    >>> from studies.spec.limits import resolve
    >>> from studies.spec.robust import shifted_limits
    >>> limits = resolve(SpecConfig(transient=False), Design())
    >>> up = shifted_limits(limits, Design().tank_pressure_mpa + 0.2)
    >>> round(up.p_in_lo_mpa - limits.p_in_lo_mpa, 9), round(up.crack_hi_mpa
    ...                                                    - limits.crack_hi_mpa, 9)
    (0.2, 0.2)
    """
    d = float(tank_pressure_mpa) - limits.reference.tank_pressure_mpa
    return replace(limits, p_in_lo_mpa=limits.p_in_lo_mpa + d,
                   p_in_hi_mpa=limits.p_in_hi_mpa + d, crack_lo_mpa=limits.crack_lo_mpa + d,
                   crack_hi_mpa=limits.crack_hi_mpa + d)


def robust_static(designs, env: Envelope, limits: SpecLimits, box,
                  with_text: bool = True) -> pd.DataFrame:
    """static_check at every static corner of `box` (studies.installation), combined: the
    extremes of the pressures (referred to the reference's tank pressure), the least stroke
    reserve, and a requirement met only where it is met at every corner; a failure sentence
    names the corner.

    Parameters
    ----------
    designs : Design, list of Design or pandas.DataFrame
        The designs.
    env : Envelope
        The operating envelope.
    limits : SpecLimits
        The limits, stated at the reference's tank pressure.
    box : InstallationBox
        The installation; its `static_corners` are judged.
    with_text : bool
        Add the ``failures`` column.

    Returns
    -------
    pandas.DataFrame
        The columns of `static_check`, one row per design, combined over the corners.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.common import Envelope
    >>> from studies.installation import InstallationBox
    >>> from studies.spec.config import SpecConfig
    >>> from studies.spec.limits import resolve
    >>> from studies.spec.robust import robust_static
    >>> env = Envelope(flow_lpm=(2.0, 12.0), fluid_temp_c=(40.0,))
    >>> limits = resolve(SpecConfig(transient=False), Design(), env)
    >>> box = InstallationBox({"return_line_length_m": (0.5, 2.0)})
    >>> out = robust_static([Design()], env, limits, box)
    >>> len(out), "static_ok" in out
    (1, True)
    """
    frame = design_rows(designs)
    corners = box.static_corners(limits.reference)
    parts = []
    for _, c in corners.iterrows():
        at = frame.copy()
        for k in STATIC_VARIABLES:
            if k in box.ranges or k in box.fixed:
                at[k] = float(c[k])
        p_t = at["tank_pressure_mpa"].to_numpy(float)
        same = bool(np.all(p_t == p_t[0]))
        one = static_check(at, env, shifted_limits(limits, float(p_t[0])) if same else limits,
                           with_text)
        d = p_t - limits.reference.tank_pressure_mpa if same else np.zeros(len(p_t))
        for col in _SHIFTED:
            one[col] = one[col].to_numpy(float) - d
        if with_text and len(corners) > 1:
            where = ", ".join(f"{k} {float(c[k]):g}" for k in box.ranges
                              if k in STATIC_VARIABLES)
            one["failures"] = [[f"{f} (installation {where})" for f in fs]
                               for fs in one["failures"]]
        parts.append(one)
    return _combine(parts, limits, with_text)


def _combine(parts: list[pd.DataFrame], limits: SpecLimits, with_text: bool) -> pd.DataFrame:
    if len(parts) == 1:
        return parts[0]
    out = parts[0].copy()
    stack = {c: np.vstack([p[c].to_numpy(float) for p in parts]) for c in
             ("p_in_min_mpa", "p_in_max_mpa", "stroke_reserve_rated", "override_mpa",
              "on_stop_points", "cracking_pressure_mpa")}
    with np.errstate(invalid="ignore"):
        out["p_in_min_mpa"] = stack["p_in_min_mpa"].min(axis=0)
        out["p_in_max_mpa"] = stack["p_in_max_mpa"].max(axis=0)
        out["stroke_reserve_rated"] = stack["stroke_reserve_rated"].min(axis=0)
        out["override_mpa"] = stack["override_mpa"].max(axis=0)
        out["on_stop_points"] = stack["on_stop_points"].max(axis=0).astype(int)
        crack = stack["cracking_pressure_mpa"]
        # referred to the reference's tank pressure the cracking pressure is one value;
        # keep the one farthest from the band's centre
        centre = 0.5 * (limits.crack_lo_mpa + limits.crack_hi_mpa)
        far = np.nanargmax(np.abs(np.nan_to_num(crack, nan=np.inf) - centre), axis=0)
        out["cracking_pressure_mpa"] = crack[far, np.arange(crack.shape[1])]
    for flag in ("regulation_ok", "reserve_ok", "cracking_ok", "static_ok"):
        out[flag] = np.logical_and.reduce([p[flag].to_numpy(bool) for p in parts])
    if with_text:  # one sentence per requirement: the first corner that fails it
        out["failures"] = [list({_requirement(f): f for p in reversed(parts)
                                 for f in p["failures"].iloc[i]}.values())
                           for i in range(len(out))]
    return out


def _requirement(sentence: str) -> str:
    """What a failure sentence is about ("p_in>", "cracking<", ...)."""
    return sentence.split()[0] + (">" if " > " in sentence else "<" if " < " in sentence
                                  else "")


__all__ = ["shifted_limits", "robust_static"]
