"""Time runs and the per-row outputs of dsrv designs.

`simulate`: one design from a state (default: nudged off its equilibrium) with scipy's
Radau and the exact Jacobian (the contacts are stiff). `evaluate`: per row the equilibrium,
the exact linearization (margin, frequency, the nondimensional groups and the closed-form
Routh-Hurwitz value), and, with simulate=True, the run from the nudged equilibrium and, for a
linearly stable row, the run released from the stroke limit (a second attractor: hard
excitation) over the window [t_end/2, t_end]: x peak-to-peak, seat and stop impacts, the
time-mean and peak-to-peak reservoir pressure, the tone."""

from __future__ import annotations

from typing import Any, cast

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp

from rom.errors import WorkbenchError
from rom.physics.acoustics import count_impacts
from rom.status import OK
from rom.valves.dsrv.design import DESIGN_COLUMNS, FIELD_DEFAULTS, validation_messages
from rom.valves.dsrv.model import (
    DsrvEquilibrium,
    DsrvParams,
    cracking_pressure,
    groups,
    jacobian,
    linearize,
    open_lift,
    params_of,
    rhs,
    routh_hopf,
)

FS_HZ = 50_000.0


class DsrvRunError(WorkbenchError, RuntimeError):
    """A dsrv time run that the integrator could not finish."""


SUSTAINED = 0.01  # a self-excited row swings over 1 % of its stroke at the end of the run
OUTPUTS = {
    "x_eq_mm": ("mm", "equilibrium lift"),
    "p_in_mpa": ("MPa", "equilibrium reservoir pressure (gauge over tank)"),
    "on_stop": ("bool", "the equilibrium rests on the stroke limit"),
    "cracking_pressure_mpa": ("MPa", "k x0 / A: the pressure that lifts the poppet"),
    "accumulation_pct": ("%", "100 (p_in - p_c) / p_c: the overpressure at the row's flow"),
    "margin_mode": ("name", "'contact' on the stroke limit, else 'valve'"),
    "stability_margin": ("-", "damping ratio of the least damped eigenvalue of the exact "
                              "linearization (negative: self-excited)"),
    "freq_hz": ("Hz", "frequency of that eigenvalue"),
    "sigma_max_per_s": ("1/s", "largest real part of the eigenvalues"),
    "kappa": ("-", "c / sqrt(k m)"), "beta": ("-", "E Q_r / (V p_r omega0)"),
    "delta": ("-", "x0 / x_r (1: x_r = x0)"), "q": ("-", "Q / Q_r"),
    "routh_hurwitz": ("-", "(kappa + beta f_p)(1 + kappa beta f_p) - beta (f_p + f_y): "
                           "stable where positive (open equilibria)"),
    "x_pp_mm": ("mm", "lift peak-to-peak over the window (run from the nudged equilibrium)"),
    "impacts": ("count", "seat and stop contacts in the window"),
    "p_in_mean_mpa": ("MPa", "time-mean reservoir pressure over the window"),
    "p_in_pp_mpa": ("MPa", "its peak-to-peak (the pulsation)"),
    "self_excited": ("bool", "the run from the equilibrium still swings over 1 % of the stroke"),
    "tone_freq_hz": ("Hz", "the limit cycle's frequency (self-excited rows)"),
    "hard_excited": ("bool", "a linearly stable row released from the stroke limit keeps "
                             "swinging (a second attractor)"),
    "released_x_pp_mm": ("mm", "that run's lift peak-to-peak over the window"),
    "released_impacts": ("count", "its contacts in the window"),
}


