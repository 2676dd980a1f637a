"""Active learning: choose the designs to simulate next where the surrogate is least sure.

Half the picks by predictive spread (std of every target over its holdout-free scale), half by
closeness to the stability boundary, |margin mean| / margin std small (the designs whose stable
verdict is in doubt; where the margin is exact, std 0, simply the smallest |margin|); a design
picked by both rules counts once."""

from __future__ import annotations

import numpy as np
import pandas as pd

from rom.surrogate.model import Surrogate


def acquisition_scores(sur: Surrogate, pool: pd.DataFrame) -> pd.DataFrame:
    """The two scores of every candidate design, from the surrogate's predictions.

    Parameters
    ----------
    sur : Surrogate
        The champion (its predictive std per target).
    pool : pandas.DataFrame
        Candidate designs (design columns).

    Returns
    -------
    pandas.DataFrame
        One row per candidate, on a fresh index: ``spread`` (sum over the targets of the
        std over its median across the pool; -inf where not finite), ``boundary_z``
        (|margin mean| / margin std; +inf where not finite) and ``usable`` (both finite).

    Examples
    --------
    >>> from rom.surrogate.registry import load_champion
    >>> from training.acquisition import acquisition_scores
    >>> sur, _ = load_champion("default")  # doctest: +SKIP
    >>> scores = acquisition_scores(sur, pool)  # doctest: +SKIP
    >>> list(scores.columns)  # doctest: +SKIP
    ['spread', 'boundary_z', 'usable']
    """
    pred = sur.predict(pool, warn=False, with_design=False)
    spread = np.zeros(len(pool))
    for t in sur.targets:
        sd = pred[f"{t}_std"].to_numpy(float)
        scale = np.nanmedian(sd)
        spread += sd / (scale if scale > 0 else 1.0)
    mu = pred["stability_margin_mean"].to_numpy(float)
    sd = pred["stability_margin_std"].to_numpy(float)
    boundary = np.abs(mu) / np.maximum(sd, 1e-12)
    ok = np.isfinite(spread) & np.isfinite(boundary)
    return pd.DataFrame({"spread": np.where(ok, spread, -np.inf),
                         "boundary_z": np.where(ok, boundary, np.inf), "usable": ok})


def select_designs(sur: Surrogate, pool: pd.DataFrame, n: int,
                   boundary_fraction: float = 0.5) -> pd.DataFrame:
    """n rows of `pool` (its order kept in the result's index), chosen by the two rules.

    Parameters
    ----------
    sur : Surrogate
        The champion.
    pool : pandas.DataFrame
        Candidate designs.
    n : int
        Designs to pick; the whole pool when n >= its size.
    boundary_fraction : float
        Share of the picks by the smallest ``boundary_z``, in [0, 1]; the rest by the
        largest ``spread``.

    Returns
    -------
    pandas.DataFrame
        The chosen rows of `pool`, in pool order, its index kept.

    Examples
    --------
    >>> from rom.surrogate.registry import load_champion
    >>> from training.acquisition import select_designs
    >>> sur, _ = load_champion("default")  # doctest: +SKIP
    >>> picks = select_designs(sur, pool, 500)  # doctest: +SKIP
    >>> len(picks)  # doctest: +SKIP
    500
    """
    if n >= len(pool):
        return pool
    s = acquisition_scores(sur, pool)
    n_b = int(round(boundary_fraction * n))
    by_boundary = list(np.argsort(s["boundary_z"].to_numpy(), kind="stable"))
    by_spread = list(np.argsort(-s["spread"].to_numpy(), kind="stable"))
    chosen: list[int] = []
    seen: set[int] = set()
    for order, quota in ((by_boundary, n_b), (by_spread, n)):
        for i in order:
            if len(chosen) >= quota:
                break
            if i not in seen:
                chosen.append(int(i))
                seen.add(int(i))
    return pool.iloc[sorted(chosen)]


__all__ = ["acquisition_scores", "select_designs"]
