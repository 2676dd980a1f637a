"""`stability_map`: the margin over any two design parameters around a base design, from the
exact ROM (default: microseconds a point), the surrogate (margin, hard-excitation and noise
regions) or the physics."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from rom.batch import design_frame
from rom.console import markdown_table
from rom.evaluation import evaluate
from studies.analyses.common import (
    AnalysisError,
    AnalysisResult,
    analysis_folder,
    as_design,
    check_parameter,
    design_label,
    unit,
    write_report,
)

SOURCES = ("rom", "surrogate", "physics")


def _grid(grid) -> tuple[int, int]:
    if isinstance(grid, (int, np.integer)) and not isinstance(grid, (bool, np.bool_)):
        g = (grid, grid)
    elif isinstance(grid, (tuple, list)):
        g = tuple(grid)
    else:
        raise AnalysisError(f"grid={grid!r}: give an integer or (nx, ny) integers")
    if len(g) != 2 or not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool)
                              for v in g):
        raise AnalysisError(f"grid={grid!r}: give an integer or (nx, ny) integers")
    if min(g) < 2 or max(g) > 401:
        raise AnalysisError(f"grid={grid!r}: each side needs 2 to 401 points (a grid of one "
                            "point has no map)")
    return int(g[0]), int(g[1])


def _axis(name: str, lo: float, hi: float, n: int) -> np.ndarray:
    """n points from lo to hi; a count (an integer field) in whole steps only."""
    from rom.design import FIELD_BY_NAME

    if FIELD_BY_NAME[name].integer:
        return np.unique(np.round(np.linspace(np.ceil(lo), np.floor(hi), n)))
    return np.linspace(lo, hi, n)


def _range(name, given, wb, cfg=None):
    from rom.design import FIELD_BY_NAME

    if given is not None:
        try:
            lo, hi = given
            if not all(isinstance(v, (int, float, np.integer, np.floating))
                       and not isinstance(v, (bool, np.bool_)) for v in (lo, hi)):
                raise TypeError
            lo, hi = float(lo), float(hi)
        except (TypeError, ValueError):
            raise AnalysisError(f"range of {name} {given!r}: give two numbers (lo, hi)") from None
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise AnalysisError(f"range of {name} [{lo:g}, {hi:g}] must be finite")
        f = FIELD_BY_NAME[name]
        if lo < f.lo or (f.lo_open and lo <= f.lo) or hi > f.hi:
            raise AnalysisError(f"range of {name} [{lo:g}, {hi:g}] leaves the valid range "
                                f"{f.range_text()}: those points would be invalid designs, "
                                "not unstable ones")
    elif wb is not None and name in wb.trained_ranges:
        lo, hi = wb.trained_ranges[name]
    else:
        from rom.config import load_config

        space = (cfg or load_config()).space.ranges
        if name not in space:
            raise AnalysisError(f"{name} is fixed in the design space: give its range "
                                "(x_range= / y_range=, or --x-range LO HI)")
        lo, hi = space[name].lo, space[name].hi
    if not lo < hi:
        raise AnalysisError(f"range of {name} [{lo:g}, {hi:g}]: lo must be below hi")
    if FIELD_BY_NAME[name].integer and not (float(lo).is_integer() and float(hi).is_integer()):
        raise AnalysisError(f"range of {name} [{lo:g}, {hi:g}]: a count takes whole numbers; "
                            "give whole ends")
    return lo, hi


def stability_map(x: str, y: str, base=None, source: str = "rom", grid=41, x_range=None,
                  y_range=None, wb=None, name: str | None = None, write: bool = True,
                  cfg=None, continuation: int = 0, **evaluate_options) -> AnalysisResult:
    """The stability margin over two parameters, every other one at `base`.

    Parameters
    ----------
    x, y : str
        Two different numeric design fields (``flow_lpm`` and the other operating fields
        included).
    base : Design or dict, optional
        The design the map is drawn around; default the nominal.
    source : {"rom", "surrogate", "physics"}
        ``"rom"``: the exact linearization (fast); ``"surrogate"``: the learned margin,
        P(hard) and noise (needs `wb`, and both axes among the parameters it varied);
        ``"physics"``: the full `rom.evaluate`, both attractors.
    grid : int or (int, int)
        Points a side, 2 to 401.
    x_range, y_range : (float, float), optional
        The ranges; default the model's trained range, else the configured design space.
    wb : Workbench, optional
        The model, for ``source="surrogate"`` (and for its trained ranges).
    name : str, optional
        The report's folder under ``$ARTIFACTS_DIR/analyses/``.
    write : bool
        Write the report and the map's plot; False computes only.
    cfg : Config, optional
        A loaded config for the design space; default the embedded one.
    continuation : int
        With ``flow_lpm`` on one axis: the bistable region computed by continuation
        (`rom.dynamics`) at this many values of the other parameter, drawn over the map (tens of
        seconds per value); 0 draws none.
    **evaluate_options
        Passed to `rom.evaluate` for ``source="physics"``.

    Returns
    -------
    AnalysisResult
        ``table``: a row per grid point (x, y, ``on_stop``, ``stability_margin``; more columns
        for the other sources); ``summary``: the axes, the source, ``stable_fraction``,
        ``on_stop_fraction``, ``invalid_fraction`` and ``extrapolated`` (beyond the trained
        range).

    Raises
    ------
    AnalysisError
        The same parameter twice, an unknown source, a range outside the valid one, a
        surrogate map over a parameter the model held fixed, or a bad grid.

    Examples
    --------
    >>> from studies.analyses import stability_map
    >>> r = stability_map("seat_diameter_mm", "flow_lpm", grid=5, write=False)
    >>> len(r.table), 0.0 <= r.summary["stable_fraction"] <= 1.0
    (25, True)
    """
    check_parameter(x, "x")
    check_parameter(y, "y")
    if x == y:
        raise AnalysisError(f"x and y are both {x!r}: a map needs two different parameters")
    if source not in SOURCES:
        raise AnalysisError(f"source={source!r} must be one of {list(SOURCES)}")
    if source == "surrogate" and wb is None:
        raise AnalysisError("source='surrogate' needs a trained model (Workbench.load())")
    nx, ny = _grid(grid)
    base_d = as_design(base) if base is not None else as_design({})
    (x0, x1), (y0, y1) = _range(x, x_range, wb, cfg), _range(y, y_range, wb, cfg)
    if source == "surrogate":
        fixed = [k for k in (x, y) if k not in wb.trained_ranges]
        if fixed:  # its margins would not move along that axis
            raise AnalysisError(f"a surrogate map over {fixed}: model {wb.name!r} held them "
                                "fixed in training, so its predictions do not move with "
                                "them; map them with source='rom' (the exact linearization) "
                                "or 'physics'")
    outside = _extrapolation(wb, base_d, {x: (x0, x1), y: (y0, y1)}) \
        if source == "surrogate" else []
    xs, ys = _axis(x, x0, x1, nx), _axis(y, y0, y1, ny)
    nx, ny = len(xs), len(ys)
    xx, yy = np.meshgrid(xs, ys)
    frame = design_frame(pd.DataFrame({**{k: [v] * xx.size for k, v in
                                          base_d.to_dict().items()},
                                       x: xx.ravel(), y: yy.ravel()}))
    out = pd.DataFrame({x: xx.ravel(), y: yy.ravel()})
    lin = evaluate(frame, simulate=False)  # exact: the equilibrium, on the stop or not
    out["on_stop"] = lin["on_stop"].fillna(False).astype(bool).to_numpy()
    if source == "rom":
        out["stability_margin"] = lin["stability_margin"].to_numpy(float)
    elif source == "surrogate":
        p = wb.predict(frame, warn=False, with_design=False)
        out["stability_margin"] = p["stability_margin_mean"].to_numpy(float)
        out["p_hard"] = p["p_hard"].to_numpy(float) if "p_hard" in p else np.nan
        noise = "oaspl_worst_db" if "oaspl_worst_db_mean" in p else "oaspl_proxy_db"
        out["oaspl_worst_db"] = p[f"{noise}_mean"].to_numpy(float)
    else:
        r = evaluate(frame, **evaluate_options)
        out["stability_margin"] = r["stability_margin"].to_numpy(float)
        out["p_hard"] = r["hard_excited"].fillna(False).astype(float).to_numpy()
        out["oaspl_worst_db"] = r["oaspl_worst_db"].to_numpy(float)
    m = out["stability_margin"].to_numpy().reshape(ny, nx)
    boundary = _boundary(xs, ys, m)
    region = _region(x, y, (x0, x1), (y0, y1), base_d, continuation) if continuation else None
    folder = analysis_folder(f"map-{x}-{y}", name, write)
    valve = ~out["on_stop"].to_numpy().reshape(ny, nx)
    counted = valve & np.isfinite(m)  # an invalid design (NaN margin) is neither stable nor not
    summary = {"x": x, "y": y, "source": source, "points": int(xx.size),
               "extrapolated": outside,
               "stable_fraction": float(np.mean((m > 0)[counted])) if counted.any() else 0.0,
               "on_stop_fraction": float(np.mean(~valve)),
               "invalid_fraction": float(np.mean(~np.isfinite(m))),
               "base": design_label(base, base_d) if base is not None else "nominal"}
    if folder is not None:
        th, noise_limit = _limits(source, cfg)  # the plot's thresholds only
        out.to_csv(folder / "map.csv", index=False)
        boundary.to_csv(folder / "boundary.csv", index=False)
        _plot(out, xs, ys, x, y, source, folder / "plots" / "map.png", summary["base"], th,
              noise_limit, outside, region)
        if region is not None:
            region.to_csv(folder / "region.csv", index=False)
        write_report(folder, [
            f"# Stability map: {x} x {y} ({source})", "",
            f"Around {summary['base']}; {nx} x {ny} points; {summary['on_stop_fraction']:.1%} "
            "on the stroke limit (grey: a fixed orifice, its margin is the contact's), "
            f"{summary['stable_fraction']:.1%} of the others linearly stable"
            + (f"; {summary['invalid_fraction']:.1%} of the points are no valid design or have "
               "no equilibrium (left out)" if summary["invalid_fraction"] else "") + ".", "",
            *(["**Extrapolated: the surrogate was not trained there:** "
               + "; ".join(outside), ""] if outside else []),
            "![map](plots/map.png)", "",
            f"## The boundary (margin = 0): {x} where the margin changes sign, per {y}", "",
            markdown_table(boundary) if len(boundary) else "No sign change on this grid.",
            "", *(["## The bistable region by continuation (orange)", "",
                   markdown_table(region), ""] if region is not None else []),
            "Values: map.csv."])
    extras = {"boundary": boundary} | ({"region": region} if region is not None else {})
    return AnalysisResult("stability_map", summary, out, folder, extras)


def _region(x, y, x_range, y_range, base, n: int):
    """rom.dynamics.region.bistable_region over the axis that is not the flow."""
    from rom.dynamics.region import bistable_region

    if "flow_lpm" not in (x, y):
        raise AnalysisError("continuation draws the bistable region over the flow: put "
                            "flow_lpm on one axis")
    if isinstance(n, bool) or not isinstance(n, int) or not 2 <= n <= 50:
        raise AnalysisError(f"continuation={n!r}: the number of diagrams, 2..50")
    other, (o0, o1), (f0, f1) = ((y, y_range, x_range) if x == "flow_lpm" else
                                 (x, x_range, y_range))
    return bistable_region(base, other, np.linspace(o0, o1, n), f0, f1)


def _boundary(xs, ys, m) -> pd.DataFrame:
    """Per y row, the x where the margin changes sign (linear interpolation)."""
    rows = []
    for j, yv in enumerate(ys):
        row = m[j]
        for i in np.flatnonzero(np.sign(row[:-1]) * np.sign(row[1:]) < 0):
            t = row[i] / (row[i] - row[i + 1])
            rows.append({"y": float(yv), "x_boundary": float(xs[i] + t * (xs[i + 1] - xs[i]))})
    return pd.DataFrame(rows, columns=["y", "x_boundary"])


def _extrapolation(wb, base, ranges) -> list[str]:
    """Where a surrogate map leaves the trained space: a sentence each (logged as a
    warning)."""
    import logging

    trained = wb.trained_ranges
    out = []
    for k, (lo, hi) in ranges.items():
        if k not in trained:
            out.append(f"{k} was held fixed in training")
        elif lo < trained[k][0] or hi > trained[k][1]:
            out.append(f"{k} [{lo:g}, {hi:g}] beyond the trained [{trained[k][0]:g}, "
                       f"{trained[k][1]:g}]")
    for k, (lo, hi) in trained.items():
        v = getattr(base, k)
        if k not in ranges and not lo <= v <= hi:
            out.append(f"the base design's {k} = {v:g} outside the trained [{lo:g}, {hi:g}]")
    for m in out:
        logging.getLogger(__name__).warning("surrogate map extrapolates: %s", m)
    return out


def _limits(source, cfg=None):
    """The spec's hard-excitation threshold and noise limit (the latter only where a map
    shows noise)."""
    from rom.config import load_config
    from studies.analyses.common import envelope_of, spec_limits

    cfg = cfg or load_config()
    if source == "rom":
        return cfg.spec.p_hard_max, float("nan")
    return cfg.spec.p_hard_max, spec_limits(envelope_of(None, cfg), cfg).noise_limit_db


def _plot(out, xs, ys, x, y, source, path, base_label, p_hard_max, noise_limit_db,
          outside, region=None) -> None:
    nx, ny = len(xs), len(ys)
    m = out["stability_margin"].to_numpy().reshape(ny, nx)
    fig = Figure(figsize=(7.5, 5.2), layout="constrained")
    ax = fig.subplots()
    stop = out["on_stop"].to_numpy().reshape(ny, nx)
    shown = np.where(stop, np.nan, m)
    lim = np.nanmax(np.abs(shown)) if np.isfinite(shown).any() else 1.0
    mesh = ax.pcolormesh(xs, ys, shown, cmap="RdBu", vmin=-lim, vmax=lim, shading="nearest")
    fig.colorbar(mesh, ax=ax, label="stability margin (min damping ratio)")
    if stop.any():  # its own region: the contact mode's damping is not the valve's
        ax.pcolormesh(xs, ys, np.where(stop, 1.0, np.nan), cmap="Greys", vmin=0, vmax=2.5,
                      shading="nearest")
        ax.contour(xs, ys, stop.astype(float), levels=[0.5], colors="0.3", linewidths=1)
        ax.plot([], [], "s", color="0.6", label="on the stroke limit (no regulation)")
        ax.legend(fontsize=7, loc="upper right")
    ax.contour(xs, ys, np.where(stop, np.nan, m), levels=[0.0], colors="k", linewidths=2)
    if "p_hard" in out and np.isfinite(out["p_hard"]).any():
        h = out["p_hard"].to_numpy().reshape(ny, nx)
        th = p_hard_max
        if np.nanmax(h) >= th:
            ax.contourf(xs, ys, np.where(m > 0, h, 0), levels=[th, 1.01], colors="none",
                        hatches=["xx"])
            ax.contour(xs, ys, np.where(m > 0, h, 0), levels=[th], colors="darkorange")
        noise = out["oaspl_worst_db"].to_numpy().reshape(ny, nx)
        if np.isfinite(noise_limit_db) and np.nanmin(noise) < noise_limit_db < np.nanmax(noise):
            cs = ax.contour(xs, ys, noise, levels=[noise_limit_db], colors="purple",
                            linestyles="--")
            ax.clabel(cs, fmt="%.1f dB", fontsize=7)
    if region is not None:
        other = y if x == "flow_lpm" else x
        v, lo, hi = region[other], region["bistable_from_lpm"], region["bistable_to_lpm"]
        if x == "flow_lpm":
            ax.fill_betweenx(v, lo, hi, color="darkorange", alpha=0.45)
            ax.plot(region["fold_lpm"], v, "b-", lw=1.5, label="fold of cycles")
        else:
            ax.fill_between(v, lo, hi, color="darkorange", alpha=0.45)
            ax.plot(v, region["fold_lpm"], "b-", lw=1.5, label="fold of cycles")
        ax.plot([], [], "s", color="darkorange", alpha=0.45, label="bistable (continuation)")
        ax.legend(fontsize=7, loc="lower right")
    ax.set(xlabel=f"{x} [{unit(x)}]", ylabel=f"{y} [{unit(y)}]",
           title=f"{source}: margin = 0 (black)"
           + (f"; hatched: P(hard) >= {p_hard_max:g}; dashed: noise limit"
              if source != "rom" else "") + ("; EXTRAPOLATED" if outside else "")
           + f"; others at {base_label}")
    ax.title.set_fontsize(8)
    fig.savefig(path, dpi=110)


__all__ = ["SOURCES", "stability_map"]
