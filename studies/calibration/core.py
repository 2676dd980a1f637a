"""`calibrate`: fit a valve's uncertain coefficients to its rig data.

1. Which parameters the data can speak to (a parameter no measured output depends on is an
   error when asked for, and left out of the default set with a note).
2. Physics at a Latin hypercube of the prior (one batched evaluate of every point).
3. Local surrogate rounds: least-squares start, a short MCMC on the surrogate, physics at
   draws of that posterior; the surrogate's out-of-sample error there enters the likelihood,
   the runs join its training set.
4. The final MCMC (emcee) on the surrogate, or on the physics itself (`route="physics"`).
5. The check: physics at posterior draws against the surrogate (errors, importance-weight
   efficiency), which is also the posterior predictive at the measured points.
"""

from __future__ import annotations

import logging
import time

import numpy as np
from scipy.stats import qmc

from rom.errors import number_option
from studies.calibration.identifiability import check_data
from studies.calibration.likelihood import Likelihood, physics_check
from studies.calibration.physics import (
    PhysicsModel,
    Prediction,
    run_physics,
    runs_prediction,
)
from studies.calibration.priors import OFFSET, PriorError, parameter_table
from studies.calibration.result import CalibrationResult, finish, posterior_frame
from studies.calibration.sampler import least_squares_fit, run_mcmc, walkers_around
from studies.calibration.surrogate import Surrogate
from studies.measurements import LEVEL_OUTPUTS, Measurements, as_measurements

log = logging.getLogger(__name__)

ROUTES = ("surrogate", "physics")
# Known model error per output, added to each measurement's variance: the fast integrator
# against the reference (LSODA) on calibration-like designs (docs/calibration.md), which an
# independent implementation of docs/physics.md differs from by a similar amount.
MODEL_ERROR = {"p_in_mpa": 0.0005, "tone_freq_hz": 3.0, "spl_db": 0.5,
               **{b: 1.0 for b in LEVEL_OUTPUTS if b != "spl_db"}}
DEFAULTS = dict(route="surrogate", method="fast", walkers=32, initial_runs=None,
                round_runs=None, rounds=4, check_runs=100, max_steps=10_000, final_refits=1,
                round_steps=800,
                outlier_fraction=0.05, regime_error=0.05, seed=0, time_limit_s=None,
                bands="auto")
BANDS = ("auto", "compare", "tempered", "fit")


def fitted_outputs(meas: Measurements, bands: str) -> tuple[tuple[str, ...], bool]:
    """The measured outputs the likelihood reads, and whether the bands are tempered (each
    point's bands together weigh as one value). 'auto': with spl_db measured the bands are
    only compared (their surrogate errors are large and correlated: an overconfident
    posterior, measured), without it they are tempered; 'compare', 'tempered', 'fit'.

    Parameters
    ----------
    meas : Measurements
        The measured points.
    bands : {"auto", "compare", "tempered", "fit"}
        How the 1/3-octave band levels enter ("compare": left out of the fit, only compared
        in the predictive; "fit": each band a value of its own).

    Returns
    -------
    outputs : tuple of str
        The outputs fitted.
    tempered : bool
        Whether the bands are tempered.

    Examples
    --------
    >>> import pandas as pd
    >>> from rom import Design
    >>> from studies.measurements import measurements_from_frame
    >>> from studies.calibration.core import fitted_outputs
    >>> meas = measurements_from_frame(pd.DataFrame({"flow_lpm": [5.0, 7.0],
    ...                                              "p_in_mpa": [1.0, 1.2]}), Design())
    >>> fitted_outputs(meas, "auto")
    (('p_in_mpa',), False)
    """
    have = [o for o in meas.outputs if o.startswith("toct_")]
    if not have or bands == "fit":
        return meas.outputs, False
    if bands == "compare" or (bands == "auto" and "spl_db" in meas.outputs):
        return tuple(o for o in meas.outputs if o not in have), False
    return meas.outputs, True


