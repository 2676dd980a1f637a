"""Compiled (numba) equilibrium: `rom.physics.equilibrium.solve_equilibrium` one design at a time in
scalar form, parallel over designs for big batches. In numpy a query of one design pays the
per-operation overhead on one-element arrays about 400 times (1 ms of a 2 ms query).
`tests/test_fast_kernel.py` checks it against the numpy version, which stays the definition.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit, prange

from rom.physics.compiled.model import (
    A1,
    AOR,
    AS,
    CA,
    CD_OR,
    CD_SEAT,
    D1,
    D_OR,
    GRET,
    KC,
    LAM_C,
    NU,
    PT,
    Q0,
    RHO,
    SA,
    X0,
    XMAX,
    K,
    flow_force_1,
    pack_params,
    seat_flow_1,
    vector_field_1,
)

if TYPE_CHECKING:
    from rom.physics.params import ModelParams


@njit(cache=True, error_model="numpy")
def _jet_velocity(q: float, cd_area: float, k: float) -> float:
    """u > 0 with cd_area u tanh(k u) = q (rom.physics.flows.jet_velocity_for_flow)."""
    c = q / cd_area
    s = math.log(max(c, math.sqrt(c / max(k, 1e-300))))
    target = math.log(c)
    for _ in range(60):
        u = math.exp(s)
        z = k * u
        t = math.tanh(z)
        step = (target - (s + math.log(t))) / (1 + z * (1 - t * t) / t)
        s += step
        if abs(step) < 1e-14:
            break
    return math.exp(s)


@njit(cache=True, error_model="numpy")
def _balance(x: float, q: np.ndarray, p2: float, p3: float) -> tuple[float, float, float]:
    """Force residual F(x), dF/dx and dp along the steady flow path
    (rom.physics.equilibrium._balance)."""
    xs = max(x, 0.0)
    kappa = 4 * q[SA] / (q[NU] * q[LAM_C])
    area = math.pi * xs * q[SA] * (q[D1] - xs * q[SA] * q[CA])  # Eq. (4)
    u = _jet_velocity(q[Q0], q[CD_SEAT] * area, kappa * x)
    dp = 0.5 * q[RHO] * u * u
    qs, qs_x, qs_p, u, _, _, area, _, z, th, s, _ = seat_flow_1(x, dp, q)
    g, g_x, g_p = flow_force_1(qs, qs_x, qs_p, u, area, z, th, s, q)
    aa = q[AS] - q[A1]
    beyond = max(x - q[XMAX], 0.0)
    f = (q[A1] * (p2 + dp) + aa * p2 - q[AS] * p3 - q[K] * (q[X0] + x) - g - q[KC] * beyond)
    df = (-q[K] - g_x - (q[KC] if x > q[XMAX] else 0.0) + (q[A1] - g_p) * (-qs_x / qs_p))
    return f, df, dp


@njit(cache=True, error_model="numpy")
def _solve_one(q: np.ndarray, lo_fraction: float, max_iter: int, rtol: float,
               out: np.ndarray) -> None:
    """out = (x, p1, p2, p3, converged) of the design with packed parameters q: the bracket
    and safeguarded Newton of rom.physics.equilibrium.solve_equilibrium."""
    xm = q[XMAX]
    p3 = q[PT] + q[Q0] / q[GRET]  # Eq. (10)
    k_or = 2 * q[D_OR] / (q[NU] * q[LAM_C])
    u23 = _jet_velocity(q[Q0], q[CD_OR] * q[AOR], k_or)  # Eq. (8) inverted
    p2 = p3 + 0.5 * q[RHO] * u23 * u23
    lo = lo_fraction * xm
    f_x = _balance(xm, q, p2, p3)[0]
    if f_x <= 0:
        hi, f_hi, x = xm, f_x, 0.5 * xm
    else:
        hi = xm + 2 * f_x / q[KC] + 1e-12
        f_hi = _balance(hi, q, p2, p3)[0]
        x = xm + f_x / q[KC]
    f_lo = _balance(lo, q, p2, p3)[0]
    bracketed = f_lo > 0 and f_hi <= 0
    if bracketed:
        for _ in range(max_iter):
            f, df, _dp = _balance(x, q, p2, p3)
            if f > 0:
                lo = x
            else:
                hi = x
            x_new = x - f / df if df != 0 else math.nan
            if not math.isfinite(x_new) or x_new <= lo or x_new >= hi:
                x_new = 0.5 * (lo + hi)
            xtol = rtol * max(x, 1e-9)
            done = abs(x_new - x) <= xtol or hi - lo <= xtol
            x = x_new
            if done:
                break
    f, _df, dp = _balance(x, q, p2, p3)
    scale = q[K] * (q[X0] + xm)
    out[0], out[1], out[2], out[3] = x, p2 + dp, p2, p3
    out[4] = 1.0 if bracketed and math.isfinite(f) and abs(f) < 1e-8 * scale else 0.0


@njit(cache=True, error_model="numpy")
def _serial(params: np.ndarray, lo_fraction: float, max_iter: int, rtol: float,
            out: np.ndarray) -> None:
    for i in range(params.shape[0]):
        _solve_one(params[i], lo_fraction, max_iter, rtol, out[i])


@njit(cache=True, error_model="numpy", parallel=True)
def _parallel(params: np.ndarray, lo_fraction: float, max_iter: int, rtol: float,
              out: np.ndarray) -> None:
    for i in prange(params.shape[0]):
        _solve_one(params[i], lo_fraction, max_iter, rtol, out[i])


PARALLEL_FROM = 1024  # designs; below, waking the thread pool costs more than it saves


def solve_equilibrium_compiled(p: ModelParams, lo_fraction: float, max_iter: int, rtol: float
                               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                          np.ndarray]:
    """(x, p1, p2, p3, converged) arrays of the designs `p` (ModelParams).

    The numba copy of rom.physics.equilibrium.solve_equilibrium (compiled=False), one design
    at a time, on parallel threads from PARALLEL_FROM designs.

    Parameters
    ----------
    p : ModelParams
        The designs.
    lo_fraction : float
        Lower end of the bracket, as a fraction of the stroke.
    max_iter : int
        Most Newton (or bisection) steps.
    rtol : float
        Relative tolerance on the opening.

    Returns
    -------
    x, p1, p2, p3 : numpy.ndarray
        Opening [m] and chamber pressures [Pa] per design.
    converged : numpy.ndarray
        Boolean per design: the equilibrium was found.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.compiled.equilibrium import solve_equilibrium_compiled
    >>> x, p1, p2, p3, ok = solve_equilibrium_compiled(prepare(Design()).params, 1e-7, 200, 4e-16)
    >>> (x * 1e3).round(4), ok
    (array([0.4518]), array([ True]))
    """
    out = np.empty((p.n, 5))
    run = _parallel if p.n >= PARALLEL_FROM else _serial
    run(pack_params(p), lo_fraction, max_iter, rtol, out)
    return out[:, 0], out[:, 1], out[:, 2], out[:, 3], out[:, 4] > 0.5


@njit(cache=True, error_model="numpy")
def _jacobians_serial(params: np.ndarray, y: np.ndarray, out: np.ndarray) -> None:
    dy = np.empty(5)
    for i in range(params.shape[0]):
        vector_field_1(0.0, y[i], params[i], params[i][Q0], dy, out[i], True)


@njit(cache=True, error_model="numpy", parallel=True)
def _jacobians_parallel(params: np.ndarray, y: np.ndarray, out: np.ndarray) -> None:
    for i in prange(params.shape[0]):
        dy = np.empty(5)
        vector_field_1(0.0, y[i], params[i], params[i][Q0], dy, out[i], True)


def jacobians_compiled(p: ModelParams, y: np.ndarray) -> np.ndarray:
    """(n, 5, 5) Jacobians of the designs `p` at states y (n, 5), at t = 0 (the supply at its
    mean: sin(0) = 0), from the scalar kernel (tested against rom.physics.model).

    Parameters
    ----------
    p : ModelParams
        The n designs.
    y : numpy.ndarray
        States (x, v, p1, p2, p3) [m, m/s, Pa, Pa, Pa], shape (n, 5).

    Returns
    -------
    numpy.ndarray
        Jacobians d(dy/dt)/dy, SI, shape (n, 5, 5).

    Examples
    --------
    >>> import numpy as np
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.compiled.equilibrium import jacobians_compiled
    >>> from rom.physics.equilibrium import solve_equilibrium
    >>> from rom.physics.model import vector_field
    >>> p = prepare(Design()).params
    >>> y = solve_equilibrium(p, compiled=False).y
    >>> jac = jacobians_compiled(p, y)
    >>> _, ref = vector_field(0.0, y.T.copy(), p, qin=p.Q0, jacobian=True)
    >>> jac.shape, bool(np.allclose(jac, np.moveaxis(ref, -1, 0), rtol=1e-9, atol=1e-3))
    ((1, 5, 5), True)
    """
    out = np.empty((p.n, 5, 5))
    run = _jacobians_parallel if p.n >= PARALLEL_FROM else _jacobians_serial
    run(pack_params(p), np.ascontiguousarray(y, dtype=float), out)
    return out


__all__ = ["PARALLEL_FROM", "solve_equilibrium_compiled", "jacobians_compiled"]
