"""The datasheet view of designs against the spec: the pressure-flow characteristic (p_in over
flow, a curve per temperature, the regulation band shaded, the stroke-limit points marked), the
opening transient (p1 and x over the first 100 ms), and the table of cracking pressure,
pressure override and stroke reserve."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from rom.batch import prepare
from rom.design import Design
from rom.physics.equilibrium import solve_equilibrium
from rom.transient import opening_transient
from studies.common import design_rows, points_columns
from studies.spec.limits import SpecLimits

PQ_FLOWS_LPM = np.linspace(0.25, 12.0, 48)
TABLE = [("cracking_pressure_mpa", "cracking pressure [MPa]"),
         ("p_in_min_mpa", "p_in min over the envelope [MPa]"),
         ("p_in_max_mpa", "p_in max over the envelope [MPa]"),
         ("override_mpa", "pressure override [MPa]"),
         ("stroke_reserve_rated", "stroke reserve at rated flow"),
         ("overshoot_pct", "opening overshoot [%]"), ("settling_ms", "opening settling [ms]"),
         ("in_spec", "in spec")]


def pq_curves(designs: dict[str, Design], temps, flows=PQ_FLOWS_LPM) -> pd.DataFrame:
    """The steady p_in [MPa] and whether the spool is on its stop, over flow, per design and
    temperature (the exact equilibrium).

    Parameters
    ----------
    designs : dict of str to Design
        The designs by label.
    temps : iterable of float
        Fluid temperatures, degC.
    flows : array_like of float
        Flow rates, L/min; default `PQ_FLOWS_LPM`.

    Returns
    -------
    pandas.DataFrame
        Columns ``design`` (label), ``flow_lpm``, ``fluid_temp_c``, ``p_in_mpa`` (NaN where
        the equilibrium did not converge) and ``on_stop``.

    Raises
    ------
    InvalidDesignError
        A design value, a flow or a temperature outside its valid range.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.spec.datasheet import pq_curves
    >>> c = pq_curves({"nominal": Design()}, temps=[40.0], flows=[2.0, 7.0])
    >>> len(c), bool(c["p_in_mpa"].is_monotonic_increasing)
    (2, True)
    """
    pts = pd.DataFrame([(q, t) for t in temps for q in flows],
                       columns=["flow_lpm", "fluid_temp_c"])
    cols, index = points_columns(list(designs.values()), pts)  # validated once
    eq = solve_equilibrium(prepare(cols, strict=True).params)  # a bad point names itself
    labels = list(designs)
    return pd.DataFrame({"design": [labels[i] for i in index],
                         "flow_lpm": cols["flow_lpm"], "fluid_temp_c": cols["fluid_temp_c"],
                         "p_in_mpa": np.where(eq.converged, eq.p1 / 1e6, np.nan),
                         "on_stop": eq.on_stop})


def plot_pq(curves: pd.DataFrame, limits: SpecLimits, env_flows, path) -> None:
    """A panel per design: p_in over flow, a curve per temperature, the regulation band over
    the envelope's flows shaded; crosses where the spool sits on its stroke limit.

    Parameters
    ----------
    curves : pandas.DataFrame
        A `pq_curves` result.
    limits : SpecLimits
        The spec's limits (the band and the reference's cracking pressure).
    env_flows : sequence of float
        The envelope's flows, L/min (the band's extent).
    path : str or path
        The image file to write (PNG).
    """
    labels = list(dict.fromkeys(curves["design"]))
    fig = Figure(figsize=(4.0 * len(labels), 3.8), layout="constrained")
    axes = fig.subplots(1, len(labels), sharey=True, squeeze=False)[0]
    top = min(max(float(np.nanmax(curves["p_in_mpa"])), limits.p_in_hi_mpa * 1.3),
              4 * limits.p_in_hi_mpa)
    for ax, label in zip(axes, labels):
        ax.fill_between([min(env_flows), max(env_flows)], limits.p_in_lo_mpa,
                        limits.p_in_hi_mpa, color="C2", alpha=0.15, label="regulation band")
        ax.axhline(limits.crack_ref_mpa, color="0.5", ls=":", lw=0.8,
                   label=f"reference cracking {limits.crack_ref_mpa:.2f} MPa")
        sub = curves[curves["design"] == label]
        for j, (t, g) in enumerate(sub.groupby("fluid_temp_c")):
            ax.plot(g["flow_lpm"], g["p_in_mpa"], color=f"C{j}", label=f"{t:g} degC")
            stop = g["on_stop"].to_numpy(bool)
            ax.plot(g["flow_lpm"][stop], g["p_in_mpa"][stop], "x", color=f"C{j}", ms=4)
        ax.set(title=label, xlabel="flow [L/min]", ylim=(0, top))
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("steady inlet pressure p_in [MPa]")
    axes[-1].plot([], [], "kx", ms=4, label="on the stroke limit")
    axes[-1].legend(fontsize=7)
    fig.suptitle("pressure-flow characteristic (exact equilibrium)", fontsize=10)
    fig.savefig(path, dpi=110)


def transient_traces(designs: dict[str, Design], limits: SpecLimits) -> dict:
    """The opening transient of each design at rated flow and temperature: its trace.

    Parameters
    ----------
    designs : dict of str to Design
        The designs by label.
    limits : SpecLimits
        The spec's limits (the rated flow and temperature).

    Returns
    -------
    dict
        ``{label: (trace, figures)}``: the trace (a frame with ``t_ms``, ``p1_mpa``,
        ``x_mm``, ...) and the transient's figures (a Series).

    Examples
    --------
    >>> from rom import Design
    >>> from studies.spec.config import SpecConfig
    >>> from studies.spec.datasheet import transient_traces
    >>> from studies.spec.limits import resolve
    >>> limits = resolve(SpecConfig(transient=False), Design())
    >>> trace, figures = transient_traces({"nominal": Design()}, limits)["nominal"]
    >>> {"t_ms", "p1_mpa", "x_mm"} <= set(trace.columns), figures["status"]
    (True, 'ok')
    """
    frame = design_rows(list(designs.values())).assign(flow_lpm=limits.rated_flow_lpm,
                                                       fluid_temp_c=limits.rated_temp_c)
    run = opening_transient(frame)
    return {label: (run.trace(i), run.figures.iloc[i]) for i, label in enumerate(designs)}


def plot_transient(traces: dict, limits: SpecLimits, path) -> None:
    """p1 (top) and x (bottom) of the opening transient, a line per design, each design's 2 %
    settling band around its own p1_eq.

    Parameters
    ----------
    traces : dict
        A `transient_traces` result.
    limits : SpecLimits
        The spec's limits (named in the title).
    path : str or path
        The image file to write (PNG).
    """
    fig = Figure(figsize=(8, 5.5), layout="constrained")
    a, b = fig.subplots(2, 1, sharex=True)
    for j, (label, (tr, f)) in enumerate(traces.items()):
        eq = f["p1_to_mpa"]
        settle = (f"settles {f['settling_ms']:.1f} ms" if f["settled"] else "does not settle")
        a.plot(tr["t_ms"], tr["p1_mpa"], color=f"C{j}", lw=0.9,
               label=f"{label}: overshoot {f['overshoot_pct']:.0f} %, {settle}")
        band = 0.02 * (eq - f["p1_from_mpa"])
        a.axhspan(eq - band, eq + band, color=f"C{j}", alpha=0.12)
        b.plot(tr["t_ms"], tr["x_mm"], color=f"C{j}", lw=0.9)
    a.set(ylabel="p1 [MPa]", title=f"opening transient: 0 -> {limits.rated_flow_lpm:g} L/min "
          f"in 1 ms at {limits.rated_temp_c:g} degC, ripple off (limits: overshoot <= "
          f"{limits.overshoot_max_pct:.0f} %, settling <= {limits.settling_max_ms:.0f} ms)")
    a.title.set_fontsize(8)
    a.legend(fontsize=7)
    b.set(xlabel="time [ms]", ylabel="spool opening x [mm]")
    for ax in (a, b):
        ax.grid(alpha=0.3)
    fig.savefig(path, dpi=110)


def datasheet_table(figures: dict[str, dict]) -> pd.DataFrame:
    """The datasheet figures of each design (columns) as rows.

    Parameters
    ----------
    figures : dict of str to dict
        Each design's verdict figures by label (`studies.spec.verdict.verdicts`).

    Returns
    -------
    pandas.DataFrame
        A row per figure of `TABLE` (by its name), a column per design; None where a
        design's figures lack one.

    Examples
    --------
    >>> from studies.spec.datasheet import datasheet_table
    >>> t = datasheet_table({"a": {"cracking_pressure_mpa": 1.72, "in_spec": True}})
    >>> t.loc["cracking pressure [MPa]", "a"], t.shape
    (1.72, (8, 1))
    """
    return pd.DataFrame({label: {name: f.get(key) for key, name in TABLE}
                         for label, f in figures.items()})


def draw(designs: dict[str, Design], figures: dict[str, dict], limits: SpecLimits, env,
         folder) -> list[str]:
    """The datasheet plots of `designs` into folder/plots/; the report lines that show them.

    Parameters
    ----------
    designs : dict of str to Design
        The designs by label.
    figures : dict of str to dict
        Their verdict figures by label (the table).
    limits : SpecLimits
        The spec's limits; the transient plot is drawn where ``limits.spec.transient``.
    env : Envelope
        The envelope (its temperatures and flows).
    folder : pathlib.Path
        The report's folder; ``plots/`` is created in it.

    Returns
    -------
    list of str
        Markdown lines: the heading, the images and the figures' table.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rom import Design
    >>> from studies.common import Envelope
    >>> from studies.spec.config import SpecConfig
    >>> from studies.spec.datasheet import draw
    >>> from studies.spec.limits import resolve
    >>> env = Envelope(flow_lpm=(2.0, 12.0), fluid_temp_c=(40.0,))
    >>> limits = resolve(SpecConfig(transient=False), Design(), env)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     lines = draw({"nominal": Design()}, {"nominal": {}}, limits, env, Path(tmp))
    >>> lines[:3]
    ['## Datasheet', '', '![p-Q characteristic](plots/pq_characteristic.png)']
    """
    plots = folder / "plots"
    plots.mkdir(parents=True, exist_ok=True)
    temps = sorted(set(env.fluid_temp_c))
    plot_pq(pq_curves(designs, temps), limits, env.flow_lpm, plots / "pq_characteristic.png")
    lines = ["## Datasheet", "", "![p-Q characteristic](plots/pq_characteristic.png)", ""]
    if limits.spec.transient:
        plot_transient(transient_traces(designs, limits), limits,
                       plots / "opening_transient.png")
        lines += ["![opening transient](plots/opening_transient.png)", ""]
    from rom.console import markdown_table

    table = datasheet_table(figures).reset_index().rename(columns={"index": "figure"})
    lines += [markdown_table(table), ""]
    return lines


__all__ = ["PQ_FLOWS_LPM", "TABLE", "pq_curves", "plot_pq", "transient_traces", "plot_transient",
           "datasheet_table", "draw"]
