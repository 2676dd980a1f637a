"""Continuation against the runs that find the same things by waiting, in one run:

1. the nominal at 40 degC and the rig's bistable design (bench_rig.BISTABLE): Hopf points,
   the first Lyapunov coefficient, the branches of cycles and the fold of cycles, with the
   wall time of each diagram;
2. the bistable design's stable cycles of the continuation at three flows against long runs
   released from the stroke limit (period and x peak-to-peak; target 1 %);
3. the fold against the halved ramps' quench (10.2 L/min at 0.125 L/min/s; target
   0.2 L/min), and the wall time of those ramps (ripple off, as the continuation);
4. the released runs of a full-fidelity batch against one continuation: what each costs per
   design;
5. designs of the default space: the continuation's bistable interval against a slow ramp.

    python benchmarks/bench_continuation.py           # about 10 minutes on 2 cores
"""

from __future__ import annotations

import time

import numpy as np
from bench_rig import BISTABLE

from rom import Design
from rom.dynamics import bifurcation
from rom.dynamics.settled import long_run_cycle
from rom.valves import valve_type

RIG_QUENCH_LPM = 10.2  # the ramps' slow-limit quench of BISTABLE (bench_rig.py, 0.125 L/min/s)


def diagrams() -> dict:
    out = {}
    for label, design in (("nominal, 40 degC", Design(fluid_temp_c=40.0)),
                          ("bistable (rig)", BISTABLE)):
        r = bifurcation(design, 2.0, 12.0, steps=40)
        out[label] = r
        print(f"== {label}: {r.seconds:.1f} s")
        print(r.special_points().to_string(index=False, float_format=lambda v: f"{v:.4f}"))
        if (interval := r.bistable_lpm()) is not None:
            a, b = interval
            print(f"   bistable interval (Hopf to fold): {a:.3f}-{b:.3f} L/min, "
                  f"{b - a:.3f} L/min wide")
    return out


def cycles_against_long_runs(r) -> bool:
    """Three stable cycles of the continuation against long runs at their flows."""
    valve = valve_type("poppet")
    orb = [o for br in r.settled for o in br if o.stable]
    picks = [orb[0], orb[len(orb) // 2], orb[-2]] if len(orb) >= 3 else orb
    ok = bool(picks)
    print("2. stable cycles of the continuation against long runs (0.3 s, released from the "
          "stroke limit, LSODA rtol 1e-9)")
    for o in picks:
        t0 = time.perf_counter()
        lr = long_run_cycle(valve, BISTABLE, o.flow_lpm)
        wall = time.perf_counter() - t0
        dp = abs(o.period_s / lr["period_s"] - 1)
        da = abs(o.x_pp_mm / lr["x_pp_mm"] - 1)
        ok &= dp < 0.01 and da < 0.01
        print(f"   {o.flow_lpm:.4f} L/min: period {o.period_s * 1e3:.5f} vs "
              f"{lr['period_s'] * 1e3:.5f} ms ({dp:.1e}), x pp {o.x_pp_mm:.4f} vs "
              f"{lr['x_pp_mm']:.4f} mm ({da:.1e}); the long run {wall:.1f} s")
    return ok


def fold_against_ramps(r) -> bool:
    from studies.rig.procedures import hysteresis_slow_limit

    fold = r.fold_lpm()
    h = r.hopf[-1].flow_lpm
    t0 = time.perf_counter()
    ramps = hysteresis_slow_limit(BISTABLE, h + 2.0, h - 2.0, 1.0, max_halvings=3,
                                  ripple=False)
    wall = time.perf_counter() - t0
    last = ramps.iloc[-1]
    print(f"3. fold of cycles {fold:.3f} L/min against the ramps' quench: "
          f"{RIG_QUENCH_LPM} L/min (bench_rig, ripple on); ripple off here: "
          + " -> ".join(f"{q:.3f} ({v:g})" for q, v in zip(ramps["quench_lpm"],
                                                            ramps["rate_lpm_per_s"]))
          + " L/min (L/min per s)")
    print(f"   cost: the continuation's diagram {r.seconds:.1f} s; the four ramps "
          f"{wall:.1f} s ({wall / r.seconds:.1f}x); onset {last['onset_lpm']:.3f} against "
          f"the Hopf {h:.3f} L/min")
    return fold is not None and abs(fold - RIG_QUENCH_LPM) <= 0.2


def released_cost(r) -> None:
    from rom import evaluate
    from rom.design import Design as D

    rng = np.random.default_rng(0)
    designs = [D(orifice_diameter_mm=float(a), flow_lpm=float(q))
               for a, q in zip(rng.uniform(1.5, 2.8, 200), rng.uniform(2, 12, 200))]
    cost = {}
    for hard in (False, True):
        evaluate(designs[:4], hard_excitation=hard)  # warm the kernels
        t0 = time.perf_counter()
        evaluate(designs, hard_excitation=hard)
        cost[hard] = (time.perf_counter() - t0) / len(designs)
    print(f"4. per design: a full-fidelity row {cost[True] * 1e3:.1f} ms, of which the released "
          f"runs {(cost[True] - cost[False]) * 1e3:.1f} ms; one continuation diagram "
          f"{r.seconds:.0f} s ({r.seconds / max(cost[True] - cost[False], 1e-9):.0f}x the "
          "released runs): the released runs stay as the dataset's and the search's answer to "
          "'bistable?'; the continuation is the analysis of one design")


def random_designs(n: int = 6, seed: int = 21) -> None:
    """Designs of the default space with a Hopf point in 2-12 L/min: the continuation's
    bistable interval (Hopf to fold) against a slow ramp (0.25 L/min/s, ripple off) over it."""
    from data_gen.config import DesignSpace
    from data_gen.sampling import sample_designs
    from studies.rig.procedures import ramp

    print(f"5. {n} designs of the default space (LHS seed {seed}) with a Hopf point: the "
          "continuation's interval against a ramp at 0.25 L/min/s, ripple off")
    frame = sample_designs(DesignSpace.parse(None), 10 * n, seed, "bench")
    done = 0
    for _, row in frame.iterrows():
        d = Design.from_dict({k: row[k] for k in Design().to_dict() if k in row})
        r = bifurcation(d, 2.0, 12.0, steps=30)
        if not r.hopf:
            continue
        h, fold = r.hopf[-1], r.fold_lpm()
        lo, hi = max(2.0, h.flow_lpm - 1.5), min(12.0, h.flow_lpm + 1.5)
        if fold is not None:
            lo, hi = max(2.0, min(lo, fold - 0.5)), min(12.0, max(hi, fold + 0.5))
        t0 = time.perf_counter()
        f = ramp(d, hi, lo, 0.25, ripple=False).figures.iloc[0]
        wall = time.perf_counter() - t0
        span = r.bistable_lpm()
        interval = "none" if span is None else f"{span[0]:.3f}-{span[1]:.3f}"
        print(f"   {row['sample_id']}: Hopf {h.flow_lpm:.3f} ({h.criticality}), bistable "
              f"{interval} L/min ({r.seconds:.0f} s) | ramp onset {f['onset_lpm']:.3f}, "
              f"quench {f['quench_lpm']:.3f} L/min ({wall:.0f} s)")
        done += 1
        if done >= n:
            break


def main() -> None:
    r = diagrams()
    ok = cycles_against_long_runs(r["bistable (rig)"])
    ok &= fold_against_ramps(r["bistable (rig)"])
    released_cost(r["bistable (rig)"])
    random_designs()
    print("PASS" if ok else "FAIL")


if __name__ == "__main__":
    main()
