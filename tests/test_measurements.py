"""The measured-rig-data format (studies.measurements, docs/measurements.md)."""

import math

import numpy as np
import pandas as pd
import pytest

from rom import Design, WorkbenchError
from studies.measurements import (
    DEFAULT_SIGMA,
    MeasurementError,
    measurements_from_frame,
    read_measurements,
    write_measurements,
)

GOOD = ("point_id,orifice_diameter_mm,flow_lpm,p_in_mpa,p_in_mpa_sigma,self_excited,"
        "tone_freq_hz,spl_db,_operator,note\n") + """A1,1.8,7,1.90,0.02,0,,61.5,jo,first
A2,2.5,7,2.05,0.03,1,880,90.1,jo,
A3,2.5,11,,,0,,59.0,jo,levels only
"""


def write(tmp_path, text, name="rig.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_reads_conditions_outputs_sigmas_and_labels(tmp_path):
    base = Design(spring_rate_n_per_mm=9.0)
    m = read_measurements(write(tmp_path, GOOD), base=base)
    assert m.n == 3
    assert list(m.point_id) == ["A1", "A2", "A3"]
    assert list(m.note) == ["first", "", "levels only"]
    assert m.conditions == ("orifice_diameter_mm", "flow_lpm")
    assert list(m.designs["orifice_diameter_mm"]) == [1.8, 2.5, 2.5]
    assert (m.designs["spring_rate_n_per_mm"] == 9.0).all()  # absent: the base's value
    assert "_operator" not in m.values and "_operator" not in m.designs
    assert m.outputs == ("p_in_mpa", "tone_freq_hz", "self_excited", "spl_db")
    assert m.sigmas["p_in_mpa"].iloc[1] == 0.03
    assert math.isnan(m.sigmas["p_in_mpa"].iloc[2])  # not measured there
    assert m.sigmas["spl_db"].iloc[0] == DEFAULT_SIGMA["spl_db"]  # no column: the default
    assert m.sigma_given == ("p_in_mpa",)
    assert m.values["tone_freq_hz"].notna().tolist() == [False, True, False]
    assert m.count("spl_db") == 3
    long = m.long()
    assert len(long) == 2 + 1 + 3 + 3


def test_default_sigma_override_and_its_errors(tmp_path):
    path = write(tmp_path, GOOD)
    m = read_measurements(path, default_sigma={"spl_db": 2.5})
    assert m.sigmas["spl_db"].iloc[0] == 2.5
    with pytest.raises(MeasurementError, match="did you mean 'spl_db'"):
        read_measurements(path, default_sigma={"spl_dB": 2.0})
    with pytest.raises(MeasurementError, match="positive"):
        read_measurements(path, default_sigma={"spl_db": 0})


@pytest.mark.parametrize("column, suggestion", [("orifice_diam_mm", "orifice_diameter_mm"),
                                                ("spl_dB", "spl_db"),
                                                ("p_in_mpa_sigm", "p_in_mpa_sigma")])
def test_unknown_column_names_it_and_the_nearest_valid_name(tmp_path, column, suggestion):
    text = f"flow_lpm,{column},p_in_mpa\n7,1,1.9\n"
    with pytest.raises(MeasurementError) as exc:
        read_measurements(write(tmp_path, text))
    assert repr(column) in str(exc.value) and repr(suggestion) in str(exc.value)
    assert isinstance(exc.value, WorkbenchError) and isinstance(exc.value, ValueError)


@pytest.mark.parametrize("sigma", ["-0.1", "0", "nan", "inf", ""])
def test_bad_sigma_is_an_error_naming_line_and_column(tmp_path, sigma):
    text = f"point_id,flow_lpm,spl_db,spl_db_sigma\nP1,7,60,1\nP2,9,61,{sigma}\n"
    with pytest.raises(MeasurementError) as exc:
        read_measurements(write(tmp_path, text))
    msg = str(exc.value)
    assert "line 3" in msg and "'P2'" in msg and "spl_db_sigma" in msg


def test_a_sigma_for_self_excited_is_refused(tmp_path):
    text = "flow_lpm,self_excited,self_excited_sigma\n7,1,0.1\n"
    with pytest.raises(MeasurementError, match="self_excited has no sigma"):
        read_measurements(write(tmp_path, text))


def test_row_without_measured_output(tmp_path):
    text = "point_id,flow_lpm,p_in_mpa,spl_db\nP1,7,1.9,60\nP2,9,,\n"
    with pytest.raises(MeasurementError, match="line 3.*'P2'.*no measured output"):
        read_measurements(write(tmp_path, text))


@pytest.mark.parametrize("cells, match", [
    ("7,2,", "self_excited=.2. must be 0 or 1"),
    ("7,0,600", "tone_freq_hz is given where self_excited = 0"),
    ("abc,1,600", "flow_lpm='abc' is not a number"),
    ("-3,1,600", "flow_lpm=-3 is outside the valid range"),
    ("7,1,-5", "tone_freq_hz=-5 must be positive"),
])
def test_bad_cells(tmp_path, cells, match):
    text = f"flow_lpm,self_excited,tone_freq_hz\n{cells}\n"
    with pytest.raises(MeasurementError, match=match):
        read_measurements(write(tmp_path, text))


def test_missing_empty_and_duplicated(tmp_path):
    with pytest.raises(MeasurementError, match="does not exist"):
        read_measurements(tmp_path / "nope.csv")
    with pytest.raises(MeasurementError, match="empty"):
        read_measurements(write(tmp_path, ""))
    with pytest.raises(MeasurementError, match="no rows"):
        read_measurements(write(tmp_path, "flow_lpm,p_in_mpa\n"))
    with pytest.raises(MeasurementError, match="duplicated point_id"):
        read_measurements(write(tmp_path, "point_id,p_in_mpa\na,1.9\na,2.0\n"))
    with pytest.raises(MeasurementError, match="duplicated column"):
        read_measurements(write(tmp_path, "p_in_mpa,p_in_mpa\n1.9,2.0\n"))


def test_write_round_trip_of_a_derived_frame(tmp_path):
    frame = pd.DataFrame({"orifice_diameter_mm": [1.8, 2.5], "flow_lpm": [7.0, 7.0],
                          "p_in_mpa": [1.9, 2.05], "self_excited": [False, True],
                          "tone_freq_hz": [np.nan, 880.0], "toct_630hz_db": [55.0, 80.0],
                          "toct_630hz_db_sigma": [2.0, 2.0], "_scratch": [1, 2]})
    path = write_measurements(frame, tmp_path / "out.csv")
    text = path.read_text()
    assert "_scratch" not in text and "flow_lpm" not in text  # nominal everywhere: left out
    m = read_measurements(path)
    assert list(m.values["self_excited"]) == [0.0, 1.0]
    assert m.values["tone_freq_hz"].isna().tolist() == [True, False]
    assert list(m.sigmas["toct_630hz_db"]) == [2.0, 2.0]
    again = write_measurements(m, tmp_path / "again.csv")
    assert read_measurements(again).values.equals(m.values)
    with pytest.raises(MeasurementError, match="unknown column 'oaspl_proxy_db'"):
        write_measurements(frame.assign(oaspl_proxy_db=1.0), tmp_path / "bad.csv")


def test_select_splits_by_point_id(tmp_path):
    m = read_measurements(write(tmp_path, GOOD))
    held, rest = m.select(["A2"])
    assert list(held.point_id) == ["A2"] and list(rest.point_id) == ["A1", "A3"]
    assert held.designs["orifice_diameter_mm"].iloc[0] == 2.5
    with pytest.raises(MeasurementError, match="'B9'"):
        m.select(["B9"])


def test_frame_cells_may_be_numbers():
    m = measurements_from_frame(pd.DataFrame({"flow_lpm": [5, 9], "p_in_mpa": [1.8, 1.9]}))
    assert list(m.designs["flow_lpm"]) == [5.0, 9.0]
    assert list(m.point_id) == ["1", "2"]
