"""The controls of the page's design parameters (Panel widgets): a slider over the trained
range with a box beside it for any value, a box alone for a parameter held fixed in
training, a choice for an option; flagged when the value leaves what the model was trained
on."""

from __future__ import annotations

import panel as pn

FLAG_STYLE = {"background": "#fff3e0", "border-left": "3px solid #ff8c00"}


class ParamControl:
    """One design parameter on the page: a slider over its trained range and a box beside it
    that takes any value (beyond the slider: flagged as extrapolated); a box alone for a
    parameter held fixed in training, a choice for an option. `on_change(name, value)`."""

    def __init__(self, name: str, value, on_change, spec=None, choices=None):
        self.name, self.spec, self.on_change = name, spec, on_change
        self._syncing = False
        self.slider = None
        css = ["param", f"param-{name}"]
        if choices is not None:
            self.box = pn.widgets.Select(label=name, options=list(choices), value=value,
                                         width=320)
        elif spec.lo < spec.hi:
            kind = pn.widgets.IntSlider if spec.integer else pn.widgets.FloatSlider
            step = 1 if spec.integer else spec.step
            self.slider = kind(label=name, start=spec.lo, end=spec.hi, step=step,
                               value=self._clip(value), show_value=False, width=215,
                               margin=(2, 5))
            self.slider.param.watch(self._changed, "value")
            box = pn.widgets.IntInput if spec.integer else pn.widgets.FloatInput
            self.box = box(value=value, step=step, width=95, margin=(12, 5, 2, 5))
        else:
            box = pn.widgets.IntInput if spec.integer else pn.widgets.FloatInput
            self.box = box(label=name, value=value, width=320,
                           step=int(spec.step) if spec.integer else spec.step)
        self.box.param.watch(self._changed, "value")
        self.layout = (pn.Row(self.slider, self.box, css_classes=css, margin=0)
                       if self.slider is not None else pn.Row(self.box, css_classes=css,
                                                              margin=0))

    def _clip(self, value):
        return min(max(value, self.spec.lo), self.spec.hi)

    def _changed(self, event) -> None:
        if not self._syncing and event.new is not None:
            self.on_change(self.name, event.new)

    def show(self, value) -> None:
        """Show `value` without calling back (the slider at its nearest end beyond its range)."""
        self._syncing = True
        try:
            self.box.value = value
            if self.slider is not None:
                self.slider.value = self._clip(value)
        finally:
            self._syncing = False

    def flag(self, outside: bool) -> None:
        label = f"{self.name} (extrapolated)" if outside else self.name
        first = self.slider if self.slider is not None else self.box
        if first.label != label:
            first.label = label
            self.layout.styles = FLAG_STYLE if outside else {}
