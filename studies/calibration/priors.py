"""Calibration parameters and their priors (a TOML table, command-line specs or a dict);
which of them the measured outputs can inform is studies.calibration.identifiability's
`check_data`.

A parameter is a numeric design field (the uncertain coefficients by default) or the level
offset `level_offset_db` (measured SPL and band levels = model + offset). Each has a prior:

    uniform(lo, hi)                       flat on [lo, hi]
    uniform(lo, hi, p_zero=0.2)           and a point mass p_zero at lo (the "absent" value:
                                          no entrained air, no Coulomb friction)
    normal(mean, sd)[lo, hi]              truncated normal (bounds default mean +- 4 sd)
    lognormal(median, sd_log)[lo, hi]     truncated lognormal (bounds default median e^+-4sd)

Bounds must lie inside the design field's valid range (`poppet describe design`). In a TOML
file each parameter is a table, optionally under [parameters] (docs/calibration.md):
`[parameters.discharge_coeff]` with `prior = "normal"`, `mean`, `sd`, `bounds = [lo, hi]`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

from rom.artifacts import read_toml
from rom.errors import WorkbenchError, with_suggestions
from rom.valves.poppet import PRIORS

OFFSET = "level_offset_db"
OFFSET_RANGE = (-200.0, 200.0)  # dB: valid range of the level offset
KINDS = ("uniform", "normal", "lognormal")


class PriorError(WorkbenchError, ValueError):
    """A parameter or prior specification is wrong; the message names the parameter, the
    value and what is valid."""


@dataclass(frozen=True)
class Prior:
    """One parameter's prior (`parse_prior` reads one from text).

    Sampling works on a latent u: for p_zero > 0, u is uniform on
    [lo - p_zero/(1 - p_zero) (hi - lo), hi] and the value is max(u, lo), a point mass of
    p_zero at lo.

    Attributes
    ----------
    name : str
        The parameter.
    kind : {"uniform", "normal", "lognormal"}
        The distribution (normal and lognormal truncated to [lo, hi]).
    lo, hi : float
        Its bounds.
    loc, scale : float
        Normal: mean and sd; lognormal: median and the sd of the log.
    p_zero : float
        Uniform: the probability of exactly lo (e.g. no friction at all).
    """

    name: str
    kind: str
    lo: float
    hi: float
    loc: float = math.nan  # normal: mean; lognormal: median
    scale: float = math.nan  # normal: sd; lognormal: sd of ln
    p_zero: float = 0.0

    @property
    def width(self) -> float:
        return self.hi - self.lo

    @property
    def latent_lo(self) -> float:
        return self.lo - self.p_zero / (1 - self.p_zero) * self.width if self.p_zero else self.lo

    def value(self, u: np.ndarray) -> np.ndarray:
        """The parameter's values of latent values.

        Parameters
        ----------
        u : numpy.ndarray
            Latent values.

        Returns
        -------
        numpy.ndarray
            max(u, lo) with a point mass, else u.
        """
        return np.maximum(u, self.lo) if self.p_zero else u

    def logpdf(self, u: np.ndarray) -> np.ndarray:
        """Log density of the latent u, up to a constant.

        Parameters
        ----------
        u : numpy.ndarray
            Latent values.

        Returns
        -------
        numpy.ndarray
            The log density, -inf outside the bounds.
        """
        u = np.asarray(u, dtype=float)
        inside = (u >= self.latent_lo) & (u <= self.hi)
        if self.kind == "uniform":
            lp = np.zeros_like(u)
        elif self.kind == "normal":
            lp = -0.5 * ((u - self.loc) / self.scale) ** 2
        else:
            with np.errstate(divide="ignore", invalid="ignore"):
                lu = np.log(np.where(u > 0, u, np.nan))
            lp = -0.5 * ((lu - math.log(self.loc)) / self.scale) ** 2 - lu
        return np.where(inside, np.nan_to_num(lp, nan=-np.inf), -np.inf)

    def ppf(self, q: np.ndarray) -> np.ndarray:
        """The parameter's values at prior quantiles.

        Parameters
        ----------
        q : numpy.ndarray
            Quantiles in [0, 1] (the point mass comes first).

        Returns
        -------
        numpy.ndarray
            The values.
        """
        q = np.asarray(q, dtype=float)
        if self.kind == "uniform":
            lu = self.latent_lo
            return self.value(lu + q * (self.hi - lu))
        if self.kind == "normal":
            a, b = (self.lo - self.loc) / self.scale, (self.hi - self.loc) / self.scale
            return stats.truncnorm.ppf(q, a, b, loc=self.loc, scale=self.scale)
        ml = math.log(self.loc)
        a, b = (math.log(self.lo) - ml) / self.scale, (math.log(self.hi) - ml) / self.scale
        return np.exp(stats.truncnorm.ppf(q, a, b, loc=ml, scale=self.scale))

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Draws from the prior.

        Parameters
        ----------
        rng : numpy.random.Generator
            The random source.
        n : int
            Draws.

        Returns
        -------
        numpy.ndarray
            n values.
        """
        return self.ppf(rng.uniform(size=n))

    def interval(self, level: float = 0.9) -> tuple[float, float]:
        """The central prior interval.

        Parameters
        ----------
        level : float
            Its probability.

        Returns
        -------
        (float, float)
            Its ends.
        """
        a = (1 - level) / 2
        lo, hi = self.ppf(np.array([a, 1 - a]))
        return float(lo), float(hi)

    def describe(self) -> str:
        """The prior in words, e.g. ``"normal(mean 0.7, sd 0.05) on [0.5, 0.9]"``.

        Returns
        -------
        str
            The description.
        """
        if self.kind == "uniform":
            text = f"uniform({self.lo:g}, {self.hi:g})"
            return text + (f" with P(= {self.lo:g}) = {self.p_zero:g}" if self.p_zero else "")
        what = "normal(mean" if self.kind == "normal" else "lognormal(median"
        sd = "sd" if self.kind == "normal" else "sd_log"
        return (f"{what} {self.loc:g}, {sd} {self.scale:g}) on [{self.lo:g}, "
                f"{self.hi:g}]")


