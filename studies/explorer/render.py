"""How the page draws the view-model's data: the Bokeh figures, each built once and updated
in place (only the data sources change, so a page update is a few kilobytes: the stability
map, the predicted 1/3-octave spectrum with 5-95 % bars, the pressure-flow characteristic),
the tabs that hold them (`FigureTabs`: each built when first shown), and the Panel control of
each design parameter (`ParamControl`)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
import panel as pn
from bokeh.models import (
    ColorBar,
    ColumnDataSource,
    HoverTool,
    Legend,
    LegendItem,
    LinearColorMapper,
    Range1d,
)
from bokeh.palettes import Category10, RdBu11, interp_palette
from bokeh.plotting import figure

from studies.explorer.predictions import Limits, Predictions
from studies.explorer.views import HardBand, MapData

SLOT_COLORS = {"A": Category10[10][1], "B": Category10[10][2], "C": Category10[10][4]}
TEMP_COLORS = Category10[10][:3] + Category10[10][5:]
HARD_COLOR = "#ff8c00"
MARGIN_PALETTE = interp_palette(tuple(reversed(RdBu11)), 255)  # red: unstable, blue: stable


def _image(xs: np.ndarray, ys: np.ndarray, z: np.ndarray) -> dict:
    """An image glyph's data: z over cell-centred xs (columns) and ys (rows)."""
    dx = (xs[-1] - xs[0]) / max(len(xs) - 1, 1)
    dy = (ys[-1] - ys[0]) / max(len(ys) - 1, 1)
    return {"image": [z], "x": [xs[0] - dx / 2], "y": [ys[0] - dy / 2],
            "dw": [xs[-1] - xs[0] + dx], "dh": [ys[-1] - ys[0] + dy]}


def _cells(xs: np.ndarray, ys: np.ndarray, mask: np.ndarray) -> dict:
    """The grid cells (quads) where mask (rows: ys, columns: xs) is True."""
    dx = (xs[-1] - xs[0]) / max(len(xs) - 1, 1)
    dy = (ys[-1] - ys[0]) / max(len(ys) - 1, 1)
    j, i = np.nonzero(mask)
    return {"left": xs[i] - dx / 2, "right": xs[i] + dx / 2, "bottom": ys[j] - dy / 2,
            "top": ys[j] + dy / 2}


TRANSPARENT = (0, 0, 0, 0.0)
EMPTY_IMAGE = {"image": [], "x": [], "y": [], "dw": [], "dh": []}
EMPTY_CELLS = {"left": [], "right": [], "bottom": [], "top": []}


