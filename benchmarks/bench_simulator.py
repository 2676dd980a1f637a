"""Fast (batched ROS34PW2, free steps) against reference (scipy LSODA) on the same seeded designs,
in one run; the previous fast integrator (ROS2 on the output grid) timed on the same batch.

Prints designs/s of each and their ratio, the accuracy figures of issue 3 (self_excited
verdicts, OASPL proxy within 1.0 dB on self-excited designs and 0.5 dB on the others, x_pp
within 3 % or 0.005 mm), the same for the fast simulator at half its step, and the batched
linear analysis (designs/s for 100,000 designs, agreement with linear_stability).

Each design's own conditioning is measured too (fast runs with the flow moved by 1e-10): a
chattering design can be chaotic, and then no solver reproduces another's OASPL to 1 dB. The
figures are printed for all designs and for the well-conditioned ones; for the chaotic ones the
check is that the reference lies inside the design's own spread (plus the tolerance).

    python benchmarks/bench_simulator.py [--n-ref 64] [--batch 1024] [--seed 7]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd

from data_gen.sampling import sample_designs
from rom import Design, evaluate, linear_stability
from rom.batch import prepare
from rom.config import load_config
from rom.design import DESIGN_COLUMNS
from rom.physics.equilibrium import solve_equilibrium
from rom.physics.stability import linearize
from rom.solvers import integrate_fast, refined_options, rest_state
from rom.solvers.fast import (
    FAST_MAX_SUBSTEPS,
    FAST_MIN_SUBSTEPS,
    FAST_TOL,
    FREE_MAX_STEP_SAMPLES,
    FREE_MAX_SUBSTEPS,
    FREE_TOL,
)


def bench_set(n: int, seed: int) -> pd.DataFrame:
    space = load_config().space
    lhs = sample_designs(space, n, seed, "bench")[list(DESIGN_COLUMNS)]
    paper = pd.DataFrame([Design(orifice_diameter_mm=d).to_dict() for d in (1.8, 2.0, 2.2, 2.5)])
    return pd.concat([paper, lhs], ignore_index=True)


def sensitivity(designs: pd.DataFrame, base: pd.DataFrame, rel: float = 1e-10) -> dict:
    """Range of the fast outputs (`base`: those of `designs` as they are) when the supply flow
    moves by +-rel and +-2 rel: the design's own conditioning. A chattering design can be
    chaotic: its OASPL over the 0.1 s window then moves by about 1 dB under a 1e-12 change of
    anything, whichever solver runs it."""
    runs = [base]
    for k in (-2, -1, 1, 2):
        d = designs.copy()
        d["flow_lpm"] = d["flow_lpm"] * (1 + k * rel)
        runs.append(evaluate(d, hard_excitation=False))
    out = {}
    for c in ("oaspl_proxy_db", "x_pp_mm"):
        v = np.stack([r[c].to_numpy(dtype=float) for r in runs])
        out[c] = (v.min(axis=0), v.max(axis=0))
    return out


def compare(ref: pd.DataFrame, fast: pd.DataFrame, label: str, sens: dict) -> dict:
    ok = (ref["status"] == "ok") & (fast["status"] == "ok")
    se_ref = ref["self_excited"].astype(bool)
    verdict = (se_ref == fast["self_excited"].astype(bool))[ok]
    d_db = (fast["oaspl_proxy_db"] - ref["oaspl_proxy_db"]).abs()
    tol_db = pd.Series(np.where(se_ref, 1.0, 0.5), index=ref.index)
    dx = (fast["x_pp_mm"] - ref["x_pp_mm"]).abs()
    tol_x = np.maximum(0.03 * ref["x_pp_mm"], 0.005)
    db_ok, x_ok = d_db <= tol_db, dx <= tol_x
    lo_db, hi_db = sens["oaspl_proxy_db"]
    lo_x, hi_x = sens["x_pp_mm"]
    chaotic = pd.Series((hi_db - lo_db > tol_db) | (hi_x - lo_x > tol_x), index=ref.index)
    r_db, r_x = ref["oaspl_proxy_db"], ref["x_pp_mm"]
    in_spread = ((r_db >= lo_db - tol_db) & (r_db <= hi_db + tol_db)
                 & (r_x >= lo_x - tol_x) & (r_x <= hi_x + tol_x))
    well = ok & ~chaotic
    out = {
        "designs compared": int(ok.sum()),
        "self_excited verdicts equal": f"{int(verdict.sum())}/{len(verdict)}",
        "OASPL max |diff| self-excited [dB]": float(d_db[ok & se_ref].max()) if (ok & se_ref).any()
        else float("nan"),
        "OASPL max |diff| others [dB]": float(d_db[ok & ~se_ref].max()),
        "OASPL within tolerance": f"{int(db_ok[ok].sum())}/{int(ok.sum())}",
        "x_pp within 3 % or 0.005 mm": f"{int(x_ok[ok].sum())}/{int(ok.sum())}",
        "well-conditioned designs": int(well.sum()),
        "  OASPL and x_pp within tolerance": f"{int((db_ok & x_ok)[well].sum())}/{int(well.sum())}",
        "  OASPL max |diff| self-excited [dB]": float(d_db[well & se_ref].max())
        if (well & se_ref).any() else float("nan"),
        "chaotic designs (own spread > tolerance)": int((ok & chaotic).sum()),
        "  other side inside own spread +- tol": f"{int(in_spread[ok & chaotic].sum())}/"
                                                 f"{int((ok & chaotic).sum())}",
    }
    print(f"\n{label}")
    for k, v in out.items():
        print(f"  {k:42s} {v:.3f}" if isinstance(v, float) else f"  {k:42s} {v}")
    worst = (d_db[ok] / tol_db[ok]).sort_values(ascending=False).index[:3]
    cols = ["orifice_diameter_mm", "flow_lpm", "stability_margin"]
    print("  worst OASPL cases:")
    for i in worst:
        print(f"    {ref.loc[i, cols].round(3).to_dict()} ref {r_db[i]:.2f} "
              f"fast {fast.loc[i, 'oaspl_proxy_db']:.2f} (own spread {lo_db[i]:.2f}.."
              f"{hi_db[i]:.2f}) x_pp ref {r_x[i]:.3f} fast {fast.loc[i, 'x_pp_mm']:.3f} "
              f"self_excited {bool(se_ref[i])}")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n-ref", type=int, default=64, help="LHS designs run by both methods")
    ap.add_argument("--batch", type=int, default=1024, help="fast batch size (>= n-ref + 4)")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--skip-half-step", action="store_true")
    a = ap.parse_args(argv)
    common = bench_set(a.n_ref, a.seed)
    n_common = len(common)
    filler = sample_designs(load_config().space, max(a.batch - n_common, 0), a.seed + 1,
                            "fill", optimization=None)[list(DESIGN_COLUMNS)]
    batch = pd.concat([common, filler], ignore_index=True)

    for stepping in ("ros34pw2", "ros2"):  # compile (or load from numba's cache) untimed
        evaluate(batch.iloc[:2], hard_excitation=False, solver_options={"stepping": stepping})
    t0 = time.perf_counter()
    fast = evaluate(batch, method="fast", hard_excitation=False)
    t_fast = time.perf_counter() - t0
    t0 = time.perf_counter()
    old = evaluate(batch, method="fast", hard_excitation=False,
                   solver_options={"stepping": "ros2"})
    t_old = time.perf_counter() - t0
    t0 = time.perf_counter()
    ref = evaluate(common, method="reference", hard_excitation=False)
    t_ref = time.perf_counter() - t0
    r_fast, r_ref, r_old = len(batch) / t_fast, n_common / t_ref, len(batch) / t_old
    print(f"fast      : {len(batch)} designs in {t_fast:.1f} s -> {r_fast:.2f} designs/s "
          f"(ROS34PW2, free steps {1e6 / 50e3 / FREE_MAX_SUBSTEPS:.3g}-"
          f"{FREE_MAX_STEP_SAMPLES * 20:g} us, tol {FREE_TOL:g})")
    print(f"previous  : {len(batch)} designs in {t_old:.1f} s -> {r_old:.2f} designs/s "
          f"(ROS2, {FAST_MIN_SUBSTEPS}..{FAST_MAX_SUBSTEPS} steps per 20 us sample, tol "
          f"{FAST_TOL:g}); fast/previous {r_fast / r_old:.2f}x")
    print(f"reference : {n_common} designs in {t_ref:.1f} s -> {r_ref:.3f} designs/s "
          f"({t_ref / n_common:.2f} s per design)")
    print(f"ratio fast/reference: {r_fast / r_ref:.0f}x")
    se = ref["self_excited"].astype(bool)
    print(f"(reference set: {int(se.sum())} self-excited of {n_common})")
    p_common = prepare(common).params
    se_fast = fast["self_excited"].iloc[:n_common].astype(bool).to_numpy()
    for label, stepping in (("fast", "ros34pw2"), ("previous", "ros2")):
        forced = integrate_fast(p_common, rest_state(p_common), 0.0, 0.2, 50_000.0,
                                record_from=0.1, stepping=stepping)
        print(f"  {label}: steps per sample over the forced run: mean {forced.steps.mean():.2f} "
              f"(self-excited {forced.steps[se_fast].mean():.2f}, others "
              f"{forced.steps[~se_fast].mean():.2f})")
    old_c = old.iloc[:n_common].reset_index(drop=True)
    t0 = time.perf_counter()
    one = evaluate(common, solver_options={"threads": 1}, hard_excitation=False)
    t_one = time.perf_counter() - t0
    print(f"fast on one thread: {n_common} designs in {t_one:.1f} s -> {n_common / t_one:.2f} "
          f"designs/s, ratio {n_common / t_one / r_ref:.0f}x (the reference uses one core)")
    fast_c = fast.iloc[:n_common].reset_index(drop=True)
    assert np.allclose(one["oaspl_proxy_db"], fast_c["oaspl_proxy_db"], equal_nan=True)
    t0 = time.perf_counter()
    sens = sensitivity(common, fast_c)
    print(f"\nconditioning: fast runs with the flow moved by +-1e-10 and +-2e-10 "
          f"({time.perf_counter() - t0:.1f} s)")
    compare(ref, fast_c, "fast against reference", sens)
    compare(ref, old_c, "previous (ROS2 on the grid) against reference", sens)
    if not a.skip_half_step:
        t0 = time.perf_counter()
        half = evaluate(common, solver_options=refined_options(), hard_excitation=False)
        print(f"\nfast at half step: {time.perf_counter() - t0:.1f} s for {n_common} designs")
        compare(fast_c, half, "fast at half the step against fast (step halving)", sens)
        compare(ref, half, "fast at half the step against reference", sens)

    space = load_config().space
    big = sample_designs(space, 1000, a.seed + 2, "lin").sample(100_000, replace=True,
                                                                random_state=0)
    p = prepare(big).params
    walls = []
    for _ in range(3):
        t0 = time.perf_counter()
        lin = linearize(p)
        walls.append(time.perf_counter() - t0)
    t_lin = float(np.median(walls))
    print(f"\nbatched linear analysis: 100,000 designs in {t_lin:.2f} s (median of 3, first "
          f"{walls[0]:.2f} s) -> {1e5 / t_lin:,.0f} designs/s (equilibrium + Jacobian + "
          f"eigenvalues)")
    ref_eq = linearize(p, solve_equilibrium(p, compiled=False))
    print(f"  agreement with the numpy equilibrium (the definition): max |d margin| "
          f"{np.nanmax(np.abs(ref_eq.margin - lin.margin)):.2e}")
    idx = np.random.default_rng(0).choice(len(big), 200, replace=False)
    singles = [linear_stability(Design.from_dict(big.iloc[i][list(DESIGN_COLUMNS)].to_dict()))
               .margin for i in idx]
    err = np.max(np.abs(np.array(singles) - lin.margin[idx]))
    print(f"  agreement with linear_stability one at a time (200 designs): max |d margin| "
          f"{err:.2e}")


if __name__ == "__main__":
    main()
