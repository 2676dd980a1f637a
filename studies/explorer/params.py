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
    it (False: a box, the model saw only its nominal value).

    Attributes
    ----------
    name : str
        The design field's name (with its unit, e.g. ``orifice_diameter_mm``).
    unit : str
        Its unit as shown.
    description : str
        What it is, one line.
    lo, hi : float
        The slider's range; lo = hi = the nominal value for a box.
    step : float
        The slider's and box's step (`nice_step`).
    trained : bool
        Whether the model was trained over the range.
    integer : bool
        A whole-number field (a count).

    Examples
    --------
    >>> from studies.explorer.params import parameter_specs
    >>> spec = parameter_specs({"orifice_diameter_mm": (1.5, 3.0)})[0]
    >>> spec.name, spec.lo, spec.hi, spec.step, spec.trained
    ('orifice_diameter_mm', 1.5, 3.0, 0.01, True)
    """

    name: str
    unit: str
    description: str
    lo: float
    hi: float
    step: float
    trained: bool
    integer: bool = False


def nice_step(lo: float, hi: float, integer: bool = False) -> float:
    """About a two-hundredth of the range, rounded up to 1, 2 or 5 times a power of ten.

    Parameters
    ----------
    lo, hi : float
        The range; an empty one (hi <= lo) gets 0.01.
    integer : bool
        A whole-number parameter: the step is 1.

    Returns
    -------
    float
        The step.

    Examples
    --------
    >>> from studies.explorer.params import nice_step
    >>> nice_step(0.0, 10.0), nice_step(1.5, 3.0), nice_step(1, 32, integer=True)
    (0.05, 0.01, 1.0)
    """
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
    sliders when there is no model (trained is empty).

    Parameters
    ----------
    trained : dict of str to (float, float)
        {parameter: (lo, hi)} the model was trained over; {} without a model.
    configured : dict of str to (float, float), optional
        The design space for the sliders when `trained` is empty.
    valve : str
        The valve type (`rom.valves`): ``"poppet"``, ``"dsrv"``.

    Returns
    -------
    list of ParamSpec
        The sliders (lo < hi) then the boxes (lo = hi = the nominal).

    Raises
    ------
    ValveTypeError
        An unknown valve type.

    Examples
    --------
    >>> from studies.explorer.params import parameter_specs
    >>> specs = parameter_specs({}, {"orifice_diameter_mm": (1.0, 3.0)})
    >>> [(s.name, s.lo, s.hi, s.trained) for s in specs[:2]]
    [('orifice_diameter_mm', 1.0, 3.0, False), ('orifice_count', 4.0, 4.0, False)]
    """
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
    """The non-numeric design fields (fluid, flow-force model) and their allowed values.

    Parameters
    ----------
    valve : str
        The valve type (`rom.valves`).

    Returns
    -------
    dict of str to tuple of str
        {field: its allowed values}.

    Raises
    ------
    ValveTypeError
        An unknown valve type.

    Examples
    --------
    >>> from studies.explorer.params import option_choices
    >>> option_choices()["fluid"]
    ('skydrol_ld4', 'mil_prf_5606')
    """
    return {k: tuple(allowed) for k, (_, allowed) in _type(valve).option_fields.items()}


def with_value(design: Design, name: str, value) -> Design:
    """`design` with one parameter changed, validated; an ExplorerError naming the parameter,
    the value and the valid range otherwise (a value the model was not trained on is valid:
    it is flagged, not refused).

    Parameters
    ----------
    design : Design
        The design (of any valve type).
    name : str
        The field to change.
    value : float, int, str
        Its new value: a number, or text that parses as one (an option field's name as is);
        a whole number for an integer field.

    Returns
    -------
    Design
        A new design with the value.

    Raises
    ------
    ExplorerError
        An unknown field, a value that is not a number or not a whole one, or one outside
        the field's valid range.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.explorer.params import with_value
    >>> with_value(Design(), "orifice_count", "6").orifice_count
    6
    >>> with_value(Design(), "orifice_diameter_mm", -1)
    Traceback (most recent call last):
    ...
    studies.explorer.params.ExplorerError: orifice_diameter_mm=-1 is outside the valid range ...
    """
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
