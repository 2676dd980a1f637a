"""Coexisting attractors (PHYSICS.md, "Coexisting attractors"): near the stability boundary a
linearly stable equilibrium can coexist with a full-stroke limit cycle (a subcritical Hopf).

Two runs per linearly stable design, both released from the stroke limit (x = X, v = 0,
chambers at their equilibrium pressures):
- ripple off, to 3/4 of t_end (0.15 s), x peak-to-peak over [t_end/2, 3/4 t_end] above 30 % of
  the stroke: `hard_excited`;
- ripple on, to t_end, the window metrics of the run from rest: the second noise estimate;
  the worst of it and the run from rest is `oaspl_worst_db` / `band_worst_db`.
Linearly unstable designs reach their limit cycle from rest: no extra runs, `hard_excited`
False, the worst noise is that of the run from rest."""

from __future__ import annotations

import dataclasses

import numpy as np

from rom.equilibrium import EquilibriumBatch
from rom.metrics import window_metrics
from rom.params import ModelParams

HARD_X_PP_FRACTION = 0.3  # sustained orbits measured: 0.5-1.4 mm; decaying ones < 0.15 mm
RELEASED_FREE_END = 0.75  # the ripple-off run ends at 3/4 of t_end (0.15 s of 0.2 s)
RELEASED_COLUMNS = ("released_x_pp_mm", "released_impacts", "released_oaspl_db",
                    "released_band_db")


def released_state(p: ModelParams, eq: EquilibriumBatch) -> np.ndarray:
    """x = X (the stroke limit), v = 0, p1..p3 at their equilibrium values: (n, 5)."""
    y = eq.y.copy()
    y[:, 0] = p.X
    y[:, 1] = 0.0
    return y


def released_free_run(p: ModelParams, eq: EquilibriumBatch, run_fn, t_end_s: float,
                      fs_hz: float, record_from: float | None = None):
    """The ripple-off run released from the stroke limit, to 3/4 t_end (recorded from
    `record_from`, default t_end/2), and its hard-excitation verdict (x_pp > 30 % of X)."""
    free_p = dataclasses.replace(p, eps=np.zeros(p.n))
    run = run_fn(free_p, released_state(p, eq), 0.0, RELEASED_FREE_END * t_end_s, fs_hz,
                 record_from=t_end_s / 2 if record_from is None else record_from)
    window = run.t >= t_end_s / 2 - 0.5 / fs_hz
    x = run.y[:, window, 0]
    hard = (x.max(axis=1) - x.min(axis=1)) > HARD_X_PP_FRACTION * p.X
    return run, hard


def released_outputs(p: ModelParams, eq: EquilibriumBatch, run_fn, t_end_s: float,
                     fs_hz: float, transmission_loss_db: float, background_db: float):
    """The two released runs of designs `p` (all linearly stable): columns, status, message.

    released_x_pp_mm / released_impacts: the ripple-off run over [t_end/2, 3/4 t_end];
    released_oaspl_db / released_band_db: the ripple-on run over [t_end/2, t_end]."""
    y0 = released_state(p, eq)
    free, hard = released_free_run(p, eq, run_fn, t_end_s, fs_hz)
    forced = run_fn(p, y0, 0.0, t_end_s, fs_hz, record_from=t_end_s / 2)
    xf = free.y[:, :, 0]
    m_free = window_metrics(xf, free.y[:, :, 3], free.y[:, :, 4], p.X, fs_hz,
                            transmission_loss_db, background_db)
    y = forced.y
    m_forced = window_metrics(y[:, :, 0], y[:, :, 3], y[:, :, 4], p.X, fs_hz,
                              transmission_loss_db, background_db)
    cols = {"released_x_pp_mm": m_free["x_pp_mm"], "released_impacts": m_free["impacts"],
            "released_oaspl_db": m_forced["oaspl_proxy_db"],
            "released_band_db": m_forced["band_200_800_db"],
            "hard_excited": hard}
    ok_free = free.status == "ok"
    status = np.where(ok_free, forced.status, free.status)
    message = np.where(ok_free, forced.message, free.message)
    message = np.array([f"run released from the stroke limit: {m}" if m else ""
                        for m in message], dtype=object)
    return cols, status.astype(object), message