class MapFigure:
    """The margin (exact ROM or surrogate) over two parameters (red: unstable, blue: stable,
    grey: on a stop), the margin = 0 boundary, the P(hard) band in orange, the current design
    (x) and the saved ones (A, B, C).

    Parameters
    ----------
    width, height : int
        The figure's size [px].

    Examples
    --------
    >>> from rom import Design
    >>> from studies.explorer.render import MapFigure
    >>> from studies.explorer.views import margin_map
    >>> fig = MapFigure()
    >>> m = margin_map(Design(), "orifice_diameter_mm", "spool_mass_g",
    ...                ranges={"orifice_diameter_mm": (1.0, 3.0), "spool_mass_g": (4.0, 12.0)},
    ...                grid=5)
    >>> fig.update(m)
    >>> fig.figure.xaxis.axis_label, fig.figure.title.text
    ('orifice_diameter_mm', 'stability margin (exact ROM)')
    """

    def __init__(self, width: int = 560, height: int = 460):
        self.mapper = LinearColorMapper(palette=MARGIN_PALETTE, low=-0.3, high=0.3,
                                        nan_color=TRANSPARENT)
        f = figure(width=width, height=height, x_range=Range1d(0, 1), y_range=Range1d(0, 1),
                   tools="pan,wheel_zoom,box_zoom,reset,save", toolbar_location="below",
                   title="stability margin (exact ROM)")
        self.margin = ColumnDataSource(dict(EMPTY_IMAGE))
        self.stop = ColumnDataSource(dict(EMPTY_CELLS))
        self.hard = ColumnDataSource(dict(EMPTY_CELLS))
        self.boundary = ColumnDataSource({"x": [], "y": []})
        self.point = ColumnDataSource({"x": [], "y": []})
        self.saved = ColumnDataSource({"x": [], "y": [], "slot": [], "color": []})
        img = f.image("image", "x", "y", "dw", "dh", source=self.margin,
                      color_mapper=self.mapper)
        stop = f.quad("left", "right", "top", "bottom", source=self.stop, fill_color="#bdbdbd",
                      line_alpha=0)
        hard = f.quad("left", "right", "top", "bottom", source=self.hard, fill_alpha=0,
                      line_alpha=0, hatch_pattern="/", hatch_color=HARD_COLOR,
                      hatch_alpha=0.8, hatch_scale=12, hatch_weight=1.2)
        edge = f.scatter("x", "y", source=self.boundary, size=3, color="black")
        me = f.scatter("x", "y", source=self.point, marker="x", size=18, line_width=3,
                       color="black")
        f.text("x", "y", text="slot", source=self.saved, text_color="color",
               text_font_style="bold", text_align="center", text_baseline="middle")
        f.add_tools(HoverTool(renderers=[img], tooltips=[("margin", "@image{0.000}")]))
        f.add_layout(ColorBar(color_mapper=self.mapper, title="margin", width=10), "right")
        self.hard_item = LegendItem(label="P(hard) band", renderers=[hard])
        f.add_layout(Legend(items=[LegendItem(label="margin = 0", renderers=[edge]),
                                   LegendItem(label="on a stop", renderers=[stop]),
                                   self.hard_item,
                                   LegendItem(label="this design", renderers=[me])],
                            orientation="horizontal", label_text_font_size="8pt",
                            spacing=8, padding=2, margin=2), "below")
        self.figure = f

    def update(self, data: MapData, band: HardBand | None = None) -> None:
        """A new map (new axes or base design): the images, boundary, ranges and labels.

        Parameters
        ----------
        data : MapData
            The map.
        band : HardBand, optional
            Its P(hard) band; None: still being computed.
        """
        f = self.figure
        finite = np.abs(data.margin[np.isfinite(data.margin)])
        lim = float(np.percentile(finite, 95)) if finite.size else 0.3  # a few extremes aside
        self.mapper.update(low=-max(lim, 1e-3), high=max(lim, 1e-3))
        self.margin.data = _image(data.xs, data.ys, data.margin)
        self.stop.data = _cells(data.xs, data.ys, data.on_stop)
        self.boundary.data = {"x": data.boundary["x_boundary"].to_numpy(float),
                              "y": data.boundary["y"].to_numpy(float)}
        img = self.margin.data
        f.x_range.update(start=img["x"][0], end=img["x"][0] + img["dw"][0])
        f.y_range.update(start=img["y"][0], end=img["y"][0] + img["dh"][0])
        f.xaxis.axis_label, f.yaxis.axis_label = data.x, data.y
        f.title.text = data.title
        self.update_band(band)

    def update_band(self, band: HardBand | None) -> None:
        """The P(hard) band (None: still being computed).

        Parameters
        ----------
        band : HardBand or None
            The band; one without P(hard) shows "none" in the legend.
        """
        if band is None or band.hard is None:
            self.hard.data = dict(EMPTY_CELLS)
            self.hard_item.label = {"value": "P(hard) band: " + ("computing" if band is None
                                                                 else "none")}
            return
        self.hard.data = _cells(band.xs, band.ys, band.hard)
        self.hard_item.label = {"value": f"P(hard) > {band.threshold:g} (surrogate)"}

    def mark(self, x: float, y: float, saved: dict[str, tuple[float, float]]) -> None:
        """The current design's marker and the saved designs' letters.

        Parameters
        ----------
        x, y : float
            The current design's values of the map's parameters.
        saved : dict of str to (float, float)
            {slot: (x, y)} of the saved designs.
        """
        self.point.data = {"x": [x], "y": [y]}
        slots = sorted(saved)
        self.saved.data = {"x": [saved[s][0] for s in slots], "y": [saved[s][1] for s in slots],
                           "slot": slots, "color": [SLOT_COLORS.get(s, "black") for s in slots]}


