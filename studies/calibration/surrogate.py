"""A local surrogate of the physics at the measured points, in the coefficients.

Per measured point: a Gaussian process (ARD squared-exponential kernel, fitted by
scikit-learn, predicted here with one matrix product) for p_in, and per regime (self-excited
or stable, as the physics says) for the tone, the SPL and the measured band levels (the bands
of a point and regime share one kernel); a logistic classifier (quadratic features) gives
P(self-excited) where both regimes occur. Inputs are the coefficients scaled to their prior
box. The surrogate's error, measured out of sample on physics runs drawn from the current
posterior, enters the likelihood (`set_errors`)."""

from __future__ import annotations

import logging
import warnings

import numpy as np
from scipy.optimize import minimize
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, WhiteKernel
from sklearn.gaussian_process.kernels import ConstantKernel as C
from sklearn.linear_model import LogisticRegression

from studies.calibration.physics import REGIMES, Prediction, Runs, dynamic_outputs
from studies.measurements import LEVEL_OUTPUTS

log = logging.getLogger(__name__)

MIN_GP = 6  # fewer runs in a regime: a constant with their spread as its error


def _lbfgs(max_iter: int):
    """scikit-learn's GP optimizer with an iteration cap (warm starts need few)."""

    def optimizer(obj_func, initial_theta, bounds):
        res = minimize(obj_func, initial_theta, method="L-BFGS-B", jac=True, bounds=bounds,
                       options={"maxiter": max_iter})
        return res.x, res.fun

    return optimizer


class _GP:
    """A fitted GP, multi-output with a shared kernel (constant x RBF + white noise).
    optimize=False keeps the previous fit's hyperparameters (one Cholesky factorization)."""

    def __init__(self, x: np.ndarray, y: np.ndarray, previous: _GP | None = None,
                 optimize: bool = True):
        y = np.asarray(y, dtype=float).reshape(len(x), -1)
        self.y_mean = y.mean(axis=0)
        self.y_std = np.where(y.std(axis=0) > 1e-12, y.std(axis=0), 1.0)
        d = x.shape[1]
        kernel = (previous.kernel if previous is not None else
                  C(1.0, (1e-2, 1e3)) * RBF(np.full(d, 0.5), (1e-2, 1e2))
                  + WhiteKernel(1e-4, (1e-9, 1.0)))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            warnings.simplefilter("ignore", UserWarning)
            opt = (_lbfgs(100 if previous is None else 30) if optimize or previous is None
                   else None)
            gp = GaussianProcessRegressor(kernel, alpha=1e-10, normalize_y=False,
                                          optimizer=opt, random_state=0)
            gp.fit(x, (y - self.y_mean) / self.y_std)
        self.kernel = gp.kernel_
        k = gp.kernel_
        self.amp = float(k.k1.k1.constant_value)
        self.ls = np.asarray(k.k1.k2.length_scale, dtype=float) * np.ones(d)
        self.noise_sd = float(np.sqrt(k.k2.noise_level)) * self.y_std  # (m,)
        self.xs = x / self.ls
        self.x2 = (self.xs**2).sum(axis=1)
        self.alpha = np.asarray(gp.alpha_).reshape(len(x), -1)

    def predict(self, x: np.ndarray) -> np.ndarray:
        """(W, m) mean predictions at scaled inputs x (W, d)."""
        xs = x / self.ls
        d2 = (xs**2).sum(axis=1)[:, None] - 2 * xs @ self.xs.T + self.x2[None, :]
        k = self.amp * np.exp(-0.5 * np.maximum(d2, 0.0))
        return self.y_mean + self.y_std * (k @ self.alpha)


class _Const:
    """Too few runs for a GP: their mean, with their spread (or `floor`) as error."""

    def __init__(self, y: np.ndarray, floor: np.ndarray):
        y = np.asarray(y, dtype=float).reshape(len(y), -1)
        self.y_mean = y.mean(axis=0)
        spread = y.std(axis=0, ddof=1) if len(y) > 1 else np.zeros(y.shape[1])
        self.noise_sd = np.maximum(spread, floor)

    def predict(self, x: np.ndarray) -> np.ndarray:
        return np.broadcast_to(self.y_mean, (len(x), len(self.y_mean)))


def _features(x: np.ndarray) -> np.ndarray:
    """Quadratic features of scaled inputs (the stability boundary is smooth in them)."""
    d = x.shape[1]
    cross = [x[:, i] * x[:, j] for i in range(d) for j in range(i, d)]
    return np.column_stack([x, *cross]) if cross else x


