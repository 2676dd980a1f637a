"""The contract every surrogate estimator keeps (scikit-learn style, on
sklearn.base.BaseEstimator), and the table of the estimators by kind (ensemble, gp). A new
estimator is one class that keeps it and one line in ESTIMATORS."""
from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from rom.errors import WorkbenchError


@runtime_checkable
class Estimator(Protocol):
    """fit(X, Y, labels=None) -> self; predict(X, return_std=False) -> mean [, std] (n, t);
    predict_proba(X) -> P(label) (n,) when fitted with labels (`has_labels_`); the
    constructor only stores arguments (sklearn.base.BaseEstimator gives get_params and
    set_params, so sklearn.base.clone works);
    save(folder) writes plain data (no pickle) and load(folder, hyperparameters) reads it."""

    kind: ClassVar[str]
    files: ClassVar[tuple[str, ...]]
    # optional, set before fit: names of the X columns and Y targets, for the logs only
    feature_names: Any = None
    target_names: Any = None

    def fit(self, X: np.ndarray, Y: np.ndarray, labels: np.ndarray | None = None) -> Any: ...

    def predict(self, X: np.ndarray, return_std: bool = False) -> Any: ...

    def predict_proba(self, X: np.ndarray) -> np.ndarray: ...

    def get_params(self, deep: bool = True) -> dict: ...

    def set_params(self, **params) -> Any: ...

    def save(self, folder: Path) -> tuple[list[str], dict]: ...

    @classmethod
    def load(cls, folder: Path, hyperparameters: dict, device: str = "auto") -> Any: ...


# Half-width of the two-sided 90 % interval of a normal distribution, in standard deviations
# (its 95th percentile): the calibration target of the ensemble, the coverage metric, the plots.
Z90 = 1.6448536269514722


# kind -> "module:Class", imported on use (the ensemble needs torch, which `import rom` avoids)
ESTIMATORS: dict[str, str] = {"ensemble": "rom.surrogate.ensemble:MLPEnsemble",
                              "gp": "rom.surrogate.gp:GPSurrogate"}


def estimator_class(kind: str) -> type:
    if kind not in ESTIMATORS:
        raise WorkbenchError(f"estimator {kind!r} is not one of {sorted(ESTIMATORS)}")
    module, _, name = ESTIMATORS[kind].partition(":")
    return getattr(importlib.import_module(module), name)


__all__ = ["Estimator", "Z90", "ESTIMATORS", "estimator_class"]
