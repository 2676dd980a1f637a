"""The dsrv's compiled kernel: classical RK4 on the 3-state model, in parallel over designs.

Three states and no stiff chamber (the reservoir's pressure mode, E/V dQv/dp, is slower than
the poppet), so an explicit step resolving the fastest mode is cheaper than an implicit
one: the step is 0.3 over the fastest rate of the contact, the poppet and the reservoir, and at
most a quarter of the sampling interval (rk4_step_s). The samples are
the states every `every` steps. Checked against scipy's Radau (tests/test_dsrv.py)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numba
import numpy as np

if TYPE_CHECKING:
    from rom.valves.dsrv.model import DsrvParams


@numba.njit(cache=True, inline="always")
def _f(x: float, v: float, p: float, D: float, m: float, c: float, k: float, x0: float,
       X: float, V: float, E: float, a: float, Q: float, kc: float,
       cc: float) -> tuple[float, float, float]:
    fc = 0.0
    if x < 0.0:
        fc = -kc * x - cc * v
    elif x > X:
        fc = -kc * (x - X) - cc * v
    dv = (-c * v - k * (x + x0) + math.pi / 4 * D * D * p + fc) / m
    qv = a * x * math.sqrt(p) if (x > 0.0 and p > 0.0) else 0.0
    return v, dv, E / V * (Q - qv)


@numba.njit(parallel=True, cache=True)
def rk4_runs(pars: np.ndarray, y0: np.ndarray, dt: np.ndarray, n_steps: int, every: int,
             record_from: int) -> np.ndarray:
    """pars (n, 14): D m c k x0 X V E a Q kc cc (SI), the pump flow's rate of change dQ/dt
    [m3/s2] (a ramp: Q + dQ/dt t; 0 holds it) and a spare; y0 (n, 3); dt (n,).
    Returns the sampled states (n, samples, 3) from step `record_from` on."""
    n = pars.shape[0]
    n_rec = (n_steps - record_from) // every + 1
    out = np.empty((n, n_rec, 3))
    for i in numba.prange(n):
        D, m, c, k, x0, X, V, E, a, Q0, kc, cc, qr = pars[i, :13]
        h = dt[i]
        x, v, p = y0[i, 0], y0[i, 1], y0[i, 2]
        r = 0
        for s in range(n_steps + 1):
            if s >= record_from and (s - record_from) % every == 0 and r < n_rec:
                out[i, r, 0] = x
                out[i, r, 1] = v
                out[i, r, 2] = p
                r += 1
            if s == n_steps:
                break
            t = s * h
            Qa, Qm, Qb = Q0 + qr * t, Q0 + qr * (t + h / 2), Q0 + qr * (t + h)
            k1 = _f(x, v, p, D, m, c, k, x0, X, V, E, a, Qa, kc, cc)
            k2 = _f(x + h / 2 * k1[0], v + h / 2 * k1[1], p + h / 2 * k1[2],
                    D, m, c, k, x0, X, V, E, a, Qm, kc, cc)
            k3 = _f(x + h / 2 * k2[0], v + h / 2 * k2[1], p + h / 2 * k2[2],
                    D, m, c, k, x0, X, V, E, a, Qm, kc, cc)
            k4 = _f(x + h * k3[0], v + h * k3[1], p + h * k3[2],
                    D, m, c, k, x0, X, V, E, a, Qb, kc, cc)
            x += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            v += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            p += h / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
    return out


def pack(p: DsrvParams, q_rate_m3_s2: float = 0.0) -> np.ndarray:
    """The kernel's parameter rows of DsrvParams p (a flow ramp of q_rate_m3_s2).

    Parameters
    ----------
    p : DsrvParams
        The n designs.
    q_rate_m3_s2 : float
        The pump flow's rate of change dQ/dt [m^3/s^2]; 0 holds it.

    Returns
    -------
    numpy.ndarray
        Shape (n, 14): D m c k x0 X V E a Q kc cc (SI), the flow rate and a spare 0.

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.features import design_columns
    >>> from rom.valves.dsrv.model import params_of
    >>> p = params_of(design_columns(DsrvDesign()))
    >>> from rom.valves.dsrv.kernel import pack
    >>> pack(p, 1e-4).shape, float(pack(p, 1e-4)[0, 12])
    ((1, 14), 0.0001)
    """
    z = np.zeros(p.n)
    return np.stack([p.D, p.m, p.c, p.k, p.x0, p.X, p.V, p.E, p.a, p.Q, p.kc, p.cc,
                     z + q_rate_m3_s2, z], axis=1).astype(float)


STEP_RATE = 0.3  # h times the fastest rate: RK4 is stable to 2.8, accurate well below


def rk4_step_s(p: DsrvParams, fs_hz: float,
               p_max: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The step (STEP_RATE over the fastest rate: the contact's frequency, the contact's
    damping, the reservoir's pressure mode at p_max) as an integer fraction `sub` (at least
    4) of the sampling interval: (step [s], sub).

    Parameters
    ----------
    p : DsrvParams
        The n designs.
    fs_hz : float
        The sample rate [Hz].
    p_max : float or numpy.ndarray
        The highest reservoir pressure expected [Pa] (floored at 1 Pa).

    Returns
    -------
    step_s : numpy.ndarray
        The step per design [s].
    sub : numpy.ndarray of int
        Steps per sampling interval, >= 4.

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.features import design_columns
    >>> from rom.valves.dsrv.model import params_of
    >>> p = params_of(design_columns(DsrvDesign()))
    >>> from rom.valves.dsrv.kernel import rk4_step_s
    >>> step, sub = rk4_step_s(p, 50000.0, 2e7)
    >>> step.tolist(), sub.tolist()
    ([4e-06], [5])
    """
    fast = np.maximum.reduce([np.sqrt((p.k + p.kc) / p.m), (p.c + p.cc) / p.m,
                              p.E / p.V * p.a * p.X / (2 * np.sqrt(np.maximum(p_max, 1.0)))])
    sub = np.maximum(4, np.ceil(fast / (STEP_RATE * fs_hz))).astype(int)
    return 1.0 / (fs_hz * sub), sub


