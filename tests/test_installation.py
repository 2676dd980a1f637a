"""Robust design for the installation: roles, the [installation] section, risk measures, the
static spec whose bands ride on the back pressure, the adversarial worst case on the
physics, and a search whose answer moves with the declared installation."""
import numpy as np
import pandas as pd
import pytest

from rom import Design
from rom.design import ROLE_OF
from rom.errors import ConfigError
from studies.common import Envelope
from studies.installation import (
    InstallationBox,
    InstallationConfig,
    Risk,
    installation_box,
    parse_risk,
)
from studies.search.config import SearchConfig
from studies.search.result import SearchInfeasible
from studies.search.runner import make_problem, optimize
from studies.search.study import SearchError
from studies.spec import SpecConfig, resolve
from studies.spec.check import static_check
from studies.spec.robust import robust_static, shifted_limits

TRAINED = {"inlet_volume_cm3": (4.0, 15.0), "bulk_modulus_mpa": (800.0, 1600.0),
           "tank_pressure_mpa": (0.3, 0.7), "ripple_pct": (0.5, 5.0),
           "ripple_freq_hz": (400.0, 800.0)}


def test_every_input_has_one_role():
    assert ROLE_OF["orifice_diameter_mm"] == "design"
    assert ROLE_OF["inlet_volume_cm3"] == "installation"
    assert ROLE_OF["tank_pressure_mpa"] == "installation"
    assert ROLE_OF["flow_lpm"] == "operating"
    assert ROLE_OF["jet_force_coeff"] == "coefficient"
    assert set(ROLE_OF.values()) == {"design", "installation", "operating", "coefficient"}
    assert "role" in Design().describe().splitlines()[0]


@pytest.mark.parametrize("name, role", [("inlet_volume_cm3", "installation"),
                                        ("tank_pressure_mpa", "installation"),
                                        ("discharge_coeff", "coefficient")])
def test_an_installation_variable_cannot_be_searched(name, role):
    with pytest.raises(ConfigError, match=rf"{name} is an? {role} variable, not the valve "
                                          r"maker's choice"):
        SearchConfig.parse({"parameters": ["orifice_diameter_mm", name]})
    assert "inlet_volume_cm3" not in SearchConfig().parameters


def test_an_installation_variable_cannot_be_varied_in_a_retrofit(wb):
    with pytest.raises(ConfigError, match="installation variable.*installation.inlet"):
        optimize(wb, vary="inlet_volume_cm3", write=False)


def test_installation_section_checks_its_values():
    for raw, pattern in (({"inlet_volume_cm3": [10.0, 6.0]}, "lo must be below hi"),
                         ({"bulk_modulus_mpa": [5.0, 900.0]}, "bulk_modulus_mpa=5"),
                         ({"ripple_pct": [1.0, 6.0, 5.0]}, "triangular"),
                         ({"risk": "cvar:1.5"}, "cvar:A"),
                         ({"inlet_volume": [6.0, 8.0]}, "did you mean 'inlet_volume_cm3'")):
        with pytest.raises(ConfigError, match=pattern):
            InstallationConfig.parse(raw)
    box = installation_box(InstallationConfig.parse({"inlet_volume_cm3": [6.0, 10.0],
                                                     "bulk_modulus_mpa": [1400.0]}),
                           TRAINED, Design())
    assert box.ranges["inlet_volume_cm3"] == (6.0, 10.0)
    assert box.fixed["bulk_modulus_mpa"] == 1400.0  # a fixed value
    assert box.ranges["tank_pressure_mpa"] == (0.3, 0.7)  # empty: the trained range
    assert box.fixed["return_line_length_m"] == 2.0  # not trained: the design's own
    with pytest.raises(ValueError, match=r"inlet_volume_cm3 = \[2.0, 10.0\] leaves the "
                                         r"trained range \[4, 15\]"):
        installation_box(InstallationConfig.parse({"inlet_volume_cm3": [2.0, 10.0]}),
                         TRAINED, Design())
    with pytest.raises(ValueError, match="return_line_length_m.*training held it at"):
        installation_box(InstallationConfig.parse({"return_line_length_m": [1.0, 3.0]}),
                         TRAINED, Design())


