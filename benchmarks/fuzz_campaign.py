"""The fuzz campaign of issue #24: 2,000+ distinct hostile inputs to the API and the command
line, each classified as

  clear error            a WorkbenchError (CLI: exit 1/2/3 with a message, no traceback)
  handled correctly      a result that agrees with the input (its oracle says so)
  silent wrong result    an invalid value accepted and used, or a result that contradicts it
  unclear error          any other exception (CLI: a traceback, or another exit code)
  crash or hang          the process died (a signal) or ran past its timeout
  over-strict            a valid input refused

    .venv/bin/python benchmarks/fuzz_campaign.py [--seed 24] [--jobs 2] [--only api|cli]
                                                  [--out results.json] [--keep]

It builds a tiny dataset and model in a temporary ARTIFACTS_DIR (about a minute), runs the API
cases in a worker process (restarted when a case kills or hangs it) and each CLI case as
`python -m poppet ...` in a subprocess with its own ARTIFACTS_DIR and a timeout, then prints
the table and every case that is not a clear error or handled. The inputs: fuzz_inputs.py,
fuzz_studies.py (API), fuzz_cli.py (CLI; CONFIG_GENERATORS is where config inputs go)."""
from __future__ import annotations

import argparse
import json
import os
import random
import select
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import fuzz_cli  # noqa: E402
import fuzz_inputs  # noqa: E402
import fuzz_studies  # noqa: E402
import fuzz_third  # noqa: E402
from fuzz_inputs import Case, Context  # noqa: E402

CATEGORIES = ("clear error", "handled correctly", "silent wrong result",
              "unclear error (traceback)", "crash or hang", "over-strict (a valid input refused)")
API_GENERATORS = [fuzz_inputs.design_keywords, fuzz_inputs.design_dicts, fuzz_inputs.frames,
                  fuzz_inputs.predictions, fuzz_inputs.evaluate_options,
                  fuzz_inputs.solver_options, fuzz_inputs.simulations, fuzz_inputs.transients,
                  fuzz_studies.maps, fuzz_studies.analyses, fuzz_studies.datasets,
                  fuzz_studies.registries, fuzz_third.third_round]
MARK = "@@fuzz@@ "
TINY = ["simulation.t_end_s=0.02", "simulation.free_run_s=0.02", "dataset.in_process=true",
        "dataset.n=60", "dataset.chunk_size=60", "dataset.holdout_fraction=0.34",
        "training.targets=['stability_margin', 'freq_hz', 'oaspl_proxy_db', 'oaspl_worst_db']",
        "training.compare=['gp:params']", "training.learning_curve=[30, 60]",
        "training.epochs=60", "training.hidden=[32, 32]", "training.gp_max_points=40",
        "training.gp_max_iter=10", "training.patience=15", "training.device='cpu'"]


def all_cases(ctx: Context, seed: int, only: str | None = None) -> list[Case]:
    """Every case, in a fixed order (the worker regenerates the same list), distinct by
    (group, label)."""
    gens = ([] if only == "cli" else API_GENERATORS) + (
        [] if only == "api" else fuzz_cli.CLI_GENERATORS + fuzz_cli.CONFIG_GENERATORS)
    seen, out = set(), []
    for k, gen in enumerate(gens):
        for case in gen(ctx, random.Random(seed * 1000 + k)):
            if (case.group, case.label) not in seen:
                seen.add((case.group, case.label))
                out.append(case)
    return out


def judge(case: Case, result) -> tuple[str, str]:
    try:
        problem = case.check(result) if case.check else ""
    except Exception as exc:  # the oracle itself could not read the result
        problem = f"the result cannot be read ({type(exc).__name__}: {exc})"
    if not problem and case.valid is False:
        if _explained(result):  # a batch's rows that say why they failed: the standard
            return "clear error", "every row has a status and a message"
        problem = "an invalid input was accepted"
    return ("silent wrong result", problem) if problem else ("handled correctly", "")


def _explained(result) -> bool:
    """A frame whose every row failed with a status and a message (or an invalid_reason):
    a batch's clear refusal."""
    import pandas as pd

    if not isinstance(result, pd.DataFrame) or result.empty:
        return False
    if "status" in result and "message" in result:
        bad = result["status"].astype(str) != "ok"
        return bool(bad.all() and result["message"].astype(str).str.len().gt(0).all())
    if "invalid_reason" in result:
        return bool(result["invalid_reason"].fillna("").astype(str).str.len().gt(0).all())
    return False


