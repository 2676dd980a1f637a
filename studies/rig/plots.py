"""The plots an NVH engineer expects of a rig run: the spectrogram of p3 with the flow
profile over it, x_pp and noise against flow with the up and down legs in two colours (the
hysteresis loop), the staircase's p-Q characteristic and noise against flow, the step's p1(t);
measured points (studies.measurements) drawn over the simulated curves."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

LEG_COLOURS = {"down": "C0", "up": "C3"}


def spectrogram(run, design: int, path, title: str = "") -> None:
    """The A-weighted p3 PSD of every window (dB, proxy), the supply flow on the right.

    Parameters
    ----------
    run : RigRun
        The run (`studies.rig.run.run_profile`).
    design : int
        The design's index in the run.
    path : str or Path
        The image file to write (its format from the suffix).
    title : str
        The plot's title; default "spectrogram of p3".

    Examples
    --------
    >>> from studies.rig import plots
    >>> plots.spectrogram(ramp.run, 0, "spectrogram.png")  # doctest: +SKIP
    """
    w = run.windows[run.windows["design"] == design]
    spec = run.spectrogram[design]
    fig = Figure(figsize=(9, 4.5), layout="constrained")
    ax = fig.subplots()
    t = w["t_s"].to_numpy()
    top = np.nanmax(spec) if np.isfinite(spec).any() else 0.0
    mesh = ax.pcolormesh(t, run.freqs_hz, spec.T, shading="nearest", cmap="magma",
                         vmin=top - 60, vmax=top)
    fig.colorbar(mesh, ax=ax, pad=0.08, label="A-weighted p3 PSD [dB re (20 uPa)^2/Hz], proxy")
    ax.set(yscale="log", ylim=(50, run.freqs_hz.max()), xlabel="time [s]",
           ylabel="frequency [Hz]", title=title or "spectrogram of p3")
    ax2 = ax.twinx()
    ax2.plot(t, w["flow_lpm"], color="cyan", lw=1.2)
    ax2.set_ylabel("supply flow [L/min]", color="c")
    fig.savefig(path, dpi=110)


def hysteresis(ramp, design: int, path, title: str = "") -> None:
    """x_pp (top) and the short-time OASPL proxy (bottom) against flow, a colour per leg;
    the onset and quench flows marked.

    Parameters
    ----------
    ramp : Ramp
        The ramp (`studies.rig.procedures.ramp`).
    design : int
        The design's index in the ramp.
    path : str or Path
        The image file to write.
    title : str
        The plot's title; default the rate, onset and quench flows.

    Examples
    --------
    >>> from studies.rig import plots
    >>> plots.hysteresis(ramp, 0, "hysteresis.png")  # doctest: +SKIP
    """
    w = ramp.run.windows[ramp.run.windows["design"] == design]
    leg = np.full(len(w), ramp.legs[-1][2], dtype=object)
    for a, b, name in ramp.legs:
        leg[(w["t_s"] >= a).to_numpy() & (w["t_s"] <= b).to_numpy()] = name
    fig = Figure(figsize=(7.5, 6), layout="constrained")
    a, b = fig.subplots(2, 1, sharex=True)
    for name in dict.fromkeys(leg):
        sel = leg == name
        for ax, col in ((a, "x_pp_mm"), (b, "oaspl_proxy_db")):
            ax.plot(w["flow_lpm"][sel], w[col][sel], ".-", ms=2, lw=0.7,
                    color=LEG_COLOURS.get(name, "k"), label=f"{name} leg")
    f = ramp.figures.iloc[design]
    for ax in (a, b):
        for key, ls in (("onset_lpm", "--"), ("quench_lpm", ":")):
            if np.isfinite(f[key]):
                ax.axvline(f[key], color="k", ls=ls, lw=0.8)
        ax.grid(alpha=0.3)
    a.set(ylabel="x peak-to-peak [mm]", title=title or (
        f"ramp at {ramp.rate_lpm_per_s:g} L/min per s: onset {f['onset_lpm']:.2f} (dashed), "
        f"quench {f['quench_lpm']:.2f} L/min (dotted)"))
    a.title.set_fontsize(9)
    b.set(xlabel="supply flow [L/min]", ylabel="short-time OASPL proxy [dB(A)]")
    a.legend(fontsize=8)
    fig.savefig(path, dpi=110)


def staircase(steps: pd.DataFrame, labels: list[str], path, measured=None) -> None:
    """p_in (top) and the OASPL proxy (bottom) of each step against its flow, a line per
    design; open markers where self-excited; measured points (and their 2 sigma) over them.

    Parameters
    ----------
    steps : pandas.DataFrame
        The staircase's steps (`Staircase.steps`): design, step, flow_lpm, p_in_mpa,
        oaspl_proxy_db, self_excited.
    labels : list of str
        A label per design.
    path : str or Path
        The image file to write.
    measured : Measurements, optional
        Measured points (`studies.measurements`) drawn with 2-sigma bars.

    Examples
    --------
    >>> import os, tempfile
    >>> import pandas as pd
    >>> from studies.rig import plots
    >>> steps = pd.DataFrame({"design": 0, "step": [0, 1], "flow_lpm": [4.0, 8.0],
    ...                       "p_in_mpa": [1.0, 1.2], "oaspl_proxy_db": [60.0, 65.0],
    ...                       "self_excited": [False, True]})
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     plots.staircase(steps, ["nominal"], os.path.join(tmp, "staircase.png"))
    ...     os.listdir(tmp)
    ['staircase.png']
    """
    fig = Figure(figsize=(7.5, 6.5), layout="constrained")
    a, b = fig.subplots(2, 1, sharex=True)
    for d, g in steps.groupby("design"):
        g = g.sort_values("step")
        c = f"C{int(d)}"
        se = g["self_excited"].to_numpy(bool)
        for ax, col in ((a, "p_in_mpa"), (b, "oaspl_proxy_db")):
            ax.plot(g["flow_lpm"], g[col], "-", color=c, lw=0.8, label=labels[int(d)])
            ax.plot(g["flow_lpm"][~se], g[col][~se], "o", color=c, ms=4)
            ax.plot(g["flow_lpm"][se], g[col][se], "o", mfc="none", color=c, ms=5)
    if measured is not None:
        _measured(a, b, measured)
    a.set(ylabel="mean inlet pressure p_in [MPa]", title="staircase: the rig's p-Q "
          "characteristic (open: self-excited)")
    b.set(xlabel="supply flow [L/min]", ylabel="OASPL proxy [dB(A)]")
    for ax in (a, b):
        ax.grid(alpha=0.3)
    a.legend(fontsize=7)
    fig.savefig(path, dpi=110)


def _measured(a, b, m) -> None:
    v, s, d = m.values, m.sigmas, m.designs
    for ax, col in ((a, "p_in_mpa"), (b, "spl_db")):
        if col in v and v[col].notna().any():
            ok = v[col].notna().to_numpy()
            ax.errorbar(d["flow_lpm"][ok], v[col][ok], yerr=2 * s[col][ok], fmt="ks", ms=4,
                        mfc="none", capsize=2, label="measured (2 sigma)")
    a.legend(fontsize=7)


def step(run, labels: list[str], path) -> None:
    """p1(t) of each design's step with its 2 % settling band.

    Parameters
    ----------
    run : StepRun
        The step (`studies.rig.procedures.step`).
    labels : list of str
        A label per design.
    path : str or Path
        The image file to write.

    Examples
    --------
    >>> from studies.rig import plots
    >>> plots.step(run, ["nominal"], "step.png")  # doctest: +SKIP
    """
    fig = Figure(figsize=(8, 4.5), layout="constrained")
    ax = fig.subplots()
    for i, label in enumerate(labels):
        tr, f = run.trace(i), run.figures.iloc[i]
        ax.plot(tr["t_ms"], tr["p1_mpa"], color=f"C{i}", lw=0.9,
                label=f"{label}: overshoot {f['overshoot_pct']:.0f} %, "
                      + (f"settles {f['settling_ms']:.1f} ms" if f["settled"]
                         else "does not settle"))
        span = 0.02 * abs(f["p1_to_mpa"] - f["p1_from_mpa"])
        ax.axhspan(f["p1_to_mpa"] - span, f["p1_to_mpa"] + span, color=f"C{i}", alpha=0.12)
    ax.set(xlabel="time [ms]", ylabel="p1 [MPa]", title="flow step")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=110)


__all__ = ["LEG_COLOURS", "spectrogram", "hysteresis", "staircase", "step"]
