"""The design-search problem: the searched parameters over their trained ranges, the rest
held at a base design, every candidate judged at every envelope point.

Formulation: minimize the risk over the installation of the worst noise over the envelope
(both attractors) subject to the functional spec (regulation band at every point and tank
pressure, stroke reserve at rated flow, cracking pressure: the exact equilibrium, cheap; the
opening transient: one physics run per candidate) and the hard-excitation threshold (the
surrogate's P(hard) at every point). Linear stability at every point is not required by
default: with the function held, hardly any design of the space has it (none of 6,000
random ones); self-excited points are counted and reported, and they count in the noise."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd

from rom.design import Design
from studies.common import at_points, design_rows
from studies.installation import InstallationBox, InstallationConfig
from studies.search.config import SearchConfig
from studies.search.objective import parse_objective
from studies.spec import SpecLimits, static_constraints
from studies.spec.robust import robust_static

INSTABILITY_MARGIN = 0.03  # the prescreen's ranking: margin shortfall below this
PENALTY_DB = 200.0  # objective of a candidate not scored (out of the static spec, invalid)


@dataclass(frozen=True)
class Problem:
    """The search's settings, its resolved spec, the base design and the searched ranges.

    Attributes
    ----------
    sc : SearchConfig
        The [search] settings (parameters, envelope, objective).
    limits : SpecLimits
        The resolved [spec] limits.
    base : Design
        The design the unsearched parameters come from.
    bounds : dict of str to (float, float)
        Searched parameter -> (lo, hi): the trained ranges, or the narrower [search] ranges
        where given (the parameter's unit).
    tolerances : dict
        The [tolerances] table: the random installation runs' and the yield's.
    box : InstallationBox
        The installation the design must hold over.
    inner : pandas.DataFrame
        The installation's risk set, a row per installation.
    installation_settings : InstallationConfig
        The [installation] section.
    """

    sc: SearchConfig
    limits: SpecLimits
    base: Design
    bounds: dict  # searched parameter -> (lo, hi), the trained ranges
    tolerances: dict  # the [tolerances] table: the random installation runs' and yield's
    box: InstallationBox = field(default_factory=InstallationBox)  # the installation
    inner: pd.DataFrame = field(default_factory=lambda: pd.DataFrame([{}]))  # its risk set
    installation_settings: InstallationConfig = field(default_factory=InstallationConfig)

    @property
    def robust_points(self) -> pd.DataFrame:
        """Every (flow, temperature) point of the envelope at every installation of the
        inner set, operating-major: what the surrogate's objective is taken over."""
        ops, inst = self.sc.envelope.steady_points(), self.inner
        left = ops.loc[ops.index.repeat(len(inst))].reset_index(drop=True)
        right = pd.concat([inst] * len(ops), ignore_index=True)
        return pd.concat([left, right], axis=1)

    def static(self, geometries: pd.DataFrame, limits: SpecLimits | None = None,
               with_text: bool = False) -> pd.DataFrame:
        """The static spec of every geometry at every static corner of the installation
        (the regulation band moves with the tank pressure; studies.spec.robust).

        Parameters
        ----------
        geometries : pandas.DataFrame
            The searched parameters, a row per candidate.
        limits : SpecLimits, optional
            The limits; default `search_limits` (narrowed by static_margin_pct).
        with_text : bool
            Add each failure in words.

        Returns
        -------
        pandas.DataFrame
            A row per geometry: ``static_ok``, ``p_in_min_mpa``, ``p_in_max_mpa`` and the other
            static figures of `robust_static`.
        """
        return robust_static(self.designs(geometries), self.sc.envelope,
                             limits or self.search_limits, self.box, with_text)

    @property
    def search_limits(self) -> SpecLimits:
        """The limits the search's static constraints use: the regulation and cracking bands
        narrowed by [search] static_margin_pct of the reference's values at each end, so
        that an optimum pushed onto a constraint keeps room for manufacturing tolerances."""
        lim, m = self.limits, self.sc.static_margin_pct / 100.0
        dp, dc = m * lim.p_in_ref_mpa, m * lim.crack_ref_mpa
        return replace(lim, p_in_lo_mpa=lim.p_in_lo_mpa + dp, p_in_hi_mpa=lim.p_in_hi_mpa - dp,
                       crack_lo_mpa=lim.crack_lo_mpa + dc, crack_hi_mpa=lim.crack_hi_mpa - dc)

    def designs(self, geometries: pd.DataFrame) -> pd.DataFrame:
        """Full design rows: the base design with the searched parameters of each row.

        Parameters
        ----------
        geometries : pandas.DataFrame
            The searched parameters, a row per candidate.

        Returns
        -------
        pandas.DataFrame
            A full design row per geometry, index 0..n-1.
        """
        g = geometries.reset_index(drop=True)
        rows = design_rows(self.base).loc[[0] * len(g)].reset_index(drop=True)
        for k in self.sc.parameters:
            rows[k] = g[k].to_numpy(float)
        return rows

    def envelope_frame(self, geometries: pd.DataFrame) -> pd.DataFrame:
        """Every geometry at every envelope point, candidate-major, with `candidate`.

        Parameters
        ----------
        geometries : pandas.DataFrame
            The searched parameters, a row per candidate.

        Returns
        -------
        pandas.DataFrame
            Design rows with the envelope point's columns and ``candidate`` (the geometry's row).
        """
        rows = at_points(self.designs(geometries), self.sc.envelope.points())
        return rows.rename(columns={"design_index": "candidate"})

    def constraints(self, scores: pd.DataFrame) -> pd.DataFrame:
        """Optuna constraint values per candidate (feasible when every one is <= 0).

        Parameters
        ----------
        scores : pandas.DataFrame
            What `score` gives (the static figures, ``max_p_hard``, ``min_margin``, and
            ``opening_violation`` when checked).

        Returns
        -------
        pandas.DataFrame
            A column per constraint (the static ones, ``p_hard``, ``opening``, and ``margin``
            when [spec] require_stable); NaN as 1000.
        """
        s = self.limits.spec
        c = pd.DataFrame(static_constraints(scores, self.search_limits), index=scores.index)
        c["p_hard"] = scores["max_p_hard"].to_numpy(float) - s.p_hard_max
        if "opening_violation" in scores.columns:
            c["opening"] = scores["opening_violation"].to_numpy(float)
        if s.require_stable:
            c["margin"] = s.m_min - scores["min_margin"].to_numpy(float)
        return c.fillna(1e3)

    def instability(self, geometries: pd.DataFrame) -> np.ndarray:
        """The exact linear analysis' cheap stand-in for the noise: the mean shortfall of the
        margin below INSTABILITY_MARGIN over the envelope's (flow, temperature) points (0
        for a design comfortably stable everywhere); what the prescreen ranks by.

        The points are taken at the installation's inlet-volume and bulk-modulus corners; a
        point without a margin counts 1.

        Parameters
        ----------
        geometries : pandas.DataFrame
            The searched parameters, a row per candidate.

        Returns
        -------
        numpy.ndarray
            The mean shortfall per geometry, >= 0.
        """
        from rom.evaluation import evaluate

        pts = self.sc.envelope.steady_points()
        corners = self.box.grid({**{k: (0.5,) for k in self.box.ranges},  # no effect
                                 "inlet_volume_cm3": (0.0, 1.0), "bulk_modulus_mpa": (0.0, 1.0)})
        pts = pts.loc[pts.index.repeat(len(corners))].reset_index(drop=True).join(
            pd.concat([corners] * len(pts), ignore_index=True))
        rows = at_points(self.designs(geometries), pts)
        m = evaluate(rows.drop(columns="design_index"), simulate=False)[
            "stability_margin"].to_numpy(float).reshape(len(geometries), len(pts))
        with np.errstate(invalid="ignore"):
            short = np.where(np.isfinite(m), np.maximum(INSTABILITY_MARGIN - m, 0.0), 1.0)
        return short.mean(axis=1)

    def score(self, wb, geometries: pd.DataFrame) -> pd.DataFrame:
        """The static spec of every geometry (exact), and the surrogate's objective, minimum
        margin and P(hard) over the envelope for the statically feasible ones (the others
        get PENALTY_DB: the surrogate is the expensive part).

        Parameters
        ----------
        wb : Workbench
            A loaded surrogate.
        geometries : pandas.DataFrame
            The searched parameters, a row per candidate.

        Returns
        -------
        pandas.DataFrame
            `static`'s columns plus ``objective_db`` (dB(A)), ``min_margin``, ``max_p_hard``,
            ``p_in_spread_mpa``, ``scored``, ``opening_violation``, ``violation`` (the sum of the
            positive constraint values) and ``feasible``.
        """
        static = self.static(geometries)
        n = len(geometries)
        objective = np.full(n, PENALTY_DB)
        margin = np.full(n, -1.0)
        p_hard = np.full(n, 1.0)
        spread = (static["p_in_max_mpa"] - static["p_in_min_mpa"]).to_numpy(float)
        todo = np.flatnonzero(static["static_ok"].to_numpy(bool))
        opening = np.full(n, np.nan)
        if todo.size:
            o, m, h = self._surrogate(wb, geometries.iloc[todo])
            objective[todo], margin[todo], p_hard[todo] = o, m, h
            opening[todo] = self.opening_violation(geometries.iloc[todo])
        out = static.assign(objective_db=objective, min_margin=margin, max_p_hard=p_hard,
                            p_in_spread_mpa=np.where(np.isfinite(spread), spread, 1e3),
                            scored=np.isin(np.arange(n), todo), opening_violation=opening)
        c = self.constraints(out)
        out["violation"] = c.clip(lower=0).sum(axis=1).to_numpy()
        out["feasible"] = (c <= 0).all(axis=1).to_numpy()
        return out

    def opening_violation(self, geometries: pd.DataFrame) -> np.ndarray:
        """The opening transient of each geometry (the physics: one 100 ms run at rated flow,
        cheap against the envelope) as a constraint value: the larger relative excess of the
        overshoot and the settling time over the spec's limits narrowed by
        static_margin_pct (1 where it does not settle; 0 when the spec checks none).

        Parameters
        ----------
        geometries : pandas.DataFrame
            The searched parameters, a row per candidate.

        Returns
        -------
        numpy.ndarray
            One value per geometry; <= 0 passes.
        """
        lim = self.limits
        if not lim.spec.transient or not np.isfinite(lim.overshoot_max_pct):
            return np.zeros(len(geometries))
        from studies.spec.check import transient_check

        t = transient_check(self.designs(geometries), lim)
        keep = 1 - self.sc.static_margin_pct / 100
        over = t["overshoot_pct"].to_numpy(float) / (keep * lim.overshoot_max_pct) - 1
        settle = t["settling_ms"].to_numpy(float) / (keep * lim.settling_max_ms) - 1
        with np.errstate(invalid="ignore"):
            v = np.fmax(over, np.where(t["settled"].to_numpy(bool), settle, 1.0))
        return np.where(np.isfinite(v), v, 1.0)

    def _surrogate(self, wb, geometries: pd.DataFrame):
        """Per geometry: the risk over the installation (inner set) of the noise quantile
        over the envelope's (flow, temperature) points, the least margin and the largest
        P(hard) anywhere."""
        sc = self.sc
        pts = self.robust_points
        n_pts, n_inst = len(pts), len(self.inner)
        objective = parse_objective(sc.objective)
        frame = at_points(self.designs(geometries), pts).drop(columns="design_index")
        pred = objective.predicted(wb, frame)
        noise = objective.from_prediction(pred, wb).reshape(-1, n_pts)
        p_hard = (pred["p_hard"].to_numpy(float).reshape(-1, n_pts).max(axis=1)
                  if "p_hard" in pred.columns else np.zeros(len(geometries)))
        if sc.margin_source == "rom":
            margin = pred["stability_margin_rom"].to_numpy(float)
        else:
            margin = (pred["stability_margin_mean"] - sc.k_std * pred["stability_margin_std"]
                      ).to_numpy(float)
        margin = margin.reshape(-1, n_pts)
        usable = np.isfinite(noise).all(axis=1) & np.isfinite(margin).all(axis=1)
        per_installation = np.quantile(noise.reshape(len(noise), -1, n_inst),
                                       sc.objective_quantile, axis=1)
        level = self.box.risk.reduce(per_installation)
        return (np.where(usable, level, PENALTY_DB), np.where(usable, margin.min(axis=1), -1.0),
                np.where(usable, p_hard, 1.0))


def quantile_over_points(values: np.ndarray, q: float) -> np.ndarray:
    """Quantile along axis 1 (q = 1: the max); NaN anywhere gives NaN.

    Parameters
    ----------
    values : numpy.ndarray
        Shape (designs, points).
    q : float
        The quantile, in (0, 1].

    Returns
    -------
    numpy.ndarray
        One value per design.

    Examples
    --------
    >>> import numpy as np
    >>> from studies.search.problem import quantile_over_points
    >>> quantile_over_points(np.array([[1.0, 3.0, 2.0]]), 1.0).tolist()
    [3.0]
    >>> quantile_over_points(np.array([[1.0, 3.0, 2.0]]), 0.5).tolist()
    [2.0]
    """
    return np.quantile(values, q, axis=1) if q < 1 else values.max(axis=1)


def baseline_designs(base: Design) -> dict[str, Design]:
    """The designs every search is measured against: the nominal 1.8 mm valve, the paper's
    2.5 mm one, and the search's base design when it is another.

    Parameters
    ----------
    base : Design
        The search's base design.

    Returns
    -------
    dict of str to Design
        ``nominal_1.8mm``, ``baseline_2.5mm`` and, when it is neither, ``base``.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.search.problem import baseline_designs
    >>> list(baseline_designs(Design()))
    ['nominal_1.8mm', 'baseline_2.5mm']
    >>> list(baseline_designs(Design(seat_diameter_mm=6.0)))[-1]
    'base'
    """
    out = {"nominal_1.8mm": Design(), "baseline_2.5mm": Design(orifice_diameter_mm=2.5)}
    if base != Design() and base not in out.values():
        out["base"] = base
    return out


__all__ = ["INSTABILITY_MARGIN", "PENALTY_DB", "Problem", "quantile_over_points",
           "baseline_designs"]
