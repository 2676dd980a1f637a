"""The analyses on the command line (`poppet check | compare | map | sensitivity | spectrum
| tolerance`): each a rom.console.Command, declared to `poppet` as an entry point
(pyproject.toml, group poppet_workbench.commands). Every one takes --config/--set."""

from __future__ import annotations

import argparse

import pandas as pd

from rom.console import Command, text_table
from studies.common import DESIGN_HELP, parse_design_arg


def envelope_options(p: argparse.ArgumentParser) -> None:
    """Add the envelope's options (--flow, --temp, --ripple) and --name to a parser.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.

    Examples
    --------
    >>> import argparse
    >>> from studies.analyses.cli import envelope_of_args, envelope_options
    >>> p = argparse.ArgumentParser()
    >>> envelope_options(p)
    >>> p.parse_args(["--temp", "40"]).temp
    [40.0]
    """
    p.add_argument("--flow", type=float, nargs="+", metavar="LPM",
                   help="envelope flows (default: the search envelope)")
    p.add_argument("--temp", type=float, nargs="+", metavar="DEGC", help="envelope temperatures")
    p.add_argument("--ripple", type=float, nargs="+", metavar="HZ",
                   help="envelope ripple frequencies")
    p.add_argument("--name", help="report folder name under analyses/ (default kind-time)")


def envelope_of_args(args):
    """The envelope the options give, for `envelope_of`.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments with ``flow``, ``temp`` and ``ripple``.

    Returns
    -------
    dict or None
        ``{"flow_lpm": [...], ...}`` of the options given; None when none is (the
        config's search envelope).

    Examples
    --------
    >>> import argparse
    >>> from studies.analyses.cli import envelope_of_args, envelope_options
    >>> p = argparse.ArgumentParser()
    >>> envelope_options(p)
    >>> envelope_of_args(p.parse_args(["--flow", "7", "9.5"]))
    {'flow_lpm': [7.0, 9.5]}
    >>> envelope_of_args(p.parse_args([])) is None
    True
    """
    env = {k: v for k, v in (("flow_lpm", args.flow), ("fluid_temp_c", args.temp),
                             ("ripple_freq_hz", args.ripple)) if v}
    return env or None


def load(args):
    """The config the command's --config and --set give.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments with ``config`` (a path or None) and ``set`` (a list of
        ``section.key=value`` overrides).

    Returns
    -------
    Config
        The loaded, validated config.

    Raises
    ------
    ConfigError
        An unreadable config file or an invalid section, key or value.

    Examples
    --------
    >>> import argparse
    >>> from studies.analyses.cli import load
    >>> cfg = load(argparse.Namespace(config=None, set=["spec.regulation_pct=10"]))
    >>> cfg.spec.regulation_pct
    10.0
    """
    from rom.config import load_config

    return load_config(args.config, args.set)


def model(cfg):
    """The trained model the config names ([training] model_name), from the registry.

    Parameters
    ----------
    cfg : Config
        A loaded config.

    Returns
    -------
    Workbench
        The loaded model.

    Raises
    ------
    WorkbenchError
        No model of that name is registered (from `Workbench.load`).

    Examples
    --------
    >>> from rom.config import load_config
    >>> from studies.analyses.cli import model
    >>> wb = model(load_config())  # doctest: +SKIP
    """
    from rom import Workbench

    return Workbench.load(cfg.training.model_name)


def print_result(r) -> None:
    """Print an analysis' result: its table of designs (compare, datasheet) with each
    design's failures, else its summary; extrapolation warnings and the report's path.

    Parameters
    ----------
    r : AnalysisResult
        The result.

    Examples
    --------
    >>> import pandas as pd
    >>> from studies.analyses.cli import print_result
    >>> from studies.analyses.common import AnalysisResult
    >>> print_result(AnalysisResult("check", {"verdict": "PASS"}, pd.DataFrame()))
      figure   value
      -------  -----
      verdict  PASS
    """
    if r.kind in ("compare", "datasheet"):  # a table of designs, their failures named
        table = r.table.drop(columns=["failures"], errors="ignore")
        print(text_table(table, ".4g"))
        for _, row in r.table.iterrows():
            if row.get("failures"):
                print(f"  {row['design']} FAILS: {row['failures']}")
    else:
        rows = [{"figure": k, "value": (v if not isinstance(v, (dict, tuple, list)) else
                                        " - ".join(f"{x:.4g}" for x in v)
                                        if isinstance(v, tuple) else str(v))}
                for k, v in r.summary.items()]
        print(text_table(pd.DataFrame(rows), ".4g"))
    for sentence in r.summary.get("extrapolated") or ():
        print(f"  WARNING: the surrogate extrapolates: {sentence}")
    if r.folder:
        print(f"  report: {r.folder / 'report.md'}")


def posterior_options(p) -> None:
    """Add --posterior and --posterior-draws to a parser.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.

    Examples
    --------
    >>> import argparse
    >>> from studies.analyses.cli import posterior_options
    >>> p = argparse.ArgumentParser()
    >>> posterior_options(p)
    >>> p.parse_args([]).posterior_draws
    50
    """
    p.add_argument("--posterior", metavar="SAMPLES.parquet", help="a calibration's posterior "
                   "(calibration/<name>/samples.parquet): verdicts become probabilities over "
                   "plausible valves, through the physics")
    p.add_argument("--posterior-draws", type=int, default=50, metavar="N",
                   help="posterior draws (default 50)")