def _workbench_error(exc: BaseException | None):
    """The WorkbenchError in an exception's chain (one re-raised by a process pool or a
    Dask worker), or None."""
    from rom.errors import WorkbenchError

    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, WorkbenchError):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


def run_api_case(case: Case) -> tuple[str, str]:
    try:
        result = case.run()
    except BaseException as raised:  # noqa: BLE001 - every outcome is classified
        if isinstance(raised, (KeyboardInterrupt, SystemExit)):
            raise
        exc = _workbench_error(raised)
        if exc is None:
            return CATEGORIES[3], f"{type(raised).__name__}: {str(raised)[:300]}"
        if case.valid:
            return CATEGORIES[5], f"{type(exc).__name__}: {exc}"
        return ("clear error", str(exc)[:300]) if str(exc).strip() else (
            CATEGORIES[3], f"{type(exc).__name__} without a message")
    return judge(case, result)


def worker(ctx: Context, seed: int, only: str | None) -> None:
    """Read case indices on stdin, answer one MARK line each on stdout."""
    import logging
    import warnings

    warnings.simplefilter("ignore")
    logging.disable(logging.CRITICAL)
    cases = all_cases(ctx, seed, only)
    for line in sys.stdin:
        i = int(line)
        category, detail = run_api_case(cases[i])
        print(MARK + json.dumps({"i": i, "category": category, "detail": detail}), flush=True)


class Worker:
    def __init__(self, args, ctx: Context):
        self.cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--seed",
                    str(args.seed), "--root", str(ctx.root), "--scratch", str(ctx.scratch)]
        if args.only:
            self.cmd += ["--only", args.only]
        self.proc = None

    def ask(self, i: int, timeout: float) -> tuple[str, str]:
        if self.proc is None or self.proc.poll() is not None:
            self.proc = subprocess.Popen(self.cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                         stderr=subprocess.DEVNULL, text=True, cwd=HERE.parent,
                                         env={**os.environ, "ARTIFACTS_DIR": str(
                                             Path(tempfile.gettempdir()) / "fuzz-api-art")})
        self.proc.stdin.write(f"{i}\n")
        self.proc.stdin.flush()
        end = time.monotonic() + timeout
        while True:
            ready, _, _ = select.select([self.proc.stdout], [], [], max(end - time.monotonic(),
                                                                        0))
            if not ready:
                self.close()
                return CATEGORIES[4], f"hang: no answer in {timeout:.0f} s"
            line = self.proc.stdout.readline()
            if not line:
                rc = self.proc.wait()
                self.proc = None
                return CATEGORIES[4], f"crash: the worker died (exit {rc})"
            if line.startswith(MARK):
                return tuple(json.loads(line[len(MARK):])[k] for k in ("category", "detail"))

    def close(self):
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self.proc = None


def run_cli_case(case: Case, ctx: Context, n: int) -> tuple[str, str]:
    folder = ctx.scratch / f"cli-{n:04d}"
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    if case.setup:
        case.setup(folder)
    env = {**os.environ, "ARTIFACTS_DIR": str(folder), "PYTHONWARNINGS": "ignore"}
    try:
        proc = subprocess.run([sys.executable, "-m", "poppet", "--no-progress", *case.argv],
                              cwd=folder, env=env, capture_output=True, text=True,
                              timeout=case.timeout)
    except subprocess.TimeoutExpired:
        return CATEGORIES[4], f"hang: still running after {case.timeout:.0f} s"
    finally:
        if not os.environ.get("FUZZ_KEEP"):
            shutil.rmtree(folder / "datasets", ignore_errors=True)
            shutil.rmtree(folder / "models", ignore_errors=True)
    err = proc.stderr.strip().splitlines()
    if proc.returncode < 0:
        return CATEGORIES[4], f"crash: signal {-proc.returncode}"
    # a traceback is unclear unless the command itself then said what was wrong (a child
    # process's log above the CLI's own "error: ..." line and its exit code)
    said = proc.returncode in (1, 2, 3) and err and err[-1].startswith("error:")
    if "Traceback (most recent call last)" in proc.stderr and not said:
        return CATEGORIES[3], err[-1][:300] if err else "traceback"
    if proc.returncode == 0:
        return judge(case, proc)
    if proc.returncode in (1, 2, 3) and err:
        msg = next((e for e in reversed(err) if "error" in e.lower()), err[-1])[:300]
        return (CATEGORIES[5], msg) if case.valid else ("clear error", msg)
    return CATEGORIES[3], f"exit {proc.returncode} {err[-1][:200] if err else 'without a message'}"


