"""The spec resolved to numbers for one job: the reference design's figures (rated inlet
pressure, cracking pressure, opening transient, worst noise over the envelope) turned into
the limits a design is judged by."""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace

import numpy as np

from rom.design import Design
from rom.errors import SpecError
from rom.evaluation import evaluate
from rom.physics.function import cracking_pressure
from rom.physics.params import model_params
from rom.transient import opening_transient
from studies.common import Envelope, as_design, at_points, design_rows
from studies.spec.config import SpecConfig


@dataclass(frozen=True)
class SpecLimits:
    """Numbers of the spec (MPa, %, ms, dB); NaN where a figure is not asked for.

    Attributes
    ----------
    spec : SpecConfig
        The [spec] they were resolved from.
    reference : Design
        The reference design the relative limits are taken on.
    reference_label : str
        Its name in reports (``"nominal"``, ``"base"`` or the file's stem).
    p_in_ref_mpa : float
        The reference's steady inlet pressure at rated flow and temperature, MPa.
    p_in_lo_mpa, p_in_hi_mpa : float
        The regulation band, MPa.
    crack_ref_mpa : float
        The reference's cracking pressure, MPa.
    crack_lo_mpa, crack_hi_mpa : float
        The cracking-pressure band, MPa.
    overshoot_ref_pct : float
        The reference's opening overshoot, %.
    settling_ref_ms : float
        The reference's opening settling time, ms.
    noise_ref_db : float
        The reference's worst OASPL proxy over the envelope, dB.
    pulsation_ref_mpa : float
        Its worst inlet pulsation (p_in peak-to-peak), MPa.
    impacts_ref : float
        Its most impacts in a window.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.spec.config import SpecConfig
    >>> from studies.spec.limits import resolve
    >>> limits = resolve(SpecConfig(transient=False), Design())
    >>> round(limits.p_in_lo_mpa / limits.p_in_ref_mpa, 6)  # -15 % of the reference's
    0.85
    """

    spec: SpecConfig
    reference: Design
    reference_label: str
    p_in_ref_mpa: float  # the reference at rated flow and temperature
    p_in_lo_mpa: float
    p_in_hi_mpa: float
    crack_ref_mpa: float
    crack_lo_mpa: float
    crack_hi_mpa: float
    overshoot_ref_pct: float = float("nan")
    settling_ref_ms: float = float("nan")
    noise_ref_db: float = float("nan")  # the reference's worst OASPL proxy over the envelope
    pulsation_ref_mpa: float = float("nan")  # its worst inlet pulsation (peak-to-peak)
    impacts_ref: float = float("nan")  # its most impacts in a window

    @property
    def rated_flow_lpm(self) -> float:
        return self.spec.rated_flow_lpm

    @property
    def rated_temp_c(self) -> float:
        return self.spec.rated_temp_c

    @property
    def overshoot_max_pct(self) -> float:
        return self.spec.overshoot_max_pct or self.overshoot_ref_pct

    @property
    def settling_max_ms(self) -> float:
        return self.spec.settling_ratio_max * self.settling_ref_ms

    @property
    def noise_limit_db(self) -> float:
        if self.spec.noise_limit_db > 0:
            return self.spec.noise_limit_db
        return self.noise_ref_db - self.spec.noise_below_reference_db

    @property
    def pulsation_limit_mpa(self) -> float:
        return self.spec.pulsation_max_mpa or self.pulsation_ref_mpa

    @property
    def impacts_limit(self) -> float:
        return float(self.spec.impacts_max) if self.spec.impacts_max >= 0 else \
            self.impacts_ref

    def with_noise_reference(self, worst_db: float) -> SpecLimits:
        """The limits with the reference's worst noise set.

        Parameters
        ----------
        worst_db : float
            The reference's worst OASPL proxy over the envelope, dB.

        Returns
        -------
        SpecLimits
            A copy with `noise_ref_db` set (a relative noise limit follows from it).
        """
        return replace(self, noise_ref_db=float(worst_db))

    def with_reference_figures(self, figures: dict) -> SpecLimits:
        """The limits taken on the reference's physics over the envelope
        (reference_figures): its worst noise, pulsation and impacts.

        Parameters
        ----------
        figures : dict
            ``noise_db`` (dB), ``pulsation_mpa`` (MPa) and ``impacts``.

        Returns
        -------
        SpecLimits
            A copy with `noise_ref_db`, `pulsation_ref_mpa` and `impacts_ref` set.
        """
        return replace(self, noise_ref_db=figures["noise_db"],
                       pulsation_ref_mpa=figures["pulsation_mpa"],
                       impacts_ref=figures["impacts"])

    def rows(self) -> list[dict]:
        """The requirements as a table: requirement, limit, from (how it was derived).

        Returns
        -------
        list of dict
            One per requirement asked for: ``requirement``, ``limit`` and ``from`` (text).
        """
        s = self.spec
        ref = self.reference_label
        band = ("absolute" if s.p_in_min_mpa or s.p_in_max_mpa else
                f"+-{s.regulation_pct:g} % of {ref}'s {self.p_in_ref_mpa:.3f} MPa at "
                f"{s.rated_flow_lpm:g} L/min, {s.rated_temp_c:g} degC")
        out = [
            {"requirement": "regulation", "limit": f"p_in {self.p_in_lo_mpa:.3f}-"
             f"{self.p_in_hi_mpa:.3f} MPa at every envelope point", "from": band},
            {"requirement": "stroke reserve", "limit": f"1 - x_eq/X >= "
             f"{s.stroke_reserve_min:g} at {s.rated_flow_lpm:g} L/min, every temperature",
             "from": "[spec] stroke_reserve_min"},
            {"requirement": "cracking pressure", "limit": f"{self.crack_lo_mpa:.3f}-"
             f"{self.crack_hi_mpa:.3f} MPa", "from": f"+-{s.cracking_pct:g} % of {ref}'s "
             f"{self.crack_ref_mpa:.3f} MPa"},
        ]
        if s.transient:
            out.append({"requirement": "opening transient", "limit":
                        f"overshoot <= {self.overshoot_max_pct:.0f} %, settled within "
                        f"{self.settling_max_ms:.1f} ms",
                        "from": f"{ref}: {self.overshoot_ref_pct:.0f} %, "
                        f"{self.settling_ref_ms:.1f} ms; x{s.settling_ratio_max:g}"})
        if s.dynamic_regulation:
            out.append({"requirement": "regulation while running", "limit":
                        "time-mean p_in of both attractors in the band at every envelope "
                        "point", "from": "[spec] dynamic_regulation"})
        if np.isfinite(self.pulsation_limit_mpa):
            out.append({"requirement": "inlet pulsation", "limit": f"p_in peak-to-peak <= "
                        f"{self.pulsation_limit_mpa:.3f} MPa at every envelope point",
                        "from": "[spec] pulsation_max_mpa" if s.pulsation_max_mpa else
                        f"{ref}'s worst over the envelope"})
        if np.isfinite(self.impacts_limit):
            out.append({"requirement": "impacts", "limit": f"seat and stop impacts <= "
                        f"{self.impacts_limit:.0f} per window (0.1 s by default) at every envelope "
                        "point",
                        "from": "[spec] impacts_max" if s.impacts_max >= 0 else
                        f"{ref}'s worst over the envelope"})
        if np.isfinite(self.noise_limit_db):
            src = ("[spec] noise_limit_db" if s.noise_limit_db > 0 else
                   f"{s.noise_below_reference_db:g} dB under {ref}'s "
                   f"{self.noise_ref_db:.1f} dB")
            out.append({"requirement": "quiet", "limit": f"worst OASPL proxy <= "
                        f"{self.noise_limit_db:.1f} dB over the envelope", "from": src})
        out.append({"requirement": "no hard excitation", "limit":
                    f"predicted P(hard) <= {s.p_hard_max:g}; verified: at no point",
                    "from": "[spec] p_hard_max"})
        if s.require_stable:
            out.append({"requirement": "linearly stable", "limit": f"margin > {s.m_min:g} "
                        "at every point", "from": "[spec] require_stable"})
        return out


