"""One rig run: designs driven by a supply-flow profile (rom.physics.supply.FlowProfile) for
a long time, integrated in chunks (memory stays bounded: a 32 s ramp is 1.6 M samples a
design), read in sliding windows (studies.rig.signals), the states kept decimated."""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass

import numpy as np
import pandas as pd

from rom.batch import prepare
from rom.console import Progress
from rom.physics.acoustics import SAMPLE_RATE_HZ
from rom.physics.supply import LPM, FlowProfile
from rom.solvers import integrator, rest_state
from rom.status import OK
from studies.rig.signals import window_figures

log = logging.getLogger(__name__)
CHUNK_S = 0.5  # integrated at a time


@dataclass
class RigRun:
    """windows: one row per design and window (design, t_s at the window's centre, flow_lpm
    of the profile there, the window figures); traces: the states decimated (design, t_s,
    x_mm, p1_mpa, p3_mpa, flow_lpm); spectrogram (n, windows, freqs) A-weighted p3 PSD [dB]
    with `freqs_hz`; status/message per design.

    Attributes
    ----------
    windows : pandas.DataFrame
        One row per design and window: design, t_s (the window's centre), flow_lpm, p_in_mpa,
        p_in_pp_mpa, x_pp_mm, osc_rms_um, osc_freq_hz, self_excited, oaspl_proxy_db,
        band_200_800_db, then the other window figures (`studies.rig.signals.window_figures`).
    traces : pandas.DataFrame
        The states decimated: design, t_s, flow_lpm, x_mm, p1_mpa, p3_mpa.
    spectrogram : numpy.ndarray
        (n, windows, freqs) A-weighted p3 PSD [dB], 20 Hz to 5 kHz.
    freqs_hz : numpy.ndarray
        The spectrogram's frequencies [Hz].
    status : numpy.ndarray
        Per design: ``"ok"`` or ``"diverged"``.
    message : numpy.ndarray
        Per design: the integrator's message where it failed, else ``""``.
    """

    windows: pd.DataFrame
    traces: pd.DataFrame
    spectrogram: np.ndarray
    freqs_hz: np.ndarray
    status: np.ndarray
    message: np.ndarray


def profile_flow_lpm(profile: FlowProfile, t) -> np.ndarray:
    """The profile's mean flow [L/min] of each design at times t (n, k).

    Parameters
    ----------
    profile : FlowProfile
        The supply-flow profile of n designs (`rom.physics.supply`).
    t : array_like
        Times [s]: (n, k), one row per design, or (k,) shared by all.

    Returns
    -------
    numpy.ndarray
        (n, k) flows [L/min], interpolated linearly in the profile's breakpoints.

    Examples
    --------
    >>> from rom.physics.supply import LPM, FlowProfile
    >>> from studies.rig.run import profile_flow_lpm
    >>> prof = FlowProfile.shared([0.0, 1.0], [0.0, 10.0 * LPM], 1)
    >>> profile_flow_lpm(prof, [0.0, 0.5, 2.0]).round(6).tolist()
    [[0.0, 5.0, 10.0]]
    """
    t = np.atleast_2d(t)
    return np.stack([np.interp(t[i] if len(t) > 1 else t[0], profile.t[i], profile.q[i])
                     for i in range(profile.n)]) / LPM


