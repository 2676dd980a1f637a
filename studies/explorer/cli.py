"""`poppet explore`: serve the design explorer on this machine (127.0.0.1) and open it in the
browser. `add_arguments(parser)` declares the options, `run(args)` serves until Ctrl-C and
returns the exit code (0 stopped, 1 cannot serve, 2 bad input). Also runnable as
`python -m studies.explorer.cli`."""

from __future__ import annotations

import argparse
import logging
import sys
import webbrowser

from rom import Design
from rom.errors import WorkbenchError

log = logging.getLogger(__name__)

HELP = ("the design explorer: a local web app with live predictions, stability map, spectrum, "
        "p-Q characteristic, physics verification and saved designs")
EXAMPLES = """examples:
  poppet explore                              # the champion of model 'default', port 5006
  poppet explore --design artifacts/search/<study>/recommended.toml
  poppet explore --model small --port 0 --no-browser   # a free port; prints the address
  poppet explore --valve dsrv                 # a relief valve (its model 'dsrv' if trained)"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare `poppet explore`'s options on a parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The parser: --model, --valve, --port, --host, --design and --no-browser are added.

    Examples
    --------
    >>> import argparse
    >>> from studies.explorer.cli import add_arguments
    >>> p = argparse.ArgumentParser()
    >>> add_arguments(p)
    >>> a = p.parse_args(["--port", "0", "--no-browser"])
    >>> a.port, a.host, a.no_browser
    (0, '127.0.0.1', True)
    """
    parser.add_argument("--model", default=None, metavar="NAME",
                        help="registered model whose champion predicts (default: 'default', "
                        "a dsrv's 'dsrv'); without one the page still shows the exact ROM "
                        "and the physics")
    parser.add_argument("--valve", metavar="TYPE", help="the valve type (rom.valves: poppet, "
                        "dsrv; default: the --design file's, else the poppet)")
    parser.add_argument("--port", type=int, default=5006, metavar="N",
                        help="port (default 5006; 0 picks a free one)")
    parser.add_argument("--host", default="127.0.0.1", metavar="ADDRESS",
                        help="the address served (default 127.0.0.1: this machine only); "
                        "another (0.0.0.0: every interface) lets others reach a page that "
                        "has no authentication")
    parser.add_argument("--design", metavar="FILE",
                        help="start from this design file (.toml, as Design.to_toml and the "
                        "search write) instead of the nominal")
    parser.add_argument("--no-browser", action="store_true",
                        help="do not open a browser; just print the address")


def run(args) -> int:
    """Serve the explorer until Ctrl-C (`poppet explore`), opening it in the browser unless
    no_browser.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (`add_arguments`): model, valve, port, host, design, no_browser.

    Returns
    -------
    int
        The exit code: 0 stopped, 1 cannot serve (the port taken), 2 bad input (a design
        file, valve type or port).

    Examples
    --------
    From the shell: ``poppet explore --model small --port 0 --no-browser``.

    >>> from studies.explorer.cli import main
    >>> main(["--port", "0", "--no-browser"])  # doctest: +SKIP
    0
    """
    from rom.valves import valve_of, valve_type
    from studies.explorer.params import ExplorerError
    from studies.explorer.server import ExplorerServer

    design = None
    valve = getattr(args, "valve", None)
    try:
        if valve:
            valve_type(valve)
        if getattr(args, "design", None):
            design = Design.from_toml(args.design)
            if valve and valve_of(design) != valve:
                raise ExplorerError(f"--valve {valve} but {args.design} is a "
                                    f"{valve_of(design)}")
    except WorkbenchError as exc:
        print(f"error: --design/--valve: {exc}", file=sys.stderr)
        return 2
    valve = valve or (valve_of(design) if design is not None else "poppet")
    model = args.model or ("default" if valve == "poppet" else valve)
    try:
        server = ExplorerServer(model=model, design=design, port=args.port, valve=valve,
                                address=getattr(args, "host", "127.0.0.1"))
    except ExplorerError as exc:
        print(f"error: --port: {exc}", file=sys.stderr)
        return 2
    try:
        server.start()
    except OSError as exc:
        print(f"error: {exc.strerror or exc} (another program on port {server.port}? give "
              "another with --port, or --port 0 for a free one)", file=sys.stderr)
        return 1
    if server.workbench() is None:
        print(f"warning: model {model!r} does not load (the page says why): the "
              "learned predictions are off; the exact ROM and the physics still work",
              file=sys.stderr)
    if server.address not in ("127.0.0.1", "localhost", "::1"):
        print(f"warning: serving on {server.address}: anyone who reaches this address and "
              "port can use the explorer (it has no authentication, and it runs the physics "
              "for them); serve on 127.0.0.1 unless the network is yours", file=sys.stderr)
    print(f"poppet explore: serving {server.url} (Ctrl-C stops)", flush=True)
    if not args.no_browser:
        webbrowser.open(server.url)
    try:
        server.wait()
    except KeyboardInterrupt:
        print("stopped", file=sys.stderr)
    finally:
        server.stop()
    return 0


def main(argv=None) -> int:
    """`python -m studies.explorer.cli`: parse the options, log to stderr, `run`.

    Parameters
    ----------
    argv : list of str, optional
        The options; default ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit code of `run`.

    Examples
    --------
    From the shell: ``python -m studies.explorer.cli --port 0 --no-browser``.

    >>> from studies.explorer.cli import main
    >>> main(["--valve", "dsrv", "--no-browser"])  # doctest: +SKIP
    0
    """
    parser = argparse.ArgumentParser(prog="poppet explore", description=HELP, epilog=EXAMPLES,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(parser)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)-7s %(name)s: "
                        "%(message)s", datefmt="%Y-%m-%d %H:%M:%S")
    return run(args)


if __name__ == "__main__":
    sys.exit(main())


__all__ = ["HELP", "EXAMPLES", "add_arguments", "run", "main"]
