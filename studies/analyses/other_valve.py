"""`poppet check | map | tolerance` for a valve type other than the poppet (rom.valves): what
each asks of the type (its check, its exact linearization, its runs, its tolerances), with
the type's own envelope and spec. The poppet's analyses are the rest of this package."""

from __future__ import annotations

import numpy as np
import pandas as pd

from rom.console import markdown_table
from rom.errors import InvalidOptionError


def design_for(arg, valve_name: str | None):
    """The design a command argument names, of the type `valve_name` when given (`nominal`
    is that type's default design; overrides `k=v,...` are its fields) or of the type the
    argument itself says (a design file's or a `valve=` entry).

    Parameters
    ----------
    arg : str
        The command's design argument (`studies.common.parse_design_arg`).
    valve_name : str or None
        The --valve type; None: the type the argument says.

    Returns
    -------
    Design, other valve type's design, or dict
        The design; a poppet's overrides stay a dict of overrides of the nominal.

    Raises
    ------
    InvalidOptionError
        --valve names another type than the design file's.
    InvalidDesignError
        An unknown field or a value outside its range.

    Examples
    --------
    >>> from studies.analyses.other_valve import design_for
    >>> design_for("nominal", "dsrv").valve
    'dsrv'
    >>> design_for("seat_diameter_mm=4.5", None)
    {'seat_diameter_mm': 4.5}
    """
    from rom.design import Design
    from rom.valves import valve_of, valve_type
    from studies.common import as_design, parse_design_arg

    design = parse_design_arg(arg)
    if valve_name and valve_name != "poppet":
        vt = valve_type(valve_name)
        if isinstance(design, Design) and str(arg).strip() == "nominal":
            return vt.design()
        if isinstance(design, dict):
            return vt.design_from_dict({**design, "valve": valve_name})
    loaded = as_design(design) if isinstance(design, str) else design
    kind = valve_of(loaded)
    if valve_name and kind != valve_name:
        raise InvalidOptionError(f"--valve {valve_name} but the design {arg!r} is a {kind}")
    if kind != "poppet" and isinstance(loaded, dict):
        return valve_type(kind).design_from_dict(loaded)
    return loaded


def check_other(design, flows, temps, name: str | None) -> int:
    """The type's own check (its envelope, or flows/temps), the table per point and the
    verdict, report in analyses/<name>/; 1 when it fails.

    Parameters
    ----------
    design : design of a valve type
        The design (its ``valve`` names the type).
    flows : sequence of float or None
        Flows, L/min; None: the type's envelope.
    temps : sequence of float or None
        Temperatures, degC; None: the type's envelope.
    name : str or None
        The report's folder name; default ``check-<type>``.

    Returns
    -------
    int
        The exit status: 0 when the check passes, 1 when it fails.

    Examples
    --------
    >>> from studies.analyses.other_valve import check_other, design_for
    >>> check_other(design_for("nominal", "dsrv"), None, None, "demo")  # doctest: +SKIP
    0
    """
    from rom.valves import valve_type
    from studies.common import output_folder

    valve = valve_type(design.valve)
    r = valve.check(design, flows, temps)
    folder = output_folder("analyses", name or f"check-{valve.name}", "--name")
    r["table"].to_csv(folder / "points.csv", index=False)
    (folder / "report.md").write_text(
        f"# {valve.name} check\n\n{valve.description}.\n\n{r['summary']}\n\n"
        + markdown_table(r["table"]) + "\n")
    print(r["summary"])
    print(r["table"].to_string(index=False))
    print(f"report: {folder / 'report.md'}")
    return 0 if r["requirements"]["verdict"] == "PASS" else 1


def _axis(valve, name, rng, n):
    if name not in valve.field_by_name:
        raise InvalidOptionError(f"{name!r} is not a {valve.name} field; its fields: "
                                 f"{[f.name for f in valve.fields]}")
    if rng is not None:
        lo, hi = map(float, rng)
    else:
        space = valve.default_space.get(name)
        if not isinstance(space, dict):
            raise InvalidOptionError(f"{name} has no default range; give --x-range/--y-range")
        lo, hi = space["lo"], space["hi"]
    log = lo > 0 and hi / lo > 20
    return np.geomspace(lo, hi, n) if log else np.linspace(lo, hi, n), log


