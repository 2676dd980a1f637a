"""Continuation against the runs that find the same things by waiting:

- the nominal at 40 degC: its Hopf flow (the exact linearization's, 6.64 L/min) and the
  first Lyapunov coefficient's verdict (the rig finds no hysteresis once its ramps are slow);
- the rig's bistable design (bench_rig.BISTABLE): its Hopf's criticality, and the branch of
  unstable cycles followed from it until it reaches the stops, against the slow ramps'
  quench (10.2 L/min at 0.125 L/min/s: benchmarks/bench_rig.py), with the wall time of each.

    python benchmarks/bench_continuation.py
"""

from __future__ import annotations

import time

from bench_rig import BISTABLE

from rom import Design
from rom.dynamics import bifurcation

RIG_QUENCH_LPM = 10.2  # the ramps' slow-limit quench of BISTABLE (bench_rig.py, 0.125 L/min/s)


def main() -> None:
    for label, design in (("nominal, 40 degC", Design(fluid_temp_c=40.0)),
                          ("bistable (rig)", BISTABLE)):
        t0 = time.perf_counter()
        r = bifurcation(design, 2.0, 12.0, steps=60)
        wall = time.perf_counter() - t0
        print(f"== {label}: {wall:.1f} s")
        print(r.special_points().to_string(index=False))
        orb = r.orbits()
        if len(orb):
            print(f"   {len(orb)} cycles; flow {orb['flow_lpm'].min():.3f}-"
                  f"{orb['flow_lpm'].max():.3f} L/min, x pp up to {orb['x_pp_mm'].max():.3f} "
                  f"mm, stable {int(orb['stable'].sum())}, grazing {int(orb['grazing'].sum())}")
        if label.startswith("bistable") and len(orb):
            print(f"   branch's largest flow {orb['flow_lpm'].max():.3f} L/min against the "
                  f"ramps' quench {RIG_QUENCH_LPM} L/min: "
                  f"{orb['flow_lpm'].max() - RIG_QUENCH_LPM:+.3f} L/min")


if __name__ == "__main__":
    main()
