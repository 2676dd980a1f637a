"""`make train`: fit the surrogate variants on the training split, evaluate them on the holdout
(never trained on), learning curves, register the configured champion variant, promote it when
there is no champion yet."""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np
import pandas as pd

from data_gen.store import DatasetError
from rom.artifacts import write_json_atomic
from rom.config.loader import Config
from rom.surrogate.features import FeatureSpec
from rom.surrogate.model import CLASS_TARGET, Surrogate
from rom.surrogate.registry import read_champion, version_dir
from training.config import TrainingConfig, parse_variant, training_config
from training.data import TrainData, load_training_data
from training.estimators import make_estimator
from training.registry import promote, register
from training.scoring import flat_row, surrogate_metrics
from training.spectrum_fit import (
    fit_spectrum,
    has_spectrum_columns,
    per_band_plot,
    report_lines,
    spectrum_metrics,
)

log = logging.getLogger(__name__)

# The acceptance gates (holdout): minimum values, maximum values, coverage window.
GATES_MIN = {"stable acc": 0.97, "stability_margin R2": 0.95, "oaspl_proxy_db R2": 0.95}
GATES_MAX = {"margin RMSE |m|<0.1": 0.03, "oaspl_worst_db RMSE near stable": 3.0}
COVERAGE_WINDOW = (0.85, 0.95)
# A screening student (Workbench.predict(fidelity="screen")): the champion's estimator on the
# `hybrid` inputs (no nonlinear runs), attached when its holdout figures reach these.
# Its margin gates hold by construction (hybrid inputs hold the exact margin); a gate whose
# target is not trained is skipped.
STUDENT_GATES = {"stability_margin R2": 0.99, "stable acc": 0.98, "oaspl_proxy_db R2": 0.95}


def fit_surrogate(variant: str, df: pd.DataFrame, space: dict, tc: TrainingConfig,
                  progress: bool | None = None, valve: str = "poppet") -> Surrogate:
    """Fit one variant ("<estimator>:<inputs>") on dataset rows `df` of valve type `valve`.

    Rows whose features or targets are not finite are left out; the classifier learns
    ``hard_excited`` where the rows have it.

    Parameters
    ----------
    variant : str
        ``"<estimator>:<inputs>"`` (``training.config.parse_variant``).
    df : pandas.DataFrame
        The ok dataset rows.
    space : dict
        The dataset's recorded [space] table (the features' scaling).
    tc : TrainingConfig
        The [training] section (targets, estimator settings, seed).
    progress : bool, optional
        Show the ensemble's progress bar; None decides by whether stderr is a terminal.
    valve : str
        The valve type of the rows (``rom.valves``).

    Returns
    -------
    Surrogate
        The fitted surrogate.

    Raises
    ------
    ConfigError
        An unknown variant.
    DatasetError
        Fewer than 10 usable rows.

    Examples
    --------
    >>> from training.train import fit_surrogate
    >>> sur = fit_surrogate("gp:params", data.train, data.space, cfg.training)  # doctest: +SKIP
    """
    estimator, inputs = parse_variant(variant)
    spec = FeatureSpec.from_space(inputs, space, valve)
    x, _, usable, _ = spec.transform(df)
    targets = tuple(tc.targets)
    y = df[list(targets)].to_numpy(float)
    usable &= np.isfinite(y).all(axis=1)
    if usable.sum() < 10:
        raise DatasetError(f"only {int(usable.sum())} usable rows to fit {variant}")
    # the classifier learns hard excitation (p_stable comes from the margin's distribution)
    labels = (df[CLASS_TARGET].fillna(False).astype(bool).to_numpy(float)
              if CLASS_TARGET in df.columns else None)
    est = make_estimator(estimator, tc, progress)
    est.feature_names, est.target_names = list(spec.names), list(targets)  # for the logs
    est.fit(x[usable], y[usable], None if labels is None else labels[usable])
    return Surrogate(spec, est, estimator, targets)


