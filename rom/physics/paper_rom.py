"""The paper's second-order reduced-order model, Eq. (37), and its stability criterion
Aor < A1 sin(alpha). It treats p3 as constant and drops the inlet-chamber coupling, so its
damping ratio is always positive: kept for comparison with the full linearization."""

from __future__ import annotations

import numpy as np

from rom.physics.equilibrium import EquilibriumBatch
from rom.physics.params import ModelParams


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