def test_risk_measures():
    v = np.array([[1.0, 2.0, 3.0, 4.0, 10.0]])
    assert Risk("worst").reduce(v)[0] == 10.0
    assert Risk("mean").reduce(v)[0] == 4.0
    assert parse_risk("cvar:0.8").reduce(v)[0] == 10.0  # mean of the worst 20 %
    assert parse_risk("cvar:0.6").reduce(v)[0] == 7.0  # of the worst 40 %: (4 + 10) / 2
    assert np.isclose(parse_risk("quantile:0.5").reduce(v)[0], 3.0)
    assert parse_risk("CVaR: 0.9").text == "cvar:0.9"


def test_box_corners_grid_and_distributions():
    box = InstallationBox({"inlet_volume_cm3": (4.0, 15.0), "tank_pressure_mpa": (0.3, 0.7)},
                          {"tank_pressure_mpa": 0.6}, {"ripple_pct": 2.0})
    c = box.corners()
    assert len(c) == 5 and set(c["inlet_volume_cm3"]) == {4.0, 9.5, 15.0}
    assert (c["ripple_pct"] == 2.0).all()
    g = box.grid({"inlet_volume_cm3": (0.0, 0.5, 1.0), "tank_pressure_mpa": (1.0,)})
    assert len(g) == 3 and (g["tank_pressure_mpa"] == 0.7).all()
    s = box.sample(4000, seed=3)
    assert s["inlet_volume_cm3"].between(4.0, 15.0).all()
    assert abs(s["inlet_volume_cm3"].mean() - 9.5) < 0.1  # uniform
    assert abs(s["tank_pressure_mpa"].mean() - (0.3 + 0.6 + 0.7) / 3) < 0.005  # triangular


def test_the_regulation_band_rides_on_the_tank_pressure():
    """p1 - p_t of a direct-acting valve does not depend on the back pressure (constant bulk
    modulus): the static verdict at any tank pressure, against the band moved with it, is the
    verdict at the reference's, its p_in moved by exactly the difference; so a tank pressure
    range alone is judged at one corner, and a return line range at every corner."""
    env = Envelope(flow_lpm=(2.0, 7.0, 12.0), fluid_temp_c=(40.0,))
    lim = resolve(SpecConfig(), None, env, transient=False)
    designs = [Design(), Design(orifice_diameter_mm=2.5), Design(spring_preload_mm=2.4)]
    at_ref = static_check(designs, env, lim)
    assert at_ref["static_ok"].tolist() == [True, False, False]
    for p_t in (0.3, 0.7):
        moved = static_check([d.replace(tank_pressure_mpa=p_t) for d in designs], env,
                             shifted_limits(lim, p_t))
        assert moved["static_ok"].tolist() == at_ref["static_ok"].tolist()
        assert np.allclose(moved["p_in_max_mpa"] - at_ref["p_in_max_mpa"], p_t - 0.5,
                           atol=1e-9)
    raw = static_check([d.replace(tank_pressure_mpa=0.7) for d in designs], env, lim)
    assert not raw["static_ok"][0]  # against the unmoved band the nominal would fail
    box = installation_box(InstallationConfig(), TRAINED, Design())
    assert len(box.static_corners(Design())) == 1  # the shift is exact
    robust = robust_static(designs, env, lim, box)
    assert np.allclose(robust["p_in_max_mpa"], at_ref["p_in_max_mpa"], rtol=1e-9)
    line = InstallationBox({"tank_pressure_mpa": (0.3, 0.7),
                            "return_line_length_m": (1.0, 12.0)}, {}, {})
    assert len(line.static_corners(Design())) == 4
    long_line = robust_static(designs, env, lim, line)
    assert long_line["p_in_max_mpa"][0] > at_ref["p_in_max_mpa"][0]  # more back pressure
    assert any("installation" in f for f in long_line["failures"][1])


