"""The sections training owns: [training] (the surrogates, their variants and sizes) and
[nightly] (the retraining round), checked at load: names, sizes and rates with their valid
ranges, variants and metrics by name."""

from __future__ import annotations

from typing import ClassVar

from pydantic import field_validator, model_validator

from rom.artifacts import safe_name
from rom.config.section import Section
from rom.config.section import key as _f
from rom.errors import ConfigError
from rom.surrogate.bounds import MAX_GP_POINTS, MAX_LAYERS, MAX_MEMBERS, MAX_WIDTH
from rom.surrogate.features import INPUT_KINDS
from rom.surrogate.model import ESTIMATORS, REGRESSION_TARGETS

LARGER_BETTER = {"r2", "accuracy", "balanced_accuracy"}
SMALLER_BETTER = {"rmse", "mae", "band_rmse", "brier"}


def all_targets() -> set[str]:
    """The regression targets any registered valve type offers (train() checks the
    dataset's own).

    Returns
    -------
    set of str
        The union of every valve type's ``targets``.

    Examples
    --------
    >>> from training.config import all_targets
    >>> {"stability_margin", "oaspl_proxy_db"} <= all_targets()
    True
    """
    from rom.valves import valve_names, valve_type

    return {t for name in valve_names() for t in valve_type(name).targets}


# The inputs a champion may take: `limit_cycle` is the spectrum model's own (its features
# hold the simulated spectrum, the very levels a champion would predict).
CHAMPION_INPUTS = tuple(k for k in INPUT_KINDS if k != "limit_cycle")


def parse_variant(text: str) -> tuple[str, str]:
    """Split a variant ``"<estimator>:<inputs>"`` and check both parts.

    Parameters
    ----------
    text : str
        The variant, e.g. "ensemble:released" or "gp:params".

    Returns
    -------
    tuple of (str, str)
        The estimator (``rom.surrogate.model.ESTIMATORS``) and the inputs
        (``CHAMPION_INPUTS``).

    Raises
    ------
    ConfigError
        An unknown estimator or inputs, or the spectrum model's ``limit_cycle`` inputs.

    Examples
    --------
    >>> from training.config import parse_variant
    >>> parse_variant("gp:params")
    ('gp', 'params')
    """
    est, _, inputs = str(text).partition(":")
    if inputs == "limit_cycle":
        raise ConfigError(f"[training] variant {text!r}: 'limit_cycle' are the spectrum "
                          "model's inputs (they hold the simulated spectrum the targets are "
                          f"read from), not a surrogate's; choose from {CHAMPION_INPUTS}")
    if est not in ESTIMATORS or inputs not in CHAMPION_INPUTS:
        raise ConfigError(f"[training] variant {text!r} must be <estimator>:<inputs> with "
                          f"estimator in {ESTIMATORS} and inputs in {CHAMPION_INPUTS}")
    return est, inputs


