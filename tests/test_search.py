"""Design search under the functional spec: the problem, what it refuses (a valve on its stop,
p_in out of the band), resume, retrofits and sweeps, infeasible problems with a verified
compromise, verified outputs and the datasheet."""
import json

import numpy as np
import pandas as pd
import pytest

from data_gen import load_dataset
from rom import Design
from rom.config import load_config
from rom.errors import ConfigError
from studies.search.config import Envelope, SearchConfig, search_config
from studies.search.runner import SearchInfeasible, distinct_top, make_problem, optimize
from studies.spec import SpecConfig

QUICK_SIM = {"t_end_s": 0.02, "free_run_s": 0.02}
SMALL = {"flow_lpm": (4.0, 10.0), "fluid_temp_c": (40.0,), "ripple_freq_hz": (600.0,)}
# a retrofit of the nominal in parameters that move no equilibrium (friction and mass): the
# static spec holds everywhere, so tiny searches find feasible designs; the tiny test model's
# P(hard) is poor, so its threshold is off (the physics still refuses hard excitation)
NEAR = {"parameters": ("guide_length_mm", "radial_clearance_um", "spool_mass_g"),
        "ranges": {"guide_length_mm": (5.0, 8.0), "radial_clearance_um": (4.0, 6.0),
                   "spool_mass_g": (4.0, 7.0)},  # lighter: a smaller opening spike
        "prescreen": 60, "prescreen_scored": 20, "robustness_samples": 4}
# the quick runs' 10 ms windows count a few impacts, and a design next to the nominal may
# count one more than it: the impacts limit is not what these tests are about
TEST_SPEC = SpecConfig(p_hard_max=1.0, impacts_max=1000)


def _sc(**kw) -> SearchConfig:
    return SearchConfig(**{**SMALL, **NEAR, **kw})


def test_envelope_frame_holds_the_base_design_outside_the_searched_parameters(wb):
    base = Design(inlet_volume_cm3=5.0, tank_pressure_mpa=0.4)
    prob = make_problem(wb, _sc(), SpecConfig(), base)
    geoms = pd.DataFrame({"guide_length_mm": [3.0, 4.0, 5.0], "radial_clearance_um": 6.0,
                          "spool_mass_g": 8.0})
    f = prob.envelope_frame(geoms)
    assert len(f) == 3 * 2
    assert f["guide_length_mm"].tolist() == [3.0, 3.0, 4.0, 4.0, 5.0, 5.0]
    assert f["flow_lpm"].tolist() == [4.0, 10.0] * 3
    assert (f["inlet_volume_cm3"] == 5.0).all() and (f["tank_pressure_mpa"] == 0.4).all()
    assert Envelope().n == 45


def test_the_search_refuses_a_valve_on_its_stop_and_one_out_of_the_band(wb):
    """Today's kind of answer: quiet because pinned to the stroke limit at rated flow, or an
    inlet pressure that leaves the regulation band somewhere in the envelope."""
    sc = SearchConfig()
    prob = make_problem(wb, sc, SpecConfig())
    nominal = {k: getattr(Design(), k) for k in sc.parameters}
    pinned = {**nominal, "orifice_diameter_mm": 1.2, "max_stroke_mm": 0.5,
              "seat_diameter_mm": 4.2}
    drifting = {**nominal, "orifice_diameter_mm": 2.5}  # p_in 2.48 MPa at 12 L/min, 0 degC
    s = prob.score(wb, pd.DataFrame([nominal, pinned, drifting]))
    c = prob.constraints(s)
    assert s["feasible"].tolist()[1:] == [False, False]
    assert c["stroke_reserve"][1] > 0 and s["stroke_reserve_rated"][1] <= 0
    assert c["regulation"][2] > 0 and s["p_in_max_mpa"][2] > prob.limits.p_in_hi_mpa
    assert c["regulation"][0] <= 0 and c["stroke_reserve"][0] <= 0
    assert not s["scored"][1]  # out of the static spec: the surrogate is not even asked


