"""`evaluate`: every output (docs/outputs.md) for a batch of designs, one row per design.

A design that cannot be evaluated (invalid, no equilibrium, solver failure) is a row with a
non-"ok" `status` and a `message`; the other rows are unaffected.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Callable
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from rom.batch import prepare
from rom.errors import InvalidOptionError, number_option
from rom.physics.acoustics import (
    BACKGROUND_DB,
    FREE_RUN_S,
    MIN_FREE_RUN_S,
    SAMPLE_RATE_HZ,
    TRANSMISSION_LOSS_DB,
    psd,
    self_excited,
    window_metrics,
)
from rom.physics.attractors import RELEASED_COLUMNS, released_outputs
from rom.physics.bands import spectrum_columns
from rom.physics.equilibrium import EquilibriumBatch
from rom.physics.function import cracking_pressure, margin_mode, stroke_reserve
from rom.physics.params import ModelParams
from rom.physics.stability import LinearBatch, linearize, paper_rom_batch
from rom.schema import OUTPUT_COLUMNS, TRANSIENT_SCHEMA, units_of
from rom.solvers import integrator, rest_state
from rom.solvers import solver_options as check_solver_options
from rom.status import INVALID_DESIGN, NO_EQUILIBRIUM, OK, STATUS
from rom.transient import OPENING_DURATION_MS, OPENING_RISE_MS, step_columns

log = logging.getLogger(__name__)
Columns = dict[str, NDArray[Any]]
Rows = tuple[Columns, NDArray[Any], NDArray[Any]]  # columns, status, message

def linear_outputs(p: ModelParams) -> tuple[Columns, LinearBatch]:
    """Equilibrium, linear stability and paper-ROM columns of designs `p` (batched).

    Parameters
    ----------
    p : ModelParams
        The designs.

    Returns
    -------
    cols : dict of str to numpy.ndarray
        x_eq_mm, p_in_mpa, on_stop, cracking_pressure_mpa, stroke_reserve, margin_mode,
        stability_margin, freq_hz, sigma_max_per_s, paper_k2_n_per_m, paper_xi,
        paper_omega_hz, paper_criterion_ok (docs/outputs.md), one entry per design.
    lin : LinearBatch
        The linearization they come from (with its equilibria).

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.evaluation import linear_outputs
    >>> cols, lin = linear_outputs(prepare(Design()).params)
    >>> cols["x_eq_mm"].round(4), cols["stability_margin"].round(4)
    (array([0.4518]), array([0.0206]))
    """
    lin = linearize(p)
    eq = lin.eq
    rom37 = paper_rom_batch(p, eq)
    cols = {
        "x_eq_mm": eq.x * 1e3, "p_in_mpa": eq.p1 / 1e6, "on_stop": eq.on_stop,
        "cracking_pressure_mpa": cracking_pressure(p) / 1e6,
        "stroke_reserve": stroke_reserve(p, eq), "margin_mode": margin_mode(eq),
        "stability_margin": lin.margin, "freq_hz": lin.freq_hz,
        "sigma_max_per_s": lin.sigma_max_per_s,
        "paper_k2_n_per_m": rom37["k2_n_per_m"], "paper_xi": rom37["xi"],
        "paper_omega_hz": rom37["omega_hz"], "paper_criterion_ok": rom37["criterion_ok"],
    }
    return cols, lin


def _simulate_outputs(p: ModelParams, run_fn: Callable[..., Any], t_end_s: float,
                      fs_hz: float, transmission_loss_db: float, background_db: float,
                      free_run_s: float = FREE_RUN_S) -> Rows:
    """The run from rest (window metrics) and its ripple-free continuation (self_excited)."""
    forced = run_fn(p, rest_state(p), 0.0, t_end_s, fs_hz, record_from=t_end_s / 2)
    y = forced.y
    p3_psd = psd(y[:, :, 4], fs_hz)  # shared by the broadband proxies and the bands
    cols = window_metrics(y[:, :, 0], y[:, :, 3], y[:, :, 4], p.X, fs_hz,
                          transmission_loss_db, background_db, p3_psd, p1=y[:, :, 2])
    ok = forced.status == OK
    y_end = np.where(ok[:, None], y[:, -1], rest_state(p))
    free = run_fn(p.without_ripple(), y_end, t_end_s, t_end_s + free_run_s, fs_hz)
    flag, zeta = self_excited(free.y[:, 1:, 0], fs_hz)
    cols["self_excited"], cols["free_run_zeta"] = flag, zeta
    cols.update(spectrum_columns(y[:, :, 0], p3_psd, fs_hz, p.wr / (2 * np.pi),
                                 transmission_loss_db, flag))
    status = np.where(ok, free.status, forced.status)
    message = np.where(ok, free.message, forced.message)
    return cols, status, message


def _with_released_runs(p: ModelParams, eq: EquilibriumBatch, stable: NDArray[np.bool_],
                        cols: Columns, status: NDArray[Any], message: NDArray[Any],
                        run_fn: Callable[..., Any], t_end_s: float, fs_hz: float,
                        transmission_loss_db: float, background_db: float) -> Rows:
    """Add the released runs of the linearly stable designs among `p` (rom.physics.attractors)
    and the worst-case noise of every design; a failed released run fails its row."""
    n = p.n
    cols = dict(cols)
    for c in RELEASED_COLUMNS:
        cols[c] = np.full(n, -1 if c == "released_impacts" else np.nan)
    cols["hard_excited"] = np.zeros(n, dtype=bool)  # unstable: self-excited, not hard
    todo = np.flatnonzero(stable & (status == OK))
    if len(todo):
        rel, st, msg = released_outputs(p.take(todo), eq.take(todo), run_fn,
                                        t_end_s, fs_hz, transmission_loss_db, background_db)
        for c, v in rel.items():
            cols[c][todo] = v
        status = status.copy()
        message = message.copy()
        status[todo], message[todo] = st, msg
    with np.errstate(invalid="ignore"):
        cols["oaspl_worst_db"] = np.fmax(cols["oaspl_proxy_db"], cols["released_oaspl_db"])
        cols["band_worst_db"] = np.fmax(cols["band_200_800_db"], cols["released_band_db"])
        cols["p_in_pp_worst_mpa"] = np.fmax(cols["p_in_pp_mpa"], cols["released_p_in_pp_mpa"])
    return cols, status, message


def _transient_outputs(p: ModelParams, rows: NDArray[np.int64], out: Columns,
                       run_fn: Callable[..., Any], fs_hz: float) -> None:
    """The opening transient of designs `p` (rows `rows` of `out`), in place."""
    cols, status, message, _ = step_columns(p.without_ripple(), np.zeros(p.n), p.Q0,
                                            OPENING_RISE_MS / 1e3, OPENING_DURATION_MS / 1e3,
                                            run_fn, fs_hz)
    ok = status == OK
    for c in TRANSIENT_SCHEMA:
        out[c][rows[ok]] = cols[c][ok]
    fails = ~ok & (out["status"][rows] == OK)  # the first failure of a row is its status
    out["status"][rows[fails]] = status[fails]
    out["message"][rows[fails]] = [f"opening transient: {m}" for m in message[fails]]


def check_run_options(t_end_s: float, fs_hz: float, chunk_size: int = 1024,
                      free_run_s: float = FREE_RUN_S) -> tuple[float, float, int, float]:
    """The run options of evaluate/simulate, checked (InvalidOptionError names the bad one).

    Parameters
    ----------
    t_end_s : float
        Length of the run [s], in [0.002, 10].
    fs_hz : float
        Sample rate [Hz], in [20000, 2e6] (above twice the 10 kHz top of the noise band).
    chunk_size : int
        Designs per chunk, a whole number in [1, 1e6].
    free_run_s : float
        Length of the ripple-free continuation [s], in [MIN_FREE_RUN_S, 10].

    Returns
    -------
    tuple of (float, float, int, float)
        (t_end_s, fs_hz, chunk_size, free_run_s), checked.

    Raises
    ------
    InvalidOptionError
        An option is not a number or is outside its range (the message names it).

    Examples
    --------
    >>> from rom.evaluation import check_run_options
    >>> check_run_options(0.2, 50_000)
    (0.2, 50000.0, 1024, 0.05)
    >>> check_run_options(0.2, 10_000.0)
    Traceback (most recent call last):
    ...
    rom.errors.InvalidOptionError: fs_hz=10000.0 is outside the valid range [20000, 2e+06] Hz ...
    """
    fs_hz = number_option("fs_hz", fs_hz, 20_000, 2e6, unit="Hz (above twice the 10 kHz "
                          "top of the noise band)")
    t_end_s = number_option("t_end_s", t_end_s, 0.002, 10, unit="s")
    chunk_size = int(number_option("chunk_size", chunk_size, 1, 1_000_000, integer=True))
    free_run_s = number_option("free_run_s", free_run_s, MIN_FREE_RUN_S, 10,
                               unit="s (the decay is read from its first and last 10 ms)")
    return t_end_s, fs_hz, chunk_size, free_run_s


def evaluate(designs: Any, method: str = "fast", t_end_s: float = 0.2,
             fs_hz: float = SAMPLE_RATE_HZ, transmission_loss_db: float = TRANSMISSION_LOSS_DB,
             background_db: float = BACKGROUND_DB, chunk_size: int = 1024,
             simulate: bool = True, solver_options: dict[str, Any] | None = None,
             free_run_s: float = FREE_RUN_S, hard_excitation: bool = True,
             transient: bool = False) -> pd.DataFrame:
    """Evaluate designs with the full nonlinear model: one row per design.

    Parameters
    ----------
    designs : Design, dict, list of those, or DataFrame
        A Design, a dict of overrides of the nominal, a list of those, or a DataFrame of
        design columns (a missing column takes the nominal value). Designs of another valve
        type (a ``valve`` column, or its design objects: ``rom.valves``) get that type's
        outputs.
    method : {"fast", "reference"}
        "fast": the compiled ROS34PW2 with free steps, parallel over designs; "reference":
        scipy's LSODA, one design after the other.
    t_end_s : float
        End of the run from rest [s]; the metrics are taken over its second half.
    fs_hz : float
        Sample rate of the recorded states [Hz].
    transmission_loss_db : float
        The noise proxy's transmission loss TL [dB] (docs/physics.md §5.3).
    background_db : float
        The noise proxy's background level B [dB], power-summed with the level.
    chunk_size : int
        Designs per compiled batch.
    simulate : bool
        False gives the linear analysis only (the simulation columns NaN).
    solver_options : dict, optional
        Passed to the integrator (fast: tol, min_substeps, max_substeps, substeps, threads;
        see ``rom.solvers.integrate_fast``).
    free_run_s : float
        Length of the ripple-free continuation that decides ``self_excited`` [s].
    hard_excitation : bool
        The two runs released from the stroke limit of every linearly stable design
        (``rom.physics.attractors``): ``hard_excited``, ``oaspl_worst_db``,
        ``band_worst_db``, the ``released_*`` columns. False skips them (NaN / None).
    transient : bool
        Also the opening transient of every row (0 -> its flow in 1 ms from rest, ripple
        off, 100 ms): ``overshoot_pct``, ``rise_ms``, ``settling_ms``, ``settled``,
        ``p1_peak_mpa``; a failed transient fails its row.

    Returns
    -------
    pandas.DataFrame
        The design columns followed by the outputs (docs/outputs.md), with ``status`` and
        ``message``: a row that fails (an invalid design, a solver failure) carries its
        status and NaN outputs instead of raising.

    Raises
    ------
    InvalidOptionError
        An option of the wrong type, outside its range, or not one of its choices.
    UnknownParameterError
        A design column or key that is not a design parameter.

    Examples
    --------
    The nominal valve at two flows, linear analysis only (it is self-excited at low flow):

    >>> import rom
    >>> rows = rom.evaluate([rom.Design(flow_lpm=3.0), rom.Design(flow_lpm=9.0)],
    ...                     simulate=False)
    >>> rows[["flow_lpm", "stability_margin", "status"]].round(3)
       flow_lpm  stability_margin status
    0       3.0            -0.188     ok
    1       9.0             0.135     ok
    """
    from rom.valves import valve_of, valve_type

    if (kind := valve_of(designs)) != "poppet":  # another valve type answers for its designs
        other: pd.DataFrame = valve_type(kind).evaluate(
            designs, method=method, t_end_s=t_end_s, simulate=simulate,
            hard_excitation=hard_excitation)
        return other
    integrator(method)  # fail early on a bad method name
    t_end_s, fs_hz, chunk_size, free_run_s = check_run_options(t_end_s, fs_hz, chunk_size,
                                                               free_run_s)
    transmission_loss_db = number_option("transmission_loss_db", transmission_loss_db, -300,
                                         300, unit="dB")
    background_db = number_option("background_db", background_db, -300, 300, unit="dB")
    for name, flag in (("simulate", simulate), ("hard_excitation", hard_excitation),
                       ("transient", transient)):
        if not isinstance(flag, bool):
            raise InvalidOptionError(f"{name}={flag!r} must be True or False")
    run_fn = functools.partial(integrator(method), **check_solver_options(method,
                                                                          solver_options))
    batch = prepare(designs)
    n = len(batch.frame)
    out = {c: np.full(n, np.nan) for c in OUTPUT_COLUMNS}
    out["status"] = np.where(batch.valid, OK, INVALID_DESIGN).astype(object)
    out["message"] = batch.messages.astype(object)
    for c in ("on_stop", "margin_mode", "paper_criterion_ok", "self_excited", "hard_excited"):
        out[c] = np.full(n, None, dtype=object)
    out["impacts"] = np.full(n, -1, dtype=np.int64)
    out["released_impacts"] = np.full(n, -1, dtype=np.int64)
    if transient:
        out.update({c: np.full(n, np.nan) for c in TRANSIENT_SCHEMA})
        out["settled"] = np.full(n, None, dtype=object)
    valid_idx = np.flatnonzero(batch.valid)
    for start in range(0, len(valid_idx), chunk_size):
        idx = valid_idx[start:start + chunk_size]
        p = batch.params.take(slice(start, start + len(idx)))
        lin_cols, lin = linear_outputs(p)
        for c, v in lin_cols.items():
            out[c][idx] = v
        ok = lin.eq.converged
        bad = idx[~ok]
        for c in lin_cols:  # a failed row carries NaN, not the solver's last iterate
            out[c][bad] = None if out[c].dtype == object else np.nan
        out["status"][bad] = NO_EQUILIBRIUM
        out["message"][bad] = STATUS[NO_EQUILIBRIUM]
        if simulate and ok.any():
            p_ok = p.take(ok)
            cols, status, message = _simulate_outputs(
                p_ok, run_fn, t_end_s, fs_hz, transmission_loss_db, background_db, free_run_s)
            good = idx[ok]
            if hard_excitation:
                cols, status, message = _with_released_runs(
                    p_ok, lin.eq.take(ok), lin.margin[ok] > 0, cols, status, message, run_fn,
                    t_end_s, fs_hz, transmission_loss_db, background_db)
            for c, v in cols.items():
                out[c][good] = np.where(status == OK, v, out[c][good])
            out["status"][good] = status
            out["message"][good] = message
        if transient and ok.any():
            _transient_outputs(p.take(ok), idx[ok], out, run_fn, fs_hz)
        log.debug("evaluated designs %d..%d", idx[0], idx[-1])
    df = batch.frame.copy()  # keeps the input frame's index, so results assign back
    for c in OUTPUT_COLUMNS + (tuple(TRANSIENT_SCHEMA) if transient else ()):
        df[c] = out[c]
    df.attrs["units"] = units_of(df.columns)
    return df


__all__ = ["linear_outputs", "check_run_options", "evaluate"]
