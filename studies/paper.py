"""`make paper`: reproduce the paper's observations (Figs. 4, 6, 7 and a stability map) into
$ARTIFACTS_DIR/paper/, with a table and a summary of where the three models disagree.

    python -m studies.paper [--out DIR] [--method fast|reference]
"""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

import numpy as np
import pandas as pd

from rom.artifacts import artifacts_dir
from rom.batch import prepare
from rom.console import markdown_table
from rom.design import Design
from rom.errors import OutputError
from rom.evaluation import evaluate
from rom.physics.acoustics import (
    BACKGROUND_DB,
    SAMPLE_RATE_HZ,
    TRANSMISSION_LOSS_DB,
    a_weighting_db,
    psd,
)
from rom.physics.attractors import HARD_X_PP_FRACTION, released_free_run
from rom.physics.stability import linearize
from rom.solvers import integrator, rest_state

log = logging.getLogger(__name__)
PAPER_DIAMETERS_MM = (1.8, 2.0, 2.2, 2.5)
TABLE_COLUMNS = ["orifice_diameter_mm", "stability_margin", "freq_hz", "paper_xi",
                 "paper_criterion_ok", "x_pp_mm", "impacts", "p2_rms_kpa", "oaspl_proxy_db",
                 "band_200_800_db", "peak_freq_hz", "self_excited", "hard_excited",
                 "released_x_pp_mm", "oaspl_worst_db", "status"]
MAP_HARD_MARGIN = 0.1  # released runs on the map where 0 < margin < this (none above 0.05 seen)
P2_ZOOM_MS = 10.0  # the right-hand column of fig_p2_time: the last 10 ms, cycles visible


def _figure(**kw):
    from matplotlib.figure import Figure

    return Figure(figsize=kw.pop("figsize", (7, 4.5)), layout="constrained", **kw)


def fig_p2_time(t, runs, path):
    """Paper Fig. 4: p2(t) for the four diameters; left the whole run (the envelope), right
    its last 10 ms (the waveform: 5-8 cycles of a 500-800 Hz oscillation)."""
    fig = _figure(figsize=(11, 8))
    axes = fig.subplots(len(runs), 2, sharex="col", width_ratios=[1.4, 1])
    t_ms = t * 1e3
    zoom = t_ms >= t_ms[-1] - P2_ZOOM_MS
    for row, (d, y) in zip(axes, runs.items()):
        p2 = y[:, 3] / 1e6
        row[0].plot(t_ms, p2, lw=0.4)
        row[0].axvspan(t_ms[zoom][0], t_ms[-1], color="0.85", zorder=0)
        row[1].plot(t_ms[zoom], p2[zoom], lw=0.9)
        row[1].set_ylim(p2[zoom].min() - 0.02, p2[zoom].max() + 0.02)
        row[0].set_ylabel("p2 [MPa]")
        row[0].set_title(f"return orifices 4 x {d} mm: whole run", fontsize=9)
        row[1].set_title(f"4 x {d} mm: last {P2_ZOOM_MS:g} ms (grey band)", fontsize=9)
        for ax in row:
            ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [ms]")
    axes[-1, 1].set_xlabel("t [ms]")
    fig.savefig(path, dpi=120)


def fig_oaspl_sweep(df, path):
    """Paper Fig. 6: OASPL proxy against orifice diameter."""
    fig = _figure()
    ax = fig.subplots()
    se = df["self_excited"].astype(bool)
    ax.plot(df["orifice_diameter_mm"], df["oaspl_proxy_db"], "-", color="0.6", lw=1)
    ax.plot(df["orifice_diameter_mm"][~se], df["oaspl_proxy_db"][~se], "o", label="stable")
    ax.plot(df["orifice_diameter_mm"][se], df["oaspl_proxy_db"][se], "s",
            label="self-excited")
    ax.set_xlabel("return orifice diameter [mm]")
    ax.set_ylabel("OASPL proxy [dB(A)]")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=120)


