"""The explorer's two maps of the design: the stability map of any two parameters (the exact
ROM's margin, the on-stop region, the margin = 0 boundary, and the band where the surrogate
predicts hard excitation, where it was trained) and the pressure-flow characteristic of the
exact equilibrium against the spec's regulation band; and the page's tables as escaped HTML,
a row per quantity with a data-key attribute (the live predictions, the verification beside
them, the saved designs side by side)."""

from __future__ import annotations

from dataclasses import dataclass
from html import escape

import numpy as np
import pandas as pd

from rom import Design
from studies.analyses import stability_map
from studies.explorer.model import trained_ranges
from studies.explorer.predictions import Limits, Predictions, outside_domain
from studies.explorer.verify import Verification
from studies.spec.datasheet import pq_curves

# what a map can show: its title and points a side (the exact ROM about 0.2 s for 41 x 41, the
# surrogate about 1 s for 25 x 25 on two cores)
MAP_SOURCES = {"rom": ("exact ROM", 41), "surrogate": ("surrogate mean", 25)}
HARD_GRID = 17  # surrogate points a side for the P(hard) band (about 0.5 s)


@dataclass(frozen=True)
class MapData:
    """The margin (exact ROM, or the surrogate's mean) over x (columns) and y (rows) around a
    base design; NaN where the spool sits on a stop (on_stop, from the exact equilibrium),
    whose least-damped mode is the contact's.

    Attributes
    ----------
    x, y : str
        The parameters on the axes.
    xs, ys : numpy.ndarray
        Their grid values (columns, rows).
    margin : numpy.ndarray
        (len(ys), len(xs)) the stability margin; NaN on a stop.
    on_stop : numpy.ndarray
        (len(ys), len(xs)) bool: the spool on a stop at the exact equilibrium.
    boundary : pandas.DataFrame
        The margin = 0 line: x_boundary, y.
    stable_fraction : float
        The share of the map's points that are stable.
    source : str
        ``"rom"`` (the exact ROM) or ``"surrogate"`` (the surrogate's mean).

    Examples
    --------
    >>> from rom import Design
    >>> from studies.explorer.views import margin_map
    >>> m = margin_map(Design(), "orifice_diameter_mm", "spool_mass_g",
    ...                ranges={"orifice_diameter_mm": (1.0, 3.0), "spool_mass_g": (4.0, 12.0)},
    ...                grid=5)
    >>> m.margin.shape, m.title
    ((5, 5), 'stability margin (exact ROM)')
    """

    x: str
    y: str
    xs: np.ndarray
    ys: np.ndarray
    margin: np.ndarray
    on_stop: np.ndarray
    boundary: pd.DataFrame
    stable_fraction: float
    source: str = "rom"

    @property
    def title(self) -> str:
        return f"stability margin ({MAP_SOURCES[self.source][0]})"


@dataclass(frozen=True)
class HardBand:
    """The surrogate's P(hard) on a coarse grid over the same axes (NaN where it was not
    trained), and the threshold of the spec; `note` says why there is none.

    Attributes
    ----------
    xs, ys : numpy.ndarray
        The grid values of the map's axes (empty without a band).
    p_hard : numpy.ndarray or None
        (len(ys), len(xs)) P(hard excitation); NaN where untrained; None: no band.
    threshold : float
        The spec's largest P(hard).
    note : str
        Why there is no band ("" when there is one).

    Examples
    --------
    >>> from rom import Design
    >>> from studies.explorer.views import hard_band
    >>> band = hard_band(Design(), "orifice_diameter_mm", "spool_mass_g", None, 0.2)
    >>> band.hard is None, band.note
    (True, 'no model: no P(hard) band')
    """

    xs: np.ndarray
    ys: np.ndarray
    p_hard: np.ndarray | None
    threshold: float
    note: str = ""

    @property
    def hard(self) -> np.ndarray | None:
        """True where P(hard) exceeds the threshold."""
        if self.p_hard is None:
            return None
        with np.errstate(invalid="ignore"):
            return self.p_hard > self.threshold


def axis_range(name: str, design: Design, ranges: dict[str, tuple[float, float]]
               ) -> tuple[float, float] | None:
    """The map's range of `name`: the trained (or configured) range, widened to hold the
    design's own value so that its marker is on the map; None to let the analysis choose.

    Parameters
    ----------
    name : str
        The axis' parameter.
    design : Design
        The design shown.
    ranges : dict of str to (float, float)
        The trained (or configured) ranges.

    Returns
    -------
    (float, float) or None
        The axis' (lo, hi); None when `name` has no range.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.explorer.views import axis_range
    >>> axis_range("orifice_diameter_mm", Design(orifice_diameter_mm=3.5),
    ...            {"orifice_diameter_mm": (1.0, 3.0)})
    (1.0, 3.5)
    """
    if name not in ranges:
        return None
    lo, hi = ranges[name]
    v = float(getattr(design, name))
    return min(lo, v), max(hi, v)