def evaluate_surrogate(sur: Surrogate, df: pd.DataFrame, tc: TrainingConfig):
    """A surrogate's metrics on dataset rows (the holdout), and its predictions.

    Parameters
    ----------
    sur : Surrogate
        The fitted surrogate.
    df : pandas.DataFrame
        The ok dataset rows to score on.
    tc : TrainingConfig
        The [training] section (its band_halfwidth).

    Returns
    -------
    tuple of (dict, pandas.DataFrame)
        ``training.scoring.surrogate_metrics``'s result, and ``Surrogate.predict``'s frame.

    Examples
    --------
    >>> from training.train import evaluate_surrogate
    >>> metrics, pred = evaluate_surrogate(sur, data.holdout, cfg.training)  # doctest: +SKIP
    """
    pred = sur.predict(df, warn=False, with_design=False)
    return surrogate_metrics(pred, df, sur.targets, tc.band_halfwidth), pred


def gate_report(row: dict, targets) -> list[str]:
    """Lines saying which acceptance gates a comparison row meets.

    The gates are ``GATES_MIN``, ``GATES_MAX`` (those the row has) and ``COVERAGE_WINDOW``
    for each target's cov90.

    Parameters
    ----------
    row : dict
        A comparison row (``training.scoring.flat_row``).
    targets : sequence of str
        The regression targets; the row must have each one's "cov90".

    Returns
    -------
    list of str
        One line per gate: the value, the gate, "met" or "NOT met".

    Examples
    --------
    >>> from training.train import gate_report
    >>> row = {"stable acc": 0.98, "stability_margin R2": 0.93, "stability_margin cov90": 0.9}
    >>> for line in gate_report(row, ["stability_margin"]):
    ...     print(line)
    stable acc = 0.9800 (gate >= 0.97): met
    stability_margin R2 = 0.9300 (gate >= 0.95): NOT met
    stability_margin 90 % coverage = 0.900 (gate 0.85..0.95): met
    """
    lines = []
    exact = not np.isfinite(row.get("stability_margin cov90", 0.0))  # the exact margin
    for k, g, sign in [*((k, g, ">=") for k, g in GATES_MIN.items()),
                       *((k, g, "<=") for k, g in GATES_MAX.items())]:
        if k in row:
            ok = row[k] >= g if sign == ">=" else row[k] <= g
            note = (" (the exact margin: by construction)" if exact and k in
                    ("stable acc", "stability_margin R2", "margin RMSE |m|<0.1") else "")
            lines.append(f"{k} = {row[k]:.4f} (gate {sign} {g}): "
                         f"{'met' if ok else 'NOT met'}{note}")
    lo, hi = COVERAGE_WINDOW
    for t in targets:
        c = row[f"{t} cov90"]
        if not np.isfinite(c):
            lines.append(f"{t}: the exact ROM value (std 0), no interval to cover")
            continue
        lines.append(f"{t} 90 % coverage = {c:.3f} (gate {lo}..{hi}): "
                     f"{'met' if lo <= c <= hi else 'NOT met'}")
    return lines


def n_to_meet(curve: list[dict], metric: str, gate: float, larger_better: bool = True):
    """Power-law extrapolation of the learning curve: the N at which `metric` meets `gate`
    (error = 1 - R2 or 1 - acc, or the RMSE itself, taken as a * N^-b). None if not falling.

    Parameters
    ----------
    curve : list of dict
        The learning curve: ``n_train`` and the metric per point.
    metric : str
        The metric's column (e.g. "stability_margin R2").
    gate : float
        The value to reach.
    larger_better : bool
        True for R2 and accuracy (the error is 1 - value), False for an RMSE.

    Returns
    -------
    int or None
        The first measured N that meets the gate, else the extrapolated N; None with fewer
        than two finite points, a curve that does not fall, or N beyond 1e12.

    Examples
    --------
    >>> from training.train import n_to_meet
    >>> curve = [{"n_train": 500, "stability_margin R2": 0.90},
    ...          {"n_train": 1000, "stability_margin R2": 0.93},
    ...          {"n_train": 2000, "stability_margin R2": 0.96}]
    >>> n_to_meet(curve, "stability_margin R2", 0.95)
    2000
    >>> n_to_meet(curve, "stability_margin R2", 0.99) > 2000
    True
    """
    pts = [(r["n_train"], r[metric]) for r in curve if np.isfinite(r.get(metric, np.nan))]
    if len(pts) < 2:
        return None
    n = np.array([p[0] for p in pts], float)
    v = np.array([p[1] for p in pts], float)
    err, target = (1 - v, 1 - gate) if larger_better else (v, gate)
    if (err <= target).any():
        return int(n[np.argmax(err <= target)])
    if (err <= 0).any():
        return None
    b, a = np.polyfit(np.log(n), np.log(err), 1)
    if b >= 0:
        return None
    log_n = (np.log(target) - a) / b
    return int(np.exp(log_n)) if np.isfinite(log_n) and log_n < np.log(1e12) else None


