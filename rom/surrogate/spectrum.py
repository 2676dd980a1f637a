"""The spectrum model: the 1/3-octave spectrum of p3, the cockpit band and the
OASPL of a design, two ways, on the `limit_cycle` inputs (rom.surrogate.features):

- structured: two deep ensembles predict the parts (rom.surrogate.spectrum_parts): `tonal`
  (fit on self-excited designs) the limit cycle's fundamental, its three harmonic levels and
  the broadband remainder of each band; `quiet` (the others) the ripple line and the remainder.
  Samples of each (a member, then its Gaussian, with the calibrated spread) are composed into
  band levels with the band rule of the data; the two branches are mixed per sample with the
  classifier's P(self-excited). A tone that straddles a band edge (the cockpit band's 891 Hz)
  moves its power between bands instead of being smoothed over by a regression.
- direct: one ensemble regresses the 27 band levels, band_200_800_db and oaspl_proxy_db (and
  classifies self-excitation: the P(self-excited) of the structured mix).

Which of the two answers each target is chosen when fitting, on a selection split the
ensembles never saw (`choice`); the training report has both on the holdout."""

from __future__ import annotations

import json
import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np
import pandas as pd

from rom.errors import FitError, InvalidOptionError
from rom.physics.acoustics import BACKGROUND_DB
from rom.surrogate.ensemble import MLPEnsemble
from rom.surrogate.estimator import Z90
from rom.surrogate.features import FeatureSpec
from rom.surrogate.spectrum_parts import (
    LEVEL_TARGETS,
    QUIET_TARGETS,
    TONAL_TARGETS,
    compose_quiet,
    compose_tonal,
    level_targets,
    quiet_targets,
    tonal_targets,
)

SOURCES = ("structured", "direct")
PARTS = ("tonal", "quiet", "direct")
SELECT_FRACTION = 0.15
MIN_PART_ROWS = 8  # fewer self-excited (or quiet) training rows: no spectrum model


def f0_ref_log10_hz(features: FeatureSpec, x: np.ndarray) -> np.ndarray:
    """log10 [Hz] of the short limit-cycle run's fundamental (0 outside its band: the
    ensemble then learns the fundamental itself).

    Parameters
    ----------
    features : FeatureSpec
        The `limit_cycle` spec that made `x`.
    x : numpy.ndarray
        Feature rows, shape (n, k) in the order of ``features.names``.

    Returns
    -------
    numpy.ndarray
        Shape (n,): released_f0_log_khz + 3 where the run was made, else 0.

    Examples
    --------
    >>> import numpy as np
    >>> from rom.surrogate.features import FeatureSpec
    >>> from rom.surrogate.spectrum import f0_ref_log10_hz
    >>> spec = FeatureSpec("limit_cycle", ("flow_lpm",), {"flow_lpm": (2.0, 12.0)})
    >>> x = np.zeros((2, len(spec.names)))
    >>> x[0, spec.names.index("released_f0_log_khz")] = np.log10(0.5)  # a 500 Hz cycle
    >>> f0_ref_log10_hz(spec, x).round(3).tolist()
    [2.699, 0.0]
    """
    j = features.names.index("released_f0_log_khz")
    return np.where(x[:, j] != 0, x[:, j] + 3.0, 0.0)


def line_ref_db(features: FeatureSpec, x: np.ndarray) -> np.ndarray:
    """The ripple line of the linear forced response (the hybrid inputs' feature).

    Parameters
    ----------
    features : FeatureSpec
        A spec whose inputs hold ripple_level_rom_db (`hybrid` and above).
    x : numpy.ndarray
        Feature rows, shape (n, k) in the order of ``features.names``.

    Returns
    -------
    numpy.ndarray
        Shape (n,): the ripple_level_rom_db column [dB].

    Examples
    --------
    >>> import numpy as np
    >>> from rom.surrogate.features import FeatureSpec
    >>> from rom.surrogate.spectrum import line_ref_db
    >>> spec = FeatureSpec("hybrid", ("flow_lpm",), {"flow_lpm": (2.0, 12.0)})
    >>> x = np.zeros((1, len(spec.names)))
    >>> x[0, spec.names.index("ripple_level_rom_db")] = 62.0
    >>> line_ref_db(spec, x).tolist()
    [62.0]
    """
    return x[:, features.names.index("ripple_level_rom_db")]


