"""The live figures of one design: the surrogate's predictions with their uncertainty (margin,
P(stable), P(hard), worst-case noise, the cockpit band), the exact ROM's margin and the inlet
pressure at rated flow (exact equilibrium), the predicted 1/3-octave spectrum with 5-95 %
intervals, and which parameters lie outside what the model was trained on."""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from rom import Design, evaluate
from studies.common import Envelope
from studies.explorer.model import has_spectrum, trained_ranges

BAND_COLUMN = re.compile(r"^toct_(\d+(?:p\d+)?)hz_db_mean$")
ROW_COLUMNS = ["quantity", "value", "low", "high", "unit", "source", "value_text",
               "spread_text", "flag"]


@dataclass(frozen=True)
class Limits:
    """The spec's numbers the explorer shows (the default [spec] on the nominal reference).

    Attributes
    ----------
    rated_flow_lpm : float
        The rated flow [L/min].
    rated_temp_c : float
        The rated fluid temperature [degC].
    p_in_lo_mpa, p_in_hi_mpa : float
        The regulation band of the inlet pressure [MPa].
    p_hard_max : float
        The largest P(hard excitation) the spec allows.
    env_flows : tuple of float
        The operating envelope's flows [L/min].
    env_temps : tuple of float
        The operating envelope's fluid temperatures [degC].

    Examples
    --------
    >>> from studies.explorer.predictions import Limits
    >>> Limits(7.0, 40.0, 1.6, 2.2, 0.2, (2.0, 7.0, 12.0), (40.0,)).rated_flow_lpm
    7.0
    """

    rated_flow_lpm: float
    rated_temp_c: float
    p_in_lo_mpa: float
    p_in_hi_mpa: float
    p_hard_max: float
    env_flows: tuple[float, ...]
    env_temps: tuple[float, ...]


@functools.lru_cache(maxsize=1)
def spec_limits() -> Limits:
    """The regulation band and rated point of the default spec (one exact equilibrium)."""
    from studies.spec import SpecConfig, resolve

    spec = SpecConfig()
    env = Envelope()
    lim = resolve(spec, env=env, transient=False)
    return Limits(float(spec.rated_flow_lpm), float(spec.rated_temp_c), float(lim.p_in_lo_mpa),
                  float(lim.p_in_hi_mpa), float(spec.p_hard_max),
                  tuple(float(q) for q in env.flow_lpm),
                  tuple(float(t) for t in env.fluid_temp_c))


@dataclass(frozen=True)
class Predictions:
    """rows: one row per shown quantity (index: its key), the numbers (value, low, high: the
    +-std or 5-95 % interval) and their text as the page shows it; spectrum: freq_hz, mean,
    p05, p95 per 1/3-octave band (None without a spectrum model); outside: a sentence per
    parameter beyond the trained space.

    Attributes
    ----------
    design : Design
        The design predicted.
    rows : pandas.DataFrame
        Indexed by key (margin, margin_rom, p_stable, p_hard, noise, band, p_in_rated, ...):
        quantity, value, low, high, unit, source, value_text, spread_text, flag.
    spectrum : pandas.DataFrame or None
        band, freq_hz, mean, p05, p95 [dB] per 1/3-octave band (`spectrum_frame`).
    outside : tuple of str
        A sentence per parameter outside the trained space (`outside_domain`).
    notes : tuple of str
        What the page should say of missing figures (no model, no spectrum model).
    learned : bool
        From a model (False: the exact figures only).
    noise_column : str
        The output of `rom.evaluate` the noise row predicts.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.explorer.predictions import Limits, predict
    >>> lim = Limits(7.0, 40.0, 1.6, 2.2, 0.2, (2.0, 7.0, 12.0), (40.0,))
    >>> pred = predict(None, Design(flow_lpm=7.0), lim)
    >>> list(pred.rows.index), pred.learned
    (['margin_rom', 'p_in_rated'], False)
    >>> round(pred.value("p_in_rated"), 2), pred.text("p_in_rated")
    (1.9, '1.899')
    """

    design: Design
    rows: pd.DataFrame
    spectrum: pd.DataFrame | None
    outside: tuple[str, ...] = ()
    notes: tuple[str, ...] = field(default=())
    learned: bool = True  # from a model (False: the exact figures only)
    noise_column: str = "oaspl_worst_db"  # the output of evaluate the noise row predicts

    @property
    def in_domain(self) -> bool:
        return not self.outside

    def value(self, key: str) -> float:
        """The number of one row.

        Parameters
        ----------
        key : str
            The row's key (e.g. ``"margin"``, ``"p_in_rated"``).

        Returns
        -------
        float
            Its value, in the row's unit.

        Raises
        ------
        KeyError
            No row of that key.
        """
        return float(self.rows.loc[key, "value"])

    def text(self, key: str) -> str:
        """The value and its spread as one string, as the page shows them.

        Parameters
        ----------
        key : str
            The row's key.

        Returns
        -------
        str
            E.g. ``"0.05 ± 0.01"`` or ``"72.1 [70.3, 74]"``.

        Raises
        ------
        KeyError
            No row of that key.
        """
        r = self.rows.loc[key]
        return f"{r['value_text']} {r['spread_text']}".strip()