class SpectrumFigure:
    """The predicted 1/3-octave spectrum (mean, 5-95 % bars) of the current design, the saved
    designs' means, and the simulated bands once the design is verified.

    Parameters
    ----------
    width, height : int
        The figure's size [px].

    Examples
    --------
    >>> from studies.explorer.render import SpectrumFigure
    >>> fig = SpectrumFigure()
    >>> fig.update(None, {})
    >>> fig.figure.title.text
    'no predicted spectrum (the model has no spectrum model)'
    """

    def __init__(self, width: int = 560, height: int = 330):
        f = figure(width=width, height=height, x_axis_type="log", x_range=Range1d(20, 12500),
                   y_range=Range1d(-25, 130), tools="pan,wheel_zoom,reset,save",
                   title="predicted 1/3-octave spectrum of p3 (5-95 % bars)",
                   toolbar_location="below",
                   x_axis_label="band centre [Hz]", y_axis_label="level [dB(A)]")
        f.varea(x=[178, 891], y1=[-30, -30], y2=[160, 160], fill_color="#eeeeee",
                level="underlay")
        self.current = ColumnDataSource({"f": [], "mean": [], "p05": [], "p95": []})
        self.sim = ColumnDataSource({"f": [], "level": []})
        self.slots = {s: ColumnDataSource({"f": [], "mean": []}) for s in SLOT_COLORS}
        bars = f.segment("f", "p05", "f", "p95", source=self.current, line_width=6,
                         color=Category10[10][0], alpha=0.35)
        line = f.line("f", "mean", source=self.current, color=Category10[10][0], line_width=2)
        f.scatter("f", "mean", source=self.current, color=Category10[10][0], size=5)
        sim = f.line("f", "level", source=self.sim, color="black", line_dash="dashed",
                     line_width=2)
        self.slot_renderers = {s: f.line("f", "mean", source=src, color=SLOT_COLORS[s],
                                         line_width=2, line_dash="dotdash")
                               for s, src in self.slots.items()}
        self.base_items = [LegendItem(label="this design", renderers=[line]),
                           LegendItem(label="5-95 %", renderers=[bars])]
        self.sim_item = LegendItem(label="simulated (verify)", renderers=[sim])
        self.legend = Legend(items=list(self.base_items), location="top_right",
                             label_text_font_size="8pt", background_fill_alpha=0.7)
        f.add_layout(self.legend, "center")
        self.figure = f

    def update(self, pred: Predictions | None, saved: dict[str, Predictions],
               simulated: pd.DataFrame | None = None) -> None:
        """Draw the current design's predicted spectrum, the saved ones' and the simulated.

        Parameters
        ----------
        pred : Predictions or None
            The current design's predictions (its `spectrum`; None: none).
        saved : dict of str to Predictions
            The saved designs' predictions by slot.
        simulated : pandas.DataFrame, optional
            The simulated bands (freq_hz, level_db) of a verification.
        """
        s = pred.spectrum if pred is not None else None
        self.current.data = ({"f": [], "mean": [], "p05": [], "p95": []} if s is None else
                             {"f": s["freq_hz"].to_numpy(), "mean": s["mean"].to_numpy(),
                              "p05": s["p05"].to_numpy(), "p95": s["p95"].to_numpy()})
        items = list(self.base_items)
        for slot, src in self.slots.items():
            sp = saved[slot].spectrum if slot in saved else None
            src.data = ({"f": [], "mean": []} if sp is None else
                        {"f": sp["freq_hz"].to_numpy(), "mean": sp["mean"].to_numpy()})
            if sp is not None:
                items.append(LegendItem(label=f"saved {slot}",
                                        renderers=[self.slot_renderers[slot]]))
        self.sim.data = ({"f": [], "level": []} if simulated is None else
                         {"f": simulated["freq_hz"].to_numpy(),
                          "level": simulated["level_db"].to_numpy()})
        if simulated is not None:
            items.append(self.sim_item)
        self.legend.items = items
        self.figure.title.text = ("predicted 1/3-octave spectrum of p3 (5-95 % bars)"
                                  if s is not None else "no predicted spectrum (the model has "
                                  "no spectrum model)")


