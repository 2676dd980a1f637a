"""The scalar (one design) copy of the vector field of `rom.physics.model` and its analytic
Jacobian, for the numba kernels; the parameters packed as rows of one array.

The numpy `rom.physics.model.vector_field` stays the definition; `tests/test_fast_kernel.py`
checks this copy against it (values and Jacobian) on random states.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rom.physics.params import COULOMB_VELOCITY_M_S, GAMMA_AIR, P_ATM, ModelParams

# Row of each parameter in the packed (N_PARAMS, n) array.
PARAM_ORDER = ("A1", "As", "Aor", "d1", "d_or", "sa", "ca", "m", "K", "x0", "X", "cv", "L",
               "V1", "V2", "V3", "Gret", "Q0", "pt", "rho", "nu", "E", "eps", "wr", "cd_seat",
               "cd_or", "lam_c", "kj", "kc", "cc", "Fc", "a0", "paper_force")
(A1, AS, AOR, D1, D_OR, SA, CA, M, K, X0, XMAX, CV, L, V1, V2, V3, GRET, Q0, PT, RHO, NU, E,
 EPS, WR, CD_SEAT, CD_OR, LAM_C, KJ, KC, CC, FC, A0, PAPER) = range(len(PARAM_ORDER))
_Z_SMALL = 1e-8
_VC = COULOMB_VELOCITY_M_S


def pack_params(p: ModelParams) -> np.ndarray:
    """(n, N_PARAMS) float array of the designs, one row per design, columns in PARAM_ORDER.

    Parameters
    ----------
    p : ModelParams
        The n designs (paper_force packed as 0.0 / 1.0).

    Returns
    -------
    numpy.ndarray
        C-contiguous float array, shape (n, len(PARAM_ORDER)).

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.compiled.model import PARAM_ORDER, pack_params
    >>> q = pack_params(prepare([Design(), Design(flow_lpm=3.0)]).params)
    >>> q.shape == (2, len(PARAM_ORDER)), (q[:, PARAM_ORDER.index("Q0")] * 60e3).round(6)
    (True, array([7., 3.]))
    """
    return np.ascontiguousarray(np.stack([np.asarray(getattr(p, f), dtype=float)
                                          for f in PARAM_ORDER]).T)


@njit(cache=True, error_model="numpy", inline="always")
def _bulk(pr: float, q: np.ndarray) -> tuple[float, float]:
    """E_e(p) and dE_e/dp (rom.physics.model.bulk_modulus)."""
    a0 = q[A0]
    if a0 <= 0.0:
        return q[E], 0.0
    pa = max(pr, 1e3)
    a = a0 * (P_ATM / pa) ** (1 / GAMMA_AIR)
    a_p = -a / (GAMMA_AIR * pa)
    inv = (1 - a) / q[E] + a / (GAMMA_AIR * pa)
    inv_p = 0.0
    if pr > 1e3:
        inv_p = -a_p / q[E] + a_p / (GAMMA_AIR * pa) - a / (GAMMA_AIR * pa * pa)
    return 1 / inv, -inv_p / (inv * inv)


@njit(cache=True, error_model="numpy", inline="always")
def seat_flow_1(x: float, dp: float, q: np.ndarray
                ) -> tuple[float, float, float, float, float, float, float, float, float,
                           float, float, float]:
    """Seat flow Q12 and its partials in x and dp (rom.physics.flows.seat_flow, Eq. 3-5), with the
    pieces the flow force and the second partials reuse:
    (qs, qs_x, qs_p, u, xs, kappa, area, a_x, z, th, s, sgn)."""
    sa, ca, d1, cd = q[SA], q[CA], q[D1], q[CD_SEAT]
    xs = max(x, 0.0)
    kappa = 4 * sa / (q[NU] * q[LAM_C])
    area = math.pi * xs * sa * (d1 - xs * sa * ca)
    a_x = math.pi * sa * (d1 - 2 * xs * sa * ca)
    sgn = 1.0 if dp > 0 else (-1.0 if dp < 0 else 0.0)
    u = math.sqrt(2 * abs(dp) / q[RHO])
    z = kappa * xs * u
    th = math.tanh(z)
    s = 1 - th * th
    qs = cd * sgn * u * area * th
    qs_x = cd * sgn * u * (a_x * th + area * s * kappa * u)
    tz = th / z if z > _Z_SMALL else 1.0
    qs_p = cd * area * kappa * xs * (tz + s) / q[RHO]
    return qs, qs_x, qs_p, u, xs, kappa, area, a_x, z, th, s, sgn


@njit(cache=True, error_model="numpy", inline="always")
def flow_force_1(qs: float, qs_x: float, qs_p: float, u: float, area: float, z: float,
                 th: float, s: float, q: np.ndarray) -> tuple[float, float, float]:
    """Steady flow force F_jet [N] and its partials in x and dp (rom.physics.model.flow_force)."""
    if q[PAPER] > 0.5:  # Eq. (26)
        geo = q[KJ] * q[RHO] * (1 / q[A1] - q[SA] / q[AOR])
        return geo * qs * qs, 2 * geo * qs * qs_x, 2 * geo * qs * qs_p
    kjc = q[KJ] * q[CA]  # Eq. (31)
    return (kjc * q[RHO] * u * qs, kjc * q[RHO] * u * qs_x,
            kjc * q[CD_SEAT] * area * (2 * th + z * s))


@njit(cache=True, error_model="numpy", inline="always")
def profile_segment(t: float, pt: np.ndarray, k: int) -> int:
    """The segment of a flow profile (breakpoint times pt, K of them) that holds t, searched
    forward from segment k: the largest j >= k with pt[j] <= t (0 before the first)."""
    last = pt.shape[0] - 1
    while k < last and pt[k + 1] <= t:
        k += 1
    return k


@njit(cache=True, error_model="numpy", inline="always")
def profile_value(t: float, pt: np.ndarray, pq: np.ndarray, k: int) -> tuple[float, float]:
    """Mean flow Q(t) [m^3/s] and dQ/dt of the piecewise-linear profile (pt, pq) on its
    segment k (rom.physics.supply.FlowProfile): constant outside the breakpoints."""
    if k >= pt.shape[0] - 1 or t < pt[0]:
        return pq[min(k, pt.shape[0] - 1)] if t >= pt[0] else pq[0], 0.0
    span = pt[k + 1] - pt[k]
    if span <= 0.0:
        return pq[k + 1], 0.0
    slope = (pq[k + 1] - pq[k]) / span
    return pq[k] + slope * (t - pt[k]), slope


@njit(cache=True, error_model="numpy", inline="always")
def vector_field_1(t: float, y: np.ndarray, q: np.ndarray, q_mean: float, dy: np.ndarray,
                   jac: np.ndarray, want_jac: bool) -> None:
    """dy/dt of one design (rom.physics.model.vector_field) into dy (5,); the Jacobian
    into jac (5, 5) when want_jac. y (5,), q: the design's packed parameters, q_mean: the
    mean supply flow at t [m^3/s] (q[Q0], or a flow profile's value)."""
    x, v, p1, p2, p3 = y[0], y[1], y[2], y[3], y[4]
    qin = q_mean * (1 + q[EPS] * math.sin(q[WR] * t))
    aa = q[AS] - q[A1]
    rho = q[RHO]
    qs, qs_x, qs_p, u, xs, kappa, area, a_x, z, th, s, sgn = seat_flow_1(x, p1 - p2, q)
    # return orifices, Eq. (8)
    dpo = p2 - p3
    ko = 2 * q[D_OR] / (q[NU] * q[LAM_C])
    uo = math.sqrt(2 * abs(dpo) / rho)
    zo = ko * uo
    tho = math.tanh(zo)
    sgo = 1.0 if dpo > 0 else (-1.0 if dpo < 0 else 0.0)
    coa = q[CD_OR] * q[AOR]
    q23 = coa * sgo * uo * tho
    qret = q[GRET] * (p3 - q[PT])  # Eq. (10)
    g, g_x, g_p = flow_force_1(qs, qs_x, qs_p, u, area, z, th, s, q)  # Eq. (26)/(31)
    # contacts
    xm = q[XMAX]
    pen = 0.0
    contact = False
    if x < 0:
        pen, contact = x, True
    elif x > xm:
        pen, contact = x - xm, True
    fs = -q[KC] * pen - q[CC] * v if contact else 0.0
    rl = rho * q[L]
    thv = math.tanh(v / _VC) if q[FC] != 0.0 else 0.0  # Coulomb friction, smoothed
    force = (q[A1] * p1 + aa * p2 - q[AS] * p3 - q[K] * (q[X0] + x) - q[CV] * v
             - q[FC] * thv - g - rl * qs_x * v + fs)  # Eq. (35), (13), (14), (33)
    n1 = qin - qs - q[A1] * v
    n2 = qs - q23 - aa * v
    n3 = q23 + q[AS] * v - qret
    v2e = q[V2] + aa * x
    v3e = q[V3] - q[AS] * x
    e1, e1_p = _bulk(p1, q)
    e2, e2_p = _bulk(p2, q)
    e3, e3_p = _bulk(p3, q)
    im = 1 / q[M]
    dy[0] = v
    dy[1] = force * im
    dy[2] = e1 / q[V1] * n1
    dy[3] = e2 / v2e * n2
    dy[4] = e3 / v3e * n3
    if not want_jac:
        return
    cd = q[CD_SEAT]
    a_xx = -2 * math.pi * q[SA] * q[SA] * q[CA]
    qs_xx = 0.0
    if x > 0:
        qs_xx = cd * sgn * u * (a_xx * th + 2 * a_x * s * kappa * u
                                - 2 * area * th * s * (kappa * u) ** 2)
    tz = th / z if z > _Z_SMALL else 1.0
    qs_xp = cd / rho * (a_x * kappa * xs * (tz + s) + 2 * area * kappa * s * (1 - z * th))
    tzo = tho / zo if zo > _Z_SMALL else 1.0
    q23_p = coa * ko * (tzo + 1 - tho * tho) / rho
    fs_x = -q[KC] if contact else 0.0
    fs_v = -q[CC] if contact else 0.0
    for i in range(5):
        for j in range(5):
            jac[i, j] = 0.0
    jac[0, 1] = 1.0
    jac[1, 0] = (-q[K] - g_x - rl * qs_xx * v + fs_x) * im
    jac[1, 1] = (-q[CV] - q[FC] * (1 - thv * thv) / _VC - rl * qs_x + fs_v) * im
    f_p = g_p + rl * qs_xp * v
    jac[1, 2] = (q[A1] - f_p) * im
    jac[1, 3] = (aa + f_p) * im
    jac[1, 4] = -q[AS] * im
    c1 = e1 / q[V1]
    jac[2, 0] = -c1 * qs_x
    jac[2, 1] = -c1 * q[A1]
    jac[2, 2] = -c1 * qs_p + e1_p / q[V1] * n1
    jac[2, 3] = c1 * qs_p
    c2 = e2 / v2e
    jac[3, 0] = c2 * (qs_x - n2 * aa / v2e)
    jac[3, 1] = -c2 * aa
    jac[3, 2] = c2 * qs_p
    jac[3, 3] = -c2 * (qs_p + q23_p) + e2_p / v2e * n2
    jac[3, 4] = c2 * q23_p
    c3 = e3 / v3e
    jac[4, 0] = c3 * n3 * q[AS] / v3e
    jac[4, 1] = c3 * q[AS]
    jac[4, 3] = c3 * q23_p
    jac[4, 4] = -c3 * (q23_p + q[GRET]) + e3_p / v3e * n3


@njit(cache=True, error_model="numpy")
def field_and_jacobian_1(t: float, y: np.ndarray, q: np.ndarray, q_mean: float, dy: np.ndarray,
                         jac: np.ndarray) -> None:
    """vector_field_1 with its Jacobian, behind a call (not inlined) for the integrator
    kernels: each inlined copy of the model adds about 10 s to a kernel's first compile (an
    inlined f and J in every stage: 54 s; f and J behind calls: 23 s), and the call costs
    no measurable time; the results are bit for bit those of the inlined copies."""
    vector_field_1(t, y, q, q_mean, dy, jac, True)


@njit(cache=True, error_model="numpy")
def field_1(t: float, y: np.ndarray, q: np.ndarray, q_mean: float, dy: np.ndarray,
            jac: np.ndarray) -> None:
    """vector_field_1 without its Jacobian (jac is not written), behind a call."""
    vector_field_1(t, y, q, q_mean, dy, jac, False)


__all__ = ["PARAM_ORDER", "pack_params", "seat_flow_1", "flow_force_1", "profile_segment",
           "profile_value", "vector_field_1", "field_and_jacobian_1", "field_1"]
