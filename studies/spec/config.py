"""The [spec] section: what a design must do to be a working valve (docs/physics.md §6), and the
limits every search and analysis judges it by. Relative limits are taken on a reference
design (the nominal, unless `reference` names another, or a retrofit's --base)."""

from __future__ import annotations

from typing import ClassVar

from rom.config.section import Section
from rom.config.section import key as _f


class SpecConfig(Section):
    """What a design must do to be a working valve (docs/physics.md §6), read by the search and
    every analysis; relative limits are taken on the reference design.

    Attributes
    ----------
    reference : str
        The design relative limits are taken on: ``"nominal"`` or a design file (.toml).
    rated_flow_lpm : float
        Rated flow, L/min, in (0, 100].
    rated_temp_c : float
        Rated temperature, degC, 0 to 100.
    regulation_pct : float
        Half-width of the regulation band, % of the reference's rated p_in, in (0, 100].
    p_in_min_mpa, p_in_max_mpa : float
        Absolute bounds of the band instead, MPa (0: from regulation_pct).
    stroke_reserve_min : float
        Least ``1 - x_eq / stroke`` at rated flow, in [0, 1).
    cracking_pct : float
        Half-width of the cracking-pressure band, % of the reference's, in (0, 100].
    transient : bool
        Check the opening transient where the physics verifies.
    overshoot_max_pct : float
        Most opening overshoot, % (0: no worse than the reference's).
    settling_ratio_max : float
        Most settling time, times the reference's.
    noise_limit_db : float
        Absolute limit on the worst OASPL proxy, dB (0: relative).
    noise_below_reference_db : float
        The relative limit: this far under the reference's worst, dB.
    dynamic_regulation : bool
        Also require the time-mean p_in of both attractors in the band.
    pulsation_max_mpa : float
        Most inlet pulsation (peak-to-peak), MPa (0: no worse than the reference's).
    impacts_max : int
        Most seat and stop impacts per window (-1: no more than the reference's).
    p_hard_max : float
        Most predicted probability of hard excitation, 0 to 1.
    require_stable : bool
        Also require the linear margin above `m_min` at every point.
    m_min : float
        The margin `require_stable` asks for, -1 to 1.

    Examples
    --------
    >>> from studies.spec.config import SpecConfig
    >>> spec = SpecConfig.parse({"regulation_pct": 10.0})
    >>> spec.regulation_pct, spec.rated_flow_lpm, spec.reference
    (10.0, 7.0, 'nominal')
    """

    section: ClassVar[str] = "spec"
    order: ClassVar[int] = 30
    moved: ClassVar[dict[str, str]] = {}

    reference: str = _f("nominal", "the design the relative limits are taken on: 'nominal' "
                        "or a design file (.toml); a retrofit search (--vary) takes its base "
                        "unless --reference names one", "name")
    rated_flow_lpm: float = _f(7.0, "rated flow: the regulation band's centre, the stroke "
                               "reserve and the opening transient are read here", "L/min",
                               gt=0, le=100)
    rated_temp_c: float = _f(40.0, "temperature of the rated pressure and of the opening "
                             "transient", "degC", ge=0, le=100)
    regulation_pct: float = _f(15.0, "steady inlet pressure within +-this % of the "
                               "reference's at rated flow and temperature, at every envelope "
                               "point", "%", gt=0, le=100)
    p_in_min_mpa: float = _f(0.0, "absolute lower bound of the regulation band instead "
                             "(0 = from regulation_pct)", "MPa", ge=0, le=100)
    p_in_max_mpa: float = _f(0.0, "absolute upper bound of the regulation band instead "
                             "(0 = from regulation_pct)", "MPa", ge=0, le=100)
    stroke_reserve_min: float = _f(0.10, "1 - x_eq / stroke at rated flow, at every "
                                   "envelope temperature, at least this (on the stop: <= 0)",
                                   "-", ge=0, lt=1)
    cracking_pct: float = _f(10.0, "cracking pressure p_t + K x0 / A1 within +-this % of the "
                             "reference's", "%", gt=0, le=100)
    transient: bool = _f(True, "check the opening transient (0 -> rated flow in 1 ms, ripple "
                         "off) where the physics verifies: search verification, check, "
                         "compare", "bool")
    overshoot_max_pct: float = _f(0.0, "opening-transient overshoot at most this (0 = no "
                                  "worse than the reference's)", "%", ge=0, le=10000)
    settling_ratio_max: float = _f(1.5, "opening-transient settling time at most this times "
                                   "the reference's", "-", gt=0, le=100)
    noise_limit_db: float = _f(0.0, "absolute limit on the worst OASPL proxy over the envelope "
                               "(0 = relative: noise_below_reference_db)", "dB(A) proxy",
                               ge=0, le=200)
    noise_below_reference_db: float = _f(20.0, "quiet = the worst OASPL proxy at least this "
                                         "far under the reference's worst over the envelope "
                                         "(the proxy is meaningful as a difference)",
                                         "dB", ge=0, le=200)
    dynamic_regulation: bool = _f(True, "regulation as a bench sees it, where the physics "
                                  "runs: the time-mean p_in of both attractors within the "
                                  "regulation band at every envelope point, still or "
                                  "oscillating", "bool")
    pulsation_max_mpa: float = _f(0.0, "inlet pulsation (p_in peak-to-peak, both "
                                  "attractors) at most this at every envelope point (0 = no "
                                  "worse than the reference's worst over the envelope)", "MPa",
                                  ge=0, le=100)
    impacts_max: int = _f(-1, "seat and stop impacts per window of the run from rest (0.1 s "
                          "by default; the released run's count scaled to it) at "
                          "most this at every envelope point (-1 = no more than the "
                          "reference's worst over the envelope)", "count", ge=-1,
                          le=1_000_000)
    p_hard_max: float = _f(0.2, "hard excitation: predicted P(hard) at most this at every "
                           "envelope point (search, tolerance); verified: never", "-",
                           ge=0, le=1)
    require_stable: bool = _f(False, "also require the linear margin above m_min at every "
                              "envelope point (with the function held, few designs can; the "
                              "self-excited points are always counted)", "bool")
    m_min: float = _f(0.0, "the margin require_stable asks for", "-", ge=-1, le=1)


def spec_config(cfg) -> SpecConfig:
    """[spec] of a loaded config.

    Parameters
    ----------
    cfg : Config
        A loaded config.

    Returns
    -------
    SpecConfig
        Its [spec] section.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> from studies.spec.config import SpecConfig, spec_config
    >>> spec_config(SimpleNamespace(spec=SpecConfig())).noise_below_reference_db
    20.0
    """
    return cfg.spec


__all__ = ["SpecConfig", "spec_config"]
