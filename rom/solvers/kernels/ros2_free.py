"""ROS2 with its step free of the output grid (issue #17): the same two-stage L-stable
Rosenbrock W-method as rom.solvers.kernels.ros2, a standard step controller on its embedded
first-order error estimate, and dense output (cubic Hermite on the states and the vector field
at both ends of a step) for the samples a step passes. Compiled with numba, parallel over
designs."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from rom.solvers.kernels.linalg import _lu5, _solve5
from rom.solvers.kernels.model import vector_field_1

GAMMA_ROS2 = 1 + 1 / math.sqrt(2)
SAFETY = 0.9
GROW_MAX = 2.0  # a step grows at most this much after an accepted one
SHRINK_MIN = 0.2  # and shrinks at most to this after a rejected one


@njit(cache=True, error_model="numpy", inline="always")
def _hermite(s, h, ya, fa, yb, fb, dst):
    """Cubic Hermite at fraction s of a step of length h from (ya, fa) to (yb, fb)."""
    s2 = s * s
    s3 = s2 * s
    h00 = 2 * s3 - 3 * s2 + 1
    h10 = s3 - 2 * s2 + s
    h01 = -2 * s3 + 3 * s2
    h11 = s3 - s2
    for a in range(5):
        dst[a] = h00 * ya[a] + h10 * h * fa[a] + h01 * yb[a] + h11 * h * fb[a]


@njit(cache=True, error_model="numpy", parallel=True)
def ros2_free_batch(params, y0, t0, dt, n_samples, first, h_min, h_max, h_start, scale, tol,
                    out, alive, steps):
    """For every design i (prange): W k1 = f(t, y); W k2 = f(t + h, y + h k1) - 2 k1;
    y+ = y + h (3 k1 + k2) / 2 with W = I - g h J(t, y). The local error estimate
    |h (k1 + k2) / 2| / (tol * scale) (max over states) decides: above 1 the step is redone
    shorter (unless h is at h_min); the next h is h * clip(0.9 / sqrt(err), 0.2, 2) within
    [h_min, h_max]. Sample j (t0 + j dt) is interpolated from the step that passes it and goes
    to out[i, j - first] for j >= first; steps[i] counts every step tried. A non-finite state
    ends the design: alive[i] = False."""
    n = params.shape[0]
    t_end = t0 + (n_samples - 1) * dt
    for i in prange(n):
        q = params[i]
        y = y0[i].copy()
        yp = np.empty(5)
        fp = np.empty(5)
        f0 = np.empty(5)
        k1 = np.empty(5)
        k2 = np.empty(5)
        yt = np.empty(5)
        yn = np.empty(5)
        jac = np.empty((5, 5))
        w = np.empty((5, 5))
        if first == 0:
            out[i, 0] = y
        t = t0
        h = h_start
        taken = 0
        j = 1
        vector_field_1(t, y, q, f0, jac, True)
        while j < n_samples:
            if t + h > t_end:
                h = max(t_end - t, 1e-3 * h_min)
            gh = GAMMA_ROS2 * h
            for a in range(5):
                for b in range(5):
                    w[a, b] = -gh * jac[a, b]
                w[a, a] += 1.0
            _lu5(w)
            k1[:] = f0
            _solve5(w, k1)
            for a in range(5):
                yt[a] = y[a] + h * k1[a]
            vector_field_1(t + h, yt, q, k2, jac, False)  # jac is only read
            for a in range(5):
                k2[a] -= 2 * k1[a]
            _solve5(w, k2)
            err = 0.0
            for a in range(5):
                yn[a] = y[a] + 1.5 * h * k1[a] + 0.5 * h * k2[a]
                e = abs(0.5 * h * (k1[a] + k2[a])) / (tol * scale[a])
                if e > err:
                    err = e
            taken += 1
            finite = True
            for a in range(5):
                if not math.isfinite(yn[a]):
                    finite = False
            if (err > 1.0 or not finite) and h > h_min * (1 + 1e-9):
                h = max(h_min, h * max(SHRINK_MIN, SAFETY / math.sqrt(max(err, 1e-300))))
                continue
            if not finite:
                alive[i] = False
                break
            tp = t
            hp = h
            yp[:] = y
            fp[:] = f0
            y[:] = yn
            t = tp + hp
            vector_field_1(t, y, q, f0, jac, True)  # f and J at the new point
            while j < n_samples and t0 + j * dt <= t + 1e-9 * dt:
                if j >= first:
                    s = (t0 + j * dt - tp) / hp
                    _hermite(s, hp, yp, fp, y, f0, out[i, j - first])
                j += 1
            fac = SAFETY / math.sqrt(max(err, 1e-10))
            h = min(h_max, max(h_min, hp * min(GROW_MAX, max(SHRINK_MIN, fac))))
        steps[i] = taken
