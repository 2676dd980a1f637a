"""Surrogates, registry and Workbench: learning a known function, calibrated intervals, the
registry round trip, corrupted and mismatched files, bad query inputs, the trained domain, and
the linear forced response against the nonlinear simulation."""
import json
import warnings

import numpy as np
import pandas as pd
import pytest

from rom import Design, Workbench, evaluate, linear_stability
from rom.batch import prepare
from rom.config import load_config
from rom.physics.stability import linearize, ripple_level_db, ripple_response
from rom.surrogate.ensemble import MLPEnsemble
from rom.surrogate.features import FeatureSpec
from rom.surrogate.gp import GPSurrogate
from rom.surrogate.model import OutOfDomainWarning, RegistryError
from rom.surrogate.registry import read_champion


def test_ensemble_learns_a_known_function_with_calibrated_intervals(rng):
    x = rng.uniform(-2, 2, size=(1200, 2))
    noise = 0.05 * (1 + (x[:, 0] > 0))  # heteroscedastic
    y = np.sin(2 * x[:, 0]) + 0.5 * x[:, 1] ** 2 + noise * rng.standard_normal(1200)
    est = MLPEnsemble(n_members=5, hidden=(64, 64), epochs=150, patience=30, seed=1,
                      device="cpu", progress=False).fit(x[:900], y[:900])
    mu, sd = est.predict(x[900:], return_std=True)
    truth = np.sin(2 * x[900:, 0]) + 0.5 * x[900:, 1] ** 2
    assert np.sqrt(np.mean((mu[:, 0] - truth) ** 2)) < 0.1
    cover = np.mean(np.abs(y[900:] - mu[:, 0]) <= 1.645 * sd[:, 0])
    assert 0.8 <= cover <= 0.98
    # the numpy path of small queries gives the torch path's numbers
    small_mu, small_sd = est.predict(x[900:910], return_std=True)
    assert np.allclose(small_mu, mu[:10], atol=1e-5) and np.allclose(small_sd, sd[:10], rtol=1e-4)
    assert len(x[900:]) > est.SMALL_BATCH
    # the spread knows where it has never seen data
    far = est.predict(np.array([[6.0, 6.0]]), return_std=True)[1][0, 0]
    assert far > 3 * np.median(sd)


def test_gp_interpolates_and_its_label_model_follows_the_label(rng):
    x = rng.uniform(-1, 1, size=(150, 3))
    y = x[:, 0] - 0.3 * x[:, 1]
    gp = GPSurrogate(max_points=150, max_iter=30).fit(x, y, labels=(y > 0.2).astype(float))
    xt = rng.uniform(-1, 1, size=(50, 3))
    truth = xt[:, 0] - 0.3 * xt[:, 1]
    mu, sd = gp.predict(xt, return_std=True)
    assert mu.shape == (50, 1) and np.max(np.abs(mu[:, 0] - truth)) < 0.05
    p = gp.predict_proba(xt)
    assert ((p >= 0) & (p <= 1)).all()
    far = np.abs(truth - 0.2) > 0.3
    assert np.array_equal(p[far] > 0.5, truth[far] > 0.2)
    back = GPSurrogate.from_arrays(gp.get_params(), gp.to_arrays())
    np.testing.assert_allclose(back.predict_proba(xt), p, atol=1e-8)


def test_platt_scaling_recovers_a_known_calibration(rng):
    """Labels drawn with P = sigmoid(2 z - 1) from logits z: Platt finds a = 2, b = -1."""
    from rom.surrogate.ensemble import platt_scaling

    z = rng.normal(0, 2, 20000)
    lab = rng.uniform(size=z.size) < 1 / (1 + np.exp(-(2 * z - 1)))
    a, b = platt_scaling(z, lab)
    assert a == pytest.approx(2.0, abs=0.1) and b == pytest.approx(-1.0, abs=0.1)
    a0, b0 = platt_scaling(z[:50], np.zeros(50))  # no positives: stays finite
    assert np.isfinite([a0, b0]).all()


