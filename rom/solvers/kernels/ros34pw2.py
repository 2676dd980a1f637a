"""ROS34PW2 (Rang & Angermann 2005): a four-stage, third-order, L-stable Rosenbrock W-method
with an embedded second-order solution, its step free of the output grid, dense output by
cubic Hermite (states and vector field at both ends of a step). Compiled with numba, parallel
over designs.

Stage i (Hairer & Wanner's form, gamma_i = sum_j<=i gamma_ij):
    (I - gamma h J) k_i = h f(t + alpha_i h, y + sum_j<i alpha_ij k_j)
                          + h J sum_j<i gamma_ij k_j + gamma_i h^2 df/dt
    y+ = y + sum b_i k_i, error estimate sum (b_i - bhat_i) k_i.
The only explicit time dependence of the model is the pump ripple in the inflow (Eq. 1), so
df/dt has one nonzero entry, dp1/dt's."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from rom.physics.compiled.linalg import _lu5, _solve5
from rom.physics.compiled.model import (
    EPS,
    V1,
    WR,
    _bulk,
    field_1,
    field_and_jacobian_1,
    profile_segment,
    profile_value,
)

GAMMA = 4.3586652150845900e-01
A21 = 8.7173304301691801e-01
A31, A32 = 8.4457060015369423e-01, -1.1299064236484185e-01
A41, A42, A43 = 0.0, 0.0, 1.0
G21 = -8.7173304301691801e-01
G31, G32 = -9.0338057013044082e-01, 5.4180672388095326e-02
G41, G42, G43 = 2.4212380706095346e-01, -1.2232505839045147e+00, 5.4526025533510214e-01
B1, B2, B3, B4 = (2.4212380706095346e-01, -1.2232505839045147e+00, 1.5452602553351020e+00,
                  4.3586652150845900e-01)
BH1, BH2, BH3, BH4 = (3.7810903145819369e-01, -9.6042292212423178e-02, 0.5,
                      2.1793326075422950e-01)
C2, C3, C4 = A21, A31 + A32, A41 + A42 + A43  # stage times
GS2, GS3, GS4 = G21 + GAMMA, G31 + G32 + GAMMA, G41 + G42 + G43 + GAMMA
SAFETY = 0.9
GROW_MAX = 3.0
SHRINK_MIN = 0.2


@njit(cache=True, error_model="numpy", inline="always")
def _hermite(s: float, h: float, ya: np.ndarray, fa: np.ndarray, yb: np.ndarray,
             fb: np.ndarray, dst: np.ndarray) -> None:
    """Cubic Hermite at fraction s of a step of length h from (ya, fa) to (yb, fb)."""
    s2 = s * s
    s3 = s2 * s
    h00 = 2 * s3 - 3 * s2 + 1
    h10 = s3 - 2 * s2 + s
    h01 = -2 * s3 + 3 * s2
    h11 = s3 - s2
    for a in range(5):
        dst[a] = h00 * ya[a] + h10 * h * fa[a] + h01 * yb[a] + h11 * h * fb[a]


@njit(cache=True, error_model="numpy", inline="always")
def _dp1_dt(t: float, p1: float, q: np.ndarray, q_mean: float, slope: float) -> float:
    """d/dt of dp1/dt at fixed state: E_e(p1) / V1 * dQin/dt, Qin = Q(t) (1 + eps sin w t)
    with Q(t) = q_mean and dQ/dt = slope on the profile's segment."""
    e1, _ = _bulk(p1, q)
    w = q[WR]
    # numpy's stubs type q[i] as Any; no float() here: the body must stay numba-compilable
    return e1 / q[V1] * (slope * (1 + q[EPS] * math.sin(w * t))  # type: ignore[no-any-return]
                         + q_mean * q[EPS] * w * math.cos(w * t))


@njit(cache=True, error_model="numpy", inline="always")
def _stage(w: np.ndarray, jac: np.ndarray, rhs: np.ndarray, h: float, comb: np.ndarray,
           gsum_h2_ft2: float, out: np.ndarray) -> None:
    """out = W^-1 (h rhs + h J comb + gsum_h2_ft2 e_p1), W already LU-factored."""
    for a in range(5):
        s = 0.0
        for b in range(5):
            s += jac[a, b] * comb[b]
        out[a] = h * (rhs[a] + s)
    out[2] += gsum_h2_ft2
    _solve5(w, out)