@dataclass
class SpectrumModel:
    """The spectrum model of a version: the structured parts (`tonal`, `quiet`) and the direct
    band regression, and which of the two answers each target.

    Made by `fit` (training) or `load` (a version folder).

    Attributes
    ----------
    features : FeatureSpec
        The `limit_cycle` inputs it reads.
    tonal : MLPEnsemble
        The self-excited parts: fundamental, three harmonic levels, the remainder per band.
    quiet : MLPEnsemble
        The other designs' parts: the ripple line and the remainder per band.
    direct : MLPEnsemble
        The band levels, band_200_800_db and oaspl_proxy_db, with the P(self-excited)
        classifier.
    choice : dict of str to str
        target -> "structured" or "direct", chosen on the selection split.
    selection : dict
        target -> {source: RMSE [dB] on the selection split}.
    n_samples : int
        Draws per design of the structured branch.
    seed : int
        Seed of the selection split and of the draws.
    background_db : float
        The background level B [dB] summed into the broadband levels.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.surrogate.registry import load_champion
    >>> sur, _ = load_champion()  # doctest: +SKIP
    >>> sur.predict([Design(flow_lpm=7.0)], spectrum=True)  # doctest: +SKIP
    """
    features: FeatureSpec
    tonal: MLPEnsemble
    quiet: MLPEnsemble
    direct: MLPEnsemble
    choice: dict[str, str]  # target -> "structured" | "direct"
    # target -> {source: RMSE on selection}
    selection: dict[str, dict[str, float]] = field(default_factory=dict)
    n_samples: int = 64
    seed: int = 0
    background_db: float = BACKGROUND_DB

    # ---- fitting -------------------------------------------------------------------------
    @classmethod
    def fit(cls, features: FeatureSpec, x: np.ndarray, df: pd.DataFrame,
            new_ensemble: Callable[[], MLPEnsemble], seed: int = 0,
            log: logging.Logger | None = None) -> SpectrumModel:
        """Fit on featurized dataset rows (x = features.transform(df)[0], NaN rows skipped);
        `new_ensemble()` makes an unfitted MLPEnsemble. SELECT_FRACTION of the rows is held
        back to choose the source of each target.

        Parameters
        ----------
        features : FeatureSpec
            The `limit_cycle` spec of `x`.
        x : numpy.ndarray
            Feature rows of `df`, shape (n, k).
        df : pandas.DataFrame
            The dataset rows: self_excited, ripple_freq_hz, the LEVEL_TARGETS and the tone and
            ripple-line columns.
        new_ensemble : callable
            Returns an unfitted MLPEnsemble (called three times).
        seed : int
            Seed of the selection split and of the draws.
        log : logging.Logger, optional
            Where the progress is logged.

        Returns
        -------
        SpectrumModel
            The fitted model, its choice made.

        Raises
        ------
        FitError
            Fewer than MIN_PART_ROWS usable self-excited (or quiet) rows.
        """
        ok = np.isfinite(x).all(axis=1) & np.isfinite(df[list(LEVEL_TARGETS)].to_numpy(float)
                                                       ).all(axis=1)
        se = df["self_excited"].fillna(False).astype(bool).to_numpy()
        perm = np.random.default_rng(seed).permutation(len(df))
        select = np.zeros(len(df), bool)
        select[perm[:int(round(SELECT_FRACTION * len(df)))]] = True
        fit_rows = ok & ~select
        parts: dict[str, MLPEnsemble] = {}
        f0_ref, line_ref = f0_ref_log10_hz(features, x), line_ref_db(features, x)
        targets: Callable[[pd.DataFrame, np.ndarray], np.ndarray]  # each part's targets
        for name, rows, targets in (
                ("tonal", fit_rows & se, lambda d, r: tonal_targets(d, f0_ref[r])),
                ("quiet", fit_rows & ~se, lambda d, r: quiet_targets(d, line_ref[r]))):
            y = np.full((len(df), len(TONAL_TARGETS if name == "tonal" else QUIET_TARGETS)),
                        np.nan)
            if rows.any():
                y[rows] = targets(df[rows], rows)
            rows = rows & np.isfinite(y).all(axis=1)
            if rows.sum() < MIN_PART_ROWS:
                raise FitError(f"spectrum model: only {int(rows.sum())} {name} rows to fit")
            if log:
                log.info("spectrum model: fitting the %s parts on %d rows", name, rows.sum())
            est = new_ensemble()
            est.target_names = list(TONAL_TARGETS if name == "tonal" else QUIET_TARGETS)
            parts[name] = est.fit(x[rows], y[rows])
        if log:
            log.info("spectrum model: fitting the direct band levels on %d rows", fit_rows.sum())
        est = new_ensemble()
        est.target_names = list(LEVEL_TARGETS)
        parts["direct"] = est.fit(x[fit_rows], df.loc[fit_rows, list(LEVEL_TARGETS)]
                                  .to_numpy(float), se[fit_rows].astype(float))
        model = cls(features, parts["tonal"], parts["quiet"], parts["direct"], {}, seed=seed)
        sel = ok & select
        both = model.predict_sources(x[sel], df.loc[sel, "ripple_freq_hz"].to_numpy(float))
        for t in LEVEL_TARGETS:
            truth = df.loc[sel, t].to_numpy(float)
            rmse = {s: float(np.sqrt(np.mean((both[s][t][0] - truth) ** 2))) for s in SOURCES}
            model.selection[t] = rmse
            model.choice[t] = min(rmse, key=cast("Callable[[str], float]", rmse.get))
        return model

    # ---- prediction ----------------------------------------------------------------------
    def predict_sources(self, x: np.ndarray, ripple_hz: float | np.ndarray,
                        chunk: int = 4096) -> dict[str, Any]:
        """{source: {target: (mean, std, p05, p95)}} and "p_self_excited", "tone_freq_hz"
        on usable feature rows x (n, k) at ripple frequencies (n,).

        Parameters
        ----------
        x : numpy.ndarray
            Finite feature rows, shape (n, k).
        ripple_hz : float or numpy.ndarray
            The pump ripple frequency [Hz] of each row.
        chunk : int
            Rows per batch of draws.

        Returns
        -------
        dict
            "structured" and "direct", each {target: (mean, std, p05, p95)} in dB (the
            structured mean is the median of the draws); "p_self_excited" (n,) and
            "tone_freq_hz" (n,) [Hz], NaN where P(self-excited) < 0.5.
        """
        n = len(x)
        ripple_hz = np.broadcast_to(np.asarray(ripple_hz, float), (n,))
        out: dict[str, Any] = {
            s: {t: tuple(np.full(n, np.nan) for _ in range(4)) for t in LEVEL_TARGETS}
            for s in SOURCES}
        p_se = np.full(n, np.nan)
        f0 = np.full(n, np.nan)
        rng = np.random.default_rng(self.seed)
        for s in range(0, n, chunk):
            sl = slice(s, min(s + chunk, n))
            xs = x[sl]
            mu, sd = self.direct.predict(xs, return_std=True)
            for j, t in enumerate(LEVEL_TARGETS):
                for k, v in enumerate((mu[:, j], sd[:, j], mu[:, j] - Z90 * sd[:, j],
                                       mu[:, j] + Z90 * sd[:, j])):
                    out["direct"][t][k][sl] = v
            p = self.direct.predict_proba(xs)
            p_se[sl] = p
            yt = self.tonal.sample(xs, self.n_samples, rng)
            yq = self.quiet.sample(xs, self.n_samples, rng)
            ref = f0_ref_log10_hz(self.features, xs)
            f0[sl] = 10 ** (np.median(yt[..., 0], axis=0) + ref)
            tonal = level_targets(compose_tonal(yt, ref[None]), self.background_db)
            quiet = level_targets(
                compose_quiet(yq, ripple_hz[sl], line_ref_db(self.features, xs)[None]),
                self.background_db)
            pick = rng.random((self.n_samples, len(xs))) < p
            for t in LEVEL_TARGETS:
                draws = np.where(pick, tonal[t], quiet[t])
                q05, q50, q95 = np.quantile(draws, (0.05, 0.5, 0.95), axis=0)
                for k, v in enumerate((q50, draws.std(0), q05, q95)):
                    out["structured"][t][k][sl] = v
        out["p_self_excited"] = p_se
        out["tone_freq_hz"] = np.where(p_se >= 0.5, f0, np.nan)  # none for a quiet valve
        return out

    def predict_columns(self, cols: dict[str, np.ndarray], source: str = "chosen",
                        shared: tuple[dict[str, np.ndarray], np.ndarray] | None = None
                        ) -> dict[str, np.ndarray]:
        """<target>_mean/_std/_p05/_p95 of every LEVEL_TARGETS column (from the chosen
        source, or `source` for all), p_self_excited and tone_freq_hz_mean (the limit cycle's
        fundamental where P(self-excited) >= 0.5, else NaN) for design columns; NaN where not
        usable.

        Parameters
        ----------
        cols : dict of str to numpy.ndarray
            Design columns (`FeatureSpec.query_columns`).
        source : {"chosen", "structured", "direct"}
            Which source answers; "chosen" takes each target's `choice`.
        shared : tuple, optional
            `FeatureSpec.physics_inputs` of the same designs.

        Returns
        -------
        dict of str to numpy.ndarray
            The columns, one value per design.

        Raises
        ------
        InvalidOptionError
            `source` is not one of the choices.
        """
        if source not in ("chosen", *SOURCES):
            raise InvalidOptionError(f"source={source!r} must be 'chosen' or one of {SOURCES}")
        x, _, usable, _ = self.features.transform(cols, shared)
        n = len(x)
        res = self.predict_sources(x[usable], np.asarray(cols["ripple_freq_hz"], float)[usable])
        out: dict[str, np.ndarray] = {}
        k: int | str  # a column of the result below, then a key of it
        for t in LEVEL_TARGETS:
            src = self.choice.get(t, "structured") if source == "chosen" else source
            for k, suffix in enumerate(("mean", "std", "p05", "p95")):
                v = np.full(n, np.nan)
                v[usable] = res[src][t][k]
                out[f"{t}_{suffix}"] = v
        for k, name in (("p_self_excited", "p_self_excited"),
                        ("tone_freq_hz", "tone_freq_hz_mean")):
            v = np.full(n, np.nan)
            v[usable] = res[k]
            out[name] = v
        return out

    # ---- files ---------------------------------------------------------------------------
    def save(self, folder: Path) -> list[str]:
        """spectrum_<part>.pt (tensors only) and spectrum.json in the version folder.

        Parameters
        ----------
        folder : pathlib.Path
            The version folder (must exist).

        Returns
        -------
        list of str
            The file names written.
        """
        import torch

        folder = Path(folder)
        files: list[str]
        hyper: dict[str, Any]
        files, hyper = [], {}
        for part in PARTS:
            est = getattr(self, part)
            torch.save(est.state_dict(), folder / f"spectrum_{part}.pt")
            hyper[part] = est.hyperparameters()
            files.append(f"spectrum_{part}.pt")
        meta = {"features": self.features.to_dict(), "choice": self.choice,
                "selection": self.selection, "n_samples": self.n_samples, "seed": self.seed,
                "background_db": self.background_db, "hyperparameters": hyper}
        from rom.artifacts import write_json_atomic

        write_json_atomic(folder / "spectrum.json", meta)  # as the registry's other files
        return [*files, "spectrum.json"]

    @classmethod
    def load(cls, folder: Path, device: str = "auto") -> SpectrumModel:
        """Read a spectrum model that `save` wrote.

        Parameters
        ----------
        folder : pathlib.Path
            The version folder.
        device : str
            Where the ensembles run: "auto", "cpu" or "cuda".

        Returns
        -------
        SpectrumModel
            The model.

        Raises
        ------
        RegistryError
            An ensemble's sizes out of range or not those of its tensors (other failures, a
            missing or invalid file, are not WorkbenchErrors here: `Surrogate.load` turns them
            into a RegistryError).
        """
        import torch

        folder = Path(folder)
        meta = json.loads((folder / "spectrum.json").read_text())
        parts = {p: MLPEnsemble.from_state(
            meta["hyperparameters"][p],
            torch.load(folder / f"spectrum_{p}.pt", map_location="cpu", weights_only=True),
            device=device) for p in PARTS}
        return cls(FeatureSpec.from_dict(meta["features"]), parts["tonal"], parts["quiet"],
                   parts["direct"], meta["choice"], meta.get("selection", {}),
                   meta["n_samples"], meta["seed"], meta["background_db"])


__all__ = ["SOURCES", "PARTS", "SELECT_FRACTION", "MIN_PART_ROWS", "f0_ref_log10_hz",
           "line_ref_db", "SpectrumModel"]
