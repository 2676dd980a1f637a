"""Steps of the supply flow (docs/physics.md §6.4 "Opening transient"), batched: the flow goes from
A to B linearly within a rise time, and p1 is read for overshoot, rise and settling time.

- `opening_transient`: the paper's step test (0 -> 8 mA): from rest on the seat, every
  chamber at p_t, the flow ramps from 0 to the design's own flow in 1 ms, ripple off, 100 ms;
- `flow_step`: any A -> B. From A > 0 it starts from the steady state at A: the equilibrium,
  or, where A is linearly unstable, the limit cycle (a settling run at A first).
The 2 % band is taken on p1_eq(B) - p1_eq(A) (p_t from rest)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from rom.batch import prepare
from rom.errors import InvalidOptionError, number_option
from rom.physics.acoustics import SAMPLE_RATE_HZ
from rom.physics.function import step_figures
from rom.physics.params import ModelParams
from rom.physics.stability import linearize
from rom.physics.supply import LPM, FlowProfile
from rom.solvers import integrator, rest_state
from rom.solvers import solver_options as check_solver_options
from rom.status import INVALID_DESIGN, NO_EQUILIBRIUM, OK

if TYPE_CHECKING:
    from rom.solvers.run import Run

OPENING_RISE_MS = 1.0
OPENING_DURATION_MS = 100.0
LIMIT_CYCLE_SETTLE_S = 0.1  # an unstable start point runs this long at A before the step
TRANSIENT_COLUMNS = ("overshoot_pct", "rise_ms", "settling_ms", "settled", "p1_peak_mpa")


@dataclass
class StepRun:
    """A flow step of n designs: the figures (a frame, one row per design) and the sampled
    traces t [s] (T,), y (n, T, 5) in SI (x, v, p1, p2, p3), from the step's start.

    Attributes
    ----------
    figures : pandas.DataFrame
        One row per design: its design columns, flow_from_lpm, flow_to_lpm, overshoot_pct,
        rise_ms, settling_ms, settled, p1_peak_mpa, p1_from_mpa, p1_to_mpa, status, message.
    t : numpy.ndarray
        Sample times [s] from the step's start, (T,).
    y : numpy.ndarray
        States [m, m/s, Pa, Pa, Pa], (n, T, 5); NaN for a design that was not run.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.transient import opening_transient
    >>> run = opening_transient(Design())  # doctest: +SKIP
    >>> run.figures[["overshoot_pct", "settling_ms", "status"]]  # doctest: +SKIP
    >>> run.trace(0).columns.tolist()  # doctest: +SKIP
    ['t_ms', 'x_mm', 'p1_mpa', 'p2_mpa', 'p3_mpa']
    """

    figures: pd.DataFrame
    t: np.ndarray
    y: np.ndarray

    def trace(self, i: int = 0) -> pd.DataFrame:
        """Design i's trace in public units: t_ms, x_mm, p1_mpa, p2_mpa, p3_mpa.

        Parameters
        ----------
        i : int
            Row of the design in `figures`.

        Returns
        -------
        pandas.DataFrame
            One row per sample: t_ms [ms], x_mm [mm], p1_mpa, p2_mpa, p3_mpa [MPa].
        """
        y = self.y[i]
        return pd.DataFrame({"t_ms": self.t * 1e3, "x_mm": y[:, 0] * 1e3,
                             "p1_mpa": y[:, 2] / 1e6, "p2_mpa": y[:, 3] / 1e6,
                             "p3_mpa": y[:, 4] / 1e6})


def steady_start(p_a: ModelParams, run_fn: Callable[..., Any],
                 fs_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The steady state at flow A of designs p_a (ripple as in p_a): the equilibrium, or the
    state after LIMIT_CYCLE_SETTLE_S from a nudged equilibrium where A is linearly unstable;
    (states (n, 5), p1_eq (n,), ok (n,)).

    Parameters
    ----------
    p_a : ModelParams
        The designs at flow A (their Q0).
    run_fn : callable
        An integrator, run_fn(p, y0, t0, t1, fs_hz, record_from=...) -> rom.solvers.Run;
        called only for the linearly unstable designs.
    fs_hz : float
        Sample rate [Hz] of that settling run.

    Returns
    -------
    states : numpy.ndarray
        Start states (x, v, p1, p2, p3) [m, m/s, Pa, Pa, Pa], (n, 5).
    p1_eq : numpy.ndarray
        Equilibrium inlet pressure [Pa] at A, (n,).
    ok : numpy.ndarray
        Boolean per design: an equilibrium was found (and the settling run succeeded).

    Examples
    --------
    A linearly stable design starts from its equilibrium, without a run:

    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.solvers import integrator
    >>> from rom.transient import steady_start
    >>> y0, p1_eq, ok = steady_start(prepare(Design()).params, integrator("fast"), 50_000.0)
    >>> y0.shape, (p1_eq / 1e6).round(3), ok
    ((1, 5), array([1.902]), array([ True]))
    """
    lin = linearize(p_a)
    y0 = lin.eq.y.copy()
    ok = lin.eq.converged.copy()
    unstable = np.flatnonzero(ok & (lin.margin <= 0))
    if unstable.size:
        p_u = p_a.take(unstable)
        start = y0[unstable].copy()
        start[:, 0] = np.minimum(start[:, 0] + 0.02 * p_u.X, p_u.X)  # a nudge off equilibrium
        run = run_fn(p_u, start, 0.0, LIMIT_CYCLE_SETTLE_S, fs_hz,
                     record_from=LIMIT_CYCLE_SETTLE_S)
        y0[unstable] = run.y[:, -1]
        ok[unstable] &= run.status == OK
    return y0, lin.eq.p1, ok


