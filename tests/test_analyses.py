"""Engineering analyses: design files, envelope check and comparison, stability maps (against
the paper's map), sensitivity (against analytic Sobol indices), tolerance yield (against the
physics), the search's yield option and bound flags, and their bad arguments."""
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from rom import Design
from rom.design import DesignFileError
from studies.analyses import (
    AnalysisError,
    check,
    compare,
    sensitivity,
    stability_map,
    tolerance_table,
)
from studies.analyses.tolerance import sample_designs

QUICK = {"t_end_s": 0.02, "free_run_s": 0.02}
POINT = {"flow_lpm": [7.0], "fluid_temp_c": [38.0], "ripple_freq_hz": [600.0]}


def test_design_file_round_trip_and_errors(tmp_path):
    d = Design(orifice_diameter_mm=1.0474429662662603, orifice_count=6, fluid="mil_prf_5606")
    path = d.to_toml(tmp_path / "d.toml", note="from a test\nsecond line")
    text = path.read_text()
    assert text.startswith("# Poppet valve design") and "# from a test" in text
    assert "flow_lpm" not in text  # only what differs from nominal
    assert Design.from_toml(path) == d
    (tmp_path / "typo.toml").write_text("[design]\norifice_diam_mm = 2.0\n")
    with pytest.raises(DesignFileError, match="did you mean 'orifice_diameter_mm'"):
        Design.from_toml(tmp_path / "typo.toml")
    (tmp_path / "bad.toml").write_text("[design]\norifice_diameter_mm = -2.0\n")
    with pytest.raises(DesignFileError, match=r"bad.toml: orifice_diameter_mm=-2 is outside"):
        Design.from_toml(tmp_path / "bad.toml")
    with pytest.raises(DesignFileError, match="does not exist"):
        Design.from_toml(tmp_path / "missing.toml")


def test_check_gives_a_verdict_that_follows_the_points(tmp_path):
    env = {"flow_lpm": [4.0, 9.0], "fluid_temp_c": [38.0], "ripple_freq_hz": [600.0]}
    r = check({"orifice_diameter_mm": 2.5}, env, name="c25", **QUICK)
    assert len(r.table) == 2 and r.summary["points"] == 2
    assert r.summary["min_valve_margin"] == pytest.approx(r.table["stability_margin"].min())
    assert r.summary["verdict"] == "FAIL" and r.summary["self_excited_points"] >= 1
    assert "opening transient still oscillating" in r.summary["failures"]
    assert (r.folder / "report.md").exists() and (r.folder / "plots" / "envelope.png").exists()
    assert (r.folder / "plots" / "pq_characteristic.png").exists()
    assert Design.from_toml(r.folder / "design.toml") == Design(orifice_diameter_mm=2.5)
    path = Design().to_toml(tmp_path / "nominal.toml")
    r2 = check(path, POINT, write=False)  # full-length runs: the release decays by 0.15 s
    assert r2.summary["design"] == "nominal" and r2.summary["verdict"] == "PASS"


def test_a_valve_that_stopped_regulating_fails_check_with_the_requirement_named():
    """The old search's answer: quiet because pinned to its stroke limit."""
    pinned = Design(orifice_diameter_mm=1.2, max_stroke_mm=0.5, seat_diameter_mm=4.2)
    env = {"flow_lpm": [2.0, 7.0, 12.0], "fluid_temp_c": [40.0], "ripple_freq_hz": [600.0]}
    r = check(pinned, env, write=False, **QUICK)
    assert r.summary["verdict"] == "FAIL"
    why = r.summary["failures"]
    assert "at 12 L/min, 40 degC > 2.18 MPa" in why and "on its stroke limit at 7 L/min" in why
    assert r.summary["on_stop_points"] >= 1


def test_compare_side_by_side_with_spectra():
    r = compare([Design(), {"orifice_diameter_mm": 2.5}], POINT, labels=["1.8 mm", "2.5 mm"],
                name="cmp")
    assert list(r.table["design"]) == ["1.8 mm", "2.5 mm"]
    assert r.table["worst_oaspl_db"].iloc[1] > r.table["worst_oaspl_db"].iloc[0] + 10
    assert r.summary["best"] == "1.8 mm"
    assert (r.folder / "plots" / "spectra.png").exists()
    with pytest.raises(AnalysisError, match="at least one design"):
        compare([], POINT)


