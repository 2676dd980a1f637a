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

from rom.design import FIELD_BY_NAME, NUMERIC_FIELDS, ROLE_OF, Design, with_suggestions
from rom.errors import ConfigError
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
    is not a design field, is a ConfigError naming it."""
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
    number is an absolute tolerance); anything else is an `error` naming it."""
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
    parameter by parameter."""

    table: dict = field(default_factory=lambda: dict(DEFAULT_TOLERANCES))
    resolution: dict = field(default_factory=dict)  # {field: drawing step}, studies.drawing
    section: ClassVar[str] = "tolerances"
    order: ClassVar[int] = 42

    @classmethod
    def parse(cls, raw: dict | None) -> ToleranceTable:
        """The default table with the raw [tolerances] entries over it, parameter by
        parameter."""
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
        pass

    def to_dict(self) -> dict:
        out = {k: dict(v) for k, v in self.table.items()}
        for k, step in self.resolution.items():
            out.setdefault(k, {})["resolution"] = step
        return out

    @classmethod
    def documented(cls) -> list:
        return [(k, v, f"{FIELD_BY_NAME[k].description}; abs in {FIELD_BY_NAME[k].unit}"
                 if "abs" in v else f"{FIELD_BY_NAME[k].description}; rel: a fraction")
                for k, v in DEFAULT_TOLERANCES.items()]


def half_width(design: Design, name: str, spec: dict) -> float:
    return spec["abs"] if "abs" in spec else spec["rel"] * abs(getattr(design, name))


def sample_designs(design: Design, table: dict, n: int, seed: int) -> pd.DataFrame:
    """n perturbed copies of `design` (uniform on +-tol, or normal with sigma = tol/3),
    clipped to each parameter's admissible range (a whole-number parameter, orifice_count,
    in whole steps); the ranges are those of the design's valve type (rom.valves)."""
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
    """Values clipped to the field's admissible range (whole steps for a count)."""
    lo = f.lo + (1e-9 * max(abs(f.lo), 1.0) if f.lo_open else 0.0)
    v = np.clip(np.asarray(values, dtype=float), lo, f.hi)
    return np.clip(np.round(v), np.ceil(lo), np.floor(f.hi)) if f.integer else v


def leaves_range(design, name: str, spec: dict) -> bool:
    """Whether the tolerance box of `name` around the design leaves the field's range."""
    from rom.valves import valve_type

    f = valve_type(getattr(design, "valve", "poppet")).field_by_name[name]
    v, h = float(getattr(design, name)), half_width(design, name, spec)
    return v - h < f.lo or (f.lo_open and v - h == f.lo) or v + h > f.hi


__all__ = ["DISTRIBUTIONS", "DEFAULT_RESOLUTION", "resolutions", "parse_tolerances",
           "ToleranceTable", "half_width", "sample_designs", "clip_to_field", "leaves_range"]
