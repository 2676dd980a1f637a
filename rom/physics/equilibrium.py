"""Equilibrium of the poppet at the mean flow Q0, no ripple (docs/physics.md §4.1), batched.

All flows equal Q0, so p3 follows from the return line (Eq. 10), p2 from the orifices (Eq. 8)
and, for an opening x, p1 from the seat (Eq. 5). The force balance F(x) = 0 (Eq. 35 with the
spring, the flow force and the stop's penalty force exactly as in the dynamics) is solved by
Newton's method safeguarded by a bracket; dF/dx is exact (implicit differentiation of Q12 = Q0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rom.physics.flows import jet_velocity_for_flow, seat_area, seat_flow
from rom.physics.model import flow_force
from rom.physics.params import ModelParams

_LO_FRACTION = 1e-7  # lower end of the bracket, as a fraction of the stroke


@dataclass
class EquilibriumBatch:
    """Equilibria of n designs (SI arrays).

    Attributes
    ----------
    x : numpy.ndarray
        Opening [m].
    p1, p2, p3 : numpy.ndarray
        Inlet, spool-top and return chamber pressures [Pa].
    on_stop : numpy.ndarray
        Boolean: resting on the stroke limit.
    converged : numpy.ndarray
        Boolean: the equilibrium was found (the other entries are not meaningful otherwise).

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.equilibrium import solve_equilibrium
    >>> eq = solve_equilibrium(prepare([Design(), Design(flow_lpm=3.0)]).params, compiled=False)
    >>> (eq.x * 1e3).round(4), eq.converged, eq.y.shape
    (array([0.4518, 0.1916]), array([ True,  True]), (2, 5))
    """

    x: np.ndarray  # [m]
    p1: np.ndarray  # [Pa]
    p2: np.ndarray
    p3: np.ndarray
    on_stop: np.ndarray  # bool: resting on the stroke limit
    converged: np.ndarray  # bool

    def take(self, idx: int | np.ndarray | slice) -> EquilibriumBatch:
        """The equilibria of designs `idx` (a mask or indices).

        Parameters
        ----------
        idx : int array, bool mask or slice
            The designs to keep.

        Returns
        -------
        EquilibriumBatch
            The selected equilibria.
        """
        return EquilibriumBatch(self.x[idx], self.p1[idx], self.p2[idx], self.p3[idx],
                                self.on_stop[idx], self.converged[idx])

    @property
    def y(self) -> np.ndarray:
        """State vectors (n, 5) with v = 0."""
        return np.stack([self.x, np.zeros_like(self.x), self.p1, self.p2, self.p3], axis=1)


def _balance(x: np.ndarray, p: ModelParams, p2: np.ndarray,
             p3: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Force residual F(x) [N] and dF/dx [N/m] along the steady flow path."""
    area = seat_area(x, p.d1, p.sa, p.ca)
    kappa = 4 * p.sa / (p.nu * p.lam_c)
    u = jet_velocity_for_flow(p.Q0, p.cd_seat * area, kappa * x)
    dp = 0.5 * p.rho * u * u
    sf = seat_flow(x, dp, p)
    g, g_x, g_p = flow_force(sf, dp, p)
    beyond = np.maximum(x - p.X, 0.0)
    f = (p.A1 * (p2 + dp) + p.Aa * p2 - p.As * p3 - p.K * (p.x0 + x) - g - p.kc * beyond)
    ddp_dx = -sf.q_x / sf.q_p
    df = -p.K - g_x - p.kc * (x > p.X) + (p.A1 - g_p) * ddp_dx
    return f, df, dp


def solve_equilibrium(p: ModelParams, max_iter: int = 200, rtol: float = 4e-16,
                      compiled: bool = True) -> EquilibriumBatch:
    """Equilibria of the designs `p`; `converged` flags the ones found.

    compiled: run the numba version (rom.physics.compiled.equilibrium), the same algorithm
    one design at a time; False runs this numpy one (vectorized over designs), the definition
    it is tested against.

    Parameters
    ----------
    p : ModelParams
        The designs.
    max_iter : int
        Most Newton (or bisection) steps.
    rtol : float
        Relative tolerance on the opening.
    compiled : bool
        Run the numba version (default); False runs the numpy one.

    Returns
    -------
    EquilibriumBatch
        Opening and pressures per design, with `on_stop` and `converged`.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.equilibrium import solve_equilibrium
    >>> eq = solve_equilibrium(prepare(Design()).params, compiled=False)
    >>> (eq.x * 1e3).round(4), (eq.p1 / 1e6).round(3), eq.converged
    (array([0.4518]), array([1.902]), array([ True]))
    """
    if compiled:
        from rom.physics.compiled.equilibrium import solve_equilibrium_compiled

        x, p1, p2, p3, ok = solve_equilibrium_compiled(p, _LO_FRACTION, max_iter, rtol)
        return EquilibriumBatch(x, p1, p2, p3, x > p.X, ok)
    p3 = p.pt + p.Q0 / p.Gret  # Eq. (10)
    k_or = 2 * p.d_or / (p.nu * p.lam_c)
    u23 = jet_velocity_for_flow(p.Q0, p.cd_or * p.Aor, k_or)  # Eq. (8) inverted
    p2 = p3 + 0.5 * p.rho * u23 * u23
    lo = _LO_FRACTION * p.X
    f_x, _, _ = _balance(p.X, p, p2, p3)
    hi = np.where(f_x <= 0, p.X, p.X + 2 * np.maximum(f_x, 0) / p.kc + 1e-12)
    f_lo, _, _ = _balance(lo, p, p2, p3)
    f_hi = f_x.copy()  # hi = X where F(X) <= 0; beyond X only for designs pushed onto the stop
    beyond = np.flatnonzero(f_x > 0)
    if beyond.size:
        f_hi[beyond] = _balance(hi[beyond], p.take(beyond), p2[beyond], p3[beyond])[0]
    bracketed = (f_lo > 0) & (f_hi <= 0)
    x = np.where(f_x <= 0, 0.5 * p.X, p.X + np.maximum(f_x, 0) / p.kc)
    active = np.flatnonzero(bracketed)  # Newton runs on the unconverged designs only
    for _ in range(max_iter):
        if active.size == 0:
            break
        pa = p if active.size == p.n else p.take(active)
        xa, lo_a, hi_a = x[active], lo[active], hi[active]
        f, df, _ = _balance(xa, pa, p2[active], p3[active])
        lo_a = np.where(f > 0, xa, lo_a)
        hi_a = np.where(f <= 0, xa, hi_a)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_new = xa - f / df
        bad = ~np.isfinite(x_new) | (x_new <= lo_a) | (x_new >= hi_a)
        x_new = np.where(bad, 0.5 * (lo_a + hi_a), x_new)
        xtol = rtol * np.maximum(xa, 1e-9)
        done = (np.abs(x_new - xa) <= xtol) | (hi_a - lo_a <= xtol)
        x[active], lo[active], hi[active] = x_new, lo_a, hi_a
        active = active[~done]
    f, _, dp = _balance(x, p, p2, p3)
    scale = p.K * (p.x0 + p.X)
    converged = bracketed & np.isfinite(f) & (np.abs(f) < 1e-8 * scale)
    return EquilibriumBatch(x, p2 + dp, p2, p3, x > p.X, converged)


__all__ = ["EquilibriumBatch", "solve_equilibrium"]
