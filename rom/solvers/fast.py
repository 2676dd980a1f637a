"""The fast integrator, compiled with numba and parallel over the designs of a batch:

- "ros34pw2" (default): ROS34PW2 (Rang & Angermann 2005), a four-stage
  third-order L-stable Rosenbrock W-method with an embedded second-order error estimate, its
  step free of the output grid (rom.solvers.kernels.ros34pw2), the samples interpolated
  (cubic Hermite) from the step that passes them;
- "ros2": the two-stage ROS2 (Verwer et al. 1999) with m steps per output sample, m adapted
  per sample (rom.solvers.kernels.ros2); the previous default, kept for comparison.

benchmarks/bench_simulator.py measures both against the reference (scipy LSODA)."""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

from rom.errors import InvalidOptionError, number_option
from rom.physics.compiled.model import pack_params
from rom.physics.model import N_STATES, STATE_SCALE
from rom.physics.params import ModelParams
from rom.physics.supply import FlowProfile, profile_for
from rom.solvers.kernels.ros2 import ros2_batch
from rom.solvers.kernels.ros34pw2 import ros34pw2_batch
from rom.solvers.run import Run, recorded_samples
from rom.status import DIVERGED, OK, STATUS

STEPPINGS = ("ros34pw2", "ros2")
ERROR_SCALE = STATE_SCALE  # the local error is measured in (1 mm, 1 m/s, 1 MPa)
# ros34pw2: steps within [dt / FREE_MAX_SUBSTEPS, FREE_MAX_STEP_SAMPLES dt] (78 ns .. 80 us at
# 50 kHz) hold the local error below FREE_TOL x ERROR_SCALE; calibrated on
# benchmarks/bench_simulator.py (3e-4 with 40 us steps passes its gates too, 25 % slower).
FREE_TOL = 1e-3
FREE_MAX_SUBSTEPS = 256
FREE_MAX_STEP_SAMPLES = 4.0
# ros2: steps per 20 us output sample adapt within [4, 32] (5 us .. 0.625 us) to hold the local
# error below FAST_TOL x ERROR_SCALE.
JACOBIAN_EVERY = 2  # steps per Jacobian / LU refresh
FAST_MIN_SUBSTEPS = 4
FAST_MAX_SUBSTEPS = 32
FAST_TOL = 1e-3