class Problem:
    """The posterior in latent coordinates (physics coefficients, then the offset).

    Parameters
    ----------
    table : dict of str to Prior
        The calibrated parameters in order with their priors (`parameter_table`).
    lik : Likelihood
        The likelihood of the measured data.
    model : PhysicsModel or Surrogate
        Predicts the measured outputs of coefficient vectors (its ``predict``).
    """

    def __init__(self, table: dict, lik: Likelihood, model):
        self.table, self.lik, self.model = table, lik, model
        self.names = tuple(table)
        self.phys = tuple(n for n in self.names if n != OFFSET)
        self.has_offset = OFFSET in table
        self.priors = [table[n] for n in self.names]
        self.lo = np.array([p.latent_lo for p in self.priors])
        self.hi = np.array([p.hi for p in self.priors])
        self.box_lo = np.array([p.lo for p in self.priors])

    def values(self, u: np.ndarray) -> np.ndarray:
        """Parameter values of latent points (a point mass maps to its lower bound).

        Parameters
        ----------
        u : numpy.ndarray
            Latent points, shape (W, D) or (D,).

        Returns
        -------
        numpy.ndarray
            Shape (W, D).
        """
        u = np.atleast_2d(u)
        return np.column_stack([p.value(u[:, j]) for j, p in enumerate(self.priors)])

    def split(self, theta: np.ndarray):
        """Parameter vectors split into the physics coefficients and the level offset.

        Parameters
        ----------
        theta : numpy.ndarray
            Parameter values, shape (W, D) or (D,).

        Returns
        -------
        phys : numpy.ndarray
            Shape (W, len(phys)).
        offset : numpy.ndarray or None
            Shape (W,), dB; None when the offset is not calibrated.
        """
        theta = np.atleast_2d(theta)
        d = len(self.phys)
        return theta[:, :d], (theta[:, d] if self.has_offset else None)

    def log_prior(self, u: np.ndarray) -> np.ndarray:
        """The log prior of latent points, up to a constant.

        Parameters
        ----------
        u : numpy.ndarray
            Latent points, shape (W, D).

        Returns
        -------
        numpy.ndarray
            Shape (W,); -inf outside the bounds.
        """
        return np.sum([p.logpdf(u[:, j]) for j, p in enumerate(self.priors)], axis=0)

    def log_prob(self, u: np.ndarray) -> np.ndarray:
        """The log posterior of latent points, up to a constant: the model is run only where
        the prior is finite.

        Parameters
        ----------
        u : numpy.ndarray
            Latent points, shape (W, D).

        Returns
        -------
        numpy.ndarray
            Shape (W,); -inf outside the support or where the likelihood is not finite.
        """
        lp = self.log_prior(u)
        out = np.full(len(u), -np.inf)
        ok = np.isfinite(lp)
        if ok.any():
            phys, off = self.split(self.values(u[ok]))
            ll = self.lik(self.model.predict(phys), off)
            out[ok] = lp[ok] + np.where(np.isfinite(ll), ll, -np.inf)
        return out

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        """The whitened residuals of one parameter vector for the least-squares start: the
        likelihood's (NaN as 10 sigmas), then one per normal or lognormal prior.

        Parameters
        ----------
        theta : numpy.ndarray
            Parameter values, shape (D,) or (1, D).

        Returns
        -------
        numpy.ndarray
            The residual vector.
        """
        phys, off = self.split(theta)
        r = self.lik.residuals(self.model.predict(phys), 0.0 if off is None else off[0])
        prior_r = []
        for p, v in zip(self.priors, np.atleast_2d(theta)[0]):
            if p.kind == "normal":
                prior_r.append((v - p.loc) / p.scale)
            elif p.kind == "lognormal":
                prior_r.append((np.log(v) - np.log(p.loc)) / p.scale)
        return np.concatenate([np.nan_to_num(r, nan=10.0), prior_r])


def _fit_start(problem: Problem, candidates: np.ndarray):
    """Least squares from the best few candidates (by log posterior): the start and its
    Jacobian (scaled coordinates)."""
    u = candidates
    lp = problem.log_prob(u)
    order = np.argsort(-np.where(np.isfinite(lp), lp, -1e300))[:4]
    starts = problem.values(u[order])
    return least_squares_fit(problem.residuals, starts, problem.box_lo, problem.hi)


