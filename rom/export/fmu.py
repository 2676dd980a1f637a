"""A design as an FMI 2.0 Model Exchange FMU: the poppet's full nonlinear model in C
(c/poppet_model.c, the same equations as rom.physics.model), compiled with the system's C
compiler into binaries/<platform>/, its sources in sources/ (a host on another platform
builds it), a modelDescription.xml with units, a default experiment and the state
derivatives. No Python at run time.

FMI 2.0, not 3.0: Simulink, Simcenter Amesim, Hopsan, Dymola and OpenModelica all import
2.0 Model Exchange, and FMPy validates and simulates it; nothing in this model needs 3.0
(no clocks, arrays or terminals)."""

from __future__ import annotations

import platform
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape

from rom.design import FIELDS, OPTION_FIELDS, Design
from rom.errors import WorkbenchError
from rom.physics.compiled.model import PARAM_ORDER
from rom.physics.fluid import FLUIDS

C_DIR = Path(__file__).with_name("c")
MODEL_NAME = "poppet_valve"
NUMERIC = [f.name for f in FIELDS]
INLETS = ("flow", "pressure")  # what the host gives the valve at its inlet port
STATES = (("x_m", "m", 1e-3, "spool opening"), ("v_m_per_s", "m/s", 1.0, "spool velocity"),
          ("p1_pa", "Pa", 1e6, "inlet chamber pressure"),
          ("p2_pa", "Pa", 1e6, "spool-top chamber pressure"),
          ("p3_pa", "Pa", 1e6, "return chamber pressure"))
TANK = ("tank_pressure_mpa", "MPa", "tank (compensator) pressure at the return line's end")
BODY_OUTPUTS = (("x_mm", "mm", "spool opening"), ("v_mm_per_s", "mm/s", "spool velocity"),
                ("p2_mpa", "MPa", "spool-top pressure"), ("p3_mpa", "MPa",
                                                          "return chamber pressure"),
                ("q_tank_lpm", "L/min", "flow to tank through the return line"))


def layout(inlet: str = "flow") -> dict[str, Any]:
    """The FMU's variables of one inlet variant, value references by construction: the
    host's states (0..nx-1), their derivatives (nx..2nx-1), the inlet input, the tank
    pressure, the outputs.
    - flow: the supply flow [L/min] in, the inlet pressure out; the inlet chamber (its
      volume and compressibility) is the valve's: five states;
    - pressure: the inlet pressure [MPa] in (a pipe model's end), the flow the valve draws
      out; the inlet chamber belongs to the host's pipe: four states (x, v, p2, p3).

    Parameters
    ----------
    inlet : {"flow", "pressure"}
        The inlet variant (INLETS).

    Returns
    -------
    dict
        inlet; state_index (into STATES) and states; nx; the value references vr_in, vr_tank
        and vr_out (the first output); input and outputs as (name, unit, description).

    Raises
    ------
    ExportInputError
        `inlet` is not one of INLETS.

    Examples
    --------
    >>> from rom.export.fmu import layout
    >>> lay = layout("pressure")
    >>> lay["nx"], lay["vr_in"], [name for name, _, _ in lay["outputs"]][:2]
    (4, 8, ['q_in_lpm', 'x_mm'])
    """
    if inlet not in INLETS:
        raise ExportInputError(f"inlet={inlet!r}: the FMU's inlet input is one of "
                               f"{list(INLETS)}")
    idx = (0, 1, 2, 3, 4) if inlet == "flow" else (0, 1, 3, 4)
    nx = len(idx)
    first = (("p_in_mpa", "MPa", "inlet pressure p1") if inlet == "flow" else
             ("q_in_lpm", "L/min", "flow the valve draws at its inlet port: seat flow plus "
                                   "the spool's displacement"))
    inp = (("flow_lpm", "L/min", "supply flow into the inlet chamber") if inlet == "flow"
           else ("p_in_mpa", "MPa", "inlet pressure at the valve's port"))
    return {"inlet": inlet, "state_index": idx, "states": tuple(STATES[i] for i in idx),
            "nx": nx, "vr_in": 2 * nx, "vr_tank": 2 * nx + 1, "vr_out": 2 * nx + 2,
            "input": inp, "outputs": (first,) + BODY_OUTPUTS}