def test_linear_ripple_response_matches_the_nonlinear_simulation_of_a_stable_design():
    """Small ripple on the stable nominal design: the linear forced level is the OASPL proxy."""
    d = Design(ripple_pct=0.5)
    p = prepare(d).params
    lin = linearize(p)
    amp = ripple_response(p, lin)["p3_amp_pa"]
    level = ripple_level_db(amp, d.ripple_freq_hz)[0]
    sim = evaluate(d, method="reference")  # one design: LSODA is the quick one
    assert sim["status"][0] == "ok" and not sim["self_excited"][0]
    assert abs(level - sim["oaspl_proxy_db"][0]) < 1.0


def test_train_registers_promotes_and_round_trips(trained, monkeypatch):
    root, summary = trained
    monkeypatch.setenv("ARTIFACTS_DIR", str(root))
    assert summary["promoted"] and read_champion()["version"] == summary["version"]
    folder = root / "models" / "default" / "versions" / summary["version"]
    for f in ("manifest.json", "weights.pt", "model.json", "features.json", "report.md",
              "comparison.csv", "plots/parity_residuals.png"):
        assert (folder / f).exists(), f
    man = json.loads((folder / "manifest.json").read_text())
    assert man["dataset"]["name"] == "default" and len(man["dataset"]["hash"]) == 16
    assert {"torch", "scikit-learn"} <= set(man["packages"])
    wb = Workbench.load(device="cpu")
    queries = [Design(), Design(orifice_diameter_mm=2.5)]
    a = wb.predict(queries)
    b = Workbench.load(device="cpu").predict(queries)
    pd.testing.assert_frame_equal(a, b)
    cols = {"stability_margin_mean", "stability_margin_std", "freq_hz_mean", "p_stable",
            "stability_margin_rom", "in_domain"}
    assert cols <= set(a.columns)
    # the hybrid inputs hold the exact linearization: the margin and frequency are its values
    lin = [linear_stability(d) for d in queries]
    np.testing.assert_array_equal(a["stability_margin_mean"], [s.margin for s in lin])
    np.testing.assert_array_equal(a["stability_margin_mean"], a["stability_margin_rom"])
    np.testing.assert_allclose(a["freq_hz_mean"], [s.freq_hz for s in lin], rtol=1e-12)
    assert (a["stability_margin_std"] == 0).all() and (a["freq_hz_std"] == 0).all()
    np.testing.assert_array_equal(a["p_stable"], (a["stability_margin_rom"] > 0).astype(float))
    assert (a["oaspl_proxy_db_std"] > 0).all()  # what the network learns keeps its spread
    # one query form each: a dict of overrides and a DataFrame give the same numbers
    c = wb.predict({"orifice_diameter_mm": 2.5})
    frame = pd.DataFrame([Design(orifice_diameter_mm=2.5).to_dict()])
    pd.testing.assert_frame_equal(c, wb.predict(frame))
    assert np.isclose(c["stability_margin_rom"][0], a["stability_margin_rom"][1])


def test_report_compares_every_variant(trained):
    root, summary = trained
    variants = [r["variant"] for r in summary["comparison"]]
    assert variants == ["ensemble:hybrid", "gp:params", "ensemble:released"]  # + the champion
    assert summary["variant"] == "ensemble:released"
    report = (root / "models/default/versions" / summary["version"] / "report.md").read_text()
    assert "Learning curve: ensemble:hybrid" in report and "gp:params" in report
    assert "Learning curve: ensemble:released" in report and "p_hard" in report
    rows = {r["variant"]: r for r in summary["comparison"]}
    for v in ("ensemble:hybrid", "ensemble:released"):  # the exact margin among the inputs
        assert rows[v]["stability_margin R2"] == 1.0 and rows[v]["stable acc"] == 1.0
        assert np.isnan(rows[v]["stability_margin cov90"])
        assert "stability_margin: the exact ROM value (std 0)" in report
    # the params model learns the margin: its own distribution, its interval's coverage
    assert rows["gp:params"]["stability_margin R2"] < 1.0
    assert 0 < rows["gp:params"]["stability_margin cov90"] <= 1


def test_corrupted_weights_name_the_file(trained, monkeypatch, tmp_path):
    import shutil

    root, summary = trained
    copy = tmp_path / "copy"
    shutil.copytree(root / "models", copy / "models")
    monkeypatch.setenv("ARTIFACTS_DIR", str(copy))
    weights = copy / "models/default/versions" / summary["version"] / "weights.pt"
    weights.write_bytes(weights.read_bytes()[:200])
    with pytest.raises(RegistryError, match="weights.pt does not match its manifest"):
        Workbench.load()