def _walkers(problem: Problem, theta_map, jac, n, rng, spread=0.05):
    """Walkers around the least-squares fit: Gauss-Newton widths, capped at `spread` of the
    prior width (an unidentified direction gets the cap)."""
    width = problem.hi - problem.box_lo
    try:
        cov = np.linalg.pinv(jac.T @ jac)
        sd = np.sqrt(np.clip(np.diag(cov), 0, None)) * width
    except np.linalg.LinAlgError:
        sd = np.full(len(width), np.inf)
    sd = np.minimum(np.nan_to_num(sd, nan=np.inf), spread * (problem.hi - problem.lo))
    sd = np.maximum(sd, 1e-4 * width)
    return walkers_around(np.asarray(theta_map, float), sd, problem.lo, problem.hi, n, rng,
                          problem.log_prob)


def calibrate(measured, base=None, params=None, priors=None, *, valve: str | None = None,
              name: str | None = None,
              write: bool = True, default_sigma: dict | None = None, holdout=None,
              model_error: dict | None = None, **options) -> CalibrationResult:
    """Calibrate a valve's uncertain coefficients to rig measurements (Bayesian, MCMC).

    The posterior of the coefficients `params` given the measurement file: an emcee ensemble
    on a local surrogate of the physics, refined round by round where the posterior lies, and
    checked against the physics itself at the end (importance weights). Measured regimes,
    tones, pressures and levels enter with their noise and the model's own error.

    Parameters
    ----------
    measured : path or Measurements
        The measurement file (csv or parquet, see the measurements format) or its loaded form.
    base : Design, dict or path, optional
        The design absent columns come from; default the nominal of `valve`.
    params : list of str, optional
        The coefficients to calibrate; default discharge_coeff, orifice_coeff,
        jet_force_coeff, bulk_modulus_mpa, air_fraction_pct, coulomb_friction_n and the level
        offset level_offset_db (the poppet), the type's own for another valve type.
    priors : path, dict or list of str, optional
        A TOML file, ``{name: spec}``, or ``["name=normal(0.7, 0.05)[0.5, 0.9]", ...]``
        (see `parse_prior`); default each parameter's own.
    valve : str, optional
        The valve type when `base` does not name it; default the poppet.
    name : str, optional
        The output folder under ``$ARTIFACTS_DIR/calibration/``.
    write : bool
        Write samples, tables, plots, a report and the calibrated design file.
    default_sigma : dict, optional
        ``{output: sd}`` for measured columns that carry no sigma of their own.
    holdout : list or path or Measurements, optional
        ``point_id`` values kept out of the fit, or another measurement file: the posterior
        predictive is compared with them.
    model_error : dict, optional
        ``{output: sd}`` replacing entries of the model-error table.
    **options
        ``route`` ("surrogate" or "physics"), ``method`` ("fast" or "reference"),
        ``walkers``, ``rounds``, ``seed``, ``time_limit_s``, ``bands`` ("auto", "compare",
        "tempered", "fit") and the other sampler settings.

    Returns
    -------
    CalibrationResult
        The posterior ``samples``, its ``summary`` (median and 98 % interval per parameter),
        the ``diagnostics`` (R-hat, effective sample size), the posterior ``predictive`` against
        each measured point, the calibrated ``design`` and the physics check.

    Raises
    ------
    PriorError
        An unknown option, parameter or prior, a prior outside the parameter's valid range,
        or a valve type that does not match the base.
    MeasurementError
        A measurement file that cannot be read, or columns of another valve type.

    Examples
    --------
    >>> from studies.calibration import calibrate
    >>> r = calibrate("rig.csv", params=["discharge_coeff"])  # doctest: +SKIP
    >>> r.summary                                             # doctest: +SKIP
    """
    from threadpoolctl import threadpool_limits

    # The GP and MCMC linear algebra is on small matrices: one BLAS thread is ~10-40x faster
    # than several competing ones (measured); the physics' numba threads are unaffected.
    with threadpool_limits(limits=1, user_api="blas"):
        return _calibrate(measured, base, params, priors, name, write, default_sigma,
                          holdout, model_error, options, valve)


