"""Regulation as a bench sees it (time-mean p_in and its pulsation, both attractors, against
the spec's band), the rig's files, and drawing-ready designs with their physics yield."""

import numpy as np
import pandas as pd
import pytest

from rom import Design
from rom.errors import ConfigError
from studies.common import Envelope
from studies.drawing import drawing_rows, function_yield, round_design
from studies.spec import SpecConfig, resolve
from studies.spec.dynamic import dynamic_figures
from studies.spec.verdict import physics_rows, requirement_verdicts, verdicts
from studies.tolerances import DEFAULT_RESOLUTION, DEFAULT_TOLERANCES, ToleranceTable

QUICK = {"t_end_s": 0.06, "free_run_s": 0.03}


def test_time_mean_regulation_fails_an_oscillating_valve_the_equilibrium_passes():
    """The nominal chatters on its seat at 2 L/min: its equilibrium p_in is in the band, its
    time-mean is not. At 12 L/min it is still, and the time-mean is the equilibrium."""
    env = Envelope(flow_lpm=(2.0, 12.0), fluid_temp_c=(40.0,), ripple_freq_hz=(600.0,))
    lim = resolve(SpecConfig(), None, env, transient=False)
    rows = physics_rows(pd.DataFrame([Design().to_dict()]), env, **QUICK)
    by_flow = rows.set_index("flow_lpm")
    assert by_flow.loc[2.0, "self_excited"] and not by_flow.loc[12.0, "self_excited"]
    assert lim.p_in_lo_mpa <= by_flow.loc[2.0, "p_in_mpa"] <= lim.p_in_hi_mpa
    assert by_flow.loc[2.0, "p_in_mean_mpa"] < lim.p_in_lo_mpa
    # still: the time-mean is the equilibrium (mass conservation over the window), but for
    # the supply ripple's rectification through the square-law opening (about 1 %)
    assert by_flow.loc[12.0, "p_in_mean_mpa"] == pytest.approx(by_flow.loc[12.0, "p_in_mpa"],
                                                               rel=0.02)
    f = verdicts(pd.DataFrame([Design().to_dict()]), rows, env, lim, transient=False)[0]
    v = requirement_verdicts(f)
    assert v["regulation"] == "PASS" and v["regulation while running"] == "FAIL"
    assert any(s.startswith("time-mean p_in") and "at 2 L/min" in s for s in f["failures"])
    assert f["p_in_mean_min_mpa"] == pytest.approx(by_flow.loc[2.0, "p_in_mean_mpa"])
    assert v["verdict"] == "FAIL" and not f["in_spec"]
    # the switch turns the time-mean check off, and the pulsation limit bites on its own
    lim_off = resolve(SpecConfig(dynamic_regulation=False, pulsation_max_mpa=0.5), None, env,
                      transient=False)
    fig, fails = dynamic_figures(rows, lim_off)
    assert not any(s.startswith("time-mean") for s in fails)
    assert any(s.startswith("inlet pulsation") for s in fails)
    assert fig["pulsation_max_mpa"] == pytest.approx(rows["p_in_pp_mpa"].max())


def test_the_relative_pulsation_and_impact_limits_are_the_references_worst():
    env = Envelope(flow_lpm=(2.0, 12.0), fluid_temp_c=(40.0,), ripple_freq_hz=(600.0,))
    lim = resolve(SpecConfig(), None, env, transient=False, noise=True, **QUICK)
    rows = physics_rows(pd.DataFrame([Design().to_dict()]), env, **QUICK)
    assert lim.pulsation_limit_mpa == pytest.approx(np.nanmax(rows["p_in_pp_mpa"]))
    assert lim.impacts_limit == rows["impacts"].max()
    _, fails = dynamic_figures(rows, lim)  # the reference holds its own limits
    assert not any(s.startswith(("inlet pulsation", "impacts")) for s in fails)
    assert {r["requirement"] for r in lim.rows()} >= {"regulation while running",
                                                      "inlet pulsation", "impacts"}


def test_check_gives_the_time_mean_and_pulsation_per_point_as_the_rig_does():
    """`check`'s points and the rig's staircase read the same p_in time-mean and pulsation on
    a still point and on a limit cycle (same attractor, different runs)."""
    from studies.analyses.envelope import check
    from studies.rig.bench import rig_staircase

    c = check(Design(), envelope={"flow_lpm": (3.0, 12.0), "fluid_temp_c": (40.0,),
                                  "ripple_freq_hz": (600.0,)}, write=False)
    pts = c.table.set_index("flow_lpm")
    rig = rig_staircase([Design(fluid_temp_c=40.0, ripple_freq_hz=600.0)], [3.0, 12.0],
                        dwell_s=0.25, write=False).figures.groupby("flow_lpm").last()
    for q in (3.0, 12.0):
        assert rig.loc[q, "p_in_mpa"] == pytest.approx(pts.loc[q, "p_in_mean_mpa"], rel=0.03)
        assert rig.loc[q, "p_in_pp_mpa"] == pytest.approx(pts.loc[q, "p_in_pp_mpa"], rel=0.1)
    assert pts.loc[3.0, "self_excited"] and not pts.loc[12.0, "self_excited"]


