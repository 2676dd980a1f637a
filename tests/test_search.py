"""Design search: problem construction, resume, infeasible problems, verified outputs."""
import json

import numpy as np
import pandas as pd
import pytest

from data_gen import load_config, load_dataset
from rom import Design
from studies.search.config import Envelope, SearchConfig, search_config
from studies.search.runner import (
    SearchInfeasible,
    constraint_values,
    distinct_top,
    envelope_frame,
    optimize,
)

QUICK_SIM = {"t_end_s": 0.02, "free_run_s": 0.02}
SMALL = {"flow_lpm": (4.0, 10.0), "fluid_temp_c": (40.0,), "ripple_freq_hz": (600.0,)}


def test_envelope_frame_is_every_geometry_at_every_point():
    sc = SearchConfig(**SMALL)
    geoms = pd.DataFrame([{p: Design().to_dict()[p] for p in sc.parameters}] * 3)
    geoms["orifice_diameter_mm"] = [1.0, 1.5, 2.0]
    f = envelope_frame(geoms, sc)
    assert len(f) == 3 * 2
    assert f["orifice_diameter_mm"].tolist() == [1.0, 1.0, 1.5, 1.5, 2.0, 2.0]
    assert f["flow_lpm"].tolist() == [4.0, 10.0] * 3
    assert (f["tank_pressure_mpa"] == Design().tank_pressure_mpa).all()
    assert Envelope().n == 45


def test_constraints_are_feasible_when_nonpositive():
    sc = SearchConfig(m_min=0.05, p_in_max_mpa=3.0)
    assert all(v <= 0 for v in constraint_values(0.06, 2.0, sc).values())
    c = constraint_values(0.01, 3.5, sc)
    assert c["margin"] == pytest.approx(0.04) and c["p_in_max"] == pytest.approx(0.5)


def test_distinct_top_skips_near_duplicates():
    sc = SearchConfig(parameters=("orifice_diameter_mm",), min_distance=0.1)
    trials = pd.DataFrame({"orifice_diameter_mm": [1.0, 1.05, 1.5, 2.0], "trial": range(4)})
    top = distinct_top(trials, sc, {"orifice_diameter_mm": (1.0, 3.0)}, 3)
    assert top["orifice_diameter_mm"].tolist() == [1.0, 1.5, 2.0]


def test_search_config_errors_name_the_key():
    with pytest.raises(ValueError, match="margin_source = 'exact' must be"):
        search_config(load_config(None, ["search.margin_source='exact'"]))
    with pytest.raises(ValueError, match=r"parameters \['orifice_count'\] are not sampled"):
        search_config(load_config(None, ["search.parameters=['orifice_count']"]))


def test_resumed_study_continues_and_recommends_a_verified_design(wb, tmp_path):
    sc = SearchConfig(**SMALL, top_k=2, prescreen=50, enqueue=3, m_min=0.0)
    r1 = optimize(wb, n_trials=6, sc=sc, study="resume", dataset="default", **QUICK_SIM)
    log = tmp_path / "art" / "studies" / "resume.log"
    assert log.exists() and r1.n_trials == 6
    first = pd.read_csv(tmp_path / "art" / "search" / "resume" / "trials.csv")
    r2 = optimize(wb, n_trials=9, sc=sc, study="resume", **QUICK_SIM)
    assert r2.n_trials == 9 and r2.timings["trials_run_now"] == 3
    again = pd.read_csv(tmp_path / "art" / "search" / "resume" / "trials.csv")
    pd.testing.assert_frame_equal(first, again.iloc[:6])  # the first trials are kept as they were
    # the recommendation is a verified design, verified feasible
    assert r2.recommended is not None and r2.verified["feasible"]
    assert r2.verified["min_margin"] >= 0.0 and r2.verified["self_excited_points"] == 0
    out = json.loads((tmp_path / "art" / "search" / "resume" / "result.json").read_text())
    assert set(out) >= {"recommended", "verified", "candidates"}
    assert out["recommended"]["orifice_diameter_mm"] == r2.recommended.orifice_diameter_mm
    assert r2.physics_simulations["search"] == 0
    assert r2.physics_simulations["verification"] == len(r2.candidates) * 2
    # the verified points of the first run became a training part, without duplicates
    train = load_dataset("default", "train")
    assert train["sample_id"].str.startswith("search-resume-").sum() == len(r1.candidates) * 2
    assert train["sample_id"].is_unique


