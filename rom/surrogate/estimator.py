"""The contract every surrogate estimator keeps (scikit-learn style, on
sklearn.base.BaseEstimator), and the table of the estimators by kind (ensemble, gp). A new
estimator is one class that keeps it and one line in ESTIMATORS."""
from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any, ClassVar, Protocol, cast, runtime_checkable

import numpy as np

from rom.errors import WorkbenchError


@runtime_checkable
class Estimator(Protocol):
    """fit(X, Y, labels=None) -> self; predict(X, return_std=False) -> mean [, std] (n, t);
    predict_proba(X) -> P(label) (n,) when fitted with labels (`has_labels_`); the
    constructor only stores arguments (sklearn.base.BaseEstimator gives get_params and
    set_params, so sklearn.base.clone works);
    save(folder) writes plain data (no pickle) and load(folder, hyperparameters) reads it.

    Attributes
    ----------
    kind : str
        The estimator's key in ESTIMATORS ("ensemble", "gp").
    files : tuple of str
        The file names `save` writes into a version folder.
    feature_names : list of str, optional
        Names of the X columns, set before fit (for the logs only).
    target_names : list of str, optional
        Names of the Y targets, set before fit (for the logs only).

    Examples
    --------
    >>> from rom.surrogate.estimator import Estimator, estimator_class
    >>> isinstance(estimator_class("gp")(), Estimator)
    True
    """

    kind: ClassVar[str]
    files: ClassVar[tuple[str, ...]]
    # optional, set before fit: names of the X columns and Y targets, for the logs only
    feature_names: Any = None
    target_names: Any = None

    def fit(self, X: np.ndarray, Y: np.ndarray, labels: np.ndarray | None = None) -> Any:
        """Fit to inputs `X` and targets `Y` (and the class labels, when given).

        Parameters
        ----------
        X : numpy.ndarray
            Inputs, shape (n, d).
        Y : numpy.ndarray
            Regression targets, shape (n, t).
        labels : numpy.ndarray, optional
            0/1 class labels, shape (n,), for `predict_proba`.

        Returns
        -------
        Estimator
            The fitted estimator itself.
        """

    def predict(self, X: np.ndarray, return_std: bool = False) -> Any:
        """The predictive mean (and standard deviation) of the targets.

        Parameters
        ----------
        X : numpy.ndarray
            Inputs, shape (n, d).
        return_std : bool
            Also return the predictive standard deviation.

        Returns
        -------
        numpy.ndarray or tuple of numpy.ndarray
            The mean, shape (n, t), or (mean, std) when `return_std`.
        """

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        """P(label = 1) of each input, when fitted with labels.

        Parameters
        ----------
        X : numpy.ndarray
            Inputs, shape (n, d).

        Returns
        -------
        numpy.ndarray
            Probabilities in [0, 1], shape (n,).
        """

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The constructor's arguments (sklearn.base.BaseEstimator's).

        Parameters
        ----------
        deep : bool
            Also the parameters of nested estimators.

        Returns
        -------
        dict
            Argument name to value.
        """

    def set_params(self, **params: Any) -> Any:
        """Set constructor arguments (sklearn.base.BaseEstimator's).

        Parameters
        ----------
        **params
            Argument names and their new values.

        Returns
        -------
        Estimator
            The estimator itself.
        """

    def save(self, folder: Path) -> tuple[list[str], dict[str, Any]]:
        """Write the fitted estimator's plain data (no pickle) into `folder`.

        Parameters
        ----------
        folder : pathlib.Path
            A version folder.

        Returns
        -------
        tuple of (list of str, dict)
            The file names written, and the hyperparameters that `load` needs (model.json).
        """

    @classmethod
    def load(cls, folder: Path, hyperparameters: dict[str, Any], device: str = "auto") -> Any:
        """Read an estimator that `save` wrote.

        Parameters
        ----------
        folder : pathlib.Path
            The version folder.
        hyperparameters : dict
            What `save` returned (from model.json).
        device : str
            Where a torch estimator runs: "auto", "cpu" or "cuda".

        Returns
        -------
        Estimator
            The fitted estimator.
        """


# Half-width of the two-sided 90 % interval of a normal distribution, in standard deviations
# (its 95th percentile): the calibration target of the ensemble, the coverage metric, the plots.
Z90 = 1.6448536269514722


# kind -> "module:Class", imported on use (the ensemble needs torch, which `import rom` avoids)
ESTIMATORS: dict[str, str] = {"ensemble": "rom.surrogate.ensemble:MLPEnsemble",
                              "gp": "rom.surrogate.gp:GPSurrogate"}


def estimator_class(kind: str) -> type[Estimator]:
    """The estimator class of `kind` (ESTIMATORS), imported on use.

    Parameters
    ----------
    kind : str
        "ensemble" (`MLPEnsemble`, needs torch) or "gp" (`GPSurrogate`).

    Returns
    -------
    type
        The class.

    Raises
    ------
    WorkbenchError
        `kind` is not one of ESTIMATORS.

    Examples
    --------
    >>> from rom.surrogate.estimator import estimator_class
    >>> estimator_class("gp").__name__
    'GPSurrogate'
    """
    if kind not in ESTIMATORS:
        raise WorkbenchError(f"estimator {kind!r} is not one of {sorted(ESTIMATORS)}")
    module, _, name = ESTIMATORS[kind].partition(":")
    return cast("type[Estimator]", getattr(importlib.import_module(module), name))


__all__ = ["Estimator", "Z90", "ESTIMATORS", "estimator_class"]
