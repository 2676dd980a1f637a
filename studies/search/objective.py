"""The noise a search minimizes: `objective` of [search] or optimize().

- "oaspl": the worst OASPL proxy over both attractors (oaspl_worst_db), as before;
- "band:LO-HI": the A-weighted level of the 1/3-octave bands whose nominal centres lie in
  [LO, HI] Hz, the background added once ("band:200-800" is band_200_800_db, the paper's
  cockpit band), from the run from rest; the surrogate answers it with its spectrum model.
The physics verification reads the same level from the simulated bands."""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import pandas as pd

from rom.physics.acoustics import BACKGROUND_DB
from rom.physics.bands import BAND_COLUMNS, NOMINAL_HZ, broadband_db
from rom.surrogate.spectrum_parts import COCKPIT_BANDS_HZ, band_nominals

_BAND = re.compile(r"^band:\s*([0-9.]+)\s*-\s*([0-9.]+)$")


@dataclass(frozen=True)
class Objective:
    """The noise a search minimizes (`parse_objective` reads one from text).

    Attributes
    ----------
    text : str
        ``"oaspl"`` or ``"band:LO-HI"`` (Hz), normalized.
    bands : tuple of int or None
        The nominal centres of the bands summed, Hz; None: the OASPL proxy.

    Examples
    --------
    >>> from studies.search.objective import Objective
    >>> Objective("oaspl").bands is None
    True
    """
    text: str
    bands: tuple | None = None  # nominal centres; None = the OASPL

    @property
    def label(self) -> str:
        """What the level is called in reports: "OASPL proxy" or "band:LO-HI level".

        Returns
        -------
        str
            The label.
        """
        return "OASPL proxy" if self.bands is None else f"{self.text} level"

    def predicted(self, wb, query: pd.DataFrame) -> pd.DataFrame:
        """wb.predict of the query with what this objective needs (the spectrum model for a
        band).

        Parameters
        ----------
        wb : Workbench
            A loaded surrogate.
        query : pandas.DataFrame
            Design rows.

        Returns
        -------
        pandas.DataFrame
            The surrogate's prediction of each row (``<target>_mean``, ``<target>_std``, ...).
        """
        return wb.predict(query, warn=False, with_design=False, spectrum=self.bands is not None)

    def from_prediction(self, pred: pd.DataFrame, wb) -> np.ndarray:
        """The objective's level of each row of a surrogate prediction.

        Parameters
        ----------
        pred : pandas.DataFrame
            What `predicted` gave.
        wb : Workbench
            The surrogate (which noise target it has: ``oaspl_worst_db`` or
            ``oaspl_proxy_db``).

        Returns
        -------
        numpy.ndarray
            dB(A) per row: the OASPL proxy, or the bands' A-weighted level with the background
            added once.
        """
        if self.bands is None:
            noise = "oaspl_worst_db" if "oaspl_worst_db" in wb.targets else "oaspl_proxy_db"
            return pred[f"{noise}_mean"].to_numpy(float)
        if self.bands == COCKPIT_BANDS_HZ:
            return pred["band_200_800_db_mean"].to_numpy(float)
        levels = pred[[f"{c}_mean" for c in self._columns()]].to_numpy(float)
        return broadband_db(levels, BACKGROUND_DB)

    def from_physics(self, rows: pd.DataFrame) -> np.ndarray:
        """The objective's level of each physics row (the simulated bands for a band).

        Parameters
        ----------
        rows : pandas.DataFrame
            `rom.evaluate` rows (``oaspl_worst_db`` or the band columns).

        Returns
        -------
        numpy.ndarray
            dB(A) per row.
        """
        if self.bands is None:
            return rows["oaspl_worst_db"].to_numpy(float)
        return broadband_db(rows[list(self._columns())].to_numpy(float), BACKGROUND_DB)

    def _columns(self) -> tuple:
        return tuple(BAND_COLUMNS[NOMINAL_HZ.index(f)] for f in self.bands)


def parse_objective(text: str, error=ValueError) -> Objective:
    """"oaspl" or "band:LO-HI" (Hz); anything else is an `error` naming the valid forms.

    Parameters
    ----------
    text : str
        The objective (case and spaces ignored).
    error : type
        The exception class raised for text of another form (ValueError in a config
        validator, ConfigError elsewhere).

    Returns
    -------
    Objective
        The objective; a band's ``bands`` are the nominal centres within [LO, HI].

    Raises
    ------
    ValueError
        (or `error`) Text of another form, LO >= HI, or no band centre within [LO, HI].

    Examples
    --------
    >>> from studies.search.objective import parse_objective
    >>> parse_objective("band:200-800").bands
    (200, 250, 315, 400, 500, 630, 800)
    >>> parse_objective("OASPL").text
    'oaspl'
    """
    t = str(text).strip().lower()
    if t == "oaspl":
        return Objective("oaspl")
    m = _BAND.match(t)
    if not m:
        raise error(f"objective = {text!r} must be 'oaspl' or 'band:LO-HI' in Hz, e.g. "
                    f"'band:200-800' (the cockpit band); centres {NOMINAL_HZ[0]}.."
                    f"{NOMINAL_HZ[-1]} Hz")
    lo, hi = float(m.group(1)), float(m.group(2))
    if lo >= hi:
        raise error(f"objective = {text!r}: the band's LO must be below its HI (did you mean "
                    f"'band:{hi:g}-{lo:g}'?)")
    try:
        return Objective(f"band:{lo:g}-{hi:g}", band_nominals(min(lo, hi), max(lo, hi)))
    except ValueError as exc:
        raise error(f"objective = {text!r}: {exc}") from None


__all__ = ["Objective", "parse_objective"]