def design_frame(designs: Any) -> pd.DataFrame:
    """Designs as a frame of every dsrv column (defaults filled in).

    Parameters
    ----------
    designs : DsrvDesign, dict, list of those, or DataFrame
        The designs; a column missing from them all takes its default.

    Returns
    -------
    pandas.DataFrame
        ``valve`` (``"dsrv"``) and every column of `DESIGN_COLUMNS`, not yet validated.

    Raises
    ------
    UnknownParameterError
        A column that is not a dsrv field.

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.run import design_frame
    >>> design_frame([DsrvDesign(), DsrvDesign(flow_lpm=30.0)])[["valve", "flow_lpm"]]
      valve  flow_lpm
    0  dsrv      20.0
    1  dsrv      30.0
    """
    if isinstance(designs, pd.DataFrame):
        frame = designs.copy()
    else:  # each row its own defaults: a partial dict beside a design is not NaN
        items = designs if isinstance(designs, (list, tuple)) else [designs]
        frame = pd.DataFrame([{**FIELD_DEFAULTS, **(d.to_dict() if hasattr(d, "to_dict")
                                                    else dict(d))} for d in items])
    from rom.design import UnknownParameterError
    from rom.valves.dsrv.design import _unknown

    unknown = set(frame.columns) - set(DESIGN_COLUMNS) - {"valve"}
    if unknown:
        raise UnknownParameterError(_unknown(unknown))
    for k, v in FIELD_DEFAULTS.items():
        if k not in frame.columns:
            frame[k] = v
    frame["valve"] = "dsrv"
    return frame[["valve", *DESIGN_COLUMNS]]


def simulate_params(p: DsrvParams, y0: np.ndarray, t_end_s: float, fs_hz: float = FS_HZ,
                    rtol: float = 1e-7) -> tuple[np.ndarray, np.ndarray, str]:
    """One design (p of length 1) from y0 (3,): the sampled times (T,), states (T, 3) and
    '' or the solver's failure.

    Parameters
    ----------
    p : DsrvParams
        One design.
    y0 : numpy.ndarray
        The initial state (3,): x [m], v [m/s], p [Pa].
    t_end_s : float
        The run's length [s], from t = 0.
    fs_hz : float
        The sample rate [Hz].
    rtol : float
        Radau's relative tolerance.

    Returns
    -------
    t : numpy.ndarray
        The sample times (T,) [s]; empty on a failure.
    y : numpy.ndarray
        The states (T, 3) [SI]; empty on a failure.
    error : str
        ``""`` or the solver's message.

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.features import design_columns
    >>> from rom.valves.dsrv.model import params_of
    >>> p = params_of(design_columns(DsrvDesign()))
    >>> from rom.valves.dsrv.model import equilibrium
    >>> from rom.valves.dsrv.run import simulate_params
    >>> t, y, err = simulate_params(p, equilibrium(p).y[0], 0.001)
    >>> y.shape, err
    ((51, 3), '')
    """
    def f(t: float, y: np.ndarray) -> np.ndarray:
        return cast(np.ndarray, rhs(t, y[None, :], p)[0])

    def jac(t: float, y: np.ndarray) -> np.ndarray:
        return cast(np.ndarray, jacobian(t, y[None, :], p)[0])

    t_eval = np.minimum(np.arange(0.0, t_end_s + 0.5 / fs_hz, 1.0 / fs_hz), t_end_s)
    scale = np.array([p.X[0], p.X[0] * np.sqrt(p.k[0] / p.m[0]), max(p.k[0] * p.x0[0]
                                                                    / p.A[0], 1e5)])
    sol = solve_ivp(f, (0.0, t_end_s), y0, method="Radau", jac=jac, t_eval=t_eval,
                    rtol=rtol, atol=1e-9 * scale, max_step=0.25 / fs_hz * 10)
    if not sol.success:
        return t_eval[:0], np.zeros((0, 3)), str(sol.message)
    return sol.t, sol.y.T, ""


def _window(t: np.ndarray, y: np.ndarray, t_end_s: float, X: float) -> dict[str, float]:
    w = t >= t_end_s / 2
    x, pr = y[w, 0], y[w, 2]
    return {"x_pp_mm": (x.max() - x.min()) * 1e3, "impacts": int(count_impacts(x, X)),
            "p_in_mean_mpa": pr.mean() / 1e6, "p_in_pp_mpa": (pr.max() - pr.min()) / 1e6,
            "tone_freq_hz": _tone(x, t[w])}


