"""The `poppet` subcommands: each turns parsed arguments into one library call and prints a
short summary table; the work and its progress live in the library."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd

from rom.console import text_table


def _with(sets: list[str], pairs) -> list[str]:
    """--set assignments for the dedicated options that were given."""
    out = list(sets)
    for key, val in pairs:
        if val is None or val is False:
            continue
        out.append(f"{key}={json.dumps(val)}")  # JSON strings, ints and bools are TOML too
    return out


def _progress(args) -> bool | None:
    return False if args.no_progress else None


def dataset(args) -> int:
    """`poppet dataset`: simulate the Latin hypercube into a Parquet dataset (resumable), then
    print its splits' rows, stable fraction and statuses.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options: config (a TOML file or None) and set (SECTION.KEY=VALUE
        overrides), and the dedicated options n, seed, workers, name, scheduler,
        in_process, overwrite and no_progress.

    Returns
    -------
    int
        The exit code: 0 when the dataset is complete, 1 when not.

    Raises
    ------
    ConfigError
        A bad config file or override.
    DatasetError
        An unreachable Dask scheduler, or --overwrite refused (DatasetConflict).
    LockedError
        Another process writes the same dataset (exit code 3 from `poppet.cli.main`).

    Examples
    --------
    From the shell: ``poppet dataset --n 200 --name small --in-process``.

    >>> from poppet.cli import main
    >>> main(["dataset", "--n", "200", "--name", "small", "--in-process"])  # doctest: +SKIP
    0
    """
    from data_gen.generate import generate
    from rom.config import load_config

    sets = _with(args.set, [("dataset.n", args.n), ("dataset.seed", args.seed),
                            ("dataset.workers", args.workers), ("dataset.name", args.name),
                            ("dataset.scheduler", args.scheduler),
                            ("dataset.in_process", args.in_process or None)])
    cfg = load_config(args.config, sets)
    m = generate(cfg, overwrite=args.overwrite, progress=_progress(args))
    run = m["last_run"]
    rows = pd.DataFrame([{"split": s, "rows": m["rows"].get(s, 0),
                          "planned": m["planned"][s],
                          "stable fraction": m["stable_fraction"].get(s, float("nan")),
                          "by status": ", ".join(f"{k} {v}" for k, v in
                                                 m["counts_by_status"].get(s, {}).items())}
                         for s in m["planned"]])
    print(f"dataset {m['name']} ({'complete' if m['complete'] else 'INCOMPLETE'}): computed "
          f"{run['designs_computed']} designs in {run['wall_s']} s, the kernels' compile and "
          f"the workers' start included ({run['designs_per_s']} designs/s overall; the "
          "progress bar's rate is the simulation's)")
    print(text_table(rows, ".3f"))
    from data_gen.store import DatasetStore

    print(f"  stored in {DatasetStore(m['name']).path}")
    return 0 if m["complete"] else 1


def train(args) -> int:
    """`poppet train`: fit, evaluate and register the surrogates; print the comparison and
    whether the new version was promoted.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options: config (a TOML file or None) and set (SECTION.KEY=VALUE
        overrides), and no_progress.

    Returns
    -------
    int
        The exit code: 0 when the model was registered.

    Raises
    ------
    ConfigError
        A bad config file or override.
    DatasetError
        The training dataset is missing or incomplete.

    Examples
    --------
    From the shell: ``poppet train``.

    >>> from poppet.cli import main
    >>> main(["train"])  # doctest: +SKIP
    0
    """
    from rom.config import load_config
    from training.train import train as run_train

    s = run_train(load_config(args.config, args.set), progress=_progress(args))
    print(f"registered {s['variant']} as version {s['version']} of model {s['model_name']!r} "
          f"({'promoted to champion' if s['promoted'] else 'not promoted: a champion exists'})")
    cols = {"variant": "variant", "stability_margin R2": "margin R2",
            "margin RMSE |m|<0.1": "margin RMSE |m|<0.1",
            "oaspl_proxy_db R2": "OASPL R2",
            "oaspl_worst_db RMSE near stable": "worst OASPL RMSE near-boundary stable [dB]",
            "p_hard Brier": "p_hard Brier", "stable acc": "stable acc", "fit_s": "fit [s]"}
    frame = pd.DataFrame(s["comparison"])
    frame = frame[[c for c in cols if c in frame.columns]].rename(columns=cols)
    print(text_table(frame, ".4g"))
    print(f"  report: {s['folder'] / 'report.md'}")
    return 0


def search(args) -> int:
    """`poppet search`: the Optuna design search on the surrogate, re-verified with the
    physics; print the recommendation, where it lies on a bound, and its files. A config
    whose dataset.valve is not the poppet runs that valve type's search.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options: config (a TOML file or None) and set (SECTION.KEY=VALUE
        overrides), and trials, storage, study, multi_objective, base, vary,
        no_append, objective, reference, scheduler and no_progress.

    Returns
    -------
    int
        The exit code: 0 with a recommendation; 1 without one; 2 when --base, --vary or
        --multi-objective is given for another valve type's search.

    Raises
    ------
    ConfigError
        A bad config file, override or search option (a parameter not sampled in [space]).
    SearchError
        A study that cannot be opened, or one stored for another problem.
    RegistryError
        No registered model of the configured name.

    Examples
    --------
    From the shell: ``poppet search --trials 100 --multi-objective --study pareto``.

    >>> from poppet.cli import main
    >>> main(["search", "--trials", "200"])  # doctest: +SKIP
    0
    """
    from rom import Workbench
    from rom.config import load_config
    from studies.search import SearchInfeasible, optimize, search_config
    from studies.spec.config import spec_config
    from training.config import training_config

    cfg = load_config(args.config, args.set)
    if cfg.dataset.valve != "poppet":
        return _valve_search(cfg, args)
    tc = training_config(cfg)
    vary = tuple(v.strip() for v in args.vary.split(",") if v.strip()) if args.vary else None
    sc = search_config(cfg, {"n_trials": args.trials, "storage": args.storage,
                             "study": args.study,
                             "multi_objective": args.multi_objective or None,
                             "objective": args.objective, "parameters": vary,
                             "append_verified": False if args.no_append else None})
    spec = spec_config(cfg)
    wb = Workbench.load(tc.model_name)
    from studies.common import parse_design_arg

    base = parse_design_arg(args.base) if args.base else None
    try:
        r = optimize(wb, n_trials=sc.n_trials, sc=sc, spec=spec, base=base,
                     tolerances=dict(cfg.tolerances.table), study=sc.study or None,
                     installation=cfg.installation, reference=args.reference,
                     scheduler=cfg.dataset.scheduler if args.scheduler is None
                     else args.scheduler,
                     storage=sc.storage,
                     dataset=tc.dataset or cfg.dataset.name, progress=_progress(args))
    except SearchInfeasible as exc:
        print(f"search ended without a recommendation: {exc}", file=sys.stderr)
        if exc.result is not None:
            print(text_table(exc.result.to_frame(), ".4g"))
            if exc.result.folder:
                print(f"  report: {exc.result.folder / 'report.md'}")
        return 1
    print(r.message)
    print(text_table(r.to_frame(), ".4g"))
    edges = r.on_bounds()
    if edges:
        print("  on a bound of the searched space (widen [space] there?): "
              + ", ".join(f"{k} {v}" for k, v in edges.items()))
    sims = ", ".join(f"{v} {k}" for k, v in r.physics_simulations.items())
    print(f"  physics simulations: {sims}; outputs in {r.folder}")
    print(f"  design file: {r.folder / 'recommended.toml'}")
    return 0


def _valve_search(cfg, args) -> int:
    """`poppet search` of another valve type (studies.valve_search)."""
    from studies.valve_search import ValveSearchError, valve_search

    if args.base or args.vary or args.multi_objective:
        print(f"error: --base, --vary and --multi-objective are the poppet search's; the "
              f"{cfg.dataset.valve} search varies every design field", file=sys.stderr)
        return 2
    try:
        r = valve_search(cfg, n_trials=args.trials, name=args.study or "",
                         progress=_progress(args))
    except ValveSearchError as exc:
        print(f"search ended without a recommendation: {exc}", file=sys.stderr)
        return 1
    v, d = r["verification"], r["default"]
    print(f"{r['valve']} search: trial {r['trial']} recommended, physics verdict "
          f"{v['verdict']}; stable from {v['stable_from_worst_lpm']:.2f} L/min at the worst "
          f"installation (default design: {d['stable_from_worst_lpm']:.2f}); set pressure "
          f"{v['cracking_pressure_mpa']:.3f} MPa, accumulation {v['accumulation_pct']:.1f} %")
    rec = r["recommended"].to_dict()
    print(text_table(pd.DataFrame([{"field": k, "default": r["default_design"][k],
                                    "recommended": rec[k]} for k in r["fields"]]), ".4g"))
    if r["on_bounds"]:
        print("  on a bound of the trained space (widen [space] there?): "
              + ", ".join(f"{k} {v}" for k, v in r["on_bounds"].items()))
    print(f"  design file: {r['folder'] / 'recommended.toml'}")
    print(f"  report: {r['folder'] / 'report.md'}")
    return 0


def nightly(args) -> int:
    """`poppet nightly`: one retraining round (grow the data, train a challenger, gated
    promotion); print the decision and each metric's verdict.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options: config (a TOML file or None) and set (SECTION.KEY=VALUE
        overrides), and n (new designs this round) and no_progress.

    Returns
    -------
    int
        The exit code: 0 when the round ran, promoted or not.

    Raises
    ------
    ConfigError
        A bad config file or override.
    NightlyLocked
        Another round is running (exit code 3 from `poppet.cli.main`).

    Examples
    --------
    From the shell (cron): ``poppet nightly --n 500``.

    >>> from poppet.cli import main
    >>> main(["nightly", "--n", "500"])  # doctest: +SKIP
    0
    """
    from rom.config import load_config
    from training.config import training_config
    from training.nightly import nightly_dir, run_round

    cfg = load_config(args.config, args.set)
    entry = run_round(cfg, args.n, progress=_progress(args))
    d = entry["decision"]
    print(f"nightly round {entry['round']}: {'PROMOTED' if d['promote'] else 'kept champion'} "
          f"({d['reason']}); challenger {entry['challenger']}, champion was "
          f"{entry['champion']}")
    checks = pd.DataFrame([{"metric": c["metric"], "champion": c["champion"],
                            "challenger": c["challenger"],
                            "verdict": "ok" if c["passed"] else "REGRESSED"}
                           for c in d["checks"]])
    if len(checks):
        print(text_table(checks, ".5g"))
    print(f"  report: {nightly_dir(training_config(cfg).model_name) / 'report.md'}")
    return 0


def paper(args) -> int:
    """`poppet paper`: reproduce the paper's observations; print the summary and where the
    figures are.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options: out (the output folder, default $ARTIFACTS_DIR/paper) and
        method (``"fast"`` or ``"reference"``).

    Returns
    -------
    int
        The exit code: 0.

    Examples
    --------
    From the shell: ``poppet paper --method reference --out /tmp/paper``.

    >>> from poppet.cli import main
    >>> main(["paper"])  # doctest: +SKIP
    0
    """
    from studies.paper import reproduce

    out = reproduce(Path(args.out) if args.out else None, args.method)
    print((out / "summary.md").read_text())
    print(f"figures and tables in {out}")
    return 0


def _bench_script() -> tuple[Path | None, list[Path]]:
    here = Path(__file__).resolve().parent.parent / "benchmarks" / "run_all.py"
    cwd = Path.cwd() / "benchmarks" / "run_all.py"
    looked = list(dict.fromkeys([cwd, here]))
    return next((p for p in looked if p.is_file()), None), looked


def bench(args) -> int:
    """`poppet bench`: run a source checkout's benchmarks/run_all.py (of the current folder,
    else of the package's checkout) in a subprocess.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options: args (passed on to the script; a ``--`` is dropped).

    Returns
    -------
    int
        The exit code: the script's.

    Raises
    ------
    WorkbenchError
        No benchmarks/run_all.py (an installed package, not a checkout).

    Examples
    --------
    From the shell: ``poppet bench``.

    >>> from poppet.cli import main
    >>> main(["bench"])  # doctest: +SKIP
    0
    """
    from rom.errors import WorkbenchError

    script, looked = _bench_script()
    if script is None:
        raise WorkbenchError(
            "the benchmarks are part of a source checkout, not of the installed package; "
            f"looked for {' and '.join(map(str, looked))}. Run `poppet bench` in a clone")
    extra = [a for a in args.args if a != "--"]
    return subprocess.call([sys.executable, str(script), *extra])


def config(args) -> int:
    """`poppet config`: print the embedded default config (every key with its default, unit
    and meaning) or, with a config file, overrides or json, the resolved values as JSON;
    either way the config is validated.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options: config (a TOML file or None) and set (SECTION.KEY=VALUE
        overrides), and json.

    Returns
    -------
    int
        The exit code: 0.

    Raises
    ------
    ConfigError
        A bad config file or override (an unknown key, a value out of range).

    Examples
    --------
    From the shell: ``poppet config --set dataset.n=100``.

    >>> import argparse
    >>> from poppet.commands import config
    >>> config(argparse.Namespace(config=None, set=["dataset.n=100"], json=False))
    ... # doctest: +SKIP
    {...
    """
    from rom.config import default_config_text, load_config

    cfg = load_config(args.config, args.set)  # validates either way: a typo is an error
    if not args.config and not args.set and not args.json:
        print(default_config_text(), end="")
    else:
        print(json.dumps(cfg.to_dict(), indent=2))
    return 0


def describe(args) -> int:
    """`poppet describe design|outputs`: print the design parameters (unit, nominal, valid
    range, meaning) or the output columns of evaluate() and the dataset.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options: what (``"design"`` or ``"outputs"``) and markdown (the
        outputs as Markdown, as docs/outputs.md).

    Returns
    -------
    int
        The exit code: 0.

    Examples
    --------
    From the shell: ``poppet describe outputs --markdown > docs/outputs.md``.

    >>> import argparse
    >>> from poppet.commands import describe
    >>> describe(argparse.Namespace(what="design", markdown=False))
      parameter ... orifice_diameter_mm ...
    0
    """
    if args.what == "design":
        from rom.design import Design

        print(Design().describe())
    elif args.markdown:
        from rom.schema import outputs_markdown

        print(outputs_markdown(), end="")
    else:
        from rom.schema import describe_outputs

        print(describe_outputs())
    return 0


def where(args) -> int:
    """`poppet where`: print the artifacts folder, how it was chosen ($ARTIFACTS_DIR or
    ./artifacts of the current folder), and whether each of its sub-folders exists.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (none are read).

    Returns
    -------
    int
        The exit code: 0.

    Examples
    --------
    From the shell: ``ARTIFACTS_DIR=/data/poppet poppet where``.

    >>> import argparse
    >>> from poppet.commands import where
    >>> where(argparse.Namespace())
    artifacts: ... (from ...)
    ...datasets ...
    0
    """
    from rom.artifacts import artifacts_dir

    env = os.environ.get("ARTIFACTS_DIR")
    root = artifacts_dir()
    how = (f"$ARTIFACTS_DIR={env!r}" if env else
           "./artifacts of the current folder ($ARTIFACTS_DIR is not set)")
    print(f"artifacts: {root}  (from {how})")
    for sub, what in (("datasets", "datasets (Parquet parts + manifest.json)"),
                      ("models", "registered surrogates, champion tags, nightly history"),
                      ("studies", "Optuna journals of the searches"),
                      ("search", "search outputs (result.json, report.md, plots)"),
                      ("paper", "`poppet paper` figures")):
        path = root / sub
        print(f"  {str(path):<60} {'exists' if path.exists() else 'absent'}  {what}")
    return 0


__all__ = ["dataset", "train", "search", "nightly", "paper", "bench", "config", "describe",
           "where"]