def test_the_search_keeps_a_design_margin_inside_the_spec_bands(wb):
    """An optimum pushed onto a constraint leaves no room for tolerances: the search's static
    constraints use the bands narrowed by static_margin_pct of the reference's values; the
    verification's spec is the spec itself."""
    lim = make_problem(wb, SearchConfig(static_margin_pct=0.0), SpecConfig()).limits
    # preload so that the cracking pressure sits 0.5 % above the band's lower edge
    d = Design()
    x0 = d.spring_preload_mm * (1 + (lim.crack_lo_mpa * 1.005 - lim.crack_ref_mpa)
                                / (lim.crack_ref_mpa - d.tank_pressure_mpa))
    geom = pd.DataFrame([{**{k: getattr(d, k) for k in SearchConfig().parameters},
                          "spring_preload_mm": x0}])
    for margin, feasible in ((0.0, True), (1.0, False)):
        prob = make_problem(wb, SearchConfig(static_margin_pct=margin), SpecConfig())
        c = prob.constraints(prob.score(wb, geom))
        assert (c["cracking"][0] <= 0) == feasible, margin
        assert prob.limits == lim  # what the verification judges by
        assert np.isclose(prob.search_limits.crack_lo_mpa,
                          lim.crack_lo_mpa + margin / 100 * lim.crack_ref_mpa)


def test_distinct_top_skips_near_duplicates():
    sc = SearchConfig(parameters=("orifice_diameter_mm",), min_distance=0.1)
    trials = pd.DataFrame({"orifice_diameter_mm": [1.0, 1.05, 1.5, 2.0], "trial": range(4)})
    top = distinct_top(trials, sc, {"orifice_diameter_mm": (1.0, 3.0)}, 3)
    assert top["orifice_diameter_mm"].tolist() == [1.0, 1.5, 2.0]


def test_search_config_errors_name_the_key():
    with pytest.raises(ConfigError, match=r"margin_source = 'exact'.*'rom' or 'surrogate'"):
        search_config(load_config(None, ["search.margin_source='exact'"]))
    with pytest.raises(ValueError, match=r"parameters \['orifice_count'\] are not sampled"):
        search_config(load_config(None, ["search.parameters=['orifice_count']"]))
    with pytest.raises(ConfigError, match=r"\[search\] m_min moved to \[spec\] m_min"):
        SearchConfig.parse({"m_min": 0.05})
    with pytest.raises(ConfigError, match="flow_lpm"):
        SearchConfig.parse({"flow_lpm": [True]})
    with pytest.raises(ConfigError, match="flow_lpm is an operating variable"):
        SearchConfig.parse({"parameters": ["flow_lpm"]})


def test_resumed_study_continues_and_recommends_a_verified_design_in_spec(wb, tmp_path):
    sc = _sc(top_k=2, enqueue=3)
    r1 = optimize(wb, n_trials=6, sc=sc, spec=TEST_SPEC, study="resume", dataset="default",
                  **QUICK_SIM)
    log = tmp_path / "art" / "studies" / "resume.log"
    assert log.exists() and r1.n_trials == 6
    first = pd.read_csv(tmp_path / "art" / "search" / "resume" / "trials.csv")
    r2 = optimize(wb, n_trials=9, sc=sc, spec=TEST_SPEC, study="resume", **QUICK_SIM)
    assert r2.n_trials == 9 and r2.timings["trials_run_now"] == 3
    again = pd.read_csv(tmp_path / "art" / "search" / "resume" / "trials.csv")
    pd.testing.assert_frame_equal(first, again.iloc[:6])  # the first trials are kept as they were
    # the recommendation is a verified design, in spec by the physics
    v = r2.verified
    assert r2.recommended is not None and v["feasible"] and v["in_spec"]
    lim = make_problem(wb, sc, TEST_SPEC).limits
    assert lim.p_in_lo_mpa <= v["p_in_min_mpa"] <= v["p_in_max_mpa"] <= lim.p_in_hi_mpa
    assert v["stroke_reserve_rated"] >= 0.1 and v["hard_excited_points"] == 0
    assert v["overshoot_pct"] <= lim.overshoot_max_pct
    out = json.loads((tmp_path / "art" / "search" / "resume" / "result.json").read_text())
    assert set(out) >= {"recommended", "verified", "candidates", "spec"}
    assert out["recommended"]["orifice_diameter_mm"] == r2.recommended.orifice_diameter_mm
    assert r2.physics_simulations["search"] == 0
    assert r2.physics_simulations["verification"] == len(r2.candidates) * 2
    # the verified points of the first run became a training part, without duplicates
    train = load_dataset("default", "train")
    assert train["sample_id"].str.startswith("search-resume-").sum() == len(r1.candidates) * 2
    assert train["sample_id"].is_unique
    # the report is a datasheet: p-Q characteristic and opening transient
    folder = tmp_path / "art" / "search" / "resume"
    assert (folder / "plots" / "pq_characteristic.png").exists()
    assert (folder / "plots" / "opening_transient.png").exists()
    assert "cracking pressure" in (folder / "report.md").read_text()


