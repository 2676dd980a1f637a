"""Linearization of the full model at equilibrium (the reduced-order model, docs/physics.md §4),
batched over designs: Jacobian, eigenvalues, stability margin; the paper's Eq. (37) ROM (it
treats p3 as constant and drops the inlet-chamber coupling, so its damping ratio is always
positive: kept for comparison); the linear forced response to the supply ripple (a cheap
physics feature for the noise targets, exact for a stable design in the small-ripple limit)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import cast

import numpy as np
import numpy.typing as npt

from rom.physics.acoustics import BACKGROUND_DB, P_REF_PA, TRANSMISSION_LOSS_DB, a_weighting_db
from rom.physics.equilibrium import EquilibriumBatch, solve_equilibrium
from rom.physics.model import STATE_SCALE, bulk_modulus, vector_field
from rom.physics.params import ModelParams

# Diagonal state scaling (m, m/s, MPa x3) before the eigen-solve: a similarity transform.
THREADED_EIGVALS_FROM = 16384  # designs; LAPACK releases the GIL, so threads split the work
_CPUS = os.cpu_count() or 1


def eigvals_batched(mats: np.ndarray) -> np.ndarray:
    """np.linalg.eigvals of (n, 5, 5), on one thread per core for big batches.

    Parameters
    ----------
    mats : numpy.ndarray
        Square matrices, shape (n, k, k); threads from THREADED_EIGVALS_FROM matrices.

    Returns
    -------
    numpy.ndarray
        Eigenvalues, shape (n, k) (complex unless all are real).

    Examples
    --------
    >>> import numpy as np
    >>> from rom.physics.stability import eigvals_batched
    >>> eigvals_batched(np.array([np.diag([-1.0, -2.0])]))
    array([[-1., -2.]])
    """
    workers = min(_CPUS, len(mats) // (THREADED_EIGVALS_FROM // 2))
    if workers <= 1:
        return np.linalg.eigvals(mats)
    with ThreadPoolExecutor(workers) as ex:
        return np.concatenate(list(ex.map(np.linalg.eigvals, np.array_split(mats, workers))))


@dataclass
class LinearBatch:
    """Linear analysis of n designs.

    Attributes
    ----------
    eq : EquilibriumBatch
        The equilibria it is taken at.
    jacobian : numpy.ndarray
        (n, 5, 5) Jacobian at equilibrium, SI.
    eigenvalues : numpy.ndarray
        (n, 5) complex [1/s] (of the state-scaled Jacobian: a similarity transform); NaN
        where the equilibrium was not found.
    margin : numpy.ndarray
        Least damping ratio -Re/|lambda|; -1 for a real positive eigenvalue.
    freq_hz : numpy.ndarray
        |Im| / 2 pi [Hz] of the mode that sets the margin.
    sigma_max_per_s : numpy.ndarray
        Largest real part [1/s].

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.stability import linearize
    >>> from rom.physics.equilibrium import solve_equilibrium
    >>> p = prepare([Design(), Design(flow_lpm=3.0)]).params
    >>> lin = linearize(p, solve_equilibrium(p, compiled=False), compiled=False)
    >>> lin.margin.round(4), lin.eigenvalues.shape
    (array([ 0.0206, -0.1878]), (2, 5))
    """

    eq: EquilibriumBatch
    jacobian: np.ndarray  # (n, 5, 5) at equilibrium, SI
    eigenvalues: np.ndarray  # (n, 5) complex [1/s]
    margin: np.ndarray  # min damping ratio; -1 for a real positive eigenvalue
    freq_hz: np.ndarray  # |Im| / 2 pi of the margin-setting mode
    sigma_max_per_s: np.ndarray  # max Re


def margins_from_eigenvalues(lam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(margin, freq_hz, sigma_max) from eigenvalues (n, k): zeta_i = -Re/|.|, margin = min.

    Parameters
    ----------
    lam : numpy.ndarray
        Eigenvalues [1/s], shape (n, k).

    Returns
    -------
    margin : numpy.ndarray
        Least damping ratio per row (-1 for a real positive eigenvalue).
    freq_hz : numpy.ndarray
        |Im| / 2 pi [Hz] of the least damped eigenvalue.
    sigma_max : numpy.ndarray
        Largest real part [1/s].

    Examples
    --------
    >>> import numpy as np
    >>> from rom.physics.stability import margins_from_eigenvalues
    >>> margin, freq, sigma = margins_from_eigenvalues(np.array([[-1 + 10j, -1 - 10j, -100]]))
    >>> margin.round(4), freq.round(4), sigma
    (array([0.0995]), array([1.5915]), array([-1.]))
    """
    mag = np.abs(lam)
    zeta = np.where(mag > 0, -lam.real / np.where(mag > 0, mag, 1.0), 0.0)
    i = np.argmin(zeta, axis=1)
    rows = np.arange(lam.shape[0])
    return zeta[rows, i], np.abs(lam[rows, i].imag) / (2 * np.pi), lam.real.max(axis=1)


