"""One prediction of a registered model: which of its learners answers (the champion, its
screening student, or the champion with its spectrum model on the same nonlinear runs), the
worst-case mixture of the spectrum model's levels, the units and the grade of each column.
`Surrogate.predict` and `Workbench.predict` are this function."""

from __future__ import annotations

import numpy as np
import pandas as pd

from rom.design import DESIGN_COLUMNS, FIELD_BY_NAME, FIELDS
from rom.errors import InvalidOptionError, RegistryError
from rom.schema import OUTPUT_UNITS

INTEGER_FIELDS = tuple(f.name for f in FIELDS if f.integer)
SCREENING_GRADE = ("screening grade: the champion's direct regression, weak on self-excited "
                   "designs (the tone crosses the band's 891 Hz edge; the training report has "
                   "its error); predict(..., spectrum=True) gives the best band figures")
WORST_BAND_GRADE = ("screening grade: the champion's direct regression, weak on self-excited "
                    "designs (the training report has its error); predict(..., "
                    "spectrum=True) gives the best worst-case band, from the limit cycle's "
                    "spectrum")
STUDENT_GRADE = ("screening grade: the screening student (hybrid inputs, no nonlinear runs), "
                 "weaker on the worst-case noise near the stability boundary (the training "
                 "report's 'Screening student'); predict(..., fidelity='full') for the best "
                 "figures")
WORST_OF_REST = {"oaspl_worst_db": "oaspl_proxy_db", "band_worst_db": "band_200_800_db"}


def predict(sur, designs, warn: bool = True, with_design: bool = True,
            spectrum: bool = False, fidelity: str = "full", label: str = "this model"
            ) -> pd.DataFrame:
    """The prediction frame of surrogate `sur` (rom.surrogate.model.Surrogate): see
    Workbench.predict for the columns, the query forms, spectrum and fidelity. One prepared
    batch (features.query_columns) and one set of nonlinear runs serve every learner."""
    if fidelity not in ("full", "screen"):
        raise InvalidOptionError(f"fidelity={fidelity!r} must be 'full' or 'screen'")
    cols = sur.features.query_columns(designs)
    if fidelity == "screen":
        if spectrum:
            raise InvalidOptionError("spectrum=True needs fidelity='full' (the spectrum "
                                     "model reads the nonlinear runs)")
        if sur.student is None:
            raise RegistryError(
                f"{label} has no screening student (its inputs {sur.features.kind!r} run no "
                "nonlinear model, so 'full' is already fast, or it was trained before "
                "students or without the hybrid variant in [training] compare); use "
                "fidelity='full'")
        pred = sur.student.predict_columns(cols, warn=warn)
    elif not spectrum:
        pred = sur.predict_columns(cols, warn=warn)
    elif sur.spectrum is None:
        raise RegistryError(f"{label} has no spectrum model (trained before it, or with "
                            "[training] spectrum = false); retrain with `make train`")
    else:  # the nonlinear runs once, for both models
        shared = sur.spectrum.features.physics_inputs(cols)
        pred = sur.predict_columns(cols, warn=warn, shared=shared)
        pred.update(sur.spectrum.predict_columns(cols, shared=shared))
        worst_from_rest(pred)
    valve = sur.features.valve
    units = prediction_units(pred, valve)
    if with_design:
        if valve == "poppet":
            columns, field_by_name, integers = DESIGN_COLUMNS, FIELD_BY_NAME, INTEGER_FIELDS
        else:
            vt = sur.features.valve_model()
            columns, field_by_name = vt.design_columns, vt.field_by_name
            integers = tuple(f.name for f in vt.fields if f.integer)
        design = {k: cols[k] for k in columns}
        for k in integers:  # one dtype whatever the query's form
            if np.isfinite(design[k]).all():
                design[k] = design[k].astype("int64")
        units = {**{k: field_by_name[k].unit for k in design if k in field_by_name}, **units}
        pred = {**design, **pred}
    out = frame_of(pred, getattr(cols, "index", None))
    out.attrs["units"] = units
    out.attrs["grade"] = grades(sur, pred, out.columns, fidelity, spectrum)
    return out


