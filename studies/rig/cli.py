"""`poppet rig staircase|ramp|step|paper`: the virtual test rig on the command line."""

from __future__ import annotations

from rom.console import Command, text_table
from studies.common import parse_design_arg

HELP = ("a design file (.toml), 'nominal', or overrides such as orifice_diameter_mm=2.5 "
        "(several: one run, batched)")


def _arguments(p) -> None:
    p.add_argument("procedure", choices=["staircase", "ramp", "step", "paper"])
    p.add_argument("designs", nargs="*", metavar="design", help=HELP)
    p.add_argument("--flows", type=float, nargs="+", metavar="LPM",
                   help="staircase: the flows held in turn (default: [rig] staircase_ma "
                        "through the command -> flow map)")
    p.add_argument("--from", dest="flow_a", type=float, metavar="LPM",
                   help="ramp / step: flow A (default from [rig])")
    p.add_argument("--to", dest="flow_b", type=float, metavar="LPM",
                   help="ramp / step: flow B (default from [rig])")
    p.add_argument("--rate", type=float, metavar="LPM_PER_S", help="ramp rate (default: the "
                   "first [rig] ramp_rates_ma_per_s through the map)")
    p.add_argument("--ripple", choices=["on", "off"], help="default: on for the staircase "
                   "and ramps, off for the step")
    p.add_argument("--measured", metavar="FILE.csv", help="a measurement file "
                   "(docs/measurements.md) drawn over the staircase")
    p.add_argument("--temp", type=float, metavar="DEGC", help="fluid temperature of every "
                   "design (default: each design's own; the step: [spec] rated_temp_c, the "
                   "opening transient's)")
    p.add_argument("--no-continuation", action="store_true", help="ramp: leave out the "
                   "continuation's criticality and fold of cycles (seconds per design)")
    p.add_argument("--name", help="output folder under rig/ (default procedure-time)")
    p.add_argument("--valve", metavar="TYPE", help="the valve type (rom.valves): 'nominal' "
                   "and overrides are then that type's; a non-poppet type runs its own ramps "
                   "(ramp only)")


def _run(args) -> int:
    from rom.config import load_config
    from studies.rig import bench

    other = _other_valve(args)
    if other is not None:
        return _ramp_other(other, args)
    cfg = load_config(args.config, args.set)
    rc = cfg.rig
    designs = [parse_design_arg(d) for d in args.designs] or ["nominal"]
    temp = args.temp
    if temp is None and args.procedure == "step":  # the spec's opening transient
        temp = cfg.spec.rated_temp_c
    if temp is not None:
        designs = _at_temperature(designs, temp)
    ripple = None if args.ripple is None else args.ripple == "on"
    progress = False if args.no_progress else None
    if args.procedure == "paper":
        r = bench.rig_paper(rc, args.name, progress=progress)
    elif args.procedure == "staircase":
        r = bench.rig_staircase(designs, args.flows, rc, ripple=ripple is not False,
                                measured=args.measured, name=args.name, progress=progress)
    elif args.procedure == "ramp":
        r = bench.rig_ramp(designs, args.flow_a, args.flow_b, args.rate, rc,
                           ripple=ripple is not False, name=args.name, progress=progress,
                           continuation=not args.no_continuation)
    else:
        a = 0.0 if args.flow_a is None and args.flow_b is None else args.flow_a
        b = cfg.spec.rated_flow_lpm if args.flow_a is None and args.flow_b is None else \
            args.flow_b
        r = bench.rig_step(designs, a, b, rc, ripple=bool(ripple), name=args.name)
    print(text_table(key_columns(r.figures), ".4g"))
    print(f"  report: {r.folder / 'report.md'}")
    return 0


def _other_valve(args):
    """The one design of another valve type the arguments name, or None (the poppet)."""
    from rom.errors import InvalidOptionError
    from rom.valves import valve_of
    from studies.analyses.other_valve import design_for

    designs = [design_for(d, args.valve) for d in (args.designs or ["nominal"])]
    kinds = {valve_of(d) for d in designs}
    if kinds == {"poppet"}:
        return None
    if len(designs) != 1 or args.procedure != "ramp":
        raise InvalidOptionError(f"a {sorted(kinds - {'poppet'})[0]} design runs the ramp "
                                 "procedure, one design at a time")
    return designs[0]


def _ramp_other(design, args) -> int:
    from studies.analyses.other_valve import ramp_other

    rates = (args.rate,) if args.rate else (1.0, 0.5, 0.25)
    r = ramp_other(design, args.flow_a, args.flow_b, rates, args.name,
                   continuation=not args.no_continuation)
    print(text_table(r["table"], ".4g"))
    if len(r["theory"]):
        print(text_table(r["theory"], ".5g"))
    print(f"  report: {r['folder'] / 'report.md'}")
    return 0


def key_columns(figures):
    """What the console shows of a rig table: the label first, the figures without the
    designs' own fields (they are in the report and the CSV) and the 1/3-octave bands.

    Parameters
    ----------
    figures : pandas.DataFrame
        A rig table (`RigResult.figures`).

    Returns
    -------
    pandas.DataFrame
        Its columns less the toct_* bands and the design fields (flow_lpm kept), label first.

    Examples
    --------
    >>> import pandas as pd
    >>> from studies.rig.cli import key_columns
    >>> f = pd.DataFrame({"flow_lpm": [7.0], "seat_diameter_mm": [5.0], "toct_1000_db": [50.0],
    ...                   "p_in_mpa": [1.1], "label": ["nominal"]})
    >>> list(key_columns(f).columns)
    ['label', 'flow_lpm', 'p_in_mpa']
    """
    from rom.design import DESIGN_COLUMNS

    drop = [c for c in figures.columns if c.startswith("toct_")
            or c in DESIGN_COLUMNS and c != "flow_lpm"]
    show = figures.drop(columns=drop)
    if "label" in show.columns:
        show = show[["label", *[c for c in show.columns if c != "label"]]]
    return show


def _at_temperature(designs, temp_c: float) -> list:
    """The designs (Design, overrides or file paths) at fluid temperature temp_c: a file
    keeps its name as the label."""
    from pathlib import Path

    from rom.design import Design
    from studies.common import as_design

    out = []
    for d in designs:
        if isinstance(d, dict):
            out.append({**d, "fluid_temp_c": temp_c})
        elif isinstance(d, Design):
            out.append(d.replace(fluid_temp_c=temp_c))
        else:
            out.append((Path(str(d)).stem, as_design(d).replace(fluid_temp_c=temp_c)))
    return out


RIG = Command("rig", "the virtual test rig: the paper's staircase, ramps and steps as "
              "simulations", _arguments, _run, """examples:
  poppet rig staircase nominal orifice_diameter_mm=2.5
  poppet rig ramp nominal --from 9 --to 4 --rate 0.5
  poppet rig step nominal                # the spec's opening transient: 0 -> 7 L/min, 40 degC
  poppet rig staircase rec.toml --temp 80
  poppet rig staircase nominal --measured bench.csv
  poppet rig paper                      # the four pistons: staircase, 3 ramps, step""")


__all__ = ["HELP", "key_columns", "RIG"]