def test_rom_map_reproduces_the_paper_boundary(tmp_path):
    from studies.paper import stability_map as paper_map

    d, q, margin, _ = paper_map(tmp_path / "paper.png", n_grid=11)
    r = stability_map("orifice_diameter_mm", "flow_lpm", source="rom", grid=11,
                      x_range=(1.0, 3.0), y_range=(2.0, 12.0), name="m")
    mine = r.table["stability_margin"].to_numpy().reshape(11, 11)
    np.testing.assert_allclose(mine, margin, rtol=0, atol=1e-12)
    b = r.extra["boundary"]
    assert len(b) > 0
    at7 = b[np.isclose(b["y"], 7.0)]["x_boundary"]
    assert len(at7) == 1 and 1.85 < at7.iloc[0] < 1.95  # the paper's 1.8 mm cure, 2.0 unstable
    assert (r.folder / "plots" / "map.png").exists()


def test_map_bad_arguments():
    with pytest.raises(AnalysisError, match="did you mean 'flow_lpm'"):
        stability_map("orifice_diameter_mm", "flow_lmp")
    with pytest.raises(AnalysisError, match="a grid of one point"):
        stability_map("orifice_diameter_mm", "flow_lpm", grid=1)
    with pytest.raises(AnalysisError, match="two different parameters"):
        stability_map("flow_lpm", "flow_lpm")
    with pytest.raises(AnalysisError, match="source='cfd'"):
        stability_map("orifice_diameter_mm", "flow_lpm", source="cfd")
    with pytest.raises(AnalysisError, match="needs a trained model"):
        stability_map("orifice_diameter_mm", "flow_lpm", source="surrogate")
    with pytest.raises(AnalysisError, match="fixed in the design space"):
        stability_map("orifice_diameter_mm", "return_volume_cm3")


def test_surrogate_and_physics_maps_have_regions(wb):
    r = wb.stability_map("orifice_diameter_mm", "flow_lpm", source="surrogate", grid=(5, 4),
                         name="ms")
    assert r.table.shape == (20, 6) and r.table["oaspl_worst_db"].notna().all()
    assert r.table["on_stop"].dtype == bool and r.summary["extrapolated"] == []
    wide = wb.stability_map("orifice_diameter_mm", "flow_lpm", source="surrogate", grid=3,
                            x_range=(0.5, 3.0), write=False)
    assert "beyond the trained" in wide.summary["extrapolated"][0]
    with pytest.raises(AnalysisError, match="leaves the valid range"):
        wb.stability_map("orifice_diameter_mm", "flow_lpm", x_range=(-1, 3))
    r = stability_map("orifice_diameter_mm", "flow_lpm", source="physics", grid=3,
                      write=False, **QUICK)
    assert set(r.table.columns) >= {"stability_margin", "p_hard", "oaspl_worst_db"}


class _Linear:
    """A stand-in model (studies.protocol.Model): y = 3 a + 1 b (+ 0 c) on uniform [0, 1]^3:
    S1 = (0.9, 0.1, 0)."""

    targets = ("y",)
    name, version, kind, has_spectrum = "stub", "0", "stub", False
    trained_ranges = {"orifice_diameter_mm": (1.0, 2.0), "flow_lpm": (2.0, 3.0),
                      "spool_mass_g": (4.0, 5.0)}
    fixed_values: dict = {}

    def predict(self, frame, warn=True, with_design=True, spectrum=False):
        y = 3 * frame["orifice_diameter_mm"] + frame["flow_lpm"] + 0 * frame["spool_mass_g"]
        return pd.DataFrame({"y_mean": y.to_numpy(float)})


def test_sobol_indices_match_the_analytic_ones():
    from studies.protocol import Model

    assert isinstance(_Linear(), Model)  # the analyses need no more of a model than this
    r = sensitivity(_Linear(), "y", "sobol", 1024, write=False)
    t = r.table.set_index("parameter")
    assert t.loc["orifice_diameter_mm", "S1"] == pytest.approx(0.9, abs=0.05)
    assert t.loc["flow_lpm", "S1"] == pytest.approx(0.1, abs=0.03)
    assert abs(t.loc["spool_mass_g", "ST"]) < 0.01
    assert r.summary["surrogate_calls"] == 1024 * 5
    m = sensitivity(_Linear(), "y", "morris", 20, write=False).table
    assert list(m["parameter"][:2]) == ["orifice_diameter_mm", "flow_lpm"]
    assert m.set_index("parameter").loc["orifice_diameter_mm", "mu_star"] == pytest.approx(3.0)


