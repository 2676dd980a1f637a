"""What a calibration gives: the posterior samples and their summary, the posterior
predictive (credible and prediction intervals kept apart), the physics check of the
surrogate, the identifiability analysis, the calibrated design; and `posterior_designs`, the
bridge to analyses that propagate the calibration's uncertainty through the physics."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from rom.design import Design
from rom.errors import WorkbenchError
from studies.calibration.physics import Runs, run_physics, runs_prediction
from studies.calibration.priors import OFFSET
from studies.common import timestamped
from studies.measurements import (
    DEFAULT_SIGMA,
    LEVEL_OUTPUTS,
    MEASURED_OUTPUTS,
    Measurements,
    as_measurements,
)

log = logging.getLogger(__name__)

MAX_SAMPLES = 20_000  # posterior samples kept (thinned further if the chain gave more)


@dataclass
class CalibrationResult:
    """A finished calibration (`calibrate`); `folder` holds its files when written.

    Attributes
    ----------
    name : str
        The calibration's name (its folder under ``$ARTIFACTS_DIR/calibration/``).
    names : tuple of str
        The calibrated parameters.
    priors : dict
        Each parameter's prior (`Prior`).
    samples : pandas.DataFrame
        The posterior samples, a column per parameter.
    summary : pandas.DataFrame
        Per parameter: the prior, the posterior median and its 98 % interval.
    diagnostics : dict
        The sampler's: acceptance, R-hat, effective sample size, its time.
    predictive : pandas.DataFrame
        The posterior predictive of each measured point beside the measurement.
    identifiability : dict
        What the data can tell (`studies.calibration.identifiability.analyze`): the
        singular values and directions of the scaled Jacobian, the correlated pairs, a
        status, its sentences and the posterior correlation matrix.
    design, base : Design
        The calibrated design (the posterior medians in the base) and the base.
    measurements : Measurements
        The measurements fitted.
    heldout : pandas.DataFrame or None
        The held-out points' predictive check.
    physics_check, surrogate_rounds, notes, timing, options, model_error
        The final check against the physics (importance efficiency), the local surrogate's
        rounds, what the run noticed, its timings, its settings, the model errors used.
    folder : Path or None
        Where the files are.
    chain : numpy.ndarray or None
        The raw MCMC chain.
    """

    name: str
    names: tuple[str, ...]
    priors: dict
    samples: pd.DataFrame  # one row per posterior sample: the parameters, log_posterior
    summary: pd.DataFrame  # per parameter: mean, sd, q01..q99, width_ratio, ess, rhat, ...
    diagnostics: dict
    predictive: pd.DataFrame  # per measured value: measured, median, credible, prediction
    identifiability: dict
    design: Design  # the base design with the posterior medians
    base: Design
    measurements: Measurements
    heldout: pd.DataFrame | None = None
    physics_check: dict = field(default_factory=dict)
    surrogate_rounds: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    timing: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict)
    model_error: dict = field(default_factory=dict)
    folder: Path | None = None
    chain: np.ndarray | None = field(default=None, repr=False)  # latent (steps, walkers, D)

    def interval(self, name: str, level: float = 0.98) -> tuple[float, float]:
        """The central posterior interval of a parameter.

        Parameters
        ----------
        name : str
            A calibrated parameter.
        level : float
            The interval's probability.

        Returns
        -------
        (float, float)
            The quantiles of the samples (a point mass at a bound belongs to the interval when it
            holds the tail).

        Raises
        ------
        WorkbenchError
            A parameter that was not calibrated.
        """
        if name not in self.names:
            raise WorkbenchError(f"{name!r} was not calibrated; calibrated: {list(self.names)}")
        a = (1 - level) / 2
        lo, hi = np.quantile(self.samples[name].to_numpy(float), [a, 1 - a])
        return float(lo), float(hi)

    def posterior_designs(self, n: int | None = 200, design=None, seed: int = 0):
        """Designs with posterior coefficients: `n` draws in `design` (default the base).

        Parameters
        ----------
        n : int or None
            Draws (None: every sample).
        design : Design, optional
            The design the coefficients go into.
        seed : int
            The draw's seed.

        Returns
        -------
        pandas.DataFrame
            Full design rows, one per draw.
        """
        return posterior_designs(self.samples, design or self.base, n, seed)

    def predict(self, points, n: int = 200, seed: int = 0, method: str = "fast"):
        """The posterior predictive at other points: the physics at `n` posterior draws.

        Parameters
        ----------
        points : Measurements, path or DataFrame
            A measurement file (or its loaded form), or a frame of design rows.
        n : int
            Posterior draws.
        seed : int
            The draw's seed.
        method : {"fast", "reference"}
            The physics' integrator.

        Returns
        -------
        pandas.DataFrame
            Per point and output: the predictive median and interval (and the measured value
            where there is one).
        """
        from studies.measurements import measurements_from_frame

        if isinstance(points, pd.DataFrame) and not any(
                o in points.columns for o in MEASURED_OUTPUTS):
            frame = points.copy()
            frame["p_in_mpa"] = 1.0  # placeholders: outputs are predicted, not compared
            meas = measurements_from_frame(frame, self.base, source="points")
            meas.values = meas.values.iloc[:, :0]
            outputs = _predictable(self.names)
        else:
            meas = as_measurements(points, self.base)
            outputs = meas.outputs
        rng = np.random.default_rng(seed)
        return predict_points(self.samples, self.names, meas, outputs, n, rng, method,
                              self.model_error, self.options.get("regime_error", 0.05))

    def __repr__(self) -> str:
        med = ", ".join(f"{r.parameter}={r.q50:.4g}" for r in self.summary.itertuples())
        where = f"; files in {self.folder}" if self.folder else ""
        return (f"CalibrationResult({self.name}: {len(self.samples)} samples; medians {med}"
                f"{where})")


def _predictable(names) -> tuple[str, ...]:
    base = ("p_in_mpa", "self_excited", "tone_freq_hz")
    return base + (("spl_db",) if OFFSET in names else ())


def _fields_of(design) -> dict:
    from data_gen.valve_schema import schema_of

    return schema_of(getattr(design, "valve", "poppet")).field_by_name


def read_posterior(path) -> pd.DataFrame:
    """A calibration's posterior samples.

    Parameters
    ----------
    path : str or Path
        Its ``samples.parquet`` (under ``$ARTIFACTS_DIR/calibration/<name>/``).

    Returns
    -------
    pandas.DataFrame
        A column per calibrated parameter, a row per sample.

    Raises
    ------
    WorkbenchError
        The file does not exist or is not a Parquet table.

    Examples
    --------
    >>> read_posterior("artifacts/calibration/rig/samples.parquet")  # doctest: +SKIP
    """
    path = Path(path)
    try:
        return pd.read_parquet(path)
    except FileNotFoundError:
        raise WorkbenchError(f"posterior samples {path.resolve()} do not exist (a "
                             "calibration writes calibration/<name>/samples.parquet)") from None
    except Exception as exc:  # noqa: BLE001 - pyarrow raises several kinds
        raise WorkbenchError(f"posterior samples {path}: not a Parquet table ({exc})") from None


def posterior_designs(samples, design=None, n: int | None = 200, seed: int = 0) -> pd.DataFrame:
    """Full design rows whose calibrated coefficients are posterior draws.

    Each row is one plausible valve: pass the frame to `rom.evaluate` (directly, or at every
    envelope point with `studies.common.at_points`), and a verdict's frequency over the rows
    is its posterior probability.

    Parameters
    ----------
    samples : DataFrame, path or CalibrationResult
        The posterior samples (a calibration's ``samples.parquet``).
    design : Design, dict or path, optional
        The design the coefficients go into; default the nominal.
    n : int or None
        Draws; None keeps every sample.
    seed : int
        The draw's seed.

    Returns
    -------
    pandas.DataFrame
        n design rows; the draws' level offsets (if calibrated) in
        ``attrs["level_offset_db"]``.

    Raises
    ------
    WorkbenchError
        Samples that cannot be read, or that name no design field.

    Examples
    --------
    >>> import pandas as pd
    >>> from studies.calibration import posterior_designs
    >>> rows = posterior_designs(pd.DataFrame({"discharge_coeff": [0.68, 0.72]}), n=None)
    >>> list(rows["discharge_coeff"]), len(rows.columns) > 20
    ([0.68, 0.72], True)
    """
    from studies.common import as_design

    if isinstance(samples, CalibrationResult):
        samples = samples.samples
    elif isinstance(samples, (str, Path)):
        samples = read_posterior(samples)
    if not isinstance(samples, pd.DataFrame) or samples.empty:
        raise WorkbenchError("posterior_designs: samples must be a non-empty frame of "
                             "posterior draws (calibration/<name>/samples.parquet)")
    d = as_design(design, "design") if design is not None else Design()
    fields = [c for c in samples.columns if c in _fields_of(d)]
    if not fields and OFFSET not in samples.columns:
        raise WorkbenchError(f"posterior_designs: no calibrated design field among the "
                             f"columns {list(samples.columns)}")
    rng = np.random.default_rng(seed)
    if n is None or n >= len(samples):
        pick = np.arange(len(samples)) if n is None else rng.choice(len(samples), n)
    else:
        pick = rng.choice(len(samples), n, replace=False)
    draws = samples.iloc[pick].reset_index(drop=True)
    rows = pd.DataFrame([d.to_dict()] * len(draws))
    if (valve := getattr(d, "valve", "poppet")) != "poppet":
        rows["valve"] = valve
    for c in fields:
        rows[c] = draws[c].to_numpy(float)
    if OFFSET in draws:
        rows.attrs[OFFSET] = draws[OFFSET].to_numpy(float)
    return rows


def predict_points(samples: pd.DataFrame, names, meas: Measurements, outputs, n: int, rng,
                   method: str, model_error: dict, regime_error: float) -> pd.DataFrame:
    """The physics at n posterior draws at every point of `meas`: the predictive table.

    Parameters
    ----------
    samples : pandas.DataFrame
        Posterior samples, a column per parameter.
    names : sequence of str
        The calibrated parameters (the level offset, if among them, shifts the levels).
    meas : Measurements
        The points.
    outputs : sequence of str
        The outputs to predict.
    n : int
        Posterior draws, without replacement (at most every sample).
    rng : numpy.random.Generator
        The random source.
    method : {"fast", "reference"}
        The physics' integrator.
    model_error : dict of str to float
        Per output, the model error's sd added to the prediction interval (output's unit).
    regime_error : float
        The probability that the rig misreports self-excitation, in [0, 1].

    Returns
    -------
    pandas.DataFrame
        The predictive table (`predictive_table`).

    Examples
    --------
    >>> import numpy as np
    >>> from studies.calibration.result import predict_points
    >>> table = predict_points(samples, ["discharge_coeff"], meas, ("p_in_mpa",), 50,
    ...                        np.random.default_rng(0), "fast", {}, 0.05)  # doctest: +SKIP
    """
    phys = [c for c in names if c != OFFSET]
    pick = rng.choice(len(samples), size=min(n, len(samples)), replace=False)
    draws = samples.iloc[pick]
    theta = draws[phys].to_numpy(float) if phys else np.zeros((len(draws), 0))
    runs = run_physics(meas, phys, theta, outputs, method)
    off = draws[OFFSET].to_numpy(float) if OFFSET in draws else None
    return predictive_table(meas, outputs, runs, off, model_error, regime_error, rng)


def predictive_table(meas: Measurements, outputs, runs: Runs, offset, model_error: dict,
                     regime_error: float, rng) -> pd.DataFrame:
    """Per point and output: the 5-95 % credible interval of the model (the coefficients'
    uncertainty only) and the 5-95 % prediction interval of a new measurement (plus its
    sigma and the model error), the predictive median, and where measured the measurement,
    z = (median - measured) / sigma and whether |z| <= 2. self_excited: the posterior
    probability that the model oscillates, and of the rig reporting it.

    Parameters
    ----------
    meas : Measurements
        The points (their measured values and sigmas).
    outputs : sequence of str
        The outputs to tabulate.
    runs : Runs
        The physics at the posterior draws.
    offset : numpy.ndarray, optional
        The draws' level offsets, dB, added to the level outputs; None: no offset.
    model_error : dict of str to float
        Per output, the model error's sd (output's unit).
    regime_error : float
        The probability that the rig misreports self-excitation, in [0, 1].
    rng : numpy.random.Generator
        Draws the measurement noise of the prediction interval.

    Returns
    -------
    pandas.DataFrame
        A row per output and point: ``point_id``, ``row``, ``output``, ``measured``,
        ``sigma``, ``p_self_excited``, ``median``, ``cred_lo``, ``cred_hi``, ``pred_lo``,
        ``pred_hi``, ``n_model`` and, where measured, ``z`` and ``within_2sigma``.

    Examples
    --------
    >>> import numpy as np
    >>> from studies.calibration.result import predictive_table
    >>> table = predictive_table(meas, ("p_in_mpa",), runs, None, {}, 0.05,
    ...                          np.random.default_rng(0))  # doctest: +SKIP
    """
    pred = runs_prediction(runs, outputs)
    k = runs.k
    off = np.zeros(k) if offset is None else np.asarray(offset, float)
    rows = []
    for o in outputs:
        for i in range(meas.n):
            y = float(meas.values[o].iloc[i]) if o in meas.values else np.nan
            s = (float(meas.sigmas[o].iloc[i]) if o in meas.sigmas and np.isfinite(y)
                 else DEFAULT_SIGMA.get(o, np.nan))
            rec = {"point_id": meas.point_id.iloc[i], "row": i, "output": o, "measured": y,
                   "sigma": s}
            se = pred.pi_se[:, i]
            p = float(np.nanmean(se)) if np.isfinite(se).any() else np.nan
            rec["p_self_excited"] = p
            if o == "self_excited":
                q = (1 - regime_error) * p + regime_error * (1 - p)
                rec.update(median=float(q >= 0.5), cred_lo=p, cred_hi=p, pred_lo=q,
                           pred_hi=q)
                if np.isfinite(y):
                    rec.update(z=np.nan, within_2sigma=bool(rec["median"] == y))
                rows.append(rec)
                continue
            if o == "p_in_mpa":
                v = pred.p_in[:, i]
            else:
                v = np.where(se == 1, pred.mean["se"][o][:, i],
                             pred.mean["st"].get(o, np.full((k, meas.n), np.nan))[:, i])
            if o in LEVEL_OUTPUTS:
                v = v + off
            v = v[np.isfinite(v)]
            if not len(v):
                rec.update(median=np.nan, cred_lo=np.nan, cred_hi=np.nan, pred_lo=np.nan,
                           pred_hi=np.nan)
                rows.append(rec)
                continue
            noise = np.sqrt(s**2 + model_error.get(o, 0.0) ** 2)
            draws = np.repeat(v, 20) + noise * rng.standard_normal(20 * len(v))
            c_lo, c_hi = np.quantile(v, [0.05, 0.95])
            p_lo, med, p_hi = np.quantile(draws, [0.05, 0.5, 0.95])
            rec.update(median=float(med), cred_lo=float(c_lo), cred_hi=float(c_hi),
                       pred_lo=float(p_lo), pred_hi=float(p_hi), n_model=len(v))
            if np.isfinite(y):
                z = (med - y) / s
                rec.update(z=float(z), within_2sigma=bool(abs(z) <= 2))
            rows.append(rec)
    return pd.DataFrame(rows)


def heldout_summary(table: pd.DataFrame) -> dict:
    """The fraction of held-out measured values whose predictive median lies within 2 sigma
    (self_excited: equals the measurement), overall and per output.

    Parameters
    ----------
    table : pandas.DataFrame
        A predictive table (`predictive_table`) of the held-out points.

    Returns
    -------
    dict
        ``values`` (how many measured values), ``within_2sigma`` (a fraction) and
        ``by_output`` ({output: fraction}); only ``values`` (0) when none is measured.

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> from studies.calibration.result import heldout_summary
    >>> table = pd.DataFrame({"output": ["p_in_mpa", "p_in_mpa", "spl_db"],
    ...                       "measured": [1.0, 1.1, np.nan],
    ...                       "within_2sigma": [True, False, np.nan]})
    >>> heldout_summary(table)
    {'values': 2, 'within_2sigma': 0.5, 'by_output': {'p_in_mpa': 0.5}}
    """
    t = table[table["measured"].notna()]
    if t.empty:
        return {"values": 0}
    hit = t["within_2sigma"].astype(bool)
    return {"values": int(len(t)), "within_2sigma": float(hit.mean()),
            "by_output": {o: float(g["within_2sigma"].astype(bool).mean())
                          for o, g in t.groupby("output")}}


def posterior_frame(problem, chain, rng) -> pd.DataFrame:
    """The chain's post-burn-in, thinned samples as parameter values (at most
    MAX_SAMPLES), with their log posterior.

    Parameters
    ----------
    problem : Problem
        The calibration problem (its ``names`` and ``values``, latent to parameter values).
    chain : Chain
        The MCMC run.
    rng : numpy.random.Generator
        Picks the samples kept when there are more than MAX_SAMPLES.

    Returns
    -------
    pandas.DataFrame
        A column per parameter and ``log_posterior``, a row per sample.

    Examples
    --------
    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> from studies.calibration.result import posterior_frame
    >>> from studies.calibration.sampler import Chain
    >>> chain = Chain(np.full((10, 4, 1), 0.7), np.zeros((10, 4)), 2, 1, np.ones(1),
    ...               np.ones(1), np.ones(1), 0.3, False, 0.0)
    >>> problem = SimpleNamespace(names=("discharge_coeff",), values=lambda u: u)
    >>> frame = posterior_frame(problem, chain, np.random.default_rng(0))
    >>> frame.shape, list(frame.columns)
    ((32, 2), ['discharge_coeff', 'log_posterior'])
    """
    flat, lp = chain.flat()
    if len(flat) > MAX_SAMPLES:
        keep = rng.choice(len(flat), MAX_SAMPLES, replace=False)
        flat, lp = flat[keep], lp[keep]
    samples = pd.DataFrame(problem.values(flat), columns=list(problem.names))
    samples["log_posterior"] = lp
    return samples


def finish(*, meas, held, base, problem, chain, samples, check, pred_table, theta_map, jac,
           cost, runs, history, notes, opt, model_error, timing, t_start, name, write,
           rng) -> CalibrationResult:
    """Summary, held-out predictive, identifiability, design, files.

    The calibrated design is the base with each physical parameter's posterior median
    (rounded for an integer field).

    Parameters
    ----------
    meas : Measurements
        The calibration points.
    held : Measurements or None
        Held-out points, predicted at ``opt["check_runs"]`` posterior draws.
    base : Design
        The design the calibrated coefficients go into.
    problem : Problem
        The calibration problem.
    chain : Chain
        The MCMC run.
    samples : pandas.DataFrame
        The posterior samples (`posterior_frame`).
    check : dict
        The physics check (`physics_check`); gains ``heldout``.
    pred_table : pandas.DataFrame
        The predictive table of the calibration points.
    theta_map : numpy.ndarray
        The least-squares fit.
    jac : numpy.ndarray
        Its Jacobian (prior-width-scaled coordinates).
    cost : float
        Its least-squares cost.
    runs : Runs or None
        The physics runs of the surrogate route (counted in the diagnostics).
    history : list or None
        The surrogate's rounds.
    notes : list of str
        What the run noticed.
    opt : dict
        The run's settings (``check_runs``, ``method``, ``regime_error``, ...).
    model_error : dict of str to float
        The model errors used.
    timing : dict
        Timings, s; gains ``total_s``.
    t_start : float
        The run's start, `time.perf_counter` seconds.
    name : str or None
        The calibration's name; None: ``calibration-<local time>``.
    write : bool
        Write the files (`write_all`).
    rng : numpy.random.Generator
        The random source of the held-out predictive.

    Returns
    -------
    CalibrationResult
        The result, with its ``folder`` when written.

    Examples
    --------
    >>> from studies.calibration import calibrate
    >>> calibrate("rig.csv", name="bench-1")  # doctest: +SKIP
    CalibrationResult(bench-1: ... samples; medians ...)
    """
    from studies.calibration import identifiability, report

    names = problem.names
    summary = report.summary_table(problem, samples, theta_map, chain)
    heldout = None
    if held is not None:
        heldout = predict_points(samples, names, held, held.outputs, opt["check_runs"], rng,
                                 opt["method"], model_error, opt["regime_error"])
        check["heldout"] = heldout_summary(heldout)
    ident = identifiability.analyze(problem, theta_map, jac, samples, summary)
    phys = {n: float(summary.set_index("parameter").loc[n, "q50"])
            for n in problem.phys}
    phys = {n: (int(round(v)) if _fields_of(base)[n].integer else v) for n, v in phys.items()}
    design = base.replace(**phys) if phys else base
    diagnostics = {"steps": chain.steps, "walkers": int(chain.chain.shape[1]),
                   "burn": chain.burn, "thin": chain.thin, "acceptance": chain.acceptance,
                   "converged": chain.converged, "tau": dict(zip(names, chain.tau.tolist())),
                   "ess": dict(zip(names, chain.ess.tolist())),
                   "rhat": dict(zip(names, chain.rhat.tolist())),
                   "least_squares_cost": cost, "physics_runs": int(
                       (runs.ok.size if runs is not None else 0)
                       + check.get("physics_runs", 0))}
    timing["total_s"] = time.perf_counter() - t_start
    res = CalibrationResult(
        name=name or timestamped("calibration"), names=names,
        priors=dict(problem.table), samples=samples, summary=summary,
        diagnostics=diagnostics, predictive=pred_table, identifiability=ident, design=design,
        base=base, measurements=meas, heldout=heldout, physics_check=check,
        surrogate_rounds=history or [], notes=notes, timing=timing,
        options={k: v for k, v in opt.items()}, model_error=model_error,
        chain=chain.chain)
    if write:
        res.folder = report.write_all(res)
    return res


__all__ = ["MAX_SAMPLES", "CalibrationResult", "read_posterior", "posterior_designs",
           "predict_points", "predictive_table", "heldout_summary", "posterior_frame", "finish"]
