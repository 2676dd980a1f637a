"""Time integrators of the full model, one interface for both:

    integrate(p, y0, t0, t1, fs_hz, record_from=None) -> Run

`reference`: scipy `solve_ivp` (LSODA, analytic Jacobian, rtol 1e-7, max step 20 us), one
design at a time. `fast`: a batched two-stage Rosenbrock method (ROS2, L-stable, a W-method so
its order holds with any Jacobian approximation) with a fixed step, vectorized over designs.
A design that fails is flagged in `status`; the others go on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from rom.model import N_STATES, vector_field
from rom.params import ModelParams

REFERENCE_RTOL = 1e-7
REFERENCE_ATOL = np.array([1e-10, 1e-7, 1.0, 1.0, 1.0])  # x [m], v [m/s], p [Pa]
REFERENCE_MAX_STEP_S = 20e-6
JACOBIAN_EVERY = 2  # steps per Jacobian / LU refresh
FAST_SUBSTEPS = 8  # ROS2 steps per output sample (50 kHz -> 2.5 us); see benchmarks/


@dataclass
class Run:
    """Sampled states of n designs: t (T,), y (n, T, 5); status "ok" or a failure code."""

    t: np.ndarray
    y: np.ndarray
    status: np.ndarray
    message: np.ndarray


def sample_times(t0: float, t1: float, fs_hz: float) -> np.ndarray:
    n = int(round((t1 - t0) * fs_hz)) + 1
    return t0 + np.arange(n) / fs_hz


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


def _lu5(w: np.ndarray) -> np.ndarray:
    """In-place batched LU, no pivoting, of W = I - gamma h J stored (5, 5, n); row 0 is
    (1, -gamma h, 0, 0, 0) because dx/dt = v. W is dominated by its diagonal for the steps
    used. Every operation is on a contiguous (n,) row."""
    for i in range(1, N_STATES):
        w[i, 1] -= w[i, 0] * w[0, 1]  # k = 0: only column 1 fills in (w[0, 0] = 1)
    for k in range(1, N_STATES - 1):
        inv = 1.0 / w[k, k]
        for i in range(k + 1, N_STATES):
            lik = w[i, k]
            lik *= inv
            for j in range(k + 1, N_STATES):
                w[i, j] -= lik * w[k, j]
    return w


def _solve5(lu: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve with the factors of `_lu5`; b (5, n) is overwritten and returned."""
    for i in range(1, N_STATES):
        for j in range(i):
            b[i] -= lu[i, j] * b[j]
    for i in range(N_STATES - 1, -1, -1):
        for j in range(i + 1, N_STATES):
            b[i] -= lu[i, j] * b[j]
        b[i] /= lu[i, i]
    return b


GAMMA_ROS2 = 1 + 1 / np.sqrt(2)


def integrate_fast(p: ModelParams, y0: np.ndarray, t0: float, t1: float, fs_hz: float,
                   record_from: float | None = None, substeps: int = FAST_SUBSTEPS,
                   jacobian_every: int = JACOBIAN_EVERY) -> Run:
    """Batched fixed-step ROS2 (Verwer et al. 1999):
    W k1 = f(t, y); W k2 = f(t + h, y + h k1) - 2 k1; y+ = y + h (3 k1 + k2)/2, W = I - g h J.
    ROS2 is a W-method (order 2 with any W), so J and its LU are refreshed every
    `jacobian_every` steps only."""
    t = sample_times(t0, t1, fs_hz)
    keep = t >= (t0 if record_from is None else record_from) - 0.5 / fs_hz
    first = int(np.argmax(keep))
    h = 1.0 / (fs_hz * substeps)
    gh = GAMMA_ROS2 * h
    y0 = np.asarray(y0, dtype=float)
    y = np.array(y0.T, order="C")  # (5, n), a copy
    n = p.n
    out = np.full((int(keep.sum()), N_STATES, n), np.nan)
    alive = np.ones(n, dtype=bool)
    diag = np.arange(N_STATES)
    if first == 0:
        out[0] = y
    step = 0
    for j in range(1, len(t)):
        for s in range(substeps):
            tn = t[j - 1] + s * h
            if step % jacobian_every == 0:
                f0, w = vector_field(tn, y, p, jacobian=True)
                w *= -gh
                w[diag, diag] += 1.0
                _lu5(w)
            else:
                f0 = vector_field(tn, y, p)
            step += 1
            k1 = _solve5(w, f0)
            f1 = vector_field(tn + h, y + h * k1, p)
            f1 -= 2 * k1
            k2 = _solve5(w, f1)
            k1 *= 1.5 * h
            k2 *= 0.5 * h
            y += k1
            y += k2
        bad = ~np.isfinite(y).all(axis=0)
        if bad.any():
            alive &= ~bad
            y[:, bad] = y0[bad].T
        if j >= first:
            out[j - first] = y
    status = np.where(alive, "ok", "diverged").astype(object)
    message = np.where(alive, "", "the fast integrator produced a non-finite state").astype(object)
    out = np.moveaxis(out, -1, 0)  # (n, T, 5)
    out[~alive] = np.nan
    return Run(t[keep], out, status, message)


INTEGRATORS = {"reference": integrate_reference, "fast": integrate_fast}
