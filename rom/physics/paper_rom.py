"""The paper's second-order reduced-order model, Eq. (37), and its stability criterion
Aor < A1 sin(alpha). It treats p3 as constant and drops the inlet-chamber coupling, so its
damping ratio is always positive: kept for comparison with the full linearization."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rom.design import Design
from rom.errors import WorkbenchError
from rom.physics.equilibrium import EquilibriumBatch, solve_equilibrium
from rom.physics.params import ModelParams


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


def paper_rom_batch(p: ModelParams, eq: EquilibriumBatch) -> dict[str, np.ndarray]:
    """Eq. (37): K2 = K + 2 C X dP12, c_t = mu pi d3 L2/h + L rho Q/X,
    C = 2 pi^2 (1/A1 - sin(a)/Aor) (Cd d1 sin(a))^2, omega = sqrt(K2/m), xi = c_t/(2 sqrt(m K2))."""
    c = 2 * np.pi**2 * (1 / p.A1 - p.sa / p.Aor) * (p.cd_seat * p.d1 * p.sa) ** 2
    k2 = p.K + 2 * c * p.X * (eq.p1 - eq.p2)
    ct = p.cv + p.L * p.rho * p.Q0 / p.X
    with np.errstate(invalid="ignore"):
        omega = np.where(k2 > 0, np.sqrt(np.abs(k2) / p.m), np.nan)
        xi = np.where(k2 > 0, ct / (2 * np.sqrt(p.m * np.abs(k2))), np.nan)
    return {"k2_n_per_m": k2, "ct_ns_per_m": ct, "xi": xi, "omega_hz": omega / (2 * np.pi),
            "criterion_ok": p.Aor < p.A1 * p.sa}


def paper_rom(design: Design) -> PaperRom:
    """The paper's Eq. (37) ROM of one design (p3 constant, no inlet-chamber coupling)."""
    from rom.batch import prepare

    p = prepare(design, strict=True).params
    eq = solve_equilibrium(p)
    if not eq.converged[0]:
        raise NoEquilibriumError("paper_rom: no opening balances the forces at the mean flow "
                                 f"({design!r}); Eq. (37) is taken at the equilibrium")
    r = paper_rom_batch(p, eq)
    return PaperRom(float(r["k2_n_per_m"][0]), float(r["ct_ns_per_m"][0]), float(r["xi"][0]),
                    float(r["omega_hz"][0]), bool(r["criterion_ok"][0]))