def grades(sur, pred, columns, fidelity: str, spectrum: bool) -> dict[str, str]:
    """{column: why it is screening grade}; empty: the best ones. Never the weak source
    silently: the student's learned columns (not the exact ones), the champion's direct band
    regression without spectrum=True."""
    if fidelity == "screen":
        exact = sur.student.exact_targets()
        return {c: STUDENT_GRADE for c in pred
                if (c.endswith(("_mean", "_std")) and c.rsplit("_", 1)[0] not in exact)
                or c == "p_hard" or (c == "p_stable" and "stability_margin" not in exact)}
    if spectrum:
        return {}
    out = {c: SCREENING_GRADE for c in columns if c.startswith("band_200_800_db")}
    out.update({c: WORST_BAND_GRADE for c in columns if c.startswith("band_worst_db")})
    return out


def worst_from_rest(pred: dict) -> None:
    """The worst-case levels of predict(spectrum=True), in place, from the spectrum model's
    levels from rest: the worst attractor is never quieter than the one reached from rest,
    and on a self-excited valve it is that one. So worst = p rest + (1 - p) max(worst, rest),
    p = p_self_excited, with the mixture's std (the training report measures both)."""
    p = pred.get("p_self_excited")
    for worst, rest in WORST_OF_REST.items():
        if p is None or not all(f"{c}_{s}" in pred for c in (worst, rest)
                                for s in ("mean", "std")):
            continue
        w, sw = pred[f"{worst}_mean"], pred[f"{worst}_std"]
        r, sr = pred[f"{rest}_mean"], pred[f"{rest}_std"]
        ok = np.isfinite(p) & np.isfinite(w) & np.isfinite(r)  # else the champion's, as it is
        louder = w >= r
        a, sa = np.where(louder, w, r), np.where(louder, sw, sr)  # max(worst, rest)
        mix = p * r + (1 - p) * a
        mix_sd = np.sqrt(p * sr ** 2 + (1 - p) * sa ** 2 + p * (1 - p) * (r - a) ** 2)
        pred[f"{worst}_mean"] = np.where(ok, mix, w)
        pred[f"{worst}_std"] = np.where(ok, mix_sd, sw)


def frame_of(columns: dict[str, np.ndarray], index=None) -> pd.DataFrame:
    """pd.DataFrame(columns, index) of predict()'s columns (1-D arrays of one length), without
    pandas' per-column checks (half the time of a single query). Object columns (strings)
    take the dtype a Series infers, as the constructor does. The one private pandas path
    (DataFrame._from_arrays), with the public constructor where a pandas lacks it."""
    n = len(next(iter(columns.values())))
    arrays = list(columns.values())
    if not all(isinstance(v, np.ndarray) and v.shape == (n,) for v in arrays) or (
            index is not None and len(index) != n):
        return pd.DataFrame(columns, index=index)  # the constructor's checks and messages
    idx = (pd.RangeIndex(n) if index is None
           else index if isinstance(index, pd.Index) else pd.Index(index))
    arrays = [pd.Series(v, copy=False).array if v.dtype == object else v for v in arrays]
    try:
        return pd.DataFrame._from_arrays(arrays, columns=pd.Index(list(columns)), index=idx,
                                         verify_integrity=False)
    except (AttributeError, TypeError):  # a pandas without this constructor path
        return pd.DataFrame(columns, index=index)


def prediction_units(columns, valve: str = "poppet") -> dict[str, str]:
    """Units of predict()'s columns: a target's mean and std share the target's unit."""
    units = {}
    if valve != "poppet":
        from rom.valves import valve_type

        known = {k: u for k, (u, _) in valve_type(valve).outputs.items()}
    else:
        known = OUTPUT_UNITS
    for c in columns:
        base = c.rsplit("_", 1)[0] if c.endswith(("_mean", "_std", "_p05", "_p95")) else c
        base = base.removesuffix("_rom")
        if base in known:
            units[c] = known[base]
        elif c.startswith("p_") and not c.endswith("_mpa_rom"):
            units[c] = "probability"
        elif c == "in_domain":
            units[c] = "bool"
    return units


__all__ = ["INTEGER_FIELDS", "SCREENING_GRADE", "WORST_BAND_GRADE", "STUDENT_GRADE",
           "WORST_OF_REST", "predict", "grades", "worst_from_rest", "frame_of", "prediction_units"]
