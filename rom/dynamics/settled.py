"""Stable cycles found from one settled run, then solved for and followed without runs.

A run released from the stroke limit (the hard excitation's start) settles on the large
cycle of a bistable valve in a few tens of periods. One period of it is the starting guess of
the shooting (rom.dynamics.orbits): Newton makes it an exact periodic orbit, with its period,
its amplitude and its Floquet multipliers, and pseudo-arclength continuation follows it in the
flow to its fold, where it meets the unstable branch born at a subcritical Hopf point. That
fold is the flow above which a kicked valve stops ringing: the rig's quench."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from rom.dynamics.orbits import FD_STEP, Orbit, Shooter, _newton, follow

SETTLE_S = 0.08  # the released run's length before its last period is taken as the guess
SETTLE_RTOL = 1e-6  # the settling run's tolerance (the shooting's is 1e-9)
STILL = 0.01  # a run whose last periods swing less than 1 % of the stroke found no cycle


def settled_run(sh: Shooter, flow_lpm: float, settle_s: float = SETTLE_S,
                rtol: float = SETTLE_RTOL, t_eval=None):
    """The ripple-off run released from the stroke limit (x = X, v = 0, the chambers at their
    equilibrium) over settle_s: scipy's solution object (dense, or at t_eval)."""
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
    crossings of x's mean; None for fewer than three crossings."""
    xm = 0.5 * (x.max() + x.min())
    up = np.flatnonzero((x[:-1] < xm) & (x[1:] >= xm))
    if len(up) < 3:
        return None
    tc = t[up] + (xm - x[up]) / (x[up + 1] - x[up]) * (t[up + 1] - t[up])
    return float(np.median(np.diff(tc))), float(tc[-1])


def settled_cycle(valve, design, flow_lpm: float, settle_s: float = SETTLE_S) -> Orbit | None:
    """The cycle a run released from the stroke limit settles on at this flow, solved for by
    shooting (an exact periodic orbit with its Floquet multipliers); None where the run comes
    to rest (no second attractor reached from the stop)."""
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


def shoot_at(sh: Shooter, start, period_s: float, flow_lpm: float) -> Orbit | None:
    """The periodic orbit at this flow from a guess (a state on or near it, a period), by
    Newton on the scaled start and the period with the phase plane through the guess; None
    where Newton fails."""
    start = np.asarray(start, float)
    n = len(start)
    f = sh.field(flow_lpm)[0]
    y_ref = start / sh.scale
    f_ref = f(start) / sh.scale
    f_ref = f_ref / np.linalg.norm(f_ref)

    def residual(w):
        return sh.residual(w[:n], w[n] / 1e3, flow_lpm, y_ref, f_ref)

    w, ok = _newton(residual, np.concatenate([y_ref, [period_s * 1e3]]),
                    np.full(n + 1, FD_STEP))
    if not ok or not 0.7 < w[n] / 1e3 / period_s < 1.4:
        return None
    return sh.orbit(w[:n] * sh.scale, w[n] / 1e3, flow_lpm)


def continue_from(valve, design, orbit: Orbit, direction: float = 1.0, ds: float = 0.05,
                  steps: int = 20, flow_range=(0.5, 30.0), ds_max: float = 0.3) -> list[Orbit]:
    """The branch through `orbit` followed in the flow (direction +1: growing flow first) by
    pseudo-arclength continuation; past a fold of cycles it comes back along the other
    branch (rom.dynamics.orbits.folds locates the turn)."""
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


def long_run_cycle(valve, design, flow_lpm: float, t_end_s: float = 0.3,
                   fs_hz: float = 200_000.0) -> dict:
    """What waiting finds: a run released from the stroke limit over t_end_s at the
    reference tolerance; over its last third, the period by the mean's upward crossings and
    the x peak-to-peak. The check of settled_cycle and of the continuation."""
    sh = Shooter(valve, design)
    t = np.arange(2 * t_end_s / 3, t_end_s, 1.0 / fs_hz)
    x = settled_run(sh, flow_lpm, t_end_s, rtol=1e-9, t_eval=t).y[0]
    guess = period_guess(t, x)
    return {"flow_lpm": float(flow_lpm), "period_s": guess[0] if guess else float("nan"),
            "x_pp_mm": float(np.ptp(x) * 1e3)}


def stable_branch(valve, design, hopf, unstable: list[Orbit], lo_lpm: float, hi_lpm: float,
                  steps: int = 20) -> list[Orbit]:
    """At a subcritical Hopf point: the large stable cycle that a release from the stroke
    limit settles on, midway along the unstable branch born there, followed toward that
    branch's end (where the two meet at the fold of cycles). [] when the release comes to
    rest there (no coexisting cycle found)."""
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
    Hopf point failed), the stable branch's last flow; None without a stable branch."""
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
