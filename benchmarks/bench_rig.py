"""The virtual test rig against the exact linear analysis and against the reference
integrator (issue #25), in one run:

1. the nominal at 0, 40 and 80 degC, ripple on, ramps Hopf+-1.5 L/min at 1, 0.5, 0.25
   L/min per s: onset (down) and quench (up) against the exact Hopf flow (between them, or
   both within 0.3 L/min) and the gap shrinking as the rate halves;
2. the hysteresis width in the slow limit (halving the rate until it moves < 0.1 L/min) of a
   bistable design of the default space (a subcritical Hopf: hard-excited rows of the
   dataset) against the nominal (its width keeps falling towards 0: supercritical);
3. fast against reference on 5 designs: ripple-on ramps (Hopf+2 -> Hopf-1 L/min and back at
   3 L/min per s):
   onset and quench within 0.3 L/min; ripple-off: the quench (the onset is a delayed
   bifurcation round-off sets); the step 0 -> 7 L/min: overshoot within 5 pp, settling
   within 10 %; and the cost of each per simulated second (the reference only on these
   short ramps: it needs seconds per valve-second).

    python benchmarks/bench_rig.py [--quick]
"""

from __future__ import annotations

import argparse
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from rom import Design
from studies.rig.procedures import hopf_flows, hysteresis_slow_limit, ramp, step

# A design of the default space with a subcritical Hopf (hard-excited in the dataset: the
# released run keeps a 1.2 mm orbit at margin +0.01).
BISTABLE = Design(orifice_diameter_mm=2.924, seat_diameter_mm=5.9606,
                  cone_half_angle_deg=41.2083, spool_diameter_mm=9.9688, spool_mass_g=9.7672,
                  spring_rate_n_per_mm=9.1289, spring_preload_mm=3.6259,
                  max_stroke_mm=1.2691, radial_clearance_um=5.5379, guide_length_mm=6.8861,
                  damping_length_mm=8.3677, inlet_volume_cm3=8.9098, tank_pressure_mpa=0.5876,
                  fluid_temp_c=2.6955, bulk_modulus_mpa=1316.4491, ripple_pct=2.6809,
                  ripple_freq_hz=400.2302)
SET = [Design(fluid_temp_c=40.0), Design(orifice_diameter_mm=2.0, fluid_temp_c=40.0),
       Design(orifice_diameter_mm=2.2, fluid_temp_c=40.0), Design(fluid_temp_c=0.0),
       BISTABLE]


def part1(rates) -> bool:
    ok = True
    print("1. the nominal on ramps Hopf+-1.5 L/min, ripple on")
    for temp in (0.0, 40.0, 80.0):
        d = Design(fluid_temp_c=temp)
        hopf = hopf_flows(d)[-1]
        gaps = []
        for rate in rates:
            f = ramp(d, hopf + 1.5, hopf - 1.5, rate).figures.iloc[0]
            between = f["onset_lpm"] <= hopf <= f["quench_lpm"]
            close = abs(f["onset_lpm"] - hopf) <= 0.3 and abs(f["quench_lpm"] - hopf) <= 0.3
            gaps.append(max(abs(f["onset_lpm"] - hopf), abs(f["quench_lpm"] - hopf)))
            ok &= between or close
            print(f"   {temp:4.0f} degC, {rate:5.3g} L/min/s: Hopf {hopf:.2f}, onset "
                  f"{f['onset_lpm']:.2f}, quench {f['quench_lpm']:.2f} L/min "
                  f"({'between' if between else 'within 0.3' if close else 'OUTSIDE'})")
        shrinking = all(b < a for a, b in zip(gaps, gaps[1:]))
        ok &= shrinking
        verdict = "shrinks" if shrinking else "DOES NOT shrink"
        print(f"   {temp:4.0f} degC: largest gap to Hopf "
              + " -> ".join(f"{g:.2f}" for g in gaps) + f" L/min ({verdict})")
    return ok


