"""The [rig] section: the virtual test rig's procedures as the paper's bench ran them. The
paper gives its commands in mA only, so the command -> flow map is a table here (linear in
|mA| by default, 8 mA at the envelope's top flow)."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import model_validator

from rom.config.section import Section
from rom.config.section import key as _f


class RigConfig(Section):
    """The virtual test rig (`poppet rig staircase|ramp|step|paper`): the paper's steady-flow
    staircase, ramps and steps, simulated.

    Attributes
    ----------
    command_ma : tuple of float
        Servo command breakpoints of the command -> flow map [|mA|]: at least two, increasing
        from >= 0.
    command_flow_lpm : tuple of float
        The supply flow at each breakpoint [L/min]: as many values, >= 0, not decreasing.
    staircase_ma : tuple of float
        The steady-flow test's commands [mA], held in turn.
    dwell_s : float
        How long each staircase step is held [s], in [0.1, 600]; figures over its second half.
    ramp_rates_ma_per_s : tuple of float
        The dynamic-flow test's ramp rates [mA/s].
    ramp_ma : tuple of float
        A ramp's round trip [mA]: from the first command to the second and back.
    step_ma : tuple of float
        The step test [mA]: from the first command to the second.
    step_rise_ms : float
        Rise time of the step's flow [ms], in [0, 1e4].
    step_duration_ms : float
        How long the step is recorded [ms], in [1, 1e5].
    fluid_temp_c : float
        Fluid temperature of the paper procedures [degC], in [0, 100].
    orifices_mm : tuple of float
        `poppet rig paper`: the paper's four pistons' orifice diameters [mm].
    window_s : float
        Short-time window of the ramps' noise and self-excitation [s], in [0.02, 10].
    hop_s : float
        Hop between windows [s], in [0.005, 10] and not over `window_s`.
    method : {"fast", "reference"}
        The integrator (the reference is slow: short ramps only).

    Raises
    ------
    ConfigError
        From `RigConfig.parse` (the config file's [rig] table): a value outside its range, a
        map whose breakpoints and flows differ in number or do not increase, hop_s > window_s.

    Examples
    --------
    >>> from studies.rig.config import RigConfig
    >>> rc = RigConfig.parse({"command_flow_lpm": [0.0, 10.0]})
    >>> rc.dwell_s, rc.command_flow_lpm
    (0.5, (0.0, 10.0))
    >>> rc.flow_lpm([-8.0, 4.0]).tolist()
    [10.0, 5.0]
    """

    section: ClassVar[str] = "rig"
    order: ClassVar[int] = 45

    command_ma: tuple[float, ...] = _f((0.0, 8.0), "servo command breakpoints of the "
                                       "command -> flow map (|mA|)", "mA", min_length=2)
    command_flow_lpm: tuple[float, ...] = _f((0.0, 12.0), "the supply flow at each command "
                                             "breakpoint", "L/min", min_length=2)
    staircase_ma: tuple[float, ...] = _f(tuple(float(v) for v in range(-8, 9)), "the "
                                         "steady-flow test's commands, held in turn", "mA",
                                         min_length=1)
    dwell_s: float = _f(0.5, "how long each staircase step is held (figures over its "
                        "second half)", "s", ge=0.1, le=600)
    ramp_rates_ma_per_s: tuple[float, ...] = _f((1.0, 2.0, 4.0), "the dynamic-flow test's "
                                                "ramp rates", "mA/s", min_length=1)
    ramp_ma: tuple[float, float] = _f((-8.0, 8.0), "a ramp's round trip: from the first "
                                      "command to the second and back", "mA")
    step_ma: tuple[float, float] = _f((0.0, 8.0), "the step test: from the first command to "
                                      "the second", "mA")
    step_rise_ms: float = _f(1.0, "rise time of the step's flow", "ms", ge=0, le=1e4)
    step_duration_ms: float = _f(100.0, "how long the step is recorded", "ms", ge=1, le=1e5)
    fluid_temp_c: float = _f(40.0, "fluid temperature of the paper procedures", "degC", ge=0,
                             le=100)
    orifices_mm: tuple[float, ...] = _f((1.8, 2.0, 2.2, 2.5), "`poppet rig paper`: the "
                                        "paper's four pistons' orifice diameters", "mm",
                                        min_length=1)
    window_s: float = _f(0.1, "short-time window of the ramps' noise and self-excitation",
                         "s", ge=0.02, le=10)
    hop_s: float = _f(0.05, "hop between windows", "s", ge=0.005, le=10)
    method: Literal["fast", "reference"] = _f("fast", "integrator (the reference needs 2-18 "
                                              "s per valve-second: short ramps only)", "name")

    @model_validator(mode="after")
    def _map(self):
        ma, q = np.asarray(self.command_ma), np.asarray(self.command_flow_lpm)
        if len(ma) != len(q):
            raise ValueError(f"command_ma ({len(ma)}) and command_flow_lpm ({len(q)}) must "
                             "have as many values")
        if (np.diff(ma) <= 0).any() or ma[0] < 0:
            raise ValueError("command_ma must increase from |mA| >= 0")
        if (q < 0).any() or (np.diff(q) < 0).any():
            raise ValueError("command_flow_lpm must be >= 0 and not decrease")
        if self.hop_s > self.window_s:
            raise ValueError(f"hop_s = {self.hop_s} must not exceed window_s = "
                             f"{self.window_s}")
        return self

    def flow_lpm(self, command_ma) -> np.ndarray:
        """The supply flow [L/min] of servo commands [mA] (the sign is the direction: the
        compensator sees |mA|); beyond the table, its end values.

        Parameters
        ----------
        command_ma : float or array_like
            Servo commands [mA], either sign.

        Returns
        -------
        numpy.ndarray
            The supply flow [L/min] of each command, interpolated linearly in the map.
        """
        return np.interp(np.abs(np.asarray(command_ma, dtype=float)), self.command_ma,
                         self.command_flow_lpm)


__all__ = ["RigConfig"]
