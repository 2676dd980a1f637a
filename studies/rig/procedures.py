"""The paper's bench procedures as simulations, batched over designs:

- `staircase`: flows held for a dwell each, in one continuous run (history counts); per step
  the figures a rig reads over the settled second half of the dwell;
- `ramp`: A -> B -> A at a rate, from the steady state at A; short-time figures in sliding
  windows, where the sustained oscillation starts and stops on each leg, the hysteresis;
- `hysteresis_slow_limit`: the width as the rate is halved until it changes < 0.1 L/min;
- `step`: rom.transient.flow_step (the functional spec's opening transient is its 0 -> rated
  case): one implementation serves both;
- `hopf_flows`: where the exact linearization changes sign along the flow (the reference the
  ramps are checked against)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from rom.batch import prepare
from rom.errors import InvalidOptionError, number_option
from rom.evaluation import evaluate
from rom.physics.acoustics import SAMPLE_RATE_HZ
from rom.physics.bands import BAND_COLUMNS
from rom.physics.supply import LPM, FlowProfile
from rom.solvers import integrator, rest_state
from rom.transient import StepRun, flow_step, steady_start
from studies.common import design_rows
from studies.rig.run import RigRun, run_profile
from studies.rig.transitions import onset_quench, transitions

WIDTH_TOL_LPM = 0.1  # the slow limit: halving the rate moves the width less than this


def _flows(values, name: str) -> np.ndarray:
    v = np.atleast_1d(np.asarray(values, dtype=float))
    if not v.size or not np.isfinite(v).all() or (v < 0).any() or (v > 1000).any():
        raise InvalidOptionError(f"{name}={values!r} must be flows in [0, 1000] L/min")
    return v


def _start(designs, flow_lpm: float, ripple: bool, method: str, fs_hz: float):
    """(design rows at flow A, the steady state there: equilibrium or limit cycle; at zero
    flow, at rest on the seat with every chamber at tank pressure)."""
    frame = design_rows(designs)
    if flow_lpm <= 0:
        return frame, rest_state(prepare(frame, strict=True).params)
    frame = frame.assign(flow_lpm=float(flow_lpm))
    p = prepare(frame, strict=True).params
    if not ripple:
        p = p.without_ripple()
    y0, _, ok = steady_start(p, integrator(method), fs_hz)
    if not ok.all():
        raise InvalidOptionError(f"no steady state at {flow_lpm:g} L/min for design(s) "
                                 f"{np.flatnonzero(~ok).tolist()}")
    return frame, y0


@dataclass
class Staircase:
    """steps: one row per design and step (the rig's reading of it); run: the whole RigRun.

    Attributes
    ----------
    steps : pandas.DataFrame
        One row per design and step: design, step, flow_lpm, p_in_mpa, p_in_pp_mpa,
        oaspl_proxy_db, band_200_800_db, x_pp_mm, self_excited, tone_freq_hz (NaN when not
        self-excited) and the toct_* bands [dB].
    run : RigRun
        The whole run: its windows, traces and spectrogram.
    """

    steps: pd.DataFrame
    run: RigRun


def staircase(designs, flows_lpm, dwell_s: float = 0.5, rise_s: float = 0.02,
              ripple: bool = True, method: str = "fast", fs_hz: float = SAMPLE_RATE_HZ,
              progress: bool | None = None, window_s: float = 0.1) -> Staircase:
    """Each flow of `flows_lpm` held for dwell_s (reached within rise_s), one continuous run
    from the steady state at the first flow. Per step, over the second half of its dwell:
    mean inlet pressure, OASPL proxy and 1/3-octave bands (windows power-averaged), x_pp
    (largest), self-excited (most windows), the oscillation's frequency.

    Parameters
    ----------
    designs : Design, list of Design or DataFrame
        The valves on the rig.
    flows_lpm : float or array_like
        The flows held in turn [L/min], each in [0, 1000].
    dwell_s : float
        How long each flow is held [s], from two windows up to 600.
    rise_s : float
        The time to reach the next flow [s], in [0, dwell_s / 2].
    ripple : bool
        The pump's flow ripple on.
    method : str
        The integrator, ``"fast"`` or ``"reference"``.
    fs_hz : float
        The simulation's sample rate [Hz].
    progress : bool, optional
        Show a progress bar; default when on a terminal.
    window_s : float
        The short-time window [s], in [0.02, 10]; the hop is half of it.

    Returns
    -------
    Staircase
        The steps' figures and the run.

    Raises
    ------
    InvalidOptionError
        A flow, time or window out of range, or no steady state at the first flow.
    InvalidDesignError
        A design value outside its valid range.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.rig.procedures import staircase
    >>> staircase([Design()], [4.0, 8.0]).steps[["flow_lpm", "p_in_mpa"]]  # doctest: +SKIP
    """
    flows = _flows(flows_lpm, "flows_lpm")
    window_s = number_option("window_s", window_s, 0.02, 10, unit="s")
    dwell_s = number_option("dwell_s", dwell_s, 2 * window_s, 600,
                            unit="s (at least two windows: the figures are the second half's)")
    rise_s = number_option("rise_s", rise_s, 0, dwell_s / 2, unit="s")
    frame, y0 = _start(designs, flows[0], ripple, method, fs_hz)
    t, q = [0.0], [flows[0]]
    for k, f in enumerate(flows[1:], start=1):
        t += [k * dwell_s, k * dwell_s + rise_s]
        q += [flows[k - 1], f]
    prof = FlowProfile.shared(t, np.array(q) * LPM, len(frame))
    run = run_profile(frame, prof, len(flows) * dwell_s, y0=y0, ripple=ripple,
                      window_s=window_s, hop_s=window_s / 2, method=method, fs_hz=fs_hz,
                      progress=progress, label="staircase")
    return Staircase(_steps(run.windows, flows, dwell_s, window_s), run)


def _power_mean_db(v: pd.Series) -> float:
    return float(10 * np.log10(np.mean(10 ** (v.to_numpy(float) / 10))))


def _steps(w: pd.DataFrame, flows, dwell_s: float, window_s: float) -> pd.DataFrame:
    """Per step, the windows wholly inside the second half of its dwell."""
    rows = []
    eps = 1e-4  # window centres sit half a sample off the grid
    for k, f in enumerate(flows):
        sel = w[(w["t_s"] - window_s / 2 >= (k + 0.5) * dwell_s - eps)
                & (w["t_s"] + window_s / 2 <= (k + 1) * dwell_s + eps)]
        for d, g in sel.groupby("design"):
            se = bool(g["self_excited"].mean() > 0.5)
            rows.append({"design": int(d), "step": k, "flow_lpm": float(f),
                         "p_in_mpa": float(g["p_in_mpa"].mean()),
                         "p_in_pp_mpa": float(g["p_in_pp_mpa"].max()),
                         "oaspl_proxy_db": _power_mean_db(g["oaspl_proxy_db"]),
                         "band_200_800_db": _power_mean_db(g["band_200_800_db"]),
                         "x_pp_mm": float(g["x_pp_mm"].max()), "self_excited": se,
                         "tone_freq_hz": float(g["tone_freq_hz"].median()) if se else np.nan,
                         **{c: _power_mean_db(g[c]) for c in BAND_COLUMNS}})
    return pd.DataFrame(rows)


@dataclass
class Ramp:
    """windows and events (onset / quench, per leg) of a ramp run; figures: per design the
    first onset on the way down, the last quench on the way up, the hysteresis width.

    Attributes
    ----------
    run : RigRun
        The round trip's windows, traces and spectrogram.
    events : pandas.DataFrame
        The onsets and quenches (`studies.rig.transitions.transitions`).
    figures : pandas.DataFrame
        A row per design: design, rate_lpm_per_s, onset_lpm, quench_lpm, width_lpm.
    rate_lpm_per_s : float
        The ramp's rate [L/min per s].
    legs : list of (float, float, str)
        (t_start [s], t_end [s], ``"down"`` or ``"up"``) of the two legs.
    """

    run: RigRun
    events: pd.DataFrame
    figures: pd.DataFrame
    rate_lpm_per_s: float
    legs: list


def ramp(designs, flow_a_lpm: float, flow_b_lpm: float, rate_lpm_per_s: float,
         ripple: bool = True, method: str = "fast", fs_hz: float = SAMPLE_RATE_HZ,
         progress: bool | None = None, **window_options) -> Ramp:
    """Flow from A to B and back at rate_lpm_per_s, from the steady state at A.

    Parameters
    ----------
    designs : Design, list of Design or DataFrame
        The valves on the rig.
    flow_a_lpm, flow_b_lpm : float
        The flows A and B [L/min], each in [0, 1000] and not equal.
    rate_lpm_per_s : float
        The ramp's rate [L/min per s], in (0.001, 1e4].
    ripple : bool
        The pump's flow ripple on.
    method : str
        The integrator, ``"fast"`` or ``"reference"``.
    fs_hz : float
        The simulation's sample rate [Hz].
    progress : bool, optional
        Show a progress bar; default when on a terminal.
    **window_options
        window_s, hop_s, decimate_hz or solver_options for `studies.rig.run.run_profile`.

    Returns
    -------
    Ramp
        The run, its onset / quench events, and per design the hysteresis figures.

    Raises
    ------
    InvalidOptionError
        A flow or rate out of range, A = B, or no steady state at A.
    InvalidDesignError
        A design value outside its valid range.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.rig.procedures import ramp
    >>> ramp([Design()], 8.0, 1.0, 4.0).figures  # doctest: +SKIP
    """
    a, b = (float(v) for v in _flows([flow_a_lpm, flow_b_lpm], "flow_a_lpm, flow_b_lpm"))
    if a == b:
        raise InvalidOptionError(f"a ramp needs two flows, got A = B = {a:g} L/min")
    rate = number_option("rate_lpm_per_s", rate_lpm_per_s, 1e-3, 1e4, lo_open=True,
                         unit="L/min per s")
    half = abs(a - b) / rate
    frame, y0 = _start(designs, a, ripple, method, fs_hz)
    prof = FlowProfile.shared([0.0, half, 2 * half], np.array([a, b, a]) * LPM, len(frame))
    run = run_profile(frame, prof, 2 * half, y0=y0, ripple=ripple, method=method, fs_hz=fs_hz,
                      progress=progress, label=f"ramp {rate:g} L/min/s", **window_options)
    names = ("down", "up") if b < a else ("up", "down")
    legs = [(0.0, half, names[0]), (half, 2 * half, names[1])]
    events = transitions(run.windows, legs)
    figures = pd.DataFrame([{"design": i, "rate_lpm_per_s": rate, **onset_quench(events, i)}
                            for i in range(len(frame))])
    return Ramp(run, events, figures, rate, legs)


def hysteresis_slow_limit(designs, flow_a_lpm: float, flow_b_lpm: float,
                          rate_lpm_per_s: float = 1.0, max_halvings: int = 5,
                          tol_lpm: float = WIDTH_TOL_LPM, **ramp_options) -> pd.DataFrame:
    """The ramp repeated with the rate halved until every design's hysteresis width changes
    by less than tol_lpm (or max_halvings): one row per design and rate, `converged` on the
    last rate of a design that met the tolerance.

    Parameters
    ----------
    designs : Design, list of Design or DataFrame
        The valves on the rig.
    flow_a_lpm, flow_b_lpm : float
        The ramp's flows A and B [L/min].
    rate_lpm_per_s : float
        The first rate [L/min per s].
    max_halvings : int
        At most this many halvings of the rate.
    tol_lpm : float
        The change of the width [L/min] under which a design has converged.
    **ramp_options
        ripple, method, fs_hz, progress and window options for `ramp`.

    Returns
    -------
    pandas.DataFrame
        `Ramp.figures` of every rate, concatenated, with change_lpm (the width's change
        from the previous rate, NaN at the first) and converged.

    Raises
    ------
    InvalidOptionError
        As `ramp`.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.rig.procedures import hysteresis_slow_limit
    >>> hysteresis_slow_limit([Design()], 8.0, 1.0, max_halvings=2)  # doctest: +SKIP
    """
    rows, last = [], None
    rate = rate_lpm_per_s
    for _ in range(max_halvings + 1):
        f = ramp(designs, flow_a_lpm, flow_b_lpm, rate, **ramp_options).figures
        if last is not None:
            change = (f["width_lpm"].fillna(0) - last["width_lpm"].fillna(0)).abs()
            f = f.assign(change_lpm=change.to_numpy(), converged=(change < tol_lpm).to_numpy())
        else:
            f = f.assign(change_lpm=np.nan, converged=False)
        rows.append(f)
        if last is not None and f["converged"].all():
            break
        last, rate = f, rate / 2
    return pd.concat(rows, ignore_index=True)


def step(designs, flow_a_lpm: float, flow_b_lpm: float, rise_ms: float = 1.0,
         duration_ms: float = 100.0, ripple: bool = False, method: str = "fast") -> StepRun:
    """Flow from A to B within rise_ms (ripple off by default), from the steady state at A
    (at rest on the seat when A = 0): overshoot, rise and settling time (rom.transient).

    Parameters
    ----------
    designs : Design, list of Design or DataFrame
        The valves on the rig.
    flow_a_lpm, flow_b_lpm : float
        The flows before and after the step [L/min].
    rise_ms : float
        The step's rise time [ms], in [0, 1e4] and shorter than duration_ms.
    duration_ms : float
        How long the step is recorded [ms], in [1, 1e5].
    ripple : bool
        The pump's flow ripple on.
    method : str
        The integrator, ``"fast"`` or ``"reference"``.

    Returns
    -------
    StepRun
        The figures (a row per design: overshoot_pct, rise_ms, settling_ms, settled,
        p1_peak_mpa, p1_from_mpa, p1_to_mpa, status) and the sampled traces.

    Raises
    ------
    InvalidOptionError
        A time out of range, or a bad flow.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.rig.procedures import step
    >>> step([Design()], 0.0, 7.0).figures["overshoot_pct"]  # doctest: +SKIP
    """
    return flow_step(designs, flow_a_lpm, flow_b_lpm, rise_ms, duration_ms, ripple, method)


def hopf_flows(design, lo_lpm: float = 0.5, hi_lpm: float = 12.0, n: int = 400) -> list[float]:
    """The flows where the exact linearization's margin changes sign (linear interpolation on
    an n-point grid), ignoring on-stop points (their margin is the contact's).

    Parameters
    ----------
    design : Design
        The valve.
    lo_lpm, hi_lpm : float
        The flow range searched [L/min].
    n : int
        The grid's number of points.

    Returns
    -------
    list of float
        The flows [L/min] where the margin changes sign, ascending; empty when it does not.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.rig.procedures import hopf_flows
    >>> [round(q, 1) for q in hopf_flows(Design())]  # doctest: +SKIP
    [6.6]
    """
    q = np.linspace(lo_lpm, hi_lpm, n)
    rows = design_rows(design).loc[[0] * n].reset_index(drop=True).assign(flow_lpm=q)
    lin = evaluate(rows, simulate=False)
    m = np.where(lin["on_stop"].fillna(True).astype(bool), np.nan,
                 lin["stability_margin"].to_numpy(float))
    out = []
    for i in np.flatnonzero(np.sign(m[:-1]) * np.sign(m[1:]) < 0):
        out.append(float(q[i] + m[i] / (m[i] - m[i + 1]) * (q[i + 1] - q[i])))
    return out


__all__ = ["Ramp", "Staircase", "hopf_flows", "hysteresis_slow_limit", "ramp", "staircase",
           "step"]
