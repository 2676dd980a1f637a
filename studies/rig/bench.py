"""The rig as a user runs it (`poppet rig ...`, Workbench.rig_*): a procedure on designs in
the rig's units (servo commands in mA through the [rig] map, or flows), its outputs under
$ARTIFACTS_DIR/rig/<name>/ (the time series decimated to Parquet, the derived figures as CSV
and JSON and in the measurement format of docs/measurements.md, the plots, report.md), and
measured points drawn over the simulated curves (`measured=`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from rom.artifacts import write_json_atomic
from rom.console import markdown_table
from rom.design import Design
from studies.common import as_design, output_folder, timestamped
from studies.rig import plots
from studies.rig.procedures import hopf_flows, ramp, staircase, step


@dataclass
class RigResult:
    """A rig run: its derived figures, and where its report is.

    Attributes
    ----------
    kind : str
        The procedure: ``"staircase"``, ``"ramp"``, ``"step"`` or ``"paper"``.
    figures : pandas.DataFrame
        The derived figures: a row per step (staircase), leg (ramp) or design (step).
    folder : Path or None
        The report's folder under ``$ARTIFACTS_DIR/rig/`` (report.md, the decimated time
        series, the figures in the measurement format, the plots); None when not written.
    extra : dict
        The run itself (its traces) and the measured points drawn over it.
    """

    kind: str
    figures: pd.DataFrame
    folder: Path | None = None
    extra: dict = field(default_factory=dict)

    def __repr__(self) -> str:
        where = f"; report {self.folder / 'report.md'}" if self.folder else ""
        return f"RigResult({self.kind}: {len(self.figures)} rows{where})"


def _designs(designs) -> tuple[list[Design], list[str]]:
    """The designs and their labels (a file's name, the changes, or the label of a
    (label, Design) pair)."""
    pair = (isinstance(designs, tuple) and len(designs) == 2 and isinstance(designs[0], str)
            and isinstance(designs[1], Design))
    items = list(designs) if isinstance(designs, (list, tuple)) and not pair else [designs]
    named = {i: v[0] for i, v in enumerate(items) if isinstance(v, tuple)}
    items = [v[1] if isinstance(v, tuple) else v for v in items]
    ds = [as_design(d, f"rig design {i}") for i, d in enumerate(items)]
    labels = []
    for i, (v, d) in enumerate(zip(items, ds)):
        if i in named:
            labels.append(named[i])
            continue
        changes = d.changes()
        labels.append(Path(v).stem if isinstance(v, (str, Path)) and str(v) != "nominal" else
                      ", ".join(f"{k}={x:g}" for k, x in list(changes.items())[:2]
                                if isinstance(x, float)) or "nominal")
    return ds, labels


def _folder(kind: str, name: str | None, write: bool) -> Path | None:
    return output_folder("rig", name or timestamped(kind), "rig run name") if write else None


def as_measurements(steps: pd.DataFrame, designs: list[Design],
                    labels: list[str] | None = None) -> pd.DataFrame:
    """A staircase's steps in the measurement-file format (docs/measurements.md): the
    design fields that differ from nominal (not the model's coefficients: a bench does not
    know them, and a file that gives them cannot calibrate them; coefficients() keeps them
    apart), the operating point, the figures a rig measures (spl_db: the OASPL proxy, no
    microphone offset), the design's label as the note. Steps at zero flow (a closed valve,
    0 mA) are not operating points and are left out.

    Parameters
    ----------
    steps : pandas.DataFrame
        The staircase's steps (`Staircase.steps`).
    designs : list of Design
        The rig's valves, indexed by the steps' design column.
    labels : list of str, optional
        A label per design, written as the note; default no note.

    Returns
    -------
    pandas.DataFrame
        A row per step at a positive flow: point_id, note, the changed design fields,
        flow_lpm, fluid_temp_c, p_in_mpa, tone_freq_hz (NaN when not self-excited),
        self_excited (0/1), spl_db and the toct_* bands (NaN at the floor).

    Examples
    --------
    >>> import pandas as pd
    >>> from rom import Design
    >>> from rom.physics.bands import BAND_COLUMNS
    >>> from studies.rig.bench import as_measurements
    >>> steps = pd.DataFrame({"design": 0, "step": [0, 1], "flow_lpm": [0.0, 7.0],
    ...                       "p_in_mpa": [0.0, 1.2], "tone_freq_hz": [float("nan"), 310.0],
    ...                       "self_excited": [False, True], "oaspl_proxy_db": [40.0, 70.0],
    ...                       **{c: 50.0 for c in BAND_COLUMNS}})
    >>> m = as_measurements(steps, [Design(seat_diameter_mm=5.5)], ["big seat"])
    >>> m[["point_id", "note", "seat_diameter_mm", "flow_lpm", "self_excited"]].values.tolist()
    [['d0-step1', 'big seat', 5.5, 7.0, 1]]
    """
    from rom.design import ROLE_OF
    from rom.physics.bands import BAND_COLUMNS

    rows = []
    for _, s in steps[steps["flow_lpm"] > 0].iterrows():
        i = int(s["design"])
        d = designs[i]
        rows.append({"point_id": f"d{i}-step{int(s['step'])}",
                     "note": labels[i] if labels else "",
                     **{k: v for k, v in d.changes().items()
                        if k not in ("flow_lpm",) and ROLE_OF.get(k) != "coefficient"},
                     "flow_lpm": s["flow_lpm"], "fluid_temp_c": d.fluid_temp_c,
                     "p_in_mpa": s["p_in_mpa"],
                     "tone_freq_hz": s["tone_freq_hz"] if s["self_excited"] else np.nan,
                     "self_excited": int(bool(s["self_excited"])), "spl_db": s["oaspl_proxy_db"],
                     **{c: _band_level(s[c]) for c in BAND_COLUMNS}})
    return pd.DataFrame(rows)


def coefficients(designs: list[Design], labels: list[str]) -> str:
    """The model coefficients the rig's valves had where they differ from nominal (what a
    calibration of measurements.csv should find), as TOML: a table per design label; ''
    when every valve has the nominal ones.

    Parameters
    ----------
    designs : list of Design
        The rig's valves.
    labels : list of str
        A label per design: the TOML tables' names.

    Returns
    -------
    str
        The TOML text (with a comment header), or ``""``.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.rig.bench import coefficients
    >>> coefficients([Design()], ["nominal"])
    ''
    >>> print(coefficients([Design(discharge_coeff=0.65)], ["tuned"]))
    # The rig's model coefficients ...
    ["tuned"]
    discharge_coeff = 0.65
    <BLANKLINE>
    """
    import json

    from rom.design import ROLE_OF

    out = []
    for d, label in zip(designs, labels):
        c = {k: v for k, v in d.changes().items() if ROLE_OF.get(k) == "coefficient"}
        if c:
            out += [f"[{json.dumps(label)}]", *(f"{k} = {v!r}" for k, v in c.items()), ""]
    if not out:
        return ""
    return ("# The rig's model coefficients (not in measurements.csv: a bench does not know "
            "them;\n# `poppet calibrate measurements.csv` estimates them)\n" + "\n".join(out))


def _report(folder, title: str, lines: list[str]) -> None:
    if folder is not None:
        (folder / "report.md").write_text("\n".join([f"# {title}", "", *lines]) + "\n")


def rig_staircase(designs, flows_lpm=None, rc=None, dwell_s: float | None = None,
                  ripple: bool = True, measured=None, name: str | None = None,
                  write: bool = True, progress: bool | None = None) -> RigResult:
    """The steady-flow test: each flow held in turn, one continuous run per design.

    Parameters
    ----------
    designs : Design, dict, path, (label, Design) or a list of those
        The valves on the rig (``"nominal"`` for the nominal one).
    flows_lpm : sequence of float, optional
        The flows; default the [rig] staircase commands through its command -> flow map.
    rc : RigConfig, optional
        The [rig] section; default the config's.
    dwell_s : float, optional
        Seconds at each flow; default [rig] dwell_s.
    ripple : bool
        The pump's flow ripple on.
    measured : path or Measurements, optional
        Measured points to draw over the simulated curves.
    name : str, optional
        The report's folder under ``$ARTIFACTS_DIR/rig/``.
    write : bool
        Write the report, the time series and the measurement file.
    progress : bool, optional
        A progress bar; default when the output is a terminal.

    Returns
    -------
    RigResult
        A row per (design, step): flow, p_in, OASPL proxy, cockpit band, x peak-to-peak,
        self-excited, tone frequency, over each step's settled second half.

    Raises
    ------
    InvalidDesignError
        A design value outside its valid range.
    InvalidOptionError
        A bad flow, dwell or rig setting.

    Examples
    --------
    >>> from studies.rig.bench import rig_staircase
    >>> r = rig_staircase("nominal", flows_lpm=[4.0, 7.0], dwell_s=0.2, write=False)
    >>> list(r.figures["flow_lpm"])
    [4.0, 7.0]
    """
    from studies.measurements import read_measurements, write_measurements

    rc = rc or _rig_config()
    ds, labels = _designs(designs)
    flows = rc.flow_lpm(rc.staircase_ma) if flows_lpm is None else np.asarray(flows_lpm, float)
    dwell_s = rc.dwell_s if dwell_s is None else dwell_s
    r = staircase(ds, flows, dwell_s, ripple=ripple, method=rc.method, progress=progress)
    m = read_measurements(measured, base=ds[0]) if measured is not None else None
    folder = _folder("staircase", name, write)
    if folder is not None:
        _by_label(r.steps, labels).to_csv(folder / "steps.csv", index=False)
        write_measurements(as_measurements(r.steps, ds, labels), folder / "measurements.csv")
        truth = coefficients(ds, labels)
        if truth:
            (folder / "coefficients.toml").write_text(truth)
        r.run.traces.to_parquet(folder / "traces.parquet", index=False)
        plots.staircase(r.steps, labels, folder / "plots" / "pq_staircase.png", m)
        show = r.steps[["design", "flow_lpm", "p_in_mpa", "oaspl_proxy_db", "band_200_800_db",
                        "x_pp_mm", "self_excited", "tone_freq_hz"]]
        _report(folder, f"Rig: staircase of {', '.join(labels)}", [
            f"{len(flows)} steps of {r.steps['flow_lpm'].nunique()} flows, {dwell_s:g} s "
            f"each, ripple {'on' if ripple else 'off'}, one continuous run per design; "
            "figures over each step's settled second half.", "",
            "![p-Q](plots/pq_staircase.png)", "", markdown_table(show), "",
            "Files: steps.csv, measurements.csv (the measurement format: it calibrates as "
            "written), coefficients.toml (the valves' model coefficients where not nominal), "
            "traces.parquet."])
    return RigResult("staircase", r.steps, folder, {"run": r.run, "measured": m})


def rig_ramp(designs, flow_a_lpm: float | None = None, flow_b_lpm: float | None = None,
             rate_lpm_per_s: float | None = None, rc=None, ripple: bool = True,
             name: str | None = None, write: bool = True,
             progress: bool | None = None, continuation: bool = True) -> RigResult:
    """The dynamic-flow test: A -> B -> A at a rate; the onset and quench flows per leg.

    The hysteresis between them is set against the exact Hopf flow and, with `continuation`,
    the Hopf's criticality and the fold of cycles (`rom.dynamics`): what the onset and quench
    tend to as the rate falls.

    Parameters
    ----------
    designs : Design, dict, path, (label, Design) or a list of those
        The valves on the rig.
    flow_a_lpm, flow_b_lpm : float, optional
        The ends of the round trip; default the [rig] ramp commands.
    rate_lpm_per_s : float, optional
        The ramp rate; default [rig]'s first rate.
    rc : RigConfig, optional
        The [rig] section; default the config's.
    ripple : bool
        The pump's flow ripple on.
    name : str, optional
        The report's folder under ``$ARTIFACTS_DIR/rig/``.
    write : bool
        Write the report and the time series.
    progress : bool, optional
        A progress bar; default when the output is a terminal.
    continuation : bool
        Compute the criticality and the fold by continuation (seconds to a minute per
        design).

    Returns
    -------
    RigResult
        A row per design: its onset and quench flows, the width between them, the exact
        Hopf flows and, with `continuation`, the fold of cycles.

    Raises
    ------
    InvalidDesignError
        A design value outside its valid range.
    InvalidOptionError
        A bad flow, rate or rig setting.

    Examples
    --------
    >>> from studies.rig.bench import rig_ramp
    >>> rig_ramp("nominal", 2.0, 12.0, rate_lpm_per_s=20.0).figures  # doctest: +SKIP
    """
    rc = rc or _rig_config()
    ds, labels = _designs(designs)
    a = rc.flow_lpm(rc.ramp_ma[1]).item() if flow_a_lpm is None else flow_a_lpm
    b = rc.flow_lpm(0.0).item() if flow_b_lpm is None else flow_b_lpm
    rate = (rate_lpm_per_s if rate_lpm_per_s is not None else
            rc.ramp_rates_ma_per_s[0] * _lpm_per_ma(rc))
    r = ramp(ds, a, b, rate, ripple=ripple, method=rc.method, progress=progress,
             window_s=rc.window_s, hop_s=rc.hop_s)
    lo, hi = sorted((a, b))
    figures = r.figures.assign(label=labels, hopf_lpm=[
        ", ".join(f"{h:.2f}" for h in hopf_flows(d, max(lo, 0.25), hi)) for d in ds])
    if continuation:
        from rom.dynamics import bifurcation

        dyn = [bifurcation(d, max(lo, 0.25), hi, steps=30) for d in ds]
        figures["criticality"] = [", ".join(h.criticality for h in b.hopf) for b in dyn]
        figures["fold_lpm"] = [np.nan if (q := b.fold_lpm()) is None else q for b in dyn]
    folder = _folder("ramp", name, write)
    if folder is not None:
        _by_label(figures.drop(columns="label"), labels).to_csv(folder / "figures.csv",
                                                                 index=False)
        _by_label(r.events, labels).to_csv(folder / "events.csv", index=False)
        r.run.windows.to_parquet(folder / "windows.parquet", index=False)
        r.run.traces.to_parquet(folder / "traces.parquet", index=False)
        write_json_atomic(folder / "figures.json", figures.to_dict("records"))
        lines = [f"{a:g} -> {b:g} -> {a:g} L/min at {rate:g} L/min per s, ripple "
                 f"{'on' if ripple else 'off'}; windows of {rc.window_s:g} s every "
                 f"{rc.hop_s:g} s. Self-excited: spool motion away from the ripple lines "
                 "over 1 % of the stroke rms, or a swing over 40 % of it (studies.rig."
                 "signals).", "", markdown_table(figures), ""]
        if continuation:
            lines += ["`criticality` and `fold_lpm` are computed, not waited for "
                      "(rom.dynamics, ripple off): at a subcritical Hopf the slow ramps' onset "
                      "tends to the Hopf flow and their quench to the fold of cycles; at a "
                      "supercritical one without a fold there is no hysteresis.", ""]
        for i, label in enumerate(labels):
            plots.hysteresis(r, i, folder / "plots" / f"hysteresis-{i}.png")
            plots.spectrogram(r.run, i, folder / "plots" / f"spectrogram-{i}.png",
                              f"{label}: p3 spectrogram, flow in cyan")
            lines += [f"## {label}", "", f"![loop](plots/hysteresis-{i}.png)",
                      f"![spectrogram](plots/spectrogram-{i}.png)", ""]
        _report(folder, f"Rig: ramp of {', '.join(labels)}", lines)
    return RigResult("ramp", figures, folder, {"ramp": r})


def rig_step(designs, flow_a_lpm: float | None = None, flow_b_lpm: float | None = None,
             rc=None, rise_ms: float | None = None, duration_ms: float | None = None,
             ripple: bool = False, name: str | None = None, write: bool = True) -> RigResult:
    """The step test: flow A -> B within the rise time, ripple off.

    Parameters
    ----------
    designs : Design, dict, path, (label, Design) or a list of those
        The valves on the rig.
    flow_a_lpm, flow_b_lpm : float, optional
        The flows before and after; default the [rig] step commands.
    rc : RigConfig, optional
        The [rig] section; default the config's.
    rise_ms, duration_ms : float, optional
        The command's rise time and the run after it; default [rig]'s.
    ripple : bool
        The pump's flow ripple on.
    name : str, optional
        The report's folder under ``$ARTIFACTS_DIR/rig/``.
    write : bool
        Write the report and the time series.

    Returns
    -------
    RigResult
        A row per design: overshoot, rise and settling time (the spec's opening-transient
        figures, `rom.transient`).

    Raises
    ------
    InvalidDesignError
        A design value outside its valid range.
    InvalidOptionError
        A bad flow, time or rig setting.

    Examples
    --------
    >>> from studies.rig.bench import rig_step
    >>> rig_step(["nominal", {"seat_diameter_mm": 5.5}]).figures  # doctest: +SKIP
    """
    rc = rc or _rig_config()
    ds, labels = _designs(designs)
    a = rc.flow_lpm(rc.step_ma[0]).item() if flow_a_lpm is None else flow_a_lpm
    b = rc.flow_lpm(rc.step_ma[1]).item() if flow_b_lpm is None else flow_b_lpm
    rise = rc.step_rise_ms if rise_ms is None else rise_ms
    r = step(ds, a, b, rise,
             rc.step_duration_ms if duration_ms is None else duration_ms, ripple, rc.method)
    figures = r.figures.assign(label=labels)
    folder = _folder("step", name, write)
    if folder is not None:
        cols = ["label", "flow_from_lpm", "flow_to_lpm", "overshoot_pct", "rise_ms",
                "settling_ms", "settled", "p1_peak_mpa", "p1_from_mpa", "p1_to_mpa", "status"]
        figures[cols].to_csv(folder / "figures.csv", index=False)
        pd.concat([r.trace(i).assign(design=i) for i in range(len(ds))]).to_parquet(
            folder / "traces.parquet", index=False)
        plots.step(r, labels, folder / "plots" / "step.png")
        _report(folder, f"Rig: step of {', '.join(labels)}", [
            f"{a:g} -> {b:g} L/min in {rise:g} ms, ripple "
            f"{'on' if ripple else 'off'}; the 2 % band is taken on p1_eq(B) - p1_eq(A).", "",
            markdown_table(figures[cols]), "", "![step](plots/step.png)"])
    return RigResult("step", figures, folder, {"step": r})


def _by_label(frame: pd.DataFrame, labels: list[str]) -> pd.DataFrame:
    """A table for a file: its `design` column (0, 1, ...) as the designs' labels, and the
    1/3-octave bands at the floor (no power in the band) empty, not a level."""
    from rom.physics.bands import BAND_COLUMNS

    out = frame.copy()
    if "design" in out.columns:
        out["design"] = [labels[int(i)] for i in out["design"]]
    for c in BAND_COLUMNS:
        if c in out.columns:
            out[c] = out[c].map(_band_level)
    return out


def _band_level(level_db: float) -> float:
    """A 1/3-octave band level as measured: NaN (an empty cell) at the floor, where the band
    held no power and the level is not a measurement."""
    from rom.physics.bands import BAND_FLOOR_DB

    return level_db if level_db > BAND_FLOOR_DB + 1e-9 else np.nan


def _lpm_per_ma(rc) -> float:
    """The map's flow per mA at its top (L/min per mA): converts ramp rates."""
    return float((rc.command_flow_lpm[-1] - rc.command_flow_lpm[0])
                 / (rc.command_ma[-1] - rc.command_ma[0]))


