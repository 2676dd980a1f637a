"""The FMU export: the C model against the numpy definition to round-off, the model
description through FMPy's validation, and FMPy's simulation of the FMU against the
workbench's own integrators (the short form of benchmarks/bench_fmu.py)."""

import ctypes
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from rom import Design
from rom.batch import prepare
from rom.design import FIELDS
from rom.export import ExportError, export_fmu
from rom.export.fmu import build_sources, compile_library
from rom.physics.compiled.model import PARAM_ORDER, pack_params
from rom.physics.model import vector_field

fmpy = pytest.importorskip("fmpy")


def _model_library(tmp_path):
    src = build_sources(Design(), tmp_path / "src", "{test}")
    lib = ctypes.CDLL(str(compile_library(src, tmp_path / "model.so")))
    lib.poppet_params.argtypes = [ctypes.POINTER(ctypes.c_double), ctypes.c_int, ctypes.c_int,
                                  ctypes.POINTER(ctypes.c_double)]
    lib.poppet_rhs.argtypes = [ctypes.c_double, ctypes.POINTER(ctypes.c_double),
                               ctypes.POINTER(ctypes.c_double), ctypes.c_double,
                               ctypes.c_double, ctypes.POINTER(ctypes.c_double),
                               ctypes.c_void_p]
    return lib


