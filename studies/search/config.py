"""The [search] section: the searched geometry (all of it, or a retrofit of a base design),
the operating envelope, the objective and how the search runs. What a design must hold (the
regulation band, stroke reserve, hard-excitation threshold ...) is the [spec] section's."""

from __future__ import annotations

import hashlib
import json
from typing import ClassVar, Literal

from pydantic import field_validator

from rom.config.section import Section
from rom.config.section import key as _f
from rom.design import Design
from rom.errors import ConfigError
from studies.common import ENVELOPE_FIELDS, Envelope, envelope_from

# What the valve maker chooses (role "design"); the inlet volume is the installation's
GEOMETRY = ("orifice_diameter_mm", "seat_diameter_mm", "cone_half_angle_deg",
            "spool_diameter_mm", "spool_mass_g", "spring_rate_n_per_mm", "spring_preload_mm",
            "max_stroke_mm", "radial_clearance_um", "guide_length_mm", "damping_length_mm")
_SPEC = "[spec]"


class SearchConfig(Section):
    """The design search (`poppet search`): the worst noise over the envelope minimized under
    [spec]; `--base FILE --vary a,b` is a retrofit.

    Parameters
    ----------
    **fields
        Any [search] key by name, each with its default, meaning, unit and valid range (what
        `poppet config` prints): e.g. ``n_trials`` (Optuna trials, >= 1), ``parameters`` (the
        searched design fields), ``ranges`` ({field: (lo, hi)}, lo < hi), the envelope's
        ``flow_lpm`` (L/min) and ``fluid_temp_c`` (degC), ``objective`` (``"oaspl"`` or
        ``"band:LO-HI"``), ``top_k``, ``min_yield`` (in [0, 1]).

    Raises
    ------
    ConfigError
        A value of the wrong type or outside its range, an unknown or envelope parameter, an
        empty range or an objective of another form (the message names key and valid values).

    Examples
    --------
    >>> from studies.search.config import SearchConfig
    >>> sc = SearchConfig().replace(n_trials=50, objective="band:200-800")
    >>> sc.n_trials, sc.objective
    (50, 'band:200-800')
    """

    section: ClassVar[str] = "search"
    order: ClassVar[int] = 40
    moved: ClassVar[dict[str, str]] = {
        "m_min": f"{_SPEC} m_min (used with {_SPEC} require_stable = true)",
        "p_hard_max": f"{_SPEC} p_hard_max", "rated_flow_lpm": f"{_SPEC} rated_flow_lpm",
        "p_in_min_mpa": f"{_SPEC} p_in_min_mpa (or the relative band regulation_pct)",
        "p_in_max_mpa": f"{_SPEC} p_in_max_mpa (or the relative band regulation_pct)"}

    study: str = _f("", "study name ('' = <model>-<champion version>-<problem key>)", "name")
    n_trials: int = _f(200, "Optuna trials on the surrogate (a resumed study continues)",
                       "count", ge=1, le=1_000_000)
    seed: int = _f(0, "seed of the sampler and the prescreen", "-", ge=0, le=2**32 - 1)
    storage: str = _f("", "Optuna storage URL ('' = a JournalStorage file under "
                      "$ARTIFACTS_DIR/studies/)", "URL")
    parameters: tuple[str, ...] = _f(GEOMETRY, "the searched design parameters, over the "
                                     "trained ranges (a retrofit names a few: --vary)", "names",
                                     min_length=1)
    ranges: dict[str, tuple[float, float]] = _f(
        {}, "narrower search ranges than the trained ones, e.g. { orifice_diameter_mm = "
        "[1.6, 2.2] } (what manufacturing allows)", "unit of each")
    base: str = _f("", "the design the unsearched parameters come from: '' (the nominal) or "
                   "a design file; a retrofit (--vary) is judged by its limits unless "
                   "--reference names another; a full search by [spec] reference's", "file")
    flow_lpm: tuple[float, ...] = _f(Envelope.flow_lpm, "envelope: supply flows", "L/min",
                                     min_length=1)
    fluid_temp_c: tuple[float, ...] = _f(Envelope.fluid_temp_c, "envelope: fluid "
                                         "temperatures", "degC", min_length=1)
    ripple_freq_hz: tuple[float, ...] = _f(Envelope.ripple_freq_hz, "envelope of the "
                                           "nominal-installation check: ripple frequencies "
                                           "(the robust objective takes [installation]'s)",
                                           "Hz", min_length=1)
    bulk_modulus_mpa: tuple[float, ...] = _f((), "envelope of the nominal-installation check: "
                                             "bulk moduli (empty = the design's own; the "
                                             "robust objective takes [installation]'s)", "MPa")
    ripple_pct: tuple[float, ...] = _f((), "envelope of the nominal-installation check: "
                                       "ripple amplitudes (empty = the design's own; the "
                                       "robust objective takes [installation]'s)", "%")
    objective: str = _f("oaspl", "'oaspl' (worst OASPL proxy, both attractors) or "
                        "'band:LO-HI' (1/3-octave bands LO..HI Hz)", "name")
    objective_quantile: float = _f(1.0, "quantile of the noise over the envelope (1 = the "
                                   "worst point)", "-", gt=0, le=1)
    margin_source: Literal["rom", "surrogate"] = _f(
        "rom", "where the margin comes from: 'rom' (exact) or 'surrogate' (mean - k_std std)")
    k_std: float = _f(2.0, "standard deviations off the surrogate's margin (none where it is "
                      "exact: a model on the linearization)", "-", ge=0, le=10)
    multi_objective: bool = _f(False, "a Pareto front of the noise against the regulation "
                               "spread (p_in max - min over the envelope)", "bool")
    top_k: int = _f(10, "distinct candidates re-verified with the physics", "count", ge=1,
                    le=200)
    min_distance: float = _f(0.05, "candidates this far apart (unit cube, inf-norm)", "-",
                             ge=0, le=1)
    prescreen: int = _f(20000, "LHS candidates checked against the static spec (exact, cheap) "
                        "before the trials; the feasible ones are scored on the surrogate",
                        "count", ge=0, le=1_000_000)
    prescreen_scored: int = _f(60, "of the statically feasible prescreen candidates, how "
                               "many the surrogate scores", "count", ge=0, le=100_000)
    enqueue: int = _f(10, "the best prescreened candidates that start the study", "count",
                      ge=0, le=10_000)
    sweep_max_parameters: int = _f(2, "a search of this many parameters or fewer is a grid "
                                   "sweep, not an Optuna study", "count", ge=0, le=3)
    sweep_points: int = _f(41, "grid points per swept parameter", "count", ge=3, le=401)
    static_margin_pct: float = _f(1.0, "design margin of the search: its static constraints "
                                  "use the regulation and cracking-pressure bands narrowed "
                                  "by this % of the reference's value at each end (about one "
                                  "standard deviation of the default tolerances); the "
                                  "verification judges against [spec] itself", "%", ge=0,
                                  le=20)
    min_yield: float = _f(0.95, "the drawing's function yield to reach: the recommendation "
                          "rounded to its manufacturing resolution ([tolerances] resolution) "
                          "and built yield_samples times within [tolerances], each through "
                          "the physics (static spec over the installation, opening "
                          "transient); the next candidate is drawn when it falls short", "-",
                          ge=0, le=1)
    yield_samples: int = _f(200, "physics samples of the drawing's function yield", "count",
                            ge=10, le=100_000)
    robustness_samples: int = _f(64, "random installations of [installation] with a "
                                 "tolerance draw and a random operating point, run with the "
                                 "physics for each design whose worst case over the "
                                 "installation is searched (the same draws for every "
                                 "design; 0 = the adversarial search alone)", "count", ge=0,
                                 le=100_000)
    append_verified: bool = _f(True, "add the verified points to the training dataset "
                               "(--no-append)", "bool")

    @field_validator("flow_lpm", "fluid_temp_c", "ripple_freq_hz", "bulk_modulus_mpa",
                     "ripple_pct")
    @classmethod
    def _in_design_range(cls, v, info):
        for x in v:
            try:
                Design(**{info.field_name: float(x)})
            except ValueError as exc:
                raise ValueError(str(exc)) from None
        return tuple(float(x) for x in v)

    @field_validator("parameters")
    @classmethod
    def _known_parameters(cls, v):
        from rom.design import NUMERIC_FIELDS, with_suggestions

        bad = [p for p in v if p not in NUMERIC_FIELDS]
        if bad:
            raise ValueError(f"unknown parameter(s) {with_suggestions(bad, NUMERIC_FIELDS)}")
        from studies.installation import role_error

        roles = [role_error(p) for p in v if role_error(p)]
        if roles:
            raise ValueError("; ".join(roles))
        clash = sorted(set(v) & set(ENVELOPE_FIELDS))
        if clash:
            raise ValueError(f"{clash} are envelope fields, not searched parameters")
        if len(set(v)) != len(v):
            raise ValueError("a parameter is listed twice")
        return v

    @field_validator("ranges")
    @classmethod
    def _ranges(cls, v):
        for k, (lo, hi) in v.items():
            if not lo < hi:
                raise ValueError(f"range of {k} [{lo:g}, {hi:g}]: lo must be below hi")
        return v

    @field_validator("objective")
    @classmethod
    def _objective(cls, v):
        from studies.search.objective import parse_objective

        parse_objective(v, ValueError)
        return v

    def cross_check(self, cfg):
        """A searched parameter must be a sampled range of [space]: the surrogate knows only
        those. The default list leaves out what [space] holds fixed (a value, not a range);
        a list given explicitly must hold. (Another valve type's search is
        studies.valve_search's: none of this.)

        Parameters
        ----------
        cfg : Config
            The loaded config (its [dataset] and [space]).

        Returns
        -------
        SearchConfig or None
            A copy with the default list cut to the sampled ranges, or None when nothing changes.

        Raises
        ------
        ConfigError
            A parameter given explicitly that is not a sampled range of [space].
        """
        if cfg.dataset.valve != "poppet":
            return None
        bad = [p for p in self.parameters if p not in cfg.space.ranges]
        if bad and "parameters" not in self.model_fields_set:
            kept = tuple(p for p in self.parameters if p in cfg.space.ranges)
            if kept:
                return self.model_copy(update={"parameters": kept})
        if bad:
            raise ConfigError(f"[search] parameters {bad} are not sampled ranges of [space] "
                              f"(the surrogate knows only those); sampled: {cfg.space.names}")
        return None

    @property
    def envelope(self) -> Envelope:
        return Envelope(self.flow_lpm, self.fluid_temp_c, self.ripple_freq_hz,
                        self.bulk_modulus_mpa, self.ripple_pct)

    def problem_key(self, extra: dict | None = None) -> str:
        """What decides the objective landscape (with the spec's limits in `extra`): a study
        resumes only under the same key.

        Parameters
        ----------
        extra : dict, optional
            More of what decides it (the spec's limits, the installation ...).

        Returns
        -------
        str
            16 hex digits of a SHA-256 of the settings, less those that do not change the
            landscape (study name, trials, storage, top_k, the verification's settings).
        """
        keep = {k: v for k, v in self.model_dump().items()
                if k not in ("study", "n_trials", "storage", "top_k", "min_distance",
                             "robustness_samples", "append_verified", "min_yield",
                             "yield_samples")}
        keep.update(extra or {})
        return hashlib.sha256(json.dumps(keep, sort_keys=True, default=str).encode()
                              ).hexdigest()[:16]


def search_config(cfg, overrides: dict | None = None) -> SearchConfig:
    """[search] of the config with `overrides` (None values ignored), checked against the
    trained design space: a searched parameter must be a sampled range of [space].

    Parameters
    ----------
    cfg : Config
        The loaded config.
    overrides : dict, optional
        [search] keys to replace (command-line options); a None value keeps the config's.

    Returns
    -------
    SearchConfig
        The section with the overrides.

    Raises
    ------
    ConfigError
        An override that is not valid, or a searched parameter that [space] does not sample.

    Examples
    --------
    >>> from rom.config import load_config
    >>> from studies.search.config import search_config
    >>> sc = search_config(load_config(), {"n_trials": 50, "seed": None})  # doctest: +SKIP
    >>> sc.n_trials, sc.seed  # doctest: +SKIP
    (50, 0)
    """
    changes = {k: v for k, v in (overrides or {}).items() if v is not None}
    sc = cfg.search.replace(**changes) if changes else cfg.search
    sc.cross_check(cfg)
    return sc


__all__ = ["GEOMETRY", "Envelope", "SearchConfig", "envelope_from", "search_config"]