def valve_option(p) -> None:
    """Add --valve (the valve type, rom.valves) to a parser.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.

    Examples
    --------
    >>> import argparse
    >>> from studies.analyses.cli import valve_option
    >>> p = argparse.ArgumentParser()
    >>> valve_option(p)
    >>> p.parse_args(["--valve", "dsrv"]).valve
    'dsrv'
    """
    p.add_argument("--valve", metavar="TYPE", help="the valve type (rom.valves: poppet, dsrv); "
                   "'nominal' and key=value overrides are then that type's (default: the "
                   "type the design says, else the poppet)")


def _check_args(p):
    p.add_argument("design", help=DESIGN_HELP)
    envelope_options(p)
    posterior_options(p)
    valve_option(p)


def _other(args, attr: str = "design"):
    """The design of a non-poppet type the arguments name, or None for the poppet."""
    from rom.valves import valve_of
    from studies.analyses.other_valve import design_for

    design = design_for(getattr(args, attr), args.valve)
    return design if valve_of(design) != "poppet" else None


def _check(args) -> int:
    from studies.analyses import check
    from studies.analyses.other_valve import check_other

    other = _other(args)
    if other is not None:
        return check_other(other, args.flow, args.temp, args.name)
    r = check(parse_design_arg(args.design), envelope_of_args(args), name=args.name,
              cfg=load(args), posterior=args.posterior, posterior_draws=args.posterior_draws)
    print_result(r)
    return 0


def _compare_args(p):
    p.add_argument("designs", nargs="+", metavar="design", help=DESIGN_HELP)
    envelope_options(p)


def _compare(args) -> int:
    from studies.analyses import compare

    print_result(compare([parse_design_arg(d) for d in args.designs], envelope_of_args(args),
                         name=args.name, cfg=load(args)))
    return 0


def _map_args(p):
    p.add_argument("x", help="parameter on the x axis, e.g. orifice_diameter_mm")
    p.add_argument("y", help="parameter on the y axis, e.g. flow_lpm")
    p.add_argument("--base", default="nominal", help=f"the other parameters: {DESIGN_HELP}")
    p.add_argument("--source", choices=["rom", "surrogate", "physics"], default="rom")
    p.add_argument("--grid", type=int, nargs="+", default=[41], metavar="N",
                   help="points per side (N, or NX NY); default 41")
    p.add_argument("--x-range", type=float, nargs=2, metavar=("LO", "HI"))
    p.add_argument("--y-range", type=float, nargs=2, metavar=("LO", "HI"))
    p.add_argument("--continuation", type=int, default=0, metavar="N",
                   help="with flow_lpm on one axis: the bistable region computed by "
                   "continuation at N values of the other parameter, drawn over the map "
                   "(tens of seconds per value)")
    p.add_argument("--name", help="report folder name under analyses/")
    valve_option(p)


def _map(args) -> int:
    from studies.analyses import stability_map
    from studies.analyses.other_valve import map_other

    other = _other(args, "base")
    if other is not None:
        grid = args.grid[0] if len(args.grid) == 1 else tuple(args.grid)
        r = map_other(other, args.x, args.y, args.source, grid, args.x_range, args.y_range,
                      args.name)
        print(f"{other.valve} map {args.x} x {args.y}: stable share {r['stable_share']:.3f}; "
              f"eigenvalue margin and closed form agree on {r['agreement']:.4f} of the points")
        print(f"  report: {r['folder'] / 'report.md'}")
        return 0
    cfg = load(args)
    wb = model(cfg) if args.source == "surrogate" else None
    grid = args.grid[0] if len(args.grid) == 1 else tuple(args.grid)
    print_result(stability_map(args.x, args.y, parse_design_arg(args.base), args.source, grid,
                               x_range=args.x_range, y_range=args.y_range, wb=wb,
                               name=args.name, cfg=cfg, continuation=args.continuation))
    return 0


def _sensitivity_args(p):
    p.add_argument("--target", action="append", dest="targets", metavar="TARGET",
                   help="any output the model predicts: stability_margin, oaspl_worst_db, "
                        "p_hard, p_in_mpa (exact), ... (repeatable; default stability_margin "
                        "and oaspl_worst_db)")
    p.add_argument("--method", choices=["sobol", "morris"], default="sobol")
    p.add_argument("--n", type=int, default=512,
                   help="Sobol base samples (a power of 2) or Morris trajectories")
    p.add_argument("--name", help="report folder name under analyses/")


def _sensitivity(args) -> int:
    from studies.analyses import sensitivity

    targets = args.targets or ("stability_margin", "oaspl_worst_db")
    r = sensitivity(model(load(args)), targets, args.method, args.n, name=args.name)
    key = "ST" if args.method == "sobol" else "mu_star"
    print(f"{r.summary['surrogate_calls']:,} surrogate calls in {r.summary['seconds']} s")
    for t in r.table["target"].unique():
        sub = r.table[r.table["target"] == t].head(6).drop(columns="target")
        print(f"{t} (top 6 by {key}):")
        print(text_table(sub, ".3g"))
    print(f"  report: {r.folder / 'report.md'}")
    return 0


