"""Calibration to measurements (studies.calibration): synthetic truth through the physics,
noise, calibration; the truth must land inside the posterior intervals, an unidentifiable
parameter must be flagged, bad priors and parameters without data must be clear errors.
The long form (`--full`) checks the coverage of the 90 % intervals over 20 seeds."""

import argparse

import numpy as np
import pandas as pd
import pytest

from rom import evaluate
from studies.calibration import (
    PriorError,
    calibrate,
    parameter_table,
    parse_prior,
    posterior_designs,
)
from studies.calibration.cli import add_arguments, run
from studies.measurements import MeasurementError, measurements_from_frame

FAST = dict(initial_runs=20, round_runs=12, rounds=1, check_runs=20, max_steps=2000,
            walkers=16, round_steps=400, final_refits=0)
STATIC_TRUTH = {"discharge_coeff": 0.64, "jet_force_coeff": 0.62}
STATIC_POINTS = [(d, q) for d in (1.8, 2.5) for q in (3.0, 7.0, 11.0)] + [(2.2, 5.0)]


def synthetic(points, truth, seed, outputs=("p_in_mpa",), offset=0.0, sigma=None):
    """A measurement frame: the fast physics at `truth`, plus Gaussian noise."""
    sigma = {"p_in_mpa": 0.01, "spl_db": 1.0, "tone_freq_hz": 5.0, **(sigma or {})}
    rng = np.random.default_rng(seed)
    pts = pd.DataFrame(points, columns=["orifice_diameter_mm", "flow_lpm"])
    out = evaluate(pts.assign(**truth), simulate=any(o != "p_in_mpa" for o in outputs),
                   hard_excitation=False)
    frame = pts.copy()
    frame["point_id"] = [f"d{d:g}-q{q:g}" for d, q in points]
    n = len(pts)
    if "p_in_mpa" in outputs:  # a bench's gauge: the time-mean wherever the valve runs
        p_in = out["p_in_mean_mpa"] if any(o != "p_in_mpa" for o in outputs) else \
            out["p_in_mpa"]
        frame["p_in_mpa"] = p_in + rng.normal(0, sigma["p_in_mpa"], n)
    if "spl_db" in outputs:
        frame["spl_db"] = out["oaspl_proxy_db"] + offset + rng.normal(0, sigma["spl_db"], n)
    if "self_excited" in outputs:
        frame["self_excited"] = out["self_excited"].astype(int)
    for band in (o for o in outputs if o.startswith("toct_")):
        frame[band] = out[band] + offset + rng.normal(0, 1.5, n)
    return frame


