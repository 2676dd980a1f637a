"""The installation a valve is sold into: the inputs the customer's system imposes (the
"installation" role of rom.design.ROLE_FIELDS), each declared in [installation] as a value,
a range or a triangular distribution, and the risk measure a robust search takes over them.

A valve maker chooses the geometry ("design"); the installation (inlet volume, bulk modulus
and air, tank pressure, ripple, return line) and the duty ("operating": flow, temperature)
are given. A robust answer holds over the whole declared installation."""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import pandas as pd
from pydantic import field_validator

from rom.config.section import Section
from rom.config.section import key as _f
from rom.design import FIELD_BY_NAME, ROLE_FIELDS, ROLE_OF, Design

INSTALLATION_VARIABLES: tuple[str, ...] = ROLE_FIELDS["installation"]
# The surrogate's worst case of a search: fractions of each range (both ends otherwise).
# On random designs the worst noise sits mostly at the top tank pressure, at either ripple
# amplitude, and at an interior inlet volume and ripple frequency (near the valve mode);
# benchmarks/bench_robust.py measures what this 24-installation grid misses.
INNER_LEVELS = {"inlet_volume_cm3": (0.0, 0.5, 1.0), "bulk_modulus_mpa": (0.0, 1.0),
                "tank_pressure_mpa": (1.0,), "ripple_pct": (0.0, 1.0),
                "ripple_freq_hz": (0.25, 0.5)}
# The installation variables that move an equilibrium (the static spec): the back pressure,
# the return line and the air (a pressure-dependent bulk modulus).
STATIC_VARIABLES = ("tank_pressure_mpa", "return_line_diameter_mm", "return_line_length_m",
                    "air_fraction_pct")
_RISK = re.compile(r"^(cvar|quantile):\s*([0-9.]+)$")
_VALUE_TEXT = "[] the trained range, [v] fixed, [lo, hi] uniform, [lo, mode, hi] triangular"


def _declared(unit: str, meaning: str):
    return _f((), f"{meaning}: {_VALUE_TEXT}", unit, max_length=3)


