"""Hydraulic fluids (docs/physics.md §3): kinematic viscosity from ASTM D341 (Walther) lines,
density, dynamic viscosity. SI out: nu [m^2/s], rho [kg/m^3], mu [Pa s]."""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np
import numpy.typing as npt

KELVIN = 273.15


def _walther_coeffs(t1_c: float, nu1_cst: float, t2_c: float,
                    nu2_cst: float) -> tuple[float, float]:
    """(A, B) of log10 log10(nu + 0.7) = A - B log10 T[K] through two points."""
    w1, w2 = (np.log10(np.log10(nu + 0.7)) for nu in (nu1_cst, nu2_cst))
    l1, l2 = np.log10(t1_c + KELVIN), np.log10(t2_c + KELVIN)
    b = (w1 - w2) / (l2 - l1)
    return float(w1 + b * l1), float(b)


@dataclass(frozen=True)
class Fluid:
    """A fluid: Walther segments [(T_upper_c, A, B), ...] sorted by T, density law.

    Attributes
    ----------
    name : str
        The fluid's name (a value of the design field `fluid`).
    valid_temp_c : tuple of float
        (low, high) temperatures [degC] within which the viscosity law holds.
    walther : tuple of (float, float, float)
        Walther segments (T_upper_c, A, B) of log10 log10(nu_cSt + 0.7) = A - B log10 T[K],
        sorted by T_upper_c; the last one covers the rest of the range.
    rho_ref_kg_m3 : float
        Density [kg/m^3] at `rho_ref_temp_c`.
    rho_ref_temp_c : float
        Reference temperature [degC] of the density.
    expansion_per_k : float
        Linear thermal expansion coefficient [1/K] of the density law (0: constant density).

    Examples
    --------
    >>> from rom.physics.fluid import FLUIDS
    >>> oil = FLUIDS["mil_prf_5606"]
    >>> oil.valid_temp_c, oil.nu_cst([-40.0, 40.0, 100.0]).round(2)
    ((-40.0, 100.0), array([495. ,  13.5,   5.1]))
    """

    name: str
    valid_temp_c: tuple[float, float]
    walther: tuple[tuple[float, float, float], ...]
    rho_ref_kg_m3: float
    rho_ref_temp_c: float
    expansion_per_k: float

    def nu_cst(self, temp_c: npt.ArrayLike) -> npt.NDArray[np.float64] | float:
        """Kinematic viscosity [cSt] at temp_c [degC] (ASTM D341).

        Parameters
        ----------
        temp_c : float or array_like
            Temperature [degC], within `valid_temp_c`.

        Returns
        -------
        numpy.ndarray or float
            Kinematic viscosity [cSt] (mm^2/s), the shape of `temp_c`.

        Raises
        ------
        ValueError
            A temperature is outside `valid_temp_c`.
        """
        t = np.asarray(temp_c, dtype=float)
        lo, hi = self.valid_temp_c
        if np.any((t < lo) | (t > hi)):
            bad = t[(t < lo) | (t > hi)].ravel()[0]
            raise ValueError(f"fluid_temp_c={bad:g} is outside the validity of fluid "
                             f"{self.name!r}: [{lo:g}, {hi:g}] degC")
        a = np.full_like(t, self.walther[-1][1])
        b = np.full_like(t, self.walther[-1][2])
        for t_up, a_i, b_i in reversed(self.walther[:-1]):
            a = np.where(t <= t_up, a_i, a)
            b = np.where(t <= t_up, b_i, b)
        return cast("npt.NDArray[np.float64] | float",
                    10 ** (10 ** (a - b * np.log10(t + KELVIN))) - 0.7)

    def rho(self, temp_c: npt.ArrayLike) -> npt.NDArray[np.float64] | float:
        """Density [kg/m^3].

        Parameters
        ----------
        temp_c : float or array_like
            Temperature [degC] (not checked against `valid_temp_c`).

        Returns
        -------
        numpy.ndarray or float
            rho_ref (1 - expansion (T - T_ref)) [kg/m^3], the shape of `temp_c`.
        """
        t = np.asarray(temp_c, dtype=float)
        return cast("npt.NDArray[np.float64] | float",
                    self.rho_ref_kg_m3 * (1 - self.expansion_per_k * (t - self.rho_ref_temp_c)))

    def nu(self, temp_c: npt.ArrayLike) -> npt.NDArray[np.float64] | float:
        """Kinematic viscosity [m^2/s].

        Parameters
        ----------
        temp_c : float or array_like
            Temperature [degC], within `valid_temp_c`.

        Returns
        -------
        numpy.ndarray or float
            Kinematic viscosity [m^2/s], the shape of `temp_c`.

        Raises
        ------
        ValueError
            A temperature is outside `valid_temp_c`.
        """
        return self.nu_cst(temp_c) * 1e-6

    def mu(self, temp_c: npt.ArrayLike) -> npt.NDArray[np.float64] | float:
        """Dynamic viscosity [Pa s], mu = rho nu.

        Parameters
        ----------
        temp_c : float or array_like
            Temperature [degC], within `valid_temp_c`.

        Returns
        -------
        numpy.ndarray or float
            Dynamic viscosity [Pa s], the shape of `temp_c`.

        Raises
        ------
        ValueError
            A temperature is outside `valid_temp_c`.
        """
        return self.rho(temp_c) * self.nu(temp_c)


# Phosphate ester type IV (Skydrol LD-4 class): the line of docs/physics.md §3.
SKYDROL_LD4 = Fluid("skydrol_ld4", (0.0, 100.0), ((100.0, 6.51509, 2.60312),),
                    1004.0, 25.0, 7e-4)
# Mineral MIL-PRF-5606: one Walther line does not fit -40..100 degC, so two segments through
# the datasheet points (495 cSt at -40, 13.5 at 40, 5.1 at 100 degC). Density 871 kg/m^3,
# held constant (no expansion figure is specified).
MIL_PRF_5606 = Fluid(
    "mil_prf_5606", (-40.0, 100.0),
    ((40.0, *_walther_coeffs(-40, 495, 40, 13.5)), (100.0, *_walther_coeffs(40, 13.5, 100, 5.1))),
    871.0, 15.0, 0.0)

FLUIDS: dict[str, Fluid] = {f.name: f for f in (SKYDROL_LD4, MIL_PRF_5606)}


__all__ = ["KELVIN", "Fluid", "SKYDROL_LD4", "MIL_PRF_5606", "FLUIDS"]