def step_columns(p: ModelParams, q_from: npt.ArrayLike, q_to: npt.ArrayLike, rise_s: float,
                 duration_s: float, run_fn: Callable[..., Any], fs_hz: float = SAMPLE_RATE_HZ
                 ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, Run]:
    """The step of designs `p` (ripple as in p) from mean flow q_from to q_to (n,) [m^3/s]
    within rise_s, run for duration_s: (figure columns, status, message, the Run).

    Parameters
    ----------
    p : ModelParams
        The designs (their own Q0 is replaced by `q_to`).
    q_from : array_like
        Mean flow before the step [m^3/s], (n,); 0 starts from rest on the seat.
    q_to : array_like
        Mean flow after the step [m^3/s], (n,).
    rise_s : float
        Duration of the linear ramp [s].
    duration_s : float
        Length of the run from the step's start [s].
    run_fn : callable
        An integrator, run_fn(p, y0, t0, t1, fs_hz, record_from=..., profile=...) ->
        rom.solvers.Run.
    fs_hz : float
        Sample rate [Hz].

    Returns
    -------
    cols : dict of str to numpy.ndarray
        overshoot_pct, rise_ms, settling_ms, settled, p1_peak_mpa, p1_from_mpa, p1_to_mpa per
        design (NaN, settled False, where the row failed).
    status : numpy.ndarray
        "ok", "no_equilibrium" (at q_to, or no steady state at q_from) or the run's failure
        code, per design.
    message : numpy.ndarray
        '' or why the row failed.
    run : rom.solvers.Run
        The run of the step.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.supply import LPM
    >>> from rom.solvers import integrator
    >>> from rom.transient import step_columns
    >>> p = prepare(Design()).params.without_ripple()
    >>> cols, status, message, run = step_columns(  # doctest: +SKIP
    ...     p, [0.0], [7.0 * LPM], 1e-3, 0.1, integrator("fast"))
    """
    p_b = replace(p, Q0=np.asarray(q_to, dtype=float))
    eq_b = linearize(p_b).eq
    q_from = np.asarray(q_from, dtype=float)
    y0 = rest_state(p_b)
    p1_a = p_b.pt.copy()
    ok = eq_b.converged.copy()
    start_ok = np.ones(len(ok), dtype=bool)  # the start flow's steady state was found
    moving = np.flatnonzero(q_from > 0)
    if moving.size:
        ya, p1a, oka = steady_start(replace(p.take(moving), Q0=q_from[moving]), run_fn, fs_hz)
        y0[moving], p1_a[moving], start_ok[moving] = ya, p1a, oka
        ok &= start_ok
    y0 = np.where(np.isfinite(y0), y0, rest_state(p_b))
    run = run_fn(p_b, y0, 0.0, duration_s, fs_hz,
                 profile=FlowProfile.ramp(q_from, p_b.Q0, 0.0, rise_s))
    ok &= run.status == OK
    f = step_figures(run.t, run.y[:, :, 2], p1_a, eq_b.p1)
    f["p1_peak_mpa"] = np.nanmax(run.y[:, :, 2], axis=1) / 1e6
    cols = {c: (v & ok) if c == "settled" else np.where(ok, v, np.nan) for c, v in f.items()}
    cols["p1_from_mpa"] = np.where(ok, p1_a / 1e6, np.nan)
    cols["p1_to_mpa"] = np.where(eq_b.converged, eq_b.p1 / 1e6, np.nan)
    status = np.where(ok, OK, np.where(eq_b.converged & start_ok, run.status, NO_EQUILIBRIUM))
    message = np.where(ok, "", np.where(
        ~eq_b.converged, "no opening balances the forces at the final flow",
        np.where(start_ok, run.message, "no steady state at the start flow")))
    return cols, status.astype(object), message.astype(object), run


