"""The bifurcation diagram of a design along the flow, for any valve type: the equilibrium
branch with its stability, its Hopf points with their criticality (rom.dynamics.hopf), and the
branch of cycles born at each (rom.dynamics.orbits), with folds and where each branch ends."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from rom.dynamics.hopf import HopfPoint, hopf_points, margins_along_flow
from rom.dynamics.orbits import Orbit, branch_end, continue_cycles, folds
from rom.dynamics.settled import fold_between, stable_branch


@dataclass
class Bifurcation:
    """A bifurcation diagram along the flow (`bifurcation` computes it).

    Attributes
    ----------
    valve : str
        The valve type.
    lo_lpm, hi_lpm : float
        The flow range [L/min].
    hopf : list of HopfPoint
        The Hopf points: flow, frequency, first Lyapunov coefficient, the direction in
        which the equilibrium changes stability, and the criticality.
    branches : list of list of Orbit
        Per Hopf point, the branch of cycles born there (flow, amplitude, period, Floquet
        stability).
    ends : list of str
        Per branch, why it ended (its last step, grazing a stop, the flow range, ...).
    equilibrium : pandas.DataFrame
        ``flow_lpm`` and ``margin`` of the equilibrium branch.
    seconds : float
        The computation's wall time.
    folds : list of list of float
        Per branch, the flows where it turns back (folds of cycles).
    settled, met : list
        Per Hopf point, a stable branch from a settled run where the branch from the Hopf
        point ended unstable, and the flow where the two meet.
    """

    valve: str
    lo_lpm: float
    hi_lpm: float
    hopf: list[HopfPoint]
    branches: list[list[Orbit]]
    ends: list[str]
    equilibrium: pd.DataFrame  # flow_lpm, margin
    seconds: float = 0.0
    folds: list[list[float]] = field(default_factory=list)
    # per Hopf point: the stable branch from a settled run where the branch from the Hopf
    # point ended unstable (rom.dynamics.settled), and the fold where the two meet
    settled: list[list[Orbit]] = field(default_factory=list)
    met: list[float | None] = field(default_factory=list)

    def _bounding_fold(self) -> tuple[HopfPoint, float] | None:
        """The last Hopf point with a fold that bounds its bistable interval, and that fold:
        a turn of its branch, or where its unstable branch and a settled stable one meet, on
        the side where the equilibrium is stable (a fold on the other side, where a small
        supercritical branch turns back, bounds no such interval); the farthest from the
        Hopf point."""
        met = self.met or [None] * len(self.hopf)
        for h, fo, q_met in reversed(list(zip(self.hopf, self.folds, met))):
            up = h.kind == "gains stability"  # stable above the Hopf flow
            side = [q for q in [*fo, q_met] if q is not None
                    and (q > h.flow_lpm if up else q < h.flow_lpm)]
            if side:
                return h, float(max(side) if up else min(side))
        return None

    def fold_lpm(self) -> float | None:
        """The fold of cycles that bounds the bistable interval.

        Returns
        -------
        float or None
            Its flow [L/min] (a turn of a branch, or where an unstable branch meets a settled
            stable one, on the side where the equilibrium is stable); None without one.
        """
        found = self._bounding_fold()
        return None if found is None else found[1]

    def bistable_lpm(self) -> tuple[float, float] | None:
        """The flows where a stable equilibrium coexists with a large cycle.

        Returns
        -------
        (float, float) or None
            From and to [L/min]: between a Hopf point and the fold that bounds it; None without
            a fold.
        """
        found = self._bounding_fold()
        if found is None:
            return None
        lo, hi = sorted((found[0].flow_lpm, found[1]))
        return lo, hi

    def special_points(self) -> pd.DataFrame:
        """The diagram's special points as a table.

        Returns
        -------
        pandas.DataFrame
            A row per Hopf point (with its first Lyapunov coefficient and criticality), fold of
            cycles and branch end: ``point``, ``flow_lpm``, ``freq_hz``, ``lyapunov``, ``detail``.
        """
        rows = []
        settled = self.settled or [[] for _ in self.hopf]
        met = self.met or [None for _ in self.hopf]
        for h, br, end, fo, sb, q_met in zip(self.hopf, self.branches, self.ends, self.folds,
                                             settled, met):
            rows.append({"point": f"Hopf ({h.criticality})", "flow_lpm": h.flow_lpm,
                         "freq_hz": h.freq_hz, "lyapunov": h.lyapunov,
                         "detail": f"the equilibrium {h.kind} with growing flow"})
            rows += [{"point": "fold of cycles", "flow_lpm": q, "freq_hz": np.nan,
                      "lyapunov": np.nan, "detail": "the branch turns back"} for q in fo]
            if br:
                last = br[-1]
                rows.append({"point": "branch end", "flow_lpm": last.flow_lpm,
                             "freq_hz": last.freq_hz, "lyapunov": np.nan, "detail": end})
            if sb:
                rows.append({"point": "stable cycle (settled)", "flow_lpm": sb[0].flow_lpm,
                             "freq_hz": sb[0].freq_hz, "lyapunov": np.nan,
                             "detail": f"released from the stroke limit, x pp "
                                       f"{sb[0].x_pp_mm:.3f} mm; followed to "
                                       f"{sb[-1].flow_lpm:.3f} L/min"})
            if q_met:
                rows.append({"point": "fold of cycles", "flow_lpm": q_met, "freq_hz": np.nan,
                             "lyapunov": np.nan,
                             "detail": "where the unstable and the settled stable branch "
                                       "meet (parabola in the period through both ends)"})
        return pd.DataFrame(rows, columns=["point", "flow_lpm", "freq_hz", "lyapunov",
                                           "detail"])

    def orbits(self) -> pd.DataFrame:
        """Every computed cycle as a table.

        Returns
        -------
        pandas.DataFrame
            Per cycle: flow, period, frequency, x peak-to-peak, p_in range and mean, the return
            chamber's swing (p3 peak-to-peak, the poppet's noise source), the largest non-trivial
            Floquet multiplier's modulus, stable, grazing.
        """
        rows = []
        for b, br in enumerate(self.branches + [sb for sb in self.settled if sb]):
            for o in br:
                rows.append({"branch": b, "flow_lpm": o.flow_lpm, "period_ms": o.period_s * 1e3,
                             "freq_hz": o.freq_hz, "x_pp_mm": o.x_pp_mm,
                             "p_in_min_mpa": o.p_in_min_mpa, "p_in_max_mpa": o.p_in_max_mpa,
                             "p_in_mean_mpa": o.p_in_mean_mpa, "p3_pp_mpa": o.p3_pp_mpa,
                             "max_multiplier": float(np.abs(o.nontrivial).max()),
                             "stable": o.stable, "grazing": o.grazing})
        return pd.DataFrame(rows)

    def plot(self, path: str | Path) -> None:
        """Draw the diagram: amplitude (x peak-to-peak) against the flow.

        Stable branches solid, unstable dashed; the equilibrium at zero amplitude; Hopf points and
        folds marked.

        Parameters
        ----------
        path : str or Path
            The image file to write (png, svg, pdf).
        """
        from matplotlib.figure import Figure

        fig = Figure(figsize=(7, 4.2), layout="constrained")
        ax = fig.add_subplot()
        eq = self.equilibrium
        for stable, style in ((True, "-"), (False, "--")):
            y = np.where((eq["margin"] > 0) == stable, 0.0, np.nan)
            ax.plot(eq["flow_lpm"], y, "k" + style, lw=2,
                    label=f"equilibrium, {'stable' if stable else 'unstable'}")
        orb = self.orbits()
        for b in sorted(set(orb.get("branch", []))):
            o = orb[orb["branch"] == b]
            for stable, style in ((True, "-"), (False, "--")):
                y = np.where(o["stable"] == stable, o["x_pp_mm"], np.nan)
                ax.plot(o["flow_lpm"], y, "C0" + style, marker=".",
                        label=f"cycles, {'stable' if stable else 'unstable'}" if b == 0 else None)
        for h in self.hopf:
            ax.plot([h.flow_lpm], [0.0], "rv", ms=9)
            ax.annotate(f"Hopf {h.flow_lpm:.2f} ({h.criticality[:3]}.)", (h.flow_lpm, 0.0),
                        textcoords="offset points", xytext=(4, 8), fontsize=8)
        ax.set_xlabel("flow [L/min]")
        ax.set_ylabel("x peak-to-peak [mm]")
        ax.set_xlim(self.lo_lpm, self.hi_lpm)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        fig.savefig(path, dpi=110)


def bifurcation(design: Any, lo_lpm: float, hi_lpm: float, steps: int = 40,
                ds: float = 0.1) -> Bifurcation:
    """The bifurcation diagram of a design along the flow, by numerical continuation.

    The equilibrium branch and its stability from the exact linearization; its Hopf points,
    with the first Lyapunov coefficient and the criticality; from each, the branch of periodic
    orbits (pseudo-arclength continuation of the cycle by single shooting), with its folds
    and why it ended. A branch that ends unstable is bounded by a stable one found from a
    settled run.

    Parameters
    ----------
    design : Design or another type's design
        Any valve type's design (`rom.valves`); its flow is varied.
    lo_lpm, hi_lpm : float
        The flow range [L/min].
    steps : int
        Continuation steps per cycle branch.
    ds : float
        The arclength step of the cycle continuation.

    Returns
    -------
    Bifurcation
        The diagram: ``hopf``, ``branches``, ``ends``, ``equilibrium`` (flow_lpm, margin),
        ``folds``; ``special_points()`` tabulates them, ``bistable_lpm()`` gives the flows where
        a stable equilibrium and a large cycle coexist.

    Raises
    ------
    InvalidDesignError
        A design (or a flow of the range) outside its valid range.
    InvalidOptionError
        A reversed flow range, or a bad `steps` or `ds`.

    Examples
    --------
    >>> from rom.dynamics import bifurcation
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> b = bifurcation(DsrvDesign(), 8.0, 16.0, steps=4)
    >>> [(round(h.flow_lpm, 1), h.criticality) for h in b.hopf]
    [(11.7, 'supercritical')]
    """
    from rom.errors import InvalidOptionError, number_option
    from rom.valves import valve_of, valve_type

    if not lo_lpm < hi_lpm:
        raise InvalidOptionError(f"lo_lpm={lo_lpm!r}, hi_lpm={hi_lpm!r}: the flow range "
                                 "needs lo_lpm < hi_lpm")
    steps = int(number_option("steps", steps, 2, 10_000, integer=True))
    ds = number_option("ds", ds, 0, 10, lo_open=True)
    t0 = time.perf_counter()
    valve = valve_type(valve_of(design))
    grid, margins = margins_along_flow(valve, design, lo_lpm, hi_lpm)
    eq = pd.DataFrame({"flow_lpm": grid, "margin": margins})
    hopf = hopf_points(valve, design, lo_lpm, hi_lpm, along=(grid, margins))
    branches, ends, fo, settled, met = [], [], [], [], []
    for h in hopf:
        br = continue_cycles(valve, design, h, ds=ds, steps=steps,
                             flow_range=(lo_lpm, hi_lpm))
        branches.append(br)
        ends.append(branch_end(br, steps))
        fo.append(folds(br))
        # a branch that ended unstable has not reached the stable cycle it bounds: find that
        # one from a release off the stroke limit and follow it toward this branch's end
        # (or a subcritical one that did not turn: a stable large cycle must bound it)
        unbounded = bool(br and not br[-1].stable) or (h.criticality == "subcritical"
                                                       and not fo[-1])
        sb = (stable_branch(valve, design, h, br, lo_lpm, hi_lpm, steps=steps)
              if unbounded else [])
        settled.append(sb)
        met.append(fold_between(br, sb) if sb else None)
    return Bifurcation(valve.name, lo_lpm, hi_lpm, hopf, branches, ends, eq,
                       time.perf_counter() - t0, fo, settled, met)


__all__ = ["Bifurcation", "bifurcation"]
