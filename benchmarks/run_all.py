"""`make bench`: every benchmark, one after the other (each prints its own ratios)."""
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SCRIPTS = ["bench_surrogate.py", "bench_worst_case.py", "bench_simulator.py",
           "bench_attractors.py", "bench_transient.py", "bench_rig.py", "bench_search.py",
           "bench_recommendation.py", "bench_robust.py", "bench_dataset.py",
           "bench_memory.py", "bench_fmu.py", "bench_check_vs_rig.py",
           "bench_explorer_server.py"]
# on their own (minutes, refits): bench_released_variants.py, bench_distilled_student.py,
# bench_continuation.py

if __name__ == "__main__":
    rc = 0
    for s in SCRIPTS:
        print(f"\n=== {s} ===", flush=True)
        rc |= subprocess.call([sys.executable, str(HERE / s), *sys.argv[1:]])
    sys.exit(rc)
