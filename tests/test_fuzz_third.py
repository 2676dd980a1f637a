"""The fuzz campaign's third round of findings (benchmarks/fuzz_campaign.py runs the same
inputs): each a clear error naming what is wrong, or the right behaviour."""
import os
import subprocess
import sys
import time

import pytest

from rom import Design, evaluate
from rom.config import ConfigError, load_config, split_assignments
from rom.design import DesignFileError
from rom.errors import InvalidOptionError, WorkbenchError


def test_a_design_file_of_100000_keys_is_refused_fast_naming_the_first(tmp_path):
    path = tmp_path / "keys.toml"
    path.write_text("[design]\n" + "".join(f"k{i}=1\n" for i in range(100_000)))
    t0 = time.perf_counter()
    with pytest.raises(DesignFileError, match=r"100,000 keys.*'k0', 'k1', 'k2', 'k3', 'k4' "
                                              r"and 99,995 more"):
        Design.from_toml(path)
    assert time.perf_counter() - t0 < 0.5


@pytest.mark.parametrize("text, match", [
    ("[design]\nx = " + "[" * 5000 + "]" * 5000 + "\n", "nested 5000 deep; at most 32"),
    ("[design]\n# " + "x" * 1_000_100 + "\n", "more than the 1,000,000 bytes"),
    ("[design]\nx = \"[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[\"\n", "unknown design parameter"),
])
def test_toml_bounds_hold_before_parsing(tmp_path, text, match):
    path = tmp_path / "d.toml"
    path.write_text(text)
    with pytest.raises(DesignFileError, match=match):
        Design.from_toml(path)