def test_the_adversary_finds_an_interior_worst_case(monkeypatch):
    """On a known landscape (a noise bump inside the box, not at a corner), the corners and
    the local refinement find its top to within the last step; the same number of random
    points alone do not come as close."""
    import studies.search.adversary as adv
    from studies.search.problem import Problem

    peak = {"inlet_volume_cm3": 11.0, "bulk_modulus_mpa": 900.0, "flow_lpm": 5.0}

    def fake_physics(frame, scheduler, **options):
        z = sum(((frame[k] - v) / s) ** 2 for (k, v), s in zip(peak.items(),
                                                             (11.0, 800.0, 10.0)))
        return frame.assign(oaspl_worst_db=90.0 - 40.0 * z, status="ok",
                            self_excited=False, hard_excited=False)

    monkeypatch.setattr(adv, "_physics", fake_physics)
    box = InstallationBox({k: TRAINED[k] for k in ("inlet_volume_cm3", "bulk_modulus_mpa")})
    sc = SearchConfig(flow_lpm=(2.0, 7.0, 12.0), fluid_temp_c=(40.0,))
    ic = InstallationConfig(adversarial_points=0, refine_rounds=5)
    prob = Problem(sc, None, Design(), {}, {}, box, box.grid({}), ic)
    found = adv.adversarial_worst(None, pd.DataFrame([Design().to_dict()]), prob)[0]
    assert found["worst_db"] > 89.5 and found["random_runs"] == 0
    assert abs(found["worst_at"]["inlet_volume_cm3"] - 11.0) < 0.5
    rng = np.random.default_rng(0)
    n = found["runs"]
    rand = pd.DataFrame({"inlet_volume_cm3": rng.uniform(4, 15, n),
                         "bulk_modulus_mpa": rng.uniform(800, 1600, n),
                         "flow_lpm": rng.uniform(2, 12, n)})
    assert fake_physics(rand, "")["oaspl_worst_db"].max() < found["worst_db"]


def test_the_adversary_searches_the_searchs_objective(monkeypatch):
    """With objective = band:200-800, the physics' worst case is the cockpit band's, read from
    the simulated bands as the verification reads it, not the OASPL's: on a landscape whose
    band peaks where the OASPL does not, it finds the band's peak."""
    import studies.search.adversary as adv
    from rom.physics.bands import BAND_COLUMNS, NOMINAL_HZ
    from rom.surrogate.spectrum_parts import COCKPIT_BANDS_HZ
    from studies.search.problem import Problem

    cockpit = [BAND_COLUMNS[NOMINAL_HZ.index(f)] for f in COCKPIT_BANDS_HZ]

    def fake_physics(frame, scheduler, **options):
        band = 80.0 - 40.0 * ((frame["inlet_volume_cm3"] - 11.0) / 11.0) ** 2
        loud = 95.0 - 40.0 * ((frame["inlet_volume_cm3"] - 5.0) / 11.0) ** 2
        return frame.assign(oaspl_worst_db=loud, status="ok", self_excited=False,
                            hard_excited=False, **{c: band for c in cockpit})

    monkeypatch.setattr(adv, "_physics", fake_physics)
    box = InstallationBox({"inlet_volume_cm3": TRAINED["inlet_volume_cm3"]})
    ic = InstallationConfig(adversarial_points=0, refine_rounds=5)
    found = {}
    for objective in ("oaspl", "band:200-800"):
        sc = SearchConfig(flow_lpm=(7.0,), fluid_temp_c=(40.0,), objective=objective)
        prob = Problem(sc, None, Design(), {}, {}, box, box.grid({}), ic)
        found[objective] = adv.adversarial_worst(None, pd.DataFrame([Design().to_dict()]),
                                                 prob)[0]
    assert found["band:200-800"]["objective"] == "band:200-800"
    assert abs(found["band:200-800"]["worst_at"]["inlet_volume_cm3"] - 11.0) < 0.5
    assert abs(found["oaspl"]["worst_at"]["inlet_volume_cm3"] - 5.0) < 0.5
    pts = found["band:200-800"]["points"]
    assert pts["objective_db"].max() == pytest.approx(found["band:200-800"]["worst_db"])