def run(p: DsrvParams, y0: np.ndarray, t_end_s: float, fs_hz: float, record_from_s: float = 0.0,
        q_rate_m3_s2: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Every design of p from y0 (n, 3) to t_end_s: (t (T,), states (n, T, 3)). Designs run
    at a common step: the finest any of them needs. q_rate_m3_s2: the pump flow ramps from
    p.Q at this rate (0: held).

    Parameters
    ----------
    p : DsrvParams
        The n designs.
    y0 : numpy.ndarray
        The initial states, shape (n, 3): x [m], v [m/s], p [Pa].
    t_end_s : float
        The run's length [s].
    fs_hz : float
        The sample rate [Hz].
    record_from_s : float
        The first recorded time [s] (rounded to a sample).
    q_rate_m3_s2 : float
        The pump flow's rate of change [m^3/s^2].

    Returns
    -------
    t : numpy.ndarray
        The recorded times (T,) [s], from `record_from_s`.
    y : numpy.ndarray
        The states (n, T, 3); a design that diverges has non-finite entries.

    Examples
    --------
    The first call compiles the kernel (seconds), so it is not run here:

    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.features import design_columns
    >>> from rom.valves.dsrv.model import params_of
    >>> p = params_of(design_columns(DsrvDesign()))
    >>> from rom.valves.dsrv.kernel import run
    >>> from rom.valves.dsrv.model import equilibrium
    >>> t, y = run(p, equilibrium(p).y, 0.01, 50000.0)  # doctest: +SKIP
    >>> t.shape, y.shape  # doctest: +SKIP
    ((501,), (1, 501, 3))
    """
    p_max = np.maximum(y0[:, 2], p.k * (p.X + p.x0) / p.A) * 2
    _, sub = rk4_step_s(p, fs_hz, p_max)
    every = int(sub.max())
    dt = np.full(p.n, 1.0 / (fs_hz * every))
    n_steps = int(round(t_end_s * fs_hz)) * every
    start = int(round(record_from_s * fs_hz)) * every
    y = rk4_runs(pack(p, q_rate_m3_s2), np.ascontiguousarray(y0, float), dt, n_steps, every,
                 start)
    t = (start + every * np.arange(y.shape[1])) * dt[0]
    return t, y


__all__ = ["rk4_runs", "pack", "STEP_RATE", "rk4_step_s", "run"]
