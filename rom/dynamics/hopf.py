"""Hopf points along the flow and their criticality, for any valve type (rom.valves).

A Hopf point is a flow where the exact linearization's least-damped pair crosses the
imaginary axis (the margin changes sign: Brent's method on the margin itself). Its first
Lyapunov coefficient l1 (Kuznetsov, Elements of Applied Bifurcation Theory, 3rd ed., eq.
3.20) says what the cycle born there does: l1 < 0, supercritical (a small stable cycle grows
from the equilibrium; no hysteresis); l1 > 0, subcritical (an unstable small cycle around a
stable equilibrium: a large cycle coexists, and the valve is bistable near the boundary).

    l1 = Re[ <p, C(q, q, q~)> - 2 <p, B(q, A^-1 B(q, q~))> + <p, B(q~, (2iw - A)^-1 B(q, q))> ]
         / (2 w),

with A q = i w q, A^T p = -i w p, <p, q> = 1 and B, C the second and third differentials of
the vector field at the equilibrium, taken by central differences of the valve's own
right-hand side (ripple off) in scaled states. The vector field of a valve type comes from
its `autonomous(design)` (rom.valves.ValveModel)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import numpy.typing as npt
from scipy.optimize import brentq

if TYPE_CHECKING:
    from rom.valves import ValveModel


@dataclass(frozen=True)
class HopfPoint:
    """A Hopf point along the flow (`hopf_points` finds them).

    Attributes
    ----------
    flow_lpm : float
        The flow where the margin changes sign [L/min].
    freq_hz : float
        The crossing pair's frequency there [Hz].
    lyapunov : float
        The first Lyapunov coefficient l1, in scaled states (its sign: the criticality).
    kind : str
        "loses stability" or "gains stability" as the flow grows.
    on_stop : bool
        The equilibrium rests on (or within 1 % of the stroke of) the seat or the stroke
        limit, where l1 means nothing.

    Examples
    --------
    >>> from rom.dynamics.hopf import HopfPoint
    >>> HopfPoint(11.7, 430.0, -0.05, "gains stability").criticality
    'supercritical'
    """

    flow_lpm: float
    freq_hz: float
    lyapunov: float  # first Lyapunov coefficient, scaled states (sign: the criticality)
    kind: str  # "loses stability" | "gains stability" with growing flow
    on_stop: bool = False  # the equilibrium rests on the seat or the stroke limit there

    @property
    def criticality(self) -> str:
        """sub- or supercritical by the sign of l1; "at a stop" where the equilibrium rests
        on a contact: the penalty contact's field is not smooth there, so l1 (third
        differentials) means nothing."""
        if self.on_stop:
            return "at a stop"
        return "subcritical" if self.lyapunov > 0 else "supercritical"


def _margin(valve: ValveModel, design: Any, flow_lpm: float) -> float:
    return float(valve.linear_stability(design.replace(flow_lpm=float(flow_lpm))).margin)


def margins_along_flow(valve: ValveModel, design: Any, lo_lpm: float, hi_lpm: float,
                       points: int = 121) -> tuple[np.ndarray, np.ndarray]:
    """(flows, margins) of the exact linearization on an even grid of the flow.

    Parameters
    ----------
    valve : ValveModel
        The valve type (its `linear_stability`).
    design : design of that type
        The design; its own flow is replaced by each grid point's.
    lo_lpm : float
        The grid's first flow [L/min].
    hi_lpm : float
        Its last flow [L/min].
    points : int
        The number of flows.

    Returns
    -------
    flows : numpy.ndarray
        The grid [L/min].
    margins : numpy.ndarray
        The stability margin at each (negative: self-excited).

    Examples
    --------
    >>> from rom.dynamics.hopf import margins_along_flow
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.valve import DSRV
    >>> q, m = margins_along_flow(DSRV, DsrvDesign(), 5.0, 20.0, points=4)
    >>> q.tolist(), (m > 0).tolist()
    ([5.0, 10.0, 15.0, 20.0], [False, False, True, True])
    """
    grid = np.linspace(lo_lpm, hi_lpm, points)
    return grid, np.array([_margin(valve, design, q) for q in grid])


def hopf_points(valve: ValveModel, design: Any, lo_lpm: float, hi_lpm: float, points: int = 121,
                xtol_lpm: float = 1e-9, along: tuple[np.ndarray, np.ndarray] | None = None
                ) -> list[HopfPoint]:
    """The Hopf points of `design` between lo and hi [L/min], each with its frequency and
    first Lyapunov coefficient; along: margins_along_flow's result, when the caller has it.

    Parameters
    ----------
    valve : ValveModel
        The valve type.
    design : design of that type
        The design; its own flow is not used.
    lo_lpm : float
        The lowest flow [L/min].
    hi_lpm : float
        The highest flow [L/min].
    points : int
        The grid the sign changes are bracketed on (`margins_along_flow`).
    xtol_lpm : float
        Brent's tolerance on the flow [L/min].
    along : tuple of numpy.ndarray, optional
        ``(flows, margins)`` already computed; None computes them.

    Returns
    -------
    list of HopfPoint
        By growing flow; a Hopf point between two grid points of equal sign is missed.

    Examples
    --------
    >>> from rom.dynamics.hopf import hopf_points
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.valve import DSRV
    >>> [h] = hopf_points(DSRV, DsrvDesign(), 5.0, 20.0, points=7)
    >>> round(h.flow_lpm, 2), h.kind, h.criticality
    (11.67, 'gains stability', 'supercritical')
    """
    grid, m = along if along is not None else margins_along_flow(valve, design, lo_lpm,
                                                                 hi_lpm, points)
    out: list[HopfPoint] = []
    for i in np.flatnonzero(np.sign(m[:-1]) * np.sign(m[1:]) < 0):
        q = brentq(lambda f: _margin(valve, design, f), grid[i], grid[i + 1], xtol=xtol_lpm)
        d = design.replace(flow_lpm=float(q))
        ls = valve.linear_stability(d)
        out.append(HopfPoint(float(q), float(ls.freq_hz), lyapunov(valve, d),
                             "loses stability" if m[i] > 0 else "gains stability",
                             _near_stop(ls, float(valve.params(d).X[0]) * 1e3)))
    return out


def _near_stop(ls: Any, stroke_mm: float, within: float = 0.01) -> bool:
    """The equilibrium of linear stability `ls` rests on a stop, or lies within 1 % of the
    stroke of one (where the differences of the Lyapunov coefficient reach into the
    contact)."""
    return bool(ls.on_stop or ls.x_eq_mm < within * stroke_mm
                or ls.x_eq_mm > (1 - within) * stroke_mm)


def lyapunov(valve: ValveModel, design: Any, h: float = 1e-3) -> float:
    """The first Lyapunov coefficient of the design's vector field at its equilibrium (the
    design should sit on a Hopf point), in states scaled by the valve's nominal sizes.

    Parameters
    ----------
    valve : ValveModel
        The valve type (its `autonomous`).
    design : design of that type
        The design, at the flow of a Hopf point.
    h : float
        The central differences' step, in scaled states.

    Returns
    -------
    float
        l1: negative supercritical, positive subcritical.

    Examples
    --------
    >>> from rom.dynamics.hopf import lyapunov
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.valve import DSRV
    >>> lyapunov(DSRV, DsrvDesign(flow_lpm=11.6693)) < 0
    True
    """
    f, y_eq, scale, _ = valve.autonomous(design)

    # the field in scaled states z = (y - y_eq) / scale (time is not scaled)
    def g(z: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        return cast(npt.NDArray[np.float64], f(y_eq + z * scale) / scale)

    n = len(y_eq)
    a = np.empty((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        a[:, j] = (g(e) - g(-e)) / (2 * h)
    lam, right = np.linalg.eig(a)
    k = int(np.argmin(np.where(lam.imag > 0, np.abs(lam.real), np.inf)))  # the critical pair
    w = lam[k].imag
    q = right[:, k]
    lam_l, left = np.linalg.eig(a.T)
    kl = int(np.argmin(np.abs(lam_l - np.conj(lam[k]))))
    p = left[:, kl]
    q = q / np.linalg.norm(q)
    p = p / np.conj(np.vdot(p, q))  # <p, q> = conj(p) . q = 1

    # B(u, v) by the polarization of central differences, complex arguments
    def b(u: np.ndarray, v: np.ndarray) -> npt.NDArray[np.complex128]:
        return (_second(g, u + v, h) - _second(g, u - v, h)) / 4

    qb = np.conj(q)
    b_qqb = b(q, qb)
    b_qq = b(q, q)
    s1 = np.linalg.solve(a, b_qqb)
    s2 = np.linalg.solve(2j * w * np.eye(n) - a, b_qq)
    val = (np.vdot(p, _third_qqqbar(g, q, h)) - 2 * np.vdot(p, b(q, s1)) + np.vdot(p, b(qb, s2)))
    return float(val.real / (2 * w))


def _second(g: Callable[[npt.NDArray[np.float64]], npt.NDArray[np.float64]], u: np.ndarray,
            h: float) -> npt.NDArray[np.complex128]:
    """The second differential B(u, u) of g at 0 for a complex direction u (real and
    imaginary parts by linearity of the quadratic form's polarization)."""
    ur, ui = u.real, u.imag

    def quad(v: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        return (g(h * v) - 2 * g(np.zeros_like(v)) + g(-h * v)) / h ** 2

    # B(ur + i ui, ur + i ui) = B(ur, ur) - B(ui, ui) + 2i B(ur, ui)
    cross = (quad(ur + ui) - quad(ur - ui)) / 4
    return quad(ur) - quad(ui) + 2j * cross


def _third_qqqbar(g: Callable[[npt.NDArray[np.float64]], npt.NDArray[np.float64]],
                  q: np.ndarray, h: float) -> npt.NDArray[np.complex128]:
    """C(q, q, q~) of g at 0, q = x + i y: C_xxx + C_xyy + i (C_xxy + C_yyy) for the real
    symmetric trilinear form C, each term by the polarization of C(v, v, v) (Kuznetsov's
    (3.24)-style expansion), and C(v, v, v) by central differences along v."""
    def cube(v: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        return (g(2 * h * v) - 2 * g(h * v) + 2 * g(-h * v) - g(-2 * h * v)) / (2 * h ** 3)

    def c3(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64],
           c: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        return (cube(a + b + c) - cube(a + b - c) - cube(a - b + c) + cube(a - b - c)) / 24

    x, y = q.real, q.imag
    return cube(x) + c3(x, y, y) + 1j * (c3(x, x, y) + cube(y))


__all__ = ["HopfPoint", "margins_along_flow", "hopf_points", "lyapunov"]
