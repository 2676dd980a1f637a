"""The dsrv valve type: what the workbench asks a valve type for (rom.valves.ValveModel),
answered from its design, model and runs."""

from __future__ import annotations

import types
from collections.abc import Callable, Iterable, Mapping
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import numpy.typing as npt
from scipy.optimize import brentq

from rom.valves.dsrv import design as _design
from rom.valves.dsrv import features as _features
from rom.valves.dsrv import model as _model
from rom.valves.dsrv import run as _run

if TYPE_CHECKING:
    import pandas as pd

    from rom.queries import Equilibrium, LinearStability


class DsrvValve:
    name = "dsrv"
    description = ("direct spring-operated relief valve on a compressible reservoir "
                   "(Licsko, Champneys & Hos 2009)")
    states: tuple[str, ...] = ("x [m]", "v [m/s]", "p [Pa]")
    design_class = _design.DsrvDesign
    fields = _design.FIELDS
    field_by_name = _design.FIELD_BY_NAME
    roles = _design.ROLE_OF
    outputs = _run.OUTPUTS
    design_columns = _design.DESIGN_COLUMNS
    option_fields = _design.OPTION_FIELDS
    # the sampled space of a dataset: the valve maker's fields, the reservoir and the
    # operating point ({lo, hi} ranges, as [space] writes them)
    default_space = {"seat_diameter_mm": {"lo": 3.0, "hi": 6.0},
                     "poppet_mass_g": {"lo": 2.0, "hi": 20.0},
                     "damping_n_s_per_m": {"lo": 2.0, "hi": 200.0, "log": True},
                     "spring_rate_n_per_mm": {"lo": 5.0, "hi": 40.0},
                     "spring_preload_mm": {"lo": 2.0, "hi": 8.0},
                     "max_stroke_mm": {"lo": 1.0, "hi": 3.0},
                     "reservoir_volume_cm3": {"lo": 10.0, "hi": 200.0, "log": True},
                     "flow_lpm": {"lo": 2.0, "hi": 60.0}, "fluid_temp_c": {"lo": 0.0, "hi": 80.0}}
    # what the surrogates learn (the first is the margin: the stable label reads it)
    targets: tuple[str, ...] = ("stability_margin", "x_pp_mm", "p_in_pp_mpa", "accumulation_pct",
                                "freq_hz")
    class_target = "hard_excited"
    # outputs NaN in an ok row by definition: the closed form on the stop, the tone of a
    # quiet row, the released run of a linearly unstable one (not run)
    nullable_outputs = ("routh_hurwitz", "tone_freq_hz", "released_x_pp_mm",
                        "released_impacts")
    hybrid_names = _features.HYBRID_FEATURES
    # the sections' defaults for this valve (a config's own values win): its dataset and
    # model names (beside the poppet's), the inputs its physics offers, a smaller dataset
    config_defaults: dict[str, dict[str, Any]] = {
        "dataset": {"name": "dsrv", "n": 3000},
        "training": {"model_name": "dsrv", "inputs": "hybrid",
                     "compare": ["ensemble:params", "ensemble:hybrid"],
                     "targets": list(targets), "spectrum": False,
                     "learning_curve": [500, 1000, 2000, 3000]},
        "search": {"n_trials": 1000}}
    envelope = {"flow_lpm": (5.0, 10.0, 20.0, 40.0, 60.0), "fluid_temp_c": (20.0, 60.0)}
    # a relief valve's spec: it cracks at its set pressure (within set_pressure_pct) and holds
    # the accumulation (overpressure at rated flow) under a limit; the search widens its
    # stable flow range between min_flow_lpm and the rated flow
    spec_defaults = {"rated_flow_lpm": 60.0, "set_pressure_mpa": 8.0, "set_pressure_pct": 10.0,
                     "accumulation_max_pct": 20.0, "min_flow_lpm": 2.0}
    tolerances = {"seat_diameter_mm": {"abs": 0.01, "dist": "uniform"},
                  "spring_rate_n_per_mm": {"rel": 0.05, "dist": "normal"},
                  "spring_preload_mm": {"abs": 0.05, "dist": "uniform"},
                  "poppet_mass_g": {"rel": 0.02, "dist": "normal"}}
    priors = {"discharge_coeff": "uniform(0.5, 0.9)",
              "damping_n_s_per_m": "lognormal(50, 1.0)"}

    def columns(self, designs: Any) -> dict[str, np.ndarray]:
        """The design columns of a query, defaults filled (features.design_columns).

        Parameters
        ----------
        designs : DsrvDesign, dict, list of those, or DataFrame
            The query.

        Returns
        -------
        dict
            ``{column: numpy array}`` for every entry of `design_columns`.

        Raises
        ------
        UnknownParameterError
            A column that is not a dsrv field.
        DesignTypeError
            An item that is neither a DsrvDesign nor a dict.
        """
        return _features.design_columns(designs)

    def validation_messages(self, cols: Mapping[str, Any]) -> np.ndarray:
        """Why each row of design columns is not a valid design.

        Parameters
        ----------
        cols : dict
            Design columns, as `columns` gives them.

        Returns
        -------
        numpy.ndarray of str
            ``""`` per valid row, else the message naming the field, value and range.
        """
        return _design.validation_messages(cols)

    def hybrid_features(self, cols: Mapping[str, Any]
                        ) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """The surrogate's physics inputs (HYBRID_FEATURES) of valid design columns.

        Parameters
        ----------
        cols : dict
            Valid design columns.

        Returns
        -------
        features : dict of str to numpy.ndarray
            One array per name of `hybrid_names`.
        converged : numpy.ndarray of bool
            The rows with a finite equilibrium.
        """
        return _features.hybrid_features(cols)

    def design(self, **values: Any) -> _design.DsrvDesign:
        """A dsrv design.

        Parameters
        ----------
        **values
            Any of its fields by name; the others take their defaults.

        Returns
        -------
        DsrvDesign
            The frozen, validated design.

        Raises
        ------
        InvalidDesignError
            A value outside its field's range.
        """
        return _design.DsrvDesign(**values)

    def design_from_dict(self, values: Mapping[str, Any]) -> _design.DsrvDesign:
        """A dsrv design from a mapping (a design file's, a frame row's).

        Parameters
        ----------
        values : mapping
            Field names to values, and optionally ``valve = "dsrv"``.

        Returns
        -------
        DsrvDesign
            The design.

        Raises
        ------
        UnknownParameterError
            A name that is not a field.
        InvalidDesignError
            Another valve type, or an invalid value.
        """
        return _design.DsrvDesign.from_dict(values)

    def params(self, designs: Any) -> _model.DsrvParams:
        """The SI parameters of valid designs (an invalid one is refused, as the poppet's).

        Parameters
        ----------
        designs : DsrvDesign, dict, list of those, or DataFrame
            The designs (`rom.valves.dsrv.run.design_frame`).

        Returns
        -------
        DsrvParams
            One entry per design.

        Raises
        ------
        UnknownParameterError
            A column that is not a dsrv field.
        InvalidDesignError
            A design with a field out of its range (the first such message).
        """
        from rom.design import InvalidDesignError

        frame = _run.design_frame(designs)
        cols = {k: frame[k].to_numpy() for k in _design.DESIGN_COLUMNS}
        items = designs if isinstance(designs, (list, tuple)) else [designs]
        if not all(isinstance(d, _design.DsrvDesign) for d in items):  # those checked themselves
            bad = [m for m in _design.validation_messages(cols) if m]
            if bad:
                raise InvalidDesignError(bad[0])
        return _model.params_of(cols)

    def rhs(self, t: float, y: npt.ArrayLike, params: _model.DsrvParams) -> np.ndarray:
        """dy/dt of the model (model.rhs).

        Parameters
        ----------
        t : float
            Time [s] (unused: autonomous).
        y : numpy.ndarray
            States (3,) or (n, 3): x [m], v [m/s], p [Pa].
        params : DsrvParams
            The designs.

        Returns
        -------
        numpy.ndarray
            dy/dt, shape (n, 3).
        """
        return _model.rhs(t, np.atleast_2d(y), params)

    def jacobian(self, t: float, y: npt.ArrayLike, params: _model.DsrvParams) -> np.ndarray:
        """The exact Jacobian of `rhs` (model.jacobian).

        Parameters
        ----------
        t : float
            Time [s] (unused).
        y : numpy.ndarray
            States (3,) or (n, 3).
        params : DsrvParams
            The designs.

        Returns
        -------
        numpy.ndarray
            Shape (n, 3, 3).
        """
        return _model.jacobian(t, np.atleast_2d(y), params)

    def autonomous(self, design: _design.DsrvDesign) -> tuple[
            Callable[[np.ndarray], np.ndarray], np.ndarray, np.ndarray,
            Callable[[np.ndarray], np.ndarray]]:
        """(f(y) -> dy/dt of one state (3,), the equilibrium (3,), the states' scale, the
        exact Jacobian J(y) (3, 3)): model.rhs and model.jacobian for one design, in scalar
        arithmetic (the shooting calls them thousands of times per period).

        Parameters
        ----------
        design : DsrvDesign
            The design.

        Returns
        -------
        f : callable
            ``f(y) -> dy/dt`` of one state (3,).
        y_eq : numpy.ndarray
            The equilibrium (3,).
        scale : numpy.ndarray
            The states' scale: X [m], X omega0 [m/s], the cracking pressure [Pa].
        jac : callable
            ``jac(y) -> (3, 3)``, the exact Jacobian.
        """
        import math

        p = self.params(design)
        eq = _model.equilibrium(p)
        D, m, c, k, x0, X, V, E, a, Q, kc, cc = (float(getattr(p, n)[0]) for n in (
            "D", "m", "c", "k", "x0", "X", "V", "E", "a", "Q", "kc", "cc"))
        area, ev = math.pi / 4 * D * D, E / V

        def f(y: np.ndarray) -> np.ndarray:
            x, v, pr = float(y[0]), float(y[1]), float(y[2])
            fc = (-kc * x - cc * v) if x < 0 else ((-kc * (x - X) - cc * v) if x > X else 0.0)
            qv = a * x * math.sqrt(pr) if (x > 0 and pr > 0) else 0.0
            return np.array([v, (-c * v - k * (x + x0) + area * pr + fc) / m, ev * (Q - qv)])

        def j(y: np.ndarray) -> np.ndarray:
            x, pr = float(y[0]), max(float(y[2]), 0.0)
            contact = x < 0 or x > X
            sq = math.sqrt(pr)
            open_ = x > 0
            return np.array([
                [0.0, 1.0, 0.0],
                [-(k + (kc if contact else 0.0)) / m, -(c + (cc if contact else 0.0)) / m,
                 area / m],
                [-ev * a * sq if open_ else 0.0, 0.0,
                 -ev * a * x / (2 * sq) if (open_ and pr > 0) else 0.0]])

        scale = np.array([X, X * math.sqrt(k / m), float(_model.cracking_pressure(p)[0])])
        return f, eq.y[0], scale, j

    def equilibrium(self, design: _design.DsrvDesign) -> Equilibrium:
        """The steady state of a design at its flow.

        Parameters
        ----------
        design : DsrvDesign
            The design.

        Returns
        -------
        rom.queries.Equilibrium
            ``x_mm``, ``p1_mpa`` (the reservoir's gauge pressure), ``p2_mpa`` and
            ``p3_mpa`` NaN (no such chambers), ``on_stop``.
        """
        from rom.queries import Equilibrium

        eq = _model.equilibrium(self.params(design))
        return Equilibrium(float(eq.x[0] * 1e3), float(eq.p[0] / 1e6), float("nan"),
                           float("nan"), bool(eq.on_stop[0]))

    def linear_stability(self, design: _design.DsrvDesign) -> LinearStability:
        """The exact linearization at the equilibrium.

        Parameters
        ----------
        design : DsrvDesign
            The design.

        Returns
        -------
        rom.queries.LinearStability
            The margin (least damping ratio), its frequency [Hz], the largest real part
            [1/s], the eigenvalues, ``stable``, the lift [mm], pressure [MPa] and on_stop.
        """
        from rom.queries import LinearStability

        eq, lam, margin, freq, sigma = _model.linearize(self.params(design))
        return LinearStability(float(margin[0]), float(freq[0]), float(sigma[0]), lam[0],
                               bool(margin[0] > 0), float(eq.x[0] * 1e3),
                               float(eq.p[0] / 1e6), bool(eq.on_stop[0]))

    def simulate(self, design: _design.DsrvDesign, t_end_s: float = 0.2,
                 fs_hz: float = _run.FS_HZ, y0: npt.ArrayLike | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
        """(t [s], states (T, 3) [SI]) from y0 (default: the equilibrium nudged by 2 % of
        the stroke).

        Parameters
        ----------
        design : DsrvDesign
            The design.
        t_end_s : float
            The run's length [s].
        fs_hz : float
            The sample rate [Hz].
        y0 : array_like, optional
            The initial state (3,): x [m], v [m/s], p [Pa]; None: the nudged equilibrium.

        Returns
        -------
        t : numpy.ndarray
            The sample times (T,) [s].
        y : numpy.ndarray
            The states (T, 3) [SI].

        Raises
        ------
        DsrvRunError
            The integrator (scipy's Radau) failed.
        """
        p = self.params(design)
        eq = _model.equilibrium(p)
        start = eq.y[0] + np.array([0.02 * p.X[0], 0, 0]) if y0 is None else np.asarray(y0)
        t, y, err = _run.simulate_params(p, start, t_end_s, fs_hz)
        if err:
            raise _run.DsrvRunError(f"dsrv run failed: {err}")
        return t, y

    def evaluate(self, designs: Any, **options: Any) -> pd.DataFrame:
        """Every dsrv output for a batch of designs (rom.valves.dsrv.run.evaluate).

        Parameters
        ----------
        designs : DsrvDesign, dict, list of those, or DataFrame
            The batch.
        **options
            simulate, t_end_s, fs_hz, hard_excitation, method.

        Returns
        -------
        pandas.DataFrame
            ``valve``, the design columns, `outputs`, ``status`` and ``message``.

        Raises
        ------
        InvalidOptionError
            An unknown method.
        UnknownParameterError
            A column that is not a dsrv field.
        """
        return _run.evaluate(designs, **options)

    def check(self, design: _design.DsrvDesign, flows_lpm: Iterable[float] | None = None,
              temps_c: Iterable[float] | None = None, set_pressure_mpa: float | None = None,
              spec: Mapping[str, Any] | None = None, **options: Any) -> dict[str, Any]:
        """The relief-valve check over the envelope (rom.valves.dsrv.check) against `spec`
        (default: spec_defaults; set_pressure_mpa = 0 leaves the set pressure unchecked).

        Parameters
        ----------
        design : DsrvDesign
            The design.
        flows_lpm : sequence of float, optional
            The flows [L/min]; None: the envelope's.
        temps_c : sequence of float, optional
            The fluid temperatures [degC]; None: the envelope's.
        set_pressure_mpa : float, optional
            The set pressure [MPa]; None: the spec's.
        spec : dict, optional
            Limits over spec_defaults.
        **options
            Passed to `evaluate`.

        Returns
        -------
        dict
            `rom.valves.dsrv.check.relief_check`'s result: table, verdicts, summary.
        """
        from rom.valves.dsrv.check import relief_check

        spec = {**self.spec_defaults, **(spec or {})}
        if set_pressure_mpa is None:
            set_pressure_mpa = spec["set_pressure_mpa"]
        return relief_check(design, self, flows_lpm, temps_c, set_pressure_mpa, spec,
                            **options)

    def ramp_windows(self, design: _design.DsrvDesign, lo_lpm: float, hi_lpm: float,
                     rate_lpm_s: float, **options: Any) -> pd.DataFrame:
        """The rig's up-and-down flow ramp, in windows (rom.valves.dsrv.ramp).

        Parameters
        ----------
        design : DsrvDesign
            The design.
        lo_lpm : float
            The lowest flow [L/min], > 0.
        hi_lpm : float
            The highest flow [L/min], > lo_lpm.
        rate_lpm_s : float
            The sweep rate [L/min/s], > 0.
        **options
            fs_hz, window_s, settle_s, kick of `ramp_windows`.

        Returns
        -------
        pandas.DataFrame
            One row per window: leg, flow_lpm, x_pp_mm, impacts, p_in_mean_mpa, loud.

        Raises
        ------
        InvalidOptionError
            An invalid flow range or rate.
        """
        from rom.valves.dsrv.ramp import ramp_windows

        return ramp_windows(self, design, lo_lpm, hi_lpm, rate_lpm_s, **options)

    def ramp_transitions(self, windows: pd.DataFrame) -> dict[str, Any]:
        """The quench and onset flows of a ramp, and its hysteresis (ramp.transitions).

        Parameters
        ----------
        windows : pandas.DataFrame
            `ramp_windows`' frame.

        Returns
        -------
        dict
            The transitions per leg, ``hysteresis_lpm``, the impacts and chatter ranges.
        """
        from rom.valves.dsrv.ramp import transitions

        return transitions(windows)

    def search_problem(self) -> types.ModuleType:
        """The relief-valve question of a search (rom.valves.dsrv.search).

        Returns
        -------
        module
            `rom.valves.dsrv.search` (derive, grid, score, verify, ...).
        """
        from rom.valves.dsrv import search

        return search

    def hopf_flows_lpm(self, design: _design.DsrvDesign, lo_lpm: float = 0.01,
                       hi_lpm: float | None = None, points: int = 400) -> list[dict[str, Any]]:
        """The flows where the linearization's margin changes sign (Hopf points) between
        lo and hi (default: the flow that opens the valve fully), each with the crossing
        frequency [Hz] and whether the equilibrium gains or loses stability as the
        flow grows.

        Parameters
        ----------
        design : DsrvDesign
            The design; its own flow is not used.
        lo_lpm : float
            The lowest flow searched [L/min], > 0.
        hi_lpm : float, optional
            The highest [L/min]; None: the flow of full lift.
        points : int
            The log-spaced grid the sign changes are bracketed on.

        Returns
        -------
        list of dict
            Per crossing, by flow: ``flow_lpm``, ``freq_hz`` and ``kind``
            ("loses stability" or "gains stability" as the flow grows).
        """
        p = self.params(design)
        g = _model.groups(p)
        if hi_lpm is None:  # the full-lift flow: y = Y
            y = g["Y"][0]
            hi_lpm = float(y * np.sqrt(y + g["delta"][0]) * g["Q_r"][0] * 6e4)

        def margin(q_lpm: float) -> float:
            return cast(float, _model.linearize(p.with_flow(np.array([q_lpm / 6e4])))[2][0])

        grid = np.geomspace(lo_lpm, hi_lpm, points)
        m = _model.linearize(p.take(np.zeros(points, int)).with_flow(grid / 6e4))[2]
        out = []
        for i in np.flatnonzero(np.sign(m[:-1]) != np.sign(m[1:])):
            q = brentq(margin, grid[i], grid[i + 1], xtol=1e-14 * grid[i], rtol=1e-15)
            freq = _model.linearize(p.with_flow(np.array([q / 6e4])))[3][0]
            out.append({"flow_lpm": float(q), "freq_hz": float(freq),
                        "kind": "loses stability" if m[i] > 0 else "gains stability"})
        return out


DSRV = DsrvValve()


__all__ = ["DsrvValve", "DSRV"]
