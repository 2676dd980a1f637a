"""The design-search problem: the operating envelope, the searched geometry, the objective and
its constraints (the [search] section of the config)."""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
from dataclasses import dataclass

import pandas as pd

from data_gen.config import Config, ConfigError, typed_section
from rom.design import Design

GEOMETRY = ("orifice_diameter_mm", "seat_diameter_mm", "cone_half_angle_deg",
            "spool_diameter_mm", "spool_mass_g", "spring_rate_n_per_mm", "spring_preload_mm",
            "max_stroke_mm", "radial_clearance_um", "guide_length_mm", "damping_length_mm",
            "inlet_volume_cm3")
ENVELOPE_FIELDS = ("flow_lpm", "fluid_temp_c", "ripple_freq_hz")


@dataclass(frozen=True)
class Envelope:
    """Operating points: the full grid of the listed values (other fields nominal)."""

    flow_lpm: tuple = (2.0, 4.5, 7.0, 9.5, 12.0)
    fluid_temp_c: tuple = (0.0, 40.0, 80.0)
    ripple_freq_hz: tuple = (400.0, 600.0, 800.0)

    def points(self) -> pd.DataFrame:
        grid = itertools.product(self.flow_lpm, self.fluid_temp_c, self.ripple_freq_hz)
        return pd.DataFrame(list(grid), columns=list(ENVELOPE_FIELDS))

    @property
    def n(self) -> int:
        return len(self.flow_lpm) * len(self.fluid_temp_c) * len(self.ripple_freq_hz)


def envelope_from(envelope, base: Envelope | None = None, error=ConfigError) -> Envelope:
    """An Envelope, or {"flow_lpm": [...], ...} (missing keys from `base`, default the
    built-in envelope); unknown keys, empty lists, non-numbers and values a Design rejects
    are `error`s naming them."""
    import numpy as np

    from rom.design import with_suggestions

    if isinstance(envelope, Envelope):
        return envelope
    if not isinstance(envelope, dict):
        raise error(f"envelope must be an Envelope or a dict of {list(ENVELOPE_FIELDS)}, "
                    f"got {type(envelope).__name__}")
    bad = [k for k in envelope if k not in ENVELOPE_FIELDS]
    if bad:
        raise error(f"envelope key(s) {with_suggestions(bad, ENVELOPE_FIELDS)} unknown; "
                    f"valid keys: {list(ENVELOPE_FIELDS)}")
    out = {k: getattr(base or Envelope(), k) for k in ENVELOPE_FIELDS}
    for k, v in envelope.items():
        vals = np.atleast_1d(np.asarray(v, dtype=object))
        if vals.size == 0 or not all(isinstance(x, (int, float, np.number))
                                     and not isinstance(x, bool) and np.isfinite(x)
                                     for x in vals):
            raise error(f"envelope {k} = {v!r} must be a non-empty list of numbers")
        for x in vals:
            try:
                Design(**{k: float(x)})
            except ValueError as exc:
                raise error(f"envelope {k}: {exc}") from None
        out[k] = tuple(float(x) for x in vals)
    return Envelope(**out)


