"""What the fuzz campaign (benchmarks/fuzz_campaign.py) found, each kept as a test: a clear
error where there was a traceback, the right answer where there was a silent wrong one."""
import numpy as np
import pytest

from rom import Design, evaluate
from rom.design import InvalidDesignError
from rom.errors import InvalidOptionError, OutputError, WorkbenchError

RUN = dict(t_end_s=0.05, free_run_s=0.02, hard_excitation=False)


@pytest.mark.parametrize("options, match", [
    ({"record_from": 0.06}, r"\['record_from'\] are set by the caller"),
    ({"bogus": 1}, r"\['bogus'\] are not options of the 'fast' integrator; valid: \[.*'tol'"),
    ({"tol": 0}, r"tol=0 is outside the valid range \(0, inf\]"),
    ({"tol": "x"}, "tol='x' must be a finite number"),
    ({"stepping": "euler"}, "stepping='euler' must be one of"),
    ({"substeps": 1.5}, "min_substeps=1.5 must be a whole number"),
    ({"max_substeps": -5}, "max_substeps=-5 must be a whole number"),
    ("fast", "solver_options='fast' must be a dict"),
])
def test_solver_options_are_checked_by_name_and_value(options, match):
    with pytest.raises(InvalidOptionError, match=match):
        evaluate([Design(), Design(orifice_diameter_mm=2.5)], solver_options=options, **RUN)


@pytest.mark.parametrize("query", ["nominal", None, 3])
def test_predict_of_something_that_is_no_design_is_a_clear_error(wb, query):
    with pytest.raises(InvalidDesignError, match="designs must be a Design") as e:
        wb.predict(query)
    assert isinstance(e.value, TypeError)


def test_invalid_points_of_a_map_are_left_out_of_its_stable_fraction():
    from studies.analyses import stability_map

    r = stability_map("seat_diameter_mm", "flow_lpm", grid=(12, 3), x_range=(4.0, 9.5),
                      write=False)
    t = r.table
    invalid = ~np.isfinite(t["stability_margin"].to_numpy())
    assert invalid.any() and r.summary["invalid_fraction"] == pytest.approx(invalid.mean())
    counted = ~t["on_stop"].to_numpy(bool) & ~invalid
    assert r.summary["stable_fraction"] == pytest.approx(
        (t["stability_margin"].to_numpy()[counted] > 0).mean())


def test_sensitivity_targets_none_and_an_absurd_n_are_clear_errors(wb):
    from studies.analyses import sensitivity

    with pytest.raises(WorkbenchError, match="targets=None must be a target name"):
        sensitivity(wb, targets=None, n=8, write=False)
    with pytest.raises(WorkbenchError, match="at most 1,048,576"):
        sensitivity(wb, n=2**40, write=False)


def test_a_tolerance_on_a_whole_number_parameter_samples_whole_numbers():
    from studies.tolerances import sample_designs

    s = sample_designs(Design(), {"orifice_count": {"abs": 1.0, "dist": "uniform"}}, 200, 0)
    assert set(s["orifice_count"]) == {3.0, 4.0, 5.0}


def test_paper_into_a_folder_that_cannot_be_written_is_a_clear_error():
    from studies.paper import reproduce

    with pytest.raises(OutputError, match="cannot write the paper's outputs to /proc/forbidden"):
        reproduce("/proc/forbidden")


def test_a_map_range_of_strings_is_refused_not_converted():
    from studies.analyses import stability_map
    from studies.analyses.common import AnalysisError

    with pytest.raises(AnalysisError, match=r"range of cone_half_angle_deg \('1', '2'\): give "
                                            "two numbers"):
        stability_map("cone_half_angle_deg", "orifice_diameter_mm", grid=3,
                      x_range=("1", "2"), write=False)


def test_what_writing_the_numpydoc_found(tmp_path, monkeypatch):
    """A flow out of range in the p-Q curves was a pandas length error; a duplicate of what
    opening_transient fills was a bare TypeError; a model with no nightly round had no report;
    a section that is not a table was a bare TypeError; a step from a flow with no steady
    state read "ok" with NaN figures."""
    from rom.transient import opening_transient
    from studies.spec.datasheet import pq_curves
    from training.nightly import write_nightly_report

    with pytest.raises(InvalidDesignError, match=r"flow_lpm=0 is outside .*\(0, 1000\]"):
        pq_curves({"nominal": Design()}, temps=[40.0], flows=[0.0, 7.0])
    with pytest.raises(TypeError, match="unexpected keyword argument 'ripple'"):
        opening_transient(Design(), ripple=True)  # a Python call error, not a silent overwrite
    from rom.transient import flow_step

    bad_start = flow_step(Design(), flow_from_lpm=900.0, flow_to_lpm=7.0, rise_ms=0.5,
                          duration_ms=2.0).figures.iloc[0]  # no steady state at 900 L/min
    assert bad_start["status"] == "no_equilibrium" and "start flow" in bad_start["message"]
    monkeypatch.setenv("ARTIFACTS_DIR", str(tmp_path))
    text = write_nightly_report("default").read_text()
    assert "none" in text and "rounds.png" not in text
    from data_gen.config import DatasetConfig
    from rom.config import ConfigError

    with pytest.raises(ConfigError, match=r"\[dataset\] must be a table of keys, got 5"):
        DatasetConfig.parse(5)  # was a bare TypeError from dict(5)
    from rom.config import load_config

    with pytest.raises(ConfigError, match=r"no section 'serach' \(did you mean 'search'\?\)"):
        load_config().section("serach")  # was a bare KeyError