def run_profile(designs, profile: FlowProfile, t_end_s: float, y0=None, ripple: bool = True,
                window_s: float = 0.1, hop_s: float = 0.05, decimate_hz: float = 2500.0,
                method: str = "fast", fs_hz: float = SAMPLE_RATE_HZ, solver_options=None,
                progress: bool | None = None, label: str = "rig") -> RigRun:
    """Drive `designs` (valid ones: rom.batch.prepare) with `profile` from y0 (default: at
    rest on the seat) for t_end_s; ripple=False switches the supply ripple off.

    Parameters
    ----------
    designs : Design, dict, DataFrame or a list of designs
        The valves, n of them (`rom.batch.prepare`, strict).
    profile : FlowProfile
        The supply-flow profile, one row per design.
    t_end_s : float
        How long to run [s], integrated in chunks of `CHUNK_S`.
    y0 : array_like, optional
        (n, 5) initial states [SI]; default at rest on the seat.
    ripple : bool
        The pump's flow ripple on.
    window_s, hop_s : float
        The sliding window and the hop between windows [s].
    decimate_hz : float
        The traces' sample rate [Hz] (approximately: a whole-sample stride).
    method : str
        The integrator, ``"fast"`` or ``"reference"`` (`rom.solvers.integrator`).
    fs_hz : float
        The simulation's sample rate [Hz].
    solver_options : dict, optional
        Keyword options passed on to the integrator.
    progress : bool, optional
        Show a progress bar; default when on a terminal.
    label : str
        The progress bar's label.

    Returns
    -------
    RigRun
        The window figures, decimated traces, spectrogram and status per design; a design
        whose run diverged keeps NaN from there on.

    Raises
    ------
    InvalidDesignError
        A design value outside its valid range.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.physics.supply import LPM, FlowProfile
    >>> from studies.rig.run import run_profile
    >>> prof = FlowProfile.shared([0.0, 1.0], [7.0 * LPM, 7.0 * LPM], 1)
    >>> run_profile([Design(flow_lpm=7.0)], prof, 1.0).status  # doctest: +SKIP
    array(['ok'], dtype=object)
    """
    batch = prepare(designs, strict=True)
    p = batch.params if ripple else batch.params.without_ripple()
    run_fn = functools.partial(integrator(method), **(solver_options or {}))
    n = p.n
    y = rest_state(p) if y0 is None else np.asarray(y0, dtype=float).copy()
    win, hop = int(round(window_s * fs_hz)), int(round(hop_s * fs_hz))
    step = max(1, int(round(fs_hz / decimate_hz)))
    alive = np.ones(n, dtype=bool)
    message = np.full(n, "", dtype=object)
    buf = np.zeros((n, 0, 5))
    buf_t0 = 0.0
    rows, specs, traces, freqs = [], [], [], None
    t0 = 0.0
    bar = Progress(int(np.ceil(t_end_s / CHUNK_S)), label, "chunks", enabled=progress)
    with bar:
        while t0 < t_end_s - 0.5 / fs_hz:
            t1 = min(t0 + CHUNK_S, t_end_s)
            run = run_fn(p, y, t0, t1, fs_hz, profile=profile)
            bad = run.status != OK
            message[bad & alive] = run.message[bad & alive]
            alive &= ~bad
            chunk = np.where(alive[:, None, None], run.y, np.nan)
            y = np.where(alive[:, None], run.y[:, -1], y)
            traces.append((run.t[::step], chunk[:, ::step]))
            first = len(traces) == 1  # later chunks repeat the previous chunk's last sample
            buf = np.concatenate([buf, chunk if first else chunk[:, 1:]], axis=1)
            start = 0
            while start + win <= buf.shape[1]:
                seg = buf[:, start:start + win]
                figs, (freqs, spec) = window_figures(seg, fs_hz, p.X, p.wr / (2 * np.pi),
                                                     p.eps > 0)
                t_w = buf_t0 + (start + (win - 1) / 2) / fs_hz  # the window centre
                figs["t_s"] = np.full(n, t_w)
                figs["flow_lpm"] = profile_flow_lpm(profile, np.full((n, 1), t_w))[:, 0]
                rows.append(figs)
                specs.append(spec)
                start += hop
            buf, buf_t0 = buf[:, start:], buf_t0 + start / fs_hz
            t0 = t1
            bar.update(1)
    frame = _windows_frame(rows, n)
    spectrogram = (np.stack(specs, axis=1) if specs else np.zeros((n, 0, 0)))
    return RigRun(frame, _traces_frame(traces, profile, n), spectrogram,
                  freqs if freqs is not None else np.zeros(0),
                  np.where(alive, OK, "diverged").astype(object), message)


def _windows_frame(rows: list[dict], n: int) -> pd.DataFrame:
    if not rows:
        return pd.DataFrame()
    cols = {k: np.stack([r[k] for r in rows], axis=1).ravel() for k in rows[0]}
    frame = pd.DataFrame(cols)
    frame.insert(0, "design", np.repeat(np.arange(n), len(rows)))
    first = ["design", "t_s", "flow_lpm", "p_in_mpa", "p_in_pp_mpa", "x_pp_mm", "osc_rms_um",
             "osc_freq_hz", "self_excited", "oaspl_proxy_db", "band_200_800_db"]
    return frame[first + [c for c in frame.columns if c not in first]]


def _traces_frame(traces, profile: FlowProfile, n: int) -> pd.DataFrame:
    t = np.concatenate([tt[1:] if i else tt for i, (tt, _) in enumerate(traces)])
    y = np.concatenate([yy[:, 1:] if i else yy for i, (_, yy) in enumerate(traces)], axis=1)
    flow = profile_flow_lpm(profile, np.tile(t, (n, 1)))
    return pd.DataFrame({"design": np.repeat(np.arange(n), len(t)), "t_s": np.tile(t, n),
                         "flow_lpm": flow.ravel(), "x_mm": y[:, :, 0].ravel() * 1e3,
                         "p1_mpa": y[:, :, 2].ravel() / 1e6,
                         "p3_mpa": y[:, :, 4].ravel() / 1e6})


__all__ = ["CHUNK_S", "RigRun", "profile_flow_lpm", "run_profile"]