def test_sensitivity_on_the_model_obeys_the_index_bounds(wb):
    r = wb.sensitivity(["stability_margin", "p_hard"], "sobol", 64, name="sens")
    for target in ("stability_margin",):
        t = r.table[r.table["target"] == target]
        assert t["S1"].sum() <= 1 + np.sqrt((t["S1_conf"] ** 2).sum()) + 0.05
        assert (t["ST"] >= t["S1"] - t["ST_conf"] - t["S1_conf"] - 0.02).all()
    assert (r.folder / "plots" / "stability_margin.png").exists()
    with pytest.raises(AnalysisError, match="power of 2"):
        wb.sensitivity(["stability_margin"], "sobol", 100)
    with pytest.raises(AnalysisError, match="did you mean 'stability_margin'"):
        wb.sensitivity(["stability_margn"])
    with pytest.raises(AnalysisError, match="method='anova'"):
        wb.sensitivity(["stability_margin"], "anova")


def test_tolerance_table_errors():
    with pytest.raises(AnalysisError, match="tolerance table is empty"):
        tolerance_table({})
    with pytest.raises(AnalysisError, match="did you mean 'radial_clearance_um'"):
        tolerance_table({"radial_clearence_um": {"abs": 1.0}})
    with pytest.raises(AnalysisError, match="exactly one of abs or rel"):
        tolerance_table({"spring_rate_n_per_mm": {"abs": 1.0, "rel": 0.05}})
    with pytest.raises(AnalysisError, match="must be a positive finite number"):
        tolerance_table({"spring_rate_n_per_mm": {"rel": -0.05}})
    with pytest.raises(AnalysisError, match="dist = 'triangular'"):
        tolerance_table({"spring_rate_n_per_mm": {"rel": 0.05, "dist": "triangular"}})
    assert "orifice_diameter_mm" in tolerance_table()  # the config's default table


def test_tolerance_samples_follow_the_table():
    table = tolerance_table({"orifice_diameter_mm": {"abs": 0.02},
                             "spring_rate_n_per_mm": {"rel": 0.06, "dist": "normal"}})
    s = sample_designs(Design(), table, 20_000, seed=3)
    d = s["orifice_diameter_mm"] - 1.8
    assert d.abs().max() <= 0.02 and d.abs().max() > 0.0199 and abs(d.mean()) < 1e-3
    assert s["spring_rate_n_per_mm"].std() == pytest.approx(8.0 * 0.06 / 3, rel=0.03)
    assert (s["flow_lpm"] == 7.0).all()


def test_tolerance_yield_is_verified_by_the_physics(wb):
    r = wb.tolerance(Design(), {"orifice_diameter_mm": {"abs": 0.1}}, n=60, envelope=POINT,
                     verify=4, name="tol", **QUICK)
    s = r.summary
    assert 0 <= s["yield"] <= 1
    assert s["yield_ci95"][0] <= s["yield"] <= s["yield_ci95"][1]
    assert s["cracking_mpa"]["p05"] <= s["cracking_mpa"]["p50"] <= s["cracking_mpa"]["p95"]
    assert s["out_of_spec_samples"] >= 0
    assert s["verified_samples"] == 4 and 0 <= s["yield_simulated_on_verified"] <= 1
    ver = r.extra["verification"]
    assert len(ver) == 4 and s["agreement"] == (ver["predicted_pass"]
                                                == ver["simulated_pass"]).mean()
    # the worst corner of +-0.1 mm is the larger orifice (the paper: larger is less stable)
    assert s["worst_corner"] == {"orifice_diameter_mm": "+"}
    assert (r.folder / "report.md").exists() and (r.folder / "samples.csv").exists()
    with pytest.raises(AnalysisError, match="n=5 must be an integer of at least 10"):
        wb.tolerance(Design(), n=5)


