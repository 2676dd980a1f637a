"""The inference machinery: a bounded least-squares start (scipy), the ensemble MCMC
(emcee, differential-evolution moves), and its convergence diagnostics (integrated
autocorrelation time, effective sample size, split R-hat over the walkers)."""

from __future__ import annotations

import logging
import time
import warnings
from dataclasses import dataclass

import emcee
import numpy as np
from scipy.optimize import least_squares

from rom.errors import FitError

log = logging.getLogger(__name__)

MIN_TAUS = 20  # a chain shorter than this many autocorrelation times is not converged ...
MIN_ESS = 400  # ... nor one with fewer effective samples (or a split R-hat >= 1.05)
ENOUGH_ESS = 2000  # stop at MIN_TAUS tau once this many effective samples are in


@dataclass
class Chain:
    """An MCMC run: latent samples (steps, walkers, D), their log posterior, diagnostics.

    Attributes
    ----------
    chain : numpy.ndarray
        The latent samples, shape (steps, walkers, D).
    log_prob : numpy.ndarray
        Their log posterior, shape (steps, walkers).
    burn : int
        Steps dropped as burn-in (3 tau, at most half the chain).
    thin : int
        The thinning of the post-burn-in samples (half the smallest tau, at least 1).
    tau : numpy.ndarray
        Integrated autocorrelation time per parameter, in steps.
    ess : numpy.ndarray
        Effective sample size per parameter.
    rhat : numpy.ndarray
        Split R-hat over the walkers, per parameter.
    acceptance : float
        The mean acceptance fraction of the walkers.
    converged : bool
        Split R-hat < 1.05, at least MIN_TAUS tau long and MIN_ESS effective samples.
    seconds : float
        The sampler's wall time, s.
    """

    chain: np.ndarray
    log_prob: np.ndarray
    burn: int
    thin: int
    tau: np.ndarray  # integrated autocorrelation time per parameter [steps]
    ess: np.ndarray  # effective sample size per parameter
    rhat: np.ndarray  # split R-hat over the walkers, per parameter
    acceptance: float
    converged: bool
    seconds: float

    @property
    def steps(self) -> int:
        return self.chain.shape[0]

    def flat(self) -> tuple[np.ndarray, np.ndarray]:
        """Post-burn-in, thinned samples (N, D) and their log posterior (N,).

        Returns
        -------
        samples : numpy.ndarray
            Shape (N, D), latent coordinates.
        log_prob : numpy.ndarray
            Shape (N,).
        """
        c = self.chain[self.burn::self.thin]
        lp = self.log_prob[self.burn::self.thin]
        return c.reshape(-1, c.shape[-1]), lp.reshape(-1)


def split_rhat(chain: np.ndarray) -> np.ndarray:
    """Gelman-Rubin R-hat with each walker's half-chains as chains (steps, W, D) -> (D,).
    Ensemble walkers are not independent chains, so this is a check, not a proof.

    Parameters
    ----------
    chain : numpy.ndarray
        Samples, shape (steps, walkers, D).

    Returns
    -------
    numpy.ndarray
        R-hat per parameter, shape (D,); NaN under 8 steps, 1 where a parameter never moves.

    Examples
    --------
    >>> import numpy as np
    >>> from studies.calibration.sampler import split_rhat
    >>> chain = np.random.default_rng(0).standard_normal((400, 8, 2))
    >>> bool(np.all(split_rhat(chain) < 1.05))
    True
    """
    n = chain.shape[0] // 2
    if n < 4:
        return np.full(chain.shape[-1], np.nan)
    halves = np.concatenate([chain[:n], chain[n:2 * n]], axis=1)  # (n, 2W, D)
    means = halves.mean(axis=0)
    b = n * means.var(axis=0, ddof=1)
    w = halves.var(axis=0, ddof=1).mean(axis=0)
    var = (n - 1) / n * w + b / n
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.sqrt(var / w)
    return np.where(w > 0, r, 1.0)


