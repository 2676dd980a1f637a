"""The browser layer of the explorer (Panel): widgets bound to an `Explorer` view-model, its
tables and figures on the page, and the work that takes longer than a slider's step (the
stability map, the physics) on background threads so the page stays responsive. Nothing
here computes: each callback hands the input to the view-model and shows what comes back;
an error becomes a message on the page."""

from __future__ import annotations

import io
import logging
import time
from concurrent.futures import ThreadPoolExecutor
from functools import partial

import panel as pn

from rom.errors import WorkbenchError
from studies.explorer.explorer import SLOTS, Explorer
from studies.explorer.params import ExplorerError, option_choices
from studies.explorer.render import FigureTabs, ParamControl
from studies.explorer.views import (
    MAP_SOURCES,
    comparison_html,
    predictions_html,
    verification_html,
)

log = logging.getLogger(__name__)
MAPS = ThreadPoolExecutor(1, thread_name_prefix="explorer-map")
PHYSICS = ThreadPoolExecutor(1, thread_name_prefix="explorer-physics")
MAP_DELAY_S = 0.15  # a new map waits this long for the slider to settle
BAND_DELAY_S = 0.4  # and the P(hard) band (seconds of surrogate work) this long after it


def _reraise(exc: BaseException):
    raise exc  # on the page's thread, where _guard turns it into the page's message