class TrainingConfig(Section):
    """The surrogates `poppet train` fits: the champion is `estimator:inputs`; every variant
    of `compare` is fitted and scored on the same holdout.

    Parameters
    ----------
    model_name : str
        Registry name, a safe file name: ``$ARTIFACTS_DIR/models/<model_name>/``.
    dataset : str
        Dataset to train on; '' is the [dataset] name.
    targets : tuple of str
        Regression targets of some valve type, no repeats, the first ``stability_margin``
        (the stable label is always added).
    estimator : str
        The champion's estimator: "ensemble" or "gp".
    inputs : str
        The champion's inputs: "params", "hybrid" or "released".
    compare : tuple of str
        Variants ``estimator:inputs`` fitted and compared on the holdout.
    learning_curve : tuple of int
        Training sizes of the learning curves (of every ensemble variant fitted), each >= 20
        rows.
    seed : int
        Seed of the fits, 0 to 2**32 - 1.
    device : str
        Torch device: "auto" (CUDA when present), "cpu", "cuda" or "cuda:N".
    members : int
        Deep-ensemble members, 1 to ``rom.surrogate.bounds.MAX_MEMBERS``.
    hidden : tuple of int
        Hidden layer widths, 1 to ``MAX_LAYERS`` layers of 1 to ``MAX_WIDTH`` units.
    epochs : int
        Maximum epochs, 1 to 100 000.
    patience : int
        Early-stopping patience [epochs], 1 to 100 000.
    batch_size : int
        Minibatch size [rows], 1 to 1 000 000.
    lr : float
        Adam learning rate, in (0, 1].
    weight_decay : float
        Adam weight decay, in [0, 1].
    gp_max_points : int
        GP training points kept (a subset beyond), 10 to ``MAX_GP_POINTS``.
    gp_max_iter : int
        GP hyperparameter optimiser iterations, 1 to 10 000.
    band_halfwidth : float
        The band ``|margin| <= band_halfwidth`` that decides designs, in (0, 1].
    spectrum : bool
        Also fit the 1/3-octave spectrum model.

    Raises
    ------
    ConfigError
        From ``TrainingConfig.parse``: a value of the wrong type or outside its range, an
        unknown target, variant or device, an unsafe name.

    Examples
    --------
    >>> from training.config import TrainingConfig
    >>> tc = TrainingConfig.parse({"estimator": "gp", "inputs": "params"})
    >>> tc.variant(), tc.targets[0]
    ('gp:params', 'stability_margin')
    """

    section: ClassVar[str] = "training"
    order: ClassVar[int] = 20

    model_name: str = _f("default", "registry name: $ARTIFACTS_DIR/models/<model_name>/",
                         "name")
    dataset: str = _f("", "dataset to train on ('' = [dataset] name)", "name")
    targets: tuple[str, ...] = _f(tuple(REGRESSION_TARGETS), "regression targets (the "
                                  "stable label is always added; the first is "
                                  "stability_margin)", "names", min_length=1)
    estimator: str = _f("ensemble", f"the champion's estimator: {' | '.join(ESTIMATORS)}",
                        "name")
    inputs: str = _f("released", "the champion's inputs: params | hybrid | released", "name")
    compare: tuple[str, ...] = _f(("ensemble:params", "ensemble:hybrid", "ensemble:released"),
                                  "variants fitted and compared on the holdout (add "
                                  "'gp:params', 'gp:hybrid' for the Gaussian process: about "
                                  "200 s each on 2 cores)", "estimator:inputs")
    learning_curve: tuple[int, ...] = _f((500, 1000, 2000, 4000), "training sizes of the "
                                         "ensemble variants' learning curves", "rows")
    seed: int = _f(0, "seed of the fits", "-", ge=0, le=2**32 - 1)
    device: str = _f("auto", "torch device: 'auto' (CUDA when present), 'cpu', 'cuda', "
                     "'cuda:N'", "name")
    members: int = _f(5, "deep-ensemble members", "count", ge=1, le=MAX_MEMBERS)
    hidden: tuple[int, ...] = _f((128, 128, 128), "hidden layer widths", "units",
                                 min_length=1, max_length=MAX_LAYERS)
    epochs: int = _f(400, "maximum epochs", "count", ge=1, le=100_000)
    patience: int = _f(40, "early-stopping patience", "epochs", ge=1, le=100_000)
    batch_size: int = _f(128, "minibatch size", "rows", ge=1, le=1_000_000)
    lr: float = _f(2e-3, "Adam learning rate", "-", gt=0, le=1)
    weight_decay: float = _f(1e-5, "Adam weight decay", "-", ge=0, le=1)
    gp_max_points: int = _f(800, "GP: training points kept (a subset beyond)", "count",
                            ge=10, le=MAX_GP_POINTS)
    gp_max_iter: int = _f(60, "GP: hyperparameter optimiser iterations", "count", ge=1,
                          le=10_000)
    band_halfwidth: float = _f(0.1, "|margin| <= this is the band that decides designs", "-",
                               gt=0, le=1)
    spectrum: bool = _f(True, "also fit the 1/3-octave spectrum model", "bool")

    def variant(self) -> str:
        """The champion's variant.

        Returns
        -------
        str
            ``"<estimator>:<inputs>"``.
        """
        return f"{self.estimator}:{self.inputs}"

    @field_validator("model_name")
    @classmethod
    def _model_name(cls, v):
        safe_name(v, "[training] model_name")
        return v

    @field_validator("dataset")
    @classmethod
    def _dataset(cls, v):
        if v:
            safe_name(v, "[training] dataset")
        return v

    @field_validator("targets")
    @classmethod
    def _targets(cls, v):
        known = all_targets()
        bad = [t for t in v if t not in known]
        if bad:
            raise ValueError(f"{bad} are not targets of any valve type; choose from "
                             f"{list(REGRESSION_TARGETS)} (the poppet's) or another type's "
                             "(rom.valves: its `targets`)")
        dup = sorted({t for t in v if v.count(t) > 1})
        if dup:
            raise ValueError(f"{dup} listed twice")
        if v[0] != "stability_margin":
            raise ValueError("must start with 'stability_margin' (the stable label and the "
                             "search read it)")
        return v

    @field_validator("hidden")
    @classmethod
    def _hidden(cls, v):
        if any(w < 1 or w > MAX_WIDTH for w in v):
            raise ValueError(f"every width must be in [1, {MAX_WIDTH}]")
        return v

    @field_validator("learning_curve")
    @classmethod
    def _curve(cls, v):
        if any(n < 20 for n in v):
            raise ValueError("every size must be >= 20")
        return v

    @field_validator("device")
    @classmethod
    def _device(cls, v):
        if v not in ("auto", "cpu", "cuda") and not (v.startswith("cuda:")
                                                     and v[5:].isdigit()):
            raise ValueError("'auto', 'cpu', 'cuda' or 'cuda:N'")
        return v

    @model_validator(mode="after")
    def _variants(self):
        parse_variant(self.variant())
        for v in self.compare:
            parse_variant(v)
        return self


