"""`Workbench`: the single entry point for design queries (learned surrogate + exact ROM +
the physics) and the applications on them (search, analyses). It sits at the top of the
house, above what it composes; `from rom import Workbench` still works (a lazy re-export)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from rom.design import DESIGN_COLUMNS, FIELD_BY_NAME, FIELDS
from rom.errors import InvalidOptionError, RegistryError
from rom.evaluation import evaluate
from rom.schema import OUTPUT_UNITS
from rom.surrogate.model import Surrogate
from rom.surrogate.registry import load_champion, load_version

INTEGER_FIELDS = tuple(f.name for f in FIELDS if f.integer)
SCREENING_GRADE = ("screening grade: the champion's direct regression, about 8 dB RMSE on "
                   "self-excited designs (the tone crosses the band's 891 Hz edge); "
                   "predict(..., spectrum=True) gives the best band figures (about 1.2 dB "
                   "there, 0.4-0.8 dB on stable designs)")
WORST_BAND_GRADE = ("screening grade: the champion's direct regression, about 8 dB RMSE on "
                    "self-excited designs (the tone crosses the band's 891 Hz edge); "
                    "predict(..., spectrum=True) gives the best worst-case band (about 1.1 dB "
                    "there, from the limit cycle's spectrum)")
STUDENT_GRADE = ("screening grade: the screening student (hybrid inputs, no nonlinear runs), "
                 "weaker on the worst-case noise near the stability boundary (the training "
                 "report's 'Screening student'); predict(..., fidelity='full') for the best "
                 "figures")


class Workbench:
    """Design queries against a registered surrogate.

    wb = Workbench.load()                  # the champion of model "default"
    wb.predict({"orifice_diameter_mm": 2.0})
    wb.verify(designs)                     # the physics, same columns as rom.evaluate
    wb.optimize(n_trials=200)              # Optuna on the surrogate, then verified
    """

    def __init__(self, surrogate: Surrogate, manifest: dict, name: str = "default",
                 root: Path | None = None):
        self.surrogate = surrogate
        self.manifest = manifest
        self.name = name
        self.root = root

    @classmethod
    def load(cls, name: str = "default", version: str | None = None,
             root: Path | None = None, device: str = "auto") -> Workbench:
        """Load the champion (or a given version) from $ARTIFACTS_DIR/models/<name>/."""
        if version is None:
            sur, man = load_champion(name, root, device)
        else:
            sur, man = load_version(name, version, root, device)
        return cls(sur, man, name, root)

    @property
    def version(self) -> str:
        return self.manifest["version"]

    @property
    def targets(self) -> tuple[str, ...]:
        return self.surrogate.targets

    # ---- what the studies need of a model (studies.protocol.Model) ----------------------
    @property
    def trained_ranges(self) -> dict[str, tuple[float, float]]:
        """{parameter: (lo, hi)} of the design space the model was trained on."""
        return dict(self.surrogate.features.ranges)

    @property
    def fixed_values(self) -> dict[str, float]:
        """{parameter: value} held fixed in training: elsewhere the model extrapolates."""
        return dict(self.surrogate.features.fixed)

    @property
    def has_spectrum(self) -> bool:
        return self.surrogate.spectrum is not None

    @property
    def kind(self) -> str:
        return f"{self.surrogate.kind}, {self.surrogate.features.kind} inputs"

    def predict(self, designs, warn: bool = True, with_design: bool = True,
                spectrum: bool = False, fidelity: str = "full") -> pd.DataFrame:
        """The design columns, then <target>_mean / <target>_std of the learned model,
        p_stable, p_hard, the exact ROM's stability_margin_rom and p_in_mpa_rom, in_domain
        (False, with a warning, outside the trained space) and invalid_reason. Units in
        `.attrs["units"]`; a DataFrame query keeps its index.

        designs: a Design, a dict of overrides of the nominal, a list of those, or a DataFrame
        of design columns, by the rule of `evaluate`: a design column the frame lacks takes
        the nominal value (so does every parameter a dict leaves out); an unknown or
        duplicated column is an error. A row that cannot be predicted (a NaN, string, bool or
        out-of-range cell, a combination Design refuses, no equilibrium) gets NaN predictions
        and its reason in invalid_reason (the validation message; a warning counts them); an
        out-of-domain row keeps its extrapolated predictions and invalid_reason names the
        parameter outside the trained range; '' where the row is fine. with_design=False
        leaves the design columns out (the search's batched calls).

        spectrum=True adds the spectrum model's 1/3-octave band levels toct_<f>hz_db_mean /
        _std / _p05 / _p95 (5-95 % interval), p_self_excited and tone_freq_hz_mean, and its
        band_200_800_db and oaspl_proxy_db replace the champion's (more accurate: the training
        report has both), and the worst-case levels follow them (worst_from_rest). It runs an
        80 ms limit-cycle run per design with margin < 0.1, about 2 ms each on 2 cores; the
        default path does not, and its band_200_800_db and band_worst_db columns are
        labelled screening grade in `.attrs["grade"]`.

        fidelity="screen" answers from the version's screening student (the same estimator
        on inputs without nonlinear runs, gated on the holdout at training; the training
        report has its figures): about 10x faster on big batches, as good on the margin and
        stability, weaker on the worst-case noise near the boundary; every learned column is
        labelled screening grade. For screening many designs, then "full" on the short
        list."""
        if fidelity not in ("full", "screen"):
            raise InvalidOptionError(f"fidelity={fidelity!r} must be 'full' or 'screen'")
        cols = self.surrogate.features.query_columns(designs)
        if fidelity == "screen":
            if spectrum:
                raise InvalidOptionError("spectrum=True needs fidelity='full' (the spectrum "
                                     "model reads the nonlinear runs)")
            student = self.surrogate.student
            if student is None:
                raise RegistryError(
                    f"model {self.name!r} version {self.version} has no screening student "
                    f"(its inputs {self.surrogate.features.kind!r} run no nonlinear model, "
                    "so 'full' is already fast, or it was trained before students or without "
                    "the hybrid variant in [training] compare); use fidelity='full'")
            pred = student.predict_columns(cols, warn=warn)
        elif not spectrum:
            pred = self.surrogate.predict_columns(cols, warn=warn)
        elif self.surrogate.spectrum is None:
            raise RegistryError(f"model {self.name!r} version {self.version} has no "
                                "spectrum model (trained before it, or with [training] "
                                "spectrum = false); retrain with `make train`")
        else:  # the nonlinear runs once, for both models
            shared = self.surrogate.spectrum.features.physics_inputs(cols)
            pred = self.surrogate.predict_columns(cols, warn=warn, shared=shared)
            pred.update(self.surrogate.spectrum.predict_columns(cols, shared=shared))
            worst_from_rest(pred)
        units = prediction_units(pred)
        if with_design:
            design = {k: cols[k] for k in DESIGN_COLUMNS}
            for k in INTEGER_FIELDS:  # one dtype whatever the query's form
                if np.isfinite(design[k]).all():
                    design[k] = design[k].astype("int64")
            units = {**{k: FIELD_BY_NAME[k].unit for k in design if k in FIELD_BY_NAME},
                     **units}
            pred = {**design, **pred}
        out = _frame(pred, getattr(cols, "index", None))
        out.attrs["units"] = units
        out.attrs["grade"] = {}  # {column: why it is screening grade}; empty: the best ones
        if fidelity == "screen":  # the exact columns (exact_targets, p_stable) are not graded
            exact = self.surrogate.student.exact_targets()
            out.attrs["grade"] = {
                c: STUDENT_GRADE for c in pred
                if (c.endswith(("_mean", "_std")) and c.rsplit("_", 1)[0] not in exact)
                or c == "p_hard" or (c == "p_stable" and "stability_margin" not in exact)}
        elif not spectrum:  # never the weak source silently (spectrum=True: the best ones)
            out.attrs["grade"] = {c: SCREENING_GRADE for c in out.columns
                                  if c.startswith("band_200_800_db")}
            out.attrs["grade"].update({c: WORST_BAND_GRADE for c in out.columns
                                       if c.startswith("band_worst_db")})
        return out

    def verify(self, designs, **evaluate_options) -> pd.DataFrame:
        """The physics (fast simulator by default): exactly `rom.evaluate`."""
        return evaluate(designs, **evaluate_options)

    def optimize(self, envelope=None, n_trials: int = 200, constraints=None, **options):
        """Optuna search on this surrogate over an operating envelope, then the top designs
        re-verified with the physics; returns a `studies.search.SearchResult`."""
        from studies.search.runner import optimize  # optuna is imported only here

        return optimize(self, envelope=envelope, n_trials=n_trials, constraints=constraints,
                        **options)

    # ---- engineering analyses (studies.analyses; reports under $ARTIFACTS_DIR/analyses/) ---
    def check(self, design, envelope=None, **options):
        """The physics of one design over the envelope: a table per point and a verdict."""
        from studies.analyses import check

        return check(design, envelope, **options)

    def compare(self, designs, envelope=None, **options):
        """Several designs side by side over the envelope, with their spectra."""
        from studies.analyses import compare

        return compare(designs, envelope, **options)

    def stability_map(self, x: str, y: str, base=None, source: str = "rom", grid=41,
                      **options):
        """The margin over two parameters: "rom" (exact), "surrogate" or "physics"."""
        from studies.analyses import stability_map

        return stability_map(x, y, base, source, grid, wb=self, **options)

    def sensitivity(self, targets=("stability_margin", "oaspl_worst_db"),
                    method: str = "sobol", n: int = 512, **options):
        """SALib Sobol or Morris indices of the surrogate over the trained space."""
        from studies.analyses import sensitivity

        return sensitivity(self, targets, method, n, **options)

    def spectrum(self, design, simulate: bool = True, **options):
        """The predicted 1/3-octave spectrum of one design (5-95 % intervals), against the
        simulated one with `simulate`: a table, the cockpit band and OASPL, a plot."""
        from studies.analyses import spectrum

        return spectrum(self, design, simulate, **options)

    def tolerance(self, design, tolerances=None, n: int | None = None, **options):
        """Monte Carlo yield under manufacturing tolerances, verified on a sample."""
        from studies.analyses import tolerance

        return tolerance(self, design, tolerances, n, **options)

    def calibrate(self, measured, base=None, params=None, priors=None, **options):
        """Fit the model's uncertain coefficients to a valve's rig data (a measurement
        file, docs/measurements.md); studies.calibration.calibrate (needs no surrogate)."""
        from studies.calibration import calibrate

        return calibrate(measured, base, params, priors, **options)

    # ---- the virtual test rig (studies.rig; reports under $ARTIFACTS_DIR/rig/) -----------
    def rig(self, procedure: str, designs="nominal", **options):
        """The paper's bench procedures simulated: "staircase" (flows held in turn),
        "ramp" (A -> B -> A: onset, quench, hysteresis), "step" (A -> B: overshoot,
        settling), "paper" (all of them for the four pistons); options as in
        studies.rig.bench (flows_lpm=, flow_a_lpm=, rate_lpm_per_s=, measured=, ...)."""
        from studies.rig import bench

        runs = {"staircase": bench.rig_staircase, "ramp": bench.rig_ramp,
                "step": bench.rig_step}
        if procedure == "paper":
            return bench.rig_paper(**options)
        if procedure not in runs:
            raise InvalidOptionError(f"procedure={procedure!r} is not one of "
                                 f"{[*runs, 'paper']}")
        return runs[procedure](designs, **options)

    def __repr__(self) -> str:
        m = self.manifest
        return (f"Workbench(model={self.name!r}, version={self.version!r}, "
                f"estimator={self.surrogate.kind!r}, inputs={self.surrogate.features.kind!r}, "
                f"dataset={m.get('dataset', {}).get('name')!r})")


WORST_OF_REST = {"oaspl_worst_db": "oaspl_proxy_db", "band_worst_db": "band_200_800_db"}


def worst_from_rest(pred: dict) -> None:
    """The worst-case levels of predict(spectrum=True), in place, from the spectrum model's
    levels from rest: the worst attractor is never quieter than the one reached from rest,
    and on a self-excited valve it is that one (96 % of the self-excited holdout designs). So
    worst = p rest + (1 - p) max(worst, rest), p = p_self_excited, with the mixture's std.
    Holdout (issue #27): band_worst_db RMSE 5.74 -> 0.89 dB (self-excited 7.90 -> 1.13),
    oaspl_worst_db 1.66 -> 0.87; near-boundary stable designs within 0.02 dB of before."""
    p = pred.get("p_self_excited")
    for worst, rest in WORST_OF_REST.items():
        if p is None or not all(f"{c}_{s}" in pred for c in (worst, rest) for s in ("mean",
                                                                                     "std")):
            continue
        w, sw = pred[f"{worst}_mean"], pred[f"{worst}_std"]
        r, sr = pred[f"{rest}_mean"], pred[f"{rest}_std"]
        ok = np.isfinite(p) & np.isfinite(w) & np.isfinite(r)  # else the champion's, as it is
        louder = w >= r
        a, sa = np.where(louder, w, r), np.where(louder, sw, sr)  # max(worst, rest)
        mix = p * r + (1 - p) * a
        mix_sd = np.sqrt(p * sr ** 2 + (1 - p) * sa ** 2 + p * (1 - p) * (r - a) ** 2)
        pred[f"{worst}_mean"], pred[f"{worst}_std"] = np.where(ok, mix, w), np.where(ok, mix_sd,
                                                                                    sw)


def _frame(columns: dict[str, np.ndarray], index=None) -> pd.DataFrame:
    """pd.DataFrame(columns, index) of predict()'s columns (1-D arrays of one length), without
    pandas' per-column checks: about 0.2 ms instead of 0.4 for a single query. Object columns
    (strings) take the dtype a Series infers, as the constructor does."""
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


def prediction_units(columns) -> dict[str, str]:
    """Units of predict()'s columns: a target's mean and std share the target's unit."""
    units = {}
    for c in columns:
        base = c.rsplit("_", 1)[0] if c.endswith(("_mean", "_std", "_p05", "_p95")) else c
        base = base.removesuffix("_rom")
        if base in OUTPUT_UNITS:
            units[c] = OUTPUT_UNITS[base]
        elif c.startswith("p_") and not c.endswith("_mpa_rom"):
            units[c] = "probability"
        elif c == "in_domain":
            units[c] = "bool"
    return units
