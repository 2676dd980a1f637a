"""The poppet (the compensator's cone poppet valve, the workbench's first and default valve
type) as a rom.valves.ValveModel: its design, physics and evaluation are rom's own modules;
what the applications above rom take from it (the default space, envelope, spec defaults,
tolerances, calibration priors) is defined here."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    import pandas as pd

    from rom.batch import DesignColumns
    from rom.design import Design, FieldSpec
    from rom.physics.params import ModelParams
    from rom.queries import Equilibrium, LinearStability
    from rom.simulate import Trajectory

# The sampled design space of a dataset ({lo, hi} ranges; a number holds a field fixed).
DEFAULT_SPACE: dict[str, Any] = {
    "orifice_diameter_mm": {"lo": 1.0, "hi": 3.0}, "seat_diameter_mm": {"lo": 4.0, "hi": 6.0},
    "cone_half_angle_deg": {"lo": 20.0, "hi": 45.0},
    "spool_diameter_mm": {"lo": 7.0, "hi": 10.0}, "spool_mass_g": {"lo": 4.0, "hi": 12.0},
    "spring_rate_n_per_mm": {"lo": 4.0, "hi": 12.0},
    "spring_preload_mm": {"lo": 2.0, "hi": 4.0}, "max_stroke_mm": {"lo": 0.5, "hi": 1.5},
    "radial_clearance_um": {"lo": 4.0, "hi": 8.0}, "guide_length_mm": {"lo": 3.0, "hi": 8.0},
    "damping_length_mm": {"lo": 2.0, "hi": 10.0}, "inlet_volume_cm3": {"lo": 4.0, "hi": 15.0},
    "flow_lpm": {"lo": 2.0, "hi": 12.0}, "tank_pressure_mpa": {"lo": 0.3, "hi": 0.7},
    "fluid_temp_c": {"lo": 0.0, "hi": 80.0}, "bulk_modulus_mpa": {"lo": 800.0, "hi": 1600.0},
    "ripple_pct": {"lo": 0.5, "hi": 5.0}, "ripple_freq_hz": {"lo": 400.0, "hi": 800.0},
    "orifice_count": 4, "spool_top_volume_cm3": 0.05, "return_volume_cm3": 10.0,
    "return_line_diameter_mm": 6.0, "return_line_length_m": 2.0}
# The operating points a design is judged over (the search's and the analyses' envelope).
ENVELOPE = {"flow_lpm": (2.0, 4.5, 7.0, 9.5, 12.0), "fluid_temp_c": (0.0, 40.0, 80.0),
            "ripple_freq_hz": (400.0, 600.0, 800.0)}
SPEC_DEFAULTS = {"rated_flow_lpm": 7.0, "rated_temp_c": 40.0, "regulation_pct": 15.0,
                 "cracking_pct": 10.0, "stroke_reserve_min": 0.10}
# What the surrogates learn (the first is the margin: the stable label and the search read it)
TARGETS = ("stability_margin", "oaspl_proxy_db", "band_200_800_db", "freq_hz",
           "oaspl_worst_db", "band_worst_db")
# Manufacturing tolerances: abs in the field's unit or rel, uniform on +-tol or normal with
# sigma = tol / 3.
DEFAULT_TOLERANCES = {
    "orifice_diameter_mm": {"abs": 0.02, "dist": "uniform"},
    "radial_clearance_um": {"abs": 1.0, "dist": "uniform"},
    "spring_rate_n_per_mm": {"rel": 0.05, "dist": "normal"},
    "spring_preload_mm": {"abs": 0.05, "dist": "uniform"},
    "seat_diameter_mm": {"abs": 0.01, "dist": "uniform"},
    "spool_diameter_mm": {"abs": 0.01, "dist": "uniform"},
    "cone_half_angle_deg": {"abs": 0.25, "dist": "uniform"},
    "spool_mass_g": {"rel": 0.02, "dist": "normal"},
    "max_stroke_mm": {"abs": 0.02, "dist": "uniform"}}
# Calibration priors of the coefficients nobody measured for the user's valve. Ranges wide
# enough to hold any plausible valve; the "absent" value of air and friction keeps a prior
# mass (the paper's choice, 0, stays a hypothesis the data can test).
PRIORS = {
    "discharge_coeff": "uniform(0.5, 0.9)",
    "orifice_coeff": "uniform(0.5, 0.9)",
    "jet_force_coeff": "uniform(0.2, 1.0)",
    "bulk_modulus_mpa": "uniform(800, 2000)",
    "air_fraction_pct": "uniform(0, 2, p_zero=0.2)",
    "coulomb_friction_n": "uniform(0, 1, p_zero=0.2)"}


class PoppetValve:
    name = "poppet"
    description = "direct-acting cone poppet valve with return orifices through the spool"
    states: tuple[str, ...] = ("x [m]", "v [m/s]", "p1 [Pa]", "p2 [Pa]", "p3 [Pa]")
    default_space = DEFAULT_SPACE
    envelope = ENVELOPE
    spec_defaults = SPEC_DEFAULTS
    tolerances = DEFAULT_TOLERANCES
    priors = PRIORS
    targets: tuple[str, ...] = TARGETS
    class_target = "hard_excited"
    config_defaults: dict[str, dict[str, Any]] = {}  # the sections' own defaults are the poppet's
    # its surrogate inputs beyond the design columns are rom.surrogate.features' own (they
    # include nonlinear runs released from the stop); another type gives hybrid_features()

    @property
    def design_columns(self) -> tuple[str, ...]:
        from rom.design import DESIGN_COLUMNS

        return DESIGN_COLUMNS

    @property
    def option_fields(self) -> dict[str, tuple[str, tuple[str, ...]]]:
        from rom.design import OPTION_FIELDS

        return OPTION_FIELDS

    def columns(self, designs: Any) -> DesignColumns:
        """The design columns of a query, defaults filled (rom.batch.design_columns).

        Parameters
        ----------
        designs : Design, dict, list of those, or DataFrame
            The query, in any form `rom.evaluate` takes.

        Returns
        -------
        DesignColumns
            ``{column: numpy array}`` for every design column.

        Raises
        ------
        UnknownParameterError
            A column or key that is not a design field.
        """
        from rom.batch import design_columns

        return design_columns(designs)

    def validation_messages(self, cols: Mapping[str, Any]) -> np.ndarray:
        """Why each row of design columns is not a valid design (rom.design).

        Parameters
        ----------
        cols : dict
            Design columns, as `columns` gives them.

        Returns
        -------
        numpy.ndarray of str
            ``""`` per valid row, else the message naming the field, value and range.
        """
        from rom.design import validation_messages

        return validation_messages(cols)

    @property
    def design_class(self) -> type[Design]:
        from rom.design import Design

        return Design

    @property
    def fields(self) -> tuple[FieldSpec, ...]:
        from rom.design import FIELDS

        return FIELDS

    @property
    def field_by_name(self) -> dict[str, FieldSpec]:
        from rom.design import FIELD_BY_NAME

        return FIELD_BY_NAME

    @property
    def roles(self) -> dict[str, str]:
        from rom.design import ROLE_OF

        return ROLE_OF

    @property
    def outputs(self) -> dict[str, tuple[str, str]]:
        from rom.schema import OUTPUT_SCHEMA

        return OUTPUT_SCHEMA

    def design(self, **values: Any) -> Design:
        """A poppet design.

        Parameters
        ----------
        **values
            Any design field by name; the others take their nominal values.

        Returns
        -------
        Design
            The frozen, validated design.

        Raises
        ------
        InvalidDesignError
            An unknown field or a value outside its range.
        """
        return self.design_class(**values)

    def design_from_dict(self, values: Mapping[str, Any]) -> Design:
        """A poppet design from a mapping (a design file's, a frame row's).

        Parameters
        ----------
        values : mapping
            Field names to values; a ``valve`` entry is dropped.

        Returns
        -------
        Design
            The design.

        Raises
        ------
        InvalidDesignError
            An unknown field or an invalid value.
        """
        # no "valve" key: from_dict gives the poppet's Design
        return cast("Design", self.design_class.from_dict(
            {k: v for k, v in values.items() if k != "valve"}))

    def params(self, designs: Any) -> ModelParams:
        """The SI model parameters of valid designs.

        Parameters
        ----------
        designs : Design, dict, list of those, or DataFrame
            The designs.

        Returns
        -------
        ModelParams
            One entry per design.

        Raises
        ------
        InvalidDesignError
            An invalid design (strict preparation).
        """
        from rom.batch import prepare

        return prepare(designs, strict=True).params

    def rhs(self, t: float, y: npt.ArrayLike, params: ModelParams) -> np.ndarray:
        """dy/dt of the full model (rom.physics.model.vector_field).

        Parameters
        ----------
        t : float
            Time [s] (the supply ripple's phase).
        y : numpy.ndarray
            States (n, 5): x [m], v [m/s], p1, p2, p3 [Pa].
        params : ModelParams
            The n designs.

        Returns
        -------
        numpy.ndarray
            dy/dt, shape (n, 5).
        """
        from rom.physics.model import vector_field

        return vector_field(t, np.asarray(y, float).T, params).T

    def jacobian(self, t: float, y: npt.ArrayLike, params: ModelParams) -> np.ndarray:
        """The exact Jacobian of `rhs`.

        Parameters
        ----------
        t : float
            Time [s].
        y : numpy.ndarray
            States (n, 5).
        params : ModelParams
            The n designs.

        Returns
        -------
        numpy.ndarray
            Shape (n, 5, 5).
        """
        from rom.physics.model import vector_field

        return np.moveaxis(
            vector_field(t, np.asarray(y, float).T, params, jacobian=True)[1], -1, 0)

    def autonomous(self, design: Design) -> tuple[Callable[[npt.ArrayLike], np.ndarray],
                                                   np.ndarray, np.ndarray,
                                                   Callable[[npt.ArrayLike], np.ndarray]]:
        """(f(y) -> dy/dt of one state vector (5,) with the ripple off, the equilibrium
        y_eq (5,), the states' scale, J(y) -> the exact Jacobian (5, 5)): the vector field
        the dynamics work on, on the compiled scalar copy of the model.

        Parameters
        ----------
        design : Design
            The design (its ripple is set to 0).

        Returns
        -------
        f : callable
            ``f(y) -> dy/dt`` of one state (5,).
        y_eq : numpy.ndarray
            The equilibrium (5,).
        scale : numpy.ndarray
            The states' scale: X [m], X omega0 [m/s], 1 MPa for each pressure.
        jac : callable
            ``jac(y) -> (5, 5)``, the exact Jacobian.
        """
        from rom.physics.compiled.model import pack_params, vector_field_1
        from rom.physics.equilibrium import solve_equilibrium

        p = self.params(design.replace(ripple_pct=0.0))
        eq = solve_equilibrium(p)
        q = pack_params(p)[0]
        q0 = float(p.Q0[0])
        dy, jac = np.zeros(5), np.zeros((5, 5))

        def f(y: npt.ArrayLike) -> np.ndarray:
            vector_field_1(0.0, np.asarray(y, float), q, q0, dy, jac, False)
            return dy.copy()

        def j(y: npt.ArrayLike) -> np.ndarray:
            vector_field_1(0.0, np.asarray(y, float), q, q0, dy, jac, True)
            return jac.copy()

        x = float(p.X[0])
        return f, eq.y[0], np.array([x, x * float(np.sqrt(p.K[0] / p.m[0])), 1e6, 1e6, 1e6]), j

    def equilibrium(self, design: Design) -> Equilibrium:
        """The steady state of a design (rom.queries.equilibrium).

        Parameters
        ----------
        design : Design
            The design.

        Returns
        -------
        rom.queries.Equilibrium
            The lift [mm] and the three chamber pressures [MPa].
        """
        from rom.queries import equilibrium

        return equilibrium(design)

    def linear_stability(self, design: Design) -> LinearStability:
        """The linearization at the equilibrium (rom.queries.linear_stability).

        Parameters
        ----------
        design : Design
            The design.

        Returns
        -------
        rom.queries.LinearStability
            The stability margin, its frequency [Hz] and the eigenvalues.
        """
        from rom.queries import linear_stability

        return linear_stability(design)

    def simulate(self, design: Design, **options: Any) -> Trajectory:
        """A time run of the full model (rom.simulate.simulate).

        Parameters
        ----------
        design : Design
            The design.
        **options
            As `rom.simulate`.

        Returns
        -------
        Trajectory
            The samples ``t`` [s] and states ``y`` (SI), ``status`` and ``message``.
        """
        from rom.simulate import simulate

        return simulate(design, **options)

    def evaluate(self, designs: Any, **options: Any) -> pd.DataFrame:
        """Every output for a batch of designs (rom.evaluate).

        Parameters
        ----------
        designs : Design, dict, list of those, or DataFrame
            The batch.
        **options
            As `rom.evaluate`.

        Returns
        -------
        pandas.DataFrame
            The design columns and the outputs, a ``status`` per row.
        """
        from rom.evaluation import evaluate

        return evaluate(designs, **options)


POPPET = PoppetValve()


__all__ = ["DEFAULT_SPACE", "ENVELOPE", "SPEC_DEFAULTS", "TARGETS", "DEFAULT_TOLERANCES", "PRIORS",
           "PoppetValve", "POPPET"]
