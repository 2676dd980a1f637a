"""`make train`'s spectrum model: fit it on the training split, measure both of its
sources (structured and direct) and the champion's direct band regression on the holdout, per
target and for self-excited and stable designs apart; the report section and its plots."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from rom.physics.bands import BAND_COLUMNS, NOMINAL_HZ
from rom.surrogate.estimator import Z90
from rom.surrogate.features import FeatureSpec
from rom.surrogate.spectrum import SOURCES, SpectrumModel
from rom.surrogate.spectrum_parts import LEVEL_TARGETS

log = logging.getLogger(__name__)
HEADLINE = ("band_200_800_db", "oaspl_proxy_db")
# the targets for band_200_800_db on the holdout: self-excited, stable [dB]
BAND_GATES_DB = {"self-excited": 2.5, "stable": 1.0}


def has_spectrum_columns(df: pd.DataFrame) -> bool:
    """Whether dataset rows hold what the spectrum model learns: every 1/3-octave band
    column, ``tone_freq_hz`` and ``ripple_line_db`` (older datasets lack them).

    Parameters
    ----------
    df : pandas.DataFrame
        Dataset rows.

    Returns
    -------
    bool
        True when all those columns are there.

    Examples
    --------
    >>> import pandas as pd
    >>> from training.spectrum_fit import has_spectrum_columns
    >>> has_spectrum_columns(pd.DataFrame({"flow_lpm": [7.0]}))
    False
    """
    return all(c in df.columns for c in (*BAND_COLUMNS, "tone_freq_hz", "ripple_line_db"))


def fit_spectrum(train: pd.DataFrame, space: dict, tc, progress=None) -> SpectrumModel | None:
    """The spectrum model on the training rows (limit_cycle inputs, the [training] ensemble
    settings); None, with a warning, when the rows are too few for one of its parts.

    Parameters
    ----------
    train : pandas.DataFrame
        The ok training rows, with the spectrum columns (``has_spectrum_columns``).
    space : dict
        The dataset's recorded [space] table (the features' scaling).
    tc : TrainingConfig
        The [training] section (the ensemble settings and seed).
    progress : bool, optional
        Show the ensembles' progress bars; None decides by whether stderr is a terminal.

    Returns
    -------
    SpectrumModel or None
        The fitted model, or None.

    Examples
    --------
    >>> from training.spectrum_fit import fit_spectrum
    >>> model = fit_spectrum(data.train, data.space, cfg.training)  # doctest: +SKIP
    """
    from training.estimators import make_estimator

    spec = FeatureSpec.from_space("limit_cycle", space)
    log.info("spectrum model: limit-cycle features of %d training designs", len(train))
    x = spec.transform(train)[0]
    try:
        model = SpectrumModel.fit(spec, x, train,
                                  lambda: make_estimator("ensemble", tc, progress),
                                  seed=tc.seed, log=log)
    except ValueError as exc:
        log.warning("no spectrum model: %s", exc)
        return None
    log.info("spectrum model: sources chosen on the selection split: %s",
             {t: model.choice[t] for t in HEADLINE})
    return model


def _rmse(a, b) -> float:
    ok = np.isfinite(a) & np.isfinite(b)
    return float(np.sqrt(np.mean((a[ok] - b[ok]) ** 2))) if ok.any() else float("nan")


def spectrum_metrics(model: SpectrumModel, holdout: pd.DataFrame,
                     champion_pred: pd.DataFrame) -> dict:
    """{"rows": per target and source: RMSE all / self-excited / stable, 90 % coverage;
    "per_band": RMSE of each band per source; "chosen": the model's choice}.

    The headline targets (``HEADLINE``) also get a row for the champion's direct
    regression, where `champion_pred` has them.

    Parameters
    ----------
    model : SpectrumModel
        The fitted spectrum model.
    holdout : pandas.DataFrame
        The ok holdout rows.
    champion_pred : pandas.DataFrame
        The champion's predictions on `holdout` (``<target>_mean``, ``<target>_std``).

    Returns
    -------
    dict
        ``rows`` (list of dict: target, source, chosen, RMSE, RMSE self-excited, RMSE stable,
        RMSE stable not hard-excited [dB], cov90), ``per_band`` (source -> RMSE per band
        [dB]), ``chosen``, ``n_self_excited``, ``n_stable``, ``n_hard_excited``.

    Examples
    --------
    >>> from training.spectrum_fit import spectrum_metrics
    >>> metrics = spectrum_metrics(model, data.holdout, pred)  # doctest: +SKIP
    """
    x, _, usable, _ = model.features.transform(holdout)
    res = model.predict_sources(x[usable], holdout["ripple_freq_hz"].to_numpy(float)[usable])
    h = holdout[usable]
    se = h["self_excited"].fillna(False).astype(bool).to_numpy()
    hard = (h["hard_excited"].fillna(False).astype(bool).to_numpy()
            if "hard_excited" in h.columns else np.zeros(len(h), bool))
    rows, per_band = [], {s: [] for s in SOURCES}
    for t in LEVEL_TARGETS:
        truth = h[t].to_numpy(float)
        sources = {s: res[s][t] for s in SOURCES}
        if t in HEADLINE and f"{t}_mean" in champion_pred.columns:
            mu = champion_pred[f"{t}_mean"].to_numpy(float)[usable]
            sd = champion_pred[f"{t}_std"].to_numpy(float)[usable]
            sources["champion (direct, released inputs)"] = (mu, sd, mu - Z90 * sd,
                                                             mu + Z90 * sd)
        for s, (mean, _, lo, hi) in sources.items():
            row = {"target": t, "source": s, "chosen": model.choice.get(t) == s,
                   "RMSE": _rmse(mean, truth), "RMSE self-excited": _rmse(mean[se], truth[se]),
                   "RMSE stable": _rmse(mean[~se], truth[~se]),
                   "RMSE stable not hard-excited": _rmse(mean[~se & ~hard],
                                                          truth[~se & ~hard]),
                   "cov90": float(np.mean((truth >= lo) & (truth <= hi)))}
            if t in BAND_COLUMNS and s in SOURCES:
                per_band[s].append(row["RMSE"])
            if t in HEADLINE:
                rows.append(row)
    return {"rows": rows, "per_band": per_band, "chosen": dict(model.choice),
            "n_self_excited": int(se.sum()), "n_stable": int((~se).sum()),
            "n_hard_excited": int((~se & hard).sum())}


def per_band_plot(metrics: dict, path: Path) -> Path:
    """RMSE of every 1/3-octave band on the holdout, structured against direct.

    Parameters
    ----------
    metrics : dict
        ``spectrum_metrics``'s result (its ``per_band``).
    path : path-like
        The PNG to write.

    Returns
    -------
    pathlib.Path
        `path`.

    Examples
    --------
    >>> from training.spectrum_fit import per_band_plot
    >>> per_band_plot(metrics, "spectrum_bands.png")  # doctest: +SKIP
    'spectrum_bands.png'
    """
    fig = Figure(figsize=(9, 4), layout="constrained")
    ax = fig.subplots()
    x = np.arange(len(NOMINAL_HZ))
    for k, s in enumerate(SOURCES):
        ax.bar(x + (k - 0.5) * 0.4, metrics["per_band"][s], width=0.4, label=s)
    ax.set_xticks(x, [f"{f:g}" for f in NOMINAL_HZ], rotation=60)
    ax.set(xlabel="1/3-octave band [Hz]", ylabel="holdout RMSE [dB]",
           title="Spectrum model: RMSE per band (25, 31.5 and 50 Hz hold no 20 Hz Welch bin)")
    ax.legend()
    fig.savefig(path, dpi=110)
    return path


def report_lines(metrics: dict, plot_name: str) -> list[str]:
    """The report's spectrum section: the holdout table, the band_200_800_db gates
    (``BAND_GATES_DB``) met or not per source, and the per-band plot.

    Parameters
    ----------
    metrics : dict
        ``spectrum_metrics``'s result.
    plot_name : str
        The per-band plot's file name in the report's plots/ folder.

    Returns
    -------
    list of str
        Markdown lines.

    Examples
    --------
    >>> from training.spectrum_fit import report_lines
    >>> rows = [{"target": "band_200_800_db", "source": s, "RMSE self-excited": 2.0,
    ...          "RMSE stable": 1.2} for s in ("structured", "direct")]
    >>> lines = report_lines({"rows": rows, "n_self_excited": 10, "n_stable": 30,
    ...                       "n_hard_excited": 2}, "spectrum_bands.png")
    >>> lines[0]
    '## Spectrum model (holdout)'
    >>> [line for line in lines if line.startswith("- ")][1]
    '- band_200_800_db structured, stable designs: RMSE 1.20 dB (target <= 1.0): NOT met'
    """
    from rom.console import markdown_table

    table = pd.DataFrame(metrics["rows"])
    gates = []
    for t in ("band_200_800_db",):
        for s in SOURCES:
            r = table[(table.target == t) & (table.source == s)].iloc[0]
            for part, gate in BAND_GATES_DB.items():
                v = r[f"RMSE {part}"]
                gates.append(f"- {t} {s}, {part} designs: RMSE {v:.2f} dB (target "
                             f"<= {gate}): {'met' if v <= gate else 'NOT met'}")
    return ["## Spectrum model (holdout)", "",
            f"{metrics['n_self_excited']} self-excited and {metrics['n_stable']} other holdout "
            "designs. `structured`: tones + broadband remainder composed into bands; `direct`: "
            "each level regressed; both on the limit_cycle inputs (the released runs extended "
            "to the self-excited side). `chosen` is the source `Workbench.predict(spectrum="
            "True)` answers with, picked on a selection split of the training rows. In this "
            "section `stable` means not self-excited from rest (the run from rest decays), not "
            "margin > 0 as elsewhere in the report.", "",
            markdown_table(table.round(3)), "", *gates, "",
            f"The {metrics['n_hard_excited']} hard-excited designs among the stable ones "
            "(linearly stable, a full-stroke orbit coexists) are a coin toss from rest: whether "
            "the run from rest is caught by the orbit decides their band level by 10-20 dB, "
            "and no input of the query knows it. `RMSE stable not hard-excited` leaves them "
            "out.", "",
            f"![per-band RMSE](plots/{plot_name})", ""]


__all__ = ["HEADLINE", "BAND_GATES_DB", "has_spectrum_columns", "fit_spectrum", "spectrum_metrics",
           "per_band_plot", "report_lines"]
