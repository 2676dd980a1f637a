"""The exported FMU against the workbench, in full (tests/test_fmu.py is the short form):

- FMPy's validation of the model description;
- the opening step 0 -> 7 L/min at 40 degC, ripple off: overshoot, settling and the p_in
  trajectory's RMS error against the reference integrator (LSODA);
- the time-mean inlet pressure at 3, 7 and 11 L/min against the reference integrator's;
- the 2.5 mm valve's limit cycle at 7 L/min: frequency and x peak-to-peak;
- the FMU's size, its export time, and 0.1 s of valve time in FMPy (CVode) against
  rom.simulate (fast and reference), one design;
- the valve in a circuit: a pump feeding a hose (a 20 cm3 compliance) and a short laminar
  line into the FMU, integrated in plain Python through FMPy's FMU2Model, against
  `poppet rig staircase` of the design with the hose's volume added to its inlet volume
  (the lumped installation) at the same pump flows.

    python benchmarks/bench_fmu.py
"""

from __future__ import annotations

import ctypes
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from rom import Design
from rom.export import compare, export_fmu

LINE_VOLUME_M3 = 20e-6  # 20 cm3 of hose between the pump and the valve
LINE_BULK_PA = 1.4e9  # the fluid's (the design's bulk modulus)
LINE_R_PA_S_PER_M3 = 1e8  # laminar: 0.012 MPa at 7 L/min


def circuit(path, flows_lpm, dwell_s: float) -> pd.DataFrame:
    """Pump -> line volume -> laminar line -> the valve FMU: the steps' time-mean p_in over
    each dwell's second half."""
    from scipy.integrate import solve_ivp

    fmu, vr = compare.model_exchange_instance(path)
    x0 = np.zeros(5)
    fmu.getContinuousStates(x0.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), 5)
    rows, z = [], np.concatenate([x0, [x0[2]]])  # at rest, the line at tank pressure
    xs, dx = np.zeros(5), np.zeros(5)
    xs_p, dx_p = (a.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for a in (xs, dx))
    for k, q in enumerate(flows_lpm):
        def f(t, s, q=q):
            fmu.setTime(t)
            xs[:] = s[:5]
            fmu.setContinuousStates(xs_p, 5)
            q_line = (s[5] - s[2]) / LINE_R_PA_S_PER_M3
            fmu.setReal([vr["flow_lpm"]], [q_line * 60e3])
            fmu.getDerivatives(dx_p, 5)
            return np.concatenate([dx, [LINE_BULK_PA / LINE_VOLUME_M3 * (q / 60e3 - q_line)]])

        t0 = k * dwell_s
        t_eval = np.linspace(t0 + dwell_s / 2, t0 + dwell_s, 400)
        sol = solve_ivp(f, (t0, t0 + dwell_s), z, method="LSODA", t_eval=t_eval,
                        rtol=1e-7, atol=np.array([1e-9, 1e-6, 1.0, 1.0, 1.0, 1.0]),
                        max_step=2e-5)
        z = sol.y[:, -1]
        rows.append({"flow_lpm": q, "p_in_circuit_mpa": float(sol.y[2].mean() / 1e6),
                     "p_line_mpa": float(sol.y[5].mean() / 1e6),
                     "x_pp_circuit_mm": float(np.ptp(sol.y[0]) * 1e3)})
    fmu.terminate()
    fmu.freeInstance()
    return pd.DataFrame(rows)


