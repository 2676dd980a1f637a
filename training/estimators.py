"""The estimators training fits, built from the [training] settings (their classes live in
rom.surrogate, where queries load them)."""

from __future__ import annotations

from training.config import TrainingConfig

# [training] settings -> constructor arguments, per estimator kind (rom.surrogate.estimator)
ESTIMATOR_ARGS = {
    "ensemble": lambda tc, progress: dict(
        n_members=tc.members, hidden=tuple(tc.hidden), epochs=tc.epochs,
        batch_size=tc.batch_size, lr=tc.lr, weight_decay=tc.weight_decay,
        patience=tc.patience, seed=tc.seed, device=tc.device, progress=progress),
    "gp": lambda tc, progress: dict(max_points=tc.gp_max_points, max_iter=tc.gp_max_iter,
                                    seed=tc.seed),
}


def make_estimator(estimator: str, tc: TrainingConfig, progress: bool | None = None):
    """An unfitted estimator of kind `estimator` ("ensemble" | "gp") with tc's settings.

    Parameters
    ----------
    estimator : {"ensemble", "gp"}
        The kind: the deep ensemble or the Gaussian process (``rom.surrogate``).
    tc : TrainingConfig
        The [training] section (members, hidden, epochs, ... or gp_max_points, gp_max_iter,
        and seed).
    progress : bool, optional
        Show the ensemble's progress bar; None decides by whether stderr is a terminal.

    Returns
    -------
    Estimator
        An unfitted ``MLPEnsemble`` or ``GPSurrogate``.

    Raises
    ------
    WorkbenchError
        An unknown kind.

    Examples
    --------
    >>> from training.config import TrainingConfig
    >>> from training.estimators import make_estimator
    >>> type(make_estimator("gp", TrainingConfig.parse({}))).__name__  # doctest: +SKIP
    'GPSurrogate'
    >>> make_estimator("forest", TrainingConfig.parse({}))
    Traceback (most recent call last):
    ...
    rom.errors.WorkbenchError: estimator 'forest' is not one of ['ensemble', 'gp']
    """
    from rom.surrogate.estimator import estimator_class

    return estimator_class(estimator)(**ESTIMATOR_ARGS[estimator](tc, progress))


__all__ = ["ESTIMATOR_ARGS", "make_estimator"]