def _tone(x: np.ndarray, t: np.ndarray) -> float:
    """Frequency of a sustained swing: the mean spacing of its upward mean crossings."""
    xc = x - x.mean()
    up = np.flatnonzero((xc[:-1] < 0) & (xc[1:] >= 0))
    if len(up) < 3:
        return float("nan")
    return float((len(up) - 1) / (t[up[-1]] - t[up[0]]))


def evaluate(designs: Any, simulate: bool = True, t_end_s: float = 0.2, fs_hz: float = FS_HZ,
             hard_excitation: bool = True, method: str = "fast") -> pd.DataFrame:
    """The design columns (with `valve`) and OUTPUTS, a row per design; an invalid row gets
    its status and message and NaN outputs. method: "fast" (the compiled RK4, all designs
    at once) or "reference" (scipy's Radau with the exact Jacobian, one after the other).

    Parameters
    ----------
    designs : DsrvDesign, dict, list of those, or DataFrame
        The designs (`design_frame`).
    simulate : bool
        False gives the equilibrium and linearization only (the run columns NaN / None).
    t_end_s : float
        The runs' length [s]; their figures are taken over [t_end_s / 2, t_end_s].
    fs_hz : float
        The runs' sample rate [Hz].
    hard_excitation : bool
        Also the run released from the stroke limit of every linearly stable row
        (``hard_excited``, ``released_*``); False skips those runs: ``released_*`` NaN,
        ``hard_excited`` False.
    method : {"fast", "reference"}
        The integrator of the runs.

    Returns
    -------
    pandas.DataFrame
        ``valve``, the design columns, OUTPUTS, ``status`` and ``message``; a failed run
        gives ``solver_failed``.

    Raises
    ------
    InvalidOptionError
        An unknown `method`, or `t_end_s` outside [0.002, 10] s or `fs_hz` outside
        [1 kHz, 2 MHz].
    UnknownParameterError
        A column that is not a dsrv field.

    Examples
    --------
    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.run import evaluate
    >>> rows = evaluate([DsrvDesign(), DsrvDesign(flow_lpm=5.0)], simulate=False)
    >>> rows[["flow_lpm", "stability_margin", "status"]].round(3)
       flow_lpm  stability_margin status
    0      20.0             0.036     ok
    1       5.0            -0.031     ok
    """
    from rom.errors import InvalidOptionError, number_option

    if method not in ("fast", "reference"):
        raise InvalidOptionError(f"method={method!r} must be 'fast' or 'reference'")
    t_end_s = number_option("t_end_s", t_end_s, 0.002, 10, unit="s")
    fs_hz = number_option("fs_hz", fs_hz, 1_000, 2e6, unit="Hz")
    frame = design_frame(designs)
    msgs = validation_messages({k: frame[k].to_numpy() for k in DESIGN_COLUMNS})
    n = len(frame)
    out = {k: np.full(n, np.nan) for k in OUTPUTS}
    for k in ("on_stop", "self_excited", "hard_excited", "margin_mode"):
        out[k] = np.full(n, None, dtype=object)
    out["status"] = np.where(msgs == "", OK, "invalid_design").astype(object)
    out["message"] = msgs.astype(object)
    good = np.flatnonzero(msgs == "")
    if len(good):
        p = params_of({k: frame[k].to_numpy()[good] for k in DESIGN_COLUMNS})
        eq, _, margin, freq, sigma = linearize(p)
        g = groups(p)
        pc = cracking_pressure(p)
        h, _ = routh_hopf(g["kappa"], g["beta"], g["delta"], open_lift(g["q"], g["delta"]))
        cols = {"x_eq_mm": eq.x * 1e3, "p_in_mpa": eq.p / 1e6, "on_stop": eq.on_stop,
                "cracking_pressure_mpa": pc / 1e6, "accumulation_pct": 100 * (eq.p - pc) / pc,
                "margin_mode": np.where(eq.on_stop, "contact", "valve"),
                "stability_margin": margin, "freq_hz": freq, "sigma_max_per_s": sigma,
                "kappa": g["kappa"], "beta": g["beta"], "delta": g["delta"], "q": g["q"],
                "routh_hurwitz": np.where(eq.on_stop, np.nan, h)}
        for k, v in cols.items():
            out[k][good] = v
        if simulate:
            _runs(p, eq, margin, good, out, t_end_s, fs_hz, hard_excitation, method)
    result = frame.copy()
    for k in (*OUTPUTS, "status", "message"):
        result[k] = out[k]
    return result


