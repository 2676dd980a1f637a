"""Design columns -> SI model parameters, batched (the one place where units are converted).

`ModelParams` holds one numpy array per parameter, shape (n,), for n designs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import cast

import numpy as np

from rom.physics.fluid import FLUIDS

P_ATM = 101325.0  # [Pa]
GAMMA_AIR = 1.4
COULOMB_VELOCITY_M_S = 1e-4  # smoothing of sign(v) in the Coulomb friction: tanh(v / v_c)


@dataclass
class ModelParams:
    """SI parameters of n designs (all arrays of shape (n,)).

    Attributes
    ----------
    A1, As, Aor : numpy.ndarray
        Seat area pi d1^2/4, spool piston area pi d3^2/4 (Eq. 35's A3) and total return
        orifice area n_or pi d_or^2/4 (Eq. 8's A3) [m^2].
    d1, d_or : numpy.ndarray
        Seat and orifice diameters [m].
    sa, ca : numpy.ndarray
        sin(alpha) and cos(alpha) of the cone half angle.
    m : numpy.ndarray
        Moving mass [kg].
    K : numpy.ndarray
        Spring rate [N/m].
    x0 : numpy.ndarray
        Spring preload [m].
    X : numpy.ndarray
        Stroke limit [m].
    cv : numpy.ndarray
        Viscous friction mu pi d3 L2 / h [N s/m] (Eq. 14).
    L : numpy.ndarray
        Damping length [m] (Eq. 33).
    V1, V2, V3 : numpy.ndarray
        Inlet, spool-top and return chamber volumes [m^3].
    Gret : numpy.ndarray
        Laminar return-line conductance pi d^4/(128 mu l) [m^3/(s Pa)] (Eq. 10).
    Q0 : numpy.ndarray
        Mean supply flow [m^3/s].
    pt : numpy.ndarray
        Tank pressure [Pa].
    rho, nu, mu : numpy.ndarray
        Density [kg/m^3], kinematic [m^2/s] and dynamic [Pa s] viscosity.
    E : numpy.ndarray
        Bulk modulus of the pure fluid [Pa].
    eps : numpy.ndarray
        Supply ripple amplitude [-] (a fraction of Q0).
    wr : numpy.ndarray
        Ripple angular frequency [rad/s].
    cd_seat, cd_or : numpy.ndarray
        Cd_max of the seat and of the orifices.
    lam_c : numpy.ndarray
        Critical flow number.
    kj : numpy.ndarray
        Jet force coefficient.
    kc : numpy.ndarray
        Contact stiffness [N/m].
    cc : numpy.ndarray
        Contact damping 2 zeta_c sqrt(k_c m) [N s/m].
    Fc : numpy.ndarray
        Coulomb friction [N].
    a0 : numpy.ndarray
        Air volume fraction at atmospheric pressure [-].
    paper_force : numpy.ndarray
        Boolean: the design's flow_force is "paper" (Eq. 26).

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> p = prepare([Design(), Design(flow_lpm=3.0)]).params
    >>> p.n, (p.Q0 * 60e3).round(6), p.d1
    (2, array([7., 3.]), array([0.005, 0.005]))
    """

    A1: np.ndarray  # seat area pi d1^2/4 [m^2]
    As: np.ndarray  # spool piston area pi d3^2/4 [m^2] (Eq. 35's A3)
    Aor: np.ndarray  # total return orifice area n_or pi d_or^2/4 [m^2] (Eq. 8's A3)
    d1: np.ndarray  # seat diameter [m]
    d_or: np.ndarray  # orifice diameter [m]
    sa: np.ndarray  # sin(alpha)
    ca: np.ndarray  # cos(alpha)
    m: np.ndarray  # moving mass [kg]
    K: np.ndarray  # spring rate [N/m]
    x0: np.ndarray  # preload [m]
    X: np.ndarray  # stroke limit [m]
    cv: np.ndarray  # viscous friction mu pi d3 L2 / h [N s/m] (Eq. 14)
    L: np.ndarray  # damping length [m] (Eq. 33)
    V1: np.ndarray  # [m^3]
    V2: np.ndarray  # [m^3]
    V3: np.ndarray  # [m^3]
    Gret: np.ndarray  # laminar return line conductance pi d^4/(128 mu l) [m^3/(s Pa)] (Eq. 10)
    Q0: np.ndarray  # mean supply flow [m^3/s]
    pt: np.ndarray  # tank pressure [Pa]
    rho: np.ndarray  # [kg/m^3]
    nu: np.ndarray  # [m^2/s]
    mu: np.ndarray  # [Pa s]
    E: np.ndarray  # bulk modulus [Pa]
    eps: np.ndarray  # ripple amplitude [-]
    wr: np.ndarray  # ripple angular frequency [rad/s]
    cd_seat: np.ndarray  # Cd_max of the seat
    cd_or: np.ndarray  # Cd_max of the orifices
    lam_c: np.ndarray  # critical flow number
    kj: np.ndarray  # jet force coefficient
    kc: np.ndarray  # contact stiffness [N/m]
    cc: np.ndarray  # contact damping 2 zeta_c sqrt(k_c m) [N s/m]
    Fc: np.ndarray  # Coulomb friction [N]
    a0: np.ndarray  # air fraction at p_atm [-]
    paper_force: np.ndarray  # bool: flow_force == "paper" (Eq. 26)

    @property
    def n(self) -> int:
        return int(self.A1.shape[0])

    @property
    def Aa(self) -> np.ndarray:
        """Annulus As - A1 on which p2 acts [m^2]."""
        return cast(np.ndarray, self.As - self.A1)

    def scalar(self, i: int) -> ModelParams:
        """Design i with Python scalars in every field: the cheap form for one-design solvers.

        Parameters
        ----------
        i : int
            Index of the design.

        Returns
        -------
        ModelParams
            The same fields holding Python floats (and a bool) instead of arrays.
        """
        return ModelParams(**{f.name: getattr(self, f.name)[i].item() for f in fields(self)})

    def take(self, idx: int | np.ndarray | slice) -> ModelParams:
        """The parameters of a subset of designs.

        Parameters
        ----------
        idx : int array, bool mask or slice
            The designs to keep (numpy indexing of every field).

        Returns
        -------
        ModelParams
            The selected designs.
        """
        return ModelParams(**{f.name: getattr(self, f.name)[idx] for f in fields(self)})

    @staticmethod
    def concat(parts: list[ModelParams]) -> ModelParams:
        """The designs of several batches as one batch (in order).

        Parameters
        ----------
        parts : list of ModelParams
            The batches to join.

        Returns
        -------
        ModelParams
            One batch of all their designs.
        """
        return ModelParams(**{f.name: np.concatenate([getattr(q, f.name) for q in parts])
                              for f in fields(ModelParams)})

    def without_ripple(self) -> ModelParams:
        """The same designs with the supply ripple off (Qin = Q0): free runs, released runs.

        Returns
        -------
        ModelParams
            A copy with `eps` set to 0.
        """
        return replace(self, eps=np.zeros(self.n))


def model_params(cols: Mapping[str, np.ndarray]) -> ModelParams:
    """Convert validated design columns (public names, engineering units) to SI.

    Parameters
    ----------
    cols : Mapping of str to numpy.ndarray
        Validated design columns (as rom.batch.design_columns gives them), one value per
        design; `fluid` defaults to skydrol_ld4 and `flow_force` to jet when absent. The
        values are not checked here (rom.batch.prepare validates and then calls this).

    Returns
    -------
    ModelParams
        The SI parameters, one entry per design.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import design_columns
    >>> from rom.physics.params import model_params
    >>> p = model_params(design_columns(Design(seat_diameter_mm=4.0)))
    >>> p.d1, p.A1.round(10)  # m, m^2
    (array([0.004]), array([1.25664e-05]))
    """
    c = {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in cols.items()
         if k not in ("fluid", "flow_force")}
    n = len(c["orifice_diameter_mm"])
    fluid = np.atleast_1d(np.asarray(cols.get("fluid", "skydrol_ld4"), dtype=object))
    fluid = np.broadcast_to(fluid, (n,))
    temp = c["fluid_temp_c"]
    rho, nu = np.empty(n), np.empty(n)
    for name in set(fluid):
        sel = fluid == name
        rho[sel] = FLUIDS[name].rho(temp[sel])
        nu[sel] = FLUIDS[name].nu(temp[sel])
    mu = rho * nu
    alpha = np.radians(c["cone_half_angle_deg"])
    d1 = c["seat_diameter_mm"] * 1e-3
    d3 = c["spool_diameter_mm"] * 1e-3
    d_or = c["orifice_diameter_mm"] * 1e-3
    m = c["spool_mass_g"] * 1e-3
    kc = c["contact_stiffness_n_per_mm"] * 1e3
    d_ret = c["return_line_diameter_mm"] * 1e-3
    flow_force = np.broadcast_to(np.atleast_1d(np.asarray(cols.get("flow_force", "jet"),
                                                          dtype=object)), (n,))
    return ModelParams(
        A1=math.pi * d1**2 / 4,
        As=math.pi * d3**2 / 4,
        Aor=c["orifice_count"] * math.pi * d_or**2 / 4,
        d1=d1,
        d_or=d_or,
        sa=np.sin(alpha),
        ca=np.cos(alpha),
        m=m,
        K=c["spring_rate_n_per_mm"] * 1e3,
        x0=c["spring_preload_mm"] * 1e-3,
        X=c["max_stroke_mm"] * 1e-3,
        cv=mu * math.pi * d3 * c["guide_length_mm"] * 1e-3 / (c["radial_clearance_um"] * 1e-6),
        L=c["damping_length_mm"] * 1e-3,
        V1=c["inlet_volume_cm3"] * 1e-6,
        V2=c["spool_top_volume_cm3"] * 1e-6,
        V3=c["return_volume_cm3"] * 1e-6,
        Gret=math.pi * d_ret**4 / (128 * mu * c["return_line_length_m"]),
        Q0=c["flow_lpm"] / 60e3,
        pt=c["tank_pressure_mpa"] * 1e6,
        rho=rho,
        nu=nu,
        mu=mu,
        E=c["bulk_modulus_mpa"] * 1e6,
        eps=c["ripple_pct"] / 100,
        wr=2 * math.pi * c["ripple_freq_hz"],
        cd_seat=c["discharge_coeff"],
        cd_or=c["orifice_coeff"],
        lam_c=c["critical_flow_number"],
        kj=c["jet_force_coeff"],
        kc=kc,
        cc=2 * c["contact_damping_ratio"] * np.sqrt(kc * m),
        Fc=c["coulomb_friction_n"],
        a0=c["air_fraction_pct"] / 100,
        paper_force=np.asarray(flow_force == "paper", dtype=bool),
    )


__all__ = ["P_ATM", "GAMMA_AIR", "COULOMB_VELOCITY_M_S", "ModelParams", "model_params"]