def fmt(v: float, digits: int = 4) -> str:
    """A number as the page shows it: `digits` significant digits, "n/a" for None or NaN.

    Parameters
    ----------
    v : float or None
        The number.
    digits : int
        Significant digits.

    Returns
    -------
    str
        The text.

    Examples
    --------
    >>> from studies.explorer.predictions import fmt
    >>> fmt(3.14159), fmt(float("nan")), fmt(1234567.0, 3)
    ('3.142', 'n/a', '1.23e+06')
    """
    if v is None or not np.isfinite(v):
        return "n/a"
    return f"{v:.{digits}g}"


def _row(quantity, value, low=math.nan, high=math.nan, unit="", source="", spread="pm",
         digits=4, flag="") -> dict:
    value = float(value)
    if spread == "pm" and np.isfinite(low):
        spread_text = f"± {fmt(high - value, 2)}"
    elif spread == "interval" and np.isfinite(low):
        spread_text = f"[{fmt(low, 3)}, {fmt(high, 3)}]"
    else:
        spread_text = ""
    return {"quantity": quantity, "value": value, "low": float(low), "high": float(high),
            "unit": unit, "source": source, "value_text": fmt(value, digits),
            "spread_text": spread_text, "flag": flag}


def outside_domain(wb, design: Design) -> tuple[str, ...]:
    """A sentence per parameter where `design` leaves what the model was trained on.

    Parameters
    ----------
    wb : Workbench or None
        The model; None: nothing is outside.
    design : Design
        The design.

    Returns
    -------
    tuple of str
        "k = v outside the trained [lo, hi]" per trained range left, and "k = v where the
        model only saw v0" per field held fixed in training and changed.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.explorer.predictions import outside_domain
    >>> outside_domain(None, Design(orifice_diameter_mm=2.2))
    ()
    """
    if wb is None:
        return ()
    out = []
    for k, (lo, hi) in trained_ranges(wb).items():
        v = getattr(design, k)
        if not lo <= v <= hi:
            out.append(f"{k} = {v:g} outside the trained [{lo:g}, {hi:g}]")
    fixed = getattr(wb, "fixed_values", None)
    if fixed is None:
        fixed = getattr(wb.surrogate.features, "fixed", {})
    for k, v0 in dict(fixed).items():
        v = getattr(design, k, v0)
        if v != v0:
            out.append(f"{k} = {v} where the model only saw {v0}")
    return tuple(out)