def test_manifest_that_does_not_match_is_an_error(trained, monkeypatch, tmp_path):
    import shutil

    root, summary = trained
    copy = tmp_path / "copy"
    shutil.copytree(root / "models", copy / "models")
    monkeypatch.setenv("ARTIFACTS_DIR", str(copy))
    path = copy / "models/default/versions" / summary["version"] / "manifest.json"
    man = json.loads(path.read_text())
    man["version"] = "someone-else"
    path.write_text(json.dumps(man))
    with pytest.raises(RegistryError, match="manifest.json describes version 'someone-else'"):
        Workbench.load()
    path.write_text("{ not json")
    with pytest.raises(RegistryError, match="manifest.json is not valid JSON"):
        Workbench.load()


def test_no_champion_is_a_clear_error():
    with pytest.raises(RegistryError, match="no champion: looked for .*champion.json "
                                            ".*ARTIFACTS_DIR.* run `poppet train`"):
        Workbench.load()


def test_missing_columns_take_the_nominal_and_bad_cells_give_a_reason(trained, monkeypatch):
    """The rule of evaluate: a missing design column takes the nominal; a NaN or string cell
    makes its row NaN with the reason in invalid_reason (issue #24), never a whole-query
    error."""
    from rom.surrogate.model import InvalidQueryWarning

    root, _ = trained
    monkeypatch.setenv("ARTIFACTS_DIR", str(root))
    wb = Workbench.load(device="cpu")
    frame = pd.DataFrame([Design().to_dict()] * 3)
    full = wb.predict(frame)
    dropped = wb.predict(frame.drop(columns=["spool_mass_g", "fluid"]))
    pd.testing.assert_frame_equal(full, dropped)
    assert (full["invalid_reason"] == "").all()
    frame.loc[1, "flow_lpm"] = np.nan
    frame["spool_mass_g"] = frame["spool_mass_g"].astype(object)
    frame.loc[2, "spool_mass_g"] = "heavy"
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        out = wb.predict(frame)
    kinds = [w.category for w in seen]  # invalid rows are not also called extrapolations
    assert kinds == [InvalidQueryWarning], kinds
    assert "2 of 3 designs cannot be predicted" in str(seen[0].message)
    assert out["invalid_reason"][0] == "" and np.isfinite(out["stability_margin_mean"][0])
    assert out["invalid_reason"][1].startswith("flow_lpm=nan is not a finite number")
    assert "spool_mass_g='heavy' is not a real number" in out["invalid_reason"][2]
    assert out.loc[1:, "stability_margin_mean"].isna().all()
    with pytest.warns(OutOfDomainWarning):  # an extrapolation keeps its prediction, says why
        ood = wb.predict(Design(flow_lpm=15.0))
    assert ood["invalid_reason"][0] == ("extrapolation: flow_lpm=15 is outside the trained "
                                        "range [2, 12]")
    assert np.isfinite(ood["stability_margin_mean"][0])


@pytest.mark.parametrize("index", [None, pd.Index([7, 3, 5], name="run"),
                                   pd.MultiIndex.from_tuples([("a", 1), ("a", 2), ("b", 1)])])
def test_the_prediction_frame_is_the_one_the_dataframe_constructor_builds(index):
    """predict()'s frame skips pandas' per-column checks (prediction.frame_of); the
    result, dtypes (strings, int64, bool) and index included, is pd.DataFrame's."""
    from rom.surrogate.prediction import frame_of as _frame

    cols = {"orifice_diameter_mm": np.array([1.8, 2.0, np.nan]),
            "orifice_count": np.array([4, 4, 3], dtype="int64"),
            "fluid": np.array(["skydrol_ld4", "mil_prf_5606", "skydrol_ld4"], dtype=object),
            "p_hard": np.array([0.1, np.nan, 0.9], dtype=np.float32),
            "in_domain": np.array([True, False, True]),
            "invalid_reason": np.array(["", "extrapolation: x", "no equilibrium"], dtype=object)}
    pd.testing.assert_frame_equal(_frame(cols, index), pd.DataFrame(cols, index=index))
    cols["p_hard"] = [0.1, 0.2, 0.3]  # not an array: the constructor's own path
    pd.testing.assert_frame_equal(_frame(cols, index), pd.DataFrame(cols, index=index))