class InstallationConfig(Section):
    """The customer's installation (what the valve maker does not choose) and the risk
    measure over it; the search's answer must hold at every installation declared here.
    Each variable: [] = the trained space's range (the design's own value where training
    held it fixed), [v] a fixed value, [lo, hi] uniform, [lo, mode, hi] triangular.

    Attributes
    ----------
    inlet_volume_cm3 : tuple of float
        Upstream chamber and line volume, cm3.
    bulk_modulus_mpa : tuple of float
        Effective bulk modulus, MPa.
    air_fraction_pct : tuple of float
        Entrained air, %.
    tank_pressure_mpa : tuple of float
        Tank (back) pressure, MPa; the regulation band moves with it.
    ripple_pct : tuple of float
        Pump flow ripple amplitude, %.
    ripple_freq_hz : tuple of float
        Pump flow ripple frequency, Hz.
    return_line_diameter_mm : tuple of float
        Return line bore, mm.
    return_line_length_m : tuple of float
        Return line length, m.
    risk : str
        The risk measure of the noise over the installation: ``"worst"`` (default),
        ``"mean"``, ``"cvar:A"`` (mean of the worst 1-A) or ``"quantile:A"``, 0 < A < 1.
    samples : int
        Installation draws (Latin hypercube) for a risk other than worst, 2 to 4096.
    adversarial_points : int
        Physics runs per verified candidate at the surrogate's worst points, 0 to 10000.
    candidates : int
        Verified in-spec candidates whose worst case the physics searches, 1 to 200.
    refine_rounds : int
        Rounds of local refinement around the worst physics points, 0 to 10.

    Examples
    --------
    >>> from studies.installation import InstallationConfig
    >>> ic = InstallationConfig.parse({"tank_pressure_mpa": [0.0, 0.3], "risk": "cvar:0.9"})
    >>> ic.tank_pressure_mpa, ic.risk, ic.samples
    ((0.0, 0.3), 'cvar:0.9', 16)
    """

    section: ClassVar[str] = "installation"
    order: ClassVar[int] = 35

    inlet_volume_cm3: tuple[float, ...] = _declared("cm3", "upstream chamber and line volume")
    bulk_modulus_mpa: tuple[float, ...] = _declared("MPa", "effective bulk modulus")
    air_fraction_pct: tuple[float, ...] = _declared("%", "entrained air")
    tank_pressure_mpa: tuple[float, ...] = _declared("MPa", "tank (back) pressure; the "
                                                     "regulation band moves with it")
    ripple_pct: tuple[float, ...] = _declared("%", "pump flow ripple amplitude")
    ripple_freq_hz: tuple[float, ...] = _declared("Hz", "pump flow ripple frequency")
    return_line_diameter_mm: tuple[float, ...] = _declared("mm", "return line bore")
    return_line_length_m: tuple[float, ...] = _declared("m", "return line length")
    risk: str = _f("worst", "risk measure of the noise over the installation: 'worst', "
                   "'mean', 'cvar:A' (mean of the worst 1-A) or 'quantile:A'", "name")
    samples: int = _f(16, "installation draws (Latin hypercube of the declared distributions) "
                      "for a risk other than 'worst'", "count", ge=2, le=4096)
    adversarial_points: int = _f(48, "physics runs per verified candidate at the points the "
                                 "surrogate finds worst, after the installation's corners",
                                 "count", ge=0, le=10_000)
    candidates: int = _f(5, "verified in-spec candidates (the best by their verified "
                         "objective) whose worst case over the installation the physics "
                         "searches; the recommendation is one of them", "count", ge=1,
                         le=200)
    refine_rounds: int = _f(2, "rounds of local refinement (coordinate steps, halved each "
                            "round) around the worst physics points", "count", ge=0, le=10)

    @field_validator(*INSTALLATION_VARIABLES)
    @classmethod
    def _values(cls, v, info):
        name = info.field_name
        for x in v:
            try:
                Design(**{name: float(x)})
            except ValueError as exc:
                raise ValueError(str(exc)) from None
        if len(v) == 2 and not v[0] < v[1]:
            raise ValueError(f"range [{v[0]:g}, {v[1]:g}]: lo must be below hi")
        if len(v) == 3 and not v[0] <= v[1] <= v[2] or len(v) == 3 and v[0] == v[2]:
            raise ValueError(f"triangular [lo, mode, hi] = {list(v)} needs lo <= mode <= hi, "
                             "lo < hi")
        return tuple(float(x) for x in v)

    @field_validator("risk")
    @classmethod
    def _risk(cls, v):
        parse_risk(v, ValueError)
        return v


@dataclass(frozen=True)
class Risk:
    """A risk measure over installation samples (axis 1 of an array).

    Attributes
    ----------
    kind : str
        ``"worst"``, ``"mean"``, ``"cvar"`` or ``"quantile"``.
    alpha : float
        The level of cvar and quantile, 0 < alpha < 1 (`parse_risk` checks it).

    Examples
    --------
    >>> import numpy as np
    >>> from studies.installation import Risk
    >>> Risk("cvar", 0.5).reduce(np.array([[1.0, 2.0, 3.0, 4.0]])).tolist()
    [3.5]
    """

    kind: str  # worst | mean | cvar | quantile
    alpha: float = 1.0

    @property
    def text(self) -> str:
        return self.kind if self.kind in ("worst", "mean") else f"{self.kind}:{self.alpha:g}"

    def reduce(self, values: np.ndarray) -> np.ndarray:
        """The measure along axis 1 (NaN anywhere gives NaN).

        Parameters
        ----------
        values : numpy.ndarray
            Shape (designs, installations).

        Returns
        -------
        numpy.ndarray
            One value per row: the maximum, the mean, the alpha quantile, or the mean of the
            worst ``ceil((1 - alpha) * n)`` values (cvar).
        """
        v = np.asarray(values, dtype=float)
        if self.kind == "worst":
            return v.max(axis=1)
        if self.kind == "mean":
            return v.mean(axis=1)
        if self.kind == "quantile":
            return np.quantile(v, self.alpha, axis=1)
        k = max(1, int(np.ceil((1 - self.alpha) * v.shape[1])))  # cvar: the worst k
        return np.sort(v, axis=1)[:, -k:].mean(axis=1)


