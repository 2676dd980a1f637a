"""`poppet`: the argument parser, logging set-up and exit codes.

Exit codes: 0 done; 1 failed or infeasible (an incomplete dataset, a search without a
recommendation, a missing model or dataset); 2 bad usage or input (an unknown option, key or
value); 3 locked (another process writes the same dataset, registry or study)."""

from __future__ import annotations

import argparse
import logging
import sys

from poppet import commands
from rom.errors import LockedError, WorkbenchError
from studies.common import DESIGN_HELP

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_LOCKED = 0, 1, 2, 3

EPILOG = """\
exit codes: 0 done, 1 failed or infeasible, 2 bad usage or input, 3 locked by another process.
outputs go to $ARTIFACTS_DIR (default ./artifacts of the current folder); `poppet where` says
which folder that is. `poppet COMMAND --help` shows each command's options and examples."""

EXAMPLES = {
    "dataset": """examples:
  poppet dataset                      # the default 4,000 + 1,000 designs on a local Dask cluster
  poppet dataset --n 200 --name small --in-process
  poppet dataset --set 'space.flow_lpm={ lo = 2, hi = 10 }'
re-running the same command resumes an interrupted dataset; --overwrite replaces it.""",
    "train": """examples:
  poppet train
  poppet train --set training.variant=\\"ensemble:released\\" --set training.compare=[]""",
    "search": """examples:
  poppet search --trials 200
  poppet search --trials 100 --multi-objective --study pareto
  poppet search --base nominal --vary orifice_diameter_mm   # the paper's retrofit question
  poppet search --set spec.regulation_pct=10 --set spec.require_stable=true
  poppet search --objective band:200-800    # the cockpit band instead of the OASPL
  poppet search --set 'installation.inlet_volume_cm3=[6, 10]'   # your installation only
  poppet search --set installation.risk='"cvar:0.9"'   # not the worst case: a CVaR""",
    "nightly": """examples:
  poppet nightly --n 500              # cron: one round per night; exits 3 if a round runs""",
    "paper": """examples:
  poppet paper                        # into $ARTIFACTS_DIR/paper/
  poppet paper --method reference --out /tmp/paper""",
    "bench": """examples:
  poppet bench                        # every benchmark (from a source checkout)""",
    "config": """examples:
  poppet config > my.toml             # the embedded defaults, to copy and edit
  poppet config --set dataset.n=100   # the resolved config after overrides
  poppet dataset --config my.toml""",
    "where": """examples:
  poppet where                        # ./artifacts of this folder, or $ARTIFACTS_DIR
  ARTIFACTS_DIR=/data/poppet poppet where""",
    "describe": """examples:
  poppet describe design              # every design parameter: unit, nominal, valid range
  poppet describe outputs             # every output column of evaluate() and the dataset
  poppet describe outputs --markdown > docs/outputs.md""",
}


def _config_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", metavar="FILE",
                   help="TOML config (default: the embedded one; `poppet config` prints it)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override one config key (value in TOML syntax); repeatable")
    p.add_argument("--sets", default="", metavar="'A.B=1 C.D={ lo = 1, hi = 2 }'",
                   help="several overrides in one string (how `make ... SET=` passes them): "
                        "a new one starts at each `section.key=`; ';' also separates")


COMMAND_GROUP = "poppet_workbench.commands"


def application_commands() -> list:
    """The subcommands the applications declare (entry points COMMAND_GROUP, each a
    rom.console.Command), in their registration order.

    Returns
    -------
    list of rom.console.Command
        The loaded commands (importing each application's module).

    Examples
    --------
    >>> from poppet.cli import application_commands
    >>> "rig" in [c.name for c in application_commands()]
    True
    """
    from importlib.metadata import entry_points

    return [ep.load() for ep in entry_points(group=COMMAND_GROUP)]


