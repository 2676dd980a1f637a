"""A dsrv on the rig's flow ramps: the pump flow swept slowly up from lo to hi and back down
(the compiled RK4 with Q(t) = Q + dQ/dt t), read in windows: the lift's peak-to-peak and the
seat impacts per window. Where the Hopf point is subcritical, the valve quenches on the way
up at a higher flow than it starts on the way down (hysteresis); with the poppet hitting its
seat in every cycle (past grazing), it chatters, and the impacts say so."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from rom.physics.acoustics import count_impacts
from rom.valves.dsrv.kernel import run
from rom.valves.dsrv.model import equilibrium

if TYPE_CHECKING:
    from rom.valves.dsrv.design import DsrvDesign
    from rom.valves.dsrv.valve import DsrvValve

LOUD = 0.01  # a window swings over 1 % of the stroke


def ramp_windows(valve: DsrvValve, design: DsrvDesign, lo_lpm: float, hi_lpm: float,
                 rate_lpm_s: float, fs_hz: float = 20_000.0, window_s: float = 0.02,
                 settle_s: float = 0.2, kick: float = 1e-4) -> pd.DataFrame:
    """Per window of both legs (up: lo -> hi, then down: hi -> lo, after settle_s at lo from
    the equilibrium nudged by 2 % of the stroke): leg, flow_lpm (mid-window), x_pp_mm,
    impacts, p_in_mean_mpa, loud.

    kick: the rig's disturbance, a lift step of this fraction of the stroke at each window's
    start. Without it a slow ramp through a Hopf point keeps the equilibrium exponentially
    close to its unstable state, and the onset lags the point by a flow that does not shrink
    with the rate (the slow passage's delay); a real rig's pump and noise end that.

    Parameters
    ----------
    valve : DsrvValve
        The valve type (its `params`).
    design : DsrvDesign
        The design; its own flow is replaced by the ramp's.
    lo_lpm : float
        The ramp's lowest flow [L/min], > 0.
    hi_lpm : float
        Its highest flow [L/min], > lo_lpm.
    rate_lpm_s : float
        The sweep rate [L/min/s], > 0.
    fs_hz : float
        The runs' sample rate [Hz].
    window_s : float
        The length of a window [s].
    settle_s : float
        The run at lo_lpm before the up leg [s].
    kick : float
        The lift step at each window's start, as a fraction of the stroke.

    Returns
    -------
    pandas.DataFrame
        One row per window: ``leg`` ("up", "down"), ``flow_lpm``, ``x_pp_mm``,
        ``impacts``, ``p_in_mean_mpa``, ``loud`` (x_pp over 1 % of the stroke).

    Raises
    ------
    InvalidOptionError
        Not 0 < lo_lpm < hi_lpm, or rate_lpm_s <= 0.

    Examples
    --------
    The runs compile the dsrv kernel on first use (seconds), so they are not run here:

    >>> from rom.valves.dsrv.design import DsrvDesign
    >>> from rom.valves.dsrv.ramp import ramp_windows
    >>> from rom.valves.dsrv.valve import DSRV
    >>> w = ramp_windows(DSRV, DsrvDesign(), 5.0, 20.0, 500.0)  # doctest: +SKIP
    >>> list(w["leg"])  # doctest: +SKIP
    ['up', 'up', 'down', 'down']
    """
    from rom.errors import InvalidOptionError, number_option

    lo_lpm, hi_lpm, rate_lpm_s = (number_option(k, v, 0, lo_open=True, unit=u) for k, v, u in
                                  (("lo_lpm", lo_lpm, "L/min"), ("hi_lpm", hi_lpm, "L/min"),
                                   ("rate_lpm_s", rate_lpm_s, "L/min/s")))
    if not lo_lpm < hi_lpm:
        raise InvalidOptionError(f"a ramp needs 0 < lo ({lo_lpm:g}) < hi ({hi_lpm:g}) L/min "
                                 f"and a rate > 0 ({rate_lpm_s:g} L/min/s)")
    p = valve.params(design.replace(flow_lpm=lo_lpm))
    y0 = equilibrium(p).y + np.array([[0.02 * p.X[0], 0.0, 0.0]])
    _, ys = run(p, y0, settle_s, fs_hz)
    t_leg = (hi_lpm - lo_lpm) / rate_lpm_s
    rate = rate_lpm_s / 6e4
    out = []
    start, q0 = ys[:, -1], lo_lpm
    n_win = max(int(round(t_leg / window_s)), 1)
    for leg, sign in (("up", 1.0), ("down", -1.0)):
        for j in range(n_win):  # window by window, each kicked by the rig's disturbance
            q_start = q0 + sign * rate_lpm_s * j * window_s
            start = start + np.array([[kick * p.X[0], 0.0, 0.0]])
            t, y = run(p.with_flow(np.array([q_start / 6e4])), start, window_s, fs_hz,
                       q_rate_m3_s2=sign * rate)
            x = y[0, :, 0]
            out.append({"leg": leg, "flow_lpm": q_start + sign * rate_lpm_s * window_s / 2,
                        "x_pp_mm": float(np.ptp(x) * 1e3),
                        "impacts": int(count_impacts(x, p.X[0])),
                        "p_in_mean_mpa": float(y[0, :, 2].mean() / 1e6)})
            start = y[:, -1]
        q0 = hi_lpm
    df = pd.DataFrame(out)
    df["loud"] = df["x_pp_mm"] > LOUD * float(p.X[0]) * 1e3
    return df


def transitions(windows: pd.DataFrame) -> dict[str, Any]:
    """Per leg, the flows where the valve falls quiet (quench) or starts to swing (onset),
    as the mid-flow between the two windows, and the hysteresis: the gap between the up
    leg's quench and the down leg's onset (0 where they meet: no hysteresis).

    Parameters
    ----------
    windows : pandas.DataFrame
        `ramp_windows`' frame (``leg``, ``flow_lpm``, ``loud``, ``impacts``).

    Returns
    -------
    dict
        ``up`` and ``down``: lists of ``{"flow_lpm", "kind"}`` ("quench" or "onset");
        ``hysteresis_lpm`` (NaN without an up quench and a down onset); ``impacts_up``,
        ``impacts_down``; ``chatter_up_lpm``, ``chatter_down_lpm``: the (lowest, highest)
        flow of the windows with impacts, or None.

    Examples
    --------
    >>> import pandas as pd
    >>> from rom.valves.dsrv.ramp import transitions
    >>> w = pd.DataFrame({"leg": ["up", "up", "down", "down"],
    ...                   "flow_lpm": [10.0, 20.0, 20.0, 10.0],
    ...                   "loud": [True, False, False, True], "impacts": [0, 0, 0, 0]})
    >>> r = transitions(w)
    >>> r["up"], r["down"], r["hysteresis_lpm"]
    ([{'flow_lpm': 15.0, 'kind': 'quench'}], [{'flow_lpm': 15.0, 'kind': 'onset'}], 0.0)
    """
    out: dict[str, Any] = {}
    for leg in ("up", "down"):
        w = windows[windows["leg"] == leg].reset_index(drop=True)
        loud = w["loud"].to_numpy()
        changes = np.flatnonzero(loud[1:] != loud[:-1])
        out[leg] = [{"flow_lpm": float((w["flow_lpm"][i] + w["flow_lpm"][i + 1]) / 2),
                     "kind": "quench" if loud[i] else "onset"} for i in changes]
    up_q = [c["flow_lpm"] for c in out["up"] if c["kind"] == "quench"]
    down_o = [c["flow_lpm"] for c in out["down"] if c["kind"] == "onset"]
    out["hysteresis_lpm"] = (abs(up_q[-1] - down_o[0]) if up_q and down_o else float("nan"))
    for leg in ("up", "down"):
        w = windows[windows["leg"] == leg]
        hit = w[w["impacts"] > 0]["flow_lpm"]
        out[f"impacts_{leg}"] = int(w["impacts"].sum())
        out[f"chatter_{leg}_lpm"] = ((float(hit.min()), float(hit.max())) if len(hit)
                                     else None)  # the windows with seat or stop impacts
    return out


__all__ = ["LOUD", "ramp_windows", "transitions"]