def test_study_for_another_problem_is_refused(wb):
    sc = SearchConfig(**SMALL, top_k=1, prescreen=30, enqueue=2, m_min=0.0)
    optimize(wb, n_trials=2, sc=sc, study="other", write=False, **QUICK_SIM)
    with pytest.raises(ValueError, match="exists for a different problem"):
        optimize(wb, n_trials=2, sc=sc, study="other", constraints={"m_min": 0.01},
                 write=False, **QUICK_SIM)


def test_default_study_names_keep_problems_apart_and_resume_the_same_one(wb):
    sc = SearchConfig(**SMALL, top_k=1, prescreen=30, enqueue=2, m_min=0.0)
    a = optimize(wb, n_trials=2, sc=sc, write=False, **QUICK_SIM)
    b = optimize(wb, n_trials=2, sc=sc, constraints={"m_min": 0.01}, write=False, **QUICK_SIM)
    assert a.study != b.study and a.study.startswith(f"{wb.name}-{wb.version}-")
    again = optimize(wb, n_trials=3, sc=sc, write=False, **QUICK_SIM)
    assert again.study == a.study and again.n_trials == 3


def test_infeasible_problem_ends_with_a_clear_message_and_no_recommendation(wb, tmp_path):
    sc = SearchConfig(**SMALL, top_k=2, prescreen=20, enqueue=2)
    with pytest.raises(SearchInfeasible, match=r"no design is predicted feasible in 5 trials.*"
                                               r"\(m_min = 0.9\).*p_hard_max.*"
                                               r"Nothing is recommended"):
        optimize(wb, n_trials=5, sc=sc, study="infeasible", constraints={"m_min": 0.9},
                 **QUICK_SIM)
    out = json.loads((tmp_path / "art" / "search" / "infeasible" / "result.json").read_text())
    assert out["recommended"] is None and out["candidates"] == []


def test_multi_objective_mode_writes_a_pareto_front(wb, tmp_path):
    sc = SearchConfig(**SMALL, top_k=2, prescreen=30, enqueue=3, m_min=0.0,
                      multi_objective=True)
    r = optimize(wb, n_trials=8, sc=sc, study="mo", **QUICK_SIM)
    assert (tmp_path / "art" / "search" / "mo" / "plots" / "pareto.png").exists()
    assert r.recommended is not None
    assert np.isfinite(r.verified["p_in_rated_mpa"])


def test_optuna_dashboard_opens_the_study_a_search_wrote(wb, tmp_path):
    """The command the README gives (`optuna-dashboard <journal>`) resolves our journal file
    to a storage, and the dashboard's own WSGI app lists the study with its trials."""
    from wsgiref.util import setup_testing_defaults

    import optuna_dashboard
    from optuna_dashboard._storage_url import get_storage  # what its CLI calls on the path

    sc = SearchConfig(**SMALL, top_k=1, prescreen=20, enqueue=2, m_min=0.0)
    optimize(wb, n_trials=4, sc=sc, study="dash", **QUICK_SIM)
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
    sc = SearchConfig(**SMALL, top_k=2, prescreen=30, enqueue=2, m_min=0.0)
    r = optimize(wb, n_trials=5, sc=sc, study="table", write=False, **QUICK_SIM)
    assert isinstance(r.recommended, Design)
    assert r.recommended.flow_lpm == Design().flow_lpm  # the envelope sets the operating point
    frame = r.to_frame()
    assert list(frame["design"][:2]) == ["nominal_1.8mm", "baseline_2.5mm"]
    assert frame["design"].str.startswith("recommended").sum() == 1
    assert len(frame) == 3 + len(r.candidates)
    assert len(repr(r)) < 600 and "worst OASPL" in repr(r)
