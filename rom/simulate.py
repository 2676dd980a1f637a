"""Nonlinear time simulation of one design (PHYSICS.md §4): from rest on the seat with
p1 = p2 = p3 = p_t, supply Qin(t) from t = 0."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rom.batch import prepare
from rom.design import Design
from rom.physics.acoustics import SAMPLE_RATE_HZ
from rom.solvers import integrator, rest_state


@dataclass
class Trajectory:
    """Sampled trajectory of one design: t [s], states (T, 5) = x [m], v [m/s], p1..p3 [Pa]."""

    t: np.ndarray
    states: np.ndarray
    status: str
    message: str

    @property
    def x_mm(self):
        return self.states[:, 0] * 1e3

    @property
    def p1_mpa(self):
        return self.states[:, 2] / 1e6

    @property
    def p2_mpa(self):
        return self.states[:, 3] / 1e6

    @property
    def p3_mpa(self):
        return self.states[:, 4] / 1e6


def simulate(design: Design, t_end_s: float = 0.2, method: str = "fast",
             fs_hz: float = SAMPLE_RATE_HZ) -> Trajectory:
    """Simulate one design over [0, t_end_s], sampled at fs_hz."""
    from rom.options import number_option

    t_end_s = number_option("t_end_s", t_end_s, 0, 10, lo_open=True, unit="s")
    fs_hz = number_option("fs_hz", fs_hz, 1_000, 2e6, unit="Hz")
    run_fn = integrator(method)
    p = prepare(design, strict=True).params
    run = run_fn(p, rest_state(p), 0.0, float(t_end_s), fs_hz)
    return Trajectory(run.t, run.y[0], str(run.status[0]), str(run.message[0]))
