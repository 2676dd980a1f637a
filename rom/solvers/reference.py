"""The reference integrator: scipy `solve_ivp` (LSODA, analytic Jacobian, rtol 1e-7, max step
20 us), one design after the other, on the numpy definition of the model."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from rom.physics.model import N_STATES, vector_field
from rom.physics.params import ModelParams
from rom.physics.supply import FlowProfile, profile_for, supply_flow
from rom.solvers.run import Run, recorded_samples
from rom.status import OK, SOLVER_FAILED

REFERENCE_RTOL = 1e-7
REFERENCE_ATOL = np.array([1e-10, 1e-7, 1.0, 1.0, 1.0])  # x [m], v [m/s], p [Pa]
REFERENCE_MAX_STEP_S = 20e-6


def integrate_reference(p: ModelParams, y0: np.ndarray, t0: float, t1: float, fs_hz: float,
                        record_from: float | None = None,
                        profile: FlowProfile | None = None) -> Run:
    """scipy LSODA, one design after the other. profile: the mean supply flow as a
    piecewise-linear FlowProfile (None: constant Q0); the run restarts at each of its
    breakpoints, so no step crosses a kink of Qin(t).

    Parameters
    ----------
    p : ModelParams
        The SI parameters of n poppet designs.
    y0 : numpy.ndarray
        The initial states, shape (n, 5) (e.g. `rest_state`).
    t0 : float
        Start time [s].
    t1 : float
        End time [s], > t0.
    fs_hz : float
        Sample rate of the recorded states [Hz], > 0.
    record_from : float, optional
        The first recorded time [s], within [t0, t1]; None records from t0.
    profile : FlowProfile, optional
        A piecewise-linear mean supply flow; None holds each design's flow constant.

    Returns
    -------
    Run
        The recorded states; a design whose integration fails has status
        ``solver_failed``, NaN states and the solver's message (the others go on).

    Raises
    ------
    InvalidOptionError
        t0, t1, fs_hz or record_from not a valid run (`recorded_samples`).

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.solvers import integrate_reference, rest_state
    >>> p = prepare(Design(flow_lpm=7.0), strict=True).params
    >>> run = integrate_reference(p, rest_state(p), 0.0, 5e-4, 50000.0)
    >>> run.y.shape, list(run.status)
    ((1, 26, 5), ['ok'])
    """
    t, keep, _ = recorded_samples(t0, t1, fs_hz, record_from)
    prof = profile_for(p, profile)
    t_rec = t[keep]
    y = np.full((p.n, len(t_rec), N_STATES), np.nan)
    status = np.full(p.n, OK, dtype=object)
    message = np.full(p.n, "", dtype=object)
    for i in range(p.n):
        pi = p.scalar(i)
        ti, qi = prof.t[i], prof.q[i]

        def qin(tt: float, pi: ModelParams = pi, ti: np.ndarray = ti,
                qi: np.ndarray = qi) -> np.ndarray | float:
            return supply_flow(tt, pi, float(np.interp(tt, ti, qi)))

        def fun(tt: float, yy: np.ndarray, pi: ModelParams = pi) -> np.ndarray:
            return vector_field(tt, yy, pi, qin=qin(tt))

        def jac(tt: float, yy: np.ndarray, pi: ModelParams = pi) -> np.ndarray:
            return vector_field(tt, yy, pi, qin=qin(tt), jacobian=True)[1]

        try:
            y[i] = _segmented(fun, jac, y0[i], float(t0), float(t[-1]), t_rec,
                              prof.breakpoints(i, float(t0), float(t[-1])))
        except _Failed as exc:
            status[i], message[i] = SOLVER_FAILED, str(exc)
        except Exception as exc:  # a failure is a status, never a crash of the batch
            status[i], message[i] = SOLVER_FAILED, f"{type(exc).__name__}: {exc}"
    return Run(t_rec, y, status, message)


class _Failed(Exception):
    pass


def _segmented(fun: Callable[[float, np.ndarray], np.ndarray],
               jac: Callable[[float, np.ndarray], np.ndarray], y0: np.ndarray, t0: float,
               t1: float, t_rec: np.ndarray, kinks: np.ndarray) -> np.ndarray:
    """LSODA from t0 to t1 in segments between the kinks; the states at t_rec (T, 5)."""
    edges = np.concatenate([[t0], kinks, [t1]])
    out = np.full((len(t_rec), N_STATES), np.nan)
    state = np.asarray(y0, dtype=float)
    for a, b in zip(edges[:-1], edges[1:]):
        last = b == edges[-1]
        sel = (t_rec >= a) & ((t_rec <= b) if last else (t_rec < b))
        sol = solve_ivp(fun, (a, b), state, method="LSODA", jac=jac,
                        t_eval=np.concatenate([t_rec[sel], [b]]) if not last else t_rec[sel],
                        rtol=REFERENCE_RTOL, atol=REFERENCE_ATOL, max_step=REFERENCE_MAX_STEP_S)
        n_eval = int(sel.sum()) + (0 if last else 1)
        if sol.status != 0 or sol.y.shape[1] != n_eval or not np.isfinite(sol.y).all():
            raise _Failed(str(sol.message))
        out[sel] = sol.y[:, :int(sel.sum())].T
        if not last:
            state = sol.y[:, -1]
    return out


__all__ = ["REFERENCE_RTOL", "REFERENCE_ATOL", "REFERENCE_MAX_STEP_S", "integrate_reference"]
