"""A trained surrogate: its feature spec, its estimator (deep ensemble or GP), the targets it
predicts; prediction into the public columns, and the files of a registry version folder."""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import pandas as pd
from scipy.special import ndtr

from rom.artifacts import read_json as _read_json
from rom.artifacts import sha256_of, write_json_atomic
from rom.design import DESIGN_COLUMNS
from rom.errors import RegistryError
from rom.surrogate.estimator import ESTIMATORS as ESTIMATOR_TABLE
from rom.surrogate.estimator import estimator_class
from rom.surrogate.features import FeatureSpec
from rom.valves.poppet import TARGETS as POPPET_TARGETS

if TYPE_CHECKING:
    from rom.surrogate.estimator import Estimator
    from rom.surrogate.spectrum import SpectrumModel

log = logging.getLogger(__name__)

REGRESSION_TARGETS = POPPET_TARGETS  # the poppet's; another valve type names its own
CLASS_TARGET = "hard_excited"  # the estimator's classifier: p_hard = P(hard_excited)
# Targets that are the linear ROM's own outputs (docs/physics.md §4), computed exactly in every
# query: a model whose inputs hold them answers with them (std 0) instead of its network's
# copy of its own input, which put 19 of 1,000 holdout designs on the wrong side of the
# stability boundary (stable accuracy 0.981). {target: (input column, factor to the unit)}.
EXACT_TARGETS = {"stability_margin": ("stability_margin_rom", 1.0),
                 "freq_hz": ("freq_khz_rom", 1e3),
                 "accumulation_pct": ("accumulation_pct_rom", 1.0)}  # the dsrv's equilibrium
ESTIMATORS = tuple(ESTIMATOR_TABLE)


class OutOfDomainWarning(UserWarning):
    """A query lies outside the design space the surrogate was trained on."""


class InvalidQueryWarning(UserWarning):
    """Some designs of a query cannot be predicted (invalid, no equilibrium): NaN rows."""


def read_json(path: Path) -> dict[str, Any]:
    """The JSON object at `path` (a registry file); any failure is a RegistryError naming it.

    Parameters
    ----------
    path : pathlib.Path or str
        The JSON file.

    Returns
    -------
    dict
        The parsed object.

    Raises
    ------
    RegistryError
        The file is missing, unreadable, not valid JSON or not an object.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rom.surrogate.model import read_json
    >>> with tempfile.TemporaryDirectory() as d:
    ...     read_json(Path(d) / "model.json")
    Traceback (most recent call last):
    ...
    rom.errors.RegistryError: .../model.json is missing
    """
    return cast("dict[str, Any]", _read_json(path, RegistryError))


STUDENT_DIR = "student"  # the screening student's folder inside a version folder


