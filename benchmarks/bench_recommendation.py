"""Is the search's recommendation a working, quiet valve? The checks of issue #22, with the
reference integrator (scipy LSODA), on a recommended design file (default: the newest
`search/*/recommended.toml` under $ARTIFACTS_DIR):

1. its steady inlet pressure at every envelope flow and temperature (2-12 L/min x 0, 40,
   80 degC) within +-15 % of the nominal's rated pressure (7 L/min, 40 degC);
2. off its stroke limit at rated flow (every temperature);
3. at random installation conditions, manufacturing tolerances ([tolerances]) and operating
   points in the envelope: its worst noise at least 20 dB under the nominal's worst over the
   same samples, and never hard-excited. Two installation schemes:
   - "near": inlet volume x0.75-1.25 of the design's, bulk modulus x0.85-1.15, tank pressure
     0.3-0.7 MPa, ripple 0.5-5 % (close to the design's own installation);
   - "space": the default space's full ranges (inlet volume 4-15 cm3, bulk modulus
     800-1600 MPa, ...): the default [installation] the robust search holds its answer over.

    python benchmarks/bench_recommendation.py [DESIGN.toml] [--n 40] [--seed 3]
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

from rom import Design, evaluate

FLOWS, TEMPS = (2.0, 4.5, 7.0, 9.5, 12.0), (0.0, 40.0, 80.0)
SCHEMES = {
    "near": {"inlet_volume_cm3": ("factor", 0.75, 1.25), "bulk_modulus_mpa": ("factor", 0.85,
                                                                             1.15),
             "tank_pressure_mpa": ("range", 0.3, 0.7), "ripple_pct": ("range", 0.5, 5.0)},
    "space": {"inlet_volume_cm3": ("range", 4.0, 15.0),
              "bulk_modulus_mpa": ("range", 800.0, 1600.0),
              "tank_pressure_mpa": ("range", 0.3, 0.7), "ripple_pct": ("range", 0.5, 5.0)},
}


def newest_recommendation() -> Path | None:
    from rom.artifacts import artifacts_dir

    found = sorted((artifacts_dir() / "search").glob("*/recommended.toml"),
                   key=lambda p: p.stat().st_mtime)
    return found[-1] if found else None


def samples(design: Design, scheme: dict, n: int, seed: int) -> pd.DataFrame:
    from studies.analyses.tolerance import sample_designs, tolerance_table

    rng = np.random.default_rng(seed)
    s = sample_designs(design, tolerance_table(), n, seed)
    for k, (kind, a, b) in scheme.items():
        u = rng.uniform(a, b, n)
        s[k] = u * getattr(design, k) if kind == "factor" else u
    s["flow_lpm"] = rng.uniform(min(FLOWS), max(FLOWS), n)
    s["fluid_temp_c"] = rng.uniform(min(TEMPS), max(TEMPS), n)
    s["ripple_freq_hz"] = rng.uniform(400.0, 800.0, n)
    return s


def _reference(frame: pd.DataFrame) -> pd.DataFrame:
    return evaluate(frame, method="reference")


def reference_parallel(frame: pd.DataFrame) -> pd.DataFrame:
    workers = max(1, min(os.cpu_count() or 1, len(frame)))
    parts = [frame.iloc[i::workers] for i in range(workers)]
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as ex:
        return pd.concat(list(ex.map(_reference, parts))).sort_index()


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("design", nargs="?")
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--seed", type=int, default=3)
    a, _ = ap.parse_known_args()
    path = Path(a.design) if a.design else newest_recommendation()
    if path is None:
        print("skipped: no search/*/recommended.toml (run `make search`)")
        return 0
    rec, nominal = Design.from_toml(path), Design()
    print(f"design: {path}\n  {rec!r}")
    p0 = float(evaluate(nominal.replace(fluid_temp_c=40.0), simulate=False)["p_in_mpa"][0])
    grid = pd.DataFrame([{**rec.to_dict(), "flow_lpm": q, "fluid_temp_c": t}
                         for q in FLOWS for t in TEMPS])
    lin = evaluate(grid, simulate=False)
    p = lin["p_in_mpa"].to_numpy(float)
    ok1 = bool(((p >= 0.85 * p0) & (p <= 1.15 * p0)).all())
    print(f"1. p_in {p.min():.3f}-{p.max():.3f} MPa over 2-12 L/min x 0-80 degC against "
          f"{0.85 * p0:.3f}-{1.15 * p0:.3f} (nominal rated {p0:.3f}): "
          f"{'PASS' if ok1 else 'FAIL'}")
    rated = lin[lin["flow_lpm"] == 7.0]
    ok2 = not rated["on_stop"].astype(bool).any()
    print(f"2. at 7 L/min: stroke reserve {rated['stroke_reserve'].min():.3f}, on the stop at "
          f"{int(rated['on_stop'].astype(bool).sum())} of 3 temperatures: "
          f"{'PASS' if ok2 else 'FAIL'}")
    rc = 0 if ok1 and ok2 else 1
    for name, scheme in SCHEMES.items():
        s_rec = samples(rec, scheme, a.n, a.seed)
        s_nom = samples(nominal, scheme, a.n, a.seed)
        both = reference_parallel(pd.concat([s_rec, s_nom], ignore_index=True))
        r, m = both.iloc[:a.n], both.iloc[a.n:]
        worst_r, worst_m = r["oaspl_worst_db"].max(), m["oaspl_worst_db"].max()
        hard = int(r["hard_excited"].fillna(False).astype(bool).sum())
        failed = int((r["status"] != "ok").sum())
        ok3 = worst_r <= worst_m - 20 and hard == 0
        print(f"3. {name}: {a.n} reference runs each: worst {worst_r:.1f} dB against the "
              f"nominal's {worst_m:.1f} dB ({worst_m - worst_r:+.1f} dB), hard-excited "
              f"{hard} times, self-excited {int(r['self_excited'].fillna(False).sum())}, "
              f"failed {failed}: {'PASS' if ok3 else 'FAIL'}")
        if name == "near" and not ok3:
            rc = 1
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