def parse_risk(text: str, error=ValueError) -> Risk:
    """'worst', 'mean', 'cvar:A' or 'quantile:A' (0 < A < 1); anything else an `error`.

    Parameters
    ----------
    text : str
        The measure (case and surrounding spaces ignored).
    error : type
        The exception class raised for bad text; default ValueError (the config's
        validator turns it into a ConfigError).

    Returns
    -------
    Risk
        The measure.

    Raises
    ------
    ValueError
        (or `error`) Text of none of these forms, or A outside (0, 1).

    Examples
    --------
    >>> from studies.installation import parse_risk
    >>> parse_risk("CVaR:0.9"), parse_risk("worst").text
    (Risk(kind='cvar', alpha=0.9), 'worst')
    """
    t = str(text).strip().lower()
    if t in ("worst", "mean"):
        return Risk(t)
    m = _RISK.match(t)
    if not m or not 0 < float(m.group(2)) < 1:
        raise error(f"risk = {text!r} must be 'worst', 'mean', 'cvar:A' or 'quantile:A' with "
                    "0 < A < 1, e.g. 'cvar:0.9'")
    return Risk(m.group(1), float(m.group(2)))


@dataclass(frozen=True)
class InstallationBox:
    """The resolved installation: per variable a range (lo, hi) with an optional mode, or a
    fixed value; and the risk measure.

    Attributes
    ----------
    ranges : dict
        ``{variable: (lo, hi)}`` of the varied installation variables, in their units.
    modes : dict
        ``{variable: mode}`` of the triangular ones.
    fixed : dict
        ``{variable: value}`` of the fixed ones.
    risk : Risk
        The measure a search takes over the installations; default the worst case.

    Examples
    --------
    >>> from studies.installation import InstallationBox
    >>> box = InstallationBox({"tank_pressure_mpa": (0.0, 0.5), "ripple_pct": (1.0, 5.0)})
    >>> box.describe(), len(box.corners())  # 4 corners and the centre
    ('tank pressure 0-0.5 MPa, ripple 1-5 %', 5)
    """

    ranges: dict = field(default_factory=dict)  # name -> (lo, hi)
    modes: dict = field(default_factory=dict)  # name -> mode (triangular)
    fixed: dict = field(default_factory=dict)  # name -> value
    risk: Risk = Risk("worst")

    @property
    def names(self) -> list[str]:
        return list(self.ranges)

    def corners(self, centre: bool = True) -> pd.DataFrame:
        """Every corner of the box (2^k rows) and its centre, fixed values included.

        Parameters
        ----------
        centre : bool
            Add the centre as a last row.

        Returns
        -------
        pandas.DataFrame
            One row per installation, a column per ranged and fixed variable.
        """
        rows = [dict(zip(self.ranges, c)) for c in itertools.product(*self.ranges.values())]
        if centre and self.ranges:
            rows.append({k: 0.5 * (lo + hi) for k, (lo, hi) in self.ranges.items()})
        return self._with_fixed(pd.DataFrame(rows if rows else [{}]))

    def grid(self, levels: dict[str, tuple]) -> pd.DataFrame:
        """A full grid: per ranged variable the values at levels[name], fractions of its
        range (0 = lo, 1 = hi; both ends when not given).

        Parameters
        ----------
        levels : dict of str to tuple of float
            Per ranged variable its fractions of the range.

        Returns
        -------
        pandas.DataFrame
            The full grid, one row per installation, fixed values included.
        """
        axes = {k: tuple(lo + f * (hi - lo) for f in levels.get(k, (0.0, 1.0)))
                for k, (lo, hi) in self.ranges.items()}
        rows = [dict(zip(axes, c)) for c in itertools.product(*axes.values())]
        return self._with_fixed(pd.DataFrame(rows if rows else [{}]))

    def sample(self, n: int, seed: int = 0) -> pd.DataFrame:
        """n draws of the declared distributions (a scrambled Latin hypercube: uniform on a
        range, triangular where a mode is given).

        Parameters
        ----------
        n : int
            The number of draws.
        seed : int
            The Latin hypercube's seed.

        Returns
        -------
        pandas.DataFrame
            `n` rows, a column per ranged and fixed variable.
        """
        from scipy.stats import qmc, triang

        if not self.ranges:
            return self._with_fixed(pd.DataFrame([{}] * n))
        u = qmc.LatinHypercube(d=len(self.ranges), seed=seed).random(n)
        cols = {}
        for j, (k, (lo, hi)) in enumerate(self.ranges.items()):
            if k in self.modes:
                c = (self.modes[k] - lo) / (hi - lo)
                cols[k] = triang.ppf(u[:, j], c, loc=lo, scale=hi - lo)
            else:
                cols[k] = lo + u[:, j] * (hi - lo)
        return self._with_fixed(pd.DataFrame(cols))

    def inner(self, seed: int = 0, samples: int = 16) -> pd.DataFrame:
        """The installations a search takes its risk over on the surrogate: the INNER_LEVELS
        grid for the worst case, `samples` draws of the distributions otherwise.

        Parameters
        ----------
        seed : int
            The draws' seed (not used for the worst case).
        samples : int
            The number of draws (not used for the worst case).

        Returns
        -------
        pandas.DataFrame
            One row per installation, fixed values included.
        """
        return self.grid(INNER_LEVELS) if self.risk.kind == "worst" else \
            self.sample(samples, seed)

    def static_corners(self, base: Design) -> pd.DataFrame:
        """The corners of the variables that move an equilibrium (STATIC_VARIABLES), the
        rest at `base`'s values: where the static spec is checked (a tank pressure range
        alone, without air, needs none: the bands ride on it exactly).

        Parameters
        ----------
        base : Design
            The design whose values fill the variables not ranged here.

        Returns
        -------
        pandas.DataFrame
            One row per corner (a single row where none is needed), a column per
            installation variable.
        """
        ranged = {k: v for k, v in self.ranges.items() if k in STATIC_VARIABLES}
        if set(ranged) == {"tank_pressure_mpa"} and not self.fixed.get("air_fraction_pct"):
            # p1 - p_t does not depend on p_t at a constant bulk modulus (exact; tested):
            # one tank pressure judges them all
            ranged = {}
        box = InstallationBox(ranged, {}, {})
        frame = box.corners(centre=False)
        for k in INSTALLATION_VARIABLES:
            if k not in frame.columns:
                frame[k] = float(self.fixed.get(k, getattr(base, k))) \
                    if k in STATIC_VARIABLES else float(getattr(base, k))
        return frame[list(INSTALLATION_VARIABLES)]

    def _with_fixed(self, frame: pd.DataFrame) -> pd.DataFrame:
        for k, v in self.fixed.items():
            frame[k] = float(v)
        return frame.reset_index(drop=True)

    def describe(self) -> str:
        """The box in words.

        Returns
        -------
        str
            Each range with its unit, and the risk measure unless it is the worst case; or
            the one fixed installation.
        """
        if not self.ranges:
            return "one fixed installation: " + point_text(self.fixed, "g")
        parts = [f"{_label(k)} {lo:g}-{hi:g} {FIELD_BY_NAME[k].unit}"
                 for k, (lo, hi) in self.ranges.items()]
        return ", ".join(parts) + (f" ({self.risk.text})" if self.risk.kind != "worst" else "")

    def to_dict(self) -> dict:
        """The box as plain data (for a report's JSON).

        Returns
        -------
        dict
            ``ranges`` (lists), ``modes``, ``fixed`` and ``risk`` (its text).
        """
        return {"ranges": {k: list(v) for k, v in self.ranges.items()}, "modes": self.modes,
                "fixed": self.fixed, "risk": self.risk.text}