def test_priors_parse_and_check_the_valid_range(tmp_path):
    p = parse_prior("jet_force_coeff=normal(0.5, 0.1)[0.2, 1]")
    assert (p.kind, p.loc, p.scale, p.lo, p.hi) == ("normal", 0.5, 0.1, 0.2, 1.0)
    z = parse_prior("air_fraction_pct=uniform(0, 2, p_zero=0.25)")
    assert z.value(np.array([-0.1]))[0] == 0.0 and z.ppf(np.array([0.2]))[0] == 0.0
    assert np.isclose(np.mean(z.sample(np.random.default_rng(0), 20000) == 0), 0.25, atol=0.01)
    ln = parse_prior("bulk_modulus_mpa=lognormal(1400, 0.2)")
    assert ln.lo == pytest.approx(1400 * np.exp(-0.8)) and ln.hi == pytest.approx(
        1400 * np.exp(0.8))
    with pytest.raises(PriorError, match=r"upper bound 1.2 is outside the valid range "
                                         r"\(0, 1\] of discharge_coeff"):
        parse_prior("discharge_coeff=uniform(0.5, 1.2)")
    with pytest.raises(PriorError, match="lower bound -0.5 is outside"):
        parse_prior("coulomb_friction_n=normal(0.1, 0.2)[-0.5, 1]")
    with pytest.raises(PriorError, match="did you mean 'discharge_coeff'"):
        parse_prior("discharge_coef=uniform(0.5, 0.9)")
    with pytest.raises(PriorError, match="kind 'beta' unknown"):
        parse_prior("discharge_coeff=beta(1, 2)")
    with pytest.raises(PriorError, match="mean 0.95 is outside its bounds"):
        parse_prior("discharge_coeff=normal(0.95, 0.1)[0.5, 0.9]")
    with pytest.raises(PriorError, match="spread"):
        parse_prior("discharge_coeff=normal(0.7, 0)")
    f = tmp_path / "priors.toml"
    f.write_text('[parameters.discharge_coeff]\nprior = "normal"\nmean = 0.7\nsd = 0.05\n'
                 'bounds = [0.5, 0.9]\n[parameters.spring_rate_n_per_mm]\nbounds = [6, 10]\n')
    table, explicit = parameter_table(None, f)
    assert table["discharge_coeff"].kind == "normal" and "spring_rate_n_per_mm" in table
    assert explicit == {"discharge_coeff", "spring_rate_n_per_mm"}
    f.write_text('[parameters.discharge_coeff]\nbounds = [0.5, 1.5]\n')
    with pytest.raises(PriorError, match="priors.toml.*1.5 is outside the valid range"):
        parameter_table(None, f)
    with pytest.raises(PriorError, match="has no default prior"):
        parameter_table(["spring_rate_n_per_mm"])


def test_no_data_for_a_parameter_is_an_error_naming_it():
    frame = synthetic(STATIC_POINTS[:3], STATIC_TRUTH, 0)
    with pytest.raises(PriorError, match="no data for parameter bulk_modulus_mpa.*dynamic"):
        calibrate(measurements_from_frame(frame), params=["discharge_coeff",
                                                          "bulk_modulus_mpa"], write=False)
    with pytest.raises(PriorError, match="no data for parameter level_offset_db"):
        calibrate(measurements_from_frame(frame), params=["discharge_coeff",
                                                          "level_offset_db"], write=False)
    with pytest.raises(PriorError, match="given per point by the measurement file"):
        calibrate(measurements_from_frame(frame), params=["flow_lpm"],
                  priors=["flow_lpm=uniform(2, 12)"], write=False)
    with pytest.raises(PriorError, match="unknown option"):
        calibrate(measurements_from_frame(frame), walker=3, write=False)


SEPARABLE = {"discharge_coeff": 0.64, "orifice_coeff": 0.78}


@pytest.mark.parametrize("seed", [1, 2])
def test_static_truth_inside_the_95_intervals(seed):
    frame = synthetic(STATIC_POINTS, SEPARABLE, seed)
    res = calibrate(measurements_from_frame(frame), params=list(SEPARABLE), write=False,
                    seed=seed, **FAST)
    for name, value in SEPARABLE.items():
        lo, hi = res.interval(name, 0.95)
        assert lo <= value <= hi, (name, value, lo, hi)
        assert hi - lo < 0.5 * (res.priors[name].hi - res.priors[name].lo)  # it learned
    assert res.diagnostics["ess"]["discharge_coeff"] > 200
    assert res.identifiability["status"]["discharge_coeff"] in ("identified", "weakly identified")


def test_unidentifiable_parameter_is_flagged_not_reported_as_known():
    """One p_in value cannot separate the seat discharge coefficient from the jet force
    coefficient: one combination is fixed, the other direction is the prior's."""
    frame = synthetic([(2.0, 7.0)], STATIC_TRUTH, 4)
    res = calibrate(measurements_from_frame(frame), params=list(STATIC_TRUTH), write=False,
                    **FAST)
    ident = res.identifiability
    assert min(ident["singular_values"]) < 1.0
    assert any("not separable" in s for s in ident["sentences"]), ident["sentences"]
    assert "identified" not in {ident["status"][n] for n in STATIC_TRUTH}