# The default set: the valve type's priors of the coefficients nobody measured, and the
# level offset (of the poppet's measured levels).
DEFAULT_SPECS = {**PRIORS, OFFSET: "uniform(-40, 40)"}
DEFAULT_PARAMETERS = tuple(DEFAULT_SPECS)


def default_specs(valve: str = "poppet") -> dict[str, str]:
    """The default priors of a valve type (rom.valves: its `priors`).

    Parameters
    ----------
    valve : str
        The valve type; the poppet's set adds the level offset ``level_offset_db``.

    Returns
    -------
    dict of str to str
        {parameter: prior spec text}, e.g. ``"uniform(0.5, 0.9)"``.

    Raises
    ------
    ValveTypeError
        An unknown valve type.

    Examples
    --------
    >>> from studies.calibration.priors import default_specs
    >>> default_specs()["discharge_coeff"]
    'uniform(0.5, 0.9)'
    >>> "level_offset_db" in default_specs()
    True
    """
    from rom.valves import valve_type

    vt = None if valve == "poppet" else valve_type(valve)
    return {str(k): str(v) for k, v in (getattr(vt, "priors", {}) if vt else DEFAULT_SPECS).items()}


def _fields(valve: str) -> dict:
    from data_gen.valve_schema import schema_of

    return schema_of(valve).field_by_name
_SPEC = re.compile(r"^\s*(?P<kind>[a-z]+)\s*\((?P<args>[^)]*)\)\s*"
                   r"(\[\s*(?P<lo>[^,\]]+)\s*,\s*(?P<hi>[^\]]+)\])?\s*$")


def valid_names(valve: str = "poppet") -> tuple[str, ...]:
    """The names that can be calibrated: the valve type's numeric design fields (and, for the
    poppet, the level offset ``level_offset_db``).

    Parameters
    ----------
    valve : str
        The valve type.

    Returns
    -------
    tuple of str
        The names, in the schema's order.

    Examples
    --------
    >>> from studies.calibration.priors import valid_names
    >>> names = valid_names()
    >>> "seat_diameter_mm" in names, names[-1]
    (True, 'level_offset_db')
    """
    numeric = [n for n, f in _fields(valve).items() if isinstance(f.default, (int, float))]
    return (*numeric, OFFSET) if valve == "poppet" else tuple(numeric)


