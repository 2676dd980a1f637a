"""Where a sustained oscillation starts and stops along a run: the windows' self-excited flags
debounced (a change counts when it holds for MIN_WINDOWS windows in a row), each change with
its flow and the leg of the profile it happened on."""

from __future__ import annotations

import numpy as np
import pandas as pd

MIN_WINDOWS = 3


def changes(flag: np.ndarray, min_windows: int = MIN_WINDOWS) -> list[tuple[int, bool]]:
    """(index, new state) of every debounced change of a boolean sequence; the state starts
    as the sequence's first value.

    Parameters
    ----------
    flag : array_like of bool
        The sequence (a design's self-excited flag per window).
    min_windows : int
        How many values in a row a change must hold to count.

    Returns
    -------
    list of (int, bool)
        The index where each change starts and the new state; empty for an empty sequence.

    Examples
    --------
    >>> from studies.rig.transitions import changes
    >>> changes([0, 0, 1, 1, 1, 0, 1, 1, 1])
    [(2, True)]
    >>> changes([1, 1, 0, 0, 0], min_windows=2)
    [(2, False)]
    """
    flag = np.asarray(flag, dtype=bool)
    if not len(flag):
        return []
    out, state, i = [], bool(flag[0]), 0
    while i < len(flag):
        if flag[i] != state and (flag[i:i + min_windows] == flag[i]).all() \
                and len(flag[i:i + min_windows]) == min_windows:
            state = bool(flag[i])
            out.append((i, state))
        i += 1
    return out


def transitions(windows: pd.DataFrame, legs: list[tuple[float, float, str]],
                min_windows: int = MIN_WINDOWS) -> pd.DataFrame:
    """One row per design and change: design, leg ("down" / "up" / ...), event ("onset" or
    "quench"), flow_lpm, t_s. legs: (t_start, t_end, name) of the profile's legs.

    Parameters
    ----------
    windows : pandas.DataFrame
        The window figures (`RigRun.windows`): design, t_s, flow_lpm, self_excited.
    legs : list of (float, float, str)
        (t_start [s], t_end [s], name) of the profile's legs; a change outside every leg is
        put on the last.
    min_windows : int
        How many windows in a row a change must hold (`changes`).

    Returns
    -------
    pandas.DataFrame
        Columns design, leg, event (``"onset"`` or ``"quench"``), flow_lpm, t_s.

    Examples
    --------
    >>> import pandas as pd
    >>> from studies.rig.transitions import transitions
    >>> w = pd.DataFrame({"design": 0, "t_s": [0.1 * i for i in range(8)],
    ...                   "flow_lpm": [8.0 - i for i in range(8)],
    ...                   "self_excited": [False] * 3 + [True] * 5})
    >>> transitions(w, [(0.0, 1.0, "down")]).to_dict("records")
    [{'design': 0, 'leg': 'down', 'event': 'onset', 'flow_lpm': 5.0, 't_s': 0.3...}]
    """
    rows = []
    for d, w in windows.groupby("design", sort=True):
        w = w.reset_index(drop=True)
        for i, state in changes(w["self_excited"].to_numpy(), min_windows):
            t = float(w["t_s"][i])
            leg = next((name for a, b, name in legs if a <= t <= b), legs[-1][2])
            rows.append({"design": int(d), "leg": leg, "event": "onset" if state else "quench",
                         "flow_lpm": float(w["flow_lpm"][i]), "t_s": t})
    return pd.DataFrame(rows, columns=["design", "leg", "event", "flow_lpm", "t_s"])


def onset_quench(events: pd.DataFrame, design: int = 0) -> dict:
    """The first onset on the way down, the last quench on the way up, and the hysteresis
    width (quench - onset, >= 0; 0 when the boundary is crossed without bistability) of one
    design's events; NaN where there is none.

    Parameters
    ----------
    events : pandas.DataFrame
        The events of a ramp (`transitions`).
    design : int
        The design's index.

    Returns
    -------
    dict
        onset_lpm, quench_lpm and width_lpm [L/min].

    Examples
    --------
    >>> import pandas as pd
    >>> from studies.rig.transitions import onset_quench
    >>> e = pd.DataFrame({"design": [0, 0], "leg": ["down", "up"],
    ...                   "event": ["onset", "quench"], "flow_lpm": [4.0, 5.5], "t_s": [1.0, 3.0]})
    >>> onset_quench(e)
    {'onset_lpm': 4.0, 'quench_lpm': 5.5, 'width_lpm': 1.5}
    """
    e = events[events["design"] == design]
    down = e[(e["leg"] == "down") & (e["event"] == "onset")]
    up = e[(e["leg"] == "up") & (e["event"] == "quench")]
    onset = float(down["flow_lpm"].iloc[0]) if len(down) else float("nan")
    quench = float(up["flow_lpm"].iloc[-1]) if len(up) else float("nan")
    return {"onset_lpm": onset, "quench_lpm": quench,
            "width_lpm": abs(quench - onset) if np.isfinite(onset + quench) else float("nan")}


__all__ = ["MIN_WINDOWS", "changes", "transitions", "onset_quench"]
