"""The price of robustness, and whether the robust answer is near the best (issue "robust
design for the installation"):

1. the robust search (the default [installation]: the trained ranges) and the search for one
   fixed installation (the nominal's: V1 8 cm3, E 1400 MPa, tank 0.5 MPa, ripple 2 % at
   600 Hz), each verified like `poppet search`;
2. their recommendations, the nominal and the 2.5 mm valve on the same random installations
   of the default box (with [tolerances] draws and random operating points), on the physics:
   the worst noise, which installation is worst, and the noise against each installation
   variable (plots/noise_vs_installation.png beside the printed table);
3. an independent optimizer (scipy's differential evolution) with at least 10x the search's
   surrogate budget on the same robust objective and constraints, its best verified by the
   physics like the search's candidates;
4. what the search's 24-installation inner grid misses against a 240-installation grid, on
   the surrogate.

    python benchmarks/bench_robust.py [--samples 64] [--de-factor 10] [--seed 0]

Needs a champion (`make train`). Minutes: the two searches, the evolution, the physics.
"""
import argparse
import os
import tempfile
import time

import numpy as np
import pandas as pd
from champion import champion_or_skip

from rom import Design
from studies.search.adversary import adversarial_worst
from studies.search.config import SearchConfig
from studies.search.problem import PENALTY_DB
from studies.search.runner import make_problem, optimize
from studies.search.verify import verify_physics
from studies.spec import SpecConfig

NOMINAL_INSTALLATION = {"inlet_volume_cm3": [8.0], "bulk_modulus_mpa": [1400.0],
                        "tank_pressure_mpa": [0.5], "ripple_pct": [2.0],
                        "ripple_freq_hz": [600.0]}


def _search(wb, installation, study):
    from studies.search.result import SearchInfeasible

    t0 = time.perf_counter()
    try:
        r = optimize(wb, study=study, installation=installation, write=False)
    except SearchInfeasible as exc:
        r = exc.result
    return r, time.perf_counter() - t0


def _same_samples(designs: dict, problem, n: int, seed: int) -> pd.DataFrame:
    """Every design at the same n installations x operating points (tolerance draws per
    design), on the physics."""
    from rom.evaluation import evaluate
    from studies.search.adversary import _random_samples, _tolerant

    pts = _random_samples(problem, n, seed)
    frames = [_tolerant(d.to_dict(), pts, problem, seed).assign(design=label)
              for label, d in designs.items()]
    both = pd.concat(frames, ignore_index=True)
    rows = evaluate(both.drop(columns="design"))
    rows["design"] = both["design"].to_numpy()
    return rows


def _table(rows: pd.DataFrame, box) -> pd.DataFrame:
    out = []
    nominal = rows[rows["design"] == "nominal 1.8 mm"]["oaspl_worst_db"].max()
    for label, r in rows.groupby("design", sort=False):
        i = r["oaspl_worst_db"].idxmax()
        w = r.loc[i]
        out.append({"design": label, "worst dB": round(float(w["oaspl_worst_db"]), 1),
                    "under the nominal dB": round(float(nominal - w["oaspl_worst_db"]), 1),
                    "p95 dB": round(float(np.nanpercentile(r["oaspl_worst_db"], 95)), 1),
                    "worst at": ", ".join(f"{k} {w[k]:.3g}" for k in
                                          box.names + ["flow_lpm", "fluid_temp_c"]),
                    "hard-excited": int(r["hard_excited"].fillna(False).astype(bool).sum()),
                    "failed": int((r["status"] != "ok").sum())})
    return pd.DataFrame(out)


def _plot(rows: pd.DataFrame, box, path) -> None:
    from matplotlib.figure import Figure

    names = box.names + ["flow_lpm", "fluid_temp_c"]
    fig = Figure(figsize=(3.4 * 4, 3.0 * 2), layout="constrained")
    axes = fig.subplots(2, 4, sharey=True).ravel()
    for ax, k in zip(axes, names):
        for j, (label, r) in enumerate(rows.groupby("design", sort=False)):
            ax.scatter(r[k], r["oaspl_worst_db"], s=7, alpha=0.6, color=f"C{j}", label=label)
        ax.set(xlabel=k)
        ax.grid(alpha=0.3)
    for ax in axes[len(names):]:
        ax.set_visible(False)
    axes[0].set_ylabel("OASPL proxy, worse attractor [dB(A)]")
    axes[0].legend(fontsize=7)
    fig.savefig(path, dpi=110)