def train(cfg: Config, root: Path | None = None, progress: bool | None = None,
          promote_if_first: bool = True) -> dict:
    """Fit, evaluate, register; returns a summary (version, promoted, comparison rows).

    Every [training] compare variant and the champion's are fitted on the training split and
    scored on the holdout; the ensemble variants' learning curves, the champion's screening
    student and spectrum model follow; the champion variant is registered with its report.

    Parameters
    ----------
    cfg : Config
        The loaded config ([training], [dataset]).
    root : path-like, optional
        The folder that holds ``datasets/`` and ``models/``; None is ``$ARTIFACTS_DIR``.
    progress : bool, optional
        Show progress bars; None decides by whether stderr is a terminal.
    promote_if_first : bool
        Promote the new version when the model has no champion yet.

    Returns
    -------
    dict
        version, promoted, variant, comparison (one ``flat_row`` per variant, with fit_s),
        metrics (the champion variant's holdout metrics), dataset, model_name, folder.

    Raises
    ------
    DatasetError
        No such dataset, a damaged one, too few usable rows.
    ConfigError
        A target that the dataset's valve type does not offer.
    LockedError
        Another writer holds the registry.

    Examples
    --------
    >>> from rom.config import load_config
    >>> from training.train import train
    >>> summary = train(load_config())  # doctest: +SKIP
    >>> summary["variant"]  # doctest: +SKIP
    'ensemble:released'
    """
    tc = training_config(cfg)
    if tc.device != "auto" and tc.device != "cpu":  # before the data: a missing GPU fails now
        from rom.surrogate.ensemble import pick_device

        pick_device(tc.device)
    data = load_training_data(cfg, tc, root)
    champion_variant = tc.variant()
    variants = list(dict.fromkeys([*tc.compare, champion_variant]))
    log.info("training on %s: %d train / %d holdout rows (excluded %s); variants %s",
             data.dataset, len(data.train), len(data.holdout), data.excluded, variants)
    comparison, fitted, preds, timings = [], {}, {}, {}
    for k, v in enumerate(variants, 1):
        log.info("variant %d/%d: fitting %s on %d rows", k, len(variants), v, len(data.train))
        t0 = time.perf_counter()
        sur = fit_surrogate(v, data.train, data.space, tc, progress, data.valve)
        timings[v] = time.perf_counter() - t0
        metrics, pred = evaluate_surrogate(sur, data.holdout, tc)
        fitted[v], preds[v] = (sur, metrics), pred
        comparison.append({**flat_row(v, metrics, tc.targets), "fit_s": round(timings[v], 1)})
        second = tc.targets[1] if len(tc.targets) > 1 else tc.targets[0]
        log.info("%s: fitted in %.1f s; margin R2 %.4f, %s R2 %.4f, stable acc %.4f", v,
                 timings[v], metrics["stability_margin"]["r2"], second,
                 metrics.get(second, {}).get("r2", np.nan), metrics["stable"]["accuracy"])
    curves = learning_curves(data, tc, fitted, progress)
    sur, metrics = fitted[champion_variant]
    student = attach_student(sur, champion_variant, fitted, comparison)
    spectrum = None
    if tc.spectrum and has_spectrum_columns(data.train):
        sur.spectrum = fit_spectrum(data.train, data.space, tc, progress)
        if sur.spectrum is not None:
            spectrum = spectrum_metrics(sur.spectrum, data.holdout, preds[champion_variant])
    elif tc.spectrum:
        log.warning("dataset %s has no 1/3-octave columns (generated before them): no "
                    "spectrum model; regenerate it for one", data.dataset)

    def write_extra(folder: Path):
        write_report(folder, tc, data, comparison, curves, champion_variant,
                     preds[champion_variant], spectrum, student)

    manifest = {"valve": data.valve,  # the valve type it learned (rom.valves)
                "dataset": {"name": data.dataset, "hash": data.dataset_hash,
                            "train_rows": len(data.train), "holdout_rows": len(data.holdout),
                            "excluded": data.excluded},
                "config": cfg.to_dict(), "seeds": {"training": tc.seed},
                "variant": champion_variant, "metrics": metrics,
                "comparison": comparison, "learning_curves": curves, "spectrum": spectrum,
                "student": student}
    vid = register(tc.model_name, sur, manifest, write_extra, root)
    promoted = False
    if promote_if_first and read_champion(tc.model_name, root) is None:
        promote(tc.model_name, vid, "first model: no champion yet", root,
                metrics_holdout=_headline(metrics))
        promoted = True
    return {"version": vid, "promoted": promoted, "variant": champion_variant,
            "comparison": comparison, "metrics": metrics, "dataset": data.dataset,
            "model_name": tc.model_name, "folder": version_dir(tc.model_name, vid, root)}


