"""The design parameters as the explorer shows them: a slider over the model's trained range
for each parameter the model was trained on, a box for the others (held fixed in training:
any other value there is an extrapolation), and the checks a typed value goes through."""

from __future__ import annotations

import math
from dataclasses import dataclass

from rom import Design
from rom.design import FIELD_BY_NAME, FIELDS
from rom.errors import WorkbenchError


class ExplorerError(WorkbenchError, ValueError):
    """Bad input in the explorer (a value, a file, a model name): the message is shown on the
    page as it is, so it names what was given and what is valid."""


@dataclass(frozen=True)
class ParamSpec:
    """One design parameter of the page. lo/hi: the slider's range (the trained range, or the
    configured design space without a model); `trained`: whether the model was trained over
    it (False: a box, the model saw only its nominal value)."""

    name: str
    unit: str
    description: str
    lo: float
    hi: float
    step: float
    trained: bool
    integer: bool = False


def nice_step(lo: float, hi: float, integer: bool = False) -> float:
    """About a two-hundredth of the range, rounded to 1, 2 or 5 times a power of ten."""
    if integer:
        return 1.0
    raw = (hi - lo) / 200 if hi > lo else 0.01
    power = 10 ** math.floor(math.log10(raw))
    for m in (1, 2, 5, 10):
        if raw <= m * power:
            return float(m * power)
    return float(10 * power)


def _type(valve: str):
    from rom.valves import valve_type

    return valve_type(valve)


def parameter_specs(trained: dict[str, tuple[float, float]],
                    configured: dict[str, tuple[float, float]] | None = None,
                    valve: str = "poppet") -> list[ParamSpec]:
    """A ParamSpec per numeric design parameter of the valve type: sliders first (the trained
    ones, in the design's order), then the boxes. `configured`: the design space to use for
    sliders when there is no model (trained is empty)."""
    ranges = trained or configured or {}
    sliders, boxes = [], []
    for f in (FIELDS if valve == "poppet" else _type(valve).fields):
        if f.name in ranges:
            lo, hi = (float(v) for v in ranges[f.name])
            sliders.append(ParamSpec(f.name, f.unit, f.description, lo, hi,
                                     nice_step(lo, hi, f.integer), bool(trained), f.integer))
        else:
            nominal = float(f.default)
            boxes.append(ParamSpec(f.name, f.unit, f.description, nominal, nominal,
                                   nice_step(0, abs(nominal) * 2 or 1, f.integer), False,
                                   f.integer))
    return sliders + boxes


def option_choices(valve: str = "poppet") -> dict[str, tuple[str, ...]]:
    """The non-numeric design fields (fluid, flow-force model) and their allowed values."""
    return {k: tuple(allowed) for k, (_, allowed) in _type(valve).option_fields.items()}


def with_value(design: Design, name: str, value) -> Design:
    """`design` with one parameter changed, validated; an ExplorerError naming the parameter,
    the value and the valid range otherwise (a value the model was not trained on is valid:
    it is flagged, not refused)."""
    valve = getattr(design, "valve", "poppet")
    fields = FIELD_BY_NAME if valve == "poppet" else _type(valve).field_by_name
    if name not in fields and name not in option_choices(valve):
        raise ExplorerError(f"unknown design parameter {name!r} of the {valve}")
    if name in fields:
        spec = fields[name]
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ExplorerError(f"{name}: {value!r} is not a number; valid range "
                                f"{spec.range_text()}") from None
        if spec.integer:
            if value != round(value):
                raise ExplorerError(f"{name} = {value:g} must be an integer; valid range "
                                    f"{spec.range_text()}")
            value = int(round(value))
    try:
        return design.replace(**{name: value})
    except WorkbenchError as exc:  # InvalidDesignError: names the field, value and range
        raise ExplorerError(str(exc)) from None


__all__ = ["ExplorerError", "ParamSpec", "nice_step", "parameter_specs", "option_choices",
           "with_value"]