def test_in_domain_is_false_outside_the_trained_space(trained, monkeypatch):
    root, _ = trained
    monkeypatch.setenv("ARTIFACTS_DIR", str(root))
    wb = Workbench.load(device="cpu")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        inside = wb.predict(Design())
    assert inside["in_domain"].all()
    with pytest.warns(OutOfDomainWarning, match="1 of 3 designs lie outside"):
        out = wb.predict([Design(), Design(flow_lpm=15.0), Design(orifice_diameter_mm=2.0)])
    assert out["in_domain"].tolist() == [True, False, True]
    with pytest.warns(OutOfDomainWarning):  # a parameter held fixed in training
        assert not wb.predict(Design(orifice_count=6))["in_domain"][0]


def test_gp_is_saved_as_data_and_rebuilt_with_the_same_predictions(tmp_path, rng):
    """No pickle: the GP is arrays (npz, allow_pickle=False) + JSON, refactorized on load."""
    import zipfile

    from rom.surrogate.model import Surrogate

    space = load_config().space.to_dict()
    spec = FeatureSpec.from_space("params", space)
    x = rng.uniform(size=(30, len(spec.names)))
    y = np.stack([np.sin(3 * x[:, 0]), x[:, 1] ** 2], axis=1)
    gp = GPSurrogate(max_points=30, max_iter=5).fit(x, y)
    files = Surrogate(spec, gp, "gp", ("stability_margin", "freq_hz")).save(tmp_path)
    assert "gp.npz" in files and not list(tmp_path.glob("*.joblib"))
    back = Surrogate.load(tmp_path).estimator
    xq = rng.uniform(size=(7, len(spec.names)))
    for a, b in zip(gp.predict(xq, return_std=True), back.predict(xq, return_std=True)):
        np.testing.assert_allclose(a, b, rtol=1e-8, atol=1e-10)
    # an npz holding a pickled object array is refused, never unpickled
    np.savez(tmp_path / "gp.npz", x_mean=np.array([object()], dtype=object))
    with pytest.raises(RegistryError, match="gp.npz cannot be loaded"):
        Surrogate.load(tmp_path)
    with zipfile.ZipFile(tmp_path / "gp.npz", "w") as z:
        z.writestr("x_mean.npy", b"garbage")
    with pytest.raises(RegistryError, match="gp.npz cannot be loaded"):
        Surrogate.load(tmp_path)