def test_a_narrowed_installation_changes_the_answer(wb):
    """The same retrofit sweep over the trained installation and over a narrowed one (the
    customer's V1 6-10 cm3, E 1400 MPa): other objectives, other studies, and a worst case
    the physics finds inside the narrowed box."""
    sc = SearchConfig(flow_lpm=(4.0, 10.0), fluid_temp_c=(40.0,), ripple_freq_hz=(600.0,),
                      sweep_points=5, robustness_samples=4, top_k=2)
    wide = make_problem(wb, sc.replace(parameters=("orifice_diameter_mm",)), SpecConfig())
    narrow_ic = {"inlet_volume_cm3": [6.0, 10.0], "bulk_modulus_mpa": [1400.0],
                 "adversarial_points": 4, "refine_rounds": 1}
    narrow = make_problem(wb, sc.replace(parameters=("orifice_diameter_mm",)), SpecConfig(),
                          installation=narrow_ic)
    assert len(narrow.inner) < len(wide.inner)
    assert narrow.inner["inlet_volume_cm3"].between(6.0, 10.0).all()
    geoms = pd.DataFrame({"orifice_diameter_mm": [1.6, 1.8, 2.0]})
    a, b = wide.score(wb, geoms), narrow.score(wb, geoms)
    scored = a["scored"].to_numpy() & b["scored"].to_numpy()
    assert scored.any()
    assert not np.allclose(a["objective_db"][scored], b["objective_db"][scored])
    spec = SpecConfig(p_hard_max=1.0, transient=False)
    options = {"t_end_s": 0.02, "free_run_s": 0.02}
    results = []
    for installation in (None, narrow_ic):
        try:
            r = optimize(wb, sc=sc, spec=spec, base="nominal", vary="orifice_diameter_mm",
                         installation=installation, **options)
        except SearchInfeasible as exc:  # an infeasible search still verified
            r = exc.result
        results.append(r)
    assert results[0].study != results[1].study
    rec = [r.verified or r.compromise["verified"] for r in results]
    assert all(v.get("installation") for v in rec)
    at = rec[1]["installation"]["worst_at"]
    assert 6.0 <= at["inlet_volume_cm3"] <= 10.0 and "bulk_modulus_mpa" not in at
    assert (rec[0]["installation"]["worst_db"], rec[0].get("trial")) != \
        (rec[1]["installation"]["worst_db"], rec[1].get("trial"))
    with pytest.raises(SearchError, match="leaves the trained range"):
        make_problem(wb, sc, SpecConfig(), installation={"inlet_volume_cm3": [2.0, 5.0]})


def test_a_design_file_takes_overrides_on_the_command_line(tmp_path):
    from studies.common import parse_design_arg

    path = Design(orifice_diameter_mm=2.1, spring_rate_n_per_mm=7.0).to_toml(tmp_path / "r.toml")
    d = parse_design_arg(f"{path},inlet_volume_cm3=8.5,tank_pressure_mpa=0.6")
    assert d == Design(orifice_diameter_mm=2.1, spring_rate_n_per_mm=7.0,
                       inlet_volume_cm3=8.5, tank_pressure_mpa=0.6)
    assert parse_design_arg("nominal,orifice_diameter_mm=2.5") == \
        Design(orifice_diameter_mm=2.5)
    with pytest.raises(ValueError, match="unknown design parameter"):
        parse_design_arg(f"{path},inlet_volume=8")
    fields = {k: v for k, v in Design().to_dict().items() if isinstance(v, float)}
    long = ",".join(f"{k}={v}" for k, v in fields.items())  # longer than a file name may be
    assert len(long) > 255 and Design.from_dict(parse_design_arg(long)) == Design(**fields)


def test_base_and_reference_stay_apart(wb):
    """A full search with --base keeps the spec's reference (the nominal); a retrofit takes
    its base unless told otherwise."""
    base = Design(spring_preload_mm=3.3)
    sc = SearchConfig(flow_lpm=(4.0, 10.0), fluid_temp_c=(40.0,), ripple_freq_hz=(600.0,))
    spec = SpecConfig(transient=False)
    full = make_problem(wb, sc, spec, base)
    retro = make_problem(wb, sc, spec, base, reference="base")
    back = make_problem(wb, sc, spec, base, reference="nominal")
    assert full.limits.reference_label == "nominal" == back.limits.reference_label
    assert retro.limits.reference_label == "base"
    assert retro.limits.crack_ref_mpa > full.limits.crack_ref_mpa  # the stiffer preload's