def rated_inlet_pressure(design: Design, limits: Limits) -> float:
    """p_in [MPa] at the spec's rated flow and temperature (the exact equilibrium).

    Parameters
    ----------
    design : Design
        The design (its own flow and temperature are replaced by the rated ones).
    limits : Limits
        The spec's numbers: rated_flow_lpm, rated_temp_c.

    Returns
    -------
    float
        The steady inlet pressure [MPa].

    Examples
    --------
    >>> from rom import Design
    >>> from studies.explorer.predictions import Limits, rated_inlet_pressure
    >>> lim = Limits(7.0, 40.0, 1.6, 2.2, 0.2, (2.0, 7.0, 12.0), (40.0,))
    >>> round(rated_inlet_pressure(Design(), lim), 2)
    1.9
    """
    from studies.spec.datasheet import pq_curves

    curve = pq_curves({"design": design}, [limits.rated_temp_c], [limits.rated_flow_lpm])
    return float(curve["p_in_mpa"].iloc[0])


def spectrum_frame(row: pd.Series) -> pd.DataFrame | None:
    """The predicted 1/3-octave bands of one prediction row: freq_hz, mean, p05, p95.

    Parameters
    ----------
    row : pandas.Series
        One row of `Workbench.predict` (its toct_*hz_db_mean, _p05 and _p95 columns).

    Returns
    -------
    pandas.DataFrame or None
        band (its label), freq_hz, mean, p05, p95 [dB] by frequency (NaN for a missing
        percentile); None when the row has no band.

    Examples
    --------
    >>> import pandas as pd
    >>> from studies.explorer.predictions import spectrum_frame
    >>> row = pd.Series({"toct_250hz_db_mean": 50.0, "toct_250hz_db_p05": 48.0,
    ...                  "toct_250hz_db_p95": 52.0, "toct_31p5hz_db_mean": 40.0})
    >>> spectrum_frame(row)[["band", "freq_hz", "mean", "p95"]].values.tolist()
    [['31.5 Hz', 31.5, 40.0, nan], ['250 Hz', 250.0, 50.0, 52.0]]
    """
    bands = []
    for col in row.index:
        m = BAND_COLUMN.match(col)
        if m:
            stem = col.removesuffix("_mean")
            bands.append({"band": m.group(1).replace("p", ".") + " Hz",
                          "freq_hz": float(m.group(1).replace("p", ".")),
                          "mean": float(row[col]), "p05": float(row.get(f"{stem}_p05", math.nan)),
                          "p95": float(row.get(f"{stem}_p95", math.nan))})
    if not bands:
        return None
    return pd.DataFrame(bands).sort_values("freq_hz", ignore_index=True)


def predict(wb, design: Design, limits: Limits | None = None) -> Predictions:
    """The explorer's figures of `design` from model `wb` (None: the exact ROM ones only).

    Parameters
    ----------
    wb : Workbench or None
        The model; None: the exact ROM's margin and the rated inlet pressure only.
    design : Design
        A poppet design.
    limits : Limits, optional
        The spec's numbers; default `spec_limits()` (the default [spec]).

    Returns
    -------
    Predictions
        Rows margin (+- std), margin_rom, p_stable, p_hard, noise, band (those the model
        predicts) and p_in_rated, flagged against the spec; the spectrum; what lies outside
        the trained space.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.explorer.predictions import Limits, predict
    >>> lim = Limits(7.0, 40.0, 1.6, 2.2, 0.2, (2.0, 7.0, 12.0), (40.0,))
    >>> predict(None, Design(), lim).rows.loc["p_in_rated", "flag"]
    ''
    >>> predict(wb, Design(orifice_diameter_mm=2.2)).rows  # doctest: +SKIP
    """
    limits = limits or spec_limits()
    rows: dict[str, dict] = {}
    notes = []
    noise = "oaspl_worst_db"
    spectrum = None
    p_in = rated_inlet_pressure(design, limits)
    if wb is None:
        exact = evaluate(design, simulate=False).iloc[0]
        rows["margin_rom"] = _row("stability margin (exact ROM)", exact["stability_margin"],
                                  source="exact linearization")
        notes.append("no model loaded: the learned predictions, P(hard) and the spectrum need "
                     "one (`poppet train`)")
    else:
        p = wb.predict(design, warn=False, spectrum=has_spectrum(wb)).iloc[0]
        learned = "surrogate"
        m, s = p["stability_margin_mean"], p["stability_margin_std"]
        exact = s == 0  # a model on the exact linearization answers with it (no spread)
        margin_source = "exact linearization" if exact else learned
        rows["margin"] = _row("stability margin", m, *((math.nan, math.nan) if exact
                                                      else (m - s, m + s)), "-", margin_source,
                              flag="unstable" if m < 0 else "")
        rows["margin_rom"] = _row("stability margin (exact ROM)", p["stability_margin_rom"],
                                  unit="-", source="exact linearization")
        rows["p_stable"] = _row("P(stable)", p["p_stable"], unit="probability",
                                source=margin_source, digits=3)
        if "p_hard" in p:
            rows["p_hard"] = _row("P(hard excitation)", p["p_hard"], unit="probability",
                                  source=learned, digits=3,
                                  flag=(f"above the spec's {limits.p_hard_max:g}"
                                        if p["p_hard"] > limits.p_hard_max else ""))
        rows["noise"], noise = _noise_row(p)
        band = _band_row(p)
        if band is not None:
            rows["band"] = band
        spectrum = spectrum_frame(p)
        if spectrum is None:
            notes.append(f"model {wb.name!r} has no spectrum model: no predicted spectrum")
    ok = limits.p_in_lo_mpa <= p_in <= limits.p_in_hi_mpa
    rows["p_in_rated"] = _row(f"inlet pressure at {limits.rated_flow_lpm:g} L/min, "
                              f"{limits.rated_temp_c:g} degC", p_in, unit="MPa",
                              source="exact equilibrium",
                              flag="" if ok else (f"outside the regulation band "
                                                  f"{limits.p_in_lo_mpa:.3f}-"
                                                  f"{limits.p_in_hi_mpa:.3f} MPa"))
    table = pd.DataFrame.from_dict(rows, orient="index").reindex(columns=ROW_COLUMNS)
    return Predictions(design, table, spectrum, outside_domain(wb, design), tuple(notes),
                       wb is not None, noise)