def installation_box(ic: InstallationConfig, trained: dict[str, tuple[float, float]],
                     base: Design, error=ValueError,
                     fixed_values: dict | None = None) -> InstallationBox:
    """The installation of `ic` resolved: an empty entry takes the trained range (or `base`'s
    value where training held it fixed); a declared range must lie inside the trained one
    (the surrogate would extrapolate), and a variable training held fixed cannot vary.

    Parameters
    ----------
    ic : InstallationConfig
        The declared installation.
    trained : dict of str to tuple of float
        The trained space's ``(lo, hi)`` per variable.
    base : Design
        The design whose values the variables neither declared nor trained take.
    error : type
        The exception class raised for a declaration outside the trained space.
    fixed_values : dict, optional
        The values training held variables at, where they differ from `base`'s.

    Returns
    -------
    InstallationBox
        The ranges, modes, fixed values and the parsed risk measure.

    Raises
    ------
    ValueError
        (or `error`) A declared value outside the trained range, or a variable training
        held fixed declared at another value.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.installation import InstallationConfig, installation_box
    >>> box = installation_box(InstallationConfig(), {"tank_pressure_mpa": (0.0, 0.5)},
    ...                        Design())
    >>> box.ranges
    {'tank_pressure_mpa': (0.0, 0.5)}
    """
    ranges, modes, fixed = {}, {}, {}
    for k in INSTALLATION_VARIABLES:
        v = getattr(ic, k)
        if not v:
            if k in trained and trained[k][0] < trained[k][1]:
                ranges[k] = tuple(float(x) for x in trained[k])
            else:
                fixed[k] = float(getattr(base, k))
            continue
        if len(v) == 1:
            lo = hi = v[0]
        else:
            lo, hi = v[0], v[-1]
        t = trained.get(k)
        held = float((fixed_values or {}).get(k, getattr(base, k)))
        if t is None and any(x != held for x in v) or t is not None and not (
                t[0] - 1e-12 <= lo and hi <= t[1] + 1e-12):
            where = (f"the trained range [{t[0]:g}, {t[1]:g}]" if t else
                     f"the value {held:g} training held it at")
            raise error(f"[installation] {k} = {list(v)} leaves {where} "
                        f"{FIELD_BY_NAME[k].unit}: the surrogate would extrapolate; narrow "
                        "it, or retrain over a wider [space]")
        if len(v) == 1:
            fixed[k] = v[0]
        else:
            ranges[k] = (lo, hi)
            if len(v) == 3:
                modes[k] = v[1]
    return InstallationBox(ranges, modes, fixed, parse_risk(ic.risk))