def _ptr(a):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def test_the_c_model_is_the_numpy_model_to_round_off(tmp_path):
    lib = _model_library(tmp_path)
    rng = np.random.default_rng(4)
    for k in range(30):
        d = Design(orifice_diameter_mm=rng.uniform(1, 3), seat_diameter_mm=rng.uniform(4, 6),
                   cone_half_angle_deg=rng.uniform(20, 45), spool_mass_g=rng.uniform(4, 12),
                   inlet_volume_cm3=rng.uniform(4, 15), fluid_temp_c=rng.uniform(0, 80),
                   air_fraction_pct=[0.0, 1.0][k % 2], coulomb_friction_n=[0.0, 0.3][k % 2],
                   fluid=["skydrol_ld4", "mil_prf_5606"][k % 2],
                   flow_force=["jet", "paper"][(k // 2) % 2])
        p = prepare(d, strict=True).params
        fields = np.array([float(getattr(d, f.name)) for f in FIELDS])
        q = np.zeros(len(PARAM_ORDER))
        lib.poppet_params(_ptr(fields), k % 2, (k // 2) % 2, _ptr(q))
        assert q == pytest.approx(pack_params(p)[0], rel=1e-13, abs=0)
        for _ in range(10):
            y = np.array([rng.uniform(-0.05, 1.1) * p.X[0], rng.uniform(-0.5, 0.5),
                          *(p.pt[0] + rng.uniform(0, 3e6, 3))])
            t = rng.uniform(0, 0.1)
            dy = np.zeros(5)
            lib.poppet_rhs(t, _ptr(y), _ptr(q), p.Q0[0], p.pt[0], _ptr(dy), None)
            ref = vector_field(t, y[:, None], p)[:, 0]
            assert dy == pytest.approx(ref, rel=1e-11, abs=1e-9 * np.abs(ref).max())


@pytest.fixture(scope="module")
def fmu40(tmp_path_factory):
    return export_fmu(Design(fluid_temp_c=40.0), tmp_path_factory.mktemp("fmu") / "v.fmu")


def test_the_fmu_validates_and_carries_units_sources_and_a_binary(fmu40):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu40)) == []
    md = read_model_description(str(fmu40))
    assert md.fmiVersion == "2.0" and md.modelExchange is not None
    assert md.defaultExperiment.stopTime == "0.2"
    var = {v.name: v for v in md.modelVariables}
    assert var["orifice_diameter_mm"].unit == "mm" and var["orifice_diameter_mm"].start == "1.8"
    assert var["fluid_temp_c"].start == "40.0" and var["flow_lpm"].causality == "input"
    assert var["p_in_mpa"].causality == "output" and len(md.derivatives) == 5
    names = zipfile.ZipFile(fmu40).namelist()
    assert {"sources/poppet_model.c", "sources/fmu_me.c", "sources/poppet_model.h",
            "binaries/linux64/poppet_valve.so"} <= set(names)


def test_fmpy_runs_the_opening_step_as_the_reference_integrator(fmu40):
    from rom.export.compare import opening_step

    r = opening_step(fmu40, Design(fluid_temp_c=40.0))
    assert abs(r["overshoot_fmu_pct"] - r["overshoot_ref_pct"]) < 1.0
    assert r["settling_fmu_ms"] == pytest.approx(r["settling_ref_ms"], rel=0.02)
    assert r["rms_over_span"] < 0.005


def test_fmpy_steady_pressure_and_the_self_excited_valve(tmp_path, fmu40):
    from rom.export.compare import fmu_run, steady

    s = steady(fmu40, Design(fluid_temp_c=40.0), flows=(7.0,), stop_s=0.15, reference=False)
    assert s["rel_error"].iloc[0] < 1e-3
    p25 = export_fmu(Design(orifice_diameter_mm=2.5), tmp_path / "v25.fmu")
    r = fmu_run(p25, 0.1, 7.0)
    tail = r["time"] >= 0.05
    assert np.ptp(r["x_mm"][tail]) > 0.5  # the 2.5 mm valve's limit cycle at 7 L/min


def test_export_errors_say_what_to_do(tmp_path, monkeypatch):
    with pytest.raises(ExportError, match="ends in .fmu"):
        export_fmu(Design(), tmp_path / "v.zip")
    (tmp_path / "file").write_text("")
    with pytest.raises(ExportError, match="is not a folder"):
        export_fmu(Design(), tmp_path / "file" / "v.fmu")
    with pytest.raises(ExportError, match="cannot write the FMU there"):
        export_fmu(Design(), "/proc/v.fmu", binaries=False)
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    with pytest.raises(ExportError, match="--source-only"):
        export_fmu(Design(), tmp_path / "v.fmu")
    src = export_fmu(Design(), tmp_path / "src.fmu", binaries=False)  # no compiler needed
    assert not any(n.startswith("binaries/") for n in zipfile.ZipFile(src).namelist())
    from rom.design import UnknownParameterError

    with pytest.raises(UnknownParameterError, match="did you mean 'orifice_diameter_mm'"):
        export_fmu({"orifice_diameter": 2.0}, tmp_path / "v.fmu")


def test_poppet_export_fmu_on_the_command_line(tmp_path):
    out = tmp_path / "rec.fmu"
    r = subprocess.run([sys.executable, "-m", "poppet", "export", "fmu",
                        "nominal,orifice_diameter_mm=2.5", "--out", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert out.exists() and "FMI 2.0 Model Exchange" in r.stdout
    bad = subprocess.run([sys.executable, "-m", "poppet", "export", "fmu", "nominal,bogus=1",
                          "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert bad.returncode != 0 and "bogus" in bad.stderr and "Traceback" not in bad.stderr


def test_the_pressure_inlet_variant_behind_a_host_volume_is_the_same_valve(tmp_path):
    """inlet="pressure": four states, p_in in and q_in out; a host that integrates the
    design's own inlet volume in front of it reproduces the reference integrator's opening
    step, and at a still equilibrium's pressure the valve draws that equilibrium's flow."""
    from fmpy import read_model_description

    from rom.export.compare import fmu_run, host_volume_run
    from rom.queries import equilibrium
    from rom.transient import flow_step

    d = Design(fluid_temp_c=40.0, ripple_pct=0.0)
    path = export_fmu(d, tmp_path / "p.fmu", inlet="pressure")
    assert fmpy.validation.validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert len(md.derivatives) == 4
    assert {v.name for v in md.modelVariables if v.causality == "input"} == {
        "p_in_mpa", "tank_pressure_mpa"}
    assert "q_in_lpm" in {v.name for v in md.modelVariables if v.causality == "output"}
    t, p1, x = host_volume_run(path, d, [(0.0, 0.0), (1e-3, 7.0), (0.05, 7.0)], 0.05)
    ref = flow_step(d, 0.0, None, duration_ms=50.0, method="reference", fs_hz=100_000.0)
    p1_ref = ref.y[0][:, 2]
    rms = np.sqrt(np.mean((np.interp(ref.t, t, p1) - p1_ref) ** 2)) / np.ptp(p1_ref)
    assert rms < 1e-4
    p_eq = equilibrium(d.replace(flow_lpm=3.0)).p1_mpa
    r = fmu_run(path, 0.05, p_eq, {"ripple_pct": 0.0}, outputs=("q_in_lpm",),
                input_name="p_in_mpa")
    assert r["q_in_lpm"][-1] == pytest.approx(3.0, rel=1e-3)
    with pytest.raises(ExportError, match="inlet='bogus'"):
        export_fmu(d, tmp_path / "b.fmu", inlet="bogus")


def test_a_calibrated_design_file_exports_with_its_coefficients(tmp_path):
    """calibrated.toml (what poppet calibrate writes) exports like any design file: the
    fitted coefficients are the FMU's parameter start values."""
    from fmpy import read_model_description

    cal = Design(jet_force_coeff=0.6035, discharge_coeff=0.71, bulk_modulus_mpa=1325.0)
    cal.to_toml(tmp_path / "calibrated.toml", note="posterior medians")
    path = export_fmu(tmp_path / "calibrated.toml", tmp_path / "cal.fmu", binaries=False)
    start = {v.name: v.start for v in read_model_description(str(path)).modelVariables}
    assert float(start["jet_force_coeff"]) == 0.6035
    assert float(start["discharge_coeff"]) == 0.71
    assert float(start["bulk_modulus_mpa"]) == 1325.0
    assert "calibrated" in read_model_description(str(path)).description