def metric_direction(key: str) -> int:
    """+1 when larger is better, -1 when smaller is better; a clear error otherwise.

    Parameters
    ----------
    key : str
        A holdout metric ``"<target>.<metric>"``: a poppet regression target, "stable" or
        "p_hard", and one of r2, accuracy, balanced_accuracy, rmse, mae, band_rmse, brier.

    Returns
    -------
    int
        +1 or -1.

    Raises
    ------
    ConfigError
        A key of another form, target or metric.

    Examples
    --------
    >>> from training.config import metric_direction
    >>> metric_direction("oaspl_proxy_db.r2"), metric_direction("stable.brier")
    (1, -1)
    """
    target, _, metric = str(key).partition(".")
    if metric in LARGER_BETTER | SMALLER_BETTER and (target in REGRESSION_TARGETS
                                                      or target in ("stable", "p_hard")):
        return 1 if metric in LARGER_BETTER else -1
    raise ConfigError(f"[nightly] metric {key!r} must be <target>.<metric> with target in "
                      f"{[*REGRESSION_TARGETS, 'stable', 'p_hard']} and metric in "
                      f"{sorted(LARGER_BETTER | SMALLER_BETTER)}")


class NightlyConfig(Section):
    """One retraining round (`poppet nightly`): grow the data where the champion is least
    sure, train a challenger, promote it only when no gate regresses.

    Parameters
    ----------
    n : int
        New designs per round, 1 to 1 000 000.
    pool : int
        Fresh LHS candidates scored by the champion, ``n`` to 10 000 000.
    boundary_fraction : float
        Share of the picks by closeness to the stability boundary (the rest by predictive
        spread), in [0, 1].
    seed : int
        Round k draws its pool with ``seed + k``, 0 to 2**32 - 1.
    main_metric : str
        Holdout metric ``"<target>.<metric>"`` that must not get worse.
    tolerances : dict of str to float
        Allowed regression (>= 0, in the metric's units) of each gated holdout metric.

    Raises
    ------
    ConfigError
        From ``NightlyConfig.parse``: a value of the wrong type or outside its range, a pool
        smaller than n, an unknown metric, a negative tolerance.

    Examples
    --------
    >>> from training.config import NightlyConfig
    >>> nc = NightlyConfig.parse({"n": 100})
    >>> nc.n, nc.pool, nc.main_metric
    (100, 20000, 'oaspl_proxy_db.rmse')
    """

    section: ClassVar[str] = "nightly"
    order: ClassVar[int] = 21

    n: int = _f(500, "new designs per round", "count", ge=1, le=1_000_000)
    pool: int = _f(20_000, "fresh LHS candidates scored by the champion", "count", ge=1,
                   le=10_000_000)
    boundary_fraction: float = _f(0.5, "share picked by closeness to the stability boundary "
                                  "(the rest by predictive spread)", "-", ge=0, le=1)
    seed: int = _f(7000, "round k draws its pool with seed + k", "-", ge=0, le=2**32 - 1)
    main_metric: str = _f("oaspl_proxy_db.rmse", "holdout metric that must not get worse",
                          "target.metric")
    tolerances: dict[str, float] = _f(
        {"stability_margin.r2": 0.002, "stability_margin.band_rmse": 0.002,
         "oaspl_proxy_db.r2": 0.005, "band_200_800_db.r2": 0.01, "freq_hz.r2": 0.005,
         "stable.accuracy": 0.005, "stable.brier": 0.002},
        "allowed regression of each gated holdout metric", "metric units")

    @model_validator(mode="after")
    def _checks(self):
        if self.pool < self.n:
            raise ValueError(f"pool = {self.pool} must be >= n = {self.n}")
        for key in [self.main_metric, *self.tolerances]:
            metric_direction(key)
        for key, tol in self.tolerances.items():
            if not (tol >= 0):
                raise ValueError(f"tolerance of {key} = {tol} must be >= 0")
        return self


def training_config(cfg) -> TrainingConfig:
    """[training] of a loaded config.

    Parameters
    ----------
    cfg : Config
        The loaded config (``rom.config.load_config``).

    Returns
    -------
    TrainingConfig
        Its [training] section.

    Examples
    --------
    >>> from rom.config import load_config
    >>> from training.config import training_config
    >>> training_config(load_config()).variant()
    'ensemble:released'
    """
    return cfg.training


def nightly_config(cfg, n: int | None = None) -> NightlyConfig:
    """[nightly] of a loaded config, with `n` (a --n) checked by the same schema.

    Parameters
    ----------
    cfg : Config
        The loaded config (``rom.config.load_config``).
    n : int, optional
        New designs per round instead of the config's.

    Returns
    -------
    NightlyConfig
        Its [nightly] section, with `n` if given.

    Raises
    ------
    ConfigError
        An `n` that the section refuses (below 1, above the pool).

    Examples
    --------
    >>> from rom.config import load_config
    >>> from training.config import nightly_config
    >>> nightly_config(load_config(), n=50).n
    50
    """
    return cfg.nightly if n is None else cfg.nightly.replace(n=n)


__all__ = ["LARGER_BETTER", "SMALLER_BETTER", "all_targets", "CHAMPION_INPUTS", "parse_variant",
           "TrainingConfig", "metric_direction", "NightlyConfig", "training_config",
           "nightly_config"]