def _runs(p: DsrvParams, eq: DsrvEquilibrium, margin: np.ndarray, rows: np.ndarray,
          out: dict[str, np.ndarray], t_end_s: float, fs_hz: float, hard_excitation: bool,
          method: str) -> None:
    """The run from the nudged equilibrium of every row, and the released run of the
    linearly stable ones, over [t_end/2, t_end]."""
    y0 = eq.y + np.stack([0.02 * p.X, np.zeros(p.n), np.zeros(p.n)], axis=1)
    runs = _batch(p, y0, t_end_s, fs_hz, method)
    stable = np.flatnonzero(margin > 0) if hard_excitation else np.zeros(0, int)
    released: dict[Any, tuple[np.ndarray, np.ndarray, str]] = {}
    if len(stable):
        sub = p.take(stable)
        y_rel = np.stack([sub.X, np.zeros(sub.n), eq.p[stable]], axis=1)
        released = dict(zip(stable, _batch(sub, y_rel, t_end_s, fs_hz, method)))
    for j, i in enumerate(rows):
        t, y, err = runs[j]
        if err:
            out["status"][i], out["message"][i] = "solver_failed", err
            continue
        w = _window(t, y, t_end_s, p.X[j])
        for k, v in w.items():
            out[k][i] = v
        excited = w["x_pp_mm"] > SUSTAINED * p.X[j] * 1e3
        out["self_excited"][i] = bool(excited)
        if not excited:
            out["tone_freq_hz"][i] = np.nan
        out["hard_excited"][i] = False
        if j in released:
            t, y, err = released[j]
            if err:
                out["status"][i], out["message"][i] = "solver_failed", f"released run: {err}"
                continue
            r = _window(t, y, t_end_s, p.X[j])
            out["released_x_pp_mm"][i] = r["x_pp_mm"]
            out["released_impacts"][i] = r["impacts"]
            out["hard_excited"][i] = bool(r["x_pp_mm"] > 0.3 * p.X[j] * 1e3)


def _batch(p: DsrvParams, y0: np.ndarray, t_end_s: float, fs_hz: float,
           method: str) -> list[tuple[np.ndarray, np.ndarray, str]]:
    """[(t, states (T, 3), error)] per design: the compiled RK4 (fast) or scipy's Radau
    (reference), recorded from t_end/2."""
    if method == "reference":
        out = []
        for j in range(p.n):
            t, y, err = simulate_params(p.take(slice(j, j + 1)), y0[j], t_end_s, fs_hz)
            keep = t >= t_end_s / 2 - 0.25 / fs_hz
            out.append((t[keep], y[keep], err))
        return out
    from rom.valves.dsrv.kernel import run

    t, y = run(p, y0, t_end_s, fs_hz, record_from_s=t_end_s / 2)
    ok = np.isfinite(y).all(axis=(1, 2))
    return [(t, y[j], "" if ok[j] else "the explicit run diverged (non-finite state)")
            for j in range(p.n)]


__all__ = ["FS_HZ", "DsrvRunError", "SUSTAINED", "OUTPUTS", "design_frame", "simulate_params",
           "evaluate"]