def integrate_fast(p: ModelParams, y0: np.ndarray, t0: float, t1: float, fs_hz: float,
                   record_from: float | None = None, tol: float | None = None,
                   stepping: str = "ros34pw2", min_substeps: int = FAST_MIN_SUBSTEPS,
                   max_substeps: int | None = None, substeps: int | None = None,
                   jacobian_every: int = JACOBIAN_EVERY,
                   max_step_samples: float = FREE_MAX_STEP_SAMPLES,
                   threads: int | None = None, profile: FlowProfile | None = None) -> Run:
    """Integrate designs `p` from y0 at t0 to t1, sampled at fs_hz (from `record_from`),
    in parallel over designs on `threads` threads (None: numba's default, one per core).

    stepping="ros34pw2": free steps between dt / max_substeps (default 256) and
    max_step_samples (default 4) x dt, holding the local error estimate below tol (default
    1e-3) x (1 mm, 1 m/s, 1 MPa). stepping="ros2": m steps per output sample, m adapting per sample
    between min_substeps and max_substeps (default 32) to hold the estimate below tol
    (default 1e-3) x the same scale; `substeps=k` fixes m = k (and selects ros2), J refreshed
    every `jacobian_every` steps. `Run.steps` is the mean number of steps per sample.
    profile: the mean supply flow as a piecewise-linear FlowProfile (None: constant Q0);
    ros34pw2 lands a step on each of its breakpoints.

    Parameters
    ----------
    p : ModelParams
        The SI parameters of n poppet designs.
    y0 : numpy.ndarray
        The initial states, n x 5 values (e.g. `rest_state`).
    t0 : float
        Start time [s].
    t1 : float
        End time [s], > t0.
    fs_hz : float
        Sample rate of the recorded states [Hz], > 0; its inverse is the output step dt.
    record_from : float, optional
        The first recorded time [s], within [t0, t1]; None records from t0.
    tol : float, optional
        The local error bound, > 0, relative to (1 mm, 1 m/s, 1 MPa); None is 1e-3.
    stepping : {"ros34pw2", "ros2"}
        The method: free steps with dense output, or ros2's m steps per sample.
    min_substeps : int
        ros2: the fewest steps per sample, >= 1.
    max_substeps : int, optional
        ros34pw2: the smallest step is dt / max_substeps (None: 256); ros2: the most steps
        per sample (None: 32); >= 1.
    substeps : int, optional
        A fixed number of ros2 steps per sample (selects ros2); None adapts.
    jacobian_every : int
        ros2: steps per Jacobian and LU refresh, >= 1.
    max_step_samples : float
        ros34pw2: the largest step, in output samples, in (0, 1e6].
    threads : int, optional
        Threads of the parallel batch, in [1, 4096] (capped at numba's); None is numba's
        default.
    profile : FlowProfile, optional
        A piecewise-linear mean supply flow; None holds each design's flow constant.

    Returns
    -------
    Run
        The recorded states, with `Run.steps`; a design that diverges has status
        ``diverged`` and NaN states (the others go on).

    Raises
    ------
    InvalidOptionError
        An unknown `stepping`, a step count that is not a whole number >= 1,
        min_substeps > max_substeps (ros2), `tol`, `max_step_samples` or `threads` out of
        range, or an invalid run (`recorded_samples`).

    Examples
    --------
    The first call compiles the kernels (a minute), so it is not run here:

    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.solvers import integrate_fast, rest_state
    >>> p = prepare(Design(flow_lpm=7.0), strict=True).params
    >>> run = integrate_fast(p, rest_state(p), 0.0, 0.002, 50000.0)  # doctest: +SKIP
    >>> run.y.shape, list(run.status)  # doctest: +SKIP
    ((1, 101, 5), ['ok'])
    """
    if stepping not in STEPPINGS:
        raise InvalidOptionError(f"stepping={stepping!r} must be one of {STEPPINGS}")
    if substeps is not None:
        stepping = "ros2"
        min_substeps = max_substeps = substeps
    free = stepping == "ros34pw2"
    if max_substeps is None:
        max_substeps = FREE_MAX_SUBSTEPS if free else FAST_MAX_SUBSTEPS
    tol = (FREE_TOL if free else FAST_TOL) if tol is None else tol
    for name, val in (("min_substeps", min_substeps), ("max_substeps", max_substeps),
                      ("jacobian_every", jacobian_every)):
        if isinstance(val, bool) or not isinstance(val, (int, float, np.integer, np.floating)) \
                or not np.isfinite(val) or int(val) != val or val < 1:
            raise InvalidOptionError(f"{name}={val!r} must be a whole number >= 1")
    if not free and min_substeps > max_substeps:
        raise InvalidOptionError(f"min_substeps={min_substeps} must not exceed "
                         f"max_substeps={max_substeps}")
    tol = number_option("tol", tol, 0, lo_open=True)
    max_step_samples = number_option("max_step_samples", max_step_samples, 0, 1e6, lo_open=True)
    if threads is not None:
        threads = int(number_option("threads", threads, 1, 4096, integer=True))
    t, keep, first = recorded_samples(t0, t1, fs_hz, record_from)
    prof = profile_for(p, profile)
    y0 = np.ascontiguousarray(np.asarray(y0, dtype=float).reshape(p.n, N_STATES))
    out = np.empty((p.n, int(keep.sum()), N_STATES))  # every sample is written; dead: NaN below
    alive = np.ones(p.n, dtype=bool)
    steps = np.zeros(p.n, dtype=np.int64)
    previous = numba.get_num_threads()
    if threads is not None:
        # numba.config sets NUMBA_NUM_THREADS through globals() at import: mypy cannot see it
        numba.set_num_threads(max(1, min(
            int(threads), numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]
    try:
        dt = 1.0 / fs_hz
        if free:
            h_min = dt / max_substeps
            ros34pw2_batch(pack_params(p), prof.t, prof.q, y0, float(t0), dt, len(t), first,
                           h_min,
                           max(dt * max_step_samples, h_min), h_min, ERROR_SCALE, float(tol),
                           out, alive, steps)
        else:
            ros2_batch(pack_params(p), prof.t, prof.q, y0, float(t0), dt, len(t), first,
                       int(min_substeps), int(max_substeps), int(jacobian_every), ERROR_SCALE,
                       float(tol), out, alive, steps)
    finally:
        numba.set_num_threads(previous)
    status = np.where(alive, OK, DIVERGED).astype(object)
    message = np.where(alive, "", STATUS[DIVERGED]).astype(object)
    out[~alive] = np.nan
    return Run(t[keep], out, status, message, steps / max(len(t) - 1, 1))


def refined_options(options: dict[str, Any] | None = None) -> dict[str, Any]:
    """Solver options of the fast integrator with every step halved: the step-halving check.
    Halving h cuts the local error estimate about 2^(q+1) x for an estimate of order q (ros2:
    first order, tol / 4; ros34pw2: second order, tol / 8), and the step bounds halve.

    Parameters
    ----------
    options : dict, optional
        Options of `integrate_fast` (None: its defaults); a ``substeps`` doubles.

    Returns
    -------
    dict
        The options with the tolerance cut and the step bounds halved; the others kept.

    Examples
    --------
    >>> from rom.solvers import refined_options
    >>> refined_options({"substeps": 8})
    {'substeps': 16}
    >>> refined_options()
    {'tol': 0.000125, 'max_substeps': 512, 'max_step_samples': 2.0}
    """
    o = dict(options or {})
    if o.get("substeps") is not None:
        return {**o, "substeps": 2 * o["substeps"]}
    if o.get("stepping", "ros34pw2") == "ros34pw2":
        return {**o, "tol": o.get("tol", FREE_TOL) / 8,
                "max_substeps": 2 * o.get("max_substeps", FREE_MAX_SUBSTEPS),
                "max_step_samples": o.get("max_step_samples", FREE_MAX_STEP_SAMPLES) / 2}
    return {**o, "tol": o.get("tol", FAST_TOL) / 4,
            "min_substeps": 2 * o.get("min_substeps", FAST_MIN_SUBSTEPS),
            "max_substeps": 2 * o.get("max_substeps", FAST_MAX_SUBSTEPS)}


__all__ = ["STEPPINGS", "ERROR_SCALE", "FREE_TOL", "FREE_MAX_SUBSTEPS", "FREE_MAX_STEP_SAMPLES",
           "JACOBIAN_EVERY", "FAST_MIN_SUBSTEPS", "FAST_MAX_SUBSTEPS", "FAST_TOL",
           "integrate_fast", "refined_options"]