@dataclass(frozen=True)
class SearchConfig:
    study: str = ""  # "" = "<model>-<champion version>"
    n_trials: int = 200
    seed: int = 0
    storage: str = ""  # "" = JournalStorage file under $ARTIFACTS_DIR/studies/
    parameters: tuple = GEOMETRY  # searched, over the dataset's ranges
    flow_lpm: tuple = Envelope.flow_lpm
    fluid_temp_c: tuple = Envelope.fluid_temp_c
    ripple_freq_hz: tuple = Envelope.ripple_freq_hz
    objective: str = "oaspl"  # "oaspl" (both attractors) | "band:LO-HI" Hz (issue #16)
    objective_quantile: float = 1.0  # 1.0 = the worst level over the envelope
    m_min: float = 0.05  # stability margin >= m_min at every envelope point
    p_hard_max: float = 0.2  # predicted P(hard excitation) <= this at every envelope point
    margin_source: str = "rom"  # "rom" (exact linearization) | "surrogate" (mean - k std)
    k_std: float = 2.0
    rated_flow_lpm: float = 7.0  # where the inlet pressure is specified
    p_in_min_mpa: float = 0.0  # 0 = no bound
    p_in_max_mpa: float = 0.0  # 0 = no bound
    multi_objective: bool = False  # noise proxy against inlet pressure drop: a Pareto front
    top_k: int = 10  # distinct feasible designs re-verified with the physics
    min_distance: float = 0.05  # distinct: this far apart in the unit cube of the parameters
    prescreen: int = 2000  # surrogate-scored LHS candidates; the best start the study (0 = off)
    enqueue: int = 10  # how many of them are enqueued
    min_yield: float = 0.0  # > 0: recommend only candidates whose predicted tolerance yield
    #   ([tolerances] table, [analyses] limits) is at least this (0 = off)
    yield_samples: int = 200  # Monte Carlo samples per candidate for min_yield

    @property
    def envelope(self) -> Envelope:
        return Envelope(tuple(self.flow_lpm), tuple(self.fluid_temp_c),
                        tuple(self.ripple_freq_hz))

    def problem_key(self) -> str:
        """What decides the objective landscape: a study resumes only under the same key."""
        keep = {k: v for k, v in dataclasses.asdict(self).items()
                if k not in ("study", "n_trials", "storage", "top_k", "min_distance")}
        return hashlib.sha256(json.dumps(keep, sort_keys=True).encode()).hexdigest()[:16]


_LISTS = ("parameters", "flow_lpm", "fluid_temp_c", "ripple_freq_hz")


def search_config(cfg: Config, overrides: dict | None = None) -> SearchConfig:
    raw = dict(cfg.extra.get("search", {}))
    raw.update({k: v for k, v in (overrides or {}).items() if v is not None})
    for k in _LISTS:
        if k in raw:
            if not isinstance(raw[k], (list, tuple)) or not raw[k]:
                raise ConfigError(f"[search] {k} must be a non-empty list, got {raw[k]!r}")
            raw[k] = tuple(float(v) if k != "parameters" else v for v in raw[k])
    sc = typed_section("search", SearchConfig, raw)
    bad = [p for p in sc.parameters if p not in cfg.space.ranges]
    if bad:
        raise ConfigError(f"[search] parameters {bad} are not sampled ranges of [space] "
                          f"(the surrogate knows only those); sampled: {cfg.space.names}")
    clash = set(sc.parameters) & set(ENVELOPE_FIELDS)
    if clash:
        raise ConfigError(f"[search] parameters {sorted(clash)} are envelope fields")
    if sc.margin_source not in ("rom", "surrogate"):
        raise ConfigError(f"[search] margin_source = {sc.margin_source!r} must be 'rom' or "
                          "'surrogate'")
    if not 0 <= sc.p_hard_max <= 1:
        raise ConfigError(f"[search] p_hard_max = {sc.p_hard_max} must be in [0, 1]")
    from studies.search.objective import parse_objective

    parse_objective(sc.objective, ConfigError)
    if not 0 < sc.objective_quantile <= 1:
        raise ConfigError(f"[search] objective_quantile = {sc.objective_quantile} must be in "
                          "(0, 1]")
    if not 0 <= sc.min_yield <= 1:
        raise ConfigError(f"[search] min_yield = {sc.min_yield} must be in [0, 1]")
    if sc.yield_samples < 10:
        raise ConfigError(f"[search] yield_samples = {sc.yield_samples} must be at least 10")
    if sc.n_trials < 1 or sc.top_k < 1:
        raise ConfigError("[search] n_trials and top_k must be at least 1")
    for k in ENVELOPE_FIELDS:
        for v in getattr(sc, k):
            try:
                Design(**{k: v})
            except ValueError as exc:
                raise ConfigError(f"[search] {k}: {exc}") from None
    return sc
