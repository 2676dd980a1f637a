"""Manufacturing tolerances: the [tolerances] section (per parameter an absolute or relative
half-width, a distribution and the drawing's resolution, studies.drawing) and the perturbed
copies of a design they give; the tolerance analysis, the search's random installation runs
and the drawing's function yield draw them."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import pandas as pd

from rom.design import FIELD_BY_NAME, NUMERIC_FIELDS, ROLE_OF, Design
from rom.errors import ConfigError, with_suggestions
from rom.valves.poppet import DEFAULT_TOLERANCES

DISTRIBUTIONS = ("uniform", "normal")
# the poppet's own: rom.valves.poppet.DEFAULT_TOLERANCES

# The finest step a drawing gives each design field (a machinist's or a spring maker's
# resolution); [tolerances] <field>.resolution replaces it.
DEFAULT_RESOLUTION = {
    "orifice_diameter_mm": 0.01, "seat_diameter_mm": 0.01, "cone_half_angle_deg": 0.5,
    "spool_diameter_mm": 0.01, "spool_mass_g": 0.1, "spring_rate_n_per_mm": 0.1,
    "spring_preload_mm": 0.01, "max_stroke_mm": 0.01, "radial_clearance_um": 0.1,
    "guide_length_mm": 0.1, "damping_length_mm": 0.1, "orifice_count": 1.0}
# The chamber volumes (spool_top_volume_cm3, return_volume_cm3) follow from the drawing's
# dimensions; they are not drawn, so they are not rounded (0.05 cm3 at a 0.1 cm3 step would
# double the spool-top chamber).


def resolutions(raw: dict | None = None) -> dict[str, float]:
    """The resolution of every design field: the defaults with `raw` ({field: step}, from
    [tolerances] <field>.resolution) over them; a step that is not positive, or a field that
    is not a design field, is a ConfigError naming it.

    Parameters
    ----------
    raw : dict, optional
        ``{field: step}`` in the field's unit; default none (the defaults only).

    Returns
    -------
    dict of str to float
        The drawing step of every field of `DEFAULT_RESOLUTION` and of `raw`.

    Raises
    ------
    ConfigError
        A field that is not a valve maker's design field, or a step that is not a positive
        finite number.

    Examples
    --------
    >>> from studies.tolerances import resolutions
    >>> steps = resolutions({"seat_diameter_mm": 0.005})
    >>> steps["seat_diameter_mm"], steps["spool_mass_g"]
    (0.005, 0.1)
    """
    out = dict(DEFAULT_RESOLUTION)
    for name, step in (raw or {}).items():
        if ROLE_OF.get(name) != "design":
            raise ConfigError(f"resolution of {name}: not a design field (its role is "
                              f"{ROLE_OF.get(name, 'unknown')}); a drawing gives only the "
                              "valve maker's fields")
        if (isinstance(step, bool) or not isinstance(step, (int, float))
                or not math.isfinite(step) or not step > 0):
            raise ConfigError(f"resolution of {name} = {step!r} must be a positive finite "
                              f"number in {FIELD_BY_NAME[name].unit}")
        out[name] = float(step)
    return out


def parse_tolerances(tolerances, error=ConfigError) -> dict[str, dict]:
    """{parameter: {"abs" | "rel": value, "dist": "uniform" | "normal"}}, checked (a bare
    number is an absolute tolerance); anything else is an `error` naming it.

    Parameters
    ----------
    tolerances : dict
        ``{parameter: {"abs": x} | {"rel": r} | x}``, optionally with ``"dist"``; ``abs`` in
        the parameter's unit, at most its range's width (a whole number for a count);
        ``rel`` a fraction in (0, 1).
    error : type
        The exception class raised for a bad entry.

    Returns
    -------
    dict of str to dict
        ``{parameter: {"abs" | "rel": float, "dist": str}}``; ``dist`` defaults to
        ``"uniform"``.

    Raises
    ------
    ConfigError
        (or `error`) An empty table, an unknown or non-numeric parameter, not exactly one
        of abs and rel, a value out of range, or an unknown distribution.

    Examples
    --------
    >>> from studies.tolerances import parse_tolerances
    >>> parse_tolerances({"seat_diameter_mm": 0.02})
    {'seat_diameter_mm': {'abs': 0.02, 'dist': 'uniform'}}
    """
    if not isinstance(tolerances, dict) or not tolerances:
        raise error("the tolerance table is empty: give at least one parameter, e.g. "
                    "{'orifice_diameter_mm': {'abs': 0.02}}")
    out = {}
    for name, spec in tolerances.items():
        if name not in NUMERIC_FIELDS:
            raise error(f"tolerance of {with_suggestions([name], NUMERIC_FIELDS)} is not a "
                        f"numeric design parameter; valid: {list(NUMERIC_FIELDS)}")
        if isinstance(spec, (int, float)) and not isinstance(spec, bool):
            spec = {"abs": float(spec)}
        if not isinstance(spec, dict):
            raise error(f"tolerance of {name}: expected {{abs = x}} or {{rel = r}}, got "
                        f"{spec!r}")
        unknown = set(spec) - {"abs", "rel", "dist"}
        kinds = [k for k in ("abs", "rel") if k in spec]
        if unknown or len(kinds) != 1:
            raise error(f"tolerance of {name} = {spec!r}: give exactly one of abs or rel, and "
                        "optionally dist")
        value = spec[kinds[0]]
        if (isinstance(value, bool) or not isinstance(value, (int, float))
                or not math.isfinite(value) or not value > 0):
            raise error(f"tolerance of {name}: {kinds[0]} = {value!r} must be a positive "
                        "finite number")
        f = FIELD_BY_NAME[name]
        if kinds[0] == "abs" and value > f.hi - f.lo:
            raise error(f"tolerance of {name}: abs = {value!r} is wider than the parameter's "
                        f"valid range {f.range_text()}")
        if kinds[0] == "rel" and value >= 1:
            raise error(f"tolerance of {name}: rel = {value!r} must be below 1 (a fraction)")
        if f.integer and (kinds[0] == "rel" or value != round(value)):
            raise error(f"tolerance of {name}: {kinds[0]} = {value!r}; a count takes whole "
                        "steps: give abs as a whole number (abs = 1: one more or one fewer)")
        dist = spec.get("dist", "uniform")
        if dist not in DISTRIBUTIONS:
            raise error(f"tolerance of {name}: dist = {dist!r} must be one of "
                        f"{list(DISTRIBUTIONS)}")
        out[name] = {kinds[0]: float(value), "dist": dist}
    return out


@dataclass(frozen=True)
class ToleranceTable:
    """Manufacturing tolerances: abs (in the parameter's unit) or rel (a fraction of the
    value); dist uniform (on +-tol) or normal (sigma = tol/3); entries replace the defaults
    parameter by parameter.

    Parameters
    ----------
    table : dict
        ``{parameter: {"abs" | "rel": value, "dist": str}}`` as `parse_tolerances` gives;
        default the poppet's `DEFAULT_TOLERANCES`.
    resolution : dict
        ``{field: drawing step}`` (studies.drawing); `parse` fills in every field of
        `DEFAULT_RESOLUTION`.

    Examples
    --------
    >>> from studies.tolerances import ToleranceTable
    >>> t = ToleranceTable.parse({"seat_diameter_mm": {"abs": 0.03, "resolution": 0.02}})
    >>> t.table["seat_diameter_mm"], t.resolution["seat_diameter_mm"]
    ({'abs': 0.03, 'dist': 'uniform'}, 0.02)
    """

    table: dict = field(default_factory=lambda: dict(DEFAULT_TOLERANCES))
    resolution: dict = field(default_factory=dict)  # {field: drawing step}, studies.drawing
    section: ClassVar[str] = "tolerances"
    order: ClassVar[int] = 42

    @classmethod
    def parse(cls, raw: dict | None) -> ToleranceTable:
        """The default table with the raw [tolerances] entries over it, parameter by
        parameter.

        Parameters
        ----------
        raw : dict or None
            The [tolerances] section: per parameter its entry as `parse_tolerances` takes
            it, and optionally ``resolution`` (the drawing step); None: the defaults.

        Returns
        -------
        ToleranceTable
            The checked table and resolutions.

        Raises
        ------
        ConfigError
            A section that is not a table, or a bad entry or resolution.
        """
        if raw is not None and not isinstance(raw, dict):
            raise ConfigError(f"[tolerances] must be a table of parameters, got {raw!r}")
        entries, steps = {}, {}
        for name, spec in (raw or {}).items():
            if isinstance(spec, dict) and "resolution" in spec:
                spec = dict(spec)
                steps[name] = spec.pop("resolution")
                if not spec:
                    continue
            entries[name] = spec
        return cls(parse_tolerances({**DEFAULT_TOLERANCES, **entries}), resolutions(steps))

    def cross_check(self, cfg) -> None:
        """Nothing to check against the rest of the config.

        Parameters
        ----------
        cfg : Config
            The loaded config (unused).
        """

    def to_dict(self) -> dict:
        """The section as a config writes it.

        Returns
        -------
        dict
            ``{parameter: {"abs" | "rel": value, "dist": str, "resolution": step}}``
            (``resolution`` where one is given).
        """
        out = {k: dict(v) for k, v in self.table.items()}
        for k, step in self.resolution.items():
            out.setdefault(k, {})["resolution"] = step
        return out

    @classmethod
    def documented(cls) -> list:
        """The default entries with a description each.

        Returns
        -------
        list of tuple
            ``(parameter, entry, description)``, the description naming the unit of abs.
        """
        return [(k, v, f"{FIELD_BY_NAME[k].description}; abs in {FIELD_BY_NAME[k].unit}"
                 if "abs" in v else f"{FIELD_BY_NAME[k].description}; rel: a fraction")
                for k, v in DEFAULT_TOLERANCES.items()]


def half_width(design: Design, name: str, spec: dict) -> float:
    """The tolerance's half-width in the parameter's unit: abs, or rel times the value.

    Parameters
    ----------
    design : Design
        The design whose value a relative tolerance scales.
    name : str
        The parameter.
    spec : dict
        Its entry, ``{"abs": x}`` or ``{"rel": r}``.

    Returns
    -------
    float
        The half-width, in the parameter's unit.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.tolerances import half_width
    >>> round(half_width(Design(seat_diameter_mm=5.0), "seat_diameter_mm", {"rel": 0.01}), 6)
    0.05
    """
    return spec["abs"] if "abs" in spec else spec["rel"] * abs(getattr(design, name))


def sample_designs(design: Design, table: dict, n: int, seed: int) -> pd.DataFrame:
    """n perturbed copies of `design` (uniform on +-tol, or normal with sigma = tol/3),
    clipped to each parameter's admissible range (a whole-number parameter, orifice_count,
    in whole steps); the ranges are those of the design's valve type (rom.valves).

    Parameters
    ----------
    design : Design
        The nominal design.
    table : dict
        The tolerances, as `parse_tolerances` gives them.
    n : int
        The number of copies.
    seed : int
        The random generator's seed.

    Returns
    -------
    pandas.DataFrame
        `n` rows, every design column; the toleranced parameters perturbed.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.tolerances import sample_designs
    >>> s = sample_designs(Design(seat_diameter_mm=5.0),
    ...                    {"seat_diameter_mm": {"abs": 0.02, "dist": "uniform"}}, 4, seed=0)
    >>> len(s), bool(s["seat_diameter_mm"].between(4.98, 5.02).all())
    (4, True)
    """
    from rom.valves import valve_type

    fields = valve_type(getattr(design, "valve", "poppet")).field_by_name
    rng = np.random.default_rng(seed)
    base = design.to_dict()
    cols = {k: np.full(n, v, dtype=object if isinstance(v, str) else float)
            for k, v in base.items()}
    for name, spec in table.items():
        h = half_width(design, name, spec)
        d = (rng.uniform(-h, h, n) if spec["dist"] == "uniform" else
             rng.normal(0.0, h / 3.0, n))
        cols[name] = clip_to_field(base[name] + d, fields[name])
    return pd.DataFrame(cols)


def clip_to_field(values, f) -> np.ndarray:
    """Values clipped to the field's admissible range (whole steps for a count).

    Parameters
    ----------
    values : array_like of float
        The values.
    f : Field
        The field (``rom.design.FIELD_BY_NAME[name]``); an open lower bound is kept just
        above.

    Returns
    -------
    numpy.ndarray
        The clipped values, rounded for an integer field.

    Examples
    --------
    >>> from rom.design import FIELD_BY_NAME
    >>> from studies.tolerances import clip_to_field
    >>> clip_to_field([0.2, 2.6, 99.0], FIELD_BY_NAME["orifice_count"]).tolist()
    [1.0, 3.0, 32.0]
    """
    lo = f.lo + (1e-9 * max(abs(f.lo), 1.0) if f.lo_open else 0.0)
    v = np.clip(np.asarray(values, dtype=float), lo, f.hi)
    return np.clip(np.round(v), np.ceil(lo), np.floor(f.hi)) if f.integer else v


def leaves_range(design, name: str, spec: dict) -> bool:
    """Whether the tolerance box of `name` around the design leaves the field's range.

    Parameters
    ----------
    design : Design
        The design (its valve type's ranges apply).
    name : str
        The parameter.
    spec : dict
        Its tolerance entry, ``{"abs": x}`` or ``{"rel": r}``.

    Returns
    -------
    bool
        True where value -+ half-width passes a bound (or touches an open lower bound).

    Examples
    --------
    >>> from rom import Design
    >>> from studies.tolerances import leaves_range
    >>> leaves_range(Design(), "seat_diameter_mm", {"abs": 0.02})
    False
    """
    from rom.valves import valve_type

    f = valve_type(getattr(design, "valve", "poppet")).field_by_name[name]
    v, h = float(getattr(design, name)), half_width(design, name, spec)
    return v - h < f.lo or (f.lo_open and v - h == f.lo) or v + h > f.hi


__all__ = ["DISTRIBUTIONS", "DEFAULT_RESOLUTION", "resolutions", "parse_tolerances",
           "ToleranceTable", "half_width", "sample_designs", "clip_to_field", "leaves_range"]
