"""The full nonlinear poppet model (docs/physics.md §2): vector field and analytic Jacobian.

States y = (x, v, p1, p2, p3) [m, m/s, Pa, Pa, Pa], batched state-major: y has shape (5, n)
(each state a contiguous row), the Jacobian (5, 5, n).
This module is the vector field only (the definition); the integrators live in rom.solvers,
its compiled scalar copy in rom.physics.compiled.model.
"""

from __future__ import annotations

from typing import Literal, overload

import numpy as np

from rom.physics.flows import SeatFlow, orifice_flow, seat_flow
from rom.physics.params import COULOMB_VELOCITY_M_S, GAMMA_AIR, P_ATM, ModelParams
from rom.physics.supply import supply_flow

N_STATES = 5
STATE_SCALE = np.array([1e-3, 1.0, 1e6, 1e6, 1e6])  # x [m], v [m/s], p [Pa]: 1 mm, 1 m/s, 1 MPa


def bulk_modulus(pr: np.ndarray, p: ModelParams) -> tuple[np.ndarray, np.ndarray | float]:
    """Effective bulk modulus E_e(p) [Pa] and dE_e/dp [-].

    1/E_e = (1 - a)/E + a/(1.4 p), a = a0 (p_atm/p)^(1/1.4); constant E when a0 = 0.

    Parameters
    ----------
    pr : numpy.ndarray
        Chamber pressure [Pa] (floored at 1 kPa in the air term).
    p : ModelParams
        The designs (E, a0).

    Returns
    -------
    e : numpy.ndarray
        Effective bulk modulus [Pa].
    e_p : numpy.ndarray or float
        dE_e/dp [-] (0.0 when no design holds air).

    Examples
    --------
    >>> import numpy as np
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.model import bulk_modulus
    >>> p = prepare([Design(), Design(air_fraction_pct=1.0)]).params
    >>> e, e_p = bulk_modulus(np.array([1e6, 1e6]), p)
    >>> (e / 1e6).round(1)  # MPa: air at 1 MPa softens the fluid
    array([1400. ,  475.1])
    """
    if not np.any(p.a0 > 0):
        return p.E, 0.0
    pa = np.maximum(pr, 1e3)
    a = p.a0 * (P_ATM / pa) ** (1 / GAMMA_AIR)
    a_p = -a / (GAMMA_AIR * pa)
    inv = (1 - a) / p.E + a / (GAMMA_AIR * pa)
    inv_p = -a_p / p.E + a_p / (GAMMA_AIR * pa) - a / (GAMMA_AIR * pa * pa)
    inv_p = np.where(pr > 1e3, inv_p, 0.0)
    return 1 / inv, -inv_p / inv**2