# FMI units: name -> (SI base unit exponents, factor, offset)
UNITS = {"mm": ("m", 1e-3, 0.0), "m": ("m", 1.0, 0.0), "um": ("m", 1e-6, 0.0),
         "deg": ("rad", 0.017453292519943295, 0.0), "g": ("kg", 1e-3, 0.0),
         "N/mm": ("kg*s-2", 1e3, 0.0), "cm3": ("m3", 1e-6, 0.0),
         "L/min": ("m3*s-1", 1.0 / 60e3, 0.0), "MPa": ("kg*m-1*s-2", 1e6, 0.0),
         "Pa": ("kg*m-1*s-2", 1.0, 0.0), "degC": ("K", 1.0, 273.15), "%": ("", 0.01, 0.0),
         "Hz": ("s-1", 1.0, 0.0), "N": ("kg*m*s-2", 1.0, 0.0), "-": ("", 1.0, 0.0),
         "m/s": ("m*s-1", 1.0, 0.0), "mm/s": ("m*s-1", 1e-3, 0.0),
         "m/s2": ("m*s-2", 1.0, 0.0), "Pa/s": ("kg*m-1*s-3", 1.0, 0.0)}


class ExportError(WorkbenchError, RuntimeError):
    """The FMU could not be built (no C compiler, a compile error: exit 1)."""


class ExportInputError(ExportError, ValueError):
    """What was asked of the export is wrong (the output path, the inlet variant, the
    design's type: exit 2 on the command line)."""


def _fmi_headers() -> Path:
    """The FMI 2.0 standard's C headers (Modelica Association, BSD 2-clause), shipped here."""
    return C_DIR


def header(design: Design, guid: str, inlet: str = "flow") -> str:
    """poppet_model.h: the field and parameter indices, the design's start values, the
    fluid tables (rom.physics.fluid), the inlet variant's layout (layout()) and the
    declarations.

    Parameters
    ----------
    design : Design
        The poppet design whose values are the start values.
    guid : str
        The FMU's GUID (MODEL_GUID), as in its model description.
    inlet : {"flow", "pressure"}
        The inlet variant.

    Returns
    -------
    str
        The C header text.

    Raises
    ------
    ExportInputError
        `inlet` is not one of INLETS.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.export.fmu import header
    >>> text = header(Design(flow_lpm=7.0), "{demo}")
    >>> "#define NX 5" in text, "#define IN_START 7.0" in text
    (True, True)
    """
    d = design.to_dict()
    lay = layout(inlet)
    nx = lay["nx"]
    fluids = list(FLUIDS.values())
    seg = max(len(f.walther) for f in fluids)
    def row(values: Iterable[float]) -> str:
        return "{" + ", ".join(repr(float(v)) for v in values) + "}"

    walther = ", ".join("{" + ", ".join(row(w) for w in f.walther + (f.walther[-1],)
                                        * (seg - len(f.walther))) + "}" for f in fluids)
    rho = ", ".join(row((f.rho_ref_kg_m3, f.rho_ref_temp_c, f.expansion_per_k))
                    for f in fluids)
    lines = ["/* generated by rom.export.fmu for one design; see poppet_model.c */",
             "#ifndef POPPET_MODEL_H", "#define POPPET_MODEL_H", "#ifndef M_PI",
             "#define M_PI 3.14159265358979323846", "#endif",
             f'#define MODEL_GUID "{guid}"', f"#define N_FIELDS {len(NUMERIC)}",
             f"#define NQ {len(PARAM_ORDER)}",
             "enum {" + ", ".join(f"F_{n.upper()}" for n in NUMERIC) + "};",
             "enum {" + ", ".join(_param_enum(p) for p in PARAM_ORDER) + "};",
             "static const double DESIGN_START[N_FIELDS] = {"
             + ", ".join(repr(float(d[n])) for n in NUMERIC) + "};",
             f"#define FLUID_START {list(FLUIDS).index(d['fluid'])}",
             f"#define FORCE_START {int(d['flow_force'] == 'paper')}",
             f"#define N_FLUIDS {len(fluids)}",
             f"static const int FLUID_SEGMENTS[N_FLUIDS] = "
             f"{{{', '.join(str(len(f.walther)) for f in fluids)}}};",
             f"static const double FLUID_WALTHER[N_FLUIDS][{seg}][3] = {{{walther}}};",
             f"static const double FLUID_RHO[N_FLUIDS][3] = {{{rho}}};",
             "static const double STATE_START[5] = {0.0, 0.0, "
             + ", ".join([repr(d["tank_pressure_mpa"] * 1e6)] * 3) + "};",
             "static const double STATE_NOMINAL[5] = {"
             + ", ".join(repr(s[2]) for s in STATES) + "};",
             f"#define INLET_PRESSURE {int(inlet == 'pressure')}", f"#define NX {nx}",
             f"static const int STATE_MAP[NX] = {{{', '.join(map(str, lay['state_index']))}}};",
             f"#define VR_DER {nx}", f"#define VR_IN {lay['vr_in']}",
             f"#define VR_TANK {lay['vr_tank']}", f"#define VR_OUT {lay['vr_out']}",
             f"#define N_OUT {len(lay['outputs'])}",
             f"#define IN_START {_input_start(design, inlet)!r}",
             "void poppet_params(const double *d, int fluid, int paper_force, double *q);",
             "double poppet_intake(const double *y, const double *q, const double *dy);",
             "void poppet_rhs(double t, const double *y, const double *q, double q_mean,",
             "                double p_tank, double *dy, double *q_tank);", "#endif", ""]
    return "\n".join(lines)