def _binding(rows: pd.DataFrame, box) -> pd.DataFrame:
    """Which installation variable binds: the worst noise in each quarter of its range (the
    samples' other variables random); the one whose worst moves most binds."""
    out = []
    for k in box.names:
        lo, hi = box.ranges[k]
        q = np.clip(((rows[k] - lo) / (hi - lo) * 4).astype(int), 0, 3)
        worst = rows.groupby(q)["oaspl_worst_db"].max().reindex(range(4))
        out.append({"variable": k, **{f"quarter {i + 1} worst dB": round(float(worst[i]), 1)
                                      for i in range(4)},
                    "spread dB": round(float(worst.max() - worst.min()), 1)})
    t = pd.DataFrame(out).sort_values("spread dB", ascending=False)
    print("which installation variable binds (robust recommendation, worst noise per quarter "
          "of each range):")
    return t


def _narrowed(wb, a, v1):
    """The robust search for a customer whose inlet volume lies in v1, against the nominal
    on the same random installations of that narrowed box."""
    inst = {"inlet_volume_cm3": v1}
    r, t = _search(wb, inst, f"narrow-{v1[0]:g}-{v1[1]:g}")
    print(f"narrowed installation (inlet volume {v1[0]:g}-{v1[1]:g} cm3): {t:.0f} s; "
          f"{r.message}")
    if r.recommended is None:
        return
    problem = make_problem(wb, SearchConfig(), SpecConfig(), installation=inst)
    rows = _same_samples({"nominal 1.8 mm": Design(), "narrowed robust": r.recommended},
                         problem, a.samples, a.seed + 7)
    print(_table(rows, problem.box).to_string(index=False))


def _evolution(wb, problem, budget: int, seed: int):
    """scipy's differential evolution on the search's objective (the risk over the inner
    installations on the surrogate), constraints as a penalty; returns (geometry, predicted
    objective, evaluations)."""
    from scipy.optimize import differential_evolution

    names = list(problem.sc.parameters)
    bounds = [problem.bounds[p] for p in names]
    calls = {"n": 0}
    seen = []

    def f(x):
        x = np.atleast_2d(x.T) if x.ndim == 2 else x[None, :]
        g = pd.DataFrame(x, columns=names)
        s = problem.score(wb, g)
        calls["n"] += len(g)
        viol = problem.constraints(s).clip(lower=0).sum(axis=1).to_numpy()
        obj = np.where(viol > 0, PENALTY_DB + 100 * viol, s["objective_db"].to_numpy())
        seen.append(g.assign(objective_db=obj, feasible=viol == 0))
        return obj

    pop = 15
    gens = max(1, int(np.ceil(budget / (pop * len(names)))) - 1)
    res = differential_evolution(f, bounds, popsize=pop, maxiter=gens, seed=seed, tol=0,
                                 vectorized=True, updating="deferred", polish=False,
                                 init="latinhypercube")
    return pd.concat(seen, ignore_index=True), float(res.fun), calls["n"]