def test_import_rom_pulls_in_no_torch_optuna_or_dask():
    import subprocess
    import sys

    code = ("import sys, rom; bad = [m for m in ('torch', 'optuna', 'dask') if m in "
            "sys.modules]; print(bad); sys.exit(1 if bad else 0)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_ripple_input_vector_is_the_derivative_of_the_vector_field_in_qin():
    """B = df/dQin of rom.physics.stability equals a finite difference of the model (f is affine in
    Qin)."""
    from rom.physics.model import bulk_modulus, vector_field

    p = prepare([Design(), Design(orifice_diameter_mm=2.5, air_fraction_pct=1.0)]).params
    lin = linearize(p)
    y = lin.eq.y.T
    dq = p.Q0 * 1e-4
    fd = (vector_field(0.0, y, p, qin=p.Q0 + dq) - vector_field(0.0, y, p, qin=p.Q0)) / dq
    b = bulk_modulus(lin.eq.p1, p)[0] / p.V1
    assert np.allclose(fd[2], b, rtol=1e-6)
    assert np.allclose(np.delete(fd, 2, axis=0), 0.0, atol=1e-6 * b.max())


def test_estimators_keep_the_protocol_and_sklearn_clone_works():
    from sklearn.base import clone

    from rom.surrogate.estimator import ESTIMATORS, Estimator, estimator_class

    for kind in ESTIMATORS:
        cls = estimator_class(kind)
        est = cls()
        assert isinstance(est, Estimator) and cls.kind == kind and cls.files
        twin = clone(est.set_params(seed=3))
        assert type(twin) is cls and twin.get_params() == est.get_params()
    with pytest.raises(ValueError, match="Invalid parameter 'colour'"):  # sklearn's own
        estimator_class("gp")().set_params(colour=1)


def test_an_exact_column_has_no_coverage_and_its_gate_line_says_so():
    from training.scoring import regression_metrics
    from training.train import gate_report

    y = np.array([0.1, -0.2, 0.3])
    exact = regression_metrics(y, y, np.zeros(3))
    assert exact["r2"] == 1.0 and exact["rmse"] == 0.0 and np.isnan(exact["coverage90"])
    learned = regression_metrics(y, y + 0.01, np.full(3, 0.1))
    assert learned["coverage90"] == 1.0
    assert regression_metrics(y, y + 1.0, np.full(3, 0.1))["coverage90"] == 0.0
    lines = gate_report({"stability_margin cov90": exact["coverage90"],
                         "oaspl_proxy_db cov90": 0.7, "stable acc": 1.0,
                         "oaspl_proxy_db R2": 0.96}, ["stability_margin", "oaspl_proxy_db"])
    assert "stability_margin: the exact ROM value (std 0), no interval to cover" in lines
    assert ("stable acc = 1.0000 (gate >= 0.97): met (the exact margin: by construction)"
            in lines)
    assert "oaspl_proxy_db R2 = 0.9600 (gate >= 0.95): met" in lines
    assert "oaspl_proxy_db 90 % coverage = 0.700 (gate 0.85..0.95): NOT met" in lines


def test_learning_curve_extrapolation_of_a_barely_falling_curve_is_none_not_a_crash():
    from training.train import n_to_meet

    curve = [{"n_train": 30, "x": 7.0}, {"n_train": 60, "x": 6.9999}]
    assert n_to_meet(curve, "x", 3.0, larger_better=False) is None
    curve = [{"n_train": 500, "x": 8.0}, {"n_train": 4000, "x": 4.0}]
    assert 8000 < n_to_meet(curve, "x", 3.0, larger_better=False) < 20000


def test_released_features_see_the_second_attractor_and_cost_nothing_off_the_band():
    """1.875 mm at 7 L/min (margin +0.001) keeps its full-stroke swing after release; 1.8 mm
    (margin +0.02) decays; 1.0 mm (margin far above the band) gets no runs (zeros)."""
    from rom.batch import prepare
    from rom.physics.stability import linearize
    from rom.surrogate.released import RELEASED_FEATURES, released_features

    p = prepare([Design(orifice_diameter_mm=d) for d in (1.875, 1.8, 1.0)]).params
    lin = linearize(p)
    assert 0 < lin.margin[0] < lin.margin[1] < 0.1 < lin.margin[2]
    f = released_features(p, lin)
    assert set(f) == set(RELEASED_FEATURES)
    assert f["released_sustain_off"][0] > 0.3 and f["released_sustain_off"][1] < 0.01
    assert f["released_oaspl_on"][0] > f["released_oaspl_on"][1] + 1.0  # 10 dB louder
    assert all(f[k][2] == 0.0 for k in RELEASED_FEATURES)


@pytest.mark.parametrize("spectral", [False, True])
def test_released_features_of_a_batch_are_those_of_each_design_alone(monkeypatch, spectral):
    """Chunked kernel calls (RUN_CHUNK) with the two runs of a design side by side give every
    design the features it gets alone, also across chunk edges and with designs of only the
    ripple-on run (spectral, margin <= 0) or none (margin above the band)."""
    import rom.surrogate.released as released
    from rom.batch import prepare
    from rom.physics.stability import linearize

    ds = [Design(orifice_diameter_mm=d, flow_lpm=q) for d in (1.0, 1.8, 1.875, 2.2, 2.5)
          for q in (5.0, 7.0)]
    p = prepare(ds).params
    lin = linearize(p)
    assert (lin.margin < 0).any() and ((lin.margin > 0) & (lin.margin < 0.1)).sum() >= 2
    monkeypatch.setattr(released, "RUN_CHUNK", 3)
    batch = released.released_features(p, lin, spectral=spectral)
    for i in range(p.n):
        one = released.released_features(p.take([i]), linearize(p.take([i])),
                                          spectral=spectral)
        for k, v in one.items():
            assert batch[k][i] == pytest.approx(v[0], rel=1e-9, abs=1e-12), (i, k)
