"""Nonlinear time simulation of one design (docs/model.md): from rest on the seat with
p1 = p2 = p3 = p_t, supply Qin(t) from t = 0."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from rom.batch import prepare
from rom.design import Design
from rom.physics.acoustics import SAMPLE_RATE_HZ
from rom.solvers import integrator, rest_state

# The five states: name in the public units, SI column of `states`, factor from SI.
STATES: tuple[tuple[str, str, float], ...] = (
    ("x_mm", "mm", 1e3), ("v_mm_per_s", "mm/s", 1e3), ("p1_mpa", "MPa", 1e-6),
    ("p2_mpa", "MPa", 1e-6), ("p3_mpa", "MPa", 1e-6))


@dataclass(repr=False)
class Trajectory:
    """Sampled trajectory of one design. `t` [s] and `states` (T, 5) in SI (x [m], v [m/s],
    p1, p2, p3 [Pa]) are what the solvers work in; the named accessors (`x_mm`,
    `v_mm_per_s`, `p1_mpa` ... `p3_mpa`, `t_ms`) and `to_frame()` are in the public units.

    Attributes
    ----------
    t : numpy.ndarray
        Sample times [s], (T,).
    states : numpy.ndarray
        States (x, v, p1, p2, p3) [m, m/s, Pa, Pa, Pa], (T, 5).
    status : str
        "ok" or a failure code of rom.status.
    message : str
        Why the run failed ('' when it did not).

    Examples
    --------
    >>> import numpy as np
    >>> from rom.simulate import Trajectory
    >>> run = Trajectory(np.array([0.0, 1e-3]), np.array([[0, 0, 5e5, 5e5, 5e5],
    ...                                                   [1e-4, 0, 1.9e6, 6e5, 5e5]]), "ok", "")
    >>> run.x_mm, run.to_frame().columns.tolist()
    (array([0. , 0.1]), ['t_ms', 'x_mm', 'v_mm_per_s', 'p1_mpa', 'p2_mpa', 'p3_mpa'])
    """

    t: NDArray[np.float64]
    states: NDArray[np.float64]
    status: str
    message: str

    @property
    def t_ms(self) -> NDArray[np.float64]:
        return self.t * 1e3

    @property
    def x_mm(self) -> NDArray[np.float64]:
        return self.states[:, 0] * 1e3

    @property
    def v_mm_per_s(self) -> NDArray[np.float64]:
        return self.states[:, 1] * 1e3

    @property
    def p1_mpa(self) -> NDArray[np.float64]:
        return self.states[:, 2] / 1e6

    @property
    def p2_mpa(self) -> NDArray[np.float64]:
        return self.states[:, 3] / 1e6

    @property
    def p3_mpa(self) -> NDArray[np.float64]:
        return self.states[:, 4] / 1e6

    def to_frame(self) -> pd.DataFrame:
        """t_ms and the five named states in mm, mm/s and MPa (units in .attrs["units"]).

        Returns
        -------
        pandas.DataFrame
            One row per sample: t_ms [ms], x_mm [mm], v_mm_per_s [mm/s], p1_mpa, p2_mpa,
            p3_mpa [MPa].
        """
        df = pd.DataFrame({"t_ms": self.t_ms, **{name: self.states[:, j] * k for j, (name, _, k)
                                                 in enumerate(STATES)}})
        df.attrs["units"] = {"t_ms": "ms", **{name: unit for name, unit, _ in STATES}}
        return df

    def __repr__(self) -> str:
        if not len(self.t):
            return f"Trajectory(status={self.status!r}, no samples; {self.message})"
        fs = (len(self.t) - 1) / (self.t[-1] - self.t[0]) if len(self.t) > 1 else float("nan")
        x = self.x_mm
        tail = f", message={self.message!r}" if self.message else ""
        return (f"Trajectory(status={self.status!r}, {len(self.t)} samples over "
                f"{self.t[0] * 1e3:.4g}-{self.t[-1] * 1e3:.4g} ms at {fs / 1e3:.4g} kHz; "
                f"x_mm {np.nanmin(x):.4g}..{np.nanmax(x):.4g}, p1_mpa "
                f"{np.nanmin(self.p1_mpa):.4g}..{np.nanmax(self.p1_mpa):.4g}; .to_frame() "
                f"for the states in mm, mm/s, MPa{tail})")


def simulate(design: Design, t_end_s: float = 0.2, method: str = "fast",
             fs_hz: float = SAMPLE_RATE_HZ) -> Trajectory:
    """Simulate one design from rest over [0, t_end_s] with the full nonlinear model.

    Parameters
    ----------
    design : Design or dict
        One design (a dict: overrides of the nominal). Several designs are refused: simulate
        each one, or use `evaluate` for a batch.
    t_end_s : float
        End of the run [s], in (0, 10].
    method : {"fast", "reference"}
        The compiled integrator, or scipy's LSODA.
    fs_hz : float
        Sample rate of the recorded states [Hz], in [1000, 2e6].

    Returns
    -------
    Trajectory
        The samples `t` [s] and `states` (SI), `status` and `message`; `.to_frame()` gives
        the states in mm, mm/s and MPa.

    Raises
    ------
    InvalidDesignError
        Not one valid design.
    InvalidOptionError
        t_end_s, fs_hz or method out of range (the message names it).

    Examples
    --------
    >>> from rom import Design, simulate
    >>> run = simulate(Design(flow_lpm=3.0), t_end_s=0.05)
    >>> run.status, len(run.t)
    ('ok', 2501)
    """
    from collections.abc import Mapping

    from rom.design import InvalidDesignError
    from rom.errors import number_option

    if not isinstance(design, (Design, Mapping)):
        what = (f"a {type(design).__name__} of {len(design)}" if hasattr(design, "__len__")
                else f"a {type(design).__name__}")
        raise InvalidDesignError(f"simulate takes one design (a Design or a dict of overrides "
                                 f"of the nominal), got {what}: call it once per design, or "
                                 "use rom.evaluate for a batch")
    t_end_s = number_option("t_end_s", t_end_s, 0, 10, lo_open=True, unit="s")
    fs_hz = number_option("fs_hz", fs_hz, 1_000, 2e6, unit="Hz")
    run_fn = integrator(method)
    p = prepare(design, strict=True).params
    run = run_fn(p, rest_state(p), 0.0, float(t_end_s), fs_hz)
    return Trajectory(run.t, run.y[0], str(run.status[0]), str(run.message[0]))


__all__ = ["STATES", "Trajectory", "simulate"]