def _label(name: str) -> str:
    """'inlet_volume_cm3' -> 'inlet volume' (the unit goes after the value)."""
    return name.rsplit("_", 1)[0].replace("_", " ")


def point_text(values: dict, fmt: str = ".4g") -> str:
    """'inlet volume 15 cm3, flow 2 L/min, ...': a point of the installation and envelope.

    Parameters
    ----------
    values : dict of str to float
        Design field values by name.
    fmt : str
        The format of each value.

    Returns
    -------
    str
        Each field's label, value and unit, joined by ``", "``.

    Examples
    --------
    >>> from studies.installation import point_text
    >>> point_text({"flow_lpm": 7.0, "inlet_volume_cm3": 15.0})
    'flow 7 L/min, inlet volume 15 cm3'
    """
    return ", ".join(f"{_label(k)} {v:{fmt}} {FIELD_BY_NAME[k].unit}" for k, v in values.items())


def role_error(name: str) -> str:
    """Why `name` cannot be a searched parameter ('' when it can).

    Parameters
    ----------
    name : str
        A design field (an unknown name counts as a design field).

    Returns
    -------
    str
        The field's role and where it is set instead; empty for a design field.

    Examples
    --------
    >>> from studies.installation import role_error
    >>> role_error("seat_diameter_mm")
    ''
    >>> print(role_error("flow_lpm"))
    flow_lpm is an operating variable, not the valve maker's choice: ...
    """
    role = ROLE_OF.get(name, "design")
    if role == "design":
        return ""
    where = {"installation": "declare its range in [installation] (e.g. --set "
                             f"'installation.{name}=[lo, hi]'); the answer must hold over it",
             "operating": "it is the envelope's ([search] flow_lpm / fluid_temp_c)",
             "coefficient": "it is the model's, fitted by `poppet calibrate`"}[role]
    article = "an" if role[0] in "aeiou" else "a"
    return f"{name} is {article} {role} variable, not the valve maker's choice: {where}"


__all__ = ["INSTALLATION_VARIABLES", "InstallationBox", "InstallationConfig", "Risk",
           "installation_box", "parse_risk", "point_text", "role_error"]
