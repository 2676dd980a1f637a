"""One prediction of a registered model: which of its learners answers (the champion, its
screening student, or the champion with its spectrum model on the same nonlinear runs), the
worst-case mixture of the spectrum model's levels, the units and the grade of each column.
`Surrogate.predict` and `Workbench.predict` are this function."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import pandas as pd

from rom.design import DESIGN_COLUMNS, FIELD_BY_NAME, FIELDS
from rom.errors import InvalidOptionError, RegistryError
from rom.schema import OUTPUT_UNITS

if TYPE_CHECKING:
    from rom.surrogate.model import Surrogate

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


def predict(sur: Surrogate, designs: Any, warn: bool = True, with_design: bool = True,
            spectrum: bool = False, fidelity: str = "full", label: str = "this model"
            ) -> pd.DataFrame:
    """The prediction frame of surrogate `sur` (rom.surrogate.model.Surrogate): see
    Workbench.predict for the columns, the query forms, spectrum and fidelity. One prepared
    batch (features.query_columns) and one set of nonlinear runs serve every learner.

    Parameters
    ----------
    sur : Surrogate
        The model.
    designs : Design, dict, list of those, or DataFrame
        The query.
    warn : bool
        Warn about extrapolated or invalid rows.
    with_design : bool
        Put the design columns first (integer fields as int64 where all finite).
    spectrum : bool
        Also the spectrum model's columns; the worst-case levels then come from them
        (`worst_from_rest`).
    fidelity : {"full", "screen"}
        "screen": the screening student answers.
    label : str
        What the model is called in the errors.

    Returns
    -------
    pandas.DataFrame
        One row per design (`Surrogate.predict`), with ``.attrs["units"]`` and
        ``.attrs["grade"]`` (`grades`).

    Raises
    ------
    InvalidOptionError
        `fidelity` is not "full" or "screen", or spectrum=True with fidelity="screen".
    RegistryError
        fidelity="screen" without a screening student, or spectrum=True without a spectrum
        model.

    Examples
    --------
    >>> import numpy as np
    >>> from rom import Design
    >>> from rom.surrogate.features import FeatureSpec
    >>> from rom.surrogate.gp import GPSurrogate
    >>> from rom.surrogate.model import Surrogate
    >>> from rom.surrogate.prediction import predict
    >>> X = np.linspace(2.0, 12.0, 11)[:, None]
    >>> sur = Surrogate(FeatureSpec("params", ("flow_lpm",), {"flow_lpm": (2.0, 12.0)}),
    ...                 GPSurrogate().fit(X, 0.05 * (X - 5.0)), "gp", ("stability_margin",))
    >>> p = predict(sur, [Design(flow_lpm=7.0)])
    >>> p["flow_lpm"].tolist(), p.attrs["units"]["p_stable"]
    ([7.0], 'probability')
    >>> predict(sur, [Design(flow_lpm=7.0)], fidelity="screen")
    Traceback (most recent call last):
    ...
    rom.errors.RegistryError: this model has no screening student ...
    """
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


def grades(sur: Surrogate | None, pred: Mapping[str, np.ndarray], columns: Iterable[str],
           fidelity: str, spectrum: bool) -> dict[str, str]:
    """{column: why it is screening grade}; empty: the best ones. Never the weak source
    silently: the student's learned columns (not the exact ones), the champion's direct band
    regression without spectrum=True.

    Parameters
    ----------
    sur : Surrogate
        The model that answered.
    pred : dict
        The prediction columns.
    columns : sequence of str
        The frame's columns.
    fidelity : {"full", "screen"}
        Which learner answered.
    spectrum : bool
        Whether the spectrum model answered the band columns.

    Returns
    -------
    dict of str to str
        column -> SCREENING_GRADE, WORST_BAND_GRADE or STUDENT_GRADE.

    Examples
    --------
    >>> from rom.surrogate.prediction import grades
    >>> sorted(grades(None, {}, ["band_200_800_db_mean", "band_worst_db_std", "p_stable"],
    ...               "full", False))
    ['band_200_800_db_mean', 'band_worst_db_std']
    """
    if fidelity == "screen":
        # predict() checked that the student exists (fidelity='screen' needs one)
        exact = cast("Surrogate", sur.student if sur else None).exact_targets()
        return {c: STUDENT_GRADE for c in pred
                if (c.endswith(("_mean", "_std")) and c.rsplit("_", 1)[0] not in exact)
                or c == "p_hard" or (c == "p_stable" and "stability_margin" not in exact)}
    if spectrum:
        return {}
    out = {c: SCREENING_GRADE for c in columns if c.startswith("band_200_800_db")}
    out.update({c: WORST_BAND_GRADE for c in columns if c.startswith("band_worst_db")})
    return out


def worst_from_rest(pred: dict[str, np.ndarray]) -> None:
    """The worst-case levels of predict(spectrum=True), in place, from the spectrum model's
    levels from rest: the worst attractor is never quieter than the one reached from rest,
    and on a self-excited valve it is that one. So worst = p rest + (1 - p) max(worst, rest),
    p = p_self_excited, with the mixture's std (the training report measures both).

    Parameters
    ----------
    pred : dict of str to numpy.ndarray
        The prediction columns, changed in place: oaspl_worst_db and band_worst_db (mean and
        std) where p_self_excited and the levels are finite; nothing without p_self_excited.

    Examples
    --------
    >>> import numpy as np
    >>> from rom.surrogate.prediction import worst_from_rest
    >>> pred = {"p_self_excited": np.array([1.0, 0.0]),
    ...         "oaspl_worst_db_mean": np.array([90.0, 90.0]), "oaspl_worst_db_std": np.ones(2),
    ...         "oaspl_proxy_db_mean": np.array([80.0, 80.0]), "oaspl_proxy_db_std": np.ones(2)}
    >>> worst_from_rest(pred)
    >>> pred["oaspl_worst_db_mean"].tolist()
    [80.0, 90.0]
    """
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


def frame_of(columns: dict[str, np.ndarray], index: Any = None) -> pd.DataFrame:
    """pd.DataFrame(columns, index) of predict()'s columns (1-D arrays of one length), without
    pandas' per-column checks (half the time of a single query). Object columns (strings)
    take the dtype a Series infers, as the constructor does. The one private pandas path
    (DataFrame._from_arrays), with the public constructor where a pandas lacks it.

    Parameters
    ----------
    columns : dict of str to numpy.ndarray
        The columns, in order.
    index : sequence, optional
        The row index; a RangeIndex when None.

    Returns
    -------
    pandas.DataFrame
        The frame.

    Examples
    --------
    >>> import numpy as np
    >>> from rom.surrogate.prediction import frame_of
    >>> frame_of({"a": np.array([1.0, 2.0]), "b": np.array(["x", "y"], dtype=object)})
         a  b
    0  1.0  x
    1  2.0  y
    """
    n = len(next(iter(columns.values())))
    arrays = list(columns.values())
    if not all(isinstance(v, np.ndarray) and v.shape == (n,) for v in arrays) or (
            index is not None and len(index) != n):
        return pd.DataFrame(columns, index=index)  # the constructor's checks and messages
    idx = (pd.RangeIndex(n) if index is None
           else index if isinstance(index, pd.Index) else pd.Index(index))
    arrays = [pd.Series(v, copy=False).array if v.dtype == object else v for v in arrays]
    try:
        # DataFrame._from_arrays is private: pandas' stubs lack it
        return cast(pd.DataFrame, pd.DataFrame._from_arrays(  # type: ignore[attr-defined]
            arrays, columns=pd.Index(list(columns)), index=idx, verify_integrity=False))
    except (AttributeError, TypeError):  # a pandas without this constructor path
        return pd.DataFrame(columns, index=index)


def prediction_units(columns: Iterable[str], valve: str = "poppet") -> dict[str, str]:
    """Units of predict()'s columns: a target's mean and std share the target's unit.

    Parameters
    ----------
    columns : iterable of str
        The column names.
    valve : str
        The valve type whose outputs name the units.

    Returns
    -------
    dict of str to str
        column -> unit; "probability" for p_* columns, "bool" for in_domain; columns of no
        known unit are left out.

    Examples
    --------
    >>> from rom.surrogate.prediction import prediction_units
    >>> units = prediction_units(["stability_margin_std", "p_in_mpa_rom", "p_stable", "in_domain"])
    >>> list(units.values())
    ['-', 'MPa', 'probability', 'bool']
    """
    units: dict[str, str] = {}
    known: Mapping[str, str]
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
