"""The Design-level queries of the physics: one design in, one readable answer out
(`equilibrium`, `linear_stability`, `paper_rom`). They sit above rom.physics, which works on
batched SI parameters and knows nothing of a Design."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from rom.batch import prepare
from rom.design import Design
from rom.errors import WorkbenchError
from rom.physics.equilibrium import solve_equilibrium
from rom.physics.stability import linearize, paper_rom_batch


@dataclass(frozen=True)
class Equilibrium:
    """Equilibrium of one design."""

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
    """Linear stability of one design."""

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
        damped first."""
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
    """The paper's second-order ROM, Eq. (37)."""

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


def equilibrium(design: Design) -> Equilibrium:
    """Equilibrium of one design at its mean flow (docs/physics.md §4); a design of another valve
    type (rom.valves) is answered by its type (p1 its inlet pressure)."""
    if (other := _other_valve(design)) is not None:
        return other.equilibrium(design)
    eq = solve_equilibrium(prepare(design, strict=True).params)
    if not eq.converged[0]:
        raise NoEquilibriumError(f"no equilibrium found for {design}")
    return Equilibrium(float(eq.x[0] * 1e3), float(eq.p1[0] / 1e6), float(eq.p2[0] / 1e6),
                       float(eq.p3[0] / 1e6), bool(eq.on_stop[0]))


def linear_stability(design: Design) -> LinearStability:
    """Linear stability of one design: eigenvalues of the 5-state Jacobian at equilibrium (of
    its own valve type's Jacobian for another type, rom.valves)."""
    if (other := _other_valve(design)) is not None:
        return other.linear_stability(design)
    lin = linearize(prepare(design, strict=True).params)
    if not lin.eq.converged[0]:
        raise NoEquilibriumError(f"no equilibrium found for {design}")
    m = float(lin.margin[0])
    return LinearStability(m, float(lin.freq_hz[0]), float(lin.sigma_max_per_s[0]),
                           lin.eigenvalues[0], m > 0, float(lin.eq.x[0] * 1e3),
                           float(lin.eq.p1[0] / 1e6), bool(lin.eq.on_stop[0]))


def _other_valve(design):
    """The valve type of a design that is not the poppet's (a design object or a dict with
    `valve`), else None."""
    from rom.valves import valve_of, valve_type

    kind = valve_of(design)
    return None if kind == "poppet" else valve_type(kind)


def paper_rom(design: Design) -> PaperRom:
    """The paper's Eq. (37) ROM of one design (p3 constant, no inlet-chamber coupling)."""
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
