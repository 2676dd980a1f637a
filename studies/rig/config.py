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
    staircase, ramps and steps, simulated."""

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
        compensator sees |mA|); beyond the table, its end values."""
        return np.interp(np.abs(np.asarray(command_ma, dtype=float)), self.command_ma,
                         self.command_flow_lpm)


__all__ = ["RigConfig"]