def _noise_row(p: pd.Series) -> tuple[dict, str]:
    """The worst-case noise (both attractors) when the model predicts it, else the OASPL
    proxy at this point (the 5-95 % interval where the spectrum model gives one); and the
    output of `evaluate` it predicts."""
    if "oaspl_worst_db_mean" in p:
        m, s = p["oaspl_worst_db_mean"], p["oaspl_worst_db_std"]
        source = ("surrogate + spectrum model" if "p_self_excited" in p  # worst_from_rest
                  else "surrogate")
        return _row("worst-case noise (OASPL proxy, both attractors)", m, m - s, m + s,
                    "dB(A)", source, digits=3), "oaspl_worst_db"
    m = p["oaspl_proxy_db_mean"]
    what = "noise (OASPL proxy; the model has no worst-case target)"
    if "oaspl_proxy_db_p05" in p:
        return _row(what, m, p["oaspl_proxy_db_p05"], p["oaspl_proxy_db_p95"], "dB(A)",
                    "spectrum model, 5-95 %", "interval", 3), "oaspl_proxy_db"
    s = p["oaspl_proxy_db_std"]
    return _row(what, m, m - s, m + s, "dB(A)", "surrogate", digits=3), "oaspl_proxy_db"


def _band_row(p: pd.Series) -> dict | None:
    """The cockpit band (200-800 Hz), from the spectrum model (5-95 %) or a learned target."""
    if "band_200_800_db_p05" in p:
        return _row("cockpit band 200-800 Hz", p["band_200_800_db_mean"],
                    p["band_200_800_db_p05"], p["band_200_800_db_p95"], "dB",
                    "spectrum model, 5-95 %", "interval", 3)
    for target in ("band_worst_db", "band_200_800_db"):
        if f"{target}_mean" in p:
            m, s = p[f"{target}_mean"], p[f"{target}_std"]
            return _row("cockpit band 200-800 Hz", m, m - s, m + s, "dB", "surrogate",
                        digits=3)
    return None


__all__ = ["BAND_COLUMN", "ROW_COLUMNS", "Limits", "spec_limits", "Predictions", "fmt",
           "outside_domain", "rated_inlet_pressure", "spectrum_frame", "predict"]