def test_search_with_a_yield_floor_writes_a_design_file_and_flags_bounds(wb, tmp_path):
    from studies.search.config import SearchConfig
    from studies.search.runner import optimize
    from studies.spec import SpecConfig

    sc = SearchConfig(**{"flow_lpm": (4.0, 10.0), "fluid_temp_c": (40.0,),
                         "ripple_freq_hz": (600.0,)}, top_k=2, prescreen=30, enqueue=2,
                      min_yield=0.01, yield_samples=10, robustness_samples=0,
                      parameters=("radial_clearance_um", "guide_length_mm", "spool_mass_g"),
                      ranges={"spool_mass_g": (4.0, 7.0)})
    r = optimize(wb, n_trials=5, sc=sc, spec=SpecConfig(p_hard_max=1.0, noise_limit_db=150.0,
                                                        impacts_max=1000),
                 study="yield", **QUICK)
    # the recommendation is its drawing: every field at its resolution, verified, with the
    # physics function yield of its tolerance draws
    d = r.drawing
    assert d["yield"]["samples"] == 10 and 0.01 <= r.verified["drawing_yield"] <= 1
    assert r.verified["feasible"] and d["reached"]
    assert r.recommended.radial_clearance_um == round(r.recommended.radial_clearance_um, 1)
    assert r.recommended.guide_length_mm == round(r.recommended.guide_length_mm, 1)
    frame = r.drawing_frame().set_index("field")
    assert frame.loc["radial_clearance_um", "tolerance"] == "+-1 um"
    folder = tmp_path / "art" / "search" / "yield"
    assert (folder / "drawing.csv").exists() and "## Drawing" in (folder / "report.md").read_text()
    loaded = Design.from_toml(folder / "recommended.toml")
    assert loaded == r.recommended
    lo, hi = r.bounds["guide_length_mm"]
    edge = r.recommended.replace(guide_length_mm=lo)
    r.recommended = edge
    assert r.on_bounds()["guide_length_mm"].startswith("at the lower bound")


def test_analysis_commands_and_their_exit_codes(tmp_path):
    def poppet(*args):
        return subprocess.run([sys.executable, "-m", "poppet", *args], capture_output=True,
                              text=True, timeout=300)

    r = poppet("check", "nominal", "--flow", "7", "--temp", "38", "--ripple",
               "600", "--name", "cli")
    assert r.returncode == 0, r.stderr
    assert "verdict" in r.stdout and "PASS" in r.stdout and "report:" in r.stdout
    r = poppet("map", "orifice_diameter_mm", "flow_lpm", "--grid", "1")
    assert r.returncode == 2 and "a grid of one point" in r.stderr
    r = poppet("check", "orifice_diameter_mm=abc")
    assert r.returncode == 2 and "is not a number" in r.stderr
    r = poppet("tolerance", "nominal")
    assert r.returncode == 1 and "no champion" in r.stderr


def test_check_and_tolerance_under_a_posterior_give_probabilities(tmp_path, wb):
    """A calibration's posterior through the physics: every draw is a plausible valve and a
    verdict's frequency over the draws is its probability."""
    rng = np.random.default_rng(0)
    post = pd.DataFrame({"discharge_coeff": rng.uniform(0.6, 0.8, 40),
                         "jet_force_coeff": rng.uniform(0.3, 0.7, 40)})
    post.to_parquet(tmp_path / "samples.parquet")
    r = check(Design(), POINT, write=False, posterior=tmp_path / "samples.parquet",
              posterior_draws=6, **QUICK)
    s = r.summary
    assert s["posterior_draws"] == 6 and 0 <= s["p_pass"] <= 1
    assert s["p_pass_ci95"][0] <= s["p_pass"] <= s["p_pass_ci95"][1]
    assert s["p_pass"] <= min(s["p_in_spec"], s["p_quiet"], s["p_no_hard_excitation"])
    t = wb.tolerance(Design(), {"orifice_diameter_mm": {"abs": 0.05}}, n=20, envelope=POINT,
                     verify=0, write=False, posterior=tmp_path / "samples.parquet",
                     posterior_draws=4, **QUICK)
    assert t.summary["posterior_draws"] == 4 and 0 <= t.summary["yield_posterior"] <= 1
    with pytest.raises(AnalysisError, match="posterior_draws"):
        check(Design(), POINT, write=False, posterior=tmp_path / "samples.parquet",
              posterior_draws=1, **QUICK)