def student_variant(champion_variant: str) -> str | None:
    """The screening student's variant of a champion: its estimator on `hybrid` inputs, for
    released inputs (the only champion inputs that run the nonlinear model); None otherwise.

    Parameters
    ----------
    champion_variant : str
        The champion's ``"<estimator>:<inputs>"``.

    Returns
    -------
    str or None
        ``"<estimator>:hybrid"``, or None for params and hybrid inputs.

    Raises
    ------
    ConfigError
        A variant that ``parse_variant`` refuses.

    Examples
    --------
    >>> from training.train import student_variant
    >>> student_variant("ensemble:released"), student_variant("gp:params")
    ('ensemble:hybrid', None)
    """
    estimator, inputs = parse_variant(champion_variant)
    return None if inputs in ("params", "hybrid") else f"{estimator}:hybrid"


def attach_student(sur: Surrogate, champion_variant: str, fitted: dict,
                   comparison: list[dict]) -> dict | None:
    """Give a champion whose inputs run the nonlinear model (released inputs) its
    screening student: the same estimator on `hybrid` inputs, fitted in the comparison, if its
    holdout figures pass STUDENT_GATES. Returns what the manifest records (None: none).

    Parameters
    ----------
    sur : Surrogate
        The champion; its ``student`` is set when the student passes.
    champion_variant : str
        The champion's variant.
    fitted : dict
        Variant -> (Surrogate, holdout metrics) of the variants fitted.
    comparison : list of dict
        Their comparison rows (``flat_row``).

    Returns
    -------
    dict or None
        The student's variant and its holdout figures of the gates (and its
        "oaspl_worst_db RMSE near stable"), or None.

    Examples
    --------
    >>> from training.train import attach_student
    >>> attach_student(sur, "ensemble:released", fitted, comparison)  # doctest: +SKIP
    {'variant': 'ensemble:hybrid', ...}
    """
    name = student_variant(champion_variant)
    if name is None or name not in fitted:
        return None
    row = next(r for r in comparison if r["variant"] == name)
    short = [f"{k} {row[k]:.4g} < {g}" for k, g in STUDENT_GATES.items()
             if k in row and not row[k] >= g]
    if short:
        log.warning("no screening student: %s misses its gates (%s)", name, "; ".join(short))
        return None
    sur.student = fitted[name][0]
    log.info("screening student %s attached (holdout: %s)", name,
             ", ".join(f"{k} {row[k]:.4g}" for k in STUDENT_GATES if k in row))
    return {"variant": name, **{k: row.get(k) for k in (*STUDENT_GATES,
                                                          "oaspl_worst_db RMSE near stable")}}