def part2(max_halvings: int) -> bool:
    print("2. the hysteresis width in the slow limit (rate halved until it moves < 0.1)")
    rows = {}
    for label, d in (("bistable", BISTABLE), ("nominal 40 degC", Design(fluid_temp_c=40.0))):
        hopf = hopf_flows(d)[-1]
        r = hysteresis_slow_limit(d, hopf + 2.0, hopf - 2.0, 1.0, max_halvings=max_halvings)
        rows[label] = r
        print(f"   {label}: Hopf {hopf:.2f} L/min; width "
              + " -> ".join(f"{w:.2f} ({q:g})" for w, q in zip(r["width_lpm"],
                                                                r["rate_lpm_per_s"]))
              + f" L/min (L/min per s); converged: {bool(r['converged'].iloc[-1])}")
    b, n = rows["bistable"]["width_lpm"].iloc[-1], rows["nominal 40 degC"]["width_lpm"]
    print(f"   bistable width in the slow limit {b:.2f} L/min; the nominal's falls with every "
          f"halving ({n.iloc[0]:.2f} -> {n.iloc[-1]:.2f}): no hysteresis in the limit")
    return b > 0.5 and bool((np.diff(n.to_numpy()) < 0).all())


def _ramp_pair(args):
    d, ripple, method = args
    hopf = hopf_flows(d)[-1]
    t = time.perf_counter()
    f = ramp(d, hopf + 2.0, hopf - 1.0, 3.0, ripple=ripple, method=method).figures.iloc[0]
    return f["onset_lpm"], f["quench_lpm"], time.perf_counter() - t


def _agree(a: float, b: float, tol: float = 0.3) -> bool:
    """Within tol, or neither found (NaN both)."""
    return bool(abs(a - b) <= tol) or (np.isnan(a) and np.isnan(b))


def part3() -> bool:
    print("3. fast against reference, 5 designs (ramps Hopf+2 -> Hopf-1 L/min and back at "
          "3 L/min/s)")
    ok = True
    jobs = [(d, rip, m) for d in SET for rip in (True, False) for m in ("fast", "reference")]
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as ex:
        res = dict(zip([(i, rip, m) for i in range(len(SET)) for rip in (True, False)
                        for m in ("fast", "reference")], ex.map(_ramp_pair, jobs)))
    cost = {"fast": 0.0, "reference": 0.0}
    for i in range(len(SET)):
        for rip in (True, False):
            fo, fq, tf = res[(i, rip, "fast")]
            ro, rq, tr = res[(i, rip, "reference")]
            cost["fast"] += tf
            cost["reference"] += tr
            good = _agree(fq, rq) and (_agree(fo, ro) or not rip)
            ok &= good
            print(f"   design {i}, ripple {'on ' if rip else 'off'}: onset fast {fo:.2f} / ref "
                  f"{ro:.2f}, quench fast {fq:.2f} / ref {rq:.2f} L/min"
                  f"{'' if rip else ' (onset not compared)'}: {'ok' if good else 'OFF'}")
    fast = step(SET, 0.0, 7.0).figures
    ref = step(SET, 0.0, 7.0, method="reference").figures
    over = (fast["overshoot_pct"] - ref["overshoot_pct"]).abs()
    both = fast["settled"] & ref["settled"]
    settle = ((fast["settling_ms"] - ref["settling_ms"]).abs() / ref["settling_ms"])[both]
    ok &= over.max() <= 5 and (settle.max() <= 0.1 if both.any() else True)
    print(f"   step 0 -> 7 L/min: overshoot |fast - ref| max {over.max():.2f} pp; settling "
          f"max {settle.max():.1%} on {int(both.sum())} settled designs; settled verdicts "
          f"agree on {(fast['settled'] == ref['settled']).mean():.0%}")
    valve_s = len(SET) * 2 * 2.0  # ten ramps of 2 s each per integrator (3 L/min/s, 6 L/min)
    print(f"   cost per simulated second (one design): fast {cost['fast'] / valve_s:.3f} s, "
          f"reference {cost['reference'] / valve_s:.2f} s "
          f"({cost['reference'] / cost['fast']:.0f}x)")
    return ok


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="two rates, two halvings")
    a, _ = ap.parse_known_args()
    t0 = time.perf_counter()
    ok1 = part1((1.0, 0.5) if a.quick else (1.0, 0.5, 0.25))
    ok2 = part2(2 if a.quick else 4)
    ok3 = part3()
    print(f"gates: Hopf bracketing {'PASS' if ok1 else 'FAIL'}, hysteresis "
          f"{'PASS' if ok2 else 'FAIL'}, fast vs reference {'PASS' if ok3 else 'FAIL'} "
          f"({time.perf_counter() - t0:.0f} s)")
    return 0 if ok1 and ok2 and ok3 else 1


if __name__ == "__main__":
    raise SystemExit(main())