def _param_enum(name: str) -> str:
    return {"As": "AS", "Aor": "AOR", "X": "XMAX", "d_or": "D_OR", "cd_seat": "CD_SEAT",
            "cd_or": "CD_OR", "lam_c": "LAM_C", "paper_force": "PAPER", "Gret": "GRET"}.get(
        name, name.upper())


def _input_start(design: Design, inlet: str) -> float:
    """The inlet input's start value: the design's flow, or the inlet pressure of its
    equilibrium at that flow (the tank pressure where it has none)."""
    if inlet == "flow":
        return float(design.flow_lpm)
    from rom.errors import WorkbenchError as _Err
    from rom.queries import equilibrium

    try:
        return float(equilibrium(design).p1_mpa)
    except _Err:
        return float(design.tank_pressure_mpa)


def model_description(design: Design, guid: str, label: str, inlet: str = "flow") -> str:
    """modelDescription.xml (FMI 2.0, Model Exchange) of one inlet variant (layout()).

    Parameters
    ----------
    design : Design
        The poppet design: the parameters' and inputs' start values.
    guid : str
        The FMU's GUID.
    label : str
        The model's name in the description.
    inlet : {"flow", "pressure"}
        The inlet variant.

    Returns
    -------
    str
        The XML text: units, default experiment (0 to 0.2 s), states and derivatives,
        inputs, outputs, the design parameters (value references from 100) and the fluid and
        flow-force options (200, 201).

    Raises
    ------
    ExportInputError
        `inlet` is not one of INLETS.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.export.fmu import model_description
    >>> xml = model_description(Design(), "{demo}", "nominal")
    >>> 'fmiVersion="2.0"' in xml, 'name="seat_diameter_mm"' in xml
    (True, True)
    """
    from rom.artifacts import package_version

    d = design.to_dict()
    lay = layout(inlet)
    nx, outs = lay["nx"], lay["outputs"]
    spec = {f.name: f for f in FIELDS}
    used = {"mm", "MPa", "L/min", "mm/s", "m", "m/s", "Pa", "m/s2", "Pa/s"} | {
        f.unit for f in FIELDS}
    units = []
    for u in sorted(used):
        base, factor, offset = UNITS.get(u, ("", 1.0, 0.0))
        exps = "".join(f' {e.rstrip("-0123456789") or e}="{_exp(e)}"'
                       for e in base.split("*") if e)
        units.append(f'    <Unit name="{escape(u)}"><BaseUnit{exps} factor="{factor!r}" '
                     f'offset="{offset!r}"/></Unit>')
    sv = []
    for i, (name, unit, nominal, desc) in enumerate(lay["states"]):  # vr 0..nx-1
        sv.append(_real(name, i, "local", "continuous", unit, desc,
                        start=0.0 if unit != "Pa" else d["tank_pressure_mpa"] * 1e6,
                        initial="exact", nominal=nominal))
    for i, (name, unit, _, desc) in enumerate(lay["states"]):  # vr nx..2nx-1
        du = {"m": "m/s", "m/s": "m/s2", "Pa": "Pa/s"}[unit]
        sv.append(_real(f"der({name})", nx + i, "local", "continuous", du, f"d/dt {desc}",
                        derivative=i + 1))
    (iname, iunit, idesc), (tname, tunit, tdesc) = lay["input"], TANK
    sv.append(_real(iname, lay["vr_in"], "input", "continuous", iunit, idesc,
                    start=_input_start(design, inlet)))
    sv.append(_real(tname, lay["vr_tank"], "input", "continuous", tunit, tdesc,
                    start=float(d[tname])))
    for j, (name, unit, desc) in enumerate(outs):
        sv.append(_real(name, lay["vr_out"] + j, "output", "continuous", unit, desc))
    for i, name in enumerate(NUMERIC):
        if name in ("flow_lpm", tname):  # inputs, not parameters
            continue
        f = spec[name]
        sv.append(_real(name, 100 + i, "parameter", "tunable" if name not in
                        ("orifice_count",) else "fixed", f.unit,
                        f"{f.description} (valid {f.range_text()})", start=float(d[name]),
                        initial="exact"))
    for vr, key in ((200, "fluid"), (201, "flow_force")):
        allowed = OPTION_FIELDS[key][1]
        value = allowed.index(d[key]) if key == "fluid" else int(d[key] == "paper")
        choices = ", ".join(f"{i} = {a}" for i, a in enumerate(allowed)) if key == "fluid" \
            else "0 = jet, 1 = paper"
        sv.append(f'    <ScalarVariable name="{key}" valueReference="{vr}" '
                  f'causality="parameter" variability="fixed" initial="exact" '
                  f'description="{key} model: {choices}">\n'
                  f'      <Integer start="{value}"/>\n    </ScalarVariable>')
    # ModelVariables lists value references 0..vr_out+5 (states, derivatives, inputs,
    # outputs) first and in order: the 1-based index of each is its reference + 1
    out_idx = [lay["vr_out"] + j + 1 for j in range(len(outs))]
    der_idx = [nx + i + 1 for i in range(nx)]
    outputs = "\n".join(f'      <Unknown index="{k}"/>' for k in out_idx)
    ders = "\n".join(f'      <Unknown index="{k}"/>' for k in der_idx)
    init = "\n".join(f'      <Unknown index="{k}"/>' for k in out_idx + der_idx)
    what = "supply flow in" if inlet == "flow" else "inlet pressure in"
    return "\n".join([
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="2.0" modelName="{MODEL_NAME}" guid="{guid}" '
        f'description="{escape(label)}: cone poppet valve, full nonlinear model ({what})" '
        f'generationTool="poppet-workbench {package_version()}" '
        'variableNamingConvention="structured" numberOfEventIndicators="0">',
        f'  <ModelExchange modelIdentifier="{MODEL_NAME}" '
        'canGetAndSetFMUstate="true" canSerializeFMUstate="true">',
        '    <SourceFiles><File name="poppet_model.c"/><File name="fmu_me.c"/></SourceFiles>',
        "  </ModelExchange>",
        "  <UnitDefinitions>", *units, "  </UnitDefinitions>",
        '  <DefaultExperiment startTime="0.0" stopTime="0.2" tolerance="1e-06"/>',
        "  <ModelVariables>", *sv, "  </ModelVariables>",
        "  <ModelStructure>", "    <Outputs>", outputs, "    </Outputs>",
        "    <Derivatives>", ders, "    </Derivatives>",
        "    <InitialUnknowns>", init, "    </InitialUnknowns>",
        "  </ModelStructure>", "</fmiModelDescription>", ""])