def build_parser() -> argparse.ArgumentParser:
    """The `poppet` argument parser: the global options, the core subcommands and those the
    applications declare (`application_commands`), each with its help and examples.

    Returns
    -------
    argparse.ArgumentParser
        The parser; a parsed subcommand's `fn` is the function that runs it.

    Examples
    --------
    >>> from poppet.cli import build_parser
    >>> args = build_parser().parse_args(["describe", "design"])
    >>> args.command, args.what, args.fn.__name__
    ('describe', 'design', 'describe')
    """
    from rom import __version__

    ap = argparse.ArgumentParser(
        prog="poppet", description="Surrogate and reduced-order-model workbench for cone "
        "poppet valves.", epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--version", action="version", version=f"poppet {__version__}")
    ap.add_argument("-q", "--quiet", action="store_true", help="warnings and errors only")
    ap.add_argument("--no-progress", action="store_true",
                    help="no progress bar or progress lines")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def add(name: str, helptext: str, fn, examples: str | None = None):
        p = sub.add_parser(name, help=helptext, description=helptext,
                           epilog=examples or EXAMPLES.get(name),
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        p.set_defaults(fn=fn)
        return p

    p = add("dataset", "simulate the Latin hypercube into a Parquet dataset (resumable)",
            commands.dataset)
    _config_options(p)
    p.add_argument("--n", type=int, help="training designs (dataset.n); holdout adds 25 %%")
    p.add_argument("--seed", type=int, help="sampling seed (dataset.seed)")
    p.add_argument("--name", help="dataset name (dataset.name)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="an existing Dask scheduler (dataset.scheduler)")
    p.add_argument("--workers", type=int, help="LocalCluster workers (dataset.workers)")
    p.add_argument("--in-process", action="store_true", help="no Dask")
    p.add_argument("--overwrite", action="store_true", help="replace an existing dataset")

    p = add("train", "fit, evaluate and register the surrogates (first one is promoted)",
            commands.train)
    _config_options(p)

    p = add("search", "Optuna design search on the surrogate, re-verified with the physics",
            commands.search)
    _config_options(p)
    p.add_argument("--trials", type=int, help="Optuna trials (search.n_trials)")
    p.add_argument("--storage", metavar="URL",
                   help="Optuna storage URL (default: a journal file under studies/)")
    p.add_argument("--study", help="study name (search.study); an existing one is resumed")
    p.add_argument("--multi-objective", action="store_true",
                   help="noise against the regulation spread (p_in max - min): a Pareto front")
    p.add_argument("--base", help=f"the design the unsearched parameters come from (a "
                   f"retrofit's also the spec's reference): {DESIGN_HELP}")
    p.add_argument("--vary", metavar="P1,P2", help="search only these parameters "
                   "(search.parameters), e.g. orifice_diameter_mm: a retrofit of --base")
    p.add_argument("--no-append", action="store_true", help="do not add the verified points "
                   "to the training dataset (search.append_verified = false)")
    p.add_argument("--objective", help="the noise minimized (search.objective): 'oaspl' "
                   "(default, both attractors) or 'band:LO-HI' in Hz, e.g. band:200-800")
    p.add_argument("--reference", metavar="nominal|base|FILE", help="the design whose "
                   "figures the spec's relative limits are taken on (default: [spec] reference, "
                   "the nominal; a retrofit --vary: its --base)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run the verification's "
                   "physics on this Dask scheduler (default: dataset.scheduler; '' here)")

    p = add("nightly", "one retraining round: grow the data, train a challenger, gated "
            "promotion", commands.nightly)
    _config_options(p)
    p.add_argument("--n", type=int, help="new designs this round (nightly.n)")

    p = add("paper", "reproduce the paper's observations (figures and summary.md)",
            commands.paper)
    p.add_argument("--out", metavar="DIR", help="output folder (default $ARTIFACTS_DIR/paper)")
    p.add_argument("--method", choices=["fast", "reference"], default="fast")

    p = add("bench", "speed and accuracy benchmarks (a source checkout's benchmarks/)",
            commands.bench)
    p.add_argument("args", nargs=argparse.REMAINDER, help="passed to each benchmark")

    p = add("config", "print the config: every key with its default, unit and meaning (or, "
            "with --config/--set/--json, the resolved values as JSON); checks it",
            commands.config)
    _config_options(p)
    p.add_argument("--json", action="store_true", help="the resolved values as JSON")

    p = add("describe", "the design parameters or the output columns, with units and meaning",
            commands.describe)
    p.add_argument("what", choices=["design", "outputs"])
    p.add_argument("--markdown", action="store_true",
                   help="outputs as Markdown: docs/outputs.md is this output")

    add("where", "the folders the workbench reads and writes, and how they were chosen",
        commands.where)

    for cmd in application_commands():  # declared by the packages that own them
        p = add(cmd.name, cmd.help, cmd.run, cmd.examples)
        _config_options(p)
        cmd.arguments(p)
    return ap


def main(argv=None) -> int:
    """Run `poppet` (the console script): parse the arguments, set up logging, run the
    subcommand and turn its errors into a message on stderr and an exit code.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after ``poppet``; default ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit code: 0 done, 1 failed or infeasible (a WorkbenchError that is not a
        ValueError, an OSError), 2 bad usage or input (a WorkbenchError that is a
        ValueError), 3 locked (LockedError), 130 interrupted. Argparse exits with 2 itself
        on an unknown option (SystemExit).

    Examples
    --------
    From the shell: ``poppet describe design``.

    >>> from poppet.cli import main
    >>> main(["where"])  # doctest: +SKIP
    0
    """
    from rom.console import configure_logging

    args = build_parser().parse_args(argv)
    configure_logging(logging.WARNING if args.quiet else logging.INFO)
    if hasattr(args, "sets"):
        from rom.config import split_assignments

        args.set = [*split_assignments(args.sets), *args.set]
    try:
        return args.fn(args)
    except LockedError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_LOCKED
    except WorkbenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE if isinstance(exc, ValueError) else EXIT_FAILED
    except OSError as exc:  # the machine's answer (a folder that cannot be made, a full disk)
        where = f": {exc.filename}" if exc.filename else ""
        print(f"error: {exc.strerror or exc}{where} (is ARTIFACTS_DIR a folder this user can "
              "write?)", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("interrupted: what was stored is kept; the same command resumes",
              file=sys.stderr)
        return 130


__all__ = ["EPILOG", "EXAMPLES", "COMMAND_GROUP", "application_commands", "build_parser", "main"]