def reference_of(spec: SpecConfig, base=None) -> tuple[Design, str]:
    """The reference design and its label: spec.reference when it names a file, else `base`
    (given when the caller judges by its base design: a retrofit), else the nominal.

    Parameters
    ----------
    spec : SpecConfig
        The [spec] (its ``reference``).
    base : Design, dict or path, optional
        The caller's base design.

    Returns
    -------
    design : Design
        The reference.
    label : str
        The file's stem, ``"base"`` (a base other than the nominal) or ``"nominal"``.

    Raises
    ------
    InvalidDesignError
        A reference file or base with an invalid value.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.spec.config import SpecConfig
    >>> from studies.spec.limits import reference_of
    >>> reference_of(SpecConfig(), Design(seat_diameter_mm=4.5))[1]
    'base'
    """
    if spec.reference != "nominal":
        from pathlib import Path

        return as_design(spec.reference, "[spec] reference"), Path(spec.reference).stem
    if base is not None:
        d = as_design(base, "base design")
        return d, ("base" if d != Design() else "nominal")
    return Design(), "nominal"


def rated(design: Design, spec: SpecConfig) -> Design:
    """`design` at the spec's rated flow and temperature.

    Parameters
    ----------
    design : Design
        The design.
    spec : SpecConfig
        The [spec] (``rated_flow_lpm``, ``rated_temp_c``).

    Returns
    -------
    Design
        A copy with ``flow_lpm`` and ``fluid_temp_c`` replaced.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.spec.config import SpecConfig
    >>> from studies.spec.limits import rated
    >>> rated(Design(), SpecConfig(rated_flow_lpm=9.0)).flow_lpm
    9.0
    """
    return design.replace(flow_lpm=spec.rated_flow_lpm, fluid_temp_c=spec.rated_temp_c)