def test_a_drawing_rounds_every_design_field_to_its_resolution():
    d = Design(orifice_diameter_mm=1.8367, radial_clearance_um=4.2649,
               cone_half_angle_deg=21.8, spool_mass_g=4.26, max_stroke_mm=1.20661)
    r = round_design(d, DEFAULT_RESOLUTION)
    assert (r.orifice_diameter_mm, r.radial_clearance_um, r.cone_half_angle_deg,
            r.spool_mass_g, r.max_stroke_mm) == (1.84, 4.3, 22.0, 4.3, 1.21)
    assert r.flow_lpm == d.flow_lpm and r.inlet_volume_cm3 == d.inlet_volume_cm3  # not drawn
    assert r.spool_top_volume_cm3 == 0.05  # a cavity the dimensions make, not rounded
    assert round_design(r, DEFAULT_RESOLUTION) == r
    # a value next to a bound stays inside the valid range
    from rom.design import FIELD_BY_NAME

    f = FIELD_BY_NAME["radial_clearance_um"]
    near = round_design(Design(radial_clearance_um=f.hi - 0.01), {"radial_clearance_um": 0.3})
    assert f.lo <= near.radial_clearance_um <= f.hi
    rows = {x["field"]: x for x in drawing_rows(r, DEFAULT_RESOLUTION, DEFAULT_TOLERANCES)}
    assert rows["orifice_diameter_mm"]["value"] == "1.84"
    assert rows["orifice_diameter_mm"]["tolerance"] == "+-0.02 mm"
    assert rows["spring_rate_n_per_mm"]["tolerance"] == "+-5 % (normal, 3 sigma)"
    assert rows["guide_length_mm"]["tolerance"] == "general"


def test_the_resolution_is_configurable_in_tolerances_and_checked():
    t = ToleranceTable.parse({"orifice_diameter_mm": {"abs": 0.01, "resolution": 0.005},
                              "guide_length_mm": {"resolution": 0.5}})
    assert t.resolution["orifice_diameter_mm"] == 0.005 and t.resolution["guide_length_mm"] == 0.5
    assert t.table["orifice_diameter_mm"]["abs"] == 0.01 and "guide_length_mm" not in t.table
    assert round_design(Design(guide_length_mm=5.3), t.resolution).guide_length_mm == 5.5
    with pytest.raises(ConfigError, match="resolution of inlet_volume_cm3.*installation"):
        ToleranceTable.parse({"inlet_volume_cm3": {"resolution": 1.0}})
    with pytest.raises(ConfigError, match=r"resolution of spool_mass_g = -1 must be a positive"):
        ToleranceTable.parse({"spool_mass_g": {"resolution": -1}})


def test_the_function_yield_counts_what_fails_as_built():
    """A design whose cracking pressure sits on its band's edge fails about half its draws
    on it; the nominal, in the band's middle, fails none."""
    env = Envelope(flow_lpm=(4.0, 10.0), fluid_temp_c=(40.0,), ripple_freq_hz=(600.0,))
    lim = resolve(SpecConfig(transient=False), None, env, transient=False)
    table = {"spring_preload_mm": {"abs": 0.05, "dist": "uniform"}}
    y = function_yield(Design(), table, 60, env, lim)
    assert y["yield"] == 1.0 and y["failing"] == {} and len(y["table"]) == 60
    # the preload that puts the cracking pressure on the band's upper edge
    pt = Design().tank_pressure_mpa  # p_crack - p_t is proportional to the preload
    edge = Design(spring_preload_mm=Design().spring_preload_mm * (lim.crack_hi_mpa - pt)
                  / (lim.crack_ref_mpa - pt))
    y = function_yield(edge, table, 200, env, lim)
    assert 0.3 < y["yield"] < 0.7 and y["failing"].get("cracking pressure", 0) > 50
    lo, hi = y["yield_ci95"]
    assert lo < y["yield"] < hi


def test_rig_files_name_designs_by_label_and_leave_bands_below_the_floor_empty():
    from rom.physics.bands import BAND_COLUMNS
    from studies.measurements import read_measurements
    from studies.rig.bench import rig_staircase

    r = rig_staircase([("quiet", Design(fluid_temp_c=40.0))], [7.0], dwell_s=0.2,
                      name="labels")
    steps = pd.read_csv(r.folder / "steps.csv")
    assert set(steps["design"]) == {"quiet"}
    m = pd.read_csv(r.folder / "measurements.csv")
    bands = m[[c for c in BAND_COLUMNS if c in m.columns]]
    levels = bands.to_numpy(float)
    assert np.isnan(levels).any() and np.isfinite(levels).any()  # some bands hold no power
    assert (levels[np.isfinite(levels)] > -20.0).all()  # no floor written as if measured
    assert read_measurements(r.folder / "measurements.csv").n == 1  # it still reads