def _inner_grid_miss(wb, problem, designs: pd.DataFrame) -> tuple[float, float]:
    from studies.common import at_points
    from studies.search.objective import parse_objective

    full = problem.box.grid({"inlet_volume_cm3": (0, 1 / 3, 2 / 3, 1),
                             "bulk_modulus_mpa": (0, 0.5, 1), "ripple_pct": (0, 1),
                             "tank_pressure_mpa": (0, 1),
                             "ripple_freq_hz": (0, 0.25, 0.5, 0.75, 1)})
    obj = parse_objective("oaspl")

    def worst(inst):
        ops = problem.sc.envelope.steady_points()
        pts = ops.loc[ops.index.repeat(len(inst))].reset_index(drop=True).join(
            pd.concat([inst] * len(ops), ignore_index=True))
        frame = at_points(designs, pts).drop(columns="design_index")
        v = obj.from_prediction(obj.predicted(wb, frame), wb)
        return v.reshape(len(designs), -1).max(axis=1)

    miss = worst(full) - worst(problem.inner)
    return float(np.mean(miss)), float(np.max(miss))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=64)
    ap.add_argument("--de-factor", type=float, default=20.0)
    ap.add_argument("--narrow", default="4,8", help="a narrowed inlet volume range LO,HI "
                    "[cm3] for the second comparison ('' skips it)")
    ap.add_argument("--seed", type=int, default=0)
    a, _ = ap.parse_known_args()
    wb = champion_or_skip()
    if wb is None:
        return 0
    folder = tempfile.mkdtemp(prefix="bench-robust-")
    os.environ["ARTIFACTS_DIR"] = folder
    robust, t_r = _search(wb, None, "robust")
    fixed, t_f = _search(wb, NOMINAL_INSTALLATION, "fixed")
    print(f"robust search: {t_r:.0f} s; {robust.message}\n")
    print(f"fixed-installation search: {t_f:.0f} s; {fixed.message}\n")
    problem = make_problem(wb, SearchConfig(), SpecConfig(), installation=None)
    designs = {"nominal 1.8 mm": Design(), "2.5 mm": Design(orifice_diameter_mm=2.5)}
    if robust.recommended is not None:
        designs["robust recommendation"] = robust.recommended
    if fixed.recommended is not None:
        designs["best for the nominal installation"] = fixed.recommended
    rows = _same_samples(designs, problem, a.samples, a.seed + 7)
    print(f"price of robustness: {a.samples} random installations of "
          f"{problem.box.describe()} with tolerances and operating points, the same for "
          "every design (physics, fast integrator)")
    table = _table(rows, problem.box)
    found = adversarial_worst(wb, pd.DataFrame([d.to_dict() for d in designs.values()]),
                              problem, 0, "", a.seed)
    table["worst over the box (adversarial) dB"] = [
        None if f["worst_db"] is None else round(f["worst_db"], 1) for f in found]
    table["adversarial worst at"] = [", ".join(f"{k} {v:.3g}" for k, v in f["worst_at"].items())
                                     for f in found]
    print(table.to_string(index=False))
    _plot(rows, problem.box, os.path.join(folder, "noise_vs_installation.png"))
    print(f"  plot: {folder}/noise_vs_installation.png")
    if "robust recommendation" in designs:
        print(_binding(rows[rows["design"] == "robust recommendation"], problem.box)
              .to_string(index=False))
    if a.narrow:
        _narrowed(wb, a, [float(v) for v in a.narrow.split(",")])
    print()
    budget = int(a.de_factor * (problem.sc.n_trials + problem.sc.prescreen_scored))
    t0 = time.perf_counter()
    seen, pred, n = _evolution(wb, problem, budget, a.seed)
    t_de = time.perf_counter() - t0
    # its best verified like the search's: the top distinct predicted-feasible points, the
    # envelope, the spec and the opening transient, then the worst case over the installation
    from studies.search.runner import distinct_top

    pool = seen[seen["feasible"]].sort_values("objective_db")
    top = distinct_top(pool, problem.sc, problem.bounds, problem.sc.top_k)
    figs, _ = verify_physics(problem.designs(top), problem)
    ok = [i for i, f in enumerate(figs) if f["feasible"]]
    rec = (robust.verified or {}).get("installation", {}).get("worst_db")
    ratio = n / max(budget / a.de_factor, 1)
    print(f"differential evolution: {n} surrogate evaluations ({ratio:.1f}x the search's) in "
          f"{t_de:.0f} s; best predicted {pred:.1f} dB; of its {len(top)} best distinct, "
          f"{len(ok)} verified in spec")
    if ok:
        found = adversarial_worst(wb, problem.designs(top.iloc[ok]), problem,
                                  problem.sc.robustness_samples, "", problem.sc.seed)
        best = min(range(len(ok)), key=lambda j: (found[j]["hard_excited"] > 0,
                                                  found[j]["worst_db"] or 1e9))
        w = found[best]
        print(f"  its best in spec: worst over the installation {w['worst_db']:.1f} dB at "
              f"{w['worst_at']} (hard-excited {w['hard_excited']}); predicted "
              f"{top['objective_db'].iloc[ok[best]]:.1f} dB")
        if rec is not None and w["worst_db"] is not None:
            print(f"search's recommendation: {rec:.1f} dB over the installation; evolution - "
                  f"search = {w['worst_db'] - rec:+.1f} dB (aim: no design > 1 dB quieter)")
    mean, most = _inner_grid_miss(wb, problem, problem.designs(pd.DataFrame(
        [c["design"] for c in robust.candidates])))
    print(f"the search's 24-installation inner grid against a 240-installation grid, on the "
          f"surrogate, over its {len(robust.candidates)} candidates: misses the worst by "
          f"{mean:.2f} dB on average, {most:.2f} dB at most")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