def test_the_rig_runs_at_the_spec_conditions_when_asked(tmp_path):
    """`poppet rig step` defaults to the spec's opening transient (0 -> 7 L/min at 40 degC,
    as `check` runs it); --temp sets every design's temperature, a file keeps its label."""
    from studies.rig.cli import _at_temperature

    path = Design(orifice_diameter_mm=1.6).to_toml(tmp_path / "small.toml")
    out = _at_temperature([Design(), {"orifice_diameter_mm": 2.0}, str(path)], 80.0)
    assert out[0].fluid_temp_c == 80.0 and out[1]["fluid_temp_c"] == 80.0
    assert out[2][0] == "small" and out[2][1] == Design(orifice_diameter_mm=1.6,
                                                        fluid_temp_c=80.0)
    from studies.rig.bench import _designs

    ds, labels = _designs(out)
    assert labels[2] == "small" and ds[2].fluid_temp_c == 80.0
    from studies.rig.cli import key_columns

    table = pd.DataFrame([{**Design().to_dict(), "label": "nominal", "overshoot_pct": 164.7,
                           "toct_500hz_db": 50.0}])
    assert list(key_columns(table).columns) == ["label", "flow_lpm", "overshoot_pct"]


def test_one_verdict_vocabulary_in_the_search_table_and_compare(wb):
    """The search's table and `compare` give the same PASS / FAIL on the same designs (the
    baselines), and the message says "meets spec" only when every requirement passes."""
    from studies.analyses.envelope import compare
    from studies.spec.verdict import requirement_verdicts

    env = {"flow_lpm": (4.0, 10.0), "fluid_temp_c": (40.0,), "ripple_freq_hz": (600.0,)}
    sc = SearchConfig(**env, sweep_points=3, robustness_samples=0, top_k=1)
    options = {"t_end_s": 0.02, "free_run_s": 0.02}
    try:
        r = optimize(wb, sc=sc, base="nominal", vary="orifice_diameter_mm",
                     installation={"adversarial_points": 2, "refine_rounds": 0},
                     write=False, **options)
    except SearchInfeasible as exc:
        r = exc.result
    table = r.to_frame().set_index("design")["verdict"]
    c = compare([Design(), Design(orifice_diameter_mm=2.5)], envelope=env,
                labels=["nominal_1.8mm", "baseline_2.5mm"], write=False, **options)
    assert c.table.set_index("design")["verdict"].to_dict() == \
        table[["nominal_1.8mm", "baseline_2.5mm"]].to_dict()
    for f in r.baselines.values():
        v = requirement_verdicts(f)
        assert (v["verdict"] == "PASS") == all(x != "FAIL" for x in v.values())
    if r.verified is not None:
        assert ("meets spec" in r.message) == bool(r.verified["passed"])


def test_an_implausible_measurement_is_read_with_a_warning_naming_the_unit_slip():
    import pandas as pd

    from studies.measurements import MeasurementError, measurements_from_frame
    from studies.plausibility import MeasurementWarning

    f = pd.DataFrame({"flow_lpm": [3.0, 7.0], "fluid_temp_c": [40.0, 40.0],
                      "p_in_mpa": [1.8, 18.53], "spl_db": [70.0, 400.0]})
    with pytest.warns(MeasurementWarning) as record:
        m = measurements_from_frame(f, source="bench.csv")
    text = " | ".join(str(w.message) for w in record)
    assert "p_in_mpa = 18.53" in text and "is this bar? (1.853 MPa)" in text
    assert "spl_db = 400" in text and m.n == 2
    with pytest.raises(MeasurementError, match=r"'pressure_bar'; a pressure in bar\? the "
                                               r"file's column is 'p_in_mpa'"):
        measurements_from_frame(pd.DataFrame({"flow_lpm": [3.0], "pressure_bar": [18.5]}))
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", MeasurementWarning)  # a plausible file: no warning
        measurements_from_frame(f.iloc[[0]].assign(spl_db=70.0))
