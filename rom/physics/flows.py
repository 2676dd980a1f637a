"""Flows through the seat and the return orifices, and their partial derivatives.

Orifice law with a laminar-turbulent discharge coefficient (docs/physics.md §2.2):
    Q = Cd(lam) A u sign(dp),  u = sqrt(2|dp|/rho),  Cd = Cd_max tanh(2 lam / lam_crit),
    lam = (D_h/nu) u,  so Cd = Cd_max tanh(k u) with k = 2 D_h / (nu lam_crit).
The seat has A(x) and D_h = 2 x sin(alpha); writing k = kappa x, kappa = 4 sin(alpha)/(nu lam_c).
All arrays are batched over designs; SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_Z_SMALL = 1e-8


def _tanh_over_z(z: np.ndarray, t: np.ndarray) -> np.ndarray:
    """tanh(z)/z, 1 at z -> 0."""
    return np.where(z > _Z_SMALL, t / np.maximum(z, _Z_SMALL), 1.0)


def seat_area(x, d1, sa, ca):
    """Frustum seat flow area A(x) = pi x sin(a) (d1 - x sin(a) cos(a)) [m^2], 0 for x <= 0.

    Eq. (4), with the 1/2 that the paper's print drops (sin 2a / 2 = sin a cos a)."""
    xs = np.maximum(x, 0.0)
    return np.pi * xs * sa * (d1 - xs * sa * ca)


@dataclass
class SeatFlow:
    """Q12 [m^3/s] and its partials in x [m] and dp = p1 - p2 [Pa] (Eq. 3/5)."""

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


def seat_flow(x, dp, p) -> SeatFlow:
    """Seat flow of designs `p` (ModelParams) at opening x [m] and pressure drop dp [Pa]."""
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


def orifice_flow(dp, p):
    """Return-orifice flow Q23 [m^3/s] and dQ23/d(dp) for dp = p2 - p3 [Pa] (Eq. 8)."""
    k = 2 * p.d_or / (p.nu * p.lam_c)
    u = np.sqrt(2 * np.abs(dp) / p.rho)
    z = k * u
    t = np.tanh(z)
    q = p.cd_or * p.Aor * np.sign(dp) * u * t
    q_p = p.cd_or * p.Aor * k * (_tanh_over_z(z, t) + 1 - t * t) / p.rho
    return q, q_p


def jet_velocity_for_flow(q, cd_area, k, iters: int = 60):
    """Velocity u > 0 with cd_area * u * tanh(k u) = q > 0 (inverse orifice law).

    Newton on s = ln u: phi(s) = s + ln tanh(k e^s) is increasing and concave, so Newton
    converges monotonically from any start."""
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
    return np.exp(s)


__all__ = ["seat_area", "SeatFlow", "seat_flow", "orifice_flow", "jet_velocity_for_flow"]
