"""The `poppet` subcommands of the calibration, the explorer and the FMU export, declared
as rom.console Commands (entry points in pyproject.toml). Their modules are imported only
when the command runs or shows its help, so that other commands do not pay for Panel or
emcee."""

from __future__ import annotations

import importlib

from rom.console import Command


def _lazy(module: str, attr: str):
    def call(*args, **kwargs):
        return getattr(importlib.import_module(module), attr)(*args, **kwargs)
    return call


CALIBRATE = Command(
    "calibrate", "fit the model's uncertain coefficients to a valve's rig data (MCMC, honest "
    "uncertainty, identifiability)", _lazy("studies.calibration.cli", "add_arguments"),
    _lazy("studies.calibration.cli", "run"))  # examples: the cli module's (default priors)

EXPLORE = Command(
    "explore", "the design explorer in the browser (http://127.0.0.1:PORT)",
    _lazy("studies.explorer.cli", "add_arguments"), _lazy("studies.explorer.cli", "run"),
    """examples:
  poppet explore                              # the champion of model 'default', port 5006
  poppet explore --design artifacts/search/<study>/recommended.toml
  poppet explore --model small --port 0 --no-browser   # a free port; prints the address""")


def _export_arguments(p) -> None:
    p.add_argument("kind", choices=["fmu"], help="what to export (an FMI 2.0 FMU)")
    p.add_argument("design", help="a design file (.toml: recommended.toml of a search, "
                   "calibrated.toml of a calibration), 'nominal', or key=value overrides "
                   "(FILE.toml,key=value also)")
    p.add_argument("--out", help="the .fmu to write (default: <design>.fmu here)")
    p.add_argument("--inlet", choices=["flow", "pressure"], default="flow",
                   help="the inlet port's input: the supply flow (the FMU holds the inlet "
                   "chamber and gives p_in_mpa), or the inlet pressure of a pipe model (the "
                   "host holds the chamber; the FMU gives q_in_lpm, the flow it draws)")
    p.add_argument("--source-only", action="store_true",
                   help="a source FMU (C sources and model description, no binary): for a "
                   "host on another platform, or a machine without a C compiler")


def _export(args) -> int:
    from pathlib import Path

    from rom.export.fmu import export_fmu
    from studies.common import parse_design_arg

    design = parse_design_arg(args.design)
    label = Path(design).stem if isinstance(design, str) else (
        "nominal" if args.design.strip() == "nominal" else "design")
    out = Path(args.out or f"{label}.fmu")
    from rom.export.fmu import layout

    path = export_fmu(design, out, label=label, binaries=not args.source_only,
                      inlet=args.inlet)
    size = path.stat().st_size / 1024
    lay = layout(args.inlet)
    print(f"wrote {path} ({size:.0f} kB, FMI 2.0 Model Exchange"
          + (", sources only" if args.source_only else "") + f"); inputs {lay['input'][0]}, "
          f"tank_pressure_mpa; outputs {', '.join(o[0] for o in lay['outputs'])}")
    return 0


EXPORT = Command("export", "a design as an FMU for a system simulator (FMI 2.0 Model "
                 "Exchange, compiled here, C sources inside)", _export_arguments, _export,
                 """examples:
  poppet export fmu artifacts/search/<study>/recommended.toml --out valve.fmu
  poppet export fmu nominal,orifice_diameter_mm=2.5 --out valve-2.5mm.fmu
  poppet export fmu calibrated.toml --source-only""")


def _bifurcation_arguments(p) -> None:
    p.add_argument("design", help="a design file, 'nominal', or key=value overrides (any "
                   "valve type: valve=dsrv,...)")
    p.add_argument("--param", default="flow_lpm", choices=["flow_lpm"],
                   help="the continuation parameter (the flow, the rig's axis)")
    p.add_argument("--from", dest="lo", type=float, default=2.0, metavar="LPM")
    p.add_argument("--to", dest="hi", type=float, default=12.0, metavar="LPM")
    p.add_argument("--steps", type=int, default=40, help="cycles per branch at most")
    p.add_argument("--over", metavar="FIELD=A:B:N", help="the bistable region over a second "
                   "parameter: one diagram per value of FIELD (N values from A to B), the Hopf "
                   "and fold curves (tens of seconds per value)")
    p.add_argument("--name", help="report folder under analyses/ (default bifurcation-time)")


def _over(text: str):
    """FIELD=A:B:N -> (field, values)."""
    import numpy as np

    from rom.errors import InvalidOptionError

    field, _, spec = str(text).partition("=")
    parts = spec.split(":")
    try:
        a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
    except (IndexError, ValueError):
        raise InvalidOptionError(f"--over {text!r} must be FIELD=A:B:N, e.g. "
                                 "orifice_diameter_mm=1.8:2.6:5") from None
    if not 2 <= n <= 50:
        raise InvalidOptionError(f"--over {text!r}: N = {n} values must be within 2..50")
    return field.strip(), np.linspace(a, b, n)


def _bifurcation(args) -> int:
    import time

    from rom.console import markdown_table
    from rom.dynamics import bifurcation
    from studies.common import as_design, output_folder, parse_design_arg

    design = as_design(parse_design_arg(args.design))
    r = bifurcation(design, args.lo, args.hi, steps=args.steps)
    name = args.name or f"bifurcation-{time.strftime('%Y%m%dT%H%M%S')}"
    folder = output_folder("analyses", name, "--name")
    sp, orbits = r.special_points(), r.orbits()
    sp.to_csv(folder / "special_points.csv", index=False)
    orbits.to_csv(folder / "orbits.csv", index=False)
    r.plot(folder / "plots" / "bifurcation.png")
    (folder / "report.md").write_text(
        f"# Bifurcation diagram along the flow ({r.valve})\n\n{args.lo:g}-{args.hi:g} "
        f"L/min, {r.seconds:.1f} s. Hopf points from the exact linearization, their "
        "criticality from the first Lyapunov coefficient; cycles by shooting with Floquet "
        "multipliers, continued in the flow (pseudo-arclength).\n\n"
        + markdown_table(sp) + "\n\n![diagram](plots/bifurcation.png)\n\n## Cycles\n\n"
        + markdown_table(orbits) + "\n")
    print(sp.to_string(index=False))
    if (interval := r.bistable_lpm()) is not None:
        print(f"bistable (a stable equilibrium beside a large cycle): {interval[0]:.3f}-"
              f"{interval[1]:.3f} L/min")
    if args.over:
        from rom.dynamics.region import bistable_region, plot_region

        field, values = _over(args.over)
        region = bistable_region(design, field, values, args.lo, args.hi, steps=args.steps)
        region.to_csv(folder / "region.csv", index=False)
        plot_region(region, field, folder / "plots" / "region.png")
        with open(folder / "report.md", "a") as fh:
            fh.write(f"\n## The bistable region over {field}\n\n" + markdown_table(region)
                     + "\n\n![region](plots/region.png)\n")
        print(region.drop(columns="seconds").to_string(index=False))
    print(f"report: {folder / 'report.md'}")
    return 0


BIFURCATION = Command("bifurcation", "Hopf points (sub- or supercritical), the cycles born "
                      "there and their folds, along the flow, by continuation",
                      _bifurcation_arguments, _bifurcation, """examples:
  poppet bifurcation nominal,fluid_temp_c=40 --from 2 --to 12
  poppet bifurcation nominal --over orifice_diameter_mm=1.8:2.6:5   # the bistable region
  poppet bifurcation valve=dsrv --from 1 --to 60""")


__all__ = ["CALIBRATE", "EXPLORE", "EXPORT", "BIFURCATION"]