class _Classifier:
    def __init__(self, x: np.ndarray, se: np.ndarray):
        self.const = None
        n_se, n = int(se.sum()), len(se)
        if n_se == 0 or n_se == n:
            self.const = float(n_se == n)
            return
        quad = min(n_se, n - n_se) >= 5
        self.quad = quad
        f = _features(x) if quad else x
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            self.model = LogisticRegression(C=10.0 if quad else 1.0, max_iter=2000).fit(f, se)
        self.coef = self.model.coef_[0]
        self.b = float(self.model.intercept_[0])

    def predict(self, x: np.ndarray) -> np.ndarray:
        if self.const is not None:
            return np.full(len(x), self.const)
        f = _features(x) if self.quad else x
        return 1.0 / (1.0 + np.exp(-(f @ self.coef + self.b)))


class Surrogate:
    """The surrogate of `outputs` at n points over the box [lo, hi] of the physics
    coefficients.

    Parameters
    ----------
    n : int
        The measured points.
    outputs : sequence of str
        The measured outputs it predicts.
    lo, hi : numpy.ndarray
        The box of the physics coefficients, shape (d,); inputs are scaled to it.
    sigma : dict of str to numpy.ndarray
        Per output, the (n,) measurement sigmas: the floor of a constant fit's error.
    """

    def __init__(self, n: int, outputs, lo: np.ndarray, hi: np.ndarray, sigma: dict):
        self.n, self.outputs = n, tuple(outputs)
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)
        self.sigma = sigma  # output -> (n,) measurement sigma, the floor of a constant's error
        self.levels = tuple(o for o in self.outputs if o in LEVEL_OUTPUTS)
        self.dynamic = bool(dynamic_outputs(self.outputs))
        self.gps: list[dict] = []
        self.errors: dict[str, dict[str, np.ndarray]] | None = None
        self.p_in_err: np.ndarray | float = 0.0

    def scale(self, theta: np.ndarray) -> np.ndarray:
        """Coefficient vectors scaled to the box ([lo, hi] -> [0, 1]).

        Parameters
        ----------
        theta : numpy.ndarray
            Shape (W, d) or (d,).

        Returns
        -------
        numpy.ndarray
            Shape (W, d).
        """
        return (np.atleast_2d(theta) - self.lo) / (self.hi - self.lo)

    def fit(self, runs: Runs, optimize: bool = True) -> Surrogate:
        """Fit every point's models on `runs` (warm-started from the previous fit; with
        optimize=False its kernel hyperparameters are kept).

        Parameters
        ----------
        runs : Runs
            Physics runs (failed runs are left out).
        optimize : bool
            Optimize the GP kernels' hyperparameters (False: reuse the previous fit's).

        Returns
        -------
        Surrogate
            Itself, fitted.
        """
        self.optimize = optimize
        x_all = self.scale(runs.theta)
        old = self.gps
        self.gps = []
        for i in range(self.n):
            prev = old[i] if old else {}
            ok = runs.ok[:, i]
            x = x_all[ok]
            entry: dict = {}
            if "p_in_mpa" in self.outputs:
                entry["p_in"] = _GP(x, runs.values["p_in_mpa"][ok, i], prev.get("p_in"),
                                    optimize)
            if self.dynamic:
                se = runs.se[ok, i]
                entry["cls"] = _Classifier(x, se)
                entry["seen"] = {"se": bool(se.any()), "st": bool((~se).any())}
                for r in REGIMES:
                    sel = se if r == "se" else ~se
                    entry[r] = self._fit_regime(x[sel], runs, ok, sel, i, r, prev.get(r, {}))
            self.gps.append(entry)
        return self

    def _fit_regime(self, x, runs, ok, sel, i, r, prev) -> dict:
        out = {}
        if len(x) == 0:
            return out
        groups = [("spl_db",)] if "spl_db" in self.levels else []
        bands = tuple(o for o in self.levels if o != "spl_db")
        if bands:
            groups.append(bands)
        if r == "se" and "tone_freq_hz" in self.outputs:
            groups.append(("tone_freq_hz",))
        for g in groups:
            y = np.column_stack([runs.values[o][ok, i][sel] for o in g])
            good = np.isfinite(y).all(axis=1)
            if not good.any():
                continue
            floor = np.array([2 * float(np.nanmedian(self.sigma[o])) for o in g])
            p = prev.get(g)
            out[g] = (_GP(x[good], y[good], p if isinstance(p, _GP) else None,
                          self.optimize)
                      if good.sum() >= MIN_GP else _Const(y[good], floor))
        return out

    def _raw(self, theta: np.ndarray):
        """Means: p_in (W, n), pi (W, n), mean[r][o] (W, n); and the fits' own noise sd."""
        x = self.scale(theta)
        w = len(x)
        p_in = np.full((w, self.n), np.nan) if "p_in_mpa" in self.outputs else None
        pi = np.zeros((w, self.n))
        mean = {r: {o: np.full((w, self.n), np.nan) for o in self.outputs
                    if o in self.levels or (o == "tone_freq_hz" and r == "se")}
                for r in REGIMES}
        noise = {r: {o: np.zeros(self.n) for o in mean[r]} for r in REGIMES}
        for i, entry in enumerate(self.gps):
            if p_in is not None:
                p_in[:, i] = entry["p_in"].predict(x)[:, 0]
            if not self.dynamic:
                continue
            # the regimes the runs at this point fell in (not whether a regime has output
            # models: a stable regime without measured levels has none, and is still a regime)
            have = entry["seen"]
            pi[:, i] = (entry["cls"].predict(x) if all(have.values())
                        else float(have["se"]))
            for r in REGIMES:
                for g, model in entry[r].items():
                    vals = model.predict(x)
                    for j, o in enumerate(g):
                        mean[r][o][:, i] = vals[:, j]
                        noise[r][o][i] = model.noise_sd[j]
        return p_in, pi, mean, noise

    def predict(self, theta: np.ndarray) -> Prediction:
        """The surrogate's prediction at coefficient vectors, with its error: the fits' own
        noise, or the larger out-of-sample error once `set_errors` has run.

        Parameters
        ----------
        theta : numpy.ndarray
            Coefficient vectors, shape (W, d).

        Returns
        -------
        Prediction
            p_in, P(self-excited) and the regimes' means with their sds.
        """
        p_in, pi, mean, noise = self._raw(theta)
        err = noise if self.errors is None else {
            r: {o: np.maximum(self.errors[r].get(o, noise[r][o]), noise[r][o])
                for o in noise[r]} for r in REGIMES}
        return Prediction(p_in, pi, mean, err, self.p_in_err)

    def check(self, runs: Runs) -> dict:
        """Out-of-sample errors against physics runs the surrogate was not fitted on: per
        regime and output the rms error at each point (NaN where no run fell in that regime
        there), p_in's, and the regime's misclassification rate.

        Parameters
        ----------
        runs : Runs
            Physics runs not in the training set.

        Returns
        -------
        dict
            ``rms`` ({regime: {output: (n,) rms error}}), ``regime`` (``misclassified`` and
            ``brier``, with a dynamic output) and ``p_in_rms`` ((n,), MPa, with p_in).
        """
        p_in, pi, mean, _ = self._raw(runs.theta)
        res: dict = {"regime": {}, "rms": {r: {} for r in REGIMES}}
        if p_in is not None:
            d = np.where(runs.ok, p_in - runs.values["p_in_mpa"], np.nan)
            res["p_in_rms"] = np.sqrt(np.nanmean(d**2, axis=0))
        if self.dynamic:
            ok = runs.ok
            wrong = np.where(ok, (pi >= 0.5) != runs.se, np.nan)
            res["regime"] = {"misclassified": float(np.nanmean(wrong)),
                             "brier": float(np.nanmean(np.where(ok, (pi - runs.se) ** 2,
                                                                np.nan)))}
            for r in REGIMES:
                in_r = ok & (runs.se if r == "se" else ~runs.se)
                for o, m in mean[r].items():
                    d = np.where(in_r, m - runs.values[o], np.nan)
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore", RuntimeWarning)
                        res["rms"][r][o] = np.sqrt(np.nanmean(d**2, axis=0))
        return res

    def set_errors(self, check: dict) -> None:
        """Use the out-of-sample errors of `check` as the surrogate's error in the
        likelihood (a point without runs in a regime takes that output's pooled error).

        Parameters
        ----------
        check : dict
            What `check` gave.
        """
        errors = {r: {} for r in REGIMES}
        for r in REGIMES:
            for o, rms in check["rms"][r].items():
                pooled = (float(np.sqrt(np.nanmean(rms**2))) if np.isfinite(rms).any()
                          else 2 * float(np.nanmedian(self.sigma[o])))
                errors[r][o] = np.where(np.isfinite(rms), rms, pooled)
        self.errors = errors
        if "p_in_rms" in check:
            self.p_in_err = np.nan_to_num(check["p_in_rms"], nan=0.0)


__all__ = ["MIN_GP", "Surrogate"]