def map_key(design: Design, x: str, y: str, ranges) -> tuple:
    """What a map depends on: the axes, their ranges and every other parameter (moving the
    design along x or y only moves its marker).

    Parameters
    ----------
    design : Design
        The design shown.
    x, y : str
        The map's parameters.
    ranges : dict of str to (float, float)
        The trained (or configured) ranges.

    Returns
    -------
    tuple
        (x, y, x range, y range, the design with x and y at their nominal values): a
        hashable cache key.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.explorer.views import map_key
    >>> a = map_key(Design(orifice_diameter_mm=2.0), "orifice_diameter_mm", "spool_mass_g", {})
    >>> b = map_key(Design(orifice_diameter_mm=2.5), "orifice_diameter_mm", "spool_mass_g", {})
    >>> a == b
    True
    """
    from rom.valves import valve_of, valve_type

    nominal = valve_type(valve_of(design)).design()
    base = design.replace(**{x: getattr(nominal, x), y: getattr(nominal, y)})
    return x, y, axis_range(x, design, ranges), axis_range(y, design, ranges), base


def margin_map(design: Design, x: str, y: str, wb=None, ranges=None, source: str = "rom",
               grid: int | None = None) -> MapData:
    """The stability map of x and y with every other parameter at `design`: the exact ROM's
    margin (source "rom") or the surrogate's mean (source "surrogate", coarser).

    Parameters
    ----------
    design : Design
        The base design (every parameter but x and y).
    x, y : str
        The map's parameters.
    wb : Workbench, optional
        The model: its trained ranges, and the surrogate's map.
    ranges : dict of str to (float, float), optional
        The axes' ranges (`axis_range`); default the model's trained ranges.
    source : {"rom", "surrogate"}
        The exact ROM's margin or the surrogate's mean.
    grid : int, optional
        Points a side; default `MAP_SOURCES`' (41 for the ROM, 25 for the surrogate).

    Returns
    -------
    MapData
        The margin over the grid, the on-stop cells, the margin = 0 boundary.

    Raises
    ------
    ExplorerError
        An unknown source, or the surrogate's map without a model.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.explorer.views import margin_map
    >>> m = margin_map(Design(), "orifice_diameter_mm", "spool_mass_g",
    ...                ranges={"orifice_diameter_mm": (1.0, 3.0), "spool_mass_g": (4.0, 12.0)},
    ...                grid=5)
    >>> m.xs.tolist(), 0.0 <= m.stable_fraction <= 1.0
    ([1.0, 1.5, 2.0, 2.5, 3.0], True)
    """
    from studies.explorer.params import ExplorerError

    if source not in MAP_SOURCES:
        raise ExplorerError(f"map source {source!r}: choose one of {list(MAP_SOURCES)}")
    if source == "surrogate" and wb is None:
        raise ExplorerError("the surrogate's map needs a model: load one, or map the exact ROM")
    ranges = ranges if ranges is not None else trained_ranges(wb)
    r = stability_map(x, y, design, source=source, grid=grid or MAP_SOURCES[source][1], wb=wb,
                      write=False, x_range=axis_range(x, design, ranges),
                      y_range=axis_range(y, design, ranges))
    t = r.table
    xs, ys = np.unique(t[x].to_numpy(float)), np.unique(t[y].to_numpy(float))
    shape = (len(ys), len(xs))
    stop = t["on_stop"].to_numpy(bool).reshape(shape)
    margin = np.where(stop, np.nan, t["stability_margin"].to_numpy(float).reshape(shape))
    return MapData(x, y, xs, ys, margin, stop, r.extra["boundary"],
                   float(r.summary["stable_fraction"]), source)