def test_no_append_keeps_the_dataset_as_it_was(wb):
    before = len(load_dataset("default", "train"))
    optimize(wb, n_trials=3, sc=_sc(top_k=1, append_verified=False), spec=TEST_SPEC,
             study="noappend",
             dataset="default", **QUICK_SIM)
    assert len(load_dataset("default", "train")) == before


def test_study_for_another_problem_is_refused(wb):
    sc = _sc(top_k=1, enqueue=2)
    optimize(wb, n_trials=2, sc=sc, spec=TEST_SPEC, study="other", write=False, **QUICK_SIM)
    with pytest.raises(ValueError, match="exists for a different problem"):
        optimize(wb, n_trials=2, sc=sc, spec=TEST_SPEC, study="other",
                 constraints={"regulation_pct": 10.0}, write=False, **QUICK_SIM)


def test_default_study_names_keep_problems_apart_and_resume_the_same_one(wb):
    sc = _sc(top_k=1, enqueue=2)
    a = optimize(wb, n_trials=2, sc=sc, spec=TEST_SPEC, write=False, **QUICK_SIM)
    b = optimize(wb, n_trials=2, sc=sc, spec=TEST_SPEC, constraints={"stroke_reserve_min": 0.2},
                 write=False, **QUICK_SIM)
    assert a.study != b.study and a.study.startswith(f"{wb.name}-{wb.version}-")
    again = optimize(wb, n_trials=3, sc=sc, spec=TEST_SPEC, write=False, **QUICK_SIM)
    assert again.study == a.study and again.n_trials == 3


def test_an_infeasible_spec_ends_with_the_binding_requirement_and_a_verified_compromise(
        wb, tmp_path):
    sc = _sc(top_k=2, enqueue=2)
    with pytest.raises(SearchInfeasible, match=r"binding requirement is regulation.*Best "
                                               r"compromise.*Nothing is recommended") as exc:
        optimize(wb, n_trials=5, sc=sc, spec=TEST_SPEC, study="infeasible",
                 constraints={"regulation_pct": 0.2}, **QUICK_SIM)
    r = exc.value.result
    assert r.recommended is None and r.compromise is not None
    assert any("p_in" in f for f in r.compromise["verified"]["failures"])
    out = json.loads((tmp_path / "art" / "search" / "infeasible" / "result.json").read_text())
    assert out["recommended"] is None and out["compromise"]["trial"] == r.compromise["trial"]


def test_settings_through_the_api_are_checked_like_the_config(wb):
    for bad, word in (({"margin_source": "bogus"}, "margin_source"),
                      ({"p_hard_max": 5}, "p_hard_max"), ({"top_k": 0}, "top_k"),
                      ({"parameters": ("flow_lpm",)}, "operating variable")):
        with pytest.raises(ConfigError, match=word):
            optimize(wb, n_trials=2, sc=_sc(), constraints=bad, write=False, **QUICK_SIM)
    with pytest.raises(ConfigError, match="n_trials"):
        optimize(wb, n_trials=0, sc=_sc(), write=False, **QUICK_SIM)