def linearize(p: ModelParams, eq: EquilibriumBatch | None = None,
              compiled: bool = True) -> LinearBatch:
    """Jacobian and eigen-analysis at equilibrium for the designs `p`. compiled: the Jacobian
    from the scalar kernel (rom.physics.compiled, tested against rom.physics.model; 0.3 ms less
    per single query); False: from the numpy model, the definition.

    Parameters
    ----------
    p : ModelParams
        The designs.
    eq : EquilibriumBatch, optional
        Their equilibria; solved here (compiled) when None.
    compiled : bool
        Take the Jacobian from the numba kernel (default); False from rom.physics.model.

    Returns
    -------
    LinearBatch
        Jacobians, eigenvalues, margins, frequencies and the largest real parts; NaN for a
        design whose equilibrium was not found.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.equilibrium import solve_equilibrium
    >>> from rom.physics.stability import linearize
    >>> p = prepare(Design()).params
    >>> lin = linearize(p, solve_equilibrium(p, compiled=False), compiled=False)
    >>> lin.margin.round(4), lin.freq_hz.round(1)
    (array([0.0206]), array([556.]))
    """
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
    C = 2 pi^2 (1/A1 - sin(a)/Aor) (Cd d1 sin(a))^2, omega = sqrt(K2/m), xi = c_t/(2 sqrt(m K2)).

    Parameters
    ----------
    p : ModelParams
        The designs.
    eq : EquilibriumBatch
        Their equilibria (dP12 = p1 - p2).

    Returns
    -------
    dict of str to numpy.ndarray
        k2_n_per_m [N/m], ct_ns_per_m [N s/m], xi [-] and omega_hz [Hz] (xi and omega_hz NaN
        where K2 <= 0), criterion_ok (bool: Aor < A1 sin(alpha)).

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.equilibrium import solve_equilibrium
    >>> from rom.physics.stability import paper_rom_batch
    >>> p = prepare(Design()).params
    >>> r = paper_rom_batch(p, solve_equilibrium(p, compiled=False))
    >>> r["xi"].round(4), r["omega_hz"].round(1), r["criterion_ok"]
    (array([0.0495]), array([161.7]), array([False]))
    """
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
    v = (j w_r I - J)^-1 B Q0 eps, B = df/dQin = E_e(p1) / V1 on the p1 row (Eq. 6).

    Parameters
    ----------
    p : ModelParams
        The designs (Q0, eps, wr, V1).
    lin : LinearBatch
        Their linearization (`linearize`).

    Returns
    -------
    dict of str to numpy.ndarray
        x_amp_m [m] and p3_amp_pa [Pa] per design (NaN where the Jacobian is not finite).

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.equilibrium import solve_equilibrium
    >>> from rom.physics.stability import linearize, ripple_response
    >>> p = prepare(Design()).params
    >>> lin = linearize(p, solve_equilibrium(p, compiled=False), compiled=False)
    >>> r = ripple_response(p, lin)
    >>> sorted(r), bool(r["p3_amp_pa"][0] > 0)
    (['p3_amp_pa', 'x_amp_m'], True)
    """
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


def ripple_level_db(p3_amp_pa: npt.ArrayLike, f_hz: np.ndarray | Sequence[float] | float,
                    transmission_loss_db: float = TRANSMISSION_LOSS_DB,
                    background_db: float = BACKGROUND_DB) -> np.ndarray:
    """A-weighted level of a p3 sinusoid of amplitude p3_amp_pa at f_hz, as the OASPL proxy
    computes it (rms^2 = a^2/2, minus transmission loss, power-summed with the background).

    Parameters
    ----------
    p3_amp_pa : array_like
        Amplitude [Pa] of the p3 sinusoid.
    f_hz : array_like
        Its frequency [Hz].
    transmission_loss_db : float
        Fluid-to-air transmission loss [dB].
    background_db : float
        Background level [dB] power-summed with the result.

    Returns
    -------
    numpy.ndarray
        The level [dB].

    Examples
    --------
    >>> import numpy as np
    >>> from rom.physics.stability import ripple_level_db
    >>> ripple_level_db(np.array([100.0]), 500.0).round(2)
    array([40.25])
    """
    with np.errstate(divide="ignore"):
        level = (10 * np.log10(np.asarray(p3_amp_pa) ** 2 / 2 / P_REF_PA**2)
                 + a_weighting_db(f_hz) - transmission_loss_db)
    return cast(np.ndarray, 10 * np.log10(10 ** (level / 10) + 10 ** (background_db / 10)))


__all__ = ["THREADED_EIGVALS_FROM", "eigvals_batched", "LinearBatch", "margins_from_eigenvalues",
           "linearize", "paper_rom_batch", "ripple_response", "ripple_level_db"]