def resolve(spec: SpecConfig, base=None, env: Envelope | None = None, transient: bool = True,
            noise: bool = False, **evaluate_options) -> SpecLimits:
    """The limits of `spec` on its reference (see reference_of). transient: run the
    reference's opening transient (when spec.transient); noise: the reference's worst noise
    over `env` through the physics (when the noise limit is relative).

    Parameters
    ----------
    spec : SpecConfig
        The [spec].
    base : Design, dict or path, optional
        The caller's base design (`reference_of`).
    env : Envelope, optional
        The envelope of the reference's noise; None: no noise figures.
    transient : bool
        Run the reference's opening transient (where ``spec.transient``).
    noise : bool
        Run the reference's physics over `env` for its worst noise, pulsation and impacts.
    **evaluate_options
        Passed to `rom.evaluate` (``method`` also picks the transient's integrator).

    Returns
    -------
    SpecLimits
        The limits (NaN for the figures not run).

    Raises
    ------
    SpecError
        The reference has no equilibrium at the rated point, or its opening transient does
        not settle.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.spec.config import SpecConfig
    >>> from studies.spec.limits import resolve
    >>> limits = resolve(SpecConfig(transient=False), Design())
    >>> limits.reference_label, limits.p_in_lo_mpa < limits.p_in_ref_mpa < limits.p_in_hi_mpa
    ('nominal', True)
    """
    ref, label = reference_of(spec, base)
    p_ref = float(evaluate(rated(ref, spec), simulate=False)["p_in_mpa"].iloc[0])
    if not np.isfinite(p_ref):
        raise SpecError(f"the reference design {label} has no equilibrium at the rated point")
    lo = spec.p_in_min_mpa or p_ref * (1 - spec.regulation_pct / 100)
    hi = spec.p_in_max_mpa or p_ref * (1 + spec.regulation_pct / 100)
    crack = float(cracking_pressure(model_params(design_rows(ref).iloc[[0]].to_dict("list")))[0]
                  / 1e6)
    tol = spec.cracking_pct / 100
    limits = SpecLimits(spec, ref, label, p_ref, lo, hi, crack, crack * (1 - tol),
                        crack * (1 + tol))
    if transient and spec.transient:
        f = _reference_transient(rated(ref, spec), evaluate_options.get("method", "fast"))
        limits = replace(limits, overshoot_ref_pct=f[0], settling_ref_ms=f[1])
    if noise and env is not None:
        limits = limits.with_reference_figures(reference_figures(ref, env, **evaluate_options))
    return limits


@functools.lru_cache(maxsize=16)
def _reference_transient(design: Design, method: str = "fast") -> tuple[float, float]:
    f = opening_transient(design, method=method).figures.iloc[0]
    if f["status"] != "ok" or not f["settled"]:
        raise SpecError(f"the reference design's opening transient does not settle "
                         f"({f['status']}): give [spec] overshoot_max_pct and another "
                         "reference")
    return float(f["overshoot_pct"]), float(f["settling_ms"])


def reference_noise_db(design: Design, env: Envelope, **evaluate_options) -> float:
    """The worst OASPL proxy (both attractors) of `design` over the envelope (physics).

    Parameters
    ----------
    design : Design
        The design.
    env : Envelope
        The envelope.
    **evaluate_options
        Passed to `rom.evaluate`.

    Returns
    -------
    float
        The worst OASPL proxy, dB.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.common import Envelope
    >>> env = Envelope(flow_lpm=(7.0,), fluid_temp_c=(40.0,), ripple_freq_hz=(600.0,))
    >>> from studies.spec.limits import reference_noise_db
    >>> isinstance(reference_noise_db(Design(), env), float)
    True
    """
    return reference_figures(design, env, **evaluate_options)["noise_db"]


def reference_figures(design: Design, env: Envelope, **evaluate_options) -> dict:
    """The physics of `design` over the envelope: its worst noise (noise_db, both
    attractors), its worst inlet pulsation (pulsation_mpa) and most impacts in a window.

    Parameters
    ----------
    design : Design
        The design.
    env : Envelope
        The envelope.
    **evaluate_options
        Passed to `rom.evaluate` (the result is cached per design, envelope and options).

    Returns
    -------
    dict
        ``noise_db`` (dB), ``pulsation_mpa`` (MPa) and ``impacts`` (float).

    Examples
    --------
    >>> from rom import Design
    >>> from studies.common import Envelope
    >>> env = Envelope(flow_lpm=(7.0,), fluid_temp_c=(40.0,), ripple_freq_hz=(600.0,))
    >>> from studies.spec.limits import reference_figures
    >>> sorted(reference_figures(Design(), env))
    ['impacts', 'noise_db', 'pulsation_mpa']
    """
    return dict(_reference_figures(design, env, tuple(sorted(evaluate_options.items()))))


@functools.lru_cache(maxsize=16)
def _reference_figures(design: Design, env: Envelope, options: tuple) -> tuple:
    rows = evaluate(at_points(design_rows(design), env.points()).drop(columns="design_index"),
                    **dict(options))
    from studies.spec.dynamic import worst_impacts, worst_pulsation

    return (("noise_db", float(rows["oaspl_worst_db"].max())),
            ("pulsation_mpa", float(np.nanmax(worst_pulsation(rows)))),
            ("impacts", float(np.nanmax(worst_impacts(rows)))))


__all__ = ["SpecLimits", "reference_of", "rated", "resolve", "reference_noise_db",
           "reference_figures"]