def _exp(e: str) -> str:
    digits = e[len(e.rstrip("-0123456789")):]
    return digits or "1"


def _real(name: str, vr: int, causality: str, variability: str, unit: str, desc: str,
          start: float | None = None, initial: str | None = None,
          nominal: float | None = None, derivative: int | None = None) -> str:
    attrs = [f'name="{escape(name)}"', f'valueReference="{vr}"', f'causality="{causality}"',
             f'variability="{variability}"']
    if initial:
        attrs.append(f'initial="{initial}"')
    attrs.append(f'description="{escape(desc)}"')
    real = [f'unit="{escape(unit)}"']
    if start is not None:
        real.append(f'start="{start!r}"')
    if nominal is not None:
        real.append(f'nominal="{nominal!r}"')
    if derivative is not None:
        real.append(f'derivative="{derivative}"')
    return (f'    <ScalarVariable {" ".join(attrs)}>\n      <Real {" ".join(real)}/>\n'
            "    </ScalarVariable>")


def library_name() -> str:
    """The compiled model's file name on this platform (.so, .dylib or .dll).

    Returns
    -------
    str
        MODEL_NAME with the platform's shared-library suffix.

    Examples
    --------
    >>> from rom.export.fmu import library_name
    >>> library_name().startswith("poppet_valve.")
    True
    """
    ext = {"Windows": ".dll", "Darwin": ".dylib"}.get(platform.system(), ".so")
    return MODEL_NAME + ext