def known_answers_hold(ctx: Context) -> bool:
    """Classify the inputs whose category is known (fuzz_third.known_answers) the campaign's
    way; print the table; False when an oracle gets one wrong."""
    rows = []
    for k, (case, want) in enumerate(fuzz_third.known_answers(ctx)):
        got, detail = (run_api_case(case) if case.run is not None
                       else run_cli_case(case, ctx, 9000 + k))
        rows.append((case.label, want, got, detail))
    print("known answers (the oracles' own check):")
    for label, want, got, detail in rows:
        print(f"  {'ok  ' if got == want else 'MISS'} {label}: {got}"
              + ("" if got == want else f" (want {want}; {detail})"))
    misses = sum(got != want for _, want, got, _ in rows)
    print(f"  {len(rows) - misses} of {len(rows)} classified right", flush=True)
    return misses == 0


def build_artifacts(root: Path) -> None:
    """The tiny dataset and promoted model every model-using case reads (a copy each)."""
    os.environ["ARTIFACTS_DIR"] = str(root)
    from data_gen import generate
    from rom.config import load_config
    from training.train import train

    cfg = load_config(None, TINY)
    generate(cfg, progress=False)
    train(cfg, progress=False)


def table(results: list[dict]) -> str:
    counts = Counter(r["category"] for r in results)
    api = Counter(r["category"] for r in results if r["kind"] == "api")
    cli = Counter(r["category"] for r in results if r["kind"] == "cli")
    lines = ["| result | inputs | API | CLI |", "|---|---|---|---|"]
    lines += [f"| {c} | {counts[c]:,} | {api[c]:,} | {cli[c]:,} |" for c in CATEGORIES]
    lines.append(f"| **total** | **{len(results):,}** | {sum(api.values()):,} | "
                 f"{sum(cli.values()):,} |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=24)
    ap.add_argument("--jobs", type=int, default=2, help="CLI cases run side by side")
    ap.add_argument("--only", choices=("api", "cli"))
    ap.add_argument("--out", type=Path, help="write every case's result as JSON")
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder")
    ap.add_argument("--every", type=int, default=1, help="run every k-th case (a smoke run)")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--root", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--scratch", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(Context(args.root, args.scratch), args.seed, args.only)
        return 0
    tmp = Path(tempfile.mkdtemp(prefix="fuzz-campaign-"))
    ctx = Context(tmp / "base", tmp / "scratch")
    t0 = time.perf_counter()
    print(f"building the tiny dataset and model in {ctx.root} ...", flush=True)
    build_artifacts(ctx.root)
    cases = all_cases(ctx, args.seed, args.only)
    chosen = set(range(0, len(cases), args.every))
    print(f"{len(cases):,} distinct inputs ({time.perf_counter() - t0:.0f} s to build)",
          flush=True)
    results: list[dict] = []
    if not known_answers_hold(ctx):
        return 1
    w = Worker(args, ctx)
    api = [(i, c) for i, c in enumerate(cases) if c.run is not None and i in chosen]
    for k, (i, case) in enumerate(api):
        t1 = time.perf_counter()
        category, detail = w.ask(i, case.timeout)
        results.append({"kind": "api", "group": case.group, "input": case.label,
                        "category": category, "detail": detail,
                        "seconds": round(time.perf_counter() - t1, 3)})
        if k % 200 == 0:
            print(f"  api {k:,}/{len(api):,}", flush=True)
    w.close()
    cli = [(i, c) for i, c in enumerate(cases) if c.argv is not None and i in chosen]
    with ThreadPoolExecutor(args.jobs) as pool:
        for (_, case), (category, detail) in zip(cli, pool.map(
                lambda ic: run_cli_case(ic[1], ctx, ic[0]), cli)):
            results.append({"kind": "cli", "group": case.group, "input": case.label,
                            "category": category, "detail": detail})
    print(f"\nfuzz campaign, seed {args.seed}: {len(results):,} distinct inputs in "
          f"{time.perf_counter() - t0:.0f} s\n")
    print(table(results))
    for c in CATEGORIES[2:]:
        bad = [r for r in results if r["category"] == c]
        if bad:
            print(f"\n## {c} ({len(bad)})")
            for r in bad:
                print(f"- [{r['kind']} {r['group']}] {r['input']}\n    -> {r['detail']}")
    if args.out:
        args.out.write_text(json.dumps(results, indent=1, default=str))
    if not args.keep:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
