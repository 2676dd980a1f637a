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
    settings,
    unit,
    write_report,
)

SOURCES = ("rom", "surrogate", "physics")


def _grid(grid) -> tuple[int, int]:
    g = (grid, grid) if isinstance(grid, (int, np.integer)) else tuple(grid)
    if len(g) != 2 or not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool)
                              for v in g):
        raise AnalysisError(f"grid={grid!r}: give an integer or (nx, ny) integers")
    if min(g) < 2 or max(g) > 401:
        raise AnalysisError(f"grid={grid!r}: each side needs 2 to 401 points (a grid of one "
                            "point has no map)")
    return int(g[0]), int(g[1])


def _range(name, given, wb):
    if given is not None:
        lo, hi = (float(v) for v in given)
    elif wb is not None and name in wb.surrogate.features.ranges:
        lo, hi = wb.surrogate.features.ranges[name]
    else:
        from data_gen.config import load_config

        space = load_config().space.ranges
        if name not in space:
            raise AnalysisError(f"{name} is fixed in the design space: give its range "
                                "(x_range= / y_range=, or --x-range LO HI)")
        lo, hi = space[name].lo, space[name].hi
    if not lo < hi:
        raise AnalysisError(f"range of {name} [{lo:g}, {hi:g}]: lo must be below hi")
    return lo, hi


def stability_map(x: str, y: str, base=None, source: str = "rom", grid=41, x_range=None,
                  y_range=None, wb=None, name: str | None = None, write: bool = True,
                  **evaluate_options) -> AnalysisResult:
    """The stability margin over parameters x and y (ranges: given, else the trained or the
    configured design space) with every other parameter at `base` (default nominal).

    source: "rom" (exact linearization), "surrogate" (the learned margin, P(hard) and noise;
    needs `wb`), "physics" (the full evaluate, both attractors)."""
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
    (x0, x1), (y0, y1) = _range(x, x_range, wb), _range(y, y_range, wb)
    xs, ys = np.linspace(x0, x1, nx), np.linspace(y0, y1, ny)
    xx, yy = np.meshgrid(xs, ys)
    frame = design_frame(pd.DataFrame({**{k: [v] * xx.size for k, v in
                                          base_d.to_dict().items()},
                                       x: xx.ravel(), y: yy.ravel()}))
    out = pd.DataFrame({x: xx.ravel(), y: yy.ravel()})
    if source == "rom":
        r = evaluate(frame, simulate=False)
        out["stability_margin"] = r["stability_margin"].to_numpy(float)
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
    folder = analysis_folder(f"map-{x}-{y}", name, write)
    summary = {"x": x, "y": y, "source": source, "points": int(xx.size),
               "stable_fraction": float(np.nanmean(m > 0)),
               "base": design_label(base, base_d) if base is not None else "nominal"}
    if folder is not None:
        out.to_csv(folder / "map.csv", index=False)
        boundary.to_csv(folder / "boundary.csv", index=False)
        _plot(out, xs, ys, x, y, source, folder / "plots" / "map.png", summary["base"])
        write_report(folder, [
            f"# Stability map: {x} x {y} ({source})", "",
            f"Around {summary['base']}; {nx} x {ny} points; {summary['stable_fraction']:.1%} "
            "linearly stable.", "", "![map](plots/map.png)", "",
            f"## The boundary (margin = 0): {x} where the margin changes sign, per {y}", "",
            markdown_table(boundary) if len(boundary) else "No sign change on this grid.",
            "", "Values: map.csv."])
    return AnalysisResult("stability_map", summary, out, folder, {"boundary": boundary})


def _boundary(xs, ys, m) -> pd.DataFrame:
    """Per y row, the x where the margin changes sign (linear interpolation)."""
    rows = []
    for j, yv in enumerate(ys):
        row = m[j]
        for i in np.flatnonzero(np.sign(row[:-1]) * np.sign(row[1:]) < 0):
            t = row[i] / (row[i] - row[i + 1])
            rows.append({"y": float(yv), "x_boundary": float(xs[i] + t * (xs[i + 1] - xs[i]))})
    return pd.DataFrame(rows, columns=["y", "x_boundary"])


def _plot(out, xs, ys, x, y, source, path, base_label) -> None:
    s = settings()
    nx, ny = len(xs), len(ys)
    m = out["stability_margin"].to_numpy().reshape(ny, nx)
    fig = Figure(figsize=(7.5, 5.2), layout="constrained")
    ax = fig.subplots()
    lim = np.nanmax(np.abs(m)) or 1.0
    mesh = ax.pcolormesh(xs, ys, m, cmap="RdBu", vmin=-lim, vmax=lim, shading="nearest")
    fig.colorbar(mesh, ax=ax, label="stability margin (min damping ratio)")
    ax.contour(xs, ys, m, levels=[0.0], colors="k", linewidths=2)
    if "p_hard" in out and np.isfinite(out["p_hard"]).any():
        h = out["p_hard"].to_numpy().reshape(ny, nx)
        if np.nanmax(h) >= 0.5:
            ax.contourf(xs, ys, np.where(m > 0, h, 0), levels=[0.5, 1.01], colors="none",
                        hatches=["xx"])
            ax.contour(xs, ys, np.where(m > 0, h, 0), levels=[0.5], colors="darkorange")
        noise = out["oaspl_worst_db"].to_numpy().reshape(ny, nx)
        cs = ax.contour(xs, ys, noise, levels=[s.noise_limit_db], colors="purple",
                        linestyles="--")
        ax.clabel(cs, fmt="%g dB", fontsize=7)
    ax.set(xlabel=f"{x} [{unit(x)}]", ylabel=f"{y} [{unit(y)}]",
           title=f"{source}: margin = 0 (black)"
           + ("; hatched: hard-excitable; dashed: noise limit" if source != "rom" else "")
           + f"; others at {base_label}")
    ax.title.set_fontsize(8)
    fig.savefig(path, dpi=110)