def platform_folder() -> str:
    """The FMI binaries/ folder name of this platform: linux64, darwin64 or win64.

    Returns
    -------
    str
        The folder name.

    Raises
    ------
    ExportError
        Another operating system (FMI 2.0 names no folder for it).

    Examples
    --------
    >>> from rom.export.fmu import platform_folder
    >>> platform_folder() in ("linux64", "darwin64", "win64")
    True
    """
    folders = {"Linux": "linux", "Darwin": "darwin", "Windows": "win"}
    if platform.system() not in folders:
        raise ExportError(f"no FMI binaries folder for {platform.system()!r}: binaries are "
                          f"built for {sorted(folders)}; export with binaries=False")
    return f"{folders[platform.system()]}64"


def build_sources(design: Design, folder: Path, guid: str, inlet: str = "flow") -> Path:
    """The FMU's sources/ (the model, the wrapper, the generated header) in `folder`.

    Parameters
    ----------
    design : Design
        The poppet design.
    folder : pathlib.Path
        Where the sources go (created when missing).
    guid : str
        The FMU's GUID.
    inlet : {"flow", "pressure"}
        The inlet variant.

    Returns
    -------
    pathlib.Path
        `folder`.

    Raises
    ------
    ExportInputError
        `inlet` is not one of INLETS.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rom import Design
    >>> from rom.export.fmu import build_sources
    >>> with tempfile.TemporaryDirectory() as d:
    ...     sorted(p.name for p in build_sources(Design(), Path(d) / "sources", "{demo}").iterdir())
    ['fmu_me.c', 'poppet_model.c', 'poppet_model.h']
    """
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("poppet_model.c", "fmu_me.c"):
        shutil.copy(C_DIR / name, folder / name)
    (folder / "poppet_model.h").write_text(header(design, guid, inlet))
    return folder