def test_a_one_parameter_retrofit_is_a_sweep_with_real_baselines(wb):
    sc = SearchConfig(**SMALL, sweep_points=9, robustness_samples=0)
    try:
        r = optimize(wb, sc=sc, spec=TEST_SPEC, base=Design(), vary=["orifice_diameter_mm"],
                     study="retrofit", write=False, **QUICK_SIM)
    except SearchInfeasible as exc:  # the tiny model's picks may fail the transient
        r = exc.result
    assert r.n_trials == 9 and r.timings["trials_run_now"] == 9  # the grid, no TPE
    assert set(r.bounds) == {"orifice_diameter_mm"}
    if r.recommended is not None:  # only the orifice differs from the base
        assert set(r.recommended.changes()) <= {"orifice_diameter_mm"}
    # the 2.5 mm baseline is the 2.5 mm valve even though the orifice is the searched one
    assert r.baselines["baseline_2.5mm"]["p_in_max_mpa"] != \
        r.baselines["nominal_1.8mm"]["p_in_max_mpa"]


def test_multi_objective_mode_writes_a_pareto_front_against_the_regulation_spread(
        wb, tmp_path):
    sc = _sc(top_k=2, enqueue=3, multi_objective=True)
    try:
        optimize(wb, n_trials=8, sc=sc, spec=TEST_SPEC, study="mo", **QUICK_SIM)
    except SearchInfeasible:
        pass  # the front is of the predicted trials
    assert (tmp_path / "art" / "search" / "mo" / "plots" / "pareto.png").exists()
    trials = pd.read_csv(tmp_path / "art" / "search" / "mo" / "trials.csv")
    assert np.isfinite(trials["p_in_spread_mpa"]).any()


def test_optuna_dashboard_opens_the_study_a_search_wrote(wb, tmp_path):
    """The command the README gives (`optuna-dashboard <journal>`) resolves our journal file
    to a storage, and the dashboard's own WSGI app lists the study with its trials."""
    from wsgiref.util import setup_testing_defaults

    import optuna_dashboard
    from optuna_dashboard._storage_url import get_storage  # what its CLI calls on the path

    sc = _sc(top_k=1, enqueue=2)
    try:
        optimize(wb, n_trials=4, sc=sc, study="dash", **QUICK_SIM)
    except SearchInfeasible:
        pass  # the journal is what the dashboard reads
    journal = tmp_path / "art" / "studies" / "dash.log"
    storage = get_storage(str(journal))
    assert [s.study_name for s in storage.get_all_studies()] == ["dash"]
    app = optuna_dashboard.wsgi(storage)

    def get(path):
        environ = {"PATH_INFO": path, "REQUEST_METHOD": "GET"}
        setup_testing_defaults(environ)
        status = []
        body = b"".join(app(environ, lambda s, h, exc=None: status.append(s)))
        assert status[0].startswith("200"), (path, status, body[:300])
        return json.loads(body)

    studies = get("/api/studies")["study_summaries"]
    assert [s["study_name"] for s in studies] == ["dash"]
    detail = get(f"/api/studies/{studies[0]['study_id']}")
    assert len(detail["trials"]) >= 4


def test_search_result_reads_as_a_design_and_a_table(wb):
    r = optimize(wb, n_trials=5, sc=_sc(top_k=2, enqueue=2), spec=TEST_SPEC, study="table",
                 write=False, **QUICK_SIM)
    assert isinstance(r.recommended, Design)
    assert r.recommended.flow_lpm == Design().flow_lpm  # the envelope sets the operating point
    frame = r.to_frame()
    assert list(frame["design"][:2]) == ["nominal_1.8mm", "baseline_2.5mm"]
    assert frame["design"].str.startswith("recommended").sum() == 1
    assert len(frame) == 3 + len(r.candidates)
    assert {"p_in_min_mpa", "stroke_reserve_rated", "overshoot_pct"} <= set(frame.columns)
    assert len(repr(r)) < 600 and "worst OASPL" in repr(r)