def flow_step(designs: Any, flow_from_lpm: npt.ArrayLike = 0.0,
              flow_to_lpm: npt.ArrayLike | None = None, rise_ms: float = OPENING_RISE_MS,
              duration_ms: float = OPENING_DURATION_MS, ripple: bool = False,
              method: str = "fast", fs_hz: float = SAMPLE_RATE_HZ,
              solver_options: dict[str, Any] | None = None) -> StepRun:
    """The supply flow steps from flow_from_lpm to flow_to_lpm (default: each design's own
    flow_lpm) within rise_ms; duration_ms of p1 from the start of the step.

    ripple=False (default) switches the supply ripple off for the whole run. A design that
    is invalid, has no equilibrium or fails in the solver is a row with its status.

    Parameters
    ----------
    designs : Design, dict, list or pandas.DataFrame
        The designs, in any form rom.batch.prepare accepts.
    flow_from_lpm : float or sequence of float
        Mean flow before the step [L/min], in [0, 1000]: one for all designs or one per
        design; 0 starts from rest on the seat, above 0 from the steady state at that flow.
    flow_to_lpm : float or sequence of float, optional
        Mean flow after the step [L/min], in [0, 1000]; default each design's flow_lpm.
    rise_ms : float
        Duration of the linear ramp [ms], in [0, 1e4], shorter than `duration_ms`.
    duration_ms : float
        Length of the run from the step's start [ms], in [1, 1e5].
    ripple : bool
        Keep the designs' supply ripple on during the run.
    method : {"fast", "reference"}
        The compiled integrator, or scipy's LSODA.
    fs_hz : float
        Sample rate [Hz], in [1000, 2e6].
    solver_options : dict, optional
        Keyword options of the integrator `method` (rom.solvers.solver_options).

    Returns
    -------
    StepRun
        The figures (one row per design: overshoot_pct, rise_ms, settling_ms, settled,
        p1_peak_mpa, p1_from_mpa, p1_to_mpa, status, message) and the traces.

    Raises
    ------
    InvalidOptionError
        An option is out of range or of the wrong type, rise_ms is not shorter than
        duration_ms, or the flows are not one or one per design.
    UnknownParameterError
        A design names an unknown parameter.
    DesignTypeError
        `designs` is not one of the accepted forms.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.transient import flow_step
    >>> run = flow_step(Design(), flow_from_lpm=5.0, flow_to_lpm=7.0)  # doctest: +SKIP
    >>> flow_step(Design(), rise_ms=5.0, duration_ms=2.0)
    Traceback (most recent call last):
    ...
    rom.errors.InvalidOptionError: rise_ms=5.0 must be shorter than duration_ms=2.0
    """
    rise_s = number_option("rise_ms", rise_ms, 0, 1e4, unit="ms") / 1e3
    duration_s = number_option("duration_ms", duration_ms, 1, 1e5, unit="ms") / 1e3
    if rise_s >= duration_s:
        raise InvalidOptionError(f"rise_ms={rise_ms!r} must be shorter than "
                                 f"duration_ms={duration_ms!r}")
    if not isinstance(ripple, bool):
        raise InvalidOptionError(f"ripple={ripple!r} must be True or False")
    fs_hz = number_option("fs_hz", fs_hz, 1_000, 2e6, unit="Hz")
    solver_options = check_solver_options(method, solver_options)
    run_fn = integrator(method)
    if solver_options:
        import functools

        run_fn = functools.partial(run_fn, **solver_options)
    batch = prepare(designs)
    n = len(batch.frame)
    q_b = batch.frame["flow_lpm"].to_numpy(float) if flow_to_lpm is None else \
        _flows("flow_to_lpm", flow_to_lpm, n)
    q_a = _flows("flow_from_lpm", flow_from_lpm, n)
    figures = {c: np.full(n, np.nan) for c in (*TRANSIENT_COLUMNS, "p1_from_mpa",
                                                "p1_to_mpa")}
    figures["settled"] = np.zeros(n, dtype=bool)
    status = np.where(batch.valid, OK, INVALID_DESIGN).astype(object)
    message = batch.messages.astype(object).copy()
    t = np.arange(int(round(duration_s * fs_hz)) + 1) / fs_hz
    y_all = np.full((n, len(t), 5), np.nan)
    idx = np.flatnonzero(batch.valid)
    if idx.size:
        p = batch.params if ripple else batch.params.without_ripple()
        cols, st, msg, run = step_columns(p, q_a[idx] * LPM, q_b[idx] * LPM, rise_s,
                                          duration_s, run_fn, fs_hz)
        for c, v in cols.items():
            figures[c][idx] = v
        status[idx], message[idx] = st, msg
        y_all[idx] = run.y
    frame = batch.frame.copy()
    frame["flow_from_lpm"], frame["flow_to_lpm"] = q_a, q_b
    for c, v in figures.items():
        frame[c] = v
    frame["status"], frame["message"] = status, message
    return StepRun(frame, t, y_all)