def compile_library(sources: Path, out: Path, cc: str | None = None) -> Path:
    """gcc (or $CC) -O2 -shared of the sources with the FMI headers into `out`.

    Parameters
    ----------
    sources : pathlib.Path
        The folder `build_sources` wrote.
    out : pathlib.Path
        The shared library to write (its folder created when missing).
    cc : str, optional
        The C compiler; default $CC, else gcc, else cc.

    Returns
    -------
    pathlib.Path
        `out`.

    Raises
    ------
    ExportError
        No C compiler found, or the compiler failed (its stderr in the message).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rom import Design
    >>> from rom.export.fmu import build_sources, compile_library, library_name
    >>> with tempfile.TemporaryDirectory() as d:
    ...     src = build_sources(Design(), Path(d) / "sources", "{demo}")
    ...     compile_library(src, Path(d) / library_name()).exists()  # doctest: +SKIP
    True
    """
    import os

    cc = cc or os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    if not cc or not shutil.which(cc):
        raise ExportError(f"no C compiler found ({cc or 'gcc or cc'}; set CC to another): the "
                          "FMU's binary is "
                          "compiled here. Install one (Debian: apt-get install gcc), or write "
                          "a source FMU that the host compiles: `poppet export fmu DESIGN "
                          "--source-only` (export_fmu(..., binaries=False))")
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = [cc, "-O2", "-shared", "-fPIC", "-std=c99", "-D_DEFAULT_SOURCE",
           f"-I{_fmi_headers()}", f"-I{sources}", str(sources / "poppet_model.c"),
           str(sources / "fmu_me.c"), "-o", str(out), "-lm"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise ExportError(f"the C compiler failed ({' '.join(cmd)}):\n{r.stderr[-2000:]}")
    return out


def export_fmu(design: Any, path: str | Path, label: str | None = None, binaries: bool = True,
               inlet: str = "flow") -> Path:
    """Write a design as an FMI 2.0 Model Exchange FMU.

    Parameters
    ----------
    design : Design, dict or path
        A Design, a dict of overrides of the nominal, or a design file (.toml; "nominal").
    path : str or Path
        The .fmu to write: the compiled model for this platform, its C sources and the model
        description.
    label : str, optional
        The model's name in the FMU (default: the design file's stem).
    binaries : bool
        False writes a source FMU (no compiler needed here; the host builds it).
    inlet : {"flow", "pressure"}
        "flow": supply flow in, inlet pressure out; "pressure": inlet pressure in, the
        valve's intake flow out (`layout()` tells the variables).

    Returns
    -------
    Path
        The written FMU.

    Raises
    ------
    WorkbenchError
        An invalid design, an unknown inlet, or a C compiler that fails (binaries=True).

    Examples
    --------
    >>> from rom import export_fmu
    >>> export_fmu("nominal", "valve.fmu", binaries=False)  # doctest: +SKIP
    PosixPath('valve.fmu')
    """
    from rom.artifacts import atomic_write_bytes
    from rom.valves.design_files import design_text, read_design

    if isinstance(design, (str, Path)):
        label = label or Path(design).stem
        design = Design() if str(design) == "nominal" else read_design(design)
    elif isinstance(design, dict):
        design = Design.from_dict(design)
    if not isinstance(design, Design):
        raise ExportInputError(f"export_fmu exports a poppet Design; got "
                               f"{type(design).__name__} (another valve type has no FMU yet)")
    layout(inlet)  # a bad variant fails before any work
    path = Path(path)
    if path.suffix != ".fmu":
        raise ExportInputError(f"{path}: an FMU's file name ends in .fmu")
    if path.parent.exists() and not path.parent.is_dir():
        raise ExportInputError(f"{path}: {path.parent} is not a folder")
    guid = "{" + str(uuid.uuid4()) + "}"
    label = label or ("nominal" if design == Design() else "design")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        src = build_sources(design, root / "sources", guid, inlet)
        if binaries:
            compile_library(src, root / "binaries" / platform_folder() / library_name())
        for h in ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"):
            shutil.copy(_fmi_headers() / h, src / h)  # a source FMU builds on its own
        (root / "modelDescription.xml").write_text(model_description(design, guid, label, inlet))
        (root / "documentation").mkdir()
        (root / "documentation" / "design.toml").write_text(
            design_text(design, note=f"exported as an FMU: {label}"))
        buf = Path(tmp) / "out.fmu"
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
            for f in sorted(root.rglob("*")):
                if f.is_file() and f != buf:
                    z.write(f, f.relative_to(root).as_posix())
        try:
            atomic_write_bytes(path, buf.read_bytes())
        except OSError as exc:
            raise ExportInputError(f"{path}: cannot write the FMU there "
                                   f"({exc.strerror or exc}); give --out a path in a folder "
                                   "you can write") from None
    return path


__all__ = ["C_DIR", "MODEL_NAME", "NUMERIC", "INLETS", "STATES", "TANK", "BODY_OUTPUTS", "layout",
           "UNITS", "ExportError", "ExportInputError", "header", "model_description",
           "library_name", "platform_folder", "build_sources", "compile_library", "export_fmu"]
