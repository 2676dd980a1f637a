"""`check` against `poppet rig staircase`: the time-mean inlet pressure and its pulsation at
the envelope's flows (40 degC, ripple at 600 Hz), on the nominal and on a recommendation
(default: the newest search's recommended.toml under ARTIFACTS_DIR). The check runs each point
from rest (and released from the stop); the rig holds each flow in one continuous run.

    python benchmarks/bench_check_vs_rig.py [recommended.toml]
"""

import sys

import pandas as pd

from rom import Design
from rom.artifacts import artifacts_dir
from studies.analyses.envelope import check
from studies.rig.bench import rig_staircase

FLOWS = (2.0, 4.5, 7.0, 9.5, 12.0)


def main() -> None:
    pd.set_option("display.width", 200)
    designs = [("nominal", Design())]
    found = sorted((artifacts_dir() / "search").glob("*/recommended.toml"),
                   key=lambda p: p.stat().st_mtime)
    path = sys.argv[1] if len(sys.argv) > 1 else (found[-1] if found else None)
    if path:
        designs.append((f"recommended ({path})", Design.from_toml(path)))
    for label, d in designs:
        c = check(d, envelope={"flow_lpm": FLOWS, "fluid_temp_c": (40.0,),
                               "ripple_freq_hz": (600.0,)}, write=False)
        pts = c.table.set_index("flow_lpm")
        rig = rig_staircase([d.replace(fluid_temp_c=40.0, ripple_freq_hz=600.0)], list(FLOWS),
                            dwell_s=0.4, write=False).figures.groupby("flow_lpm").last()
        t = pd.DataFrame({"check time-mean p_in": pts["p_in_mean_mpa"],
                          "rig p_in": rig["p_in_mpa"], "check pulsation": pts["p_in_pp_mpa"],
                          "rig pulsation": rig["p_in_pp_mpa"],
                          "self-excited": pts["self_excited"]})
        t["mean diff %"] = 100 * (t["rig p_in"] / t["check time-mean p_in"] - 1)
        t["pulsation diff %"] = 100 * (t["rig pulsation"] / t["check pulsation"] - 1)
        print(f"== {label} (40 degC, ripple 600 Hz)")
        print(t.round(4).to_string())


if __name__ == "__main__":
    main()