@dataclass
class Surrogate:
    """features + estimator; `targets` are the estimator's regression columns, in order.

    Attributes
    ----------
    features : FeatureSpec
        The inputs it reads and its trained domain.
    estimator : Estimator
        The fitted estimator (`MLPEnsemble` or `GPSurrogate`).
    kind : {"ensemble", "gp"}
        The estimator's kind.
    targets : tuple of str
        The regression targets, in the estimator's column order; "stability_margin" among them.
    spectrum : SpectrumModel, optional
        The spectrum model, when trained with one.
    student : Surrogate, optional
        The screening student (hybrid inputs, no nonlinear runs), when trained with one.

    Examples
    --------
    A tiny GP on the flow alone (a trained model comes from `rom.surrogate.registry`):

    >>> import numpy as np
    >>> from rom import Design
    >>> from rom.surrogate.features import FeatureSpec
    >>> from rom.surrogate.gp import GPSurrogate
    >>> from rom.surrogate.model import Surrogate
    >>> X = np.linspace(2.0, 12.0, 11)[:, None]
    >>> gp = GPSurrogate().fit(X, 0.05 * (X - 5.0))
    >>> spec = FeatureSpec("params", ("flow_lpm",), {"flow_lpm": (2.0, 12.0)})
    >>> sur = Surrogate(spec, gp, "gp", ("stability_margin",))
    >>> p = sur.predict([Design(flow_lpm=7.0)], with_design=False)
    >>> round(float(p["stability_margin_mean"][0]), 3), float(p["p_stable"][0]), p.attrs["grade"]
    (0.1, 1.0, {})
    """

    features: FeatureSpec
    estimator: Estimator
    kind: str  # "ensemble" | "gp"
    targets: tuple[str, ...]
    spectrum: SpectrumModel | None = None  # the spectrum model, when trained with one
    # a screening student: the same estimator on inputs without nonlinear runs (`hybrid`),
    # trained with the champion and gated on the holdout (training.train.STUDENT_GATES)
    student: Surrogate | None = None

    def predict(self, designs: Any, warn: bool = True, with_design: bool = True,
                spectrum: bool = False, fidelity: str = "full",
                label: str = "this model") -> pd.DataFrame:
        """The design columns (with_design), <target>_mean, <target>_std, p_stable, p_hard
        (when the model learned it), stability_margin_rom, p_in_mpa_rom, in_domain and
        invalid_reason per design, with units and grades in .attrs: the same frame as
        Workbench.predict (rom.surrogate.prediction routes the champion, its screening
        student and its spectrum model). Where the inputs hold the exact linearization,
        stability_margin and freq_hz are its values (std 0) and p_stable is 1 where the
        margin is > 0, else 0 (exact_targets()).

        Rows that cannot be featurized (invalid design, no equilibrium) are NaN, with the
        reason in invalid_reason ('' where the row is fine; the out-of-domain text where the
        prediction is an extrapolation).

        Parameters
        ----------
        designs : Design, dict, list of those, or DataFrame
            The query (`FeatureSpec.query_columns`).
        warn : bool
            Warn (OutOfDomainWarning, InvalidQueryWarning) about extrapolated or invalid rows.
        with_design : bool
            Put the design columns first.
        spectrum : bool
            Also the spectrum model's columns, with the worst-case levels from them.
        fidelity : {"full", "screen"}
            "screen": the screening student answers (no nonlinear runs).
        label : str
            What the model is called in the errors.

        Returns
        -------
        pandas.DataFrame
            One row per design; ``.attrs["units"]`` and ``.attrs["grade"]`` by column.

        Raises
        ------
        InvalidOptionError
            `fidelity` is not "full" or "screen", or spectrum=True with fidelity="screen".
        RegistryError
            The model has no screening student or no spectrum model that the options ask for.
        """
        from rom.surrogate.prediction import predict

        return predict(self, designs, warn=warn, with_design=with_design, spectrum=spectrum,
                       fidelity=fidelity, label=label)

    def exact_targets(self) -> dict[str, tuple[str, float]]:
        """EXACT_TARGETS among this model's targets whose ROM column is one of its inputs
        (`hybrid`, `released`, `limit_cycle`): predicted as that column, with std 0.

        Returns
        -------
        dict of str to (str, float)
            target -> (its input column, factor to the target's unit).
        """
        return {t: v for t, v in EXACT_TARGETS.items()
                if t in self.targets and v[0] in self.features.physics_names}

    def predict_columns(self, cols: dict[str, np.ndarray], warn: bool = True,
                        shared: tuple[dict[str, np.ndarray], np.ndarray] | None = None
                        ) -> dict[str, np.ndarray]:
        """predict() on design columns (features.query_columns), as a dict of arrays;
        shared: features.physics_inputs() of the same designs, computed once elsewhere.

        Parameters
        ----------
        cols : dict of str to numpy.ndarray
            Design columns (`FeatureSpec.query_columns`).
        warn : bool
            Warn about extrapolated (OutOfDomainWarning) and invalid (InvalidQueryWarning) rows.
        shared : tuple, optional
            `FeatureSpec.physics_inputs` of the same designs.

        Returns
        -------
        dict of str to numpy.ndarray
            <target>_mean and <target>_std of every target, p_stable, p_hard (when learned),
            stability_margin_rom, p_in_mpa_rom, in_domain and invalid_reason; NaN where unusable.
        """
        x, rom, usable, in_domain, reason = self.features.featurize(cols, shared)
        n = len(x)
        out: dict[str, np.ndarray] = {}
        mu = np.full((n, len(self.targets)), np.nan)
        sd = np.full((n, len(self.targets)), np.nan)
        prob = np.full(n, np.nan)
        has_hard = bool(getattr(self.estimator, "has_labels_", False))
        p_hard = np.full(n, np.nan)
        if usable.any():
            if has_hard and hasattr(self.estimator, "predict_with_proba"):
                mu[usable], sd[usable], p_hard[usable] = \
                    self.estimator.predict_with_proba(x[usable])
            else:
                mu[usable], sd[usable] = self.estimator.predict(x[usable], return_std=True)
                if has_hard:
                    p_hard[usable] = self.estimator.predict_proba(x[usable])
            k: str | int  # an input column here, a count of designs below
            for t, (k, factor) in self.exact_targets().items():
                j = self.targets.index(t)
                mu[usable, j] = rom[k][usable] * factor
                sd[usable, j] = 0.0
            # P(margin > 0) under the calibrated predictive distribution of the margin (on the
            # holdout it beat the ensemble's classifier head on accuracy and Brier score); a
            # margin without spread (the exact one) gives its verdict, 0 or 1.
            j = self.targets.index("stability_margin")
            m, s = mu[usable, j], sd[usable, j]
            prob[usable] = np.where(s > 0, ndtr(m / np.maximum(s, 1e-12)), m > 0)
        for j, t in enumerate(self.targets):
            out[f"{t}_mean"] = mu[:, j]
            out[f"{t}_std"] = sd[:, j]
        out["p_stable"] = prob
        if has_hard:
            out["p_hard"] = p_hard
        out["stability_margin_rom"] = rom["stability_margin_rom"]
        out["p_in_mpa_rom"] = rom["p_in_mpa_rom"]
        out["in_domain"] = in_domain
        out["invalid_reason"] = reason
        if warn and (usable & ~in_domain).any():  # invalid rows have their own warning
            k = int((usable & ~in_domain).sum())
            warnings.warn(f"{k} of {n} designs lie outside the trained design space "
                          f"(in_domain=False); the learned predictions there are extrapolations",
                          OutOfDomainWarning, stacklevel=4)
        if warn and not usable.all():
            k = int((~usable).sum())
            first = reason[np.flatnonzero(~usable)[0]]
            warnings.warn(f"{k} of {n} designs cannot be predicted (NaN; invalid_reason says "
                          f"why), the first: {first}", InvalidQueryWarning, stacklevel=4)
        return out

    # ---- the files of a version folder ---------------------------------------------------
    def save(self, folder: Path) -> list[str]:
        """Write model.json, features.json and the weights; returns the file names.

        The spectrum model's files and the student's (under student/) are written too.

        Parameters
        ----------
        folder : pathlib.Path
            The version folder (created when missing).

        Returns
        -------
        list of str
            The file names written, relative to `folder` (what the manifest hashes).
        """
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        meta: dict[str, Any] = {"estimator": self.kind, "targets": list(self.targets),
                "class_target": CLASS_TARGET}
        written, meta["hyperparameters"] = self.estimator.save(folder)
        files = ["model.json", "features.json", *written]
        if self.spectrum is not None:
            files += self.spectrum.save(folder)
            meta["spectrum"] = True
        if self.student is not None:
            files += [f"{STUDENT_DIR}/{f}" for f in self.student.save(folder / STUDENT_DIR)]
            meta["student"] = self.student.features.kind
        write_json_atomic(folder / "model.json", meta)
        write_json_atomic(folder / "features.json", self.features.to_dict())
        return files

    @classmethod
    def load(cls, folder: Path, file_hashes: dict[str, str] | None = None,
             device: str = "auto") -> Surrogate:
        """Read a version folder; with file_hashes (from its manifest) each file is checked.

        Parameters
        ----------
        folder : pathlib.Path
            The version folder.
        file_hashes : dict of str to str, optional
            file name -> sha256 (the manifest's ``files``); None checks nothing.
        device : str
            Where a torch estimator runs: "auto", "cpu" or "cuda".

        Returns
        -------
        Surrogate
            The surrogate, with its spectrum model and student when the version has them.

        Raises
        ------
        RegistryError
            A listed file missing or changed; model.json or features.json invalid; an estimator,
            spectrum model or student that cannot be loaded or does not fit the feature spec.
        """
        folder = Path(folder)
        for name, digest in (file_hashes or {}).items():
            path = folder / name
            if not path.exists():
                raise RegistryError(f"{path} is missing (listed in {folder / 'manifest.json'})")
            if sha256_of(path) != digest:
                raise RegistryError(f"{path} does not match its manifest (sha256 differs): "
                                    "corrupted or replaced; retrain or restore the file")
        meta = read_json(folder / "model.json")
        try:
            spec = FeatureSpec.from_dict(read_json(folder / "features.json"))
            columns = (DESIGN_COLUMNS if spec.valve == "poppet"
                       else spec.valve_model().design_columns)
            unknown = [k for k in (*spec.design_names, *spec.ranges, *spec.fixed)
                       if k not in columns]
            if unknown or set(spec.ranges) != set(spec.design_names):
                raise RegistryError(f"{folder / 'features.json'} is not a feature spec: design "
                                    f"names {unknown or list(spec.design_names)} do not match "
                                    "the design parameters and the trained ranges")
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise RegistryError(f"{folder / 'features.json'} is not a feature spec "
                                f"({type(exc).__name__}: {exc})") from None
        kind = meta.get("estimator")
        if kind not in ESTIMATORS:
            raise RegistryError(f"{folder / 'model.json'}: estimator {kind!r} is not one of "
                                f"{ESTIMATORS}")
        est_cls = estimator_class(kind)
        try:
            est = est_cls.load(folder, meta["hyperparameters"], device=device)
        except Exception as exc:  # UnpicklingError, zipfile, key and shape errors: no base
            files = " and ".join(str(folder / f) for f in est_cls.files)
            raise RegistryError(f"{files} cannot be loaded as the {kind} of "
                                f"{folder / 'model.json'} ({type(exc).__name__}: "
                                f"{exc})") from None
        targets = meta.get("targets")
        if not isinstance(targets, list) or "stability_margin" not in targets or not all(
                isinstance(t, str) for t in targets):
            raise RegistryError(f"{folder / 'model.json'}: targets={targets!r} must be a list of "
                                "output names holding 'stability_margin'")
        if (getattr(est, "n_features_in_", None) != len(spec.names)
                or getattr(est, "n_targets_", None) != len(targets)):
            raise RegistryError(f"{folder / 'model.json'}: the {kind} reads "
                                f"{getattr(est, 'n_features_in_', None)} inputs and predicts "
                                f"{getattr(est, 'n_targets_', None)} targets, but "
                                f"features.json names {len(spec.names)} inputs and model.json "
                                f"{len(targets)} targets: the files do not belong together")
        spectrum = None
        if meta.get("spectrum"):
            from rom.surrogate.spectrum import SpectrumModel

            try:
                spectrum = SpectrumModel.load(folder, device=device)
            except Exception as exc:
                raise RegistryError(f"{folder / 'spectrum.json'} and its spectrum_*.pt cannot be "
                                    "loaded as the spectrum "
                                    f"model of {folder / 'model.json'} ({type(exc).__name__}: "
                                    f"{exc})") from None
        student = None
        if meta.get("student"):  # its files were checked against the manifest above
            if not (folder / STUDENT_DIR).is_dir():
                raise RegistryError(f"{folder / 'model.json'} names a screening student but "
                                    f"{folder / STUDENT_DIR} is missing")
            student = cls.load(folder / STUDENT_DIR, device=device)
        return cls(spec, est, kind, tuple(targets), spectrum, student)


__all__ = ["REGRESSION_TARGETS", "CLASS_TARGET", "EXACT_TARGETS", "ESTIMATORS",
           "OutOfDomainWarning", "InvalidQueryWarning", "read_json", "STUDENT_DIR", "Surrogate"]
