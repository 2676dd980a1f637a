"""What the valve is for (docs/physics.md §6): cracking pressure, stroke reserve, the mode the
margin comes from, and the figures of a step of the supply flow (overshoot, rise and settling
time). Batched, SI inside."""

from __future__ import annotations

import numpy as np

from rom.physics.equilibrium import EquilibriumBatch
from rom.physics.params import ModelParams

SETTLING_BAND = 0.02  # settled: |p1 - p1_eq(B)| within 2 % of p1_eq(B) - p1_eq(A)
RISE_FROM, RISE_TO = 0.1, 0.9  # rise time: 10 % to 90 % of that change
# still moving at the end: the last SETTLED_TAIL of the run leaves the band -> not settled
SETTLED_TAIL = 0.05
MARGIN_MODES = ("valve", "contact")


def cracking_pressure(p: ModelParams) -> np.ndarray:
    """p_crack = p_t + K x0 / A1 [Pa]: the inlet pressure that lifts the spool off the seat at
    vanishing flow (force balance at x = 0 with p2 = p3 = p_t).

    Parameters
    ----------
    p : ModelParams
        The designs.

    Returns
    -------
    numpy.ndarray
        Cracking pressure [Pa] per design.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.function import cracking_pressure
    >>> (cracking_pressure(prepare(Design()).params) / 1e6).round(4)  # MPa
    array([1.7223])
    """
    crack: np.ndarray = p.pt + p.K * p.x0 / p.A1
    return crack


def stroke_reserve(p: ModelParams, eq: EquilibriumBatch) -> np.ndarray:
    """1 - x_eq / X [-]: how far the equilibrium is from the stroke limit (<= 0: on it).

    Parameters
    ----------
    p : ModelParams
        The designs (X).
    eq : EquilibriumBatch
        Their equilibria.

    Returns
    -------
    numpy.ndarray
        The stroke reserve [-] per design.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.equilibrium import solve_equilibrium
    >>> from rom.physics.function import stroke_reserve
    >>> p = prepare(Design()).params
    >>> stroke_reserve(p, solve_equilibrium(p, compiled=False)).round(3)
    array([0.548])
    """
    reserve: np.ndarray = 1.0 - eq.x / p.X
    return reserve


def margin_mode(eq: EquilibriumBatch) -> np.ndarray:
    """"contact" where the equilibrium rests on a stop (x_eq <= 0 or x_eq > X): the least
    damped mode is then the penalty contact's (about 7 kHz), whose damping is
    contact_damping_ratio's, not the valve's; "valve" elsewhere.

    Parameters
    ----------
    eq : EquilibriumBatch
        The equilibria.

    Returns
    -------
    numpy.ndarray
        "valve" or "contact" per design (object array; MARGIN_MODES).

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.equilibrium import solve_equilibrium
    >>> from rom.physics.function import margin_mode
    >>> margin_mode(solve_equilibrium(prepare(Design()).params, compiled=False))
    array(['valve'], dtype=object)
    """
    on_stop = np.asarray(eq.on_stop, dtype=bool) | (eq.x <= 0)
    return np.where(on_stop, MARGIN_MODES[1], MARGIN_MODES[0]).astype(object)


def step_figures(t: np.ndarray, p1: np.ndarray, p1_from: np.ndarray, p1_to: np.ndarray,
                 t_start: float = 0.0) -> dict[str, np.ndarray]:
    """The figures of p1 (n, T) [Pa] at times t (T,) [s] after a step of the supply flow that
    begins at t_start, from the steady p1_from to the steady p1_to (n,) [Pa]:

    - overshoot_pct = 100 (max p1 - p1_to) / (p1_to - p1_from) (a falling step: the
      undershoot below p1_to, by the same formula with the signs turned);
    - rise_ms: from the first time p1 passes 10 % of the change to the first time it passes
      90 % (NaN when it never does);
    - settling_ms: the last time |p1 - p1_to| exceeds 2 % of |p1_to - p1_from|, from t_start;
      NaN, with settled False, when p1 is still outside that band within the last 5 % of the
      run (a design still oscillating has no settling time).

    Parameters
    ----------
    t : numpy.ndarray
        Sample times [s], shape (T,).
    p1 : numpy.ndarray
        Inlet pressure [Pa], shape (n, T) (a single trace (T,) is taken as n = 1).
    p1_from : numpy.ndarray
        Steady inlet pressure [Pa] before the step, (n,).
    p1_to : numpy.ndarray
        Steady inlet pressure [Pa] after the step, (n,).
    t_start : float
        Time [s] the step begins.

    Returns
    -------
    dict of str to numpy.ndarray
        overshoot_pct [%], rise_ms [ms], settling_ms [ms] and settled (bool), per design.

    Examples
    --------
    A first-order rise from 1 to 2 MPa with a 1 ms time constant:

    >>> import numpy as np
    >>> from rom.physics.function import step_figures
    >>> t = np.linspace(0.0, 0.02, 2001)
    >>> p1 = np.where(t < 0.005, 1e6, 2e6 - 1e6 * np.exp(-(t - 0.005) / 1e-3))[None, :]
    >>> f = step_figures(t, p1, np.array([1e6]), np.array([2e6]), t_start=0.005)
    >>> f["rise_ms"].round(2), f["settling_ms"].round(2), f["settled"]
    (array([2.2]), array([3.91]), array([ True]))
    """
    p1 = np.atleast_2d(p1)
    change = np.asarray(p1_to, dtype=float) - np.asarray(p1_from, dtype=float)
    sign = np.where(change >= 0, 1.0, -1.0)
    span = np.abs(change)
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = sign[:, None] * (p1 - np.asarray(p1_from)[:, None]) / span[:, None]  # 0 -> 1
        overshoot = 100 * (np.nanmax(rel, axis=1) - 1.0)
    after = t >= t_start
    ts = (t - t_start) * 1e3
    rise = np.full(len(p1), np.nan)
    settling = np.full(len(p1), np.nan)
    settled = np.zeros(len(p1), dtype=bool)
    tail = t >= t[-1] - SETTLED_TAIL * (t[-1] - t_start)
    for i in range(len(p1)):
        if not (np.isfinite(rel[i]).all() and span[i] > 0):
            continue
        r = rel[i]
        lo, hi = np.flatnonzero(after & (r >= RISE_FROM)), np.flatnonzero(after & (r >= RISE_TO))
        if len(lo) and len(hi):
            rise[i] = ts[hi[0]] - ts[lo[0]]
        outside = after & (np.abs(r - 1.0) > SETTLING_BAND)
        if (outside & tail).any():
            continue
        settled[i] = True
        idx = np.flatnonzero(outside)
        settling[i] = ts[idx[-1]] if len(idx) else 0.0
    return {"overshoot_pct": overshoot, "rise_ms": rise, "settling_ms": settling,
            "settled": settled}


__all__ = ["SETTLING_BAND", "SETTLED_TAIL", "MARGIN_MODES", "cracking_pressure", "stroke_reserve",
           "margin_mode", "step_figures"]