def test_a_byte_order_mark_is_read(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes("\ufeff[design]\norifice_diameter_mm = 2.0\n".encode())
    assert Design.from_toml(path) == Design(orifice_diameter_mm=2.0)


def test_seeds_threads_and_devices_are_checked(wb):
    from rom.surrogate.ensemble import pick_device
    from studies.analyses import sensitivity, tolerance

    for fn in (lambda: sensitivity(wb, seed=-1, n=8, write=False),
               lambda: tolerance(wb, Design(), seed=-1, n=20, verify=0, write=False)):
        with pytest.raises(InvalidOptionError, match="seed=-1 must be a whole number from 0"):
            fn()
    with pytest.raises(InvalidOptionError, match="threads='x' must be a whole number"):
        evaluate(Design(), solver_options={"threads": "x"}, t_end_s=0.05, free_run_s=0.02,
                 hard_excitation=False)
    with pytest.raises(InvalidOptionError, match="device='cuda:9': this machine has"):
        pick_device("cuda:9")
    with pytest.raises(WorkbenchError, match=r"\['p_hard'\] listed twice"):
        sensitivity(wb, targets=["p_hard", "p_hard"], n=8, write=False)


def test_tolerances_the_model_cannot_speak_to_are_refused(wb):
    from studies.analyses import tolerance

    with pytest.raises(WorkbenchError, match="held coulomb_friction_n fixed at 0.0 in training"):
        tolerance(wb, Design(), {"coulomb_friction_n": {"abs": 1}}, n=20, verify=0,
                  write=False)
    with pytest.raises(WorkbenchError, match="a count takes whole steps"):
        tolerance(wb, Design(), {"orifice_count": {"abs": 0.5}}, n=20, verify=0, write=False)
    # a box wider than the field: clipped like the samples, said, and no NaN traceback
    r = tolerance(wb, Design(), {"seat_diameter_mm": {"abs": 5}}, n=20, verify=0,
                  write=False)
    assert "seat_diameter_mm leaves its valid range" in r.summary["notes"][0]


def test_a_surrogate_map_over_a_fixed_parameter_is_refused_and_counts_step_whole(wb):
    from studies.analyses import stability_map

    with pytest.raises(WorkbenchError, match="held them fixed in training"):
        stability_map("orifice_count", "orifice_diameter_mm", source="surrogate", wb=wb,
                      grid=5, x_range=(1, 8), write=False)
    r = stability_map("orifice_count", "orifice_diameter_mm", grid=11, x_range=(1, 8),
                      write=False)
    assert sorted(set(r.table["orifice_count"])) == list(range(1, 9))
    assert r.summary["invalid_fraction"] == 0
    with pytest.raises(WorkbenchError, match="a count takes whole numbers"):
        stability_map("orifice_count", "orifice_diameter_mm", grid=5, x_range=(4.0, 9.5),
                      write=False)


@pytest.mark.parametrize("sets, match", [
    (['training.targets=["stability_margin", "stability_margin"]'], "listed twice"),
    (["training.inputs=limit_cycle"], "the spectrum model's inputs"),
    (['training.compare=["ensemble:limit_cycle"]'], "the spectrum model's inputs"),
    (['search.objective="band:800-200"'], "did you mean 'band:200-800'"),
    (["space.orifice_diameter_mm={lo=1}"], r"must be a value or \{ lo"),
    (["dataset.n.x=1"], "n = {'x': 1}"),
    (["space.x=[" + "[" * 40 + "]" * 41], "nests deeper than 32"),
])
def test_config_values_that_were_accepted_and_wrong(sets, match):
    with pytest.raises(ConfigError, match=match):
        load_config(None, sets)


def test_a_fixed_space_entry_leaves_the_default_search_but_not_an_explicit_one():
    cfg = load_config(None, ["space.seat_diameter_mm=4.0"])
    assert "seat_diameter_mm" not in cfg.search.parameters and cfg.search.parameters
    with pytest.raises(ConfigError, match="not sampled ranges"):
        load_config(None, ["space.seat_diameter_mm=4.0",
                           'search.parameters=["seat_diameter_mm"]'])
    assert load_config(None, ["space.orifice_diameter_mm.lo=1.5"]).space.ranges[
        "orifice_diameter_mm"].hi == 3.0  # a key path changes one end


def test_sets_split_on_semicolons_however_many():
    assert split_assignments(";; dataset.seed=3 ;; simulation.free_run_s=0.03 ;") == [
        "dataset.seed=3", "simulation.free_run_s=0.03"]


@pytest.mark.parametrize("where", ["file", "/proc/no/such"])
def test_an_artifacts_dir_that_cannot_be_one_is_a_message(tmp_path, where):
    target = tmp_path / "a-file" if where == "file" else where
    if where == "file":
        target.write_text("")
    env = {**os.environ, "ARTIFACTS_DIR": str(target)}
    r = subprocess.run([sys.executable, "-m", "poppet", "-q", "dataset", "--set",
                        "dataset.n=4"], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert ("is a file, not a folder" if where == "file" else "No such file") in r.stderr


def test_method_reaches_the_opening_transient_of_a_check(monkeypatch):
    """check(..., method="reference") runs its opening transients (the design's and the
    spec reference's) on the reference integrator too (they ran on the fast one). Here the
    "reference" entry is the fast integrator, counted, so that the test takes seconds."""
    import rom.solvers as solvers
    import studies.spec.check as spec_check
    import studies.spec.limits as spec_limits
    from studies.analyses import check

    seen, runs = [], []
    for module in (spec_check, spec_limits):
        real = module.opening_transient

        def spy(designs, *a, method="fast", _real=real, **kw):
            seen.append(method)
            return _real(designs, *a, method=method, **kw)
        monkeypatch.setattr(module, "opening_transient", spy)

    def counted(p, y0, t0, t1, fs_hz, record_from=None, profile=None):
        runs.append(1)
        return solvers.integrate_fast(p, y0, t0, t1, fs_hz, record_from, profile=profile)
    monkeypatch.setitem(solvers.INTEGRATORS, "reference", counted)
    spec_limits._reference_transient.cache_clear()
    check(Design(), {"flow_lpm": [7.0], "fluid_temp_c": [40.0]}, write=False,
          method="reference", t_end_s=0.05, free_run_s=0.02, hard_excitation=False)
    spec_limits._reference_transient.cache_clear()
    assert seen and set(seen) == {"reference"} and runs


def test_a_design_file_that_cannot_be_written_is_a_message(tmp_path):
    from rom.errors import OutputError

    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    with pytest.raises(OutputError, match="a-file is a file, not a folder"):
        Design().to_toml(blocker / "design.toml")


@pytest.mark.parametrize("kw, match", [({"lo_lpm": 10.0, "hi_lpm": 2.0}, "lo_lpm < hi_lpm"),
                                       ({"steps": 1}, "steps=1"), ({"ds": 0.0}, "ds=0"),
                                       ({"steps": 2.5}, "steps=2.5")])
def test_a_bifurcation_with_a_bad_range_or_step_is_refused(kw, match):
    from rom.dynamics import bifurcation
    from rom.errors import InvalidOptionError

    args = {"lo_lpm": 2.0, "hi_lpm": 10.0, **kw}
    with pytest.raises(InvalidOptionError, match=match):
        bifurcation(Design(), **args)
