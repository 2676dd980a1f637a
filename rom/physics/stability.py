"""Linearization of the full model at equilibrium (the reduced-order model, docs/physics.md §4),
batched over designs: Jacobian, eigenvalues, stability margin; the paper's Eq. (37) ROM (it
treats p3 as constant and drops the inlet-chamber coupling, so its damping ratio is always
positive: kept for comparison); the linear forced response to the supply ripple (a cheap
physics feature for the noise targets, exact for a stable design in the small-ripple limit)."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from rom.physics.acoustics import BACKGROUND_DB, P_REF_PA, TRANSMISSION_LOSS_DB, a_weighting_db
from rom.physics.equilibrium import EquilibriumBatch, solve_equilibrium
from rom.physics.model import STATE_SCALE, bulk_modulus, vector_field
from rom.physics.params import ModelParams

# Diagonal state scaling (m, m/s, MPa x3) before the eigen-solve: a similarity transform.
THREADED_EIGVALS_FROM = 16384  # designs; LAPACK releases the GIL, so threads split the work
_CPUS = os.cpu_count() or 1


def eigvals_batched(mats: np.ndarray) -> np.ndarray:
    """np.linalg.eigvals of (n, 5, 5), on one thread per core for big batches."""
    workers = min(_CPUS, len(mats) // (THREADED_EIGVALS_FROM // 2))
    if workers <= 1:
        return np.linalg.eigvals(mats)
    with ThreadPoolExecutor(workers) as ex:
        return np.concatenate(list(ex.map(np.linalg.eigvals, np.array_split(mats, workers))))


@dataclass
class LinearBatch:
    """Linear analysis of n designs."""

    eq: EquilibriumBatch
    jacobian: np.ndarray  # (n, 5, 5) at equilibrium, SI
    eigenvalues: np.ndarray  # (n, 5) complex [1/s]
    margin: np.ndarray  # min damping ratio; -1 for a real positive eigenvalue
    freq_hz: np.ndarray  # |Im| / 2 pi of the margin-setting mode
    sigma_max_per_s: np.ndarray  # max Re


def margins_from_eigenvalues(lam: np.ndarray):
    """(margin, freq_hz, sigma_max) from eigenvalues (n, k): zeta_i = -Re/|.|, margin = min."""
    mag = np.abs(lam)
    zeta = np.where(mag > 0, -lam.real / np.where(mag > 0, mag, 1.0), 0.0)
    i = np.argmin(zeta, axis=1)
    rows = np.arange(lam.shape[0])
    return zeta[rows, i], np.abs(lam[rows, i].imag) / (2 * np.pi), lam.real.max(axis=1)


def linearize(p: ModelParams, eq: EquilibriumBatch | None = None,
              compiled: bool = True) -> LinearBatch:
    """Jacobian and eigen-analysis at equilibrium for the designs `p`. compiled: the Jacobian
    from the scalar kernel (rom.physics.compiled, tested against rom.physics.model; 0.3 ms less
    per single query); False: from the numpy model, the definition."""
    if eq is None:
        eq = solve_equilibrium(p)
    if compiled:
        from rom.physics.compiled.equilibrium import jacobians_compiled

        jac = jacobians_compiled(p, eq.y)
    else:
        _, jac = vector_field(0.0, eq.y.T, p, qin=p.Q0, jacobian=True)
        jac = np.moveaxis(jac, -1, 0)
    scaled = jac * (STATE_SCALE[None, None, :] / STATE_SCALE[None, :, None])
    lam = np.full((p.n, 5), np.nan + 0j)
    ok = eq.converged & np.isfinite(scaled).all(axis=(1, 2))
    if ok.any():
        lam[ok] = eigvals_batched(scaled[ok])
    margin, freq, sigma = np.full(p.n, np.nan), np.full(p.n, np.nan), np.full(p.n, np.nan)
    if ok.any():
        margin[ok], freq[ok], sigma[ok] = margins_from_eigenvalues(lam[ok])
    return LinearBatch(eq, jac, lam, margin, freq, sigma)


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


def ripple_response(p: ModelParams, lin: LinearBatch) -> dict[str, np.ndarray]:
    """Amplitudes of x [m] and p3 [Pa] forced by Qin = Q0 eps sin(w_r t) through the Jacobian:
    v = (j w_r I - J)^-1 B Q0 eps, B = df/dQin = E_e(p1) / V1 on the p1 row (Eq. 6)."""
    b = np.zeros((p.n, 5))
    b[:, 2] = bulk_modulus(lin.eq.p1, p)[0] / p.V1
    ok = np.isfinite(lin.jacobian).all(axis=(1, 2)) & np.isfinite(b).all(axis=1)
    amp_x = np.full(p.n, np.nan)
    amp_p3 = np.full(p.n, np.nan)
    if ok.any():
        jw = 1j * p.wr[ok]
        m = jw[:, None, None] * np.eye(5)[None] - lin.jacobian[ok]
        v = np.linalg.solve(m, (b[ok] * (p.Q0[ok] * p.eps[ok])[:, None])[..., None])[..., 0]
        amp_x[ok], amp_p3[ok] = np.abs(v[:, 0]), np.abs(v[:, 4])
    return {"x_amp_m": amp_x, "p3_amp_pa": amp_p3}


def ripple_level_db(p3_amp_pa, f_hz, transmission_loss_db: float = TRANSMISSION_LOSS_DB,
                    background_db: float = BACKGROUND_DB):
    """A-weighted level of a p3 sinusoid of amplitude p3_amp_pa at f_hz, as the OASPL proxy
    computes it (rms^2 = a^2/2, minus transmission loss, power-summed with the background)."""
    with np.errstate(divide="ignore"):
        level = (10 * np.log10(np.asarray(p3_amp_pa) ** 2 / 2 / P_REF_PA**2)
                 + a_weighting_db(f_hz) - transmission_loss_db)
    return 10 * np.log10(10 ** (level / 10) + 10 ** (background_db / 10))


__all__ = ["THREADED_EIGVALS_FROM", "eigvals_batched", "LinearBatch", "margins_from_eigenvalues",
           "linearize", "paper_rom_batch", "ripple_response", "ripple_level_db"]
