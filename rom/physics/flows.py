"""Flows through the seat and the return orifices, and their partial derivatives.

Orifice law with a laminar-turbulent discharge coefficient (docs/physics.md §2.2):
    Q = Cd(lam) A u sign(dp),  u = sqrt(2|dp|/rho),  Cd = Cd_max tanh(2 lam / lam_crit),
    lam = (D_h/nu) u,  so Cd = Cd_max tanh(k u) with k = 2 D_h / (nu lam_crit).
The seat has A(x) and D_h = 2 x sin(alpha); writing k = kappa x, kappa = 4 sin(alpha)/(nu lam_c).
All arrays are batched over designs; SI units.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

import numpy as np

if TYPE_CHECKING:
    from rom.physics.params import ModelParams

_Z_SMALL = 1e-8


def _tanh_over_z(z: np.ndarray, t: np.ndarray) -> np.ndarray:
    """tanh(z)/z, 1 at z -> 0."""
    return np.where(z > _Z_SMALL, t / np.maximum(z, _Z_SMALL), 1.0)


def seat_area(x: np.ndarray | float, d1: np.ndarray | float, sa: np.ndarray | float,
              ca: np.ndarray | float) -> np.ndarray:
    """Frustum seat flow area A(x) = pi x sin(a) (d1 - x sin(a) cos(a)) [m^2], 0 for x <= 0.

    Eq. (4), with the 1/2 that the paper's print drops (sin 2a / 2 = sin a cos a).

    Parameters
    ----------
    x : numpy.ndarray
        Opening [m].
    d1 : numpy.ndarray
        Seat diameter [m].
    sa : numpy.ndarray
        sin(alpha) of the cone half angle.
    ca : numpy.ndarray
        cos(alpha).

    Returns
    -------
    numpy.ndarray
        Flow area [m^2], broadcast shape of the inputs.

    Examples
    --------
    >>> import numpy as np
    >>> from rom.physics.flows import seat_area
    >>> a = seat_area(np.array([-1e-4, 0.5e-3]), 5e-3, np.sin(np.pi / 6), np.cos(np.pi / 6))
    >>> (a * 1e6).round(4)  # mm^2
    array([0.    , 3.7569])
    """
    xs = np.maximum(x, 0.0)
    return np.pi * xs * sa * (d1 - xs * sa * ca)


@dataclass
class SeatFlow:
    """Q12 [m^3/s] and its partials in x [m] and dp = p1 - p2 [Pa] (Eq. 3/5).

    Attributes
    ----------
    q : numpy.ndarray
        Seat flow Q12 [m^3/s].
    q_x, q_p : numpy.ndarray
        dQ12/dx [m^2/s] and dQ12/d(dp) [m^3/(s Pa)].
    q_xx, q_xp : numpy.ndarray
        Second partials d2Q12/dx2 and d2Q12/(dx d(dp)).
    u : numpy.ndarray
        Jet velocity sqrt(2 |dp| / rho) [m/s].
    area : numpy.ndarray
        Seat flow area A(x) [m^2].
    tanh_z : numpy.ndarray
        Cd / Cd_max = tanh(z).
    sech2_z : numpy.ndarray
        1 - tanh(z)^2.
    z : numpy.ndarray
        kappa x u, the argument of the discharge coefficient's tanh.
    """

    q: np.ndarray
    q_x: np.ndarray
    q_p: np.ndarray
    q_xx: np.ndarray
    q_xp: np.ndarray
    u: np.ndarray  # jet velocity sqrt(2|dp|/rho) [m/s]
    area: np.ndarray
    tanh_z: np.ndarray  # Cd / Cd_max
    sech2_z: np.ndarray
    z: np.ndarray


def seat_flow(x: np.ndarray, dp: np.ndarray, p: ModelParams) -> SeatFlow:
    """Seat flow of designs `p` (ModelParams) at opening x [m] and pressure drop dp [Pa].

    Parameters
    ----------
    x : numpy.ndarray
        Opening [m], one per design (closed for x <= 0).
    dp : numpy.ndarray
        Pressure drop p1 - p2 [Pa]; a negative drop gives a reverse flow.
    p : ModelParams
        The designs.

    Returns
    -------
    SeatFlow
        Q12 [m^3/s], its partials and the intermediate terms.

    Examples
    --------
    >>> import numpy as np
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.flows import seat_flow
    >>> p = prepare(Design()).params
    >>> sf = seat_flow(np.array([0.45e-3]), np.array([1.2e6]), p)
    >>> (sf.q * 60e3).round(3), sf.u.round(2)  # L/min, m/s
    (array([7.003]), array([49.12]))
    """
    open_ = x > 0
    xs = np.maximum(x, 0.0)
    sa, ca, d1, cd, rho = p.sa, p.ca, p.d1, p.cd_seat, p.rho
    kappa = 4 * sa / (p.nu * p.lam_c)
    a = np.pi * xs * sa * (d1 - xs * sa * ca)
    a_x = np.pi * sa * (d1 - 2 * xs * sa * ca)
    a_xx = -2 * np.pi * sa * sa * ca
    sgn = np.sign(dp)
    u = np.sqrt(2 * np.abs(dp) / rho)
    z = kappa * xs * u
    t = np.tanh(z)
    s = 1 - t * t
    q = cd * sgn * u * a * t
    q_x = cd * sgn * u * (a_x * t + a * s * kappa * u)
    q_xx = np.where(open_, cd * sgn * u * (a_xx * t + 2 * a_x * s * kappa * u
                                           - 2 * a * t * s * (kappa * u) ** 2), 0.0)
    tz = _tanh_over_z(z, t)
    q_p = cd * a * kappa * xs * (tz + s) / rho
    q_xp = cd / rho * (a_x * kappa * xs * (tz + s) + 2 * a * kappa * s * (1 - z * t))
    return SeatFlow(q, q_x, q_p, q_xx, q_xp, u, a, t, s, z)


def orifice_flow(dp: np.ndarray, p: ModelParams) -> tuple[np.ndarray, np.ndarray]:
    """Return-orifice flow Q23 [m^3/s] and dQ23/d(dp) for dp = p2 - p3 [Pa] (Eq. 8).

    Parameters
    ----------
    dp : numpy.ndarray
        Pressure drop p2 - p3 [Pa], one per design.
    p : ModelParams
        The designs.

    Returns
    -------
    q : numpy.ndarray
        Flow Q23 [m^3/s] (negative for a negative drop).
    q_p : numpy.ndarray
        dQ23/d(dp) [m^3/(s Pa)].

    Examples
    --------
    >>> import numpy as np
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.flows import orifice_flow
    >>> q, q_p = orifice_flow(np.array([0.13e6]), prepare(Design()).params)
    >>> (q * 60e3).round(3)  # L/min
    array([6.911])
    """
    k = 2 * p.d_or / (p.nu * p.lam_c)
    u = np.sqrt(2 * np.abs(dp) / p.rho)
    z = k * u
    t = np.tanh(z)
    q = p.cd_or * p.Aor * np.sign(dp) * u * t
    q_p = p.cd_or * p.Aor * k * (_tanh_over_z(z, t) + 1 - t * t) / p.rho
    return q, q_p


def jet_velocity_for_flow(q: np.ndarray, cd_area: np.ndarray, k: np.ndarray,
                          iters: int = 60) -> np.ndarray:
    """Velocity u > 0 with cd_area * u * tanh(k u) = q > 0 (inverse orifice law).

    Newton on s = ln u: phi(s) = s + ln tanh(k e^s) is increasing and concave, so Newton
    converges monotonically from any start.

    Parameters
    ----------
    q : numpy.ndarray
        Flow [m^3/s], positive.
    cd_area : numpy.ndarray
        Cd_max times the flow area [m^2].
    k : numpy.ndarray
        Coefficient of the discharge law's tanh [s/m] (2 D_h / (nu lam_crit)).
    iters : int
        Most Newton steps; it stops earlier once every step is below 1e-14 in ln u.

    Returns
    -------
    numpy.ndarray
        Jet velocity u [m/s].

    Examples
    --------
    >>> import numpy as np
    >>> from rom.physics.flows import jet_velocity_for_flow
    >>> u = jet_velocity_for_flow(np.array([1e-4]), np.array([2e-6]), np.array([10.0]))
    >>> bool(np.isclose(2e-6 * u * np.tanh(10.0 * u), 1e-4)[0])
    True
    """
    c = q / cd_area
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.log(np.maximum(c, np.sqrt(c / np.maximum(k, 1e-300))))
        target = np.log(c)
        for _ in range(iters):
            u = np.exp(s)
            z = k * u
            t = np.tanh(z)
            phi = s + np.log(t)
            dphi = 1 + z * (1 - t * t) / t
            step = (target - phi) / dphi
            s = s + step
            if np.all(np.abs(step) < 1e-14):
                break
    return cast(np.ndarray, np.exp(s))


__all__ = ["seat_area", "SeatFlow", "seat_flow", "orifice_flow", "jet_velocity_for_flow"]
