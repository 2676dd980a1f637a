"""Linearization of the full model at equilibrium (the reduced-order model, PHYSICS.md §4),
batched over designs: Jacobian, eigenvalues, stability margin, and the paper's Eq. (37) ROM."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from rom.physics.equilibrium import EquilibriumBatch, solve_equilibrium
from rom.physics.model import STATE_SCALE, vector_field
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