def flow_force(sf: SeatFlow, dp: np.ndarray,
               p: ModelParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Steady flow force F_jet (closing) [N] and its partials in x and dp.

    Default: F_jet = k_jet 2 Cd(lam) A(x) dp cos(a) = k_jet cos(a) rho u Q12.
    Option "paper", Eq. (26): F_F = k_jet rho Q12^2 (1/A1 - sin(a)/Aor).

    Parameters
    ----------
    sf : SeatFlow
        The seat flow at the opening (rom.physics.flows.seat_flow).
    dp : numpy.ndarray
        Pressure drop p1 - p2 [Pa] (unused: `sf` holds what the force needs).
    p : ModelParams
        The designs (flow_force "paper" where `paper_force`).

    Returns
    -------
    g : numpy.ndarray
        Flow force [N], positive closing.
    g_x : numpy.ndarray
        dF/dx [N/m].
    g_p : numpy.ndarray
        dF/d(dp) [m^2].

    Examples
    --------
    >>> import numpy as np
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.flows import seat_flow
    >>> from rom.physics.model import flow_force
    >>> p = prepare(Design()).params
    >>> dp = np.array([1.19e6])
    >>> g, g_x, g_p = flow_force(seat_flow(np.array([0.45e-3]), dp, p), dp, p)
    >>> bool(g[0] > 0)
    True
    """
    kjc = p.kj * p.ca
    g = kjc * p.rho * sf.u * sf.q
    g_x = kjc * p.rho * sf.u * sf.q_x
    g_p = kjc * p.cd_seat * sf.area * (2 * sf.tanh_z + sf.z * sf.sech2_z)
    if np.any(p.paper_force):
        geo = p.kj * p.rho * (1 / p.A1 - p.sa / p.Aor)
        pf = p.paper_force
        g = np.where(pf, geo * sf.q**2, g)
        g_x = np.where(pf, 2 * geo * sf.q * sf.q_x, g_x)
        g_p = np.where(pf, 2 * geo * sf.q * sf.q_p, g_p)
    return g, g_x, g_p


def stop_force(x: np.ndarray, v: np.ndarray,
               p: ModelParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Penalty contact at the seat (x < 0) and the stroke limit (x > X) [N], with partials.

    F_stop = -k_c delta - 2 zeta_c sqrt(k_c m) v while penetrating by delta.

    Parameters
    ----------
    x : numpy.ndarray
        Spool position [m].
    v : numpy.ndarray
        Spool velocity [m/s].
    p : ModelParams
        The designs (X, kc, cc).

    Returns
    -------
    f : numpy.ndarray
        Contact force [N] (0 away from the seat and the stop).
    f_x : numpy.ndarray
        dF/dx [N/m].
    f_v : numpy.ndarray
        dF/dv [N s/m].

    Examples
    --------
    >>> import numpy as np
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.model import stop_force
    >>> p = prepare([Design(), Design()]).params
    >>> f, f_x, f_v = stop_force(np.array([-1e-6, 1e-4]), np.zeros(2), p)
    >>> f.round(3)  # N: 1 um into the seat pushes it open
    array([20.,  0.])
    """
    on_seat = x < 0
    on_stop = x > p.X
    contact = on_seat | on_stop
    pen = np.where(on_seat, x, np.where(on_stop, x - p.X, 0.0))  # signed penetration
    f = np.where(contact, -p.kc * pen - p.cc * v, 0.0)
    f_x = np.where(contact, -p.kc, 0.0)
    f_v = np.where(contact, -p.cc, 0.0)
    return f, f_x, f_v


@overload
def vector_field(t: float, y: np.ndarray, p: ModelParams, qin: np.ndarray | float | None = None,
                 jacobian: Literal[False] = False) -> np.ndarray: ...


@overload
def vector_field(t: float, y: np.ndarray, p: ModelParams, qin: np.ndarray | float | None = None, *,
                 jacobian: Literal[True]) -> tuple[np.ndarray, np.ndarray]: ...


@overload
def vector_field(t: float, y: np.ndarray, p: ModelParams, qin: np.ndarray | float | None = None,
                 jacobian: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]: ...


def vector_field(t: float, y: np.ndarray, p: ModelParams, qin: np.ndarray | float | None = None,
                 jacobian: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """dy/dt (5, n) of the 5-state model; with jacobian=True also d(dy/dt)/dy, (5, 5, n).

    t [s] (scalar), y (5, n); qin [m^3/s] overrides the supply Q0 (1 + eps sin w_r t)
    (equilibrium: qin = Q0; a flow profile: rom.physics.supply).

    Parameters
    ----------
    t : float
        Time [s].
    y : numpy.ndarray
        States (x, v, p1, p2, p3) [m, m/s, Pa, Pa, Pa], shape (5, n).
    p : ModelParams
        The n designs.
    qin : numpy.ndarray, optional
        Supply flow [m^3/s] per design; default the rippled supply at `t`.
    jacobian : bool
        Also return the analytic Jacobian.

    Returns
    -------
    dy : numpy.ndarray
        dy/dt, shape (5, n).
    jac : numpy.ndarray
        With `jacobian` only: d(dy/dt)/dy, shape (5, 5, n).

    Examples
    --------
    At the equilibrium every derivative is close to zero:

    >>> import numpy as np
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.equilibrium import solve_equilibrium
    >>> from rom.physics.model import vector_field
    >>> p = prepare(Design()).params
    >>> y = solve_equilibrium(p, compiled=False).y.T.copy()
    >>> dy, jac = vector_field(0.0, y, p, qin=p.Q0, jacobian=True)
    >>> dy.shape, jac.shape, bool(abs(dy[1, 0]) < 1e-3)
    ((5, 1), (5, 5, 1), True)
    """
    x, v, p1, p2, p3 = y
    if qin is None:
        qin = supply_flow(t, p)
    aa = p.Aa
    dp12 = p1 - p2
    sf = seat_flow(x, dp12, p)  # Eq. (3)-(5)
    q23, q23_p = orifice_flow(p2 - p3, p)  # Eq. (8)
    qret = p.Gret * (p3 - p.pt)  # Eq. (10)
    g, g_x, g_p = flow_force(sf, dp12, p)  # Eq. (26)/(31)
    fs, fs_x, fs_v = stop_force(x, v, p)
    rl = p.rho * p.L
    f_tr = rl * sf.q_x * v  # transient flow force, Eq. (33)
    th = np.tanh(v / COULOMB_VELOCITY_M_S)
    force = (p.A1 * p1 + aa * p2 - p.As * p3  # Eq. (35)
             - p.K * (p.x0 + x)  # Eq. (13)
             - p.cv * v  # Eq. (14), cylindrical part
             - p.Fc * th - g - f_tr + fs)
    n1 = qin - sf.q - p.A1 * v
    n2 = sf.q - q23 - aa * v
    n3 = q23 + p.As * v - qret
    v2e = p.V2 + aa * x
    v3e = p.V3 - p.As * x
    e1, e1_p = bulk_modulus(p1, p)
    e2, e2_p = bulk_modulus(p2, p)
    e3, e3_p = bulk_modulus(p3, p)
    dy = np.empty_like(y)
    dy[0] = v
    dy[1] = force / p.m
    dy[2] = e1 / p.V1 * n1  # Eq. (6) + displacement flow
    dy[3] = e2 / v2e * n2  # Eq. (7) + displacement flow
    dy[4] = e3 / v3e * n3  # Eq. (9) + displacement flow
    if not jacobian:
        return dy
    jac = np.zeros((N_STATES,) + y.shape)
    jac[0, 1] = 1.0
    im = 1 / p.m
    jac[1, 0] = (-p.K - g_x - rl * sf.q_xx * v + fs_x) * im
    jac[1, 1] = (-p.cv - p.Fc * (1 - th * th) / COULOMB_VELOCITY_M_S - rl * sf.q_x
                    + fs_v) * im
    f_p = g_p + rl * sf.q_xp * v
    jac[1, 2] = (p.A1 - f_p) * im
    jac[1, 3] = (aa + f_p) * im
    jac[1, 4] = -p.As * im
    c1 = e1 / p.V1
    jac[2, 0] = -c1 * sf.q_x
    jac[2, 1] = -c1 * p.A1
    jac[2, 2] = -c1 * sf.q_p + e1_p / p.V1 * n1
    jac[2, 3] = c1 * sf.q_p
    c2 = e2 / v2e
    jac[3, 0] = c2 * (sf.q_x - n2 * aa / v2e)
    jac[3, 1] = -c2 * aa
    jac[3, 2] = c2 * sf.q_p
    jac[3, 3] = -c2 * (sf.q_p + q23_p) + e2_p / v2e * n2
    jac[3, 4] = c2 * q23_p
    c3 = e3 / v3e
    jac[4, 0] = c3 * n3 * p.As / v3e
    jac[4, 1] = c3 * p.As
    jac[4, 3] = c3 * q23_p
    jac[4, 4] = -c3 * (q23_p + p.Gret) + e3_p / v3e * n3
    return dy, jac


__all__ = ["N_STATES", "STATE_SCALE", "bulk_modulus", "flow_force", "stop_force", "vector_field"]