def _calibrate(measured, base, params, priors, name, write, default_sigma, holdout,
               model_error, options, valve=None) -> CalibrationResult:
    from rom.valves import valve_of, valve_type
    from studies.common import as_design

    t_start = time.perf_counter()
    unknown = set(options) - set(DEFAULTS)
    if unknown:
        raise PriorError(f"calibrate: unknown option(s) {sorted(unknown)}; valid: "
                         f"{sorted(DEFAULTS)}")
    opt = {**DEFAULTS, **options}
    if opt["bands"] not in BANDS:
        raise PriorError(f"bands={opt['bands']!r} must be one of {list(BANDS)}")
    if opt["route"] not in ROUTES:
        raise PriorError(f"route={opt['route']!r} must be one of {list(ROUTES)}")
    if isinstance(base, dict) and valve:
        base = {"valve": valve, **base}
    base = (valve_type(valve or "poppet").design() if base is None or base == "nominal"
            else as_design(base, "base design", PriorError))
    if valve and valve_of(base) != valve:
        raise PriorError(f"valve={valve!r} but the base design is a {valve_of(base)}")
    meas = as_measurements(measured, base, default_sigma)
    held = None
    if holdout is not None:
        if isinstance(holdout, (list, tuple, set)):
            held, meas = meas.select(holdout)
        else:
            held = as_measurements(holdout, base, default_sigma)
    table, explicit = parameter_table(params, priors, meas.valve)
    table, notes = check_data(meas, table, explicit)
    for note in notes:
        log.info(note)
    bad = [k for k in (model_error or {}) if k not in MODEL_ERROR]
    if bad:
        raise PriorError(f"model_error for {bad}: not a measured output with a sigma; valid: "
                         "p_in_mpa, tone_freq_hz, spl_db, toct_<f>hz_db")
    me = {**MODEL_ERROR, **{k: number_option(f"model_error[{k}]", v, 0.0, 1e6)
                            for k, v in (model_error or {}).items()}}
    for key, lo in (("walkers", 8), ("max_steps", 100), ("rounds", 0), ("check_runs", 10),
                    ("round_steps", 100), ("final_refits", 0), ("seed", 0)):
        opt[key] = number_option(key, opt[key], lo, 1e9, integer=True)
    for key in ("initial_runs", "round_runs"):
        if opt[key] is not None:
            opt[key] = number_option(key, opt[key], 8, 1e6, integer=True)
    opt["outlier_fraction"] = number_option("outlier_fraction", opt["outlier_fraction"], 0, 0.5)
    opt["regime_error"] = number_option("regime_error", opt["regime_error"], 1e-6, 0.5)
    if opt["walkers"] < 2 * len(table) + 2:
        log.info("walkers raised from %d to %d (at least 2 per parameter, plus 2)",
                 opt["walkers"], 2 * len(table) + 2)
        opt["walkers"] = 2 * len(table) + 2
    outputs, tempered = fitted_outputs(meas, opt["bands"])
    lik = Likelihood(meas, me, opt["outlier_fraction"], opt["regime_error"], outputs,
                     tempered)
    rng = np.random.default_rng(opt["seed"])
    if set(outputs) != set(meas.outputs):
        notes.append("the 1/3-octave bands are compared, not fitted (bands='auto' with "
                     "spl_db measured: their surrogate errors are large and correlated "
                     "across bands; bands='tempered' or 'fit' uses them)")
    sigma = {o: meas.sigmas[o].to_numpy(float) for o in outputs if o in meas.sigmas}
    names = tuple(table)
    phys = tuple(n for n in names if n != OFFSET)
    d = len(phys)
    timing: dict[str, float] = {}
    runs, history = None, []
    problem = Problem(table, lik, None)
    if d:
        n0 = opt["initial_runs"] or max(40, 10 * d)
        lhs = qmc.LatinHypercube(d=d, seed=int(rng.integers(2**31))).random(n0)
        theta0 = np.column_stack([table[n].ppf(lhs[:, j]) for j, n in enumerate(phys)])
        runs = run_physics(meas, phys, theta0, outputs, opt["method"])
        timing["initial_physics_s"] = runs.seconds
        sur = Surrogate(meas.n, outputs, problem.box_lo[:d], problem.hi[:d], sigma)
        cut = int(0.8 * n0)
        sur.fit(_take(runs, slice(0, cut)))
        sur.set_errors(sur.check(_take(runs, slice(cut, None))))
        sur.fit(runs)
        problem.model = sur
        for k in range(opt["rounds"]):
            t0 = time.perf_counter()
            theta_new = _round_draws(problem, rng, opt, runs)
            t1 = time.perf_counter()
            new = run_physics(meas, phys, theta_new, outputs, opt["method"])
            runs, rec = _absorb(sur, runs, new, sigma, k + 1)
            rec.update(mcmc_s=t1 - t0, physics_s=new.seconds)
            history.append(rec)
            log.info("surrogate round %d: %s (short MCMC %.0f s, physics %.0f s, fit %.0f s)",
                     k + 1, rec["text"], t1 - t0, new.seconds, rec["fit_s"])
            if rec["good"]:
                break
        timing["surrogate_s"] = time.perf_counter() - t_start
    else:
        runs = run_physics(meas, (), np.zeros((1, 0)), outputs, opt["method"])
        problem.model = _Fixed(runs_prediction(runs, outputs))
    fit_model = problem.model  # the least-squares start: the surrogate (cheap)
    sample_model = (PhysicsModel(meas, phys, outputs, opt["method"])
                    if opt["route"] == "physics" and d else fit_model)
    timing["mcmc_s"] = timing["check_s"] = 0.0
    for attempt in range(1 + opt["final_refits"]):
        problem.model = fit_model
        theta_map, cost, jac, _ = _fit_start(problem, np.vstack(
            [_prior_latent(problem, rng, 200), _latent_of(problem, runs.theta)]))
        problem.model = sample_model
        p0 = _walkers(problem, theta_map, jac, opt["walkers"], rng)
        chain = run_mcmc(problem.log_prob, p0, opt["max_steps"],
                         seed=int(rng.integers(2**31)), time_limit_s=opt["time_limit_s"])
        timing["mcmc_s"] += chain.seconds
        log.info("mcmc: %d steps x %d walkers, tau max %.0f, ESS min %.0f, R-hat max %.3f%s",
                 chain.steps, opt["walkers"], chain.tau.max(), chain.ess.min(),
                 chain.rhat.max(), "" if chain.converged else " (NOT converged)")
        t0 = time.perf_counter()
        samples = posterior_frame(problem, chain, rng)
        check, table_pred, check_runs = physics_check(problem, samples, meas, opt, me, rng)
        timing["check_s"] += time.perf_counter() - t0
        if not isinstance(sample_model, Surrogate) or _check_good(check):
            break
        if attempt < opt["final_refits"]:
            log.info("the physics check asks for another round: adding its %d runs to the "
                     "surrogate and sampling again", check_runs.ok.size)
            runs, rec = _absorb(sur, runs, check_runs, sigma, len(history) + 1)
            rec.update(mcmc_s=chain.seconds, physics_s=check_runs.seconds)
            history.append(rec)
    return finish(meas=meas, held=held, base=base, problem=problem, chain=chain,
                  samples=samples, check=check, pred_table=table_pred, theta_map=theta_map,
                  jac=jac, cost=cost, runs=runs, history=history, notes=notes, opt=opt,
                  model_error=me, timing=timing, t_start=t_start, name=name, write=write,
                  rng=rng)


