"""Coexisting attractors (docs/physics.md §5.7): near the stability boundary a
linearly stable equilibrium can coexist with a full-stroke limit cycle (a subcritical Hopf).

Two runs per linearly stable design, both released from the stroke limit (x = X, v = 0,
chambers at their equilibrium pressures):
- ripple off, to 3/4 of t_end (0.15 s): `hard_excited` when x peak-to-peak over the last 10 ms
  (0.14-0.15 s) is above 30 % of the stroke. Taking x_pp over all of [0.10, 0.15] s is simpler, but
  that also flags a slowly *decaying* oscillation (margin < 0.01: at 1.85 mm, margin +0.007,
  the released swing falls from 0.35 to 0.1 mm across the window) as a second attractor.
  A sustained orbit keeps its amplitude to the end, so the end of the window decides; the two
  criteria agree wherever the margin exceeds 0.01 (benchmarks/bench_attractors.py measures it);
- ripple on, to t_end, the window metrics of the run from rest: the second noise estimate;
  the worst of it and the run from rest is `oaspl_worst_db` / `band_worst_db`.
Linearly unstable designs reach their limit cycle from rest: no extra runs, `hard_excited`
False, the worst noise is that of the run from rest."""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from rom.physics.acoustics import count_impacts, window_metrics
from rom.physics.equilibrium import EquilibriumBatch
from rom.physics.params import ModelParams
from rom.status import OK


class RecordedRun(Protocol):
    """What the physics reads of an integrator's run (rom.solvers.Run is one; the solvers sit
    above this floor and come in as run_fn)."""

    t: np.ndarray  # (T,) [s]
    y: np.ndarray  # (n, T, 5) SI states
    status: np.ndarray  # per design: "ok" or a failure code
    message: np.ndarray  # per design: "" or what went wrong


HARD_X_PP_FRACTION = 0.3  # sustained orbits measured: 0.5-1.4 mm; decaying ones < 0.15 mm
SUSTAINED_SEGMENT_S = 0.01  # the last 10 ms of the ripple-off run decide (several periods)
RELEASED_FREE_END = 0.75  # the ripple-off run ends at 3/4 of t_end (0.15 s of 0.2 s)
RELEASED_COLUMNS = ("released_x_pp_mm", "released_impacts", "released_oaspl_db",
                    "released_band_db", "released_p_in_mean_mpa", "released_p_in_pp_mpa")


def released_state(p: ModelParams, eq: EquilibriumBatch) -> np.ndarray:
    """x = X (the stroke limit), v = 0, p1..p3 at their equilibrium values: (n, 5).

    Parameters
    ----------
    p : ModelParams
        The designs (X).
    eq : EquilibriumBatch
        Their equilibria.

    Returns
    -------
    numpy.ndarray
        Initial states (x, v, p1, p2, p3) [m, m/s, Pa, Pa, Pa], shape (n, 5).

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.attractors import released_state
    >>> from rom.physics.equilibrium import solve_equilibrium
    >>> p = prepare(Design()).params
    >>> y0 = released_state(p, solve_equilibrium(p, compiled=False))
    >>> y0.shape, float(y0[0, 0]) == float(p.X[0])
    ((1, 5), True)
    """
    y = eq.y.copy()
    y[:, 0] = p.X
    y[:, 1] = 0.0
    return y