def main() -> None:
    from fmpy.validation import validate_fmu

    from rom.simulate import simulate
    from rom.transient import flow_step
    from studies.rig.bench import rig_staircase

    tmp = Path(tempfile.mkdtemp(prefix="bench-fmu-"))
    d40 = Design(fluid_temp_c=40.0)
    t0 = time.perf_counter()
    path = export_fmu(d40, tmp / "nominal40.fmu")
    export_s = time.perf_counter() - t0
    print(f"FMU: {path.stat().st_size / 1024:.0f} kB, exported (C generated, compiled, "
          f"zipped) in {export_s:.2f} s")
    print(f"FMPy validation: {validate_fmu(str(path)) or 'no problems'}")
    step = compare.opening_step(path, d40)
    rows = [("opening overshoot [%]", step["overshoot_ref_pct"], step["overshoot_fmu_pct"],
             abs(step["overshoot_fmu_pct"] - step["overshoot_ref_pct"]), "<= 1 point"),
            ("opening settling [ms]", step["settling_ref_ms"], step["settling_fmu_ms"],
             abs(step["settling_fmu_ms"] / step["settling_ref_ms"] - 1), "<= 2 %"),
            ("p_in trajectory RMS / span", 0.0, step["rms_over_span"], step["rms_over_span"],
             "< 0.5 %")]
    for _, r in compare.steady(path, d40).iterrows():
        rows.append((f"time-mean p_in at {r['flow_lpm']:g} L/min [MPa]",
                     r["p_in_reference_mpa"], r["p_in_fmu_mpa"], r["rel_error"], "<= 0.1 %"))
    d25 = Design(orifice_diameter_mm=2.5)
    p25 = export_fmu(d25, tmp / "v25.fmu")
    lc = compare.limit_cycle(p25, d25)
    rows += [("2.5 mm limit cycle at 7 L/min: freq [Hz]", lc["freq_ref_hz"], lc["freq_fmu_hz"],
              abs(lc["freq_fmu_hz"] / lc["freq_ref_hz"] - 1), "<= 1 %"),
             ("2.5 mm limit cycle: x peak-to-peak [mm]", lc["x_pp_ref_mm"], lc["x_pp_fmu_mm"],
              abs(lc["x_pp_fmu_mm"] / lc["x_pp_ref_mm"] - 1), "<= 3 %")]
    pp = export_fmu(d40.replace(ripple_pct=0.0), tmp / "nominal40-pressure.fmu",
                    inlet="pressure")
    t, p1, _ = compare.host_volume_run(pp, d40.replace(ripple_pct=0.0),
                                       [(0.0, 0.0), (1e-3, 7.0), (0.1, 7.0)], 0.1)
    ref = flow_step(d40, 0.0, None, method="reference", fs_hz=compare.FS_HZ)
    p1_ref = ref.y[0][:, 2]
    rms = float(np.sqrt(np.mean((np.interp(ref.t, t, p1) - p1_ref) ** 2)) / np.ptp(p1_ref))
    rows.append(("pressure-inlet FMU behind a host volume: opening p_in RMS / span", 0.0,
                 rms, rms, "< 0.5 %"))
    table = pd.DataFrame(rows, columns=["check", "workbench reference", "FMU in FMPy",
                                        "difference", "target"])
    print(table.to_string(index=False, float_format=lambda v: f"{v:.6g}"))
    speed = {}
    for who, fn in (("FMPy CVode (FMU)", lambda: compare.fmu_run(path, 0.1, 7.0, rtol=1e-6)),
                    ("rom.simulate fast", lambda: simulate(d40, t_end_s=0.1)),
                    ("rom.simulate reference", lambda: simulate(d40, t_end_s=0.1,
                                                                method="reference"))):
        fn()  # warm (compiled kernels, the FMU's library)
        t0 = time.perf_counter()
        fn()
        speed[who] = time.perf_counter() - t0
    base = speed["FMPy CVode (FMU)"]
    print("0.1 s of valve time, one design: " + ", ".join(
        f"{k} {v * 1e3:.0f} ms ({v / base:.2f}x the FMU)" for k, v in speed.items()))
    flows = (3.0, 7.0, 11.0)
    c = circuit(path, flows, 0.3)
    lumped = d40.replace(inlet_volume_cm3=d40.inlet_volume_cm3 + LINE_VOLUME_M3 * 1e6)
    rig = rig_staircase([lumped], list(flows), dwell_s=0.3, ripple=True, write=False).figures
    c["p_in_rig_mpa"] = [float(rig[rig["flow_lpm"] == q]["p_in_mpa"].iloc[-1]) for q in flows]
    c["x_pp_rig_mm"] = [float(rig[rig["flow_lpm"] == q]["x_pp_mm"].iloc[-1]) for q in flows]
    print("In a circuit (pump -> 20 cm3 hose -> laminar line -> valve FMU) against "
          f"`poppet rig staircase` of the design at inlet_volume_cm3 = "
          f"{lumped.inlet_volume_cm3:g} (the hose lumped into the inlet chamber):")
    print(c.to_string(index=False, float_format=lambda v: f"{v:.4f}"))


def random_designs(n: int = 4, seed: int = 7) -> None:
    """Designs of the default space exported and run in FMPy against the reference
    integrator: the steady p_in at 3, 7 and 11 L/min and the opening overshoot."""
    from data_gen.config import DesignSpace
    from data_gen.sampling import sample_designs

    tmp = Path(tempfile.mkdtemp(prefix="bench-fmu-random-"))
    print(f"{n} designs of the default space (LHS seed {seed}), exported and run in FMPy:")
    for i, row in sample_designs(DesignSpace.parse(None), n, seed, "fmu").iterrows():
        d = Design.from_dict({k: row[k] for k in Design().to_dict() if k in row})
        path = export_fmu(d, tmp / f"r{i}.fmu")
        s = compare.steady(path, d, flows=(3.0, 7.0, 11.0), stop_s=0.2)
        o = compare.opening_step(path, d)
        print(f"   {row['sample_id']}: steady p_in worst {s['rel_error'].max():.1e} (<= 5e-3), "
              f"overshoot {o['overshoot_fmu_pct'] - o['overshoot_ref_pct']:+.2f} points "
              "(<= 3)")


if __name__ == "__main__":
    main()
    random_designs()
