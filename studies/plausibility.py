"""Plausibility of measured values: each one against a range for its unit and the valve it
was measured on, with the likely unit slip named ("p_in_mpa = 18.53: is this bar? 1.853
MPa"), and unit-aware suggestions for an unknown column ("pressure_bar": p_in_mpa, bar / 10).
A bench file in the wrong unit is read with a warning, never silently."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pandas as pd

# Units a pressure, a frequency or a level arrives in, with the factor to the file's unit.
_PRESSURE = {"bar": 0.1, "kpa": 1e-3, "pa": 1e-6, "psi": 6.894757e-3, "mpa": 1.0}
_FREQUENCY = {"khz": 1e3, "hz": 1.0}
# dB(A): a level above a blast's is a slip; 1/3-octave levels of the workbench's proxy go
# down to its -20 dB floor (rom.physics.bands), a measured spectrum's to about 0
LEVEL_DB = (-25.0, 200.0)
TONE_HZ = (1.0, 20_000.0)


class MeasurementWarning(UserWarning):
    """A measured value outside what the valve and the unit make plausible."""


def _slip(value: float, plausible, units: dict, target: str) -> str:
    """The unit that turns `value` into a plausible one, as advice ('' when none)."""
    for name, factor in units.items():
        if factor != 1.0 and plausible(value * factor):
            return f": is this {name}? ({value * factor:.4g} {target})"
    return ""


def plausibility_warnings(values: pd.DataFrame, designs: pd.DataFrame, where) -> list[str]:
    """Every implausible measured value (one sentence per column, naming the point, the
    value and the likely unit slip), also issued as MeasurementWarning.

    Parameters
    ----------
    values : pandas.DataFrame
        Measured outputs (``p_in_mpa``, ``tone_freq_hz``, ``spl_db``, ``toct_<f>hz_db``;
        others are not judged), one row per point.
    designs : pandas.DataFrame
        The full design row of each point (its cracking and tank pressures bound p_in).
    where : callable
        ``where(i)``: the text naming row `i` in the messages.

    Returns
    -------
    list of str
        One sentence per implausible column (its first bad point; empty when all are
        plausible): p_in outside tank pressure to 5x the cracking pressure, a level outside
        `LEVEL_DB` dB(A), a tone outside `TONE_HZ` Hz.

    Examples
    --------
    >>> import warnings
    >>> import pandas as pd
    >>> from rom import Design
    >>> from studies.common import design_rows
    >>> from studies.plausibility import plausibility_warnings
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore")
    ...     out = plausibility_warnings(pd.DataFrame({"p_in_mpa": [18.53]}),
    ...                                 design_rows([Design()]), lambda i: f"row {i}")
    >>> print(out[0])
    row 0: p_in_mpa = 18.53 is ...x the valve's cracking pressure ...: is this bar? (1.853 MPa)
    """
    from rom.physics.function import cracking_pressure
    from rom.physics.params import model_params

    out = []
    if "p_in_mpa" in values:
        crack = cracking_pressure(model_params(designs.to_dict("list"))) / 1e6
        p_t = designs["tank_pressure_mpa"].to_numpy(float)
        v = values["p_in_mpa"].to_numpy(float)
        hi = 5.0 * crack  # regulating or chattering, p_in stays near the cracking pressure

        def plausible_p(x, i):
            return p_t[i] <= x <= hi[i]

        with np.errstate(invalid="ignore"):
            bad = np.isfinite(v) & ((v > hi) | (v < p_t))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            out.append(f"{where(i)}: p_in_mpa = {v[i]:g} is {v[i] / crack[i]:.3g}x the valve's "
                       f"cracking pressure {crack[i]:.3g} MPa (plausible {p_t[i]:g}-"
                       f"{hi[i]:.3g} MPa)" + _slip(v[i], lambda x: plausible_p(x, i),
                                                    _PRESSURE, "MPa")
                       + (f"; {int(bad.sum()) - 1} more such points" if bad.sum() > 1 else ""))
    for col in values.columns:
        if col == "spl_db" or re.fullmatch(r"toct_.*_db", col):
            rng = LEVEL_DB
        elif col == "tone_freq_hz":
            rng = TONE_HZ
        else:
            continue
        v = values[col].to_numpy(float)
        with np.errstate(invalid="ignore"):
            bad = np.isfinite(v) & ((v < rng[0]) | (v > rng[1]))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            lo, hi_ = rng
            slip = (_slip(v[i], lambda x, lo=lo, hi_=hi_: lo <= x <= hi_, _FREQUENCY, "Hz")
                    if col == "tone_freq_hz" else "")
            out.append(f"{where(i)}: {col} = {v[i]:g} is outside the plausible {rng[0]:g}-"
                       f"{rng[1]:g} {'Hz' if col == 'tone_freq_hz' else 'dB(A)'}{slip}")
    for msg in out:
        warnings.warn(msg, MeasurementWarning, stacklevel=3)
    return out


def unit_hint(column: str) -> str:
    """A unit-aware suggestion for an unknown column ('' when none): a pressure in bar,
    kPa, Pa or psi is p_in_mpa, a frequency in kHz tone_freq_hz, a level spl_db.

    Parameters
    ----------
    column : str
        The unknown column's name (its unit read from the last ``_`` part).

    Returns
    -------
    str
        The advice, starting ``"; "`` (to follow a message), or ``""``.

    Examples
    --------
    >>> from studies.plausibility import unit_hint
    >>> print(unit_hint("pressure_bar"))
    ; a pressure in bar? the file's column is 'p_in_mpa' (MPa: convert, 1 bar = 0.1 MPa).
    >>> unit_hint("operator")
    ''
    """
    c = column.strip().lower()
    unit = c.rsplit("_", 1)[-1] if "_" in c else ""
    if unit in _PRESSURE and unit != "mpa" or (unit == "mpa" and "p_in" not in c):
        conv = "" if unit == "mpa" else f": convert, 1 {unit} = {_PRESSURE[unit]:g} MPa"
        return f"; a pressure in {unit}? the file's column is 'p_in_mpa' (MPa{conv})."
    if unit in _FREQUENCY:
        conv = "" if unit == "hz" else ": multiply kHz by 1000"
        return f"; a frequency? the file's column is 'tone_freq_hz' (Hz{conv})."
    if unit in ("db", "dba") or "spl" in c:
        return "; a sound level? the file's column is 'spl_db' (dB(A))."
    return ""


__all__ = ["MeasurementWarning", "plausibility_warnings", "unit_hint"]