def _rig_config():
    from rom.config import load_config

    return load_config().rig


def rig_paper(rc=None, name: str | None = None, write: bool = True,
              progress: bool | None = None) -> RigResult:
    """The paper's bench for its four pistons: the staircase, the ramps at each rate, the step.

    The pistons are [rig] orifices_mm at [rig] fluid_temp_c; one report holds the three
    procedures.

    Parameters
    ----------
    rc : RigConfig, optional
        The [rig] section; default the config's.
    name : str, optional
        The report's folder under ``$ARTIFACTS_DIR/rig/``.
    write : bool
        Write the report.
    progress : bool, optional
        A progress bar; default when the output is a terminal.

    Returns
    -------
    RigResult
        The staircase's figures, with the ramps' and the step's in ``extra``.

    Examples
    --------
    >>> from studies.rig.bench import rig_paper
    >>> rig_paper().figures  # doctest: +SKIP
    """
    rc = rc or _rig_config()
    ds = [Design(orifice_diameter_mm=d, fluid_temp_c=rc.fluid_temp_c) for d in rc.orifices_mm]
    folder = _folder("paper", name, write)
    sub = (lambda k: f"{folder.name}-{k}") if folder is not None else (lambda k: None)
    st = rig_staircase(ds, rc=rc, name=sub("staircase"), write=write, progress=progress)
    ramps = [rig_ramp(ds, rate_lpm_per_s=r * _lpm_per_ma(rc), rc=rc, name=sub(f"ramp-{r:g}"),
                      write=write, progress=progress, continuation=False)
             for r in rc.ramp_rates_ma_per_s]
    sp = rig_step(ds, rc=rc, name=sub("step"), write=write)
    fig = pd.concat([f.figures.assign(rate_ma_per_s=r) for f, r in
                     zip(ramps, rc.ramp_rates_ma_per_s)], ignore_index=True)
    if folder is not None:
        fig.to_csv(folder / "ramps.csv", index=False)
        rel = [f"../{r.folder.name}/report.md" for r in (st, *ramps, sp)]
        quiet = st.figures.groupby("design")["oaspl_proxy_db"].max()
        _report(folder, "Rig: the paper's bench, four pistons", [
            f"Orifices {list(rc.orifices_mm)} mm at {rc.fluid_temp_c:g} degC; commands "
            f"through the map {list(rc.command_ma)} mA -> {list(rc.command_flow_lpm)} L/min.",
            "", "| procedure | report |", "|---|---|",
            *[f"| {k} | [{p}]({p}) |" for k, p in zip(
                ["staircase", *[f"ramp {r:g} mA/s" for r in rc.ramp_rates_ma_per_s], "step"],
                rel)], "",
            "Loudest staircase step per piston (OASPL proxy): " + ", ".join(
                f"{rc.orifices_mm[int(d)]:g} mm {v:.1f} dB" for d, v in quiet.items()) + ".",
            "", "## Ramps", "", markdown_table(fig), "",
            "## Step", "", markdown_table(sp.figures[["label", "overshoot_pct", "rise_ms",
                                                      "settling_ms", "settled"]])])
    return RigResult("paper", fig, folder, {"staircase": st, "ramps": ramps, "step": sp})


__all__ = ["RigResult", "as_measurements", "coefficients", "rig_staircase", "rig_ramp", "rig_step",
           "rig_paper"]