def _flows(name: str, value: Any, n: int) -> np.ndarray:
    """A flow [L/min] for every one of n designs: one real number in [0, 1000], or one per
    design (a bool, a string or a complex number is refused, never converted)."""
    many = isinstance(value, (list, tuple, np.ndarray, pd.Series)) and np.ndim(value) > 0
    values = list(np.asarray(value, dtype=object).ravel()) if many else [value]
    if many and len(values) not in (1, n):
        raise InvalidOptionError(f"{name} has {len(values)} flows for {n} designs: give one "
                                 "flow, or one per design")
    q = np.array([number_option(name, v, 0, 1000, unit="L/min") for v in values], dtype=float)
    return np.broadcast_to(q, (n,)).copy() if len(q) == 1 else q


def opening_transient(designs: Any, rise_ms: float = OPENING_RISE_MS,
                      duration_ms: float = OPENING_DURATION_MS, method: str = "fast",
                      fs_hz: float = SAMPLE_RATE_HZ,
                      solver_options: dict[str, Any] | None = None) -> StepRun:
    """The paper's step test (0 -> 8 mA): from rest on the seat, the supply ramps from 0 to
    each design's flow_lpm in rise_ms (1 ms), ripple off, for duration_ms (100 ms).

    Parameters
    ----------
    designs : Design, dict, list or pandas.DataFrame
        The designs, in any form rom.batch.prepare accepts.
    rise_ms : float
        Duration of the ramp from 0 [ms], shorter than `duration_ms`.
    duration_ms : float
        Length of the run [ms], in [1, 1e5].
    method : {"fast", "reference"}
        The compiled integrator, or scipy's LSODA.
    fs_hz : float
        The traces' sample rate [Hz] (`flow_step`'s).
    solver_options : dict, optional
        The integrator's options (`flow_step`'s).

    Returns
    -------
    StepRun
        The figures (one row per design) and the traces, as `flow_step` returns them.

    Raises
    ------
    InvalidOptionError
        An option is out of range or of the wrong type.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.transient import opening_transient
    >>> run = opening_transient(Design())  # doctest: +SKIP
    >>> run.figures.loc[0, "status"]  # doctest: +SKIP
    'ok'
    """
    return flow_step(designs, 0.0, None, rise_ms, duration_ms, False, method, fs_hz,
                     solver_options)


__all__ = ["OPENING_RISE_MS", "OPENING_DURATION_MS", "LIMIT_CYCLE_SETTLE_S", "TRANSIENT_COLUMNS",
           "StepRun", "steady_start", "step_columns", "flow_step", "opening_transient"]