def map_other(design, x: str, y: str, source: str, grid, x_range=None, y_range=None,
              name: str | None = None) -> dict:
    """The stability map of two fields of a non-poppet design: the exact linearization's
    margin on the grid (source "rom"), with the closed form's boundary where the type has one
    (`routh_hurwitz_rom`), or the runs' verdicts (source "physics": self-excited, seat
    impacts, hard excitation). Writes map.csv, map.png and report.md.

    Parameters
    ----------
    design : design of a valve type
        The base design (the other fields).
    x, y : str
        The fields on the axes.
    source : str
        ``"rom"`` (the exact linearization) or ``"physics"`` (the runs).
    grid : int or tuple of int
        Points per axis, or (nx, ny).
    x_range, y_range : tuple of float, optional
        (lo, hi) of each axis in the field's unit; default the type's default space (a
        log axis where hi/lo > 20).
    name : str, optional
        The report's folder name; default ``map-<type>-<x>-<y>``.

    Returns
    -------
    dict
        ``table`` (x, y, ``stability_margin``, ``freq_hz``, ``routh_hurwitz`` and, with the
        physics, the runs' verdicts), ``folder``, ``stable_share`` and ``agreement`` (margin
        and closed form; NaN without one).

    Raises
    ------
    InvalidOptionError
        A field the type lacks, an axis without a default range, invalid designs on the
        grid, or an unknown source.

    Examples
    --------
    >>> from studies.analyses.other_valve import design_for, map_other
    >>> d = design_for("nominal", "dsrv")
    >>> r = map_other(d, "spring_rate_n_per_mm", "flow_lpm", "rom", 20)  # doctest: +SKIP
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rom.valves import valve_type
    from studies.common import output_folder

    valve = valve_type(design.valve)
    nx, ny = (grid, grid) if np.isscalar(grid) else grid
    xs, xlog = _axis(valve, x, x_range, int(nx))
    ys, ylog = _axis(valve, y, y_range, int(ny))
    gx, gy = np.meshgrid(xs, ys)
    rows = pd.DataFrame([{**design.to_dict(), x: a, y: b} for a, b in zip(gx.ravel(),
                                                                          gy.ravel())])
    cols = valve.columns(rows.assign(valve=valve.name))
    msgs = np.asarray(valve.validation_messages(cols), dtype=object)
    if (msgs != "").any():
        raise InvalidOptionError(f"the map's grid holds invalid designs: {msgs[msgs != ''][0]}")
    feats, _ = valve.hybrid_features(cols)
    table = rows[[x, y]].assign(stability_margin=feats["stability_margin_rom"],
                                freq_hz=feats["freq_khz_rom"] * 1e3)
    if "routh_hurwitz_rom" in feats:
        table["routh_hurwitz"] = np.sinh(feats["routh_hurwitz_rom"])
    if source == "physics":
        ev = valve.evaluate(rows)
        for k in ("self_excited", "impacts", "hard_excited", "x_pp_mm"):
            table[k] = ev[k].to_numpy()
    elif source != "rom":
        raise InvalidOptionError(f"--source {source!r}: a {valve.name} map is 'rom' (exact) "
                                 "or 'physics'")
    folder = output_folder("analyses", name or f"map-{valve.name}-{x}-{y}", "--name")
    table.to_csv(folder / "map.csv", index=False)
    m = table["stability_margin"].to_numpy().reshape(gx.shape)
    fig, ax = plt.subplots(figsize=(7, 5))
    pc = ax.pcolormesh(gx, gy, np.clip(m, -0.3, 0.3), cmap="RdBu", shading="auto",
                       vmin=-0.3, vmax=0.3)
    fig.colorbar(pc, ax=ax, label="stability margin (damping ratio)")
    ax.contour(gx, gy, m, levels=[0.0], colors="k", linewidths=1.5)
    if "routh_hurwitz" in table:
        h = table["routh_hurwitz"].to_numpy().reshape(gx.shape)
        ax.contour(gx, gy, h, levels=[0.0], colors="y", linestyles="--", linewidths=1.2)
    if source == "physics":
        chat = table["impacts"].fillna(0).to_numpy().reshape(gx.shape) > 0
        ax.contourf(gx, gy, chat.astype(float), levels=[0.5, 1.5], colors="none",
                    hatches=["///"])
    ax.set_xscale("log" if xlog else "linear")
    ax.set_yscale("log" if ylog else "linear")
    ax.set_xlabel(f"{x} [{valve.field_by_name[x].unit}]")
    ax.set_ylabel(f"{y} [{valve.field_by_name[y].unit}]")
    ax.set_title(f"{valve.name}: margin 0 (black), closed form H = 0 (yellow dashed)"
                 + ("; hatched: seat impacts" if source == "physics" else ""))
    fig.tight_layout()
    fig.savefig(folder / "map.png", dpi=110)
    plt.close(fig)
    stable = float((table["stability_margin"] > 0).mean())
    agree = (float(((table["routh_hurwitz"] > 0) == (table["stability_margin"] > 0)).mean())
             if "routh_hurwitz" in table else float("nan"))
    (folder / "report.md").write_text(
        f"# {valve.name} stability map: {x} x {y}\n\n{valve.description}; base design "
        f"{design!r}.\n\nStable share of the grid: {stable:.3f}. The eigenvalue margin and the "
        f"closed-form Routh-Hurwitz sign agree on {agree:.4f} of the points (open equilibria; "
        "on the stop the closed form does not apply).\n\n![map](map.png)\n")
    return {"table": table, "folder": folder, "stable_share": stable, "agreement": agree}


def tolerance_other(design, n: int = 64, seed: int = 0, name: str | None = None,
                    flows=None, temps=None) -> dict:
    """Manufacturing yield of a non-poppet design: n builds drawn within the type's
    tolerances, every one through the physics over the envelope (one batched evaluate), each
    judged as the type's check judges (set pressure, accumulation, stable, no chatter, no
    hard excitation). Writes samples.csv and report.md.

    Parameters
    ----------
    design : design of a valve type
        The nominal design.
    n : int
        Builds drawn, at least 1.
    seed : int
        The draws' seed.
    name : str, optional
        The report's folder name; default ``tolerance-<type>``.
    flows : sequence of float, optional
        Flows, L/min (the rated flow is added); default the type's envelope.
    temps : sequence of float, optional
        Temperatures, degC; default the type's envelope.

    Returns
    -------
    dict
        ``samples`` (per build its toleranced fields, figures and a flag per requirement
        and ``pass``), ``yield`` ({requirement: fraction}) and ``folder``.

    Raises
    ------
    InvalidOptionError
        `n` not a whole number >= 1.

    Examples
    --------
    >>> from studies.analyses.other_valve import design_for, tolerance_other
    >>> r = tolerance_other(design_for("nominal", "dsrv"), n=8)  # doctest: +SKIP
    >>> 0.0 <= r["yield"]["pass"] <= 1.0  # doctest: +SKIP
    True
    """
    from rom.valves import valve_type
    from studies.common import output_folder
    from studies.tolerances import sample_designs

    valve = valve_type(design.valve)
    if n < 1 or int(n) != n:
        raise InvalidOptionError(f"--n {n!r} must be a whole number >= 1")
    builds = sample_designs(design, valve.tolerances, int(n), seed)
    spec = dict(valve.spec_defaults)
    flows = tuple(flows or valve.envelope["flow_lpm"])
    temps = tuple(temps or valve.envelope["fluid_temp_c"])
    flows = tuple(sorted(set(flows) | {spec["rated_flow_lpm"]}))
    pts = pd.DataFrame([{**b, "flow_lpm": q, "fluid_temp_c": t, "build": i}
                        for i, b in enumerate(builds.to_dict("records"))
                        for t in temps for q in flows])
    ev = valve.evaluate(pts.drop(columns="build"))
    ev["build"] = pts["build"].to_numpy()
    g = ev.groupby("build")
    crack = g["cracking_pressure_mpa"].first()
    rated = ev[np.isclose(ev["flow_lpm"], spec["rated_flow_lpm"])].groupby("build")
    out = pd.DataFrame({
        "cracking_pressure_mpa": crack,
        "accumulation_pct": rated["accumulation_pct"].max(),
        "self_excited_points": g["self_excited"].apply(lambda s: int(s.fillna(True)
                                                                      .astype(bool).sum())),
        "impacts": g["impacts"].sum(),
        "hard_excited_points": g["hard_excited"].apply(lambda s: int(s.fillna(False)
                                                                      .astype(bool).sum()))})
    tol = spec["set_pressure_pct"] / 100
    out["set pressure"] = (abs(out["cracking_pressure_mpa"] / spec["set_pressure_mpa"] - 1)
                           <= tol)
    out["accumulation"] = out["accumulation_pct"] <= spec["accumulation_max_pct"]
    out["stable"] = out["self_excited_points"] == 0
    out["no chatter"] = out["impacts"] == 0
    out["no hard excitation"] = out["hard_excited_points"] == 0
    reqs = ["set pressure", "accumulation", "stable", "no chatter", "no hard excitation"]
    out["pass"] = out[reqs].all(axis=1)
    out = pd.concat([builds[list(valve.tolerances)], out.reset_index(drop=True)], axis=1)
    folder = output_folder("analyses", name or f"tolerance-{valve.name}", "--name")
    out.to_csv(folder / "samples.csv", index=False)
    yields = {r: float(out[r].mean()) for r in [*reqs, "pass"]}
    (folder / "report.md").write_text(
        f"# {valve.name} tolerance study\n\n{int(n)} builds of {design!r} within the "
        f"tolerances {valve.tolerances}, each through the physics at {len(flows)} flows x "
        f"{len(temps)} temperatures.\n\nYield per requirement:\n\n"
        + markdown_table(pd.DataFrame([yields])) + "\n")
    return {"samples": out, "yield": yields, "folder": folder}


def ramp_other(design, lo_lpm: float | None, hi_lpm: float | None, rates=(1.0, 0.5, 0.25),
               name: str | None = None, continuation: bool = True) -> dict:
    """The rig's flow ramps of a dsrv-like design (the type's `ramp_windows`): up and down at
    each rate; per rate the up leg's quench, the down leg's onset, the gap between them and
    the impacts; beside them the linearization's Hopf flows and (continuation) each Hopf
    point's criticality and the fold of cycles. Default flows: the Hopf flows +-30 % (the
    envelope where there are none). Writes ramps.csv, report.md and plots/ramps.png.

    Parameters
    ----------
    design : design of a valve type
        The design (a type with ``ramp_windows``).
    lo_lpm, hi_lpm : float or None
        The ramp's ends, L/min; None: from the Hopf flows.
    rates : sequence of float
        Ramp rates, L/min/s.
    name : str, optional
        The report's folder name under ``rig/``; default ``ramp-<type>``.
    continuation : bool
        Also continue the Hopf points (criticality, fold of cycles).

    Returns
    -------
    dict
        ``table`` (a row per rate), ``theory`` (the Hopf points), ``windows`` (the legs'
        windows) and ``folder``.

    Raises
    ------
    InvalidOptionError
        A valve type without a rig ramp.

    Examples
    --------
    >>> from studies.analyses.other_valve import design_for, ramp_other
    >>> r = ramp_other(design_for("nominal", "dsrv"), None, None)  # doctest: +SKIP
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rom.valves import valve_type
    from studies.common import output_folder

    valve = valve_type(design.valve)
    ramp = getattr(valve, "ramp_windows", None)
    if ramp is None:
        raise InvalidOptionError(f"the {valve.name} valve type has no rig ramp")
    env = valve.envelope["flow_lpm"]
    hopf = valve.hopf_flows_lpm(design, lo_lpm=min(env) / 4, hi_lpm=max(env) * 1.5)
    if lo_lpm is None or hi_lpm is None:
        hs = [h["flow_lpm"] for h in hopf] or [min(env), max(env)]
        lo_lpm = lo_lpm or 0.7 * min(hs)
        hi_lpm = hi_lpm or 1.3 * max(hs)
    lo, hi = sorted((float(lo_lpm), float(hi_lpm)))
    rows, frames = [], []
    for rate in rates:
        w = ramp(design, lo, hi, float(rate)).assign(rate_lpm_s=float(rate))
        tr = valve.ramp_transitions(w)
        frames.append(w)
        rows.append({"rate_lpm_s": float(rate),
                     "quench_up_lpm": ", ".join(f"{c['flow_lpm']:.2f}" for c in tr["up"]
                                                if c["kind"] == "quench") or "none",
                     "onset_down_lpm": ", ".join(f"{c['flow_lpm']:.2f}" for c in tr["down"]
                                                 if c["kind"] == "onset") or "none",
                     "gap_lpm": tr["hysteresis_lpm"], "impacts_up": tr["impacts_up"],
                     "impacts_down": tr["impacts_down"],
                     "chatter_up_lpm": "{:.2f}-{:.2f}".format(*tr["chatter_up_lpm"])
                     if tr["chatter_up_lpm"] else "none"})
    table = pd.DataFrame(rows)
    theory = [{"hopf_lpm": h["flow_lpm"], "freq_hz": h["freq_hz"], "kind": h["kind"]}
              for h in hopf]
    if continuation and hopf:
        from rom.dynamics.diagram import bifurcation

        b = bifurcation(design, lo, hi)
        for t, hp in zip(theory, b.hopf):
            t["criticality"] = ("subcritical" if hp.lyapunov > 0 else "supercritical")
            t["lyapunov"] = hp.lyapunov
        pair = b.bistable_lpm()
        for t in theory:
            t["fold_lpm"] = pair[1] if pair else float("nan")
    folder = output_folder("rig", name or f"ramp-{valve.name}", "--name")
    windows = pd.concat(frames, ignore_index=True)
    windows.to_csv(folder / "ramps.csv", index=False)
    fig, ax = plt.subplots(figsize=(7, 4))
    for (rate, leg), w in windows.groupby(["rate_lpm_s", "leg"]):
        ax.plot(w["flow_lpm"], w["x_pp_mm"], "-" if leg == "up" else "--", lw=1,
                label=f"{rate:g} L/min/s {leg}")
    for t in theory:
        ax.axvline(t["hopf_lpm"], color="k", lw=0.8)
        if np.isfinite(t.get("fold_lpm", np.nan)):
            ax.axvline(t["fold_lpm"], color="r", lw=0.8, ls=":")
    ax.set_xlabel("pump flow [L/min]")
    ax.set_ylabel("lift peak-to-peak per window [mm]")
    ax.set_title(f"{valve.name} ramps (black: Hopf; red dotted: fold of cycles)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(folder / "plots" / "ramps.png", dpi=110)
    plt.close(fig)
    th = pd.DataFrame(theory)
    (folder / "report.md").write_text(
        f"# {valve.name} ramps\n\n{design!r}, {lo:g} -> {hi:g} -> {lo:g} L/min.\n\n"
        + markdown_table(table) + "\n\nThe linearization and the continuation:\n\n"
        + (markdown_table(th) if len(th) else "no Hopf point in the range") + "\n\n"
        "As the rate falls, the up leg's quench tends to the fold of cycles where the Hopf "
        "point is subcritical (a true hysteresis: fold - Hopf), and to the Hopf point where "
        "it is supercritical; the down leg's onset tends to the Hopf point. At a finite "
        "rate both lag (the slow passage), so a gap at one rate is not yet hysteresis.\n\n"
        "![ramps](plots/ramps.png)\n")
    return {"table": table, "theory": th, "windows": windows, "folder": folder}


__all__ = ["check_other", "design_for", "map_other", "ramp_other", "tolerance_other"]