def autocorr_time(chain: np.ndarray) -> np.ndarray:
    """Integrated autocorrelation time per parameter (emcee's estimator, c = 5); a
    parameter that never moves (a point mass) gets 1.

    Parameters
    ----------
    chain : numpy.ndarray
        Samples, shape (steps, walkers, D).

    Returns
    -------
    numpy.ndarray
        tau per parameter in steps, shape (D,).

    Examples
    --------
    >>> import numpy as np
    >>> from studies.calibration.sampler import autocorr_time
    >>> chain = np.random.default_rng(0).standard_normal((400, 8, 2))
    >>> autocorr_time(chain).shape
    (2,)
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tau = emcee.autocorr.integrated_time(chain, c=5, tol=0, quiet=True)
    return np.where(np.isfinite(tau) & (tau > 0), tau, 1.0)


def run_mcmc(log_prob, p0: np.ndarray, max_steps: int, min_steps: int = 500,
             check_every: int = 250, tau_factor: float = 50.0, seed: int = 0,
             time_limit_s: float | None = None) -> Chain:
    """emcee with vectorized `log_prob` ((W, D) -> (W,)) from walkers p0, in blocks until
    the chain is `tau_factor` autocorrelation times long (after a burn-in of 3 tau), or
    MIN_TAUS long with ENOUGH_ESS effective samples, with a stable tau estimate; or until
    `max_steps` (or `time_limit_s`). Converged: split R-hat < 1.05, at least MIN_TAUS tau
    and MIN_ESS effective samples.

    Parameters
    ----------
    log_prob : callable
        The log posterior of latent points, (W, D) -> (W,); -inf outside the support.
    p0 : numpy.ndarray
        The walkers' starts, shape (W, D).
    max_steps : int
        The most steps.
    min_steps : int
        Steps before the first convergence check.
    check_every : int
        Steps between checks.
    tau_factor : float
        The chain length, in autocorrelation times, that stops it.
    seed : int
        Seeds the sampler's moves.
    time_limit_s : float, optional
        Stop at the first check after this many seconds (logged as a warning).

    Returns
    -------
    Chain
        The samples and their diagnostics.

    Examples
    --------
    >>> import numpy as np
    >>> from studies.calibration.sampler import run_mcmc
    >>> p0 = np.random.default_rng(0).standard_normal((8, 2))
    >>> c = run_mcmc(lambda p: -0.5 * (p ** 2).sum(axis=1), p0, max_steps=100, min_steps=100,
    ...              check_every=100)
    >>> c.chain.shape
    (100, 8, 2)
    """
    w, d = p0.shape
    rng = np.random.default_rng(seed)
    moves = [(emcee.moves.DEMove(), 0.8), (emcee.moves.DESnookerMove(), 0.2)]
    sampler = emcee.EnsembleSampler(w, d, log_prob, vectorize=True, moves=moves)
    sampler.random_state = np.random.RandomState(int(rng.integers(2**31))).get_state()
    t0 = time.perf_counter()
    state, old_tau = p0, None
    while sampler.iteration < max_steps:
        steps = min(check_every, max_steps - sampler.iteration)
        state = sampler.run_mcmc(state, steps, progress=False)
        it = sampler.iteration
        if it < min_steps:
            continue
        chain = sampler.get_chain()
        tau = autocorr_time(chain[it // 4:])
        burn = int(min(3 * tau.max(), it // 2))
        stable = old_tau is not None and np.all(np.abs(tau - old_tau) <= 0.1 * tau)
        old_tau = tau
        ess = w * (it - burn) / tau
        long_enough = ((it - burn) >= tau_factor * tau.max()
                       or ((it - burn) >= MIN_TAUS * tau.max() and ess.min() >= ENOUGH_ESS))
        log.debug("mcmc: %d steps, tau max %.1f, acceptance %.2f", it, tau.max(),
                  float(np.mean(sampler.acceptance_fraction)))
        if long_enough and stable and np.all(split_rhat(chain[burn:]) < 1.05):
            break
        if time_limit_s is not None and time.perf_counter() - t0 > time_limit_s:
            log.warning("mcmc stopped by its time limit after %d steps", it)
            break
    chain, lp = sampler.get_chain(), sampler.get_log_prob()
    it = chain.shape[0]
    tau = autocorr_time(chain[it // 4:])
    burn = int(min(3 * tau.max(), it // 2))
    thin = max(1, int(0.5 * tau.min()))
    post = chain[burn:]
    ess = w * post.shape[0] / tau
    rhat = split_rhat(post)
    converged = bool(np.all(rhat < 1.05) and post.shape[0] >= MIN_TAUS * tau.max()
                     and ess.min() >= MIN_ESS)
    return Chain(chain, lp, burn, thin, tau, ess, rhat,
                 float(np.mean(sampler.acceptance_fraction)), converged,
                 time.perf_counter() - t0)


def least_squares_fit(residuals, starts: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """Bounded least squares of `residuals(theta) -> whitened residual vector` from each
    start (K, D) (on coordinates scaled to [0, 1]); the best fit: (theta, cost, jacobian in
    the scaled coordinates, scipy's result).

    Parameters
    ----------
    residuals : callable
        theta (D,) -> the whitened residual vector.
    starts : numpy.ndarray
        Starting points, shape (K, D) or (D,); clipped into the bounds.
    lo, hi : numpy.ndarray
        The bounds, shape (D,).

    Returns
    -------
    theta : numpy.ndarray
        The best fit, shape (D,).
    cost : float
        Half its sum of squared residuals.
    jac : numpy.ndarray
        The Jacobian at it, in the coordinates scaled to [0, 1].
    fit : scipy.optimize.OptimizeResult
        scipy's result.

    Raises
    ------
    FitError
        The fit failed from every start.

    Examples
    --------
    >>> import numpy as np
    >>> from studies.calibration.sampler import least_squares_fit
    >>> theta, cost, jac, fit = least_squares_fit(lambda t: t - np.array([0.3, 0.6]),
    ...                                           np.array([[0.5, 0.5]]), np.zeros(2), np.ones(2))
    >>> np.round(theta, 3).tolist(), cost < 1e-12
    ([0.3, 0.6], True)
    """
    width = hi - lo
    best = None
    for x0 in np.atleast_2d(starts):
        u0 = np.clip((x0 - lo) / width, 1e-6, 1 - 1e-6)
        try:
            fit = least_squares(lambda u: residuals(lo + u * width), u0, bounds=(0.0, 1.0),
                                method="trf", x_scale="jac", diff_step=1e-3, max_nfev=200)
        except ValueError as exc:
            log.debug("least squares from %s failed: %s", x0, exc)
            continue
        if best is None or fit.cost < best.cost:
            best = fit
    if best is None:
        raise FitError("the least-squares start failed from every starting point")
    return lo + best.x * width, float(best.cost), best.jac, best


def walkers_around(center: np.ndarray, scale: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                   n: int, rng: np.random.Generator, log_prob=None) -> np.ndarray:
    """n walkers in a Gaussian ball around `center` (latent coordinates), inside [lo, hi];
    with log_prob, walkers at -inf are drawn again (a few times).

    Parameters
    ----------
    center : numpy.ndarray
        The ball's center, shape (D,).
    scale : numpy.ndarray
        Its sd per coordinate, shape (D,).
    lo, hi : numpy.ndarray
        The bounds, shape (D,); walkers are clipped just inside.
    n : int
        Walkers.
    rng : numpy.random.Generator
        The random source.
    log_prob : callable, optional
        (n, D) -> (n,); walkers where it is not finite are drawn again (at most 20 times, with
        half the scale).

    Returns
    -------
    numpy.ndarray
        The walkers, shape (n, D).

    Examples
    --------
    >>> import numpy as np
    >>> from studies.calibration.sampler import walkers_around
    >>> p = walkers_around(np.array([0.5, 0.5]), np.array([0.1, 0.1]), np.zeros(2), np.ones(2),
    ...                    8, np.random.default_rng(0))
    >>> p.shape, bool(((p > 0) & (p < 1)).all())
    ((8, 2), True)
    """
    p = center + scale * rng.standard_normal((n, len(center)))
    p = np.clip(p, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))
    if log_prob is not None:
        for _ in range(20):
            bad = ~np.isfinite(log_prob(p))
            if not bad.any():
                break
            p[bad] = np.clip(center + 0.5 * scale * rng.standard_normal((bad.sum(),
                                                                         len(center))),
                             lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))
    return p


__all__ = ["MIN_TAUS", "MIN_ESS", "ENOUGH_ESS", "Chain", "split_rhat", "autocorr_time", "run_mcmc",
           "least_squares_fit", "walkers_around"]
