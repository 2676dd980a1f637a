"""Gaussian-process surrogate: one scikit-learn GP per target, ARD Matern 5/2 plus white noise,
on standardized inputs, fitted on at most `max_points` rows (a seeded subsample)."""

from __future__ import annotations

import logging
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Literal, cast, overload

import numpy as np
import numpy.typing as npt
from scipy.optimize import minimize
from sklearn.base import BaseEstimator
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

from rom.errors import FitError, RegistryError
from rom.surrogate.bounds import check_gp_arrays

log = logging.getLogger(__name__)


class GPSurrogate(BaseEstimator):  # type: ignore[misc]  # sklearn is untyped (Any base)
    """fit(X, Y, labels=None) -> self; predict(X, return_std=False); predict_proba(X).

    With labels (0/1), one more GP regresses the label and predict_proba is its mean clipped
    to [0, 1] (a GP regression of a class label: not calibrated by construction; the training
    report measures its Brier score and reliability like the ensemble's).

    Parameters
    ----------
    max_points : int
        The most training rows fitted: a seeded subsample of that many, the rest left out.
    nu : float
        The Matern smoothness (2.5: Matern 5/2).
    n_restarts : int
        Extra optimizer starts from random hyperparameters, per target.
    max_iter : int
        L-BFGS-B iterations of each hyperparameter fit.
    seed : int
        Seed of the subsample and the restarts.

    Examples
    --------
    >>> import numpy as np
    >>> from rom.surrogate.gp import GPSurrogate
    >>> X = np.linspace(2.0, 12.0, 11)[:, None]
    >>> gp = GPSurrogate().fit(X, 0.05 * (X - 5.0))
    >>> mean, std = gp.predict(np.array([[7.0]]), return_std=True)
    >>> round(float(mean[0, 0]), 3), bool(std[0, 0] < 0.01)
    (0.1, True)
    """

    kind = "gp"
    feature_names = None  # set before fit for readable logs (not saved)
    target_names = None
    files = ("gp.npz",)  # what save() writes into a version folder

    def __init__(self, max_points: int = 1000, nu: float = 2.5, n_restarts: int = 0,
                 max_iter: int = 60, seed: int = 0) -> None:
        self.max_points = max_points
        self.max_iter = max_iter
        self.nu = nu
        self.n_restarts = n_restarts
        self.seed = seed

    def fit(self, X: npt.ArrayLike, Y: npt.ArrayLike,
            labels: npt.ArrayLike | None = None) -> GPSurrogate:
        """Fit one GP per target column (and one for the labels), on standardized inputs.

        Parameters
        ----------
        X : array_like
            Inputs, shape (n, d).
        Y : array_like
            Targets, shape (n, t) or (n,).
        labels : array_like, optional
            0/1 labels, shape (n,), for `predict_proba`.

        Returns
        -------
        GPSurrogate
            self, fitted.

        Raises
        ------
        FitError
            X, Y or the labels are not all finite.
        """
        X = np.asarray(X, dtype=float)
        Y = np.asarray(Y, dtype=float)
        if Y.ndim == 1:
            Y = Y[:, None]
        self.n_targets_ = Y.shape[1]
        self.has_labels_ = labels is not None
        if self.has_labels_:
            Y = np.column_stack([Y, np.asarray(labels, dtype=float)])
        if not (np.isfinite(X).all() and np.isfinite(Y).all()):
            raise FitError("GPSurrogate.fit: X and Y must be finite (drop failed rows first)")
        rng = np.random.default_rng(self.seed)
        idx = rng.permutation(len(X))[:self.max_points]
        self.x_mean_ = X[idx].mean(0)
        self.x_scale_ = np.where(X[idx].std(0) > 1e-12, X[idx].std(0), 1.0)
        xs = (X[idx] - self.x_mean_) / self.x_scale_
        d = X.shape[1]
        self.gps_: list[GaussianProcessRegressor] = []
        for j in range(Y.shape[1]):
            label = self.has_labels_ and j == Y.shape[1] - 1
            gp = GaussianProcessRegressor(self._kernel(d, label), normalize_y=True,
                                          n_restarts_optimizer=self.n_restarts,
                                          optimizer=self._optimizer,
                                          random_state=self.seed)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConvergenceWarning)
                gp.fit(xs, Y[idx, j])
            log.info("GP %s: %s", self._target_name(j, label), kernel_summary(
                gp.kernel_, self.feature_names))
            self.gps_.append(gp)
        self.n_features_in_ = d
        self.n_fit_ = len(idx)
        return self

    def _target_name(self, j: int, label: bool) -> str:
        if label:
            return "p_hard (classifier label)"
        names = self.target_names or ()
        return names[j] if j < len(names) else f"target {j}"

    def _kernel(self, d: int, label: bool = False) -> Any:
        """ARD Matern + white noise; for the 0/1 label the noise is capped at 0.1 of the
        label's variance (an all-noise fit is the likelihood's easy way out of a step)."""
        return (ConstantKernel(1.0, (1e-3, 1e3))
                * Matern(length_scale=np.full(d, 1.0 if label else 2.0),
                         length_scale_bounds=(1e-2, 1e3), nu=self.nu)
                + WhiteKernel(1e-3, (1e-8, 0.1 if label else 1.0)))

    # ---- persistence as plain arrays (no pickle: a model folder cannot run code) ---------
    def save(self, folder: Path) -> tuple[list[str], dict[str, Any]]:
        """Write gp.npz (`to_arrays`) into `folder`.

        Parameters
        ----------
        folder : pathlib.Path
            A version folder (must exist).

        Returns
        -------
        tuple of (list of str, dict)
            ["gp.npz"] and the constructor's parameters (model.json's hyperparameters).
        """
        # numpy's stubs type **kwds as if a key could be allow_pickle (bool)
        np.savez(Path(folder) / "gp.npz", **self.to_arrays())  # type: ignore[arg-type]
        return ["gp.npz"], self.get_params()

    @classmethod
    def load(cls, folder: Path, hyperparameters: dict[str, Any],
             device: str = "auto") -> GPSurrogate:
        """Read gp.npz of a version folder, its array shapes checked before reading.

        Parameters
        ----------
        folder : pathlib.Path
            The version folder.
        hyperparameters : dict
            The constructor's parameters (`save`'s second item).
        device : str
            Unused (the GP runs on the CPU); for the estimator contract.

        Returns
        -------
        GPSurrogate
            The fitted GP (`from_arrays`).

        Raises
        ------
        RegistryError
            gp.npz is not a valid .npz, lacks an array, or its shapes are out of bounds or
            inconsistent.
        """
        check_gp_arrays(Path(folder) / "gp.npz")  # sizes from the headers, before reading
        with np.load(Path(folder) / "gp.npz", allow_pickle=False) as arrays:
            return cls.from_arrays(hyperparameters, arrays)

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The learned state as arrays: scaling, the (standardized) training inputs, each
        target's training values and fitted log-hyperparameters (kernel theta).

        Returns
        -------
        dict of str to numpy.ndarray
            x_mean, x_scale (d,), x_train (n, d), y_train (n, t [+ 1 label]), theta (one row per
            GP) and has_labels.
        """
        return {"x_mean": self.x_mean_, "x_scale": self.x_scale_,
                "x_train": self.gps_[0].X_train_,
                "y_train": np.stack([gp.y_train_ * gp._y_train_std + gp._y_train_mean
                                     for gp in self.gps_], axis=1),
                "theta": np.stack([gp.kernel_.theta for gp in self.gps_]),
                "has_labels": np.array(self.has_labels_)}

    @classmethod
    def from_arrays(cls, params: Mapping[str, Any],
                    arrays: Mapping[str, npt.ArrayLike]) -> GPSurrogate:
        """Rebuild from `to_arrays`: the kernel at its fitted hyperparameters, refactorized
        (Cholesky only, no optimization), so predictions equal the saved model's.

        Parameters
        ----------
        params : dict
            The constructor's parameters.
        arrays : mapping of str to numpy.ndarray
            What `to_arrays` returned (or the loaded gp.npz).

        Returns
        -------
        GPSurrogate
            The fitted GP.

        Raises
        ------
        RegistryError
            The arrays' shapes do not fit together.
        """
        self = cls(**{k: v for k, v in params.items() if k != "proba_target"})
        self.x_mean_ = np.asarray(arrays["x_mean"], dtype=float)
        self.x_scale_ = np.asarray(arrays["x_scale"], dtype=float)
        xs = np.asarray(arrays["x_train"], dtype=float)
        ys = np.asarray(arrays["y_train"], dtype=float)
        theta = np.asarray(arrays["theta"], dtype=float)
        d = xs.shape[1]
        if (self.x_mean_.shape != (d,) or self.x_scale_.shape != (d,) or ys.ndim != 2
                or len(ys) != len(xs) or theta.shape[0] != ys.shape[1]):
            raise RegistryError(f"inconsistent GP arrays: x_train {xs.shape}, y_train {ys.shape}, "
                             f"theta {theta.shape}, x_mean {self.x_mean_.shape}")
        self.gps_ = []
        has_labels = bool(arrays["has_labels"]) if "has_labels" in arrays else False
        for j in range(ys.shape[1]):
            label = has_labels and j == ys.shape[1] - 1
            kernel = self._kernel(d, label).clone_with_theta(theta[j])
            gp = GaussianProcessRegressor(kernel, normalize_y=True, optimizer=None)
            gp.fit(xs, ys[:, j])
            self.gps_.append(gp)
        self.n_features_in_ = d
        self.has_labels_ = has_labels
        self.n_targets_ = ys.shape[1] - int(self.has_labels_)
        self.n_fit_ = len(xs)
        return self

    def _optimizer(self, obj_func: Callable[..., Any], initial_theta: np.ndarray,
                   bounds: Any) -> tuple[np.ndarray, float]:
        """L-BFGS-B on the log marginal likelihood, capped at max_iter iterations (the ARD
        length scales of 20+ inputs otherwise take minutes per target)."""
        res = minimize(obj_func, initial_theta, method="L-BFGS-B", jac=True, bounds=bounds,
                       options={"maxiter": self.max_iter})
        return res.x, res.fun

    @overload
    def predict(self, X: npt.ArrayLike, return_std: Literal[False] = ...) -> np.ndarray: ...

    @overload
    def predict(self, X: npt.ArrayLike,
                return_std: Literal[True]) -> tuple[np.ndarray, np.ndarray]: ...

    @overload
    def predict(self, X: npt.ArrayLike,
                return_std: bool) -> np.ndarray | tuple[np.ndarray, np.ndarray]: ...

    def predict(self, X: npt.ArrayLike,
                return_std: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """The predictive mean (and standard deviation) of each target.

        Parameters
        ----------
        X : array_like
            Inputs, shape (n, d).
        return_std : bool
            Also return the standard deviation.

        Returns
        -------
        numpy.ndarray or tuple of numpy.ndarray
            The mean (n, t), or (mean, std) when `return_std`.
        """
        xs = (np.asarray(X, dtype=float) - self.x_mean_) / self.x_scale_
        out = [gp.predict(xs, return_std=True) for gp in self.gps_[:self.n_targets_]]
        mu = np.stack([o[0] for o in out], axis=1)
        sd = np.stack([o[1] for o in out], axis=1)
        return (mu, sd) if return_std else mu

    def predict_proba(self, X: npt.ArrayLike) -> np.ndarray:
        """The label GP's mean clipped to [0, 1]: P(label = 1).

        Parameters
        ----------
        X : array_like
            Inputs, shape (n, d).

        Returns
        -------
        numpy.ndarray
            Probabilities, shape (n,).

        Raises
        ------
        RegistryError
            The GP was fitted without labels.
        """
        if not self.has_labels_:
            raise RegistryError("this GP was fitted without labels")
        xs = (np.asarray(X, dtype=float) - self.x_mean_) / self.x_scale_
        return cast(np.ndarray, np.clip(self.gps_[-1].predict(xs), 0.0, 1.0))


def kernel_summary(kernel: Any, feature_names: Sequence[str] | None = None,
                   shown: int = 6) -> str:
    """A fitted kernel in words: amplitude, noise, and the shortest length scales (the most
    relevant standardized inputs) by name; scales at the upper bound count as irrelevant.

    Parameters
    ----------
    kernel : sklearn.gaussian_process.kernels.Kernel
        A fitted kernel (``gp.kernel_``) of the form constant * Matern + white.
    feature_names : list of str, optional
        Names of the inputs; x0, x1, ... when None.
    shown : int
        How many of the shortest length scales are named.

    Returns
    -------
    str
        The summary, for the training log.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel
    >>> from rom.surrogate.gp import kernel_summary
    >>> k = ConstantKernel(4.0) * Matern(length_scale=np.array([0.5, 3.0])) + WhiteKernel(1e-3)
    >>> kernel_summary(k, ["flow_lpm", "fluid_temp_c"])
    'amplitude 2, noise 0.001; shortest length scales (standardized inputs): flow_lpm 0.5, ...'
    """
    params = kernel.get_params()
    ls = next((np.atleast_1d(v) for k, v in params.items() if k.endswith("length_scale")
               and not k.endswith("_bounds")), np.array([]))
    amp = next((v for k, v in params.items() if k.endswith("constant_value")), np.nan)
    noise = next((v for k, v in params.items() if k.endswith("noise_level")), np.nan)
    names = list(feature_names or [f"x{i}" for i in range(len(ls))])
    order = np.argsort(ls)
    top = ", ".join(f"{names[i]} {ls[i]:.3g}" for i in order[:shown])
    flat = int((ls >= 0.99 * ls.max()).sum()) if len(ls) and ls.max() >= 900 else 0
    return (f"amplitude {np.sqrt(amp):.3g}, noise {noise:.3g}; shortest length scales "
            f"(standardized inputs): {top}" + (f"; {flat} of {len(ls)} inputs at the bound "
                                              "(irrelevant)" if flat else ""))


__all__ = ["GPSurrogate", "kernel_summary"]