GOOD_ERROR = 0.5  # surrogate rms error / sigma at the posterior draws: good enough
GOOD_MISCLASSIFIED = 0.02


def _absorb(sur: Surrogate, runs, new, sigma: dict, k: int):
    """Check the surrogate on new physics runs (its error there becomes the likelihood's),
    add them to its training set and refit; the round's record."""
    chk = sur.check(new)
    sur.set_errors(chk)
    runs = runs.extend(new)
    rec = _round_record(k, chk, sigma, new)
    t0 = time.perf_counter()
    sur.fit(runs, optimize=k == 1 or rec["good"])
    rec["fit_s"] = time.perf_counter() - t0
    return runs, rec


def _check_good(check: dict) -> bool:
    rel = check.get("surrogate_rms_over_sigma", {})
    return (max(rel.values(), default=0.0) < 2 * GOOD_ERROR
            and (check.get("regime_misclassified") or 0.0) < 2 * GOOD_MISCLASSIFIED)


class _Fixed:
    """Only the level offset is calibrated: the physics of the base design, run once."""

    def __init__(self, pred):
        self.pred = pred

    def predict(self, theta):
        w = len(np.atleast_2d(theta))

        def rep(a):
            return None if a is None else np.repeat(a[:1], w, axis=0)

        mean = {r: {o: rep(v) for o, v in m.items()} for r, m in self.pred.mean.items()}
        return Prediction(rep(self.pred.p_in), rep(self.pred.pi_se), mean)