def fit_student(sur: Surrogate, champion_variant: str, train_df: pd.DataFrame,
                holdout: pd.DataFrame, space: dict, tc: TrainingConfig, progress) -> dict | None:
    """attach_student for a surrogate fitted alone (the nightly challenger): fit the hybrid
    variant on the same rows, score it on the holdout, gate and attach it.

    Parameters
    ----------
    sur : Surrogate
        The surrogate that gets the student.
    champion_variant : str
        Its variant.
    train_df, holdout : pandas.DataFrame
        The ok training and holdout rows.
    space : dict
        The dataset's recorded [space] table.
    tc : TrainingConfig
        The [training] section.
    progress : bool or None
        Show progress bars; None decides by whether stderr is a terminal.

    Returns
    -------
    dict or None
        ``attach_student``'s result; None also when the variant has no student.

    Examples
    --------
    >>> from training.train import fit_student
    >>> fit_student(sur, "ensemble:released", train_df, holdout, space, tc, None)  # doctest: +SKIP
    """
    name = student_variant(champion_variant)
    if name is None:
        return None
    student = fit_surrogate(name, train_df, space, tc, progress)
    metrics, _ = evaluate_surrogate(student, holdout, tc)
    return attach_student(sur, champion_variant, {name: (student, metrics)},
                          [flat_row(name, metrics, tc.targets)])


def _headline(m: dict) -> dict:
    return {"stability_margin_r2": m["stability_margin"]["r2"],
            "margin_band_rmse": m["stability_margin"]["band_rmse"],
            "stable_accuracy": m["stable"]["accuracy"]}


def learning_curves(data: TrainData, tc: TrainingConfig, fitted: dict, progress) -> dict:
    """Holdout metrics of the ensemble variants at increasing training sizes (first N rows of
    the Latin hypercube order); the full-size point reuses the fitted model.

    Parameters
    ----------
    data : TrainData
        The training and holdout rows.
    tc : TrainingConfig
        The [training] section (its learning_curve sizes, capped at the training rows).
    fitted : dict
        Variant -> (Surrogate, holdout metrics) of the variants fitted on all rows.
    progress : bool or None
        Show progress bars; None decides by whether stderr is a terminal.

    Returns
    -------
    dict
        Ensemble variant -> list of ``flat_row`` rows, each with ``n_train``.

    Examples
    --------
    >>> from training.train import learning_curves
    >>> curves = learning_curves(data, cfg.training, fitted, None)  # doctest: +SKIP
    """
    curves = {}
    ensembles = [c for c in fitted if c.startswith("ensemble:")]
    sizes = sorted({min(int(k), len(data.train)) for k in tc.learning_curve})
    todo = [(v, n) for v in ensembles for n in sizes if n < len(data.train)]
    step = 0
    for v in ensembles:
        rows = []
        for n in sizes:
            if n == len(data.train):
                metrics = fitted[v][1]
            else:
                step += 1
                log.info("learning curve %d/%d: %s on the first %d rows", step, len(todo), v, n)
                sur = fit_surrogate(v, data.train.iloc[:n], data.space, tc, progress, data.valve)
                metrics, _ = evaluate_surrogate(sur, data.holdout, tc)
            rows.append({"n_train": n, **flat_row(v, metrics, tc.targets)})
        curves[v] = rows
    return curves


