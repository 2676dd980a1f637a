"""The likelihood of measured rig data given the model's predictions.

Per measured value, the variance is the sum of the measurement's sigma^2, the model error
of that output (a known discrepancy of the model, e.g. its fast integrator against the
reference) and the surrogate's error; a small outlier fraction mixes in a broad density
(Hogg, Bovy & Lang 2010), so that one point the model cannot reach (a bistable design on the
other attractor) does not drag every coefficient.

The dynamic outputs of a point are read jointly under the model's regime: with probability
P(self-excited) the model oscillates (a tone, the limit cycle's levels), otherwise it follows
the ripple; the rig reports the other regime with probability `regime_error`. So a point near
the stability boundary is a mixture, never a Gaussian on a jump."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from studies.calibration.physics import REGIMES, Prediction, run_physics, runs_prediction
from studies.calibration.priors import OFFSET
from studies.measurements import LEVEL_OUTPUTS, Measurements

log = logging.getLogger(__name__)

LOG_2PI = math.log(2 * math.pi)
OUTLIER_WIDTH = 10.0  # the outlier density is at least this many sigmas wide


@dataclass
class Observed:
    """One measured output at the n points, with the broad density its outliers follow.

    Attributes
    ----------
    y : numpy.ndarray
        The measured values, shape (n,); NaN: not measured.
    s : numpy.ndarray
        Their measurement sigmas, shape (n,), the output's unit.
    center : float
        The outlier density: a normal around the data's median ...
    width : float
        ... this wide (the data's range, at least OUTLIER_WIDTH median sigmas).
    """
    y: np.ndarray  # (n,) NaN: not measured
    s: np.ndarray  # (n,) measurement sigma
    center: float  # the outlier density: a normal around the data's median ...
    width: float  # ... this wide

    @property
    def mask(self) -> np.ndarray:
        return np.isfinite(self.y)

    def log_outlier(self) -> np.ndarray:
        """The log outlier density at each measured value.

        Returns
        -------
        numpy.ndarray
            Shape (n,); NaN where not measured.
        """
        z = (self.y - self.center) / self.width
        return -0.5 * z * z - math.log(self.width) - 0.5 * LOG_2PI


def _observed(y, s) -> Observed:
    y, s = np.asarray(y, dtype=float), np.asarray(s, dtype=float)
    m = np.isfinite(y)
    center = float(np.median(y[m])) if m.any() else 0.0
    spread = float(np.ptp(y[m])) if m.sum() > 1 else 0.0
    width = max(spread, OUTLIER_WIDTH * float(np.nanmedian(s[m])) if m.any() else 1.0)
    return Observed(y, s, center, width)


class Likelihood:
    """log p(data | predictions, level offset), vectorized over walkers.

    Calling it with a `Prediction` (W walkers) and the walkers' level offsets (W,) in dB (None:
    0) gives the (W,) log-likelihood.

    Parameters
    ----------
    meas : Measurements
        The measured points.
    model_error : dict of str to float
        Per output, the model error's sd added to each measurement's variance (the output's
        unit).
    outlier_fraction : float
        The weight of the broad outlier density, in [0, 1); 0: none.
    regime_error : float
        The probability that the rig reports the other regime, in (0, 1).
    outputs : sequence of str, optional
        The measured outputs read; default all of `meas`.
    tempered : bool
        Each point's band levels together weigh as one value (their log-likelihood over their
        count).
    """

    def __init__(self, meas: Measurements, model_error: dict, outlier_fraction: float = 0.05,
                 regime_error: float = 0.05, outputs=None, tempered: bool = False):
        """outputs: the measured outputs read (default all); tempered: each point's band
        levels together weigh as one value (their log-likelihood over their count)."""
        outputs = tuple(meas.outputs if outputs is None else outputs)
        self.n = meas.n
        self.eta, self.eps = float(outlier_fraction), float(regime_error)
        self.model_error = dict(model_error)
        vals, sig = meas.values, meas.sigmas
        self.p_in = (_observed(vals["p_in_mpa"], sig["p_in_mpa"])
                     if "p_in_mpa" in outputs else None)
        osc = np.full(self.n, np.nan)
        if "tone_freq_hz" in outputs:
            osc[vals["tone_freq_hz"].notna().to_numpy()] = 1.0
        if "self_excited" in outputs:
            se = vals["self_excited"].to_numpy(dtype=float)
            osc = np.where(np.isfinite(se), se, osc)
        self.osc = osc
        self.tone = (_observed(vals["tone_freq_hz"], sig["tone_freq_hz"])
                     if "tone_freq_hz" in outputs else None)
        self.levels = {o: _observed(vals[o], sig[o]) for o in outputs
                       if o in LEVEL_OUTPUTS}
        bands = [o for o in self.levels if o != "spl_db"]
        count = np.sum([self.levels[o].mask for o in bands], axis=0) if bands else 0
        self.weight = {o: (np.where(count > 0, 1.0 / np.maximum(count, 1), 0.0)
                           if tempered and o != "spl_db" else 1.0) for o in self.levels}
        self.dynamic_rows = np.isfinite(osc) | np.any(
            [o.mask for o in self.levels.values()] or [np.zeros(self.n, bool)], axis=0)

    @property
    def has_dynamic(self) -> bool:
        return bool(self.dynamic_rows.any())

    def _term(self, obs: Observed, mu, extra_sd, output: str) -> np.ndarray:
        """log((1 - eta) N(y; mu, s) + eta q(y)) per walker and point (0 where unmeasured)."""
        me = self.model_error.get(output, 0.0)
        s = np.sqrt(obs.s**2 + me**2 + np.asarray(extra_sd) ** 2)
        z = (obs.y - mu) / s
        ln = -0.5 * z * z - np.log(s) - 0.5 * LOG_2PI
        if self.eta > 0:
            with np.errstate(invalid="ignore"):  # NaN mu: a regime the model lacks there
                ln = np.logaddexp(math.log1p(-self.eta) + ln,
                                  math.log(self.eta) + obs.log_outlier())
        return np.where(obs.mask, ln, 0.0)

    def __call__(self, pred: Prediction, offset=None) -> np.ndarray:
        """(W,) log-likelihood; offset (W,) the level offset [dB] (None: 0)."""
        w = pred.pi_se.shape[0]
        off = np.zeros((w, 1)) if offset is None else np.asarray(offset, float).reshape(w, 1)
        total = np.zeros(w)
        if self.p_in is not None:
            t = self._term(self.p_in, pred.p_in, pred.p_in_err, "p_in_mpa")
            total += np.where(np.isfinite(t), t, -np.inf).sum(axis=1)
        if not self.has_dynamic:
            return total
        le, l1e = math.log(self.eps), math.log1p(-self.eps)
        parts = []
        for r in REGIMES:
            pr = pred.pi_se if r == "se" else 1.0 - pred.pi_se
            with np.errstate(divide="ignore"):
                a = np.log(np.clip(pr, 0.0, 1.0))
            hit, miss = (self.osc == 1.0, self.osc == 0.0) if r == "se" else (
                self.osc == 0.0, self.osc == 1.0)
            a = a + np.where(hit, l1e, 0.0) + np.where(miss, le, 0.0)
            for o, obs in self.levels.items():
                mu = pred.mean[r].get(o)
                err = pred.err.get(r, {}).get(o, 0.0)
                a = a + self.weight[o] * self._term(obs, mu + off, err, o)
            if self.tone is not None:
                if r == "se":
                    err = pred.err.get(r, {}).get("tone_freq_hz", 0.0)
                    a = a + self._term(self.tone, pred.mean[r]["tone_freq_hz"], err,
                                       "tone_freq_hz")
                else:
                    a = a + np.where(self.tone.mask, self.tone.log_outlier(), 0.0)
            parts.append(np.where(pr > 0, a, -np.inf))
        row = np.logaddexp(parts[0], parts[1])
        row = np.where(np.isnan(row), -np.inf, row)
        return total + np.where(self.dynamic_rows, row, 0.0).sum(axis=1)

    def residuals(self, pred: Prediction, offset: float = 0.0) -> np.ndarray:
        """Whitened residuals of one walker for a least-squares fit: the continuous outputs
        against the model in the regime the rig observed (the likelier one where it did not),
        and the regime itself as (observed - P(self-excited)) / 0.4.

        Parameters
        ----------
        pred : Prediction
            The model's prediction; its first walker is used.
        offset : float
            The level offset, dB, added to the level outputs.

        Returns
        -------
        numpy.ndarray
            The residuals of the measured values, in sigmas (NaN where the model has no value).
        """
        out = []
        if self.p_in is not None:
            s = np.sqrt(self.p_in.s**2 + self.model_error.get("p_in_mpa", 0.0) ** 2
                        + np.asarray(pred.p_in_err) ** 2)
            r = (pred.p_in[0] - self.p_in.y) / s
            out.append(r[self.p_in.mask])
        if not self.has_dynamic:
            return np.concatenate(out) if out else np.zeros(0)
        pi = pred.pi_se[0]
        regime_se = np.where(np.isfinite(self.osc), self.osc == 1.0, pi >= 0.5)
        seen = np.isfinite(self.osc)
        out.append(((self.osc - pi) / 0.4)[seen])
        for o, obs in list(self.levels.items()) + ([("tone_freq_hz", self.tone)]
                                                   if self.tone is not None else []):
            me = self.model_error.get(o, 0.0)
            mu_se = pred.mean["se"].get(o)
            mu_st = pred.mean["st"].get(o, mu_se)
            mu = np.where(regime_se, mu_se[0], mu_st[0])
            err = np.where(regime_se, np.asarray(pred.err.get("se", {}).get(o, 0.0)),
                           np.asarray(pred.err.get("st", {}).get(o, 0.0)))
            err = np.broadcast_to(err, (1, self.n))[0]
            s = np.sqrt(obs.s**2 + me**2 + err**2)
            shift = offset if o in LEVEL_OUTPUTS else 0.0
            r = (mu + shift - obs.y) / s
            m = obs.mask & np.isfinite(r)
            out.append(r[m])
        return np.concatenate(out) if out else np.zeros(0)



def physics_check(problem, samples, meas, opt, model_error, rng):
    """The physics at check_runs posterior draws: the posterior predictive at the measured
    points and, on the surrogate route, the surrogate's error there and the efficiency of
    importance weights physics / surrogate likelihood (1: the surrogate changes nothing).

    Parameters
    ----------
    problem : Problem
        The calibration problem (its likelihood and model).
    samples : pandas.DataFrame
        The posterior samples.
    meas : Measurements
        The measured points.
    opt : dict
        The run's settings: ``check_runs`` (draws), ``method`` and ``regime_error``.
    model_error : dict of str to float
        Per output, the model error's sd.
    rng : numpy.random.Generator
        Picks the draws and the predictive's noise.

    Returns
    -------
    check : dict
        ``physics_runs``, ``draws``, ``failed_runs`` and, on the surrogate route,
        ``surrogate_rms_over_sigma``, ``surrogate_worst_point``, ``regime_misclassified`` and
        ``importance_efficiency`` (in [0, 1]; under 0.3 is logged as a warning).
    table : pandas.DataFrame
        The posterior predictive at the measured points (`predictive_table`).
    runs : Runs
        The physics runs.

    Examples
    --------
    >>> import numpy as np
    >>> from studies.calibration.likelihood import physics_check
    >>> check, table, runs = physics_check(problem, samples, meas,
    ...     {"check_runs": 100, "method": "fast", "regime_error": 0.05}, {},
    ...     np.random.default_rng(0))  # doctest: +SKIP
    """
    n = min(opt["check_runs"], len(samples))
    pick = rng.choice(len(samples), n, replace=False)
    draws = samples.iloc[pick]
    phys = list(problem.phys)
    theta = draws[phys].to_numpy(float) if phys else np.zeros((n, 0))
    off = draws[OFFSET].to_numpy(float) if problem.has_offset else None
    runs = run_physics(meas, phys, theta, meas.outputs, opt["method"])
    from studies.calibration.result import predictive_table

    table = predictive_table(meas, meas.outputs, runs, off, model_error,
                             opt["regime_error"], rng)
    check = {"physics_runs": int(runs.ok.size), "draws": n,
             "failed_runs": int((~runs.ok).sum())}
    model = problem.model
    if hasattr(model, "check") and phys:
        chk = model.check(runs)
        rel = {}
        for r, per in chk["rms"].items():
            for o, rms in per.items():
                if np.isfinite(rms).any():
                    s = meas.sigmas[o].to_numpy(float)
                    rel[f"{o} ({r})"] = float(np.sqrt(np.nanmean((rms / s) ** 2)))
        if "p_in_rms" in chk:
            rel["p_in_mpa"] = float(np.sqrt(np.nanmean(
                (chk["p_in_rms"] / meas.sigmas["p_in_mpa"].to_numpy(float)) ** 2)))
        check["surrogate_rms_over_sigma"] = rel
        worst = {}
        for r, per in chk["rms"].items():
            for o, rms in per.items():
                rel_i = rms / meas.sigmas[o].to_numpy(float)
                if np.isfinite(rel_i).any():
                    i = int(np.nanargmax(rel_i))
                    worst[f"{o} ({r})"] = {"point_id": str(meas.point_id.iloc[i]),
                                           "rms_over_sigma": float(rel_i[i])}
        check["surrogate_worst_point"] = worst
        check["regime_misclassified"] = chk.get("regime", {}).get("misclassified")
        ll_phys = problem.lik(runs_prediction(runs, meas.outputs), off)
        ll_sur = problem.lik(model.predict(theta), off)
        lw = np.where(np.isfinite(ll_phys), ll_phys - ll_sur, -np.inf)
        if np.isfinite(lw).any():
            w = np.exp(lw - lw[np.isfinite(lw)].max())
            check["importance_efficiency"] = float(w.sum() ** 2 / (w**2).sum() / n)
        else:
            check["importance_efficiency"] = 0.0
        if check["importance_efficiency"] < 0.3:
            log.warning("the physics disagrees with the surrogate at the posterior draws "
                        "(importance efficiency %.2f): more rounds (rounds=) or "
                        "route='physics'", check["importance_efficiency"])
    return check, table, runs


__all__ = ["LOG_2PI", "OUTLIER_WIDTH", "Observed", "Likelihood", "physics_check"]