class PQFigure:
    """p_in over flow from the exact equilibrium, a line per envelope temperature for the
    current design, the saved designs at the rated temperature, the regulation band of the
    spec over the envelope's flows, crosses where the spool is on its stop.

    Parameters
    ----------
    limits : Limits
        The spec's numbers: the band, the envelope's flows and temperatures, the rated point.
    width, height : int
        The figure's size [px].

    Examples
    --------
    >>> from rom import Design
    >>> from studies.explorer.predictions import Limits
    >>> from studies.explorer.render import PQFigure
    >>> from studies.explorer.views import pq_data
    >>> lim = Limits(7.0, 40.0, 1.6, 2.2, 0.2, (2.0, 7.0, 12.0), (40.0,))
    >>> fig = PQFigure(lim)
    >>> fig.update(pq_data(Design(), {}, lim), rated_p_in=1.9)
    >>> fig.rated.data
    {'q': [7.0], 'p': [1.9]}
    """

    def __init__(self, limits: Limits, width: int = 560, height: int = 430):
        f = figure(width=width, height=height, tools="pan,wheel_zoom,reset,save",
                   toolbar_location="below", x_axis_label="flow [L/min]",
                   y_axis_label="steady inlet pressure p_in [MPa]",
                   title="pressure-flow characteristic (exact equilibrium)")
        band = f.quad(left=[min(limits.env_flows)], right=[max(limits.env_flows)],
                      bottom=[limits.p_in_lo_mpa], top=[limits.p_in_hi_mpa], color="#2ca02c",
                      alpha=0.15, level="underlay")
        self.temps = list(limits.env_temps)
        self.lines = {t: ColumnDataSource({"q": [], "p": []}) for t in self.temps}
        self.stops = ColumnDataSource({"q": [], "p": []})
        self.slots = {s: ColumnDataSource({"q": [], "p": []}) for s in SLOT_COLORS}
        self.rated = ColumnDataSource({"q": [], "p": []})
        items = [LegendItem(label=f"regulation band {limits.p_in_lo_mpa:.2f}-"
                            f"{limits.p_in_hi_mpa:.2f} MPa", renderers=[band])]
        for j, t in enumerate(self.temps):
            r = f.line("q", "p", source=self.lines[t], color=TEMP_COLORS[j % len(TEMP_COLORS)],
                       line_width=2)
            items.append(LegendItem(label=f"{t:g} degC", renderers=[r]))
        stop = f.scatter("q", "p", source=self.stops, marker="x", size=8, color="black")
        rated = f.scatter("q", "p", source=self.rated, marker="circle", size=9,
                          fill_color="white", line_color="black", line_width=2)
        self.slot_renderers = {s: f.line("q", "p", source=src, color=SLOT_COLORS[s],
                                         line_dash="dotdash", line_width=2)
                               for s, src in self.slots.items()}
        self.base_items = items + [LegendItem(label="on the stroke limit", renderers=[stop]),
                                   LegendItem(label="rated point", renderers=[rated])]
        self.legend = Legend(items=list(self.base_items), location="top_left",
                             label_text_font_size="8pt", background_fill_alpha=0.7)
        f.add_layout(self.legend, "center")
        self.limits = limits
        self.figure = f

    def update(self, curves: pd.DataFrame, rated_p_in: float | None = None) -> None:
        """Draw the curves: the current design's per temperature, its on-stop points, the
        saved designs'.

        Parameters
        ----------
        curves : pandas.DataFrame
            design, flow_lpm, fluid_temp_c, p_in_mpa, on_stop (`views.pq_data`).
        rated_p_in : float, optional
            The inlet pressure at the rated point [MPa]; None or NaN: no marker.
        """
        cur = curves[curves["design"] == "current"]
        for t, src in self.lines.items():
            g = cur[cur["fluid_temp_c"] == t]
            src.data = {"q": g["flow_lpm"].to_numpy(float), "p": g["p_in_mpa"].to_numpy(float)}
        stop = cur[cur["on_stop"].astype(bool)]
        self.stops.data = {"q": stop["flow_lpm"].to_numpy(float),
                           "p": stop["p_in_mpa"].to_numpy(float)}
        items = list(self.base_items)
        for slot, src in self.slots.items():
            g = curves[curves["design"] == slot]
            src.data = {"q": g["flow_lpm"].to_numpy(float), "p": g["p_in_mpa"].to_numpy(float)}
            if len(g):
                items.append(LegendItem(label=f"saved {slot} at {self.limits.rated_temp_c:g} "
                                        "degC", renderers=[self.slot_renderers[slot]]))
        self.legend.items = items
        self.rated.data = ({"q": [], "p": []} if rated_p_in is None or
                           not np.isfinite(rated_p_in) else
                           {"q": [self.limits.rated_flow_lpm], "p": [rated_p_in]})