def fig_spectra(t, runs, path, fs_hz=SAMPLE_RATE_HZ):
    """Paper Fig. 7: A-weighted p3 spectra, 1.8 against 2.5 mm, 100-1000 Hz: the power
    spectral density of the fluid pressure p3 (before the proxies' transmission loss), so the
    curve does not depend on the Welch resolution."""
    from matplotlib.ticker import ScalarFormatter

    fig = _figure()
    ax = fig.subplots()
    window = t >= t[-1] / 2
    df_hz = np.nan
    for d in (1.8, 2.5):
        f, pxx = psd(runs[d][window, 4], fs_hz)
        df_hz = f[1] - f[0]
        sel = (f >= 100) & (f <= 1000)
        with np.errstate(divide="ignore"):
            level = 10 * np.log10(pxx[sel] / 20e-6**2) + a_weighting_db(f[sel])
        ax.semilogx(f[sel], level, label=f"4 x {d} mm")
    ax.axvspan(200, 800, color="0.92", zorder=0, label="cockpit band 200-800 Hz")
    ax.set_xticks([100, 200, 300, 500, 800, 1000])
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("A-weighted PSD of p3 [dB re (20 uPa)^2/Hz]")
    ax.set_title(f"fluid pressure p3 in the return chamber; Welch, resolution {df_hz:.1f} Hz",
                 fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    fig.savefig(path, dpi=120)


COCKPIT_BANDS_HZ = (200, 250, 315, 400, 500, 630, 800)


def fig_third_octave(t, runs, path, fs_hz=SAMPLE_RATE_HZ) -> pd.DataFrame:
    """1/3-octave spectra (A-weighted proxy levels, rom.physics.bands) of 1.8 against 2.5 mm
    at 7 L/min, the cockpit bands shaded; returns the levels (band_hz x diameter)."""
    from rom.physics.bands import NOMINAL_HZ, band_levels_db

    window = t >= t[-1] / 2
    table = pd.DataFrame({"band_hz": NOMINAL_HZ})
    for d in (1.8, 2.5):
        f, pxx = psd(runs[d][window, 4], fs_hz)
        table[f"{d} mm"] = band_levels_db(f, pxx, TRANSMISSION_LOSS_DB)
    fig = _figure(figsize=(9, 4.2))
    ax = fig.subplots()
    pos = np.arange(len(NOMINAL_HZ))
    cockpit = np.isin(table["band_hz"], COCKPIT_BANDS_HZ)
    ax.axvspan(pos[cockpit][0] - 0.5, pos[cockpit][-1] + 0.5, color="0.92", zorder=0,
               label="cockpit bands 200-800 Hz")
    for k, d in enumerate((1.8, 2.5)):
        lev = table[f"{d} mm"].to_numpy()
        ax.bar(pos + (k - 0.5) * 0.4, np.where(np.isfinite(lev), lev, np.nan) + 20, 0.4,
               bottom=-20, label=f"4 x {d} mm")
    ax.axhline(BACKGROUND_DB, color="k", ls=":", lw=1, label=f"background {BACKGROUND_DB:g} dB")
    ax.set_xticks(pos, [f"{b:g}" for b in NOMINAL_HZ], rotation=60, fontsize=7)
    ax.set(xlabel="1/3-octave band, nominal centre [Hz]", ylim=(-20, None),
           ylabel="A-weighted band level, proxy [dB(A)]",
           title="p3 1/3-octave spectra at 7 L/min (transmission loss applied, no background)")
    ax.title.set_fontsize(9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    fig.savefig(path, dpi=120)
    return table


def third_octave_lines(toct: pd.DataFrame) -> list[str]:
    from rom.physics.bands import broadband_db

    lev = {d: toct[f"{d} mm"].to_numpy() for d in (1.8, 2.5)}
    band = {d: broadband_db(v, BACKGROUND_DB, COCKPIT_BANDS_HZ) for d, v in lev.items()}
    total = {d: broadband_db(v, BACKGROUND_DB) for d, v in lev.items()}
    return ["", "## 1/3-octave spectra (third_octave.png, third_octave.csv)", "",
            f"- At 7 L/min the cockpit bands 200-800 Hz fall by {band[2.5] - band[1.8]:.1f} dB "
            f"from 2.5 to 1.8 mm ({band[2.5]:.1f} to {band[1.8]:.1f} dB), the OASPL proxy by "
            f"{total[2.5] - total[1.8]:.1f} dB ({total[2.5]:.1f} to {total[1.8]:.1f} dB); the "
            "paper's cockpit result: more than 20 dB(A) less in 200-800 Hz. The power sums of "
            "the bands are the table's band_200_800_db and oaspl_proxy_db."]


def stability_map(path, method: str = "fast", n_grid: int = 81):
    """Three regions over orifice diameter x flow at the nominal design: linearly unstable
    (self-excited), linearly stable but hard-excitable (a run released from the stroke limit
    keeps chattering), and stable; margin contours on top."""
    d = np.linspace(1.0, 3.0, n_grid)
    q = np.linspace(2.0, 12.0, n_grid)
    dd, qq = np.meshgrid(d, q)
    frame = pd.DataFrame({"orifice_diameter_mm": dd.ravel(), "flow_lpm": qq.ravel()})
    p = prepare(frame).params
    lin = linearize(p)
    margin = lin.margin.reshape(dd.shape)
    hard = np.zeros(p.n, dtype=bool)
    near = np.flatnonzero(lin.eq.converged & (lin.margin > 0) & (lin.margin < MAP_HARD_MARGIN))
    if len(near):
        _, _, h = released_free_run(p.take(near), lin.eq.take(near), integrator(method), 0.2,
                                    SAMPLE_RATE_HZ)
        hard[near] = h
    hard = hard.reshape(dd.shape)
    region = np.where(margin <= 0, 2, np.where(hard, 1, 0))
    from matplotlib.colors import ListedColormap

    fig = _figure()
    ax = fig.subplots()
    cmap = ListedColormap(["#9ecae1", "#fdae6b", "#de2d26"])
    ax.pcolormesh(dd, qq, region, cmap=cmap, vmin=-0.5, vmax=2.5, shading="nearest")
    cs = ax.contour(dd, qq, margin, levels=[0.02, 0.05, 0.1], colors="0.3", linewidths=0.7)
    ax.clabel(cs, fmt="m=%.2f", fontsize=7)
    ax.contour(dd, qq, margin, levels=[0.0], colors="k", linewidths=2)
    from matplotlib.patches import Patch

    handles = [Patch(color=c, label=lab) for c, lab in zip(
        cmap.colors, ["stable", "hard-excitable (stable, chatters after a kick)",
                      "self-excited (margin < 0)"])]
    handles.append(ax.plot(1.8, 7.0, "k*", ms=12, label="nominal 1.8 mm, 7 L/min")[0])
    ax.legend(handles=handles, loc="upper right", fontsize=8)
    ax.set_xlabel("return orifice diameter [mm]")
    ax.set_ylabel("flow [L/min]")
    ax.set_title("stability map: margin = 0 (black), margin contours (grey)", fontsize=9)
    fig.savefig(path, dpi=120)
    return d, q, margin, hard


def fig_released_runs(designs: dict[str, Design], path, method: str = "fast"):
    """x(t) from rest (ripple on) and released from the stroke limit (ripple off, the
    hard-excitation test) for each design: coexisting attractors made visible."""
    p = prepare(list(designs.values())).params
    lin = linearize(p)
    run_fn = integrator(method)
    rest = run_fn(p, rest_state(p), 0.0, 0.2, SAMPLE_RATE_HZ)
    released, sustained, hard = released_free_run(p, lin.eq, run_fn, 0.2, SAMPLE_RATE_HZ,
                                                  record_from=0.0)
    fig = _figure(figsize=(8, 2.6 * len(designs)))
    axes = fig.subplots(len(designs), 1, sharex=True, squeeze=False)[:, 0]
    for i, (ax, name) in enumerate(zip(axes, designs)):
        ax.plot(rest.t * 1e3, rest.y[i, :, 0] * 1e3, lw=0.5, label="from rest (ripple on)")
        ax.plot(released.t * 1e3, released.y[i, :, 0] * 1e3, lw=0.5, alpha=0.8,
                label="released from the stroke limit (ripple off)")
        ax.axvspan(140, 150, color="0.85", zorder=0)
        ax.set_ylabel("x [mm]")
        ax.set_title(f"{name}: margin {lin.margin[i]:+.4f}, "
                     f"{'hard-excited' if hard[i] else 'not hard-excited'}: released x_pp "
                     f"{sustained[i] * 1e3:.3f} mm over the grey 10 ms vs "
                     f"{HARD_X_PP_FRACTION:.0%} of the stroke", fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("t [ms]")
    fig.savefig(path, dpi=120)


def summary_text(table: pd.DataFrame, sweep: pd.DataFrame, margin_map,
                 bistable_example: str | None = None) -> str:
    d_grid, q_grid, margin, hard_map = margin_map
    lines = ["# The paper, reproduced", "",
             "Nominal design (docs/model.md; 7 L/min, 1 mm stroke, jet force coefficient 0.5).",
             "", markdown_table(table), ""]
    se = table["self_excited"].astype(bool).to_numpy()
    drop = table["oaspl_proxy_db"].iloc[-1] - table["oaspl_proxy_db"].iloc[0]
    lines += ["## What each model says", "",
              "- **Full nonlinear model** (time simulation): "
              + ", ".join(f"{d} mm {'self-excited' if s else 'stable'}"
                          for d, s in zip(table['orifice_diameter_mm'], se))
              + f"; the OASPL proxy falls by {drop:.1f} dB from 2.5 to 1.8 mm "
                "(paper bench test: over 10 dB).",
              "- **Linearization** (5-state Jacobian at equilibrium): margins "
              + ", ".join(f"{m:+.3f}" for m in table["stability_margin"])
              + ", at " + ", ".join(f"{f:.0f}" for f in table["freq_hz"]) + " Hz.",
              "- **Paper's ROM, Eq. (37)**: damping ratio xi "
              + ", ".join(f"{x:.3f}" for x in table["paper_xi"])
              + ": always positive, so it cannot predict the instability by its damping; its "
                "criterion Aor < A1 sin(alpha) holds for "
              + (", ".join(f"{d} mm" for d, c in zip(table["orifice_diameter_mm"],
                                                   table["paper_criterion_ok"]) if c) or "none")
              + " of the four.", ""]
    lines += ["## Where they disagree", ""]
    crit_vs_full = [f"{d} mm" for d, c, s in zip(table["orifice_diameter_mm"],
                                                 table["paper_criterion_ok"], se) if c == s]
    if crit_vs_full:
        lines.append("- The paper's criterion calls stable a design the full model finds "
                     "self-excited, or the reverse, at: " + ", ".join(crit_vs_full) + ".")
    i_cross = np.flatnonzero(np.diff(np.sign(sweep["stability_margin"])))
    dgrid = sweep["orifice_diameter_mm"].to_numpy()
    boundary = " and ".join(f"{dgrid[i]:.2f}-{dgrid[i + 1]:.2f}" for i in i_cross) or "nowhere"
    a1_sin = np.pi * 5.0**2 / 4 * np.sin(np.radians(30))
    d_crit = np.sqrt(a1_sin / (4 * np.pi / 4))
    lines.append(f"- The linear margin changes sign between {boundary} mm; "
                 f"the paper's criterion puts the boundary at d_or = {d_crit:.2f} mm.")
    ok = sweep["status"].eq("ok")
    disagree = sweep[ok & ((sweep["stability_margin"] < 0)
                           != sweep["self_excited"].astype(bool))]
    if len(disagree):
        lines.append("- Simulation and linearization disagree at "
                     + ", ".join(f"{d:.2f} mm (margin {m:+.3f})" for d, m in
                                 zip(disagree["orifice_diameter_mm"],
                                     disagree["stability_margin"]))
                     + ("; all within |margin| <= 0.02 (slow growth or decay over the run)."
                        if (disagree["stability_margin"].abs() <= 0.02).all() else
                        "; some beyond |margin| 0.02: a subcritical Hopf bifurcation "
                        "(a limit cycle beside a stable equilibrium) is the candidate."))
    else:
        lines.append("- Over the sweep, the simulation's self-excitation verdict matches the "
                     "sign of the linear margin everywhere.")
    stable_flows = q_grid[(margin[:, np.argmin(np.abs(d_grid - 1.8))] > 0)]
    if len(stable_flows):
        lines.append(f"- At 1.8 mm the linear model is stable for flows {stable_flows.min():.1f}"
                     f"-{stable_flows.max():.1f} L/min of 2-12 (see stability_map.png): the "
                     "cure holds at the nominal flow, not across every operating point.")
    lines += ["", "## Coexisting attractors (hard excitation)", ""]
    hard4 = [f"{d} mm" for d, h in zip(table["orifice_diameter_mm"], table["hard_excited"])
             if h is True or h == 1]
    lines.append("- Of the four paper diameters at 7 L/min, bistable (linearly stable, yet "
                 "chattering after release from the stroke limit): "
                 + (", ".join(hard4) if hard4 else "none")
                 + f". 1.8 mm: released x_pp {table['released_x_pp_mm'].iloc[0]:.4f} mm, it "
                 "decays, so the paper's cure stands.")
    hs = sweep[sweep["hard_excited"].eq(True)]
    lines.append(f"- Across the {len(sweep)}-point sweep: "
                 + (", ".join(f"{d:.2f} mm (margin {m:+.4f}, from rest x_pp {x:.2f} mm, worst "
                              f"OASPL {w:.1f} dB vs {o:.1f} dB from rest)"
                              for d, m, x, w, o in zip(hs["orifice_diameter_mm"],
                                                       hs["stability_margin"], hs["x_pp_mm"],
                                                       hs["oaspl_worst_db"],
                                                       hs["oaspl_proxy_db"]))
                    if len(hs) else "no point")
                 + (" is" if len(hs) <= 1 else " are") + " hard-excited"
                 + ("; every other linearly stable point decays after release." if len(hs) else
                    ": every linearly stable point of it decays after release (the bistable "
                    "band at 7 L/min is narrower than the 0.05 mm step; see the map)."))
    n_st = int((margin > 0).sum())
    lines.append(f"- On the stability map ({margin.size} points), {int(hard_map.sum())} of the "
                 f"{n_st} linearly stable points are hard-excitable, all within margin "
                 f"{margin[hard_map].max():.3f} of the boundary." if hard_map.any() else
                 "- On the stability map no linearly stable point is hard-excitable.")
    if bistable_example:
        lines.append(f"- released_runs.png: x(t) from rest and released from the stroke limit "
                     f"for {bistable_example} and for 1.8 mm.")
    lines += ["", "Figures: p2_time.png (Fig. 4), oaspl_vs_diameter.png (Fig. 6), "
              "p3_spectra.png (Fig. 7), stability_map.png (three regions), "
              "released_runs.png.", ""]
    return "\n".join(lines)


def reproduce(out: Path | None = None, method: str = "fast") -> Path:
    """Reproduce the paper's results: the 1.0-3.0 mm orifice sweep, p2(t), the spectra, the
    1/3-octave levels, the stability map and the released runs, as CSV, PNG and summary.md.

    Parameters
    ----------
    out : pathlib.Path, optional
        The output folder (created); default ``$ARTIFACTS_DIR/paper``.
    method : str
        The integrator, ``"fast"`` or ``"reference"``.

    Returns
    -------
    pathlib.Path
        The output folder.

    Raises
    ------
    OutputError
        The folder cannot be created.

    Examples
    --------
    >>> import tempfile
    >>> from studies.paper import reproduce
    >>> with tempfile.TemporaryDirectory() as tmp:  # doctest: +SKIP
    ...     print((reproduce(tmp) / "summary.md").exists())
    True
    """
    out = Path(out) if out else artifacts_dir() / "paper"
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot write the paper's outputs to {out} ({exc.strerror or exc})"
                          "; give --out a folder you can write") from None
    t0 = time.perf_counter()
    sweep_d = np.round(np.linspace(1.0, 3.0, 41), 3)
    log.info("simulating the 1.0-3.0 mm sweep (%d designs, %s)", len(sweep_d), method)
    sweep = evaluate([Design(orifice_diameter_mm=float(d)) for d in sweep_d], method=method)
    sweep.to_csv(out / "oaspl_sweep.csv", index=False)
    table = sweep[sweep["orifice_diameter_mm"].isin(PAPER_DIAMETERS_MM)][TABLE_COLUMNS]
    table = table.reset_index(drop=True)
    table.to_csv(out / "table.csv", index=False)
    log.info("simulating p2(t) for the four diameters")
    p = prepare([Design(orifice_diameter_mm=d) for d in PAPER_DIAMETERS_MM]).params
    run = integrator(method)(p, rest_state(p), 0.0, 0.2, SAMPLE_RATE_HZ)
    runs = dict(zip(PAPER_DIAMETERS_MM, run.y))
    fig_p2_time(run.t, runs, out / "p2_time.png")
    fig_oaspl_sweep(sweep, out / "oaspl_vs_diameter.png")
    fig_spectra(run.t, runs, out / "p3_spectra.png")
    toct = fig_third_octave(run.t, runs, out / "third_octave.png")
    toct.to_csv(out / "third_octave.csv", index=False)
    log.info("stability map with hard-excitation region")
    margin_map = stability_map(out / "stability_map.png", method)
    example = _bistable_example(sweep, margin_map)
    designs = {"1.8 mm, 7 L/min": Design()}
    if example is not None:
        d_ex, q_ex = example
        designs = {f"{d_ex:.3f} mm, {q_ex:.2f} L/min (bistable)":
                   Design(orifice_diameter_mm=d_ex, flow_lpm=q_ex), **designs}
    fig_released_runs(designs, out / "released_runs.png", method)
    name = next(iter(designs)) if example is not None else None
    (out / "summary.md").write_text(summary_text(table, sweep, margin_map, name)
                                    + "\n".join(third_octave_lines(toct)) + "\n")
    log.info("wrote %s in %.0f s", out, time.perf_counter() - t0)
    return out


def _bistable_example(sweep: pd.DataFrame, margin_map) -> tuple[float, float] | None:
    """(diameter, flow) of a hard-excited design: from the sweep at 7 L/min, preferring one
    that stays quiet from rest, else the map's hard-excitable point nearest 7 L/min."""
    hs = sweep[sweep["hard_excited"].eq(True)]
    if len(hs):
        quiet = hs[hs["x_pp_mm"] < HARD_X_PP_FRACTION * hs["max_stroke_mm"]]
        return float((quiet if len(quiet) else hs)["orifice_diameter_mm"].iloc[0]), 7.0
    d_grid, q_grid, _, hard = margin_map
    iq, idd = np.nonzero(hard)
    if not len(iq):
        return None
    k = np.argmin(np.abs(q_grid[iq] - 7.0) + 1e-3 * np.abs(d_grid[idd] - 1.8))
    return float(d_grid[idd[k]]), float(q_grid[iq[k]])


def main(argv=None) -> int:
    """``python -m studies.paper [--out DIR] [--method fast|reference]``: `reproduce`, then
    print the summary.

    Parameters
    ----------
    argv : list of str, optional
        The arguments; default ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit status, 0.

    Raises
    ------
    OutputError
        The output folder cannot be created.

    Examples
    --------
    >>> from studies.paper import main
    >>> main(["--out", "/tmp/paper"])  # doctest: +SKIP
    0
    """
    ap = argparse.ArgumentParser(prog="python -m studies.paper", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--method", choices=["fast", "reference"], default="fast")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    out = reproduce(args.out, args.method)
    print((out / "summary.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


__all__ = ["PAPER_DIAMETERS_MM", "TABLE_COLUMNS", "reproduce", "main"]  # the figures: inside
