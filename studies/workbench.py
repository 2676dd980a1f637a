"""`Workbench`: the single entry point for design queries (learned surrogate + exact ROM +
the physics) and the applications on them (search, analyses). It sits at the top of the
house, above what it composes; `from rom import Workbench` still works (a lazy re-export)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from rom.errors import InvalidOptionError
from rom.evaluation import evaluate
from rom.surrogate.model import Surrogate
from rom.surrogate.registry import load_champion, load_version


class Workbench:
    """Design queries against a registered surrogate (a thin facade over rom.surrogate).

    Parameters
    ----------
    surrogate : Surrogate
        The fitted model; `Workbench.load` reads it from the registry.
    manifest : dict
        Its registry record (version, dataset, trained ranges, metrics).
    name : str
        The registered model's name.
    root : Path, optional
        The artifacts folder it came from (default $ARTIFACTS_DIR).

    Examples
    --------
    >>> wb = Workbench.load()                   # doctest: +SKIP
    >>> wb.predict({"orifice_diameter_mm": 2.0})  # doctest: +SKIP
    >>> wb.verify(designs)       # the physics, same columns as rom.evaluate  # doctest: +SKIP
    >>> wb.optimize(n_trials=200)  # Optuna on the surrogate, then verified   # doctest: +SKIP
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
        """Load a registered model: its champion, or a given version.

        Parameters
        ----------
        name : str
            The model's name under ``$ARTIFACTS_DIR/models/``.
        version : str, optional
            A version (``poppet models`` lists them); default the promoted champion.
        root : Path, optional
            Another artifacts folder; default ``$ARTIFACTS_DIR``.
        device : str
            ``"auto"`` (CUDA when there is one), ``"cpu"`` or ``"cuda:N"``.

        Returns
        -------
        Workbench
            The model, ready to predict.

        Raises
        ------
        RegistryError
            No such model or version, or a model without a champion (the message lists what
            there is).
        """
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
        """Predict designs with the registered surrogate.

        Parameters
        ----------
        designs : Design, dict, list of those, or DataFrame
            By the rule of ``evaluate``: a design column the frame lacks takes the nominal
            value (so does every parameter a dict leaves out); an unknown or duplicated
            column is an error. A row that cannot be predicted (a NaN, string, bool or
            out-of-range cell, a combination Design refuses, no equilibrium) gets NaN
            predictions and its reason in ``invalid_reason`` (a warning counts them); an
            out-of-domain row keeps its extrapolated predictions and ``invalid_reason``
            names the parameter outside the trained range; '' where the row is fine.
        warn : bool
            Warn about out-of-domain and unpredictable rows.
        with_design : bool
            False leaves the design columns out (the search's batched calls).
        spectrum : bool
            True adds the spectrum model's 1/3-octave band levels ``toct_<f>hz_db_mean`` /
            ``_std`` / ``_p05`` / ``_p95``, ``p_self_excited`` and ``tone_freq_hz_mean``;
            its ``band_200_800_db`` and ``oaspl_proxy_db`` replace the champion's, and the
            worst-case levels follow them. It runs an 80 ms limit-cycle run per design with
            margin < 0.1. Without it the band columns are labelled screening grade in
            ``.attrs["grade"]``.
        fidelity : {"full", "screen"}
            "screen" answers from the version's screening student (the same estimator on
            inputs without nonlinear runs, gated on the holdout at training): faster on big
            batches, as good on the margin and stability, weaker on the worst-case noise
            near the boundary; every learned column is labelled screening grade.

        Returns
        -------
        pandas.DataFrame
            The design columns, then ``<target>_mean`` / ``<target>_std`` of the learned
            model, ``p_stable``, ``p_hard``, the exact ROM's ``stability_margin_rom`` and
            ``p_in_mpa_rom``, ``in_domain`` and ``invalid_reason``. Units in
            ``.attrs["units"]``; a DataFrame query keeps its index. Where the inputs hold
            the exact linearization, the margin is exact (std 0).

        Raises
        ------
        RegistryError
            The version lacks what the query asks for (a screening student, a spectrum
            model).
        InvalidOptionError
            ``fidelity`` is not "full" or "screen", or spectrum=True with "screen".
        ValveTypeError
            The designs are of another valve type than the model learned.

        Examples
        --------
        >>> wb = Workbench.load()                  # the champion of model "default"
        >>> pred = wb.predict([{"flow_lpm": 3.0}, {"flow_lpm": 9.0}])
        >>> pred[["flow_lpm", "stability_margin_mean", "stability_margin_std"]].round(3)
           flow_lpm  stability_margin_mean  stability_margin_std
        0       3.0                 -0.188                   0.0
        1       9.0                  0.135                   0.0
        """
        return self.surrogate.predict(designs, warn=warn, with_design=with_design,
                                      spectrum=spectrum, fidelity=fidelity,
                                      label=f"model {self.name!r} version {self.version}")

    def verify(self, designs, **evaluate_options) -> pd.DataFrame:
        """The physics of designs: exactly `rom.evaluate` (the surrogate is not used).

        Parameters
        ----------
        designs : Design, dict, list of those, or DataFrame
            As `rom.evaluate`.
        **evaluate_options
            As `rom.evaluate` (``method="reference"``, ``t_end_s``, ...).

        Returns
        -------
        pandas.DataFrame
            One row per design, `rom.evaluate`'s columns.
        """
        return evaluate(designs, **evaluate_options)

    def optimize(self, envelope=None, n_trials: int = 200, constraints=None, **options):
        """Search this surrogate for a quiet, stable design that holds the spec, then verify it.

        Parameters
        ----------
        envelope : Envelope or dict, optional
            The operating points; default [search] envelope.
        n_trials : int
            Optuna trials.
        constraints : dict, optional
            Overrides of [search] or [spec] settings.
        **options
            As `studies.search.optimize` (study, base, vary, installation, ...).

        Returns
        -------
        SearchResult
            The recommendation, verified with the physics, and its candidates.

        Raises
        ------
        SearchInfeasible
            No verified design holds the spec (``.result`` holds the closest).
        """
        from studies.search.runner import optimize  # optuna is imported only here

        return optimize(self, envelope=envelope, n_trials=n_trials, constraints=constraints,
                        **options)

    # ---- engineering analyses (studies.analyses; reports under $ARTIFACTS_DIR/analyses/) ---
    def check(self, design, envelope=None, **options):
        """The physics of one design over the envelope, against the spec.

        Parameters
        ----------
        design : Design, dict or path
            The design.
        envelope : Envelope or dict, optional
            The operating points; default [search] envelope.
        **options
            As `studies.analyses.check`.

        Returns
        -------
        AnalysisResult
            The verdict and its failures (``summary``), a row per envelope point (``table``).
        """
        from studies.analyses import check

        return check(design, envelope, **options)

    def compare(self, designs, envelope=None, **options):
        """Several designs side by side over the envelope, with their spectra.

        Parameters
        ----------
        designs : list of Design, dict or path
            The designs.
        envelope : Envelope or dict, optional
            The operating points; default [search] envelope.
        **options
            As `studies.analyses.compare`.

        Returns
        -------
        AnalysisResult
            A row per design with its verdict and figures.
        """
        from studies.analyses import compare

        return compare(designs, envelope, **options)

    def stability_map(self, x: str, y: str, base=None, source: str = "rom", grid=41,
                      **options):
        """The stability margin over two parameters, every other one at `base`.

        Parameters
        ----------
        x, y : str
            Two different numeric design fields.
        base : Design or dict, optional
            The design the map is drawn around; default the nominal.
        source : {"rom", "surrogate", "physics"}
            The exact linearization, this surrogate, or the full physics.
        grid : int or (int, int)
            Points a side.
        **options
            As `studies.analyses.stability_map`.

        Returns
        -------
        AnalysisResult
            A row per grid point; the stable fraction in ``summary``.
        """
        from studies.analyses import stability_map

        return stability_map(x, y, base, source, grid, wb=self, **options)

    def sensitivity(self, targets=("stability_margin", "oaspl_worst_db"),
                    method: str = "sobol", n: int = 512, **options):
        """Sobol or Morris sensitivity indices of this surrogate over the trained space.

        Parameters
        ----------
        targets : str or sequence of str
            Predicted targets.
        method : {"sobol", "morris"}
            The method.
        n : int
            Sobol base samples (a power of 2) or Morris trajectories.
        **options
            As `studies.analyses.sensitivity`.

        Returns
        -------
        AnalysisResult
            A row per (target, parameter) with its indices.
        """
        from studies.analyses import sensitivity

        return sensitivity(self, targets, method, n, **options)

    def spectrum(self, design, simulate: bool = True, **options):
        """The predicted 1/3-octave spectrum of one design, against the simulated one.

        Parameters
        ----------
        design : Design or dict
            The design.
        simulate : bool
            Also run the physics.
        **options
            As `studies.analyses.spectrum`.

        Returns
        -------
        AnalysisResult
            A row per band; the cockpit band and OASPL in ``summary``.
        """
        from studies.analyses import spectrum

        return spectrum(self, design, simulate, **options)

    def tolerance(self, design, tolerances=None, n: int | None = None, **options):
        """Monte Carlo yield under manufacturing tolerances, verified on a sample.

        Parameters
        ----------
        design : Design, dict or path
            The nominal of the batch.
        tolerances : dict, optional
            The tolerance table; default the config's.
        n : int, optional
            Samples; default [analyses] tolerance_samples.
        **options
            As `studies.analyses.tolerance`.

        Returns
        -------
        AnalysisResult
            The yield with its interval and the reasons samples fail (``summary``).
        """
        from studies.analyses import tolerance

        return tolerance(self, design, tolerances, n, **options)

    def calibrate(self, measured, base=None, params=None, priors=None, **options):
        """Calibrate the model's uncertain coefficients to a valve's rig data (no surrogate needed).

        Parameters
        ----------
        measured : path or Measurements
            The measurement file.
        base : Design, dict or path, optional
            The design absent columns come from.
        params : list of str, optional
            The coefficients to calibrate.
        priors : path, dict or list of str, optional
            Their priors.
        **options
            As `studies.calibration.calibrate`.

        Returns
        -------
        CalibrationResult
            The posterior and the calibrated design.
        """
        from studies.calibration import calibrate

        return calibrate(measured, base, params, priors, **options)

    # ---- the virtual test rig (studies.rig; reports under $ARTIFACTS_DIR/rig/) -----------
    def rig(self, procedure: str, designs="nominal", **options):
        """A bench procedure of the paper, simulated on the virtual test rig.

        Parameters
        ----------
        procedure : {"staircase", "ramp", "step", "paper"}
            ``"staircase"``: flows held in turn; ``"ramp"``: A -> B -> A (onset, quench,
            hysteresis); ``"step"``: A -> B (overshoot, settling); ``"paper"``: all of them for
            the paper's four pistons.
        designs : str, Design, dict or list of those
            The valves on the rig; ``"nominal"`` by default.
        **options
            As `studies.rig.bench` (``flows_lpm``, ``flow_a_lpm``, ``rate_lpm_per_s``,
            ``measured``, ...).

        Returns
        -------
        RigResult
            The run's table and summary, and its report's folder.

        Raises
        ------
        InvalidOptionError
            An unknown procedure.
        """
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


__all__ = ["Workbench"]
