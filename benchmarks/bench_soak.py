"""Soak: a long `poppet rig` run and a nightly round followed by a search, side by side on one
ARTIFACTS_DIR, each killed with SIGKILL at a random moment, several times, then run to the
end. Reports what was lost (a dataset part, a registered model or a study trial that a later
run does not see, a file that does not read) and what was left behind (temporary files,
locks).

    .venv/bin/python benchmarks/bench_soak.py [--rounds 4] [--seed 0] [--keep]

A tiny dataset and model first (about a minute), then per round both jobs start together and
each is killed after a uniform 1-25 s (a job that ends before its kill is let be)."""
from __future__ import annotations

import argparse
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TINY = ["simulation.t_end_s=0.02", "simulation.free_run_s=0.02", "dataset.in_process=true",
        "dataset.n=60", "dataset.chunk_size=20", "dataset.holdout_fraction=0.34",
        "training.compare=['ensemble:params']", "training.inputs=params",
        "training.learning_curve=[30]", "training.epochs=40", "training.hidden=[16, 16]",
        "training.patience=10", "training.spectrum=false", "training.device='cpu'",
        "nightly.n=20", "nightly.pool=200"]
RIG = ["rig", "ramp", "orifice_diameter_mm=2.5", "--from", "2", "--to", "12", "--rate", "0.5",
       "--name", "soak"]  # a slow ramp up and down: about a minute here
NIGHTLY = [["nightly"], ["search", "--trials", "12", "--study", "soak"]]


def poppet(args: list[str], env: dict, **kw) -> subprocess.Popen:
    sets = [x for s in TINY for x in ("--set", s)]
    return subprocess.Popen([sys.executable, "-m", "poppet", "-q", "--no-progress", *args,
                             *sets], cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, **kw)


def chain(steps: list[list[str]], env: dict) -> subprocess.Popen:
    """The nightly round and then the search, as one process group to kill."""
    sets = " ".join(f"--set \"{s}\"" for s in TINY)
    cmd = " && ".join(f"{sys.executable} -m poppet -q --no-progress {' '.join(s)} {sets}"
                      for s in steps)
    return subprocess.Popen(cmd, shell=True, cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def kill(proc: subprocess.Popen, group: bool) -> bool:
    if proc.poll() is not None:
        return False
    if group:
        os.killpg(proc.pid, signal.SIGKILL)
    else:
        proc.send_signal(signal.SIGKILL)
    proc.wait()
    return True


def inventory(art: Path) -> dict:
    """What the artifacts hold now: dataset parts, models, study trials, rig reports, and
    what a clean stop would not leave (temporary files, locks)."""
    import optuna

    from data_gen.generate import load_dataset
    from rom.surrogate.registry import load_champion

    os.environ["ARTIFACTS_DIR"] = str(art)
    out = {"parts": sorted(p.name for p in (art / "datasets").rglob("*.parquet")),
           "models": sorted(p.parent.name for p in (art / "models").rglob("model.json")),
           "tmp": sorted(str(p.relative_to(art)) for p in art.rglob("*.tmp")),
           "locks": sorted(str(p.relative_to(art)) for p in art.rglob("*.lock"))}
    out["rows"] = {s: len(load_dataset("default", s)) for s in ("train", "holdout")}
    load_champion("default")  # reads and checks the champion's files
    journal = art / "studies" / "soak.log"
    if journal.exists():
        storage = optuna.storages.JournalStorage(
            optuna.storages.journal.JournalFileBackend(str(journal)))
        study = optuna.load_study(study_name="soak", storage=storage)
        out["trials"] = sum(t.state.is_finished() for t in study.trials)
    out["rig"] = sorted(p.name for p in (art / "rig").rglob("report.md")) if (
        art / "rig").exists() else []
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--keep", action="store_true")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    art = Path(tempfile.mkdtemp(prefix="soak-"))
    env = {**os.environ, "ARTIFACTS_DIR": str(art), "PYTHONWARNINGS": "ignore"}
    t0 = time.perf_counter()
    for step in (["dataset"], ["train"]):
        p = poppet(step, env)
        if p.wait() != 0:
            raise SystemExit(f"setup {step} failed: {p.stderr.read()[-500:]}")
    print(f"tiny dataset and model in {time.perf_counter() - t0:.0f} s ({art})", flush=True)
    seen_parts, seen_models, seen_trials = set(), set(), 0
    lost = []
    for r in range(args.rounds):
        rig, night = poppet(RIG, env, start_new_session=True), chain(NIGHTLY, env)
        t_kill = rng.uniform(1, 25), rng.uniform(1, 25)
        start = time.monotonic()
        killed = []
        for proc, t, name, group in ((rig, t_kill[0], "rig", False),
                                     (night, t_kill[1], "nightly+search", True)):
            time.sleep(max(0.0, start + t - time.monotonic()))
            if kill(proc, group):
                killed.append(f"{name} at {t:.1f} s")
        for proc in (rig, night):
            proc.wait()
        inv = inventory(art)
        for what, now, before in (("dataset part", set(inv["parts"]), seen_parts),
                                  ("model", set(inv["models"]), seen_models)):
            lost += [f"round {r}: {what} {x} gone" for x in before - now]
        if inv.get("trials", 0) < seen_trials:
            lost.append(f"round {r}: study trials {seen_trials} -> {inv.get('trials', 0)}")
        seen_parts, seen_models = set(inv["parts"]), set(inv["models"])
        seen_trials = inv.get("trials", 0)
        print(f"round {r}: killed {', '.join(killed) or 'nothing (both ended)'}; "
              f"{len(inv['parts'])} parts, {len(inv['models'])} models, {seen_trials} "
              f"trials, rig reports {inv['rig']}, temporary files left: {inv['tmp']}",
              flush=True)
    for args_ in (RIG, *NIGHTLY):  # to the end: each resumes what the kills left
        p = poppet(args_, env)
        rc, err = p.wait(), p.stderr.read()
        done = rc == 0 or (rc == 1 and "Nothing is recommended" in err)  # a search's verdict
        if not done or "Traceback" in err:
            lost.append(f"the final {' '.join(args_[:2])} failed (exit {rc}): {err[-300:]}")
    inv = inventory(art)
    print(f"after the final runs: {len(inv['parts'])} parts ({inv['rows']} rows), "
          f"{len(inv['models'])} models, {inv.get('trials', 0)} trials, rig reports "
          f"{inv['rig']}; temporary files left: {inv['tmp'] or 'none'}; lock files "
          f"{inv['locks']} (flock: a dead holder's lock is released by the OS, the file "
          "stays)")
    print(f"lost: {lost or 'nothing'} ({time.perf_counter() - t0:.0f} s)")
    if not args.keep:
        shutil.rmtree(art, ignore_errors=True)
    return 1 if lost else 0


if __name__ == "__main__":
    sys.exit(main())