def test_default_set_without_dynamic_data_leaves_those_out_with_a_note():
    frame = synthetic(STATIC_POINTS, STATIC_TRUTH, 5)
    res = calibrate(measurements_from_frame(frame), write=False,
                    **{**FAST, "max_steps": 1000})
    assert set(res.names) == {"discharge_coeff", "orifice_coeff", "jet_force_coeff"}
    assert any("bulk_modulus_mpa not calibrated: no data" in n for n in res.notes)


def test_dynamic_calibration_with_level_offset_writes_its_files(tmp_path, monkeypatch):
    truth = {"bulk_modulus_mpa": 1100.0}
    points = [(1.8, 11.0), (2.2, 7.0), (2.5, 7.0), (2.0, 5.0)]
    frame = synthetic(points, truth, 6, outputs=("spl_db", "self_excited", "toct_800hz_db"),
                      offset=5.0, sigma={"spl_db": 0.5})
    path = tmp_path / "rig.csv"
    frame.to_csv(path, index=False)
    res = calibrate(path, params=["bulk_modulus_mpa", "level_offset_db"], name="dyn",
                    seed=6, **FAST)
    for name, value in {**truth, "level_offset_db": 5.0}.items():
        lo, hi = res.interval(name, 0.95)
        assert lo <= value <= hi, (name, value, lo, hi)
    assert res.identifiability["status"]["level_offset_db"] == "identified"
    assert any("bands are compared, not fitted" in n for n in res.notes)
    band = res.predictive[res.predictive["output"] == "toct_800hz_db"]
    assert len(band) == len(points) and band["median"].notna().all()
    folder = res.folder
    for f in ("samples.parquet", "summary.csv", "predictive.csv", "calibrated.toml",
              "report.md", "result.json", "plots/corner.png", "plots/predictive_spl_db.png",
              "plots/predictive_self_excited.png", "plots/predictive_bands.png"):
        assert (folder / f).is_file(), f
    table = pd.read_csv(folder / "predictive.csv")
    spl = table[table["output"] == "spl_db"]
    assert (spl["pred_hi"] - spl["pred_lo"] > spl["cred_hi"] - spl["cred_lo"]).all()
    from rom import Design

    design = Design.from_toml(folder / "calibrated.toml")
    assert design.bulk_modulus_mpa == pytest.approx(res.summary.set_index(
        "parameter").loc["bulk_modulus_mpa", "q50"])
    import zipfile

    from rom.export import export_fmu

    fmu = export_fmu(folder / "calibrated.toml", tmp_path / "calibrated.fmu", binaries=False)
    xml = zipfile.ZipFile(fmu).read("modelDescription.xml").decode()
    assert f'start="{design.bulk_modulus_mpa!r}"' in xml  # the calibrated valve, exported
    rows = posterior_designs(folder / "samples.parquet", {"orifice_diameter_mm": 2.0}, n=5)
    assert len(rows) == 5 and (rows["orifice_diameter_mm"] == 2.0).all()
    assert rows["bulk_modulus_mpa"].nunique() > 1 and len(rows.attrs["level_offset_db"]) == 5
    assert "physics check" in (folder / "report.md").read_text().lower()


