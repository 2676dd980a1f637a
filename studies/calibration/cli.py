"""`poppet calibrate MEASURED.csv`: the command-line face of `calibrate` (the caller wires
`add_arguments` and `run` into its parser; errors deriving from WorkbenchError are printed
by the caller). Exit codes: 0 calibrated (a chain short of convergence is printed as a
warning), 1 failed (fewer than 50 effective samples, or the physics contradicts the
surrogate's posterior: importance efficiency below 0.05), 2 bad input."""

from __future__ import annotations

import argparse

from studies.calibration.priors import DEFAULT_SPECS, PriorError, default_specs

EXAMPLES = """examples:
  poppet calibrate rig.csv                                   # the default parameters
  poppet calibrate rig.csv --base valve.toml --name valve-A
  poppet calibrate rig.csv --params discharge_coeff,jet_force_coeff,level_offset_db
  poppet calibrate rig.csv --prior 'jet_force_coeff=normal(0.5, 0.1)[0.2, 1]' --prior my.toml
  poppet calibrate rig.csv --holdout P07,P12 --sigma spl_db=2   # held-out points compared
  poppet calibrate dsrv-rig.csv --valve dsrv                 # a dsrv, its own priors
default priors: """ + "; ".join(f"{k} {v}" for k, v in DEFAULT_SPECS.items()) + (
    "\na dsrv's: " + "; ".join(f"{k} {v}" for k, v in default_specs("dsrv").items()))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``poppet calibrate`` (the epilog lists the default priors).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser; gains the arguments and its epilog.
    """
    parser.epilog = EXAMPLES  # with the default priors: replaces the Command's examples
    parser.add_argument("measured", help="measurement file (CSV, docs/measurements.md)")
    parser.add_argument("--base", help="the design absent columns come from: a design file "
                        "(.toml), 'nominal', or overrides such as orifice_count=4")
    parser.add_argument("--valve", metavar="TYPE", help="the valve type (rom.valves: poppet, "
                        "dsrv) when --base does not say it; its nominal is the default base")
    parser.add_argument("--params", metavar="P1,P2",
                        help="parameters to calibrate (default: the default set; "
                             "level_offset_db is the SPL offset)")
    parser.add_argument("--prior", action="append", metavar="SPEC|FILE.toml",
                        help="a prior, NAME=uniform(lo, hi[, p_zero=q]), "
                             "NAME=normal(mean, sd)[lo, hi], NAME=lognormal(median, "
                             "sd_log)[lo, hi], or a TOML table of them; repeatable")
    parser.add_argument("--sigma", action="append", default=[], metavar="OUTPUT=SD",
                        help="default sigma of an output whose <output>_sigma column is "
                             "absent, e.g. spl_db=2; repeatable")
    parser.add_argument("--model-error", action="append", default=[], metavar="OUTPUT=SD",
                        help="model error of an output added to its variance "
                             "(default: studies.calibration.MODEL_ERROR)")
    parser.add_argument("--holdout", metavar="ID,ID|FILE.csv",
                        help="point_ids kept out of the fit, or a second measurement file: "
                             "the posterior predictive is compared with them")
    parser.add_argument("--name", help="output folder name under calibration/ "
                        "(default calibration-<time>)")
    parser.add_argument("--route", choices=["surrogate", "physics"], default="surrogate",
                        help="MCMC on the local surrogate (default) or on the physics")
    parser.add_argument("--method", choices=["fast", "reference"], default="fast",
                        help="the physics the model is (reference: LSODA, ~100x slower)")
    parser.add_argument("--bands", choices=["auto", "compare", "tempered", "fit"],
                        default="auto", help="how measured 1/3-octave bands enter: auto "
                        "(compared only when spl_db is measured, else tempered: a point's "
                        "bands weigh as one value), compare, tempered, fit")
    parser.add_argument("--walkers", type=int, default=32)
    parser.add_argument("--max-steps", type=int, default=10_000)
    parser.add_argument("--rounds", type=int, default=4,
                        help="surrogate refinement rounds at most")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-write", action="store_true", help="print only, write nothing")


def _pairs(items, what: str) -> dict:
    out = {}
    for item in items:
        key, sep, val = item.partition("=")
        try:
            out[key.strip()] = float(val)
        except ValueError:
            raise PriorError(f"{what} {item!r}: expected OUTPUT=NUMBER, e.g. spl_db=2") from None
        if not sep:
            raise PriorError(f"{what} {item!r}: expected OUTPUT=NUMBER")
    return out


def _base(text):
    if text is None or text.endswith(".toml") or text == "nominal":
        return text
    out = {}
    for part in text.split(","):
        key, sep, val = part.partition("=")
        if not sep:
            raise PriorError(f"--base {text!r}: expected a .toml file, 'nominal' or "
                             "NAME=VALUE,...")
        try:
            out[key.strip()] = float(val)
        except ValueError:
            out[key.strip()] = val.strip()
        if key.strip() == "orifice_count":
            out["orifice_count"] = int(out["orifice_count"])
    return out


def run(args) -> int:
    """Run the calibration of the parsed `args`; print the summary; 0 or 1.

    Parameters
    ----------
    args : argparse.Namespace
        The arguments of `add_arguments`.

    Returns
    -------
    int
        0, or 1 when the chain has fewer than 50 effective samples or the physics check's
        importance efficiency is under 0.05.

    Raises
    ------
    PriorError
        Too few walkers (< 8), steps (< 100) or rounds (< 0), a ``--sigma`` or
        ``--model-error`` that is not OUTPUT=NUMBER (or not a measured output with a sigma), a
        bad ``--base``, or what `calibrate` raises.
    MeasurementError
        A measurement file that cannot be read.

    Examples
    --------
    >>> import argparse
    >>> from studies.calibration.cli import add_arguments, run
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> run(parser.parse_args(["rig.csv", "--params", "discharge_coeff"]))  # doctest: +SKIP
    calibration calibration-...: ... points, ... posterior samples, ...
    0
    """
    from rom.console import text_table
    from studies.calibration.core import calibrate
    from studies.measurements import MEASURED_OUTPUTS

    for flag in ("walkers", "max_steps", "rounds"):
        if getattr(args, flag) < (8 if flag == "walkers" else 0 if flag == "rounds" else 100):
            raise PriorError(f"--{flag.replace('_', '-')}={getattr(args, flag)} is too small")
    model_error = _pairs(args.model_error, "--model-error")
    bad = [k for k in model_error if k not in MEASURED_OUTPUTS or k == "self_excited"]
    if bad:
        raise PriorError(f"--model-error for {bad}: not a measured output with a sigma")
    holdout = args.holdout
    if holdout and not holdout.endswith(".csv"):
        holdout = [h.strip() for h in holdout.split(",") if h.strip()]
    res = calibrate(args.measured, base=_base(args.base), params=args.params,
                    priors=args.prior, valve=args.valve, name=args.name,
                    write=not args.no_write,
                    default_sigma=_pairs(args.sigma, "--sigma"), holdout=holdout,
                    model_error=model_error, route=args.route, method=args.method,
                    walkers=args.walkers, max_steps=args.max_steps, rounds=args.rounds,
                    seed=args.seed, bands=args.bands)
    cols = ["parameter", "q05", "q50", "q95", "q01", "q99", "width_ratio", "ess", "rhat"]
    table = res.summary[cols].copy()
    table.insert(1, "status", [res.identifiability["status"].get(p, "")
                               for p in table["parameter"]])
    d = res.diagnostics
    print(f"calibration {res.name}: {res.measurements.n} points, "
          f"{len(res.samples)} posterior samples, {res.timing['total_s']:.0f} s "
          f"({'converged' if d['converged'] else 'NOT converged'}: tau max "
          f"{max(d['tau'].values()):.0f} steps, ESS min {min(d['ess'].values()):.0f}, "
          f"R-hat max {max(d['rhat'].values()):.3f})")
    print(text_table(table, ".4g"))
    for s in res.identifiability["sentences"]:
        print(f"  {s}")
    for n in res.notes:
        print(f"  note: {n}")
    chk = res.physics_check
    if "importance_efficiency" in chk:
        print(f"  physics check at {chk['draws']} posterior draws: importance efficiency "
              f"{chk['importance_efficiency']:.2f}")
    if "heldout" in chk and chk["heldout"].get("values"):
        h = chk["heldout"]
        print(f"  held-out: predictive median within 2 sigma for {h['within_2sigma']:.0%} "
              f"of {h['values']} values")
    if res.folder is not None:
        print(f"  calibrated design: {res.folder / 'calibrated.toml'}")
        print(f"  report: {res.folder / 'report.md'}")
    if not d["converged"]:
        print("  WARNING: the chain is not converged (R-hat or length): read the intervals "
              "with care, or run with a larger --max-steps")
    failed = (min(d["ess"].values()) < 50 or chk.get("importance_efficiency", 1.0) < 0.05)
    return 1 if failed else 0


__all__ = ["EXAMPLES", "add_arguments", "run"]
