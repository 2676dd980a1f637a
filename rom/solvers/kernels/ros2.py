"""The ROS2 loop of the fast integrator (rom.solvers.fast) with its per-design step control,
compiled with numba and parallel over designs."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from rom.physics.compiled.linalg import _lu5, _solve5
from rom.physics.compiled.model import (
    field_1,
    field_and_jacobian_1,
    profile_segment,
    profile_value,
)

GAMMA_ROS2 = 1 + 1 / math.sqrt(2)


@njit(cache=True, error_model="numpy", parallel=True)
def ros2_batch(params: np.ndarray, prof_t: np.ndarray, prof_q: np.ndarray, y0: np.ndarray,
               t0: float, dt: float, n_samples: int, first: int, m_min: int, m_max: int,
               jacobian_every: int, scale: np.ndarray, tol: float, out: np.ndarray,
               alive: np.ndarray, steps: np.ndarray) -> None:
    """ROS2 for every design i (prange), m steps of dt/m per output interval dt:
    W k1 = f(t, y); W k2 = f(t + h, y + h k1) - 2 k1; y+ = y + h (3 k1 + k2)/2, W = I - g h J,
    J refreshed every `jacobian_every` steps and at each interval's start.
    m adapts per design and interval among m_min, 2 m_min, ..., m_max (fixed when equal): the
    local error estimate of the embedded first-order solution y + h k1, |h (k1 + k2)/2|, is
    held below tol * scale (per state); an interval over it is redone with 2 m, and after an
    interval below 1/16 of it (one halving of h cuts it about 4x) m halves. Sample j goes to
    out[i, j - first] for j >= first; steps[i] counts the steps taken (redone ones too). A
    non-finite state ends the design: alive[i] = False. The mean supply flow follows design
    i's piecewise-linear profile (prof_t[i], prof_q[i]), evaluated at each stage time."""
    n = params.shape[0]
    for i in prange(n):
        q = params[i]
        pt = prof_t[i]
        pq = prof_q[i]
        seg = 0
        y = y0[i].copy()
        y_start = np.empty(5)
        f0 = np.empty(5)
        f1 = np.empty(5)
        yt = np.empty(5)
        w = np.empty((5, 5))
        if first == 0 and out.shape[1] > 0:
            out[i, 0] = y
        m = m_max  # start fine: the opening transient
        taken = 0
        j = 1
        while j < n_samples:
            h = dt / m
            gh = GAMMA_ROS2 * h
            y_start[:] = y
            err = 0.0
            for s in range(m):
                tn = t0 + (j - 1) * dt + s * h
                seg = profile_segment(tn, pt, seg if tn >= pt[min(seg, pt.shape[0] - 1)] else 0)
                qm = profile_value(tn, pt, pq, seg)[0]
                qm1 = profile_value(tn + h, pt, pq, profile_segment(tn + h, pt, seg))[0]
                if s % jacobian_every == 0:
                    field_and_jacobian_1(tn, y, q, qm, f0, w)
                    for a in range(5):
                        for b in range(5):
                            w[a, b] *= -gh
                        w[a, a] += 1.0
                    _lu5(w)
                else:
                    field_1(tn, y, q, qm, f0, w)
                _solve5(w, f0)  # k1
                for a in range(5):
                    yt[a] = y[a] + h * f0[a]
                field_1(tn + h, yt, q, qm1, f1, w)
                for a in range(5):
                    f1[a] -= 2 * f0[a]
                _solve5(w, f1)  # k2
                for a in range(5):
                    y[a] += 1.5 * h * f0[a] + 0.5 * h * f1[a]
                    e = abs(0.5 * h * (f0[a] + f1[a])) / (tol * scale[a])
                    if e > err:
                        err = e
            taken += m
            if err > 1.0 and 2 * m <= m_max:
                y[:] = y_start  # redo the interval with steps half as long
                m *= 2
                continue
            finite = True
            for a in range(5):
                if not math.isfinite(y[a]):
                    finite = False
            if not finite:
                alive[i] = False
                break
            if first <= j < first + out.shape[1]:  # never past the buffer
                out[i, j - first] = y
            if err < 1.0 / 16 and m // 2 >= m_min:
                m //= 2
            j += 1
        steps[i] = taken


__all__ = ["GAMMA_ROS2", "ros2_batch"]
