"""`datasheet`: the static function of designs against [spec] in milliseconds, no simulation.
The exact equilibrium over flow and temperature gives the pressure-flow characteristic (the
regulation band shaded, stroke-limit points marked), the cracking pressure (docs/physics.md §6.1),
the pressure override, the stroke reserve at rated flow and the static verdict, so a valve
engineer sees whether a design still regulates before asking the physics for its noise
(`check`) or its transient (`--transient`)."""

from __future__ import annotations

import pandas as pd

from rom.console import Command, markdown_table
from studies.analyses.common import (
    AnalysisError,
    AnalysisResult,
    analysis_folder,
    envelope_of,
    labelled_designs,
    spec_limits,
    write_report,
)

COLUMNS = ["design", "verdict", "cracking_pressure_mpa", "p_in_min_mpa", "p_in_max_mpa",
           "p_in_rated_mpa", "override_mpa", "stroke_reserve_rated", "on_stop_points"]


def datasheet(designs, envelope=None, labels=None, transient: bool = False,
              name: str | None = None, write: bool = True, cfg=None) -> AnalysisResult:
    """Per design (a Design, dict of overrides or design file; one or a list): the static
    figures over the envelope's (flow, temperature) points and the static verdict against
    [spec] (regulation band, stroke reserve, cracking pressure), failures named; the p-Q
    curves (exact equilibrium, 0.25-12 L/min, every envelope temperature) in `extra['pq']`.
    transient: also the opening transient (physics) against the spec.

    Parameters
    ----------
    designs : Design, dict, path or list of them
        The designs.
    envelope : Envelope or dict, optional
        The envelope's (flow, temperature) points; default the config's search envelope.
    labels : list of str, optional
        The designs' labels; default each design's own (file stem or changes).
    transient : bool
        Also run the opening transient at rated flow and temperature.
    name : str, optional
        The report's folder name under ``$ARTIFACTS_DIR/analyses/``; default
        ``datasheet-<local time>``.
    write : bool
        Write the report (report.md, datasheet.csv, pq.csv, plots/); False computes only.
    cfg : Config, optional
        A loaded config for [spec] and [search]; default the embedded one.

    Returns
    -------
    AnalysisResult
        ``summary``: ``designs``, ``passing`` (the labels with a PASS) and
        ``p_in_band_mpa`` (the band, MPa); ``table``: one row per design, the `COLUMNS`
        (pressures in MPa), with the transient's ``overshoot_pct`` and ``settling_ms``
        when asked, and ``failures``; ``extra["pq"]``: the p-Q curves.

    Raises
    ------
    AnalysisError
        A bad argument (a non-bool `transient`, no designs, labels of another count, a bad
        envelope) or a spec that cannot be resolved.

    Examples
    --------
    >>> from studies.analyses.datasheet import datasheet
    >>> r = datasheet([{}, {"seat_diameter_mm": 4.5}], envelope={"fluid_temp_c": [40.0]},
    ...               write=False)
    >>> r.summary["designs"], r.table["verdict"].iloc[0]
    (['nominal', 'seat_diameter_mm=4.5'], 'PASS')
    """
    from studies.spec import datasheet as sheet
    from studies.spec import static_check, transient_check

    if not isinstance(transient, bool):
        raise AnalysisError(f"transient={transient!r} must be True or False")
    items = designs if isinstance(designs, (list, tuple)) else [designs]
    ds, labels = labelled_designs(items, labels, "datasheet")
    env = envelope_of(envelope, cfg)
    limits = spec_limits(env, cfg, noise=False, transient=transient)
    static = static_check(ds, env, limits)
    table = static.assign(design=labels)
    table["verdict"] = ["PASS" if ok else "FAIL" for ok in table["static_ok"]]
    table["failures"] = ["; ".join(f) for f in table["failures"]]
    if transient:
        tr = transient_check(ds, limits).reset_index(drop=True)
        table = pd.concat([table, tr.drop(columns=["transient_failures"])], axis=1)
        table.loc[~tr["transient_ok"].to_numpy(bool), "verdict"] = "FAIL"
        table["failures"] = ["; ".join(x for x in (a, "; ".join(b)) if x)
                             for a, b in zip(table["failures"], tr["transient_failures"])]
    shown = [*COLUMNS, *(c for c in ("overshoot_pct", "settling_ms") if c in table),
             "failures"]
    table = table[shown]
    curves = sheet.pq_curves(dict(zip(labels, ds)), sorted(set(env.fluid_temp_c)))
    folder = analysis_folder("datasheet", name, write)
    if folder is not None:
        table.to_csv(folder / "datasheet.csv", index=False)
        curves.to_csv(folder / "pq.csv", index=False)
        sheet.plot_pq(curves, limits, env.flow_lpm, folder / "plots" / "pq.png")
        for i, (d, lab) in enumerate(zip(ds, labels)):
            d.to_toml(folder / f"design-{i}.toml", note=lab)
        write_report(folder, [
            f"# Datasheet: {', '.join(labels)}", "", markdown_table(pd.DataFrame(
                limits.rows())), "", markdown_table(table), "",
            "![pressure-flow characteristic](plots/pq.png)", "",
            "Static figures from the exact equilibrium (no simulation); the noise and the "
            "self-excited points are `poppet check`'s. Curves: pq.csv."])
    summary = {"designs": labels, "passing": [lab for lab, v in
                                              zip(labels, table["verdict"]) if v == "PASS"],
               "p_in_band_mpa": (limits.p_in_lo_mpa, limits.p_in_hi_mpa)}
    return AnalysisResult("datasheet", summary, table, folder, {"pq": curves})


def _arguments(p) -> None:
    from studies.analyses.cli import envelope_options
    from studies.common import DESIGN_HELP

    p.add_argument("designs", nargs="+", metavar="design", help=DESIGN_HELP)
    p.add_argument("--transient", action="store_true",
                   help="also the opening transient (the physics, about 0.1 s a design)")
    envelope_options(p)


def _run(args) -> int:
    from studies.analyses.cli import envelope_of_args, load, print_result
    from studies.common import parse_design_arg

    r = datasheet([parse_design_arg(d) for d in args.designs], envelope_of_args(args),
                  transient=args.transient, name=args.name, cfg=load(args))
    lo, hi = r.summary["p_in_band_mpa"]
    print(f"  regulation band {lo:.3f}-{hi:.3f} MPa")
    print_result(r)
    return 0


DATASHEET = Command("datasheet", "the static function of designs against [spec] in "
                    "milliseconds: p-Q curves, cracking pressure, override, stroke reserve",
                    _arguments, _run, """examples:
  poppet datasheet nominal orifice_diameter_mm=2.5 artifacts/search/<study>/recommended.toml
  poppet datasheet my.toml --transient --temp 0 40 80""")


__all__ = ["COLUMNS", "datasheet", "DATASHEET"]