def test_cli_runs_and_refuses_bad_input(tmp_path):
    frame = synthetic(STATIC_POINTS, STATIC_TRUTH, 7)
    path = tmp_path / "rig.csv"
    frame.to_csv(path, index=False)
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args([str(path), "--params", "discharge_coeff,jet_force_coeff",
                              "--holdout", "d2.2-q5", "--name", "cli", "--rounds", "0",
                              "--max-steps", "1500", "--walkers", "16"])
    assert run(args) == 0
    heldout = pd.read_csv(tmp_path / "artifacts" / "calibration" / "cli" / "heldout.csv")
    assert list(heldout["point_id"]) == ["d2.2-q5"] and heldout["within_2sigma"].all()
    bad = parser.parse_args([str(path), "--prior", "discharge_coeff=uniform(0.5, 1.2)"])
    with pytest.raises(PriorError, match="outside the valid range"):
        run(bad)
    frame.rename(columns={"p_in_mpa": "p_inlet_mpa"}).to_csv(path, index=False)
    with pytest.raises(MeasurementError, match="did you mean 'p_in_mpa'"):
        run(parser.parse_args([str(path)]))


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["static", "dynamic"])
def test_coverage_of_the_90_intervals_over_20_seeds(full, kind):
    """Long form only (the short form is the seeds above): over 20 seeds, the 90 % intervals
    hold the truth between 75 % and 100 % of the time. static: three coefficients from p_in
    at seven points; dynamic: the bulk modulus, the jet force coefficient and the level
    offset from p_in, self_excited and SPL at six points."""
    if not full:
        pytest.skip("the coverage over 20 seeds runs under --full (make test-full)")
    if kind == "static":
        truth, points, outputs = {**STATIC_TRUTH, "orifice_coeff": 0.76}, STATIC_POINTS, (
            "p_in_mpa",)
    else:
        truth = {"bulk_modulus_mpa": 1150.0, "jet_force_coeff": 0.45}
        points = [(1.8, 5.0), (1.8, 11.0), (2.2, 7.0), (2.2, 11.0), (2.5, 7.0), (2.5, 9.0)]
        outputs = ("p_in_mpa", "spl_db", "self_excited")
    hits = []
    for seed in range(20):
        frame = synthetic(points, truth, 100 + seed, outputs=outputs, offset=3.0)
        params = list(truth) + (["level_offset_db"] if kind == "dynamic" else [])
        res = calibrate(measurements_from_frame(frame), params=params, write=False,
                        seed=seed, **{**FAST, "rounds": 2, "max_steps": 4000, "walkers": 24})
        for name, value in {**truth, "level_offset_db": 3.0}.items():
            if name in res.names:
                lo, hi = res.interval(name, 0.90)
                hits.append(lo <= value <= hi)
    coverage = float(np.mean(hits))
    print(f"\n{kind}: the 90 % intervals hold the truth in {coverage:.1%} of {len(hits)} "
          "(parameter, seed) pairs")
    assert 0.75 <= coverage <= 1.0, (coverage, len(hits))


def test_p_in_means_the_time_mean_where_the_physics_runs():
    """One meaning per measured name: with a dynamic output measured, the model's p_in is
    the time-mean of the same runs as the tone and the SPL (a chattering 2.5 mm valve's
    differs from its equilibrium); with p_in alone, its equilibrium."""
    from studies.calibration.physics import run_physics
    from studies.measurements import measurements_from_frame

    frame = pd.DataFrame({"orifice_diameter_mm": [1.8, 2.5], "flow_lpm": [7.0, 3.0],
                          "fluid_temp_c": [40.0, 40.0], "p_in_mpa": [1.9, 1.9],
                          "spl_db": [60.0, 90.0]})
    m = measurements_from_frame(frame)
    dyn = run_physics(m, ("jet_force_coeff",), np.array([[0.5]]), ("p_in_mpa", "spl_db"))
    stat = run_physics(m, ("jet_force_coeff",), np.array([[0.5]]), ("p_in_mpa",))
    rows = evaluate(m.designs, hard_excitation=False)
    np.testing.assert_allclose(dyn.values["p_in_mpa"][0], rows["p_in_mean_mpa"], rtol=1e-9)
    np.testing.assert_allclose(stat.values["p_in_mpa"][0], rows["p_in_mpa"], rtol=1e-9)
    assert rows["self_excited"].iloc[1]
    assert abs(rows["p_in_mean_mpa"].iloc[1] - rows["p_in_mpa"].iloc[1]) > 0.02