def write_report(folder: Path, tc: TrainingConfig, data: TrainData, comparison: list[dict],
                 curves: dict, champion_variant: str, pred: pd.DataFrame,
                 spectrum: dict | None = None, student: dict | None = None) -> None:
    """Write a version's training report into its folder: report.md, comparison.csv,
    metrics.json and the plots (parity, learning curves, p_hard reliability, spectrum).

    Parameters
    ----------
    folder : pathlib.Path
        The version's folder.
    tc : TrainingConfig
        The [training] section.
    data : TrainData
        The rows trained and scored on.
    comparison : list of dict
        One ``flat_row`` per variant.
    curves : dict
        ``learning_curves``'s result.
    champion_variant : str
        The registered variant.
    pred : pandas.DataFrame
        Its predictions on the holdout.
    spectrum : dict, optional
        ``spectrum_metrics``'s result, if a spectrum model was fitted.
    student : dict, optional
        ``attach_student``'s result, if a student was attached.

    Examples
    --------
    >>> write_report(folder, tc, data, comparison, curves, "ensemble:released",
    ...              pred)  # doctest: +SKIP
    """
    from rom.console import markdown_table
    from training.plots import learning_curve, parity_and_residuals, reliability
    from training.scoring import reliability_table

    plots = folder / "plots"
    plots.mkdir(exist_ok=True)
    parity_and_residuals(pred, data.holdout, tc.targets, plots / "parity_residuals.png")
    hard_lines = []
    if "p_hard" in pred.columns and CLASS_TARGET in data.holdout.columns:
        ok = pred["p_hard"].notna().to_numpy()
        lab = data.holdout[CLASS_TARGET].fillna(False).astype(bool).to_numpy()[ok]
        table = reliability_table(lab, pred["p_hard"].to_numpy(float)[ok])
        reliability(table, plots / "reliability_p_hard.png")
        table.to_csv(folder / "reliability_p_hard.csv", index=False)
        hard_lines = ["## Hard excitation: p_hard (holdout)", "",
                      "`p_hard` = P(hard_excited): linearly stable, yet the run released from "
                      "the stroke limit keeps chattering. The ensemble's classifier head is "
                      "Platt-calibrated on its validation split; the GP regresses the 0/1 "
                      "label (clipped). Brier score against the base-rate forecast's:", "",
                      markdown_table(_hard_table(comparison)), "",
                      f"Reliability of the registered variant ({int(lab.sum())} hard-excited "
                      f"of {len(lab)} holdout designs):", "", markdown_table(table), "",
                      "![reliability](plots/reliability_p_hard.png)", ""]
    for v, rows in curves.items():
        learning_curve(rows, plots / f"learning_curve_{v.replace(':', '_')}.png", GATES_MIN)
    pd.DataFrame(comparison).to_csv(folder / "comparison.csv", index=False)
    write_json_atomic(folder / "metrics.json", {"comparison": comparison,
                                                "learning_curves": curves})
    champ = next(r for r in comparison if r["variant"] == champion_variant)
    lines = [f"# Surrogate training report: model `{tc.model_name}`", "",
             f"Dataset `{data.dataset}` (hash {data.dataset_hash}): {len(data.train)} training "
             f"and {len(data.holdout)} holdout designs (status ok); failed rows excluded: "
             f"{data.excluded}.", "",
             f"Registered variant (the champion's, from config): **{champion_variant}**.", "",
             "## Holdout comparison (same data for every variant)", "",
             markdown_table(_short_table(comparison, tc.targets)), "",
             *(READING_NOTES if data.valve == "poppet" else _other_notes(data.valve)),
             "## Near the stability boundary (|margin| < "
             f"{tc.band_halfwidth:g}): RMSE on all, near-boundary and near-boundary stable "
             "designs", "",
             "Hard excitation lives here: a design that is linearly stable but near the "
             "boundary may sit on a full-stroke orbit from rest or after a kick (the worst "
             "case to plan for).", "",
             markdown_table(_near_table(comparison, tc.targets)), "",
             *hard_lines,
             "## Gates of the registered variant", ""]
    lines += [f"- {g}" for g in gate_report(champ, tc.targets)]
    if student:
        worst = student.get("oaspl_worst_db RMSE near stable")
        worst_text = ("" if worst is None else f" (RMSE {worst:.2f} dB on near-boundary "
                      "stable designs)")
        lines += ["", "## Screening student", "",
                  f"`Workbench.predict(designs, fidelity=\"screen\")` answers from "
                  f"**{student['variant']}** (no nonlinear runs; its holdout row above), "
                  "attached because it reaches " + ", ".join(
                      f"{k} >= {g}" for k, g in STUDENT_GATES.items()) + ". Its margin and "
                  "P(stable) are the champion's (the exact linearization); it is weaker on "
                  f"the worst-case noise near the boundary{worst_text}: its learned columns "
                  "are labelled screening grade."]
    for v, rows in curves.items():
        lines += ["", f"## Learning curve: {v}", "",
                  markdown_table(_short_table(rows, tc.targets, first="n_train")), ""]
        for metric, gate in GATES_MIN.items():
            if metric not in rows[0]:  # a target this valve type does not have
                continue
            need = n_to_meet(rows, metric, gate)
            lines.append(f"- {metric} >= {gate}: "
                         + (f"met from N = {need}" if need and need <= rows[-1]["n_train"]
                            else f"extrapolated N = {need}" if need
                            else "the curve does not fall toward it"))
        for metric, gate in GATES_MAX.items():
            if metric not in rows[0]:
                continue
            need = n_to_meet(rows, metric, gate, larger_better=False)
            lines.append(f"- {metric} <= {gate}: "
                         + (f"met from N = {need}" if need and need <= rows[-1]["n_train"]
                            else f"extrapolated N = {need}" if need
                            else "the curve does not fall toward it"))
        lines.append(f"\n![learning curve](plots/learning_curve_{v.replace(':', '_')}.png)")
    lines += ["", "## Parity and residuals (registered variant, holdout)", "",
              "![parity](plots/parity_residuals.png)", ""]
    if spectrum is not None:
        per_band_plot(spectrum, plots / "spectrum_rmse_per_band.png")
        lines += report_lines(spectrum, "spectrum_rmse_per_band.png")
    (folder / "report.md").write_text("\n".join(lines))