class ExplorerPage:
    """One browser tab: `layout` is what Panel serves.

    Parameters
    ----------
    vm : Explorer
        The tab's view-model: the page shows its state and sends it every action.

    Examples
    --------
    >>> from studies.explorer.app import ExplorerPage
    >>> from studies.explorer.explorer import Explorer
    >>> ExplorerPage(Explorer(None)).layout  # doctest: +SKIP
    """

    def __init__(self, vm: Explorer):
        self.vm = vm
        self._doc = pn.state.curdoc
        self._syncing = False
        self._map_gen = 0
        self._verifying = False
        self._figures_pending = False
        self._last_verification = None
        self.alert = pn.pane.Alert("", alert_type="danger", visible=False,
                                   css_classes=["message"], sizing_mode="stretch_width")
        self.model_input = pn.widgets.TextInput(label="model", width=200, css_classes=["model"],
                                                value=vm.wb.name if vm.wb else (
                                                    "default" if vm.valve == "poppet"
                                                    else vm.valve))
        self.model_button = pn.widgets.Button(label="load model", width=100, align="end")
        self.model_button.on_click(self._on_model)
        self.model_status = pn.pane.Markdown("", css_classes=["model-status"], margin=(0, 10))
        self.starts = pn.FlexBox(css_classes=["starts"])
        self.upload = pn.widgets.FileInput(accept=".toml", css_classes=["upload"], width=300)
        self.upload.param.watch(self._on_upload, "value")
        self.download = pn.widgets.FileDownload(callback=self._design_file, filename="design.toml",
                                                label="download design.toml", width=300,
                                                css_classes=["download"])
        self.widgets: dict = {}
        self.sliders = pn.GridBox(ncols=2, css_classes=["sliders"])
        self.fixed = pn.Card(title="held fixed in training (a change extrapolates)",
                             collapsed=True, width=330)
        self._fixed_boxes: list = []  # on the page once the card is opened (fewer models)
        self.fixed.param.watch(self._on_fixed_card, "collapsed")
        self.x_select = pn.widgets.Select(label="map x", width=200, css_classes=["map-x"])
        self.y_select = pn.widgets.Select(label="map y", width=200, css_classes=["map-y"])
        self.x_select.param.watch(self._on_axes, "value")
        self.y_select.param.watch(self._on_axes, "value")
        self.source_select = pn.widgets.Select(
            label="map from", width=150, css_classes=["map-source"], value="rom",
            options={title: key for key, (title, _) in MAP_SOURCES.items()})
        self.source_select.param.watch(self._on_source, "value")
        self._map_shown: tuple | None = None  # the latest map (data, band, pending)
        self.map_note = pn.pane.Markdown("", css_classes=["map-note"], width=560)
        self.figures = FigureTabs(vm.limits, [self.x_select, self.y_select,
                                              self.source_select, self.map_note],
                                  self._figure_opened, self._guard)
        self.pred_pane = pn.pane.HTML("", css_classes=["predictions"], width=620)
        self.verify_button = pn.widgets.Button(label="verify with physics", color="primary",
                                               css_classes=["verify"], width=200)
        self.verify_button.on_click(self._on_verify)
        self.verify_pane = pn.pane.HTML(verification_html(None, True), width=620,
                                        css_classes=["verification"])
        self.save_buttons = [pn.widgets.Button(label=f"save as {s}", width=100,
                                               css_classes=[f"save-{s}"]) for s in SLOTS]
        for slot, b in zip(SLOTS, self.save_buttons):
            b.on_click(partial(self._on_save, slot))
        self.compare_pane = pn.pane.HTML(comparison_html(vm.comparison()), width=1150,
                                         css_classes=["comparison"])
        self._build_model_widgets()
        self.layout = self._layout()
        if vm.model_error:
            self._message(vm.model_error, "warning")
        self._guard(self._refresh)
        # served: the page's first document holds the numbers; its map comes once the
        # browser has shown them (a new session then costs the server a third of the page)
        if self._doc is not None and self._doc.session_context is not None:
            pn.state.onload(self._first_shown)
        else:
            self._first_shown()

    def _first_shown(self) -> None:
        self._guard(self.figures.open)
        self._schedule_map()

    # ---- layout ----------------------------------------------------------------------------
    def _layout(self):
        sidebar = pn.Column(
            pn.pane.Markdown(f"## {self.vm.valve.capitalize()} design explorer",
                             margin=(0, 10)),
            pn.Row(self.model_input, self.model_button), self.model_status,
            pn.pane.Markdown("**Start from**", margin=(0, 10)), self.starts,
            pn.pane.Markdown("**Design file**", margin=(0, 10)), self.upload, self.download,
            pn.pane.Markdown("**Design** (sliders over the trained range; type a value to go "
                             "beyond)", margin=(0, 10)),
            self.sliders, self.fixed, width=360, css_classes=["sidebar"])
        main = pn.Column(
            self.alert,
            pn.pane.Markdown("### Predictions", margin=(0, 10)), self.pred_pane,
            self.figures.tabs,
            pn.pane.Markdown("### Verify with physics", margin=(0, 10)),
            pn.Row(self.verify_button, pn.pane.Markdown(
                "the full model at every envelope point against the spec (a few seconds, in "
                "the background)", margin=(8, 10))),
            self.verify_pane,
            pn.pane.Markdown("### Saved designs", margin=(0, 10)),
            pn.Row(*self.save_buttons), self.compare_pane)
        return pn.Row(sidebar, main, css_classes=["explorer"])

    def _build_model_widgets(self) -> None:
        """A control per design parameter, the map's axis choices and the starting points
        (again after a model change)."""
        self._syncing = True
        try:
            design = self.vm.design
            self.widgets = {s.name: ParamControl(s.name, getattr(design, s.name),
                                                 self._on_param, spec=s)
                            for s in self.vm.specs}
            for name, allowed in option_choices(self.vm.valve).items():
                self.widgets[name] = ParamControl(name, getattr(design, name), self._on_param,
                                                  choices=allowed)
            sliders = [w for c in self.widgets.values() if c.slider is not None
                       for w in c.parts]
            boxes = [c.box for c in self.widgets.values() if c.slider is None]
            self.sliders.objects = sliders
            self._fixed_boxes = boxes
            self.fixed.objects = [] if self.fixed.collapsed else boxes
            self.x_select.options = self.vm.axis_choices
            self.y_select.options = self.vm.axis_choices
            self.x_select.value, self.y_select.value = self.vm.x, self.vm.y
            buttons = []
            for label in self.vm.starting_points():
                b = pn.widgets.Button(label=label, color="light", margin=(2, 4),
                                      css_classes=["start"])
                b.on_click(partial(self._on_start, label))
                buttons.append(b)
            self.starts.objects = buttons
            self.model_status.object = f"model: {self.vm.model_label}"
        finally:
            self._syncing = False

    def _on_fixed_card(self, event) -> None:
        if not event.new and not self.fixed.objects:
            self.fixed.objects = self._fixed_boxes

    def _figure_opened(self, key: str) -> None:
        if key != "map":
            self._refresh_figures()
        elif self._map_shown is not None:
            self._show_map(self._map_gen, *self._map_shown)  # the figure, its note, the marks
        else:
            self._mark()

    # ---- plumbing --------------------------------------------------------------------------
    def _message(self, text: str, kind: str = "danger") -> None:
        self.alert.alert_type = kind
        self.alert.object = text
        self.alert.visible = bool(text)

    def _guard(self, fn, *args) -> bool:
        """Run a step; an input error (or any other) becomes the page's message."""
        try:
            fn(*args)
            return True
        except (ExplorerError, WorkbenchError, ValueError) as exc:
            self._message(str(exc))
        except Exception as exc:  # a bug: say so on the page, the traceback goes to the log
            log.exception("explorer: unexpected error")
            self._message(f"internal error ({type(exc).__name__}: {exc}); the log has the "
                          "details")
        return False

    def _post(self, fn, *args) -> None:
        """Run fn on the page's own thread (from a background worker)."""
        doc = self._doc
        if doc is None or doc.session_context is None:
            self._guard(fn, *args)
            return
        from panel.io.state import set_curdoc

        def run():
            with set_curdoc(doc):
                self._guard(fn, *args)
        doc.add_next_tick_callback(run)

    # ---- refreshing ------------------------------------------------------------------------
    def _refresh(self) -> None:
        """The predictions first (what the user of a slider waits for: they leave with this
        callback), the figures on the next tick (tens of ms), the map on its worker."""
        pred = self.vm.predictions()
        self.pred_pane.object = predictions_html(pred)
        self._flag(pred)
        if not self._figures_pending:
            self._figures_pending = True
            self._post(self._refresh_figures)

    def _refresh_figures(self) -> None:
        self._figures_pending = False
        vm = self.vm
        pred = vm.predictions()
        saved = {s: v.predictions for s, v in vm.saved.items()}
        verified = vm.verification()
        with pn.io.hold():
            if self.figures.spectrum is not None:
                self.figures.spectrum.update(pred, saved, verified.spectrum if verified else None)
            if self.figures.pq is not None:
                rated = pred.value("p_in_rated") if "p_in_rated" in pred.rows.index else None
                self.figures.pq.update(vm.pq(), rated)
            self._mark()
            self._show_verification()

    def _mark(self) -> None:
        vm = self.vm
        if self.figures.map is None:
            return
        saved = {s: (getattr(v.design, vm.x), getattr(v.design, vm.y))
                 for s, v in vm.saved.items()}
        self.figures.map.mark(getattr(vm.design, vm.x), getattr(vm.design, vm.y), saved)

    def _flag(self, pred) -> None:
        outside = {s.split(" ", 1)[0] for s in pred.outside}
        for name, control in self.widgets.items():
            control.flag(name in outside)

    def _show_verification(self) -> None:
        v = self.vm.verification() or self._last_verification
        current = v is not None and v.design == self.vm.design
        self.verify_pane.object = verification_html(v, current, self._verifying)

    def _schedule_map(self) -> None:
        """Recompute the map on the map worker (the newest request wins)."""
        self._map_gen += 1
        gen, design, x, y = self._map_gen, self.vm.design, self.vm.x, self.vm.y
        cached = self.vm.map_cached(design, x, y)
        if not all(cached):
            self.map_note.object = "computing the map..."

        def job():  # a slider still moving makes the waits below skip the stale maps
            if not cached[0]:
                time.sleep(MAP_DELAY_S)
            if gen != self._map_gen:
                return
            data = self.vm.margin_map(design, x, y)
            if not cached[1]:
                self._post(self._show_map, gen, data, None, True)
                time.sleep(BAND_DELAY_S)
            if gen != self._map_gen:
                return
            band = self.vm.hard_band(design, x, y)
            self._post(self._show_map, gen, data, band, False)

        future = MAPS.submit(job)
        future.add_done_callback(partial(self._map_failed, gen))

    def _map_failed(self, gen, future) -> None:
        exc = future.exception()
        if exc is not None and gen == self._map_gen:
            self._post(_reraise, exc)

    def _show_map(self, gen, data, band, pending) -> None:
        if gen != self._map_gen:
            return
        self._map_shown = (data, band, pending)
        if self.figures.map is None:
            return
        with pn.io.hold():
            self.figures.map.update(data, band)
            self._mark()
            note = (f"x: {data.x}, y: {data.y}; {data.stable_fraction:.0%} of the off-stop "
                    f"points linearly stable ({MAP_SOURCES[data.source][0]}, {len(data.xs)} "
                    f"x {len(data.ys)} points)")
            if pending:
                note += "; the P(hard) band follows"
            elif band is not None and band.note:
                note += f"; {band.note}"
            self.map_note.object = note

    # ---- callbacks -------------------------------------------------------------------------
    def _after_design_change(self) -> None:
        self._message("")
        self._refresh()
        self._schedule_map()

    def _on_param(self, name, value) -> None:
        if self._syncing:
            return
        try:
            self.vm.set_value(name, value)
        except ExplorerError as exc:
            self._message(str(exc))
            return
        finally:  # the slider and its box show what the design holds
            self.widgets[name].show(getattr(self.vm.design, name))
        self._guard(self._after_design_change)

    def _sync_all(self) -> None:
        for name, control in self.widgets.items():
            control.show(getattr(self.vm.design, name))

    def _on_start(self, label, event=None) -> None:
        if self._guard(self.vm.start_from, label):
            self._guard(self._sync_all)
            self._guard(self._after_design_change)

    def _on_upload(self, event) -> None:
        if self._syncing or event.new is None:
            return
        if self._guard(self.vm.load_design_file, event.new, self.upload.filename):
            self._guard(self._sync_all)
            self._guard(self._after_design_change)

    def _design_file(self):
        return io.BytesIO(self.vm.design_file())

    def _on_model(self, event=None) -> None:
        if self._guard(self.vm.load_model, self.model_input.value):
            self._build_model_widgets()
            self._guard(self._after_design_change)

    def _on_axes(self, event) -> None:
        if self._syncing:
            return
        x, y = self.x_select.value, self.y_select.value
        if x == y:  # the other axis took the one chosen: swap them
            other = self.y_select if event.obj is self.x_select else self.x_select
            self._syncing = True
            other.value = event.old
            self._syncing = False
            x, y = self.x_select.value, self.y_select.value
        if self._guard(self.vm.set_axes, x, y):
            self._message("")
            self._mark()
            self._schedule_map()

    def _on_source(self, event) -> None:
        if self._syncing:
            return
        if self._guard(self.vm.set_map_source, event.new):
            self._schedule_map()
        else:
            self._syncing = True
            self.source_select.value = self.vm.map_source
            self._syncing = False

    def _on_verify(self, event=None) -> None:
        if self._verifying:
            return
        design = self.vm.design
        self._verifying = True
        self.verify_button.disabled = True
        self.verify_button.label = "verifying..."
        self._show_verification()
        future = PHYSICS.submit(self.vm.verify, design)
        future.add_done_callback(lambda f: self._post(self._verified, f))

    def _verified(self, future) -> None:
        self._verifying = False
        self.verify_button.disabled = False
        self.verify_button.label = "verify with physics"
        exc = future.exception()
        if exc is not None:
            self._show_verification()
            raise exc
        self._last_verification = future.result()
        self._refresh()
        self.compare_pane.object = comparison_html(self.vm.comparison())

    def _on_save(self, slot, event=None) -> None:
        if self._guard(self.vm.save, slot):
            self.compare_pane.object = comparison_html(self.vm.comparison())
            self._guard(self._refresh)


__all__ = ["MAPS", "PHYSICS", "MAP_DELAY_S", "BAND_DELAY_S", "ExplorerPage"]