@njit(cache=True, error_model="numpy", parallel=True)
def ros34pw2_batch(params: np.ndarray, prof_t: np.ndarray, prof_q: np.ndarray,
                   y0: np.ndarray, t0: float, dt: float, n_samples: int, first: int,
                   h_min: float, h_max: float, h_start: float, scale: np.ndarray, tol: float,
                   out: np.ndarray, alive: np.ndarray, steps: np.ndarray) -> None:
    """ROS34PW2 for every design i (prange) from t0 over n_samples output samples dt apart.
    The error estimate (max over states of |y+ - yhat+| / (tol * scale)) decides: above 1 the
    step is redone shorter (unless h is at h_min, then it is kept); the next h is
    h * clip(0.9 err^(-1/3), 0.2, 3) within [h_min, h_max]; the first is h_start. J is the
    exact Jacobian at the step's start. Sample j (t0 + j dt) is interpolated from the step
    that passes it and goes to out[i, j - first] for j >= first; steps[i] counts every step
    tried. A non-finite state ends the design: alive[i] = False.
    The mean supply flow follows design i's piecewise-linear profile (prof_t[i], prof_q[i]);
    a step never crosses one of its breakpoints (it is shortened to land on it), so every
    stage sees one linear segment and df/dt is exact."""
    n = params.shape[0]
    t_end = t0 + (n_samples - 1) * dt
    for i in prange(n):
        q = params[i]
        pt = prof_t[i]
        pq = prof_q[i]
        n_break = pt.shape[0]
        y = y0[i].copy()
        yp = np.empty(5)
        fp = np.empty(5)
        f0 = np.empty(5)
        fs = np.empty(5)
        ys = np.empty(5)
        comb = np.zeros(5)
        k1 = np.empty(5)
        k2 = np.empty(5)
        k3 = np.empty(5)
        k4 = np.empty(5)
        yn = np.empty(5)
        jac = np.empty((5, 5))
        w = np.empty((5, 5))
        if first == 0 and out.shape[1] > 0:
            out[i, 0] = y
        t = t0
        h = h_start
        taken = 0
        j = 1
        seg = profile_segment(t, pt, 0)
        kink = t
        qm, slope = profile_value(t, pt, pq, seg)
        field_and_jacobian_1(t, y, q, qm, f0, jac)
        while j < n_samples:
            if t + h > t_end:
                h = max(t_end - t, 1e-3 * h_min)
            landing = False
            if seg < n_break - 1 and t >= pt[0]:
                kink = pt[seg + 1]
                if t + h > kink and kink - t > 1e-3 * h_min:
                    h = kink - t
                    landing = True
            elif t < pt[0] and t + h > pt[0] and pt[0] - t > 1e-3 * h_min:
                kink = pt[0]
                h = kink - t
                landing = True
            gh = GAMMA * h
            for a in range(5):
                for b in range(5):
                    w[a, b] = -gh * jac[a, b]
                w[a, a] += 1.0
            _lu5(w)
            ft = _dp1_dt(t, y[2], q, qm, slope) * h * h
            comb[:] = 0.0
            _stage(w, jac, f0, h, comb, GAMMA * ft, k1)
            for a in range(5):
                ys[a] = y[a] + A21 * k1[a]
                comb[a] = G21 * k1[a]
            field_1(t + C2 * h, ys, q, profile_value(t + C2 * h, pt, pq, seg)[0], fs, jac)
            _stage(w, jac, fs, h, comb, GS2 * ft, k2)
            for a in range(5):
                ys[a] = y[a] + A31 * k1[a] + A32 * k2[a]
                comb[a] = G31 * k1[a] + G32 * k2[a]
            field_1(t + C3 * h, ys, q, profile_value(t + C3 * h, pt, pq, seg)[0], fs, jac)
            _stage(w, jac, fs, h, comb, GS3 * ft, k3)
            for a in range(5):
                ys[a] = y[a] + A41 * k1[a] + A42 * k2[a] + A43 * k3[a]
                comb[a] = G41 * k1[a] + G42 * k2[a] + G43 * k3[a]
            field_1(t + C4 * h, ys, q, profile_value(t + C4 * h, pt, pq, seg)[0], fs, jac)
            _stage(w, jac, fs, h, comb, GS4 * ft, k4)
            err = 0.0
            finite = True
            for a in range(5):
                yn[a] = y[a] + B1 * k1[a] + B2 * k2[a] + B3 * k3[a] + B4 * k4[a]
                e = abs((B1 - BH1) * k1[a] + (B2 - BH2) * k2[a] + (B3 - BH3) * k3[a]
                        + (B4 - BH4) * k4[a]) / (tol * scale[a])
                if e > err:
                    err = e
                if not math.isfinite(yn[a]):
                    finite = False
            taken += 1
            if (err > 1.0 or not finite) and h > h_min * (1 + 1e-9):
                h = max(h_min, h * max(SHRINK_MIN, SAFETY * max(err, 1e-300) ** (-1 / 3)))
                continue
            if not finite:
                alive[i] = False
                break
            tp = t
            hp = h
            yp[:] = y
            fp[:] = f0
            y[:] = yn
            t = kink if landing else tp + hp
            seg = profile_segment(t, pt, seg)
            qm, slope = profile_value(t, pt, pq, seg)
            field_and_jacobian_1(t, y, q, qm, f0, jac)
            while j < n_samples and t0 + j * dt <= t + 1e-9 * dt:
                if first <= j < first + out.shape[1]:  # never past the buffer
                    s = (t0 + j * dt - tp) / hp
                    _hermite(s, hp, yp, fp, y, f0, out[i, j - first])
                j += 1
            fac = SAFETY * max(err, 1e-12) ** (-1 / 3)
            h = min(h_max, max(h_min, hp * min(GROW_MAX, max(SHRINK_MIN, fac))))
        steps[i] = taken


__all__ = ["GAMMA", "A21", "G21", "SAFETY", "GROW_MAX", "SHRINK_MIN", "ros34pw2_batch"]