def released_free_run(p: ModelParams, eq: EquilibriumBatch, run_fn: Callable[..., RecordedRun],
                      t_end_s: float, fs_hz: float, record_from: float | None = None
                      ) -> tuple[RecordedRun, np.ndarray, np.ndarray]:
    """The ripple-off run released from the stroke limit, to 3/4 t_end (recorded from
    `record_from`, default t_end/2); the x peak-to-peak it sustains [m] (over its last
    SUSTAINED_SEGMENT_S, at most the recorded window) and the verdict (above 30 % of X).

    Parameters
    ----------
    p : ModelParams
        The designs (run with the ripple off).
    eq : EquilibriumBatch
        Their equilibria (the chamber pressures of the released state).
    run_fn : callable
        An integrator, run_fn(p, y0, t0, t1, fs_hz, record_from=...) -> rom.solvers.Run
        (e.g. rom.solvers.integrator("fast")).
    t_end_s : float
        The evaluation's run length [s]; the run ends at RELEASED_FREE_END t_end_s.
    fs_hz : float
        Output sample rate [Hz].
    record_from : float, optional
        First recorded time [s] (default t_end_s / 2).

    Returns
    -------
    run : rom.solvers.Run
        The recorded run.
    sustained : numpy.ndarray
        x peak-to-peak [m] over the end of the run, per design.
    hard : numpy.ndarray
        Boolean per design: `sustained` is above HARD_X_PP_FRACTION of the stroke.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.attractors import released_free_run
    >>> from rom.physics.equilibrium import solve_equilibrium
    >>> from rom.solvers import integrator
    >>> p = prepare(Design()).params
    >>> run, sustained, hard = released_free_run(  # doctest: +SKIP
    ...     p, solve_equilibrium(p), integrator("fast"), 0.2, 50_000.0)
    """
    t1 = RELEASED_FREE_END * t_end_s
    run = run_fn(p.without_ripple(), released_state(p, eq), 0.0, t1, fs_hz,
                 record_from=t_end_s / 2 if record_from is None else record_from)
    late = run.t >= max(t1 - SUSTAINED_SEGMENT_S, t_end_s / 2) - 0.5 / fs_hz
    x = run.y[:, late, 0]
    sustained = x.max(axis=1) - x.min(axis=1)
    return run, sustained, sustained > HARD_X_PP_FRACTION * p.X


def released_outputs(p: ModelParams, eq: EquilibriumBatch, run_fn: Callable[..., RecordedRun],
                     t_end_s: float, fs_hz: float, transmission_loss_db: float,
                     background_db: float
                     ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """The two released runs of designs `p` (all linearly stable): columns, status, message.

    released_x_pp_mm: the ripple-off run's sustained x peak-to-peak (its last 10 ms);
    released_impacts: its contacts over [t_end/2, 3/4 t_end];
    released_oaspl_db / released_band_db / released_p_in_*: the ripple-on run over
    [t_end/2, t_end].

    Parameters
    ----------
    p : ModelParams
        The designs (all linearly stable).
    eq : EquilibriumBatch
        Their equilibria.
    run_fn : callable
        An integrator, run_fn(p, y0, t0, t1, fs_hz, record_from=...) -> rom.solvers.Run.
    t_end_s : float
        The evaluation's run length [s].
    fs_hz : float
        Output sample rate [Hz].
    transmission_loss_db : float
        Fluid-to-air transmission loss [dB].
    background_db : float
        Background level [dB].

    Returns
    -------
    cols : dict of str to numpy.ndarray
        RELEASED_COLUMNS and hard_excited, per design.
    status : numpy.ndarray
        Per design "ok" or the failure code of the first failed run (object array).
    message : numpy.ndarray
        Per design '' or the failure, prefixed "run released from the stroke limit: ".

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.attractors import released_outputs
    >>> from rom.physics.equilibrium import solve_equilibrium
    >>> from rom.solvers import integrator
    >>> p = prepare(Design()).params
    >>> cols, status, message = released_outputs(  # doctest: +SKIP
    ...     p, solve_equilibrium(p), integrator("fast"), 0.2, 50_000.0, 100.0, 40.0)
    """
    free, sustained, hard = released_free_run(p, eq, run_fn, t_end_s, fs_hz)
    forced = run_fn(p, released_state(p, eq), 0.0, t_end_s, fs_hz, record_from=t_end_s / 2)
    y = forced.y
    m_forced = window_metrics(y[:, :, 0], y[:, :, 3], y[:, :, 4], p.X, fs_hz,
                              transmission_loss_db, background_db, p1=y[:, :, 2])
    cols = {"released_x_pp_mm": sustained * 1e3,
            "released_impacts": count_impacts(free.y[:, :, 0], p.X),
            "released_oaspl_db": m_forced["oaspl_proxy_db"],
            "released_band_db": m_forced["band_200_800_db"],
            "released_p_in_mean_mpa": m_forced["p_in_mean_mpa"],
            "released_p_in_pp_mpa": m_forced["p_in_pp_mpa"],
            "hard_excited": hard}
    ok_free = free.status == OK
    status = np.where(ok_free, forced.status, free.status)
    message = np.where(ok_free, forced.message, free.message)
    message = np.array([f"run released from the stroke limit: {m}" if m else ""
                        for m in message], dtype=object)
    return cols, status.astype(object), message


__all__ = ["HARD_X_PP_FRACTION", "SUSTAINED_SEGMENT_S", "RELEASED_FREE_END", "RELEASED_COLUMNS",
           "released_state", "released_free_run", "released_outputs"]
