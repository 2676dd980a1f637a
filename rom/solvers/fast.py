"""The fast integrator: a two-stage Rosenbrock method (ROS2, Verwer et al. 1999; L-stable, a
W-method so its order holds with any Jacobian approximation), its step adapted per design and
output sample, compiled with numba (rom.solvers.kernels.ros2) and parallel over the designs."""

from __future__ import annotations

import numba
import numpy as np

from rom.physics.model import N_STATES, STATE_SCALE
from rom.physics.params import ModelParams
from rom.solvers.kernels.model import pack_params
from rom.solvers.kernels.ros2 import ros2_batch
from rom.solvers.kernels.ros2_free import ros2_free_batch
from rom.solvers.run import Run, sample_times

JACOBIAN_EVERY = 2  # steps per Jacobian / LU refresh
# Steps per 20 us output sample adapt within [4, 32] (5 us .. 0.625 us) to hold the local error
# below FAST_TOL x ERROR_SCALE; calibrated on benchmarks/bench_simulator.py.
FAST_MIN_SUBSTEPS = 4
FAST_MAX_SUBSTEPS = 32
FAST_TOL = 1e-3
STEPPINGS = ("free", "grid")
FREE_MAX_STEP_SAMPLES = 2.0  # free stepping: the longest step, in output samples
ERROR_SCALE = STATE_SCALE  # the local error is measured in (1 mm, 1 m/s, 1 MPa)


def integrate_fast(p: ModelParams, y0: np.ndarray, t0: float, t1: float, fs_hz: float,
                   record_from: float | None = None, tol: float = FAST_TOL,
                   min_substeps: int = FAST_MIN_SUBSTEPS, max_substeps: int = FAST_MAX_SUBSTEPS,
                   substeps: int | None = None, jacobian_every: int = JACOBIAN_EVERY,
                   threads: int | None = None, stepping: str = "grid",
                   max_step_samples: float = FREE_MAX_STEP_SAMPLES) -> Run:
    """ROS2 (Verwer et al. 1999), L-stable, a W-method (order 2 with any W, so J and its LU
    are refreshed every `jacobian_every` steps only), compiled (rom.solvers.kernels.ros2)
    and parallel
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
    if stepping not in STEPPINGS:
        raise ValueError(f"stepping={stepping!r} must be one of {STEPPINGS}")
    if not (np.isfinite(max_step_samples) and max_step_samples > 0):
        raise ValueError(f"max_step_samples={max_step_samples!r} must be a positive number")
    if substeps is not None:
        stepping = "grid"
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
        dt = 1.0 / fs_hz
        if stepping == "free":
            ros2_free_batch(pack_params(p), y0, float(t0), dt, len(t), first,
                            dt / max_substeps, dt * max_step_samples, dt / max_substeps,
                            ERROR_SCALE, float(tol), out, alive, steps)
        else:
            ros2_batch(pack_params(p), y0, float(t0), dt, len(t), first,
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