def _spectrum_args(p):
    p.add_argument("design", help=DESIGN_HELP)
    p.add_argument("--flow", type=float, metavar="LPM", help="operating flow (default: the "
                   "design's flow_lpm)")
    p.add_argument("--temp", type=float, metavar="DEGC", help="fluid temperature (default: "
                   "the design's fluid_temp_c)")
    p.add_argument("--no-simulate", action="store_true", help="the prediction only")
    p.add_argument("--name", help="report folder name under analyses/")


def _spectrum(args) -> int:
    from studies.analyses import spectrum
    from studies.common import as_design

    d = as_design(parse_design_arg(args.design))
    point = {k: v for k, v in (("flow_lpm", args.flow), ("fluid_temp_c", args.temp))
             if v is not None}
    r = spectrum(model(load(args)), d.replace(**point) if point else d,
                 simulate=not args.no_simulate, name=args.name)
    for k, v in r.summary.items():
        print(f"  {k}: {v:.4g}" if isinstance(v, float) else f"  {k}: {v}")
    print(text_table(r.table, ".1f"))
    print(f"  report: {r.folder / 'report.md'}")
    return 0


def _tolerance_args(p):
    p.add_argument("design", help=DESIGN_HELP)
    valve_option(p)
    p.add_argument("--n", type=int, help="Monte Carlo samples ([analyses] tolerance_samples)")
    p.add_argument("--verify", type=int, help="samples re-run with the physics "
                   "([analyses] verify_samples)")
    p.add_argument("--noise-limit-db", type=float, help="an absolute noise limit instead of "
                   "[spec]'s")
    envelope_options(p)
    posterior_options(p)


def _tolerance(args) -> int:
    from studies.analyses import tolerance
    from studies.analyses.other_valve import tolerance_other

    other = _other(args)
    if other is not None:
        r = tolerance_other(other, n=args.n or 64, name=args.name, flows=args.flow,
                            temps=args.temp)
        print(f"{other.valve} tolerance study, {len(r['samples'])} builds through the "
              "physics; yield per requirement:")
        print(text_table(pd.DataFrame([r["yield"]]), ".3f"))
        print(f"  report: {r['folder'] / 'report.md'}")
        return 0
    cfg = load(args)
    print_result(tolerance(model(cfg), parse_design_arg(args.design), n=args.n,
                           envelope=envelope_of_args(args),
                           noise_limit_db=args.noise_limit_db, verify=args.verify,
                           name=args.name, cfg=cfg, posterior=args.posterior,
                           posterior_draws=args.posterior_draws))
    return 0


CHECK = Command("check", "one design through the physics over the operating envelope: a "
                "verdict against [spec]", _check_args, _check, """examples:
  poppet check nominal
  poppet check artifacts/search/<study>/recommended.toml --flow 2 7 12 --temp 40
  poppet check nominal --set spec.regulation_pct=10""")
COMPARE = Command("compare", "several designs side by side over the envelope, with their "
                  "datasheets and spectra", _compare_args, _compare, """examples:
  poppet compare nominal orifice_diameter_mm=2.5 artifacts/search/<study>/recommended.toml""")
MAP = Command("map", "stability map of any two parameters (exact ROM, surrogate or physics)",
              _map_args, _map, """examples:
  poppet map orifice_diameter_mm flow_lpm                 # the paper's map, exact ROM
  poppet map spring_rate_n_per_mm inlet_volume_cm3 --base my.toml --source surrogate""")
SENSITIVITY = Command("sensitivity", "global sensitivity (SALib Sobol or Morris) on the "
                      "surrogate", _sensitivity_args, _sensitivity, """examples:
  poppet sensitivity                                      # Sobol, n = 512
  poppet sensitivity --method morris --n 50 --target p_hard --target p_in_mpa""")
SPECTRUM = Command("spectrum", "the predicted 1/3-octave spectrum of a design (intervals) "
                   "against the simulated one", _spectrum_args, _spectrum, """examples:
  poppet spectrum nominal --flow 4.5 --temp 0
  poppet spectrum orifice_diameter_mm=2.5,flow_lpm=7 --name cockpit-2.5mm""")
TOLERANCE = Command("tolerance", "manufacturing-tolerance yield against [spec] (Monte Carlo "
                    "on the surrogate, corrected by the physics)", _tolerance_args,
                    _tolerance, """examples:
  poppet tolerance nominal --flow 7 --temp 38 --ripple 600 --n 1000 --verify 50
  poppet tolerance my.toml --set 'tolerances.spring_preload_mm={ abs = 0.1 }'""")


__all__ = ["envelope_options", "envelope_of_args", "load", "model", "print_result",
           "posterior_options", "valve_option", "CHECK", "COMPARE", "MAP", "SENSITIVITY",
           "SPECTRUM", "TOLERANCE"]
