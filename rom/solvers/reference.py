"""The reference integrator: scipy `solve_ivp` (LSODA, analytic Jacobian, rtol 1e-7, max step
20 us), one design after the other, on the numpy definition of the model."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from rom.physics.model import N_STATES, vector_field
from rom.physics.params import ModelParams
from rom.solvers.run import Run, sample_times

REFERENCE_RTOL = 1e-7
REFERENCE_ATOL = np.array([1e-10, 1e-7, 1.0, 1.0, 1.0])  # x [m], v [m/s], p [Pa]
REFERENCE_MAX_STEP_S = 20e-6


def integrate_reference(p: ModelParams, y0: np.ndarray, t0: float, t1: float, fs_hz: float,
                        record_from: float | None = None) -> Run:
    """scipy LSODA, one design after the other."""
    t = sample_times(t0, t1, fs_hz)
    keep = t >= (t0 if record_from is None else record_from) - 0.5 / fs_hz
    y = np.full((p.n, int(keep.sum()), N_STATES), np.nan)
    status = np.full(p.n, "ok", dtype=object)
    message = np.full(p.n, "", dtype=object)
    for i in range(p.n):
        pi = p.scalar(i)

        def fun(tt, yy, pi=pi):
            return vector_field(tt, yy, pi)

        def jac(tt, yy, pi=pi):
            return vector_field(tt, yy, pi, jacobian=True)[1]

        try:
            sol = solve_ivp(fun, (t0, t1), y0[i], method="LSODA", jac=jac, t_eval=t[keep],
                            rtol=REFERENCE_RTOL, atol=REFERENCE_ATOL,
                            max_step=REFERENCE_MAX_STEP_S)
        except Exception as exc:  # a failure is a status, never a crash of the batch
            status[i], message[i] = "solver_failed", f"{type(exc).__name__}: {exc}"
            continue
        if sol.status != 0 or sol.y.shape[1] != keep.sum() or not np.isfinite(sol.y).all():
            status[i], message[i] = "solver_failed", str(sol.message)
            continue
        y[i] = sol.y.T
    return Run(t[keep], y, status, message)
