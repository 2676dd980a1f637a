"""The search report's section on the installation: the worst case each design meets over
the declared installation (the physics' adversarial search), where it is, and the noise
against each installation variable (one plot)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from rom.console import markdown_table
from rom.design import FIELD_BY_NAME
from studies.installation import point_text
from studies.search.objective import parse_objective


def _designs(result) -> list[tuple[str, dict]]:
    out = [(name, f) for name, f in result.baselines.items()]
    if result.verified is not None:
        out.append((f"recommended (trial {result.verified['trial']})", result.verified))
    elif result.compromise is not None:
        out.append((f"best compromise (trial {result.compromise['trial']})",
                    result.compromise["verified"]))
    return [(n, f) for n, f in out if f.get("installation")]


def installation_section(result, problem, plots: Path) -> list[str]:
    """Markdown lines, and plots/noise_vs_installation.png.

    The report's section on the worst case over the installation: one table row per design
    verified there (the baselines and the recommendation or best compromise) and, when there
    are physics points, the plot of the noise against each installation variable.

    Parameters
    ----------
    result : SearchResult
        The finished search.
    problem : Problem
        The search problem (its installation box and risk set).
    plots : pathlib.Path
        The folder the plot is written to.

    Returns
    -------
    list of str
        Markdown lines, without line ends.

    Examples
    --------
    >>> from studies.search.robust_report import installation_section
    >>> installation_section(result, problem, folder / "plots")[0]  # doctest: +SKIP
    '## Over the installation (`[installation]`)'
    """
    designs = _designs(result)
    box = problem.box
    lines = ["## Over the installation (`[installation]`)", "",
             f"The answer must hold over the customer's installation: {box.describe()}"
             + (f"; fixed: {', '.join(f'{k} {v:g}' for k, v in box.fixed.items())}"
                if box.fixed else "") + f". The search's objective is the {box.risk.text} "
             f"over {len(problem.inner)} installations of the noise over the envelope's flows "
             "and temperatures, on the surrogate. The worst case below is the physics': an "
             "adversarial search per design (the installation's corners, the points the "
             "surrogate ranks worst, local refinement) plus random installations with "
             "manufacturing tolerances, the same draws for every design. The regulation band "
             "is stated at the reference's tank pressure and moves with the installation's.",
             ""]
    if not designs:
        return lines + ["(no design was verified over the installation)", ""]
    rows = [{"design": n, "worst over the installation dB": f["installation"]["worst_db"],
             "where": point_text(f["installation"]["worst_at"]),
             "worst of the random samples dB": f["installation"]["random_worst_db"],
             "worst OASPL at the nominal installation dB": f.get("worst_oaspl_db"),
             "hard-excited runs": f["installation"]["hard_excited"],
             "self-excited runs": f["installation"]["self_excited"],
             "physics runs": f["installation"]["runs"]} for n, f in designs]
    lines += [markdown_table(pd.DataFrame(rows)), ""]
    if _plot(designs, box, plots / "noise_vs_installation.png"):
        lines += ["![noise against each installation variable]"
                  "(plots/noise_vs_installation.png)", ""]
    return lines


def _plot(designs, box, path: Path) -> bool:
    names = box.names + ["flow_lpm", "fluid_temp_c"]
    pts = [(n, f.get("_points")) for n, f in designs]
    pts = [(n, p) for n, p in pts if isinstance(p, pd.DataFrame) and len(p)]
    if not pts or not names:
        return False
    cols = min(4, len(names))
    rows = int(np.ceil(len(names) / cols))
    fig = Figure(figsize=(3.6 * cols, 3.0 * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, sharey=True, squeeze=False)).ravel()
    for ax, k in zip(axes, names):
        for j, (label, p) in enumerate(pts):
            y_col = "objective_db" if "objective_db" in p.columns else "oaspl_worst_db"
            x, y = p[k].to_numpy(float), p[y_col].to_numpy(float)
            ax.scatter(x, y, s=6, color=f"C{j}", alpha=0.5, label=label)
            i = int(np.nanargmax(y)) if np.isfinite(y).any() else None
            if i is not None:
                ax.scatter([x[i]], [y[i]], s=40, marker="*", color=f"C{j}")
        ax.set(xlabel=f"{k} [{FIELD_BY_NAME[k].unit}]")
        ax.grid(alpha=0.3)
    for ax in axes[len(names):]:
        ax.set_visible(False)
    what = parse_objective(designs[0][1].get("installation", {}).get("objective", "oaspl"))
    axes[0].set_ylabel("OASPL proxy, worse attractor [dB(A)]" if what.bands is None else
                       f"{what.label} [dB(A)]")
    axes[0].legend(fontsize=7)
    fig.suptitle("the physics over the installation (stars: each design's worst)", fontsize=10)
    fig.savefig(path, dpi=110)
    return True


__all__ = ["installation_section"]