# What the comparison's columns mean and where they hold by construction.
READING_NOTES = [
    "How to read this table:", "",
    "- The variant is `<estimator>:<inputs>`. `params`: the sampled design columns only. "
    "`hybrid`: those plus the exact linearization of each design (stability_margin_rom, "
    "freq_khz_rom, growth rate, equilibrium opening and inlet pressure, the linear ripple "
    "response). The hybrid inputs contain the exact margin and frequency, and a model on them "
    "answers with those (std 0, P(stable) the margin's sign; no cov90): their margin R2 of 1 "
    "and stable accuracy of 1 hold by construction; what they must learn is the nonlinear "
    "noise. "
    "`released`: hybrid plus two 80 ms runs released from the stroke limit for designs with "
    "0 < margin < 0.1 (the hard-excitation features).",
    "- `margin RMSE |m|<0.1` is the RMSE of the stability margin on the holdout designs whose "
    "true margin lies within +-0.1 (where the verdict is decided); it is not the error of "
    "`band_200_800_db` (the 200-800 Hz band level).",
    "- `freq_hz` is the frequency of the least-damped linear mode. Across the space that mode "
    "switches between the spool mode (0.2-1.5 kHz) and a chamber mode (6-11 kHz; 22 % of the "
    "default training designs) where two "
    "damping ratios cross, so the target jumps by kHz between neighbouring designs: the "
    "`params` RMSE of about 1.7 kHz is those jumps. The hybrid inputs carry the exact "
    "frequency.",
    "- `cov90` is the fraction of holdout designs inside the predicted 90 % interval (0.9 is "
    "calibrated); nan for the exact columns (std 0).", ""]


def _other_notes(valve: str) -> list[str]:
    from rom.valves import valve_type

    vt = valve_type(valve)
    return ["How to read this table:", "",
            f"- The variant is `<estimator>:<inputs>`. `params`: the sampled design columns "
            f"only. `hybrid`: those plus the {valve}'s exact linearization "
            f"({', '.join(vt.hybrid_names)}): a model on them answers the margin and the "
            "frequency with those (std 0, no cov90); what it must learn is the nonlinear "
            "rest: " + ", ".join(f"{t} ({vt.outputs[t][1]})" for t in vt.targets[1:]
                                 if t in vt.outputs) + ".",
            "- `cov90` is the fraction of holdout designs inside the predicted 90 % interval "
            "(0.9 is calibrated).", ""]


def _near_table(rows: list[dict], targets) -> pd.DataFrame:
    cols = ["variant"]
    for t in targets:
        cols += [f"{t} RMSE", f"{t} RMSE near", f"{t} RMSE near stable"]
    return pd.DataFrame(rows)[[c for c in cols if c in rows[0]]]


def _hard_table(rows: list[dict]) -> pd.DataFrame:
    cols = ["variant", "p_hard Brier", "p_hard Brier near stable", "p_hard AUC"]
    return pd.DataFrame(rows)[[c for c in cols if c in rows[0]]]


def _short_table(rows: list[dict], targets, first: str = "variant") -> pd.DataFrame:
    cols = [first]
    for t in targets:
        cols += [f"{t} R2", f"{t} RMSE", f"{t} cov90"]
    cols += ["margin RMSE |m|<0.1", "stable acc", "stable bal acc", "stable Brier"]
    if "fit_s" in rows[0]:
        cols.append("fit_s")
    return pd.DataFrame(rows)[cols]


__all__ = ["GATES_MIN", "GATES_MAX", "COVERAGE_WINDOW", "STUDENT_GATES", "fit_surrogate",
           "evaluate_surrogate", "gate_report", "n_to_meet", "train", "student_variant",
           "attach_student", "fit_student", "learning_curves", "write_report", "READING_NOTES"]
