import math

import numpy as np
import pytest

from rom import Design, InvalidDesignError
from rom.design import FIELDS, NUMERIC_FIELDS


def test_nominal_and_replace():
    d = Design()
    assert d.orifice_diameter_mm == 1.8 and d.orifice_count == 4
    d2 = d.replace(orifice_diameter_mm=2.0)
    assert d2.orifice_diameter_mm == 2.0 and d.orifice_diameter_mm == 1.8
    with pytest.raises(AttributeError):
        d.orifice_diameter_mm = 3.0  # frozen


def test_dict_round_trip():
    d = Design(orifice_diameter_mm=2.2, fluid_temp_c=60.0, flow_force="paper")
    assert Design.from_dict(d.to_dict()) == d


def test_unknown_keys_are_errors():
    with pytest.raises(InvalidDesignError, match="orifice_diametr_mm.*did you mean"):
        Design.from_dict({"orifice_diametr_mm": 2.0})
    with pytest.raises(InvalidDesignError, match="unknown"):
        Design().replace(colour="red")


@pytest.mark.parametrize("spec", FIELDS, ids=lambda s: s.name)
def test_each_range_rule_names_field_value_and_range(spec):
    bad = spec.lo - 1 if not spec.lo_open else spec.lo
    with pytest.raises(InvalidDesignError) as e:
        Design(**{spec.name: bad})
    msg = str(e.value)
    assert spec.name in msg and f"{bad:g}" in msg and spec.range_text() in msg
    with pytest.raises(InvalidDesignError, match=spec.name):
        Design(**{spec.name: spec.hi * 2 + 1})


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("name", ["orifice_diameter_mm", "flow_lpm", "ripple_pct"])
def test_non_finite_values(name, value):
    with pytest.raises(InvalidDesignError, match=f"{name}=.*not a finite number"):
        Design(**{name: value})


def test_non_numbers_and_non_integers():
    with pytest.raises(InvalidDesignError, match="orifice_diameter_mm='2'"):
        Design(orifice_diameter_mm="2")
    with pytest.raises(InvalidDesignError, match="orifice_count=2.5.*integer"):
        Design(orifice_count=2.5)


def test_spool_must_be_larger_than_seat():
    with pytest.raises(InvalidDesignError, match="spool_diameter_mm=5 must be larger than "
                                                 "seat_diameter_mm=6"):
        Design(seat_diameter_mm=6.0, spool_diameter_mm=5.0)


def test_stroke_beyond_frustum_validity():
    with pytest.raises(InvalidDesignError, match="max_stroke_mm=8 must be below"):
        Design(max_stroke_mm=8.0, seat_diameter_mm=5.0)


def test_return_volume_must_hold_the_stroke():
    with pytest.raises(InvalidDesignError, match="return_volume_cm3=0.01 must exceed"):
        Design(return_volume_cm3=0.01)


def test_temperature_outside_fluid_validity():
    with pytest.raises(InvalidDesignError, match=r"fluid_temp_c=-10 .*skydrol_ld4.*\[0, 100\]"):
        Design(fluid_temp_c=-10.0)
    Design(fluid_temp_c=-10.0, fluid="mil_prf_5606")  # valid for the mineral oil


def test_options_are_checked():
    with pytest.raises(InvalidDesignError, match="fluid='water'"):
        Design(fluid="water")
    with pytest.raises(InvalidDesignError, match="flow_force='cfd'"):
        Design(flow_force="cfd")


def test_every_field_has_a_unit_suffix_or_is_dimensionless():
    for name in NUMERIC_FIELDS:
        spec = [f for f in FIELDS if f.name == name][0]
        assert spec.unit == "-" or name.split("_")[-1] in (
            "mm", "deg", "g", "um", "cm3", "m", "lpm", "mpa", "c", "pct", "hz", "n", "ratio")


def test_the_dataclass_defaults_are_the_nominal_values_of_the_field_table():
    """Each nominal value is written twice in rom/design.py (FIELDS for validation and docs,
    the dataclass for the constructor): this keeps them from drifting apart."""
    import dataclasses

    from rom.design import FIELDS, OPTION_FIELDS

    defaults = {f.name: f.default for f in dataclasses.fields(Design)}
    assert list(defaults) == [f.name for f in FIELDS] + list(OPTION_FIELDS)
    for spec in FIELDS:
        assert defaults[spec.name] == spec.default, spec.name
    for name, (default, _) in OPTION_FIELDS.items():
        assert defaults[name] == default, name


def test_design_columns_keep_their_checks_on_copy():
    import pandas as pd

    from rom.batch import design_columns, prepare

    cols = design_columns(pd.DataFrame({"orifice_diameter_mm": [True, 2.0]}, index=[5, 9]))
    twin = cols.copy()
    assert list(twin.index) == [5, 9] and twin.type_messages[0].startswith(
        "orifice_diameter_mm=True")
    assert list(prepare(twin).valid) == [False, True]
    assert design_columns([Design()]).copy().validated


def test_batch_validation_names_each_rows_first_failing_field():
    """validation_messages checks every field of a batch at once: each row's message is the
    first failing check in field order (finite before range), '' for a valid row."""
    from rom.batch import design_columns
    from rom.design import validation_messages

    cols = design_columns([Design()] * 4)
    cols["seat_diameter_mm"] = np.array([5.0, -1.0, np.nan, 5.0])
    cols["spool_mass_g"] = np.array([5.0, -2.0, -2.0, np.inf])
    cols["orifice_count"] = np.array([4.0, 4.0, 4.0, 2.5])
    msgs = validation_messages(cols)
    assert msgs[0] == ""
    assert msgs[1].startswith("seat_diameter_mm=-1 is outside the valid range (0, 100] mm")
    assert msgs[2].startswith("seat_diameter_mm=nan is not a finite number")
    assert msgs[3].startswith("orifice_count=2.5 is outside the valid range [1, 32]")
    assert msgs[3].endswith("(an integer)")