FIGURE_TABS = {"map": "stability map", "spectrum": "spectrum", "pq": "p-Q characteristic"}


class FigureTabs:
    """The page's three figures in tabs, each built the first time its tab is shown: a page
    holds one figure's objects, not three, so a new session costs the server less.
    `map_parts` are the map's controls (above it) and its note (below); `on_open(key)` draws
    the current data into a figure just built; `guard(fn, *args)` runs a tab change.

    Parameters
    ----------
    limits : Limits
        The spec's numbers for the p-Q figure.
    map_parts : list
        The map tab's Panel objects: its controls, then its note (last).
    on_open : callable
        ``on_open(key)`` with key ``"map"``, ``"spectrum"`` or ``"pq"``, after a figure is
        built.
    guard : callable
        ``guard(fn, *args)``: runs the tab change (the page's error handling).

    Examples
    --------
    >>> from studies.explorer.render import FigureTabs
    >>> tabs = FigureTabs(limits, [], page.on_open, page.guard)  # doctest: +SKIP
    """

    def __init__(self, limits: Limits, map_parts: list, on_open, guard):
        self.limits, self.map_parts, self.on_open = limits, map_parts, on_open
        self.map: MapFigure | None = None
        self.spectrum: SpectrumFigure | None = None
        self.pq: PQFigure | None = None
        self.boxes = [pn.Column(css_classes=[f"tab-{key}"]) for key in FIGURE_TABS]
        self.tabs = pn.Tabs(*zip(FIGURE_TABS.values(), self.boxes), css_classes=["figures"])
        self.tabs.param.watch(lambda event: guard(self.open, event.new), "active")

    def open(self, index: int | None = None) -> None:
        """Build the figure of tab `index` (default: the active one) if it is not yet.

        Parameters
        ----------
        index : int, optional
            The tab: 0 the map, 1 the spectrum, 2 the p-Q characteristic.
        """
        index = self.tabs.active if index is None else index
        key, box = list(FIGURE_TABS)[index], self.boxes[index]
        if box.objects:
            return
        if key == "map":
            self.map = MapFigure()
            *controls, note = self.map_parts
            box.objects = [pn.Row(*controls), pn.pane.Bokeh(self.map.figure), note]
        elif key == "spectrum":
            self.spectrum = SpectrumFigure()
            box.objects = [pn.pane.Bokeh(self.spectrum.figure)]
        else:
            self.pq = PQFigure(self.limits)
            box.objects = [pn.pane.Bokeh(self.pq.figure)]
        self.on_open(key)


FLAG_STYLE = {"background": "#fff3e0", "border-left": "3px solid #ff8c00"}


