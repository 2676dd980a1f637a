"""Time integrators of the full model, one interface for both:

    integrate(p, y0, t0, t1, fs_hz, record_from=None) -> Run

`reference`: scipy `solve_ivp` (LSODA, analytic Jacobian, rtol 1e-7, max step 20 us), one
design at a time. `fast`: a two-stage Rosenbrock method (ROS2, L-stable, a W-method so its
order holds with any Jacobian approximation), its step adapted per design and output sample,
compiled with numba and parallel over the designs of a batch (rom.fast_kernel).
A design that fails is flagged in `status`; the others go on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from scipy.integrate import solve_ivp

from rom.fast_kernel import pack_params, ros2_batch
from rom.model import N_STATES, vector_field
from rom.params import ModelParams

REFERENCE_RTOL = 1e-7
REFERENCE_ATOL = np.array([1e-10, 1e-7, 1.0, 1.0, 1.0])  # x [m], v [m/s], p [Pa]
REFERENCE_MAX_STEP_S = 20e-6
JACOBIAN_EVERY = 2  # steps per Jacobian / LU refresh
# Fast integrator: steps per 20 us output sample adapt within [4, 32] (5 us .. 0.625 us) to hold
# the local error below FAST_TOL x ERROR_SCALE; calibrated on benchmarks/bench_simulator.py.
FAST_MIN_SUBSTEPS = 4
FAST_MAX_SUBSTEPS = 32
FAST_TOL = 1e-3
ERROR_SCALE = np.array([1e-3, 1.0, 1e6, 1e6, 1e6])  # x [m], v [m/s], p [Pa]


@dataclass
class Run:
    """Sampled states of n designs: t (T,), y (n, T, 5); status "ok" or a failure code."""

    t: np.ndarray
    y: np.ndarray
    status: np.ndarray
    message: np.ndarray
    steps: np.ndarray | None = None  # fast: mean steps per output sample, per design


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


def integrate_fast(p: ModelParams, y0: np.ndarray, t0: float, t1: float, fs_hz: float,
                   record_from: float | None = None, tol: float = FAST_TOL,
                   min_substeps: int = FAST_MIN_SUBSTEPS, max_substeps: int = FAST_MAX_SUBSTEPS,
                   substeps: int | None = None, jacobian_every: int = JACOBIAN_EVERY,
                   threads: int | None = None) -> Run:
    """ROS2 (Verwer et al. 1999), L-stable, a W-method (order 2 with any W, so J and its LU
    are refreshed every `jacobian_every` steps only), compiled (rom.fast_kernel) and parallel
    over designs on `threads` threads (None: numba's default, one per core).

    Each design takes m steps per output sample, m adapting per sample between min_substeps
    and max_substeps (doubling / halving) to hold the local error estimate below
    tol x (1 mm, 1 m/s, 1 MPa); `substeps=k` fixes m = k. `Run.steps` is the mean m."""
    if substeps is not None:
        min_substeps = max_substeps = substeps
    for name, val in (("min_substeps", min_substeps), ("max_substeps", max_substeps),
                      ("jacobian_every", jacobian_every)):
        if int(val) != val or val < 1:
            raise ValueError(f"{name}={val!r} must be a whole number >= 1")
    if min_substeps > max_substeps:
        raise ValueError(f"min_substeps={min_substeps} must not exceed "
                         f"max_substeps={max_substeps}")
    if not (np.isfinite(tol) and tol > 0):
        raise ValueError(f"tol={tol!r} must be a positive number")
    t = sample_times(t0, t1, fs_hz)
    keep = t >= (t0 if record_from is None else record_from) - 0.5 / fs_hz
    first = int(np.argmax(keep))
    y0 = np.ascontiguousarray(np.asarray(y0, dtype=float).reshape(p.n, N_STATES))
    out = np.full((p.n, int(keep.sum()), N_STATES), np.nan)
    alive = np.ones(p.n, dtype=bool)
    steps = np.zeros(p.n, dtype=np.int64)
    previous = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    try:
        ros2_batch(pack_params(p), y0, float(t0), 1.0 / fs_hz, len(t), first,
                   int(min_substeps), int(max_substeps), int(jacobian_every), ERROR_SCALE,
                   float(tol), out, alive, steps)
    finally:
        numba.set_num_threads(previous)
    status = np.where(alive, "ok", "diverged").astype(object)
    message = np.where(alive, "", "the fast integrator produced a non-finite state").astype(object)
    out[~alive] = np.nan
    return Run(t[keep], out, status, message, steps / max(len(t) - 1, 1))


def refined_options(options: dict | None = None) -> dict:
    """Solver options of the fast integrator with every step halved: the step-halving check.
    Halving h cuts the local error estimate about 4x, hence tol / 4."""
    o = dict(options or {})
    if o.get("substeps") is not None:
        return {**o, "substeps": 2 * o["substeps"]}
    return {**o, "tol": o.get("tol", FAST_TOL) / 4,
            "min_substeps": 2 * o.get("min_substeps", FAST_MIN_SUBSTEPS),
            "max_substeps": 2 * o.get("max_substeps", FAST_MAX_SUBSTEPS)}


INTEGRATORS = {"reference": integrate_reference, "fast": integrate_fast}
