"""The Design-level queries of the physics: one design in, one readable answer out
(`equilibrium`, `linear_stability`, `paper_rom`). They sit above rom.physics, which works on
batched SI parameters and knows nothing of a Design."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, overload

import numpy as np
import pandas as pd

from rom.batch import prepare
from rom.design import Design
from rom.errors import WorkbenchError
from rom.physics.equilibrium import solve_equilibrium
from rom.physics.stability import linearize, paper_rom_batch

if TYPE_CHECKING:
    from rom.valves import ValveModel


@dataclass(frozen=True)
class Equilibrium:
    """Equilibrium of one design.

    Attributes
    ----------
    x_mm : float
        Opening [mm].
    p1_mpa : float
        Inlet chamber pressure [MPa].
    p2_mpa : float
        Spool-top chamber pressure [MPa].
    p3_mpa : float
        Return chamber pressure [MPa].
    on_stop : bool
        The spool rests on its stroke limit.

    Examples
    --------
    >>> from rom import Design, equilibrium
    >>> eq = equilibrium(Design(flow_lpm=3.0))
    >>> round(eq.x_mm, 4), eq.on_stop
    (0.1916, False)
    """

    x_mm: float
    p1_mpa: float
    p2_mpa: float
    p3_mpa: float
    on_stop: bool

    def __repr__(self) -> str:
        stop = ", on the stroke limit" if self.on_stop else ""
        return (f"Equilibrium(x_mm={self.x_mm:.4g}, p1_mpa={self.p1_mpa:.4g}, "
                f"p2_mpa={self.p2_mpa:.4g}, p3_mpa={self.p3_mpa:.4g}{stop})")


@dataclass(frozen=True)
class LinearStability:
    """Linear stability of one design.

    Attributes
    ----------
    margin : float
        Least damping ratio -Re(lambda)/|lambda| over the eigenvalues (positive: stable).
    freq_hz : float
        Frequency [Hz] of the mode that sets the margin.
    sigma_max_per_s : float
        Largest real part of the eigenvalues [1/s].
    eigenvalues : numpy.ndarray
        The eigenvalues [1/s] (complex).
    stable : bool
        margin > 0.
    x_eq_mm : float
        Equilibrium opening [mm].
    p_in_mpa : float
        Equilibrium inlet pressure [MPa].
    on_stop : bool
        The equilibrium rests on the stroke limit.

    Examples
    --------
    >>> from rom import Design, linear_stability
    >>> lin = linear_stability(Design())
    >>> lin.stable, round(lin.freq_hz, 1), len(lin.eigenvalues)
    (True, 556.0, 5)
    """

    margin: float
    freq_hz: float
    sigma_max_per_s: float
    eigenvalues: np.ndarray
    stable: bool
    x_eq_mm: float
    p_in_mpa: float
    on_stop: bool

    def modes(self) -> pd.DataFrame:
        """The eigenvalues as a table: real part [1/s], frequency [Hz], damping ratio, least
        damped first.

        Returns
        -------
        pandas.DataFrame
            Columns real_per_s [1/s], freq_hz [Hz] (|Im| / 2 pi) and damping_ratio [-], one row
            per eigenvalue (units in .attrs["units"]).
        """
        lam = np.asarray(self.eigenvalues)
        mag = np.abs(lam)
        zeta = np.where(mag > 0, -lam.real / np.where(mag > 0, mag, 1.0), 0.0)
        df = pd.DataFrame({"real_per_s": lam.real, "freq_hz": np.abs(lam.imag) / (2 * np.pi),
                           "damping_ratio": zeta}).sort_values("damping_ratio")
        df.attrs["units"] = {"real_per_s": "1/s", "freq_hz": "Hz", "damping_ratio": "-"}
        return df.reset_index(drop=True)

    def __repr__(self) -> str:
        verdict = "stable" if self.stable else "UNSTABLE"
        stop = ", on the stroke limit" if self.on_stop else ""
        return (f"LinearStability({verdict}: margin={self.margin:+.4f} (min damping ratio) at "
                f"{self.freq_hz:.4g} Hz, sigma_max={self.sigma_max_per_s:.4g} 1/s, "
                f"x_eq_mm={self.x_eq_mm:.4g}, p_in_mpa={self.p_in_mpa:.4g}{stop}; "
                f"{len(self.eigenvalues)} eigenvalues in .eigenvalues, .modes())")


class NoEquilibriumError(WorkbenchError, ValueError):
    """No opening balances the forces at the mean flow."""


@dataclass(frozen=True)
class PaperRom:
    """The paper's second-order ROM, Eq. (37).

    Attributes
    ----------
    k2_n_per_m : float
        Effective stiffness K2 = K + flow-force stiffness [N/m].
    ct_ns_per_m : float
        Damping coefficient c_t [N s/m].
    xi : float
        Damping ratio c_t / (2 sqrt(m K2)).
    omega_hz : float
        Natural frequency sqrt(K2/m) / 2 pi [Hz].
    criterion_ok : bool
        The paper's stability criterion Aor < A1 sin(alpha) holds.

    Examples
    --------
    >>> from rom import Design, paper_rom
    >>> r = paper_rom(Design())
    >>> round(r.omega_hz, 1), r.criterion_ok
    (161.7, False)
    """

    k2_n_per_m: float
    ct_ns_per_m: float
    xi: float
    omega_hz: float
    criterion_ok: bool  # Aor < A1 sin(alpha)

    def __repr__(self) -> str:
        ok = "met" if self.criterion_ok else "NOT met"
        return (f"PaperRom(xi={self.xi:.4g}, omega_hz={self.omega_hz:.4g}, "
                f"k2_n_per_m={self.k2_n_per_m:.4g}, ct_ns_per_m={self.ct_ns_per_m:.4g}; "
                f"criterion Aor < A1 sin(alpha) {ok})")


@overload
def equilibrium(design: Design) -> Equilibrium: ...


@overload
def equilibrium(design: object) -> Any: ...  # another valve type's design: its own result


def equilibrium(design: object) -> Any:
    """The equilibrium of one design at its mean flow (docs/physics.md §4).

    Parameters
    ----------
    design : Design or dict
        One design (a dict: overrides of the nominal). A design of another valve type
        (rom.valves) is answered by its type, p1 being its inlet pressure.

    Returns
    -------
    Equilibrium
        The opening `x_mm` and the chamber pressures `p1_mpa`, `p2_mpa`, `p3_mpa` (p1 is the
        inlet), and whether the spool rests on its stroke limit (`on_stop`).

    Raises
    ------
    InvalidDesignError
        The design is invalid (the message names the field, the value and the range).
    NoEquilibriumError
        No opening balances the forces at this flow.

    Examples
    --------
    >>> from rom import Design, equilibrium
    >>> equilibrium(Design())
    Equilibrium(x_mm=0.4518, p1_mpa=1.902, p2_mpa=0.7122, p3_mpa=0.5788)
    """
    if (other := _other_valve(design)) is not None:
        return other.equilibrium(design)
    eq = solve_equilibrium(prepare(design, strict=True).params)
    if not eq.converged[0]:
        raise NoEquilibriumError(f"no equilibrium found for {design}")
    return Equilibrium(float(eq.x[0] * 1e3), float(eq.p1[0] / 1e6), float(eq.p2[0] / 1e6),
                       float(eq.p3[0] / 1e6), bool(eq.on_stop[0]))


@overload
def linear_stability(design: Design) -> LinearStability: ...


@overload
def linear_stability(design: object) -> Any: ...  # another valve type's: its own result


def linear_stability(design: object) -> Any:
    """The linear stability of one design: the eigenvalues of its exact Jacobian at equilibrium.

    Parameters
    ----------
    design : Design or dict
        One design (a dict: overrides of the nominal). A design of another valve type
        (rom.valves) is linearized by its type (3 states for a dsrv).

    Returns
    -------
    LinearStability
        `margin`, the least damping ratio -Re(lambda)/|lambda| over the eigenvalues (positive:
        linearly stable), its frequency `freq_hz`, the largest real part `sigma_max_per_s`,
        the `eigenvalues`, `stable`, and the equilibrium's `x_eq_mm`, `p_in_mpa`, `on_stop`;
        `.modes()` tabulates the eigenvalues.

    Raises
    ------
    InvalidDesignError
        The design is invalid.
    NoEquilibriumError
        No opening balances the forces at this flow.

    Examples
    --------
    The nominal valve is self-excited at low flow and stable at its rated 7 L/min:

    >>> from rom import Design, linear_stability
    >>> linear_stability(Design(flow_lpm=3.0)).stable
    False
    >>> round(linear_stability(Design()).margin, 4)
    0.0206
    """
    if (other := _other_valve(design)) is not None:
        return other.linear_stability(design)
    lin = linearize(prepare(design, strict=True).params)
    if not lin.eq.converged[0]:
        raise NoEquilibriumError(f"no equilibrium found for {design}")
    m = float(lin.margin[0])
    return LinearStability(m, float(lin.freq_hz[0]), float(lin.sigma_max_per_s[0]),
                           lin.eigenvalues[0], m > 0, float(lin.eq.x[0] * 1e3),
                           float(lin.eq.p1[0] / 1e6), bool(lin.eq.on_stop[0]))


def _other_valve(design: object) -> ValveModel | None:
    """The valve type of a design that is not the poppet's (a design object or a dict with
    `valve`), else None."""
    from rom.valves import valve_of, valve_type

    kind = valve_of(design)
    return None if kind == "poppet" else valve_type(kind)


def paper_rom(design: Design) -> PaperRom:
    """The paper's Eq. (37) reduced model of one design (p3 constant, no inlet-chamber coupling).

    Parameters
    ----------
    design : Design or dict
        One poppet design.

    Returns
    -------
    PaperRom
        Its damping ratio `xi`, natural frequency `omega_hz`, effective stiffness
        `k2_n_per_m` (spring plus flow-force stiffness), damping coefficient `ct_ns_per_m`,
        and the paper's criterion A_or < A1 sin(alpha).

    Raises
    ------
    InvalidDesignError
        The design is invalid.
    NoEquilibriumError
        No opening balances the forces at the mean flow.

    Examples
    --------
    >>> from rom import Design, paper_rom
    >>> round(paper_rom(Design()).xi, 4)
    0.0495
    """
    p = prepare(design, strict=True).params
    eq = solve_equilibrium(p)
    if not eq.converged[0]:
        raise NoEquilibriumError("paper_rom: no opening balances the forces at the mean flow "
                                 f"({design!r}); Eq. (37) is taken at the equilibrium")
    r = paper_rom_batch(p, eq)
    return PaperRom(float(r["k2_n_per_m"][0]), float(r["ct_ns_per_m"][0]), float(r["xi"][0]),
                    float(r["omega_hz"][0]), bool(r["criterion_ok"][0]))


__all__ = ["Equilibrium", "LinearStability", "NoEquilibriumError", "PaperRom", "equilibrium",
           "linear_stability", "paper_rom"]