def check_name(name, valve: str = "poppet") -> str:
    """Check that a name can be calibrated.

    Parameters
    ----------
    name : str
        A parameter name.
    valve : str
        The valve type.

    Returns
    -------
    str
        The name, unchanged.

    Raises
    ------
    PriorError
        Not a numeric design field of the valve type (nor the level offset); the message
        suggests near names and lists the default set.

    Examples
    --------
    >>> from studies.calibration.priors import check_name
    >>> check_name("discharge_coeff")
    'discharge_coeff'
    >>> check_name("discharge_cooef")
    Traceback (most recent call last):
    ...
    studies.calibration.priors.PriorError: calibration parameter ...
    """
    if name not in valid_names(valve):
        raise PriorError(f"calibration parameter {with_suggestions([name], valid_names(valve))}"
                         f" is not a numeric design field of the {valve}"
                         f"{f' nor {OFFSET!r}' if valve == 'poppet' else ''}; the default set "
                         f"is {list(default_specs(valve))}")
    return name


def _number(name: str, what: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise PriorError(f"prior of {name}: {what} = {v!r} must be a finite number")
    return float(v)


def make_prior(name: str, kind: str, lo=None, hi=None, loc=None, scale=None,
               p_zero=0.0, valve: str = "poppet") -> Prior:
    """A checked Prior: bounds inside the field's valid range, loc inside the bounds.

    Parameters
    ----------
    name : str
        The parameter (see `valid_names`).
    kind : {"uniform", "normal", "lognormal"}
        The distribution.
    lo, hi : float, optional
        The bounds; a uniform needs both. Normal default: mean +- 4 sd; lognormal default:
        median e^(+-4 sd_log); both clipped to the field's valid range.
    loc : float, optional
        Normal: the mean; lognormal: the median (positive). Not used by a uniform.
    scale : float, optional
        Normal: the sd; lognormal: the sd of the log; positive. Not used by a uniform.
    p_zero : float
        Uniform only: the probability of exactly lo, in [0, 1).
    valve : str
        The valve type whose parameter it is.

    Returns
    -------
    Prior
        The prior.

    Raises
    ------
    PriorError
        An unknown parameter or kind, a missing or non-finite number, a non-positive spread,
        bounds outside the valid range or not lo < hi, loc outside the bounds, or a p_zero
        outside [0, 1) or on a prior that is not uniform.

    Examples
    --------
    >>> from studies.calibration.priors import make_prior
    >>> make_prior("discharge_coeff", "normal", loc=0.7, scale=0.05).describe()
    'normal(mean 0.7, sd 0.05) on [0.5, 0.9]'
    """
    check_name(name, valve)
    if kind not in KINDS:
        raise PriorError(f"prior of {name}: kind {kind!r} unknown; valid: {list(KINDS)}")
    spec = _fields(valve).get(name)
    vlo, vhi = (spec.lo, spec.hi) if spec else OFFSET_RANGE
    lo_open = bool(spec and spec.lo_open)
    valid = (spec.range_text().replace("] - ", "] ").removesuffix(" -") if spec
             else f"[{vlo:g}, {vhi:g}] dB")
    if kind == "uniform":
        if lo is None or hi is None:
            raise PriorError(f"prior of {name}: uniform needs its bounds, uniform(lo, hi)")
    else:
        loc = _number(name, "mean" if kind == "normal" else "median", loc)
        scale = _number(name, "sd" if kind == "normal" else "sd_log", scale)
        if scale <= 0:
            raise PriorError(f"prior of {name}: the spread {scale:g} must be positive")
        if kind == "lognormal" and loc <= 0:
            raise PriorError(f"prior of {name}: a lognormal median must be positive, got "
                             f"{loc:g}")
        if lo is None:
            lo = loc - 4 * scale if kind == "normal" else loc * math.exp(-4 * scale)
            lo = max(lo, vlo + (1e-9 * max(abs(vlo), 1) if lo_open else 0.0))
        if hi is None:
            hi = min(loc + 4 * scale if kind == "normal" else loc * math.exp(4 * scale), vhi)
    lo, hi = _number(name, "lower bound", lo), _number(name, "upper bound", hi)
    for which, b in (("lower bound", lo), ("upper bound", hi)):
        if b < vlo or b > vhi or (lo_open and b == vlo):
            raise PriorError(f"prior of {name}: {which} {b:g} is outside the valid range "
                             f"{valid} of {name}")
    if not lo < hi:
        raise PriorError(f"prior of {name}: bounds [{lo:g}, {hi:g}] must have lo < hi")
    if kind == "lognormal" and lo <= 0:
        raise PriorError(f"prior of {name}: a lognormal needs a positive lower bound, got "
                         f"{lo:g}")
    if kind != "uniform" and not lo <= loc <= hi:
        raise PriorError(f"prior of {name}: {'mean' if kind == 'normal' else 'median'} "
                         f"{loc:g} is outside its bounds [{lo:g}, {hi:g}]")
    p_zero = _number(name, "p_zero", p_zero)
    if not 0 <= p_zero < 1 or (p_zero and kind != "uniform"):
        raise PriorError(f"prior of {name}: p_zero = {p_zero:g} must be in [0, 1), and only "
                         "a uniform prior takes one (a point mass at its lower bound)")
    return Prior(name, kind, lo, hi, math.nan if loc is None else float(loc),
                 math.nan if scale is None else float(scale), p_zero)


def parse_prior(text: str, valve: str = "poppet") -> Prior:
    """Read one prior from text.

    Parameters
    ----------
    text : str
        ``"name=uniform(lo, hi[, p_zero=q])"``, ``"name=normal(mean, sd)[lo, hi]"`` or
        ``"name=lognormal(median, sd_log)[lo, hi]"``. Without ``[lo, hi]`` a normal is bounded
        at mean +- 4 sd and a lognormal at median e^(+-4 sd_log), clipped to the parameter's
        valid range; a uniform's bounds are its two numbers.
    valve : str
        The valve type whose parameter it is.

    Returns
    -------
    Prior
        The prior.

    Raises
    ------
    PriorError
        Text of another form, an unknown parameter ("did you mean"), bounds outside the
        parameter's valid range, or a non-positive spread.

    Examples
    --------
    >>> from studies.calibration import parse_prior
    >>> parse_prior("discharge_coeff=normal(0.7, 0.05)[0.5, 0.9]").describe()
    'normal(mean 0.7, sd 0.05) on [0.5, 0.9]'
    """
    if "=" not in text:
        raise PriorError(f"prior {text!r}: expected NAME=KIND(...), e.g. "
                         "discharge_coeff=normal(0.7, 0.05)[0.5, 0.9]")
    name, spec = (s.strip() for s in text.split("=", 1))
    return prior_from_text(check_name(name, valve), spec, valve)


def prior_from_text(name: str, spec: str, valve: str = "poppet") -> Prior:
    """Read a parameter's prior from its spec text (the part after ``name=``).

    Parameters
    ----------
    name : str
        The parameter.
    spec : str
        ``"uniform(lo, hi[, p_zero=q])"``, ``"normal(mean, sd)[lo, hi]"`` or
        ``"lognormal(median, sd_log)[lo, hi]"`` (the brackets optional).
    valve : str
        The valve type whose parameter it is.

    Returns
    -------
    Prior
        The prior (checked by `make_prior`).

    Raises
    ------
    PriorError
        Text of another form, numbers that are not numbers, or what `make_prior` rejects.

    Examples
    --------
    >>> from studies.calibration.priors import prior_from_text
    >>> prior_from_text("air_fraction_pct", "uniform(0, 2, p_zero=0.2)").p_zero
    0.2
    """
    m = _SPEC.match(spec)
    if not m:
        raise PriorError(f"prior of {name}: {spec!r} is not KIND(a, b)[lo, hi] with KIND one "
                         f"of {list(KINDS)}")
    args, kw = [], {}
    for part in (p.strip() for p in m["args"].split(",") if p.strip()):
        key, _, val = part.rpartition("=")
        try:
            num = float(val)
        except ValueError:
            raise PriorError(f"prior of {name}: {part!r} is not a number") from None
        if key:
            kw[key.strip()] = num
        else:
            args.append(num)
    if set(kw) - {"p_zero"} or len(args) != 2:
        raise PriorError(f"prior of {name}: {spec!r} needs two numbers (and optionally "
                         "p_zero=q for a uniform)")
    try:
        bounds = (float(m["lo"]), float(m["hi"])) if m["lo"] is not None else (None, None)
    except ValueError:
        raise PriorError(f"prior of {name}: bounds in {spec!r} are not numbers") from None
    if m["kind"] == "uniform":
        if bounds[0] is not None:
            raise PriorError(f"prior of {name}: a uniform's bounds are its two numbers")
        return make_prior(name, "uniform", args[0], args[1], p_zero=kw.get("p_zero", 0.0),
                          valve=valve)
    return make_prior(name, m["kind"], bounds[0], bounds[1], loc=args[0], scale=args[1],
                      p_zero=kw.get("p_zero", 0.0), valve=valve)


def prior_from_table(name: str, table, valve: str = "poppet") -> Prior:
    """Read a parameter's prior from a TOML table (or its spec text).

    Parameters
    ----------
    name : str
        The parameter.
    table : dict or str
        Keys ``prior`` (the kind, default ``"uniform"``), ``bounds = [lo, hi]``, ``mean`` and
        ``sd`` (normal), ``median`` and ``sd_log`` (lognormal), ``p_zero``; or spec text as
        `prior_from_text` reads it.
    valve : str
        The valve type whose parameter it is.

    Returns
    -------
    Prior
        The prior (checked by `make_prior`).

    Raises
    ------
    PriorError
        Not a table, an unknown key, bounds that are not ``[lo, hi]``, or what `make_prior`
        rejects.

    Examples
    --------
    >>> from studies.calibration.priors import prior_from_table
    >>> p = prior_from_table("discharge_coeff", {"prior": "normal", "mean": 0.7, "sd": 0.05,
    ...                                          "bounds": [0.5, 0.9]})
    >>> p.kind, p.lo, p.hi
    ('normal', 0.5, 0.9)
    """
    if isinstance(table, str):
        return prior_from_text(name, table, valve)
    if not isinstance(table, dict):
        raise PriorError(f"prior of {name}: expected a table, got {table!r}")
    keys = {"prior", "bounds", "mean", "sd", "median", "sd_log", "p_zero"}
    unknown = set(table) - keys
    if unknown:
        raise PriorError(f"prior of {name}: unknown key(s) {sorted(unknown)}; valid: "
                         f"{sorted(keys)}")
    kind = table.get("prior", "uniform")
    bounds = table.get("bounds")
    if bounds is not None and (not isinstance(bounds, list) or len(bounds) != 2):
        raise PriorError(f"prior of {name}: bounds = {bounds!r} must be [lo, hi]")
    lo, hi = bounds if bounds is not None else (None, None)
    loc = table.get("mean" if kind == "normal" else "median")
    scale = table.get("sd" if kind == "normal" else "sd_log")
    return make_prior(name, kind, lo, hi, loc, scale, table.get("p_zero", 0.0), valve)


def read_prior_file(path, valve: str = "poppet") -> dict[str, Prior]:
    r"""Read the priors of a TOML file: one table per parameter, optionally under
    ``[parameters]`` (docs/calibration.md).

    Parameters
    ----------
    path : str or pathlib.Path
        The TOML file.
    valve : str
        The valve type whose parameters they are.

    Returns
    -------
    dict of str to Prior
        {parameter: prior}, in the file's order.

    Raises
    ------
    PriorError
        A file that cannot be read or parsed, no tables, or a bad table (the message names
        the file).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from studies.calibration.priors import read_prior_file
    >>> with tempfile.TemporaryDirectory() as d:
    ...     f = pathlib.Path(d) / "priors.toml"
    ...     _ = f.write_text('[parameters.discharge_coeff]\nprior = "uniform"\n'
    ...                      'bounds = [0.6, 0.8]\n')
    ...     read_prior_file(f)["discharge_coeff"].describe()
    'uniform(0.6, 0.8)'
    """
    path = Path(path)
    raw = read_toml(path, PriorError, "prior file")
    table = raw.get("parameters", raw)
    if not isinstance(table, dict) or not table:
        raise PriorError(f"prior file {path}: expected one table per parameter, e.g. "
                         "[parameters.discharge_coeff]")
    out = {}
    for name, spec in table.items():
        try:
            out[check_name(name, valve)] = prior_from_table(name, spec, valve)
        except PriorError as exc:
            raise PriorError(f"prior file {path}: {exc}") from None
    return out


def as_priors(priors, valve: str = "poppet") -> dict[str, Prior]:
    """{name: Prior} from None, a TOML path, a dict (Prior, spec text or table), or a list
    of 'name=...' specs and TOML paths (names of the valve type's fields).

    Parameters
    ----------
    priors : None, str, pathlib.Path, dict or list
        The priors in any of those forms; None gives none.
    valve : str
        The valve type whose parameters they are.

    Returns
    -------
    dict of str to Prior
        {parameter: prior}, in the order given.

    Raises
    ------
    PriorError
        An unknown parameter or a bad spec, table or file.

    Examples
    --------
    >>> from studies.calibration.priors import as_priors
    >>> as_priors(["discharge_coeff=uniform(0.6, 0.8)"])["discharge_coeff"].hi
    0.8
    >>> as_priors(None)
    {}
    """
    if priors is None:
        return {}
    if isinstance(priors, (str, Path)) and str(priors).endswith(".toml"):
        return read_prior_file(priors, valve)
    if isinstance(priors, str):
        priors = [priors]
    if isinstance(priors, dict):
        out = {}
        for name, spec in priors.items():
            check_name(name, valve)
            out[name] = spec if isinstance(spec, Prior) else prior_from_table(name, spec, valve)
        return out
    out = {}
    for item in priors:
        if isinstance(item, Prior):
            out[item.name] = item
        elif str(item).endswith(".toml") and "=" not in str(item):
            out.update(read_prior_file(item, valve))
        else:
            p = parse_prior(str(item), valve)
            out[p.name] = p
    return out


def parameter_table(params=None, priors=None,
                    valve: str = "poppet") -> tuple[dict[str, Prior], set[str]]:
    """(the calibrated parameters in order with their priors, the names asked for
    explicitly). params: names or 'a,b' (default: the default set plus every name given a
    prior); priors: see as_priors. A parameter with no default prior needs one given.

    Parameters
    ----------
    params : str or list of str, optional
        The calibrated parameters, names or ``"a,b"``; None: the default set (`default_specs`)
        plus every name given a prior.
    priors : optional
        Priors that replace the defaults, in any form `as_priors` reads.
    valve : str
        The valve type whose parameters they are.

    Returns
    -------
    table : dict of str to Prior
        The calibrated parameters in order with their priors.
    explicit : set of str
        The names asked for explicitly (given in params, or given a prior when params is
        None).

    Raises
    ------
    PriorError
        No parameters, an unknown or repeated name, a prior for a name that is not
        calibrated, or a parameter with neither a default prior nor a given one.

    Examples
    --------
    >>> from studies.calibration.priors import parameter_table
    >>> table, explicit = parameter_table("discharge_coeff,level_offset_db")
    >>> list(table), sorted(explicit)
    (['discharge_coeff', 'level_offset_db'], ['discharge_coeff', 'level_offset_db'])
    """
    given = as_priors(priors, valve)
    specs = default_specs(valve)
    if isinstance(params, str):
        params = [p.strip() for p in params.split(",") if p.strip()]
    if params is not None and not len(params):
        raise PriorError("no calibration parameters given")
    if params is None:
        names = list(specs) + [n for n in given if n not in specs]
        explicit = set(given)
    else:
        names = [check_name(n, valve) for n in params]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise PriorError(f"calibration parameter(s) {dup} listed twice")
        explicit = set(names)
        extra = [n for n in given if n not in names]
        if extra:
            raise PriorError(f"prior(s) given for {extra}, which are not among the "
                             f"calibrated parameters {names}")
    table = {}
    for n in names:
        if n in given:
            table[n] = given[n]
        elif n in specs:
            table[n] = prior_from_text(n, specs[n], valve)
        else:
            raise PriorError(f"calibration parameter {n} has no default prior: give one, e.g. "
                             f"--prior '{n}=uniform(lo, hi)' (valid range "
                             f"{_fields(valve)[n].range_text()})")
    return table, explicit


__all__ = ["OFFSET", "OFFSET_RANGE", "KINDS", "PriorError", "Prior", "DEFAULT_SPECS",
           "DEFAULT_PARAMETERS", "default_specs", "valid_names", "check_name", "make_prior",
           "parse_prior", "prior_from_text", "prior_from_table", "read_prior_file", "as_priors",
           "parameter_table"]
