"""Stable cycles found from one settled run, then solved for and followed without runs.

A run released from the stroke limit (the hard excitation's start) settles on the large
cycle of a bistable valve in a few tens of periods. One period of it is the starting guess of
the shooting (rom.dynamics.orbits): Newton makes it an exact periodic orbit, with its period,
its amplitude and its Floquet multipliers, and pseudo-arclength continuation follows it in the
flow to its fold, where it meets the unstable branch born at a subcritical Hopf point. That
fold is the flow above which a kicked valve stops ringing: the rig's quench."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from scipy.integrate import solve_ivp

from rom.dynamics.orbits import FD_STEP, Orbit, Shooter, _newton, follow

if TYPE_CHECKING:
    from rom.dynamics.hopf import HopfPoint
    from rom.valves import ValveModel

SETTLE_S = 0.08  # the released run's length before its last period is taken as the guess
SETTLE_RTOL = 1e-6  # the settling run's tolerance (the shooting's is 1e-9)
STILL = 0.01  # a run whose last periods swing less than 1 % of the stroke found no cycle


def settled_run(sh: Shooter, flow_lpm: float, settle_s: float = SETTLE_S,
                rtol: float = SETTLE_RTOL, t_eval: np.ndarray | None = None) -> Any:
    """The ripple-off run released from the stroke limit (x = X, v = 0, the chambers at their
    equilibrium) over settle_s: scipy's solution object (dense, or at t_eval).

    Parameters
    ----------
    sh : Shooter
        The design family.
    flow_lpm : float
        The flow [L/min].
    settle_s : float
        The run's length [s].
    rtol : float
        LSODA's relative tolerance.
    t_eval : numpy.ndarray, optional
        The times to sample [s]; None gives the dense output instead.

    Returns
    -------
    scipy.integrate OdeResult
        The run.

    Raises
    ------
    RuntimeError
        The integrator failed.

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.valve import DSRV
    >>> from rom.dynamics.orbits import Shooter
    >>> from rom.dynamics.settled import settled_run
    >>> sol = settled_run(Shooter(DSRV, DsrvDesign()), 8.0, settle_s=0.01)
    >>> bool(sol.success), float(sol.t[-1])
    (True, 0.01)
    """
    f, y_eq, jac = sh.field(flow_lpm)
    y0 = np.array(y_eq, float)
    y0[0], y0[1] = sh.stroke_m, 0.0
    sol = solve_ivp(lambda t, y: f(y), (0.0, settle_s), y0, method="LSODA",
                    jac=lambda t, y: jac(y), rtol=rtol, atol=rtol * sh.scale,
                    dense_output=t_eval is None, t_eval=t_eval)
    if not sol.success:
        raise RuntimeError(sol.message)
    return sol


def period_guess(t: np.ndarray, x: np.ndarray) -> tuple[float, float] | None:
    """(period [s], the time of the last upward crossing of the mean) from the upward
    crossings of x's mean; None for fewer than three crossings.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times [s].
    x : numpy.ndarray
        The signal (the lift); "its mean" is the midpoint of its range.

    Returns
    -------
    tuple of float or None
        ``(period_s, t_last_s)``: the median spacing of the upward crossings (linearly
        interpolated) and the last crossing's time.

    Examples
    --------
    >>> import numpy as np
    >>> from rom.dynamics.settled import period_guess
    >>> t = np.linspace(0.0, 0.01, 1001)
    >>> period, _ = period_guess(t, np.sin(2 * np.pi * 500.0 * t + 1.0))
    >>> round(period * 1e3, 4)
    2.0
    """
    xm = 0.5 * (x.max() + x.min())
    up = np.flatnonzero((x[:-1] < xm) & (x[1:] >= xm))
    if len(up) < 3:
        return None
    tc = t[up] + (xm - x[up]) / (x[up + 1] - x[up]) * (t[up + 1] - t[up])
    return float(np.median(np.diff(tc))), float(tc[-1])


def settled_cycle(valve: ValveModel, design: Any, flow_lpm: float,
                  settle_s: float = SETTLE_S) -> Orbit | None:
    """The cycle a run released from the stroke limit settles on at this flow, solved for by
    shooting (an exact periodic orbit with its Floquet multipliers); None where the run comes
    to rest (no second attractor reached from the stop).

    Parameters
    ----------
    valve : ValveModel
        The valve type.
    design : design of that type
        The design; its own flow is not used.
    flow_lpm : float
        The flow [L/min].
    settle_s : float
        The released run's length [s]; its last 40 % gives the period guess.

    Returns
    -------
    Orbit or None
        The cycle, or None where the run comes to rest or Newton fails.

    Raises
    ------
    RuntimeError
        The released run failed.

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.valve import DSRV
    >>> from rom.dynamics.settled import settled_cycle
    >>> o = settled_cycle(DSRV, DsrvDesign(), 8.0, settle_s=0.02)  # below its Hopf flow
    >>> o.stable, round(o.freq_hz, -1)
    (True, 430.0)
    """
    sh = Shooter(valve, design)
    sol = settled_run(sh, flow_lpm, settle_s)
    t = np.linspace(0.6 * settle_s, settle_s, 40_001)
    y = sol.sol(t)
    if np.ptp(y[0]) < STILL * sh.stroke_m:
        return None
    guess = period_guess(t, y[0])
    if guess is None:
        return None
    period, t_last = guess
    return shoot_at(sh, sol.sol(t_last), period, flow_lpm)


def shoot_at(sh: Shooter, start: npt.ArrayLike, period_s: float,
             flow_lpm: float) -> Orbit | None:
    """The periodic orbit at this flow from a guess (a state on or near it, a period), by
    Newton on the scaled start and the period with the phase plane through the guess; None
    where Newton fails.

    Parameters
    ----------
    sh : Shooter
        The design family.
    start : array_like
        A state on or near the orbit (SI).
    period_s : float
        The period's guess [s].
    flow_lpm : float
        The flow [L/min].

    Returns
    -------
    Orbit or None
        The orbit, or None where Newton fails or its period leaves [0.7, 1.4] x the guess.

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.valve import DSRV
    >>> from rom.dynamics.orbits import Shooter
    >>> from rom.dynamics.settled import settled_cycle, shoot_at
    >>> o = settled_cycle(DSRV, DsrvDesign(), 8.0, settle_s=0.02)
    >>> o2 = shoot_at(Shooter(DSRV, DsrvDesign()), o.y0, o.period_s, 8.2)
    >>> o2.flow_lpm, o2.stable
    (8.2, True)
    """
    start = np.asarray(start, float)
    n = len(start)
    f = sh.field(flow_lpm)[0]
    y_ref = start / sh.scale
    f_ref = f(start) / sh.scale
    f_ref = f_ref / np.linalg.norm(f_ref)

    def residual(w: np.ndarray) -> np.ndarray:
        return sh.residual(w[:n], w[n] / 1e3, flow_lpm, y_ref, f_ref)

    w, ok = _newton(residual, np.concatenate([y_ref, [period_s * 1e3]]),
                    np.full(n + 1, FD_STEP))
    if not ok or not 0.7 < w[n] / 1e3 / period_s < 1.4:
        return None
    return sh.orbit(w[:n] * sh.scale, w[n] / 1e3, flow_lpm)


def continue_from(valve: ValveModel, design: Any, orbit: Orbit, direction: float = 1.0,
                  ds: float = 0.05, steps: int = 20,
                  flow_range: tuple[float, float] = (0.5, 30.0),
                  ds_max: float = 0.3) -> list[Orbit]:
    """The branch through `orbit` followed in the flow (direction +1: growing flow first) by
    pseudo-arclength continuation; past a fold of cycles it comes back along the other
    branch (rom.dynamics.orbits.folds locates the turn).

    Parameters
    ----------
    valve : ValveModel
        The valve type.
    design : design of that type
        The design; its own flow is not used.
    orbit : Orbit
        The orbit to start from.
    direction : float
        Its sign: the flow's first direction.
    ds : float
        The continuation step.
    steps : int
        The most orbits.
    flow_range : tuple of float
        ``(lo, hi)`` [L/min]: the branch ends outside it.
    ds_max : float
        The longest step.

    Returns
    -------
    list of Orbit
        The orbits in order, `orbit` not included ([] where the first step fails).

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.valve import DSRV
    >>> from rom.dynamics.settled import continue_from, settled_cycle
    >>> o = settled_cycle(DSRV, DsrvDesign(), 8.0, settle_s=0.02)
    >>> branch = continue_from(DSRV, DsrvDesign(), o, steps=1)
    >>> len(branch), branch[0].flow_lpm > 8.0
    (1, True)
    """
    sh = Shooter(valve, design)
    sign = np.sign(direction) or 1.0
    u = np.concatenate([orbit.y0 / sh.scale, [orbit.period_s * 1e3], [orbit.flow_lpm]])
    # the first tangent from a second orbit at a nearby fixed flow (the states change far
    # faster than the flow near a fold, so the flow's direction alone is a poor predictor)
    for h in (ds, ds / 4, ds / 16):
        nxt = shoot_at(sh, orbit.y0, orbit.period_s, orbit.flow_lpm + sign * h)
        if nxt is not None:
            w = np.concatenate([nxt.y0 / sh.scale, [nxt.period_s * 1e3], [nxt.flow_lpm]])
            tangent = (w - u) / np.linalg.norm(w - u)
            return [nxt] + follow(sh, w, tangent, ds, ds, steps - 1, flow_range, ds_max)
    return []


def long_run_cycle(valve: ValveModel, design: Any, flow_lpm: float, t_end_s: float = 0.3,
                   fs_hz: float = 200_000.0) -> dict[str, float]:
    """What waiting finds: a run released from the stroke limit over t_end_s at the
    reference tolerance; over its last third, the period by the mean's upward crossings and
    the x peak-to-peak. The check of settled_cycle and of the continuation.

    Parameters
    ----------
    valve : ValveModel
        The valve type.
    design : design of that type
        The design; its own flow is not used.
    flow_lpm : float
        The flow [L/min].
    t_end_s : float
        The run's length [s].
    fs_hz : float
        The sample rate of its last third [Hz].

    Returns
    -------
    dict
        ``flow_lpm``, ``period_s`` (NaN without three crossings) and ``x_pp_mm``.

    Raises
    ------
    RuntimeError
        The run failed.

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.valve import DSRV
    >>> from rom.dynamics.settled import long_run_cycle
    >>> r = long_run_cycle(DSRV, DsrvDesign(), 8.0, t_end_s=0.03, fs_hz=50_000.0)
    >>> round(1 / r["period_s"], -1), r["x_pp_mm"] > 0.1
    (430.0, True)
    """
    sh = Shooter(valve, design)
    t = np.arange(2 * t_end_s / 3, t_end_s, 1.0 / fs_hz)
    x = settled_run(sh, flow_lpm, t_end_s, rtol=1e-9, t_eval=t).y[0]
    guess = period_guess(t, x)
    return {"flow_lpm": float(flow_lpm), "period_s": guess[0] if guess else float("nan"),
            "x_pp_mm": float(np.ptp(x) * 1e3)}


def stable_branch(valve: ValveModel, design: Any, hopf: HopfPoint, unstable: list[Orbit],
                  lo_lpm: float, hi_lpm: float, steps: int = 20) -> list[Orbit]:
    """At a subcritical Hopf point: the large stable cycle that a release from the stroke
    limit settles on, midway along the unstable branch born there, followed toward that
    branch's end (where the two meet at the fold of cycles). [] when the release comes to
    rest there (no coexisting cycle found).

    Parameters
    ----------
    valve : ValveModel
        The valve type.
    design : design of that type
        The design.
    hopf : HopfPoint
        The subcritical Hopf point.
    unstable : list of Orbit
        The unstable branch born there (`continue_cycles`); [] looks 0.5 L/min to the
        side where the equilibrium is stable.
    lo_lpm : float
        The lowest flow the branch may reach [L/min].
    hi_lpm : float
        The highest [L/min].
    steps : int
        The most orbits of the continuation.

    Returns
    -------
    list of Orbit
        The settled cycle and the branch followed from it; [] where the release comes to
        rest or the cycle is not stable.

    Examples
    --------
    The dsrv's default Hopf point is supercritical: released next to it on the stable side,
    the valve comes to rest.

    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.valve import DSRV
    >>> from rom.dynamics.hopf import HopfPoint
    >>> from rom.dynamics.settled import stable_branch
    >>> h = HopfPoint(11.67, 430.0, -0.05, "gains stability")
    >>> stable_branch(DSRV, DsrvDesign(), h, [], 5.0, 20.0)
    []
    """
    if unstable:
        end = unstable[-1].flow_lpm
    else:  # no branch from the Hopf point: look on the side where the equilibrium is stable
        end = hopf.flow_lpm + (0.5 if hopf.kind == "gains stability" else -0.5)
    start = hopf.flow_lpm + 0.5 * (end - hopf.flow_lpm)
    orbit = settled_cycle(valve, design, start)
    if orbit is None or not orbit.stable:
        return []
    return [orbit] + continue_from(valve, design, orbit, np.sign(end - hopf.flow_lpm) or 1.0,
                                   steps=steps, flow_range=(lo_lpm, hi_lpm))


def fold_between(unstable: list[Orbit], stable: list[Orbit], points: int = 3) -> float | None:
    """The fold of cycles where the unstable branch (from the Hopf point) and the stable one
    (from a settled run) meet: the vertex of the flow as a parabola in the period through
    the last `points` orbits of each (at a fold the flow is extremal along the branch, and
    the period runs through it smoothly). Without an unstable branch (its start next to the
    Hopf point failed), the stable branch's last flow; None without a stable branch.

    Parameters
    ----------
    unstable : list of Orbit
        The unstable branch, from the Hopf point.
    stable : list of Orbit
        The stable branch, from the settled cycle.
    points : int
        The orbits of each branch's end the parabola goes through.

    Returns
    -------
    float or None
        The fold's flow [L/min].

    Examples
    --------
    >>> import numpy as np
    >>> from rom.dynamics.orbits import Orbit
    >>> from rom.dynamics.settled import fold_between
    >>> def o(q):
    ...     return Orbit(q, 2e-3, np.zeros(3), np.ones(3), 0.1, 0, 0, 0)
    >>> fold_between([], [o(9.0), o(9.5)]), fold_between([], [])
    (9.5, None)
    """
    if len(stable) >= 2 and len(unstable) < 2:  # only the stable branch: where it ended
        return float(stable[-1].flow_lpm)
    if len(unstable) < 2 or len(stable) < 2:
        return None
    pts = unstable[-points:] + stable[-points:]
    period = np.array([o.period_s for o in pts]) * 1e3
    flow = np.array([o.flow_lpm for o in pts])
    # both branches run toward the fold: a largest flow where the unstable one grows in flow
    up = unstable[-1].flow_lpm >= unstable[0].flow_lpm
    edge = float(flow.max() if up else flow.min())  # the fold lies beyond both ends
    span = period - period.mean()
    c = np.polyfit(span, flow, 2)
    if c[0] == 0 or (c[0] < 0) != up:  # a line, or a parabola turned the wrong way: the ends
        return edge
    vertex = -c[1] / (2 * c[0])
    if not span.min() - 0.5 <= vertex <= span.max() + 0.5:
        return edge
    top = float(np.polyval(c, vertex))
    return max(top, edge) if up else min(top, edge)


__all__ = ["SETTLE_S", "SETTLE_RTOL", "STILL", "settled_run", "period_guess", "settled_cycle",
           "shoot_at", "continue_from", "long_run_cycle", "stable_branch", "fold_between"]