def hard_band(design: Design, x: str, y: str, wb, threshold: float, ranges=None,
              grid: int = HARD_GRID) -> HardBand:
    """P(hard) of the surrogate over the map, masked where the model was not trained (the
    base design outside its space: no band at all).

    Parameters
    ----------
    design : Design
        The base design.
    x, y : str
        The map's parameters.
    wb : Workbench or None
        The model; None: no band.
    threshold : float
        The spec's largest P(hard).
    ranges : dict of str to (float, float), optional
        The axes' ranges; default the model's trained ranges.
    grid : int
        Points a side.

    Returns
    -------
    HardBand
        P(hard) over the grid, or none with a note (no model, the base design outside the
        trained space, a model without P(hard)).

    Examples
    --------
    >>> from rom import Design
    >>> from studies.explorer.views import hard_band
    >>> hard_band(Design(), "orifice_diameter_mm", "spool_mass_g", None, 0.2).note
    'no model: no P(hard) band'
    """
    empty = np.array([])
    if wb is None:
        return HardBand(empty, empty, None, threshold, "no model: no P(hard) band")
    trained = trained_ranges(wb)
    ranges = ranges if ranges is not None else trained
    base_outside = [s for s in outside_domain(wb, design) if s.split(" ", 1)[0] not in (x, y)]
    if base_outside:
        return HardBand(empty, empty, None, threshold, "no P(hard) band: the surrogate was "
                        "not trained here (" + "; ".join(base_outside) + ")")
    r = stability_map(x, y, design, source="surrogate", grid=grid, wb=wb, write=False,
                      x_range=axis_range(x, design, ranges),
                      y_range=axis_range(y, design, ranges))
    t = r.table
    if "p_hard" not in t or not np.isfinite(t["p_hard"].to_numpy(float)).any():
        return HardBand(empty, empty, None, threshold, "the model does not predict P(hard)")
    xs, ys = np.unique(t[x].to_numpy(float)), np.unique(t[y].to_numpy(float))
    p = t["p_hard"].to_numpy(float).reshape(len(ys), len(xs))
    known = np.ones_like(p, dtype=bool)
    for name, values, axis in ((x, xs, 1), (y, ys, 0)):
        if name in trained:
            lo, hi = trained[name]
            inside = (values >= lo) & (values <= hi)
            known &= inside[None, :] if axis == 1 else inside[:, None]
    return HardBand(xs, ys, np.where(known, p, np.nan), threshold)


def pq_data(design: Design, saved: dict[str, Design], limits: Limits) -> pd.DataFrame:
    """The steady p_in over flow: the design at every envelope temperature ('current'), each
    saved design at the rated temperature; columns design, flow_lpm, fluid_temp_c, p_in_mpa,
    on_stop.

    Parameters
    ----------
    design : Design
        The current design.
    saved : dict of str to Design
        The saved designs by slot.
    limits : Limits
        The spec's numbers: the envelope's temperatures, the rated one.

    Returns
    -------
    pandas.DataFrame
        design ("current" or the slot), flow_lpm, fluid_temp_c, p_in_mpa [MPa], on_stop.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.explorer.predictions import Limits
    >>> from studies.explorer.views import pq_data
    >>> lim = Limits(7.0, 40.0, 1.6, 2.2, 0.2, (2.0, 7.0, 12.0), (40.0,))
    >>> pq = pq_data(Design(), {"A": Design(orifice_diameter_mm=2.0)}, lim)
    >>> sorted(pq["design"].unique()), list(pq.columns)
    (['A', 'current'], ['design', 'flow_lpm', 'fluid_temp_c', 'p_in_mpa', 'on_stop'])
    """
    parts = [pq_curves({"current": design}, limits.env_temps)]
    if saved:
        parts.append(pq_curves(dict(saved), [limits.rated_temp_c]))
    return pd.concat(parts, ignore_index=True)



# ---- tables -----------------------------------------------------------------------------------

STYLE = """<style>
table.explorer {border-collapse: collapse; font-size: 13px; margin: 2px 0 6px 0;}
table.explorer th, table.explorer td {border-bottom: 1px solid #ddd; padding: 3px 8px;
  text-align: left; vertical-align: top;}
table.explorer th {background: #f3f3f3;}
table.explorer td.value {font-weight: 600; font-variant-numeric: tabular-nums;}
table.explorer td.flag {color: #b35900;}
.verdict-PASS {color: #1a7f37; font-weight: 700;}
.verdict-FAIL {color: #c62828; font-weight: 700;}
.stale {color: #777; font-style: italic;}
</style>"""


def _td(text, cls: str = "") -> str:
    c = f' class="{cls}"' if cls else ""
    return f"<td{c}>{escape(str(text))}</td>"


def predictions_html(pred: Predictions) -> str:
    """The live predictions: quantity, value, spread (+- std or 5-95 %), unit, where it comes
    from, and a flag (e.g. above the spec's P(hard) threshold).

    Parameters
    ----------
    pred : Predictions
        The predictions.

    Returns
    -------
    str
        The style, the table (a row per key), whether the design is inside the trained
        space (with a model) and the notes, as escaped HTML.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.explorer.predictions import Limits, predict
    >>> from studies.explorer.views import predictions_html
    >>> lim = Limits(7.0, 40.0, 1.6, 2.2, 0.2, (2.0, 7.0, 12.0), (40.0,))
    >>> '<tr data-key="p_in_rated">' in predictions_html(predict(None, Design(), lim))
    True
    """
    head = ("<tr><th>quantity</th><th>value</th><th>± std / 5-95 %</th><th>unit</th>"
            "<th>from</th><th></th></tr>")
    body = []
    for key, r in pred.rows.iterrows():
        body.append(f'<tr data-key="{escape(str(key))}">' + _td(r["quantity"], "quantity")
                    + _td(r["value_text"], "value") + _td(r["spread_text"], "spread")
                    + _td(r["unit"], "unit") + _td(r["source"], "source")
                    + _td(r["flag"], "flag") + "</tr>")
    notes = "".join(f"<p class='note'>{escape(n)}</p>" for n in pred.notes)
    if not pred.learned:
        domain = ""
    elif pred.in_domain:
        domain = "<p class='domain ok'>inside the trained design space</p>"
    else:
        domain = ("<p class='domain outside' style='color:#b35900'><b>extrapolation:</b> "
                  + escape("; ".join(pred.outside)) + "</p>")
    return (STYLE + f"<table class='explorer predictions'>{head}{''.join(body)}</table>"
            + domain + notes)


