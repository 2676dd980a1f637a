"""The dsrv physics, batched over designs in SI (docs/physics.md "The second valve type"):

    m dv/dt = -c v - k (x + x0) + A p + F_contact        A = pi D^2 / 4
    (V/E) dp/dt = Q - Qv,   Qv = C_d pi D x sqrt(2 max(p, 0) / rho)   (x > 0; 0 on the seat)

p is the reservoir's gauge pressure over tank. The seat (x < 0) and the stop (x > X) are
penalty contacts, F = -k_c delta - 2 zeta_c sqrt(k_c m) v while penetrating by delta, as the
poppet's. The nondimensional groups (kappa, beta, delta, q) and the closed-form Hopf
boundary are Licsko, Champneys & Hos (2009)'s, with x_r = x0."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import numpy.typing as npt

from rom.physics.fluid import FLUIDS


@dataclass(frozen=True)
class DsrvParams:
    """SI parameters, one entry per design (arrays of shape (n,)).

    Attributes
    ----------
    D : numpy.ndarray
        Seat diameter [m].
    m : numpy.ndarray
        Moving mass [kg].
    c : numpy.ndarray
        Viscous damping [N s/m].
    k : numpy.ndarray
        Spring rate [N/m].
    x0 : numpy.ndarray
        Spring preload [m].
    X : numpy.ndarray
        Stroke limit [m].
    V : numpy.ndarray
        Reservoir volume [m^3].
    E : numpy.ndarray
        Bulk modulus [Pa].
    Cd : numpy.ndarray
        Seat discharge coefficient [-].
    Q : numpy.ndarray
        Pump flow [m^3/s].
    rho : numpy.ndarray
        Fluid density [kg/m^3].
    kc : numpy.ndarray
        Contact stiffness [N/m].
    zc : numpy.ndarray
        Contact damping ratio [-].

    Examples
    --------
    >>> from rom.valves.dsrv.features import design_columns
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.model import params_of
    >>> p = params_of(design_columns(DsrvDesign()))
    >>> p.n, float(p.Q[0] * 6e4)
    (1, 20.0)
    """

    D: npt.NDArray[np.float64]
    m: npt.NDArray[np.float64]
    c: npt.NDArray[np.float64]
    k: npt.NDArray[np.float64]
    x0: npt.NDArray[np.float64]
    X: npt.NDArray[np.float64]
    V: npt.NDArray[np.float64]
    E: npt.NDArray[np.float64]
    Cd: npt.NDArray[np.float64]
    Q: npt.NDArray[np.float64]
    rho: npt.NDArray[np.float64]
    kc: npt.NDArray[np.float64]
    zc: npt.NDArray[np.float64]

    @property
    def n(self) -> int:
        return len(self.D)

    @property
    def A(self) -> npt.NDArray[np.float64]:
        return math.pi / 4 * self.D ** 2

    @property
    def a(self) -> npt.NDArray[np.float64]:
        """Qv = a x sqrt(p): a = C_d pi D sqrt(2 / rho)."""
        return self.Cd * math.pi * self.D * np.sqrt(2.0 / self.rho)

    @property
    def cc(self) -> npt.NDArray[np.float64]:
        return 2 * self.zc * np.sqrt(self.kc * self.m)

    def take(self, idx: npt.ArrayLike | slice) -> DsrvParams:
        """The parameters of some designs.

        Parameters
        ----------
        idx : int array, bool mask or slice
            Which designs, as numpy indexing takes it.

        Returns
        -------
        DsrvParams
            Every array indexed by `idx`.
        """
        return DsrvParams(**{f.name: getattr(self, f.name)[idx] for f in fields(self)})

    def with_flow(self, q_m3s: npt.ArrayLike) -> DsrvParams:
        """The same designs at another pump flow.

        Parameters
        ----------
        q_m3s : float or numpy.ndarray
            The flow [m^3/s], one value or one per design.

        Returns
        -------
        DsrvParams
            A copy with ``Q`` set.
        """
        return DsrvParams(**{**{f.name: getattr(self, f.name) for f in fields(self)},
                             "Q": np.broadcast_to(np.asarray(q_m3s, float), self.D.shape)})


def params_of(cols: Mapping[str, Any]) -> DsrvParams:
    """SI parameters of design columns (public names and units; validated).

    Parameters
    ----------
    cols : mapping
        Every dsrv design column (`design_columns` gives them), already valid.

    Returns
    -------
    DsrvParams
        The designs in SI units, the density from the fluid at ``fluid_temp_c``.

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.features import design_columns
    >>> from rom.valves.dsrv.model import params_of
    >>> float(params_of(design_columns(DsrvDesign())).k[0])  # 20 N/mm
    20000.0
    """
    g = {k: np.atleast_1d(np.asarray(cols[k], dtype=float)) for k in cols if k != "fluid"}
    fluid = np.atleast_1d(np.asarray(cols["fluid"], dtype=object))
    rho = np.array([FLUIDS[f].rho(t) for f, t in np.broadcast(fluid, g["fluid_temp_c"])],
                   dtype=float)
    return DsrvParams(D=g["seat_diameter_mm"] * 1e-3, m=g["poppet_mass_g"] * 1e-3,
                      c=g["damping_n_s_per_m"], k=g["spring_rate_n_per_mm"] * 1e3,
                      x0=g["spring_preload_mm"] * 1e-3, X=g["max_stroke_mm"] * 1e-3,
                      V=g["reservoir_volume_cm3"] * 1e-6, E=g["bulk_modulus_mpa"] * 1e6,
                      Cd=g["discharge_coeff"], Q=g["flow_lpm"] / 6e4, rho=rho,
                      kc=g["contact_stiffness_n_per_mm"] * 1e3, zc=g["contact_damping_ratio"])


def groups(p: DsrvParams) -> dict[str, np.ndarray]:
    """The nondimensional groups with x_r = x0 (delta = 1): omega0 [rad/s], p_r [Pa],
    Q_r [m^3/s], kappa, beta, delta, q, and the stroke Y = X / x_r.

    Parameters
    ----------
    p : DsrvParams
        The designs.

    Returns
    -------
    dict of str to numpy.ndarray
        ``omega0``, ``p_r``, ``Q_r``, ``kappa``, ``beta``, ``delta``, ``q``, ``Y`` and the
        reference lift ``x_r`` [m], one value per design.

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.features import design_columns
    >>> from rom.valves.dsrv.model import groups, params_of
    >>> g = groups(params_of(design_columns(DsrvDesign())))
    >>> float(g["kappa"][0]), round(float(g["beta"][0]), 2), float(g["delta"][0])
    (5.0, 9.09, 1.0)
    """
    omega0 = np.sqrt(p.k / p.m)
    x_r = p.x0
    p_r = p.k * x_r / p.A
    q_r = p.a * x_r * np.sqrt(p_r)
    return {"omega0": omega0, "p_r": p_r, "Q_r": q_r, "kappa": p.c / np.sqrt(p.k * p.m),
            "beta": p.E * q_r / (p.V * p_r * omega0), "delta": p.x0 / x_r, "q": p.Q / q_r,
            "Y": p.X / x_r, "x_r": x_r}


def cracking_pressure(p: DsrvParams) -> np.ndarray:
    """p_c = k x0 / A [Pa] (gauge): the pressure that lifts the poppet off its seat.

    Parameters
    ----------
    p : DsrvParams
        The designs.

    Returns
    -------
    numpy.ndarray
        The cracking pressure per design [Pa], gauge.

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.features import design_columns
    >>> from rom.valves.dsrv.model import cracking_pressure, params_of
    >>> round(float(cracking_pressure(params_of(design_columns(DsrvDesign())))[0]) / 1e6, 2)
    7.96
    """
    return p.k * p.x0 / p.A


def open_lift(q: npt.ArrayLike, delta: npt.ArrayLike) -> np.ndarray:
    """y* >= 0 with y* sqrt(y* + delta) = q (the open equilibrium, nondimensional): Newton on
    y^3 + delta y^2 - q^2 from above, where the cubic is convex and increasing, so it
    converges monotonically.

    Parameters
    ----------
    q : float or numpy.ndarray
        The nondimensional flow, >= 0.
    delta : float or numpy.ndarray
        The nondimensional preload, > 0.

    Returns
    -------
    numpy.ndarray
        The nondimensional open lift y* (broadcast of `q` and `delta`).

    Examples
    --------
    >>> from rom.valves.dsrv.model import open_lift
    >>> y = float(open_lift(2.0, 1.0))
    >>> round(y * (y + 1.0) ** 0.5, 9)
    2.0
    """
    q, delta = np.asarray(q, float), np.asarray(delta, float)
    y: np.ndarray = q ** (2 / 3) + q / np.sqrt(delta)
    for _ in range(100):
        h = y ** 3 + delta * y ** 2 - q ** 2
        step = h / np.where(y > 0, 3 * y ** 2 + 2 * delta * y, 1.0)
        y = np.maximum(y - step, 0.0)
        if np.all(np.abs(step) <= 1e-15 * np.maximum(y, 1e-300)):
            break
    return y


@dataclass(frozen=True)
class DsrvEquilibrium:
    """The steady state of n designs.

    Attributes
    ----------
    x : numpy.ndarray
        The lift [m] (beyond the stroke limit X where the stop's contact is pressed in).
    p : numpy.ndarray
        The reservoir pressure [Pa], gauge.
    on_stop : numpy.ndarray of bool
        Resting on the stroke limit.
    """

    x: np.ndarray  # [m]
    p: np.ndarray  # [Pa], gauge
    on_stop: np.ndarray  # resting on the stroke limit

    @property
    def y(self) -> np.ndarray:
        """The state (x, v, p), (n, 3)."""
        return np.stack([self.x, np.zeros_like(self.x), self.p], axis=1)


def equilibrium(p: DsrvParams) -> DsrvEquilibrium:
    """The steady state at the pump flow Q > 0: open (k (x + x0) = A p, Q = Qv), or on the
    stroke limit where the open lift would exceed X (p from Q = a X sqrt(p); the stop's
    contact force holds the balance).

    Parameters
    ----------
    p : DsrvParams
        The designs, each at its pump flow Q > 0.

    Returns
    -------
    DsrvEquilibrium
        The lift, the pressure and whether it rests on the stop, per design.

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.features import design_columns
    >>> from rom.valves.dsrv.model import equilibrium, params_of
    >>> eq = equilibrium(params_of(design_columns(DsrvDesign())))
    >>> round(float(eq.x[0]) * 1e3, 4), round(float(eq.p[0]) / 1e6, 3), bool(eq.on_stop[0])
    (0.3128, 8.456, False)
    """
    g = groups(p)
    y = open_lift(g["q"], g["delta"])
    x = y * g["x_r"]
    on_stop = x > p.X
    pr = p.k * (x + p.x0) / p.A
    x_stop = p.X.copy()  # pressed into the stop: Q = a x sqrt(p), A p = k (x + x0) + k_c (x - X)
    for _ in range(30):
        p_stop = (p.Q / (p.a * x_stop)) ** 2
        x_stop = np.maximum((p.A * p_stop - p.k * p.x0 + p.kc * p.X) / (p.k + p.kc), p.X)
    return DsrvEquilibrium(np.where(on_stop, x_stop, x), np.where(on_stop, p_stop, pr),
                           on_stop)


def rhs(t: float, y: np.ndarray, p: DsrvParams) -> np.ndarray:
    """dy/dt of states y (n, 3) = (x, v, p) [SI].

    Parameters
    ----------
    t : float
        Time [s] (the system is autonomous: unused).
    y : numpy.ndarray
        The states, shape (n, 3): x [m], v [m/s], p [Pa] gauge.
    p : DsrvParams
        The n designs.

    Returns
    -------
    numpy.ndarray
        dy/dt, shape (n, 3): [m/s], [m/s^2], [Pa/s].

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.features import design_columns
    >>> from rom.valves.dsrv.model import equilibrium, params_of, rhs
    >>> p = params_of(design_columns(DsrvDesign()))
    >>> bool(abs(rhs(0.0, equilibrium(p).y, p)[0, 1]) < 1e-6)  # at rest there
    True
    """
    x, v, pr = y[:, 0], y[:, 1], y[:, 2]
    seat, stop = x < 0, x > p.X
    f_contact = (np.where(seat, -p.kc * x - p.cc * v, 0.0)
                 + np.where(stop, -p.kc * (x - p.X) - p.cc * v, 0.0))
    dv = (-p.c * v - p.k * (x + p.x0) + p.A * pr + f_contact) / p.m
    qv = np.where(x > 0, p.a * x * np.sqrt(np.maximum(pr, 0.0)), 0.0)
    dp = p.E / p.V * (p.Q - qv)
    return np.stack([v, dv, dp], axis=1)


def jacobian(t: float, y: np.ndarray, p: DsrvParams) -> np.ndarray:
    """d rhs / dy (n, 3, 3), exact wherever the right-hand side is smooth (off x = 0, X and
    p = 0).

    Parameters
    ----------
    t : float
        Time [s] (unused).
    y : numpy.ndarray
        The states, shape (n, 3).
    p : DsrvParams
        The n designs.

    Returns
    -------
    numpy.ndarray
        Shape (n, 3, 3): d(dy/dt)_i / dy_j.

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.features import design_columns
    >>> from rom.valves.dsrv.model import equilibrium, jacobian, params_of
    >>> p = params_of(design_columns(DsrvDesign()))
    >>> jacobian(0.0, equilibrium(p).y, p)[0, 1, :2].tolist()  # -k/m, -c/m
    [-4000000.0, -10000.0]
    """
    x, pr = y[:, 0], np.maximum(y[:, 2], 0.0)
    contact = (x < 0) | (x > p.X)
    open_ = x > 0
    sq = np.sqrt(pr)
    j = np.zeros((p.n, 3, 3))
    j[:, 0, 1] = 1.0
    j[:, 1, 0] = -(p.k + np.where(contact, p.kc, 0.0)) / p.m
    j[:, 1, 1] = -(p.c + np.where(contact, p.cc, 0.0)) / p.m
    j[:, 1, 2] = p.A / p.m
    j[:, 2, 0] = np.where(open_, -p.E / p.V * p.a * sq, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        j[:, 2, 2] = np.where(open_ & (pr > 0), -p.E / p.V * p.a * x / (2 * sq), 0.0)
    return j


def least_damped(eigenvalues: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per row of eigenvalues (n, k): the least damped one's damping ratio (the margin;
    -1 for a positive real eigenvalue), its frequency [Hz] and the largest real part [1/s].

    Parameters
    ----------
    eigenvalues : numpy.ndarray
        Complex, shape (n, k).

    Returns
    -------
    margin : numpy.ndarray
        The smallest damping ratio -Re / |lambda| per row.
    freq_hz : numpy.ndarray
        That eigenvalue's |Im| / 2 pi [Hz].
    sigma_max : numpy.ndarray
        The largest real part per row [1/s].

    Examples
    --------
    >>> import numpy as np
    >>> from rom.valves.dsrv.model import least_damped
    >>> zeta, f, s = least_damped(np.array([[-1 + 10j, -1 - 10j, -50]]))
    >>> round(float(zeta[0]), 4), round(float(f[0]), 4), float(s[0])
    (0.0995, 1.5915, -1.0)
    """
    mag = np.abs(eigenvalues)
    zeta = np.where(mag > 0, -eigenvalues.real / np.where(mag > 0, mag, 1.0), 0.0)
    i = np.argmin(zeta, axis=1)
    pick = eigenvalues[np.arange(len(i)), i]
    return zeta[np.arange(len(i)), i], np.abs(pick.imag) / (2 * np.pi), \
        eigenvalues.real.max(axis=1)


def linearize(p: DsrvParams, eq: DsrvEquilibrium | None = None
              ) -> tuple[DsrvEquilibrium, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(equilibrium, eigenvalues (n, 3), margin, freq_hz, sigma_max_per_s) of the exact
    linearization at the equilibrium.

    Parameters
    ----------
    p : DsrvParams
        The designs.
    eq : DsrvEquilibrium, optional
        Their equilibrium; None solves it (`equilibrium`).

    Returns
    -------
    tuple
        ``(eq, eigenvalues, margin, freq_hz, sigma_max_per_s)``: the equilibrium, the
        eigenvalues (n, 3) and `least_damped`'s three arrays.

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.features import design_columns
    >>> from rom.valves.dsrv.model import linearize, params_of
    >>> _, lam, margin, freq, _ = linearize(params_of(design_columns(DsrvDesign())))
    >>> lam.shape, round(float(margin[0]), 4), round(float(freq[0]))
    ((1, 3), 0.0365, 434)
    """
    eq = equilibrium(p) if eq is None else eq
    lam = np.linalg.eigvals(jacobian(0.0, eq.y, p))
    margin, freq, sigma = least_damped(lam)
    return eq, lam, margin, freq, sigma


def routh_hopf(kappa: float | np.ndarray, beta: float | np.ndarray, delta: float | np.ndarray,
               y: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The closed form at the open equilibrium of lift y (nondimensional): H =
    (kappa + beta f_p)(1 + kappa beta f_p) - beta (f_p + f_y) (stable where H > 0) and the
    crossing frequency omega^2 = 1 + kappa beta f_p (in units of omega0).

    Parameters
    ----------
    kappa : float or numpy.ndarray
        The nondimensional damping c / sqrt(k m).
    beta : float or numpy.ndarray
        The nondimensional compressibility group.
    delta : float or numpy.ndarray
        The nondimensional preload.
    y : float or numpy.ndarray
        The nondimensional open lift (`open_lift`).

    Returns
    -------
    h : numpy.ndarray
        The Routh-Hurwitz determinant H (stable where H > 0).
    omega : numpy.ndarray
        The crossing frequency over omega0.

    Examples
    --------
    >>> from rom.valves.dsrv.model import routh_hopf
    >>> h, w = routh_hopf(5.0, 9.0, 1.0, 0.0)  # just above cracking: unstable
    >>> float(h), float(w)
    (-4.0, 1.0)
    """
    f_y = np.sqrt(y + delta)
    f_p = y / (2 * np.sqrt(y + delta))
    h = (kappa + beta * f_p) * (1 + kappa * beta * f_p) - beta * (f_p + f_y)
    return h, np.sqrt(1 + kappa * beta * f_p)


__all__ = ["DsrvParams", "params_of", "groups", "cracking_pressure", "open_lift",
           "DsrvEquilibrium", "equilibrium", "rhs", "jacobian", "least_damped", "linearize",
           "routh_hopf"]