def _take(runs, sel):
    from studies.calibration.physics import Runs

    return Runs(runs.theta[sel], runs.ok[sel], {k: v[sel] for k, v in runs.values.items()},
                runs.se[sel])


def _prior_latent(problem: Problem, rng, n: int) -> np.ndarray:
    """n latent prior draws (for the least-squares starts)."""
    return np.column_stack([rng.uniform(p.latent_lo, p.hi, n) if p.kind == "uniform"
                            else p.sample(rng, n) for p in problem.priors])


def _round_draws(problem: Problem, rng, opt, runs) -> np.ndarray:
    """Physics coefficients to run next: draws of the current surrogate posterior (a short
    MCMC from its least-squares fit), spread over the chain."""
    d = len(problem.phys)
    m = opt["round_runs"] or max(30, 5 * d)
    cand = np.vstack([_prior_latent(problem, rng, 100), _latent_of(problem, runs.theta)])
    theta_map, _, jac, _ = _fit_start(problem, cand)
    p0 = _walkers(problem, theta_map, jac, opt["walkers"], rng)
    chain = run_mcmc(problem.log_prob, p0, opt["round_steps"], min_steps=opt["round_steps"],
                     seed=int(rng.integers(2**31)))
    flat, _ = chain.flat()
    pick = rng.choice(len(flat), size=min(m - 1, len(flat)), replace=False)
    theta = problem.values(flat[pick])[:, :d]
    return np.vstack([np.asarray(theta_map)[:d], theta])


def _latent_of(problem: Problem, theta_phys: np.ndarray) -> np.ndarray:
    """Latent vectors of physics runs (the offset, if any, at its prior median)."""
    if not problem.has_offset:
        return theta_phys
    off = problem.table[OFFSET].ppf(0.5)
    return np.column_stack([theta_phys, np.full(len(theta_phys), off)])


def _round_record(k: int, chk: dict, sigma: dict, runs) -> dict:
    """One round's out-of-sample errors at the posterior draws: per output and regime the
    rms over the points of (rms error / sigma); good when all are below GOOD_ERROR."""
    mis = chk.get("regime", {}).get("misclassified", float("nan"))
    rec = {"round": k, "physics_runs": int(runs.ok.size), "misclassified": mis}
    rel = {}
    if "p_in_rms" in chk:
        rel["p_in_mpa"] = chk["p_in_rms"] / sigma["p_in_mpa"]
    for r, per in chk["rms"].items():
        for o, rms in per.items():
            if np.isfinite(rms).any():
                rel[f"{o} ({r})"] = rms / sigma[o]
    rel = {key: float(np.sqrt(np.nanmean(v**2))) for key, v in rel.items()}
    rec.update(rel)
    worst = max(rel.values(), default=0.0)
    rec["good"] = bool(worst < GOOD_ERROR
                       and not (np.isfinite(mis) and mis > GOOD_MISCLASSIFIED))
    shown = {key: v for key, v in rel.items() if not key.startswith("toct_")}
    if len(shown) < len(rel):
        shown["worst band"] = max(v for key, v in rel.items() if key.startswith("toct_"))
    rec["text"] = (", ".join(f"{key} {v:.2f}" for key, v in shown.items()) + " sigma"
                   + (f"; regime misclassified {mis:.1%}" if np.isfinite(mis) else ""))
    return rec


__all__ = ["ROUTES", "MODEL_ERROR", "DEFAULTS", "BANDS", "fitted_outputs", "Problem", "calibrate",
           "GOOD_ERROR", "GOOD_MISCLASSIFIED"]