class ParamControl:
    """One design parameter on the page: a slider over its trained range and a box beside it
    that takes any value (beyond the slider: flagged as extrapolated); a box alone for a
    parameter held fixed in training, a choice for an option. `on_change(name, value)`.

    Parameters
    ----------
    name : str
        The design field.
    value : float, int or str
        Its current value.
    on_change : callable
        ``on_change(name, value)`` when the user changes it.
    spec : ParamSpec, optional
        The field's range and step (a numeric field).
    choices : sequence of str, optional
        The allowed values of an option field (a select instead of a slider).

    Examples
    --------
    >>> from studies.explorer.params import parameter_specs
    >>> from studies.explorer.render import ParamControl
    >>> spec = parameter_specs({"orifice_diameter_mm": (1.0, 3.0)})[0]
    >>> changes = []
    >>> c = ParamControl("orifice_diameter_mm", 1.8, lambda n, v: changes.append(v), spec)
    >>> c.box.value = 3.5
    >>> changes, c.slider.value
    ([3.5], 1.8)
    >>> c.show(3.5)
    >>> c.slider.value, changes
    (3.0, [3.5])
    """

    def __init__(self, name: str, value, on_change, spec=None, choices=None):
        self.name, self.spec, self.on_change = name, spec, on_change
        self._syncing = False
        self.slider: Any = None
        self.box: Any = None
        css = ["param", f"param-{name}"]  # on each widget: no Row around them (a model less)
        if choices is not None:
            self.box = pn.widgets.Select(label=name, options=list(choices), value=value,
                                         width=320, css_classes=css)
        elif spec.lo < spec.hi:
            kind = pn.widgets.IntSlider if spec.integer else pn.widgets.FloatSlider
            step = 1 if spec.integer else spec.step
            self.slider = kind(label=name, start=spec.lo, end=spec.hi, step=step,
                               value=self._clip(value), show_value=False, width=215,
                               margin=(2, 5), css_classes=css)
            self.slider.param.watch(self._changed, "value")
            box = pn.widgets.IntInput if spec.integer else pn.widgets.FloatInput
            self.box = box(value=value, step=step, width=95, margin=(12, 5, 2, 5),
                           css_classes=css)
        else:
            box = pn.widgets.IntInput if spec.integer else pn.widgets.FloatInput
            self.box = box(label=name, value=value, width=320, css_classes=css,
                           step=int(spec.step) if spec.integer else spec.step)
        self.box.param.watch(self._changed, "value")
        # the page lays these out: a slider and its box side by side in a two-column grid
        self.parts = [w for w in (self.slider, self.box) if w is not None]

    def _clip(self, value):
        return min(max(value, self.spec.lo), self.spec.hi)

    def _changed(self, event) -> None:
        if not self._syncing and event.new is not None:
            self.on_change(self.name, event.new)

    def show(self, value) -> None:
        """Show `value` without calling back (the slider at its nearest end beyond its range).

        Parameters
        ----------
        value : float, int or str
            The value.
        """
        self._syncing = True
        try:
            self.box.value = value
            if self.slider is not None:
                self.slider.value = self._clip(value)
        finally:
            self._syncing = False

    def flag(self, outside: bool) -> None:
        """Mark the control as extrapolated (its label and colour), or clear the mark.

        Parameters
        ----------
        outside : bool
            Whether the value lies outside what the model was trained on.
        """
        label = f"{self.name} (extrapolated)" if outside else self.name
        first = self.slider if self.slider is not None else self.box
        if first.label != label:
            first.label = label
            for w in self.parts:
                w.styles = FLAG_STYLE if outside else {}


__all__ = ["SLOT_COLORS", "TEMP_COLORS", "HARD_COLOR", "MARGIN_PALETTE", "TRANSPARENT",
           "EMPTY_IMAGE", "EMPTY_CELLS", "MapFigure", "SpectrumFigure", "PQFigure", "FIGURE_TABS",
           "FigureTabs", "FLAG_STYLE", "ParamControl"]