def frame_html(df: pd.DataFrame, cls: str, index: bool = True) -> str:
    """A DataFrame of text as an escaped table; each row's data-key is its index.

    Parameters
    ----------
    df : pandas.DataFrame
        The table.
    cls : str
        The table's CSS class (after "explorer").
    index : bool
        Show the index as the first column.

    Returns
    -------
    str
        The HTML table.

    Examples
    --------
    >>> import pandas as pd
    >>> from studies.explorer.views import frame_html
    >>> df = pd.DataFrame({"value": ["1 < 2"]}, index=pd.Index(["a"], name="key"))
    >>> print(frame_html(df, "t"))
    <table class='explorer t'><tr><th>key</th>...<tr data-key="a">...<td>1 &lt; 2</td></tr></table>
    """
    cols = ([str(df.index.name or "")] if index else []) + [str(c) for c in df.columns]
    head = "<tr>" + "".join(f"<th>{escape(c)}</th>" for c in cols) + "</tr>"
    body = []
    for key, row in df.iterrows():
        cells = (_td(key, "key") if index else "") + "".join(_td(v) for v in row.to_numpy())
        body.append(f'<tr data-key="{escape(str(key))}">{cells}</tr>')
    return f"<table class='explorer {cls}'>{head}{''.join(body)}</table>"


def verification_html(v: Verification | None, current: bool, running: bool = False) -> str:
    """The verdict, its failures, the predicted and simulated figures at the design's point
    and the envelope figures; marked when it belongs to an earlier design.

    Parameters
    ----------
    v : Verification or None
        The verification; None: not run yet (or running).
    current : bool
        Whether it is of the current design (False: marked stale).
    running : bool
        Whether a verification is running (with `v` None).

    Returns
    -------
    str
        The HTML.

    Examples
    --------
    >>> from studies.explorer.views import verification_html
    >>> "running the physics" in verification_html(None, True, running=True)
    True
    """
    if v is None:
        text = ("running the physics over the envelope..." if running else
                "not verified yet: press the button to run the physics over the envelope")
        return STYLE + f"<p class='verify-status'>{escape(text)}</p>"
    stale = "" if current else ("<p class='stale'>for an earlier design (the design has "
                                "changed since): press verify again</p>")
    failures = "".join(f"<li>{escape(f)}</li>" for f in v.failures)
    head = (f"<p class='verdict'>verdict: <span class='verdict-{escape(v.verdict)}'>"
            f"{escape(v.verdict)}</span> over {v.points} envelope points "
            f"({v.seconds:.1f} s)</p>")
    point = frame_html(v.point.set_index("quantity"), "verify-point")
    env = frame_html(v.envelope.set_index("figure"), "verify-envelope")
    return (STYLE + stale + head + (f"<ul class='failures'>{failures}</ul>" if failures else "")
            + "<p>at the design's own operating point:</p>" + point
            + "<p>over the envelope:</p>" + env)


def comparison_html(df: pd.DataFrame) -> str:
    """The saved designs side by side (`Explorer.comparison`) as HTML.

    Parameters
    ----------
    df : pandas.DataFrame
        The comparison: a column per slot; empty when nothing is saved.

    Returns
    -------
    str
        The HTML table, or a sentence saying there are no saved designs.

    Examples
    --------
    >>> import pandas as pd
    >>> from studies.explorer.views import comparison_html
    >>> "no saved designs" in comparison_html(pd.DataFrame())
    True
    """
    if df.empty:
        return STYLE + "<p class='compare-status'>no saved designs: save the current one as A, " \
                       "B or C</p>"
    return STYLE + frame_html(df, "comparison")


__all__ = ["MAP_SOURCES", "HARD_GRID", "MapData", "HardBand", "axis_range", "map_key",
           "margin_map", "hard_band", "pq_data", "STYLE", "predictions_html", "frame_html",
           "verification_html", "comparison_html"]
