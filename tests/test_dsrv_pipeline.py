"""The workbench on the second valve type (`make all VALVE=dsrv` in small): the config's
valve and its defaults, a dsrv dataset checked against the dsrv schema, a surrogate trained on
its targets that answers with the exact linearization and refuses poppet designs, and the
relief-valve search whose answer the physics verifies."""

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from data_gen.generate import generate, load_dataset
from data_gen.store import DatasetError, DatasetStore, table_bytes
from rom import Design
from rom.config import load_config
from rom.errors import ConfigError
from rom.surrogate.registry import load_champion
from rom.valves import ValveTypeError, valve_type
from rom.valves.design_files import read_design
from rom.valves.dsrv.model import linearize
from rom.valves.dsrv.search import stable_range_lpm
from studies.valve_search import valve_search
from training.train import train

DSRV = valve_type("dsrv")
SMALL = ["dataset.valve=dsrv", "dataset.n=48", "dataset.chunk_size=24",
         "dataset.in_process=true", "training.members=2", "training.epochs=30",
         "training.patience=10", "training.hidden=[32, 32]",
         'training.compare=["ensemble:hybrid"]', "training.learning_curve=[24]",
         "search.top_k=2"]


def test_the_valve_lays_its_defaults_under_the_config():
    cfg = load_config(None, ["dataset.valve=dsrv"])
    assert cfg.dataset.name == "dsrv" and cfg.training.model_name == "dsrv"
    assert cfg.training.inputs == "hybrid" and cfg.training.targets[0] == "stability_margin"
    assert set(cfg.space.names) == set(DSRV.default_space) and cfg.space.valve == "dsrv"
    own = load_config(None, ["dataset.valve=dsrv", "dataset.name=mine"])
    assert own.dataset.name == "mine"  # the config's own value wins
    assert load_config().dataset.name == "default"  # the poppet's untouched
    with pytest.raises(ConfigError, match="registered: .*'dsrv'.*'poppet'"):
        load_config(None, ["dataset.valve=gate"])
    with pytest.raises(ConfigError, match="valid names of the dsrv valve"):
        load_config(None, ["dataset.valve=dsrv", "space.orifice_diameter_mm=2.0"])
    with pytest.raises(ConfigError, match=r"\[valve_spec.dsrv\] unknown key 'cracking'"):
        load_config(None, ["dataset.valve=dsrv", "valve_spec.dsrv.cracking=1"])


def test_stable_range_from_hopf_flows():
    hopf = [{"flow_lpm": 5.0}, {"flow_lpm": 30.0}]
    assert stable_range_lpm(hopf, 2.0, 60.0, stable_at_lo=False) == (5.0, 30.0)
    # two stable pieces: the wider in ratio (flows span decades)
    assert stable_range_lpm(hopf, 2.0, 60.0, stable_at_lo=True) == (2.0, 5.0)
    assert stable_range_lpm([{"flow_lpm": 3.0}, hopf[1]], 2.0, 60.0, True) == (30.0, 60.0)
    assert stable_range_lpm([], 2.0, 60.0, stable_at_lo=False) is None


@pytest.fixture(scope="module")
def dsrv_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("dsrv")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ARTIFACTS_DIR", str(root))
        cfg = load_config(None, SMALL)
        manifest = generate(cfg, progress=False)
        summary = train(cfg, progress=False)
        result = valve_search(cfg, n_trials=12, name="small", progress=False)
    return cfg, manifest, summary, result, root


def test_dataset_model_and_search_of_the_dsrv(dsrv_run, monkeypatch):
    cfg, manifest, summary, result, root = dsrv_run
    monkeypatch.setenv("ARTIFACTS_DIR", str(root))
    assert manifest["valve"] == "dsrv" and manifest["complete"]
    df = load_dataset("dsrv", "train")
    assert len(df) == 48 and (df["valve"] == "dsrv").all()
    assert {"x_pp_mm", "routh_hurwitz", "accumulation_pct"} <= set(df.columns)
    assert manifest["schema"]["reservoir_volume_cm3"] == "cm3"

    sur, man = load_champion("dsrv")
    assert man["valve"] == "dsrv" and sur.features.valve == "dsrv"
    designs = [DSRV.design(flow_lpm=q) for q in (5.0, 20.0, 40.0)]
    pred = sur.predict(designs, warn=False)
    exact = linearize(DSRV.params(designs))[2]
    np.testing.assert_allclose(pred["stability_margin_mean"], exact, rtol=1e-12)
    assert (pred["stability_margin_std"] == 0).all()
    assert pred.attrs["units"]["x_pp_mm_mean"] == "mm"
    with pytest.raises(ValveTypeError, match="'dsrv'.*'poppet'"):
        sur.predict([Design()])

    rec = read_design(result["folder"] / "recommended.toml")
    assert rec.valve == "dsrv" and rec == result["recommended"]
    v = result["verification"]
    assert v["verdict"] in ("PASS", "FAIL")
    spec = result["spec"]
    assert abs(v["cracking_pressure_mpa"] / spec["set_pressure_mpa"] - 1) \
        <= spec["set_pressure_pct"] / 100 + 1e-9  # the search's constraint holds
    # the stable range the verification reports agrees with the physics' own margins
    pts = v["table"]
    worst = v["summary"].sort_values("stable_from_lpm").iloc[-1]
    at = pts[(pts["reservoir_volume_cm3"] == worst["reservoir_volume_cm3"])
             & (pts["fluid_temp_c"] == worst["fluid_temp_c"])]
    inside = at["flow_lpm"] > worst["stable_from_lpm"] * 1.0001
    assert (at.loc[inside, "stability_margin"] > 0).all()
    assert (result["folder"] / "report.md").read_text().count("| reservoir_volume_cm3") == 2


def test_a_dsrv_part_is_checked_against_the_dsrv_schema(dsrv_run, monkeypatch):
    _, _, _, _, root = dsrv_run
    monkeypatch.setenv("ARTIFACTS_DIR", str(root))
    store = DatasetStore("dsrv")
    path = sorted(store.parts.glob("train-*.parquet"))[0]
    good = path.read_bytes()
    df = pq.read_table(path).to_pandas()
    try:
        bad = df.copy()
        bad.loc[3, "reservoir_volume_cm3"] = 5000.0  # outside the recorded space
        path.write_bytes(table_bytes(bad))
        with pytest.raises(DatasetError, match="sha256|reservoir_volume_cm3"):
            load_dataset("dsrv", "train")
        from data_gen.verify import column_problem, row_problems

        space = store.space(store.read_manifest())
        why = row_problems(bad, space)  # the dsrv's recorded space and validation
        assert why[3].startswith("reservoir_volume_cm3=5000.0 is outside the dataset's "
                                 "[space] range") and (why[np.arange(len(why)) != 3] == "").all()
        foreign = df.assign(orifice_diameter_mm=2.0)  # a poppet column in a dsrv part
        assert "unknown column" in column_problem(foreign, space.schema)
    finally:
        path.write_bytes(good)
    assert len(load_dataset("dsrv", "train")) == 48


def test_a_poppet_model_refuses_dsrv_designs(tmp_path):
    from rom.surrogate.features import FeatureSpec

    spec = FeatureSpec.from_space("params", {"flow_lpm": {"lo": 2.0, "hi": 12.0}})
    with pytest.raises(ValveTypeError, match="'poppet'.*'dsrv'"):
        spec.query_columns(pd.DataFrame({"flow_lpm": [5.0], "valve": ["dsrv"]}))
    with pytest.raises(ValueError, match="a dsrv model takes one of"):
        FeatureSpec.from_space("released", {"flow_lpm": {"lo": 2.0, "hi": 60.0}}, "dsrv")


def test_map_check_and_tolerance_of_a_dsrv_design(tmp_path):
    from poppet.cli import main
    from studies.analyses.other_valve import design_for, map_other, tolerance_other

    nominal = design_for("nominal", "dsrv")
    assert nominal == DSRV.design()
    assert design_for("valve=dsrv,damping_n_s_per_m=120", None).damping_n_s_per_m == 120
    # the eigenvalue margin's boundary is the closed form's, point by point
    r = map_other(nominal, "damping_n_s_per_m", "flow_lpm", "rom", 15, name="m")
    assert 0.1 < r["stable_share"] < 0.9 and r["agreement"] == 1.0
    assert (r["folder"] / "map.png").stat().st_size > 10_000
    # damped harder, the default valve holds its spec; as it is, it chatters at low flow
    damped = nominal.replace(damping_n_s_per_m=120.0)
    t = tolerance_other(damped, n=8, name="t", flows=(5.0, 20.0), temps=(40.0,))
    assert t["yield"]["pass"] == 1.0 and len(t["samples"]) == 8
    t0 = tolerance_other(nominal, n=4, name="t0", flows=(5.0,), temps=(40.0,))
    assert t0["yield"]["stable"] == 0.0 and t0["yield"]["set pressure"] == 1.0
    assert main(["check", "nominal", "--valve", "dsrv", "--flow", "5", "60",
                 "--temp", "40"]) == 1
    assert main(["check", "valve=dsrv,damping_n_s_per_m=120", "--flow", "5", "60",
                 "--temp", "40"]) == 0
    assert main(["check", "nominal", "--valve", "gate"]) == 2


SUBCRITICAL = dict(seat_diameter_mm=3.43201, poppet_mass_g=10.4328, damping_n_s_per_m=7.13931,
                   spring_rate_n_per_mm=9.69469, spring_preload_mm=2.27592,
                   max_stroke_mm=1.34967, reservoir_volume_cm3=17.7638)


def test_ramps_lag_less_as_they_slow_and_chatter_on_the_seat():
    """A design whose Hopf point (40.14 L/min) is subcritical, with its fold of cycles at
    40.57 (rom.dynamics; the report's continuation): the up leg stays on the large cycle past
    the Hopf point and quenches nearer the fold as the ramp slows; the down leg starts to
    swing below the Hopf point, nearer it as the ramp slows; the large cycle hits the seat."""
    from rom.valves.dsrv.ramp import transitions

    d = DSRV.design(**SUBCRITICAL)
    (hopf,) = DSRV.hopf_flows_lpm(d, 10.0, 60.0)
    got = {}
    for rate in (2.0, 1.0):
        tr = transitions(DSRV.ramp_windows(d, 36.0, 44.0, rate))
        (q,) = [c["flow_lpm"] for c in tr["up"] if c["kind"] == "quench"]
        (o,) = [c["flow_lpm"] for c in tr["down"] if c["kind"] == "onset"]
        got[rate] = (q, o)
        assert o < hopf["flow_lpm"] < 40.57 < q
        lo, hi = tr["chatter_up_lpm"]
        assert lo < hopf["flow_lpm"] < hi and tr["impacts_up"] > 100
    assert got[1.0][0] < got[2.0][0] and got[1.0][1] > got[2.0][1]


def test_a_dsrv_design_file_with_overrides(tmp_path):
    from studies.common import parse_design_arg

    path = DSRV.design(damping_n_s_per_m=99.0).to_toml(tmp_path / "relief.toml")
    d = parse_design_arg(f"{path},reservoir_volume_cm3=10")
    assert d.valve == "dsrv" and d.reservoir_volume_cm3 == 10 and d.damping_n_s_per_m == 99
    with pytest.raises(Exception, match="orifice_diameter_mm"):
        parse_design_arg(f"{path},orifice_diameter_mm=2")


def test_calibrating_a_dsrv_recovers_its_damping_and_discharge(tmp_path, monkeypatch):
    """Rig data of a known dsrv (simulated: the time-mean p_in, the regime and the tone at
    eight flows across its Hopf flow) calibrate with the dsrv's own priors back to it."""
    from rom.evaluation import evaluate
    from studies.calibration import calibrate
    from studies.measurements import MeasurementError, read_measurements

    monkeypatch.setenv("ARTIFACTS_DIR", str(tmp_path / "art"))
    truth = valve_type("dsrv").design(damping_n_s_per_m=60.0, discharge_coeff=0.72)
    flows = [4, 6, 8, 10, 14, 20, 30, 40]
    out = evaluate(pd.DataFrame([{**truth.to_dict(), "flow_lpm": q, "valve": "dsrv"}
                                 for q in flows]))
    se = out.self_excited.astype(bool).to_numpy()
    assert 0 < se.sum() < len(flows)  # the Hopf flow lies inside the measured range
    rng = np.random.default_rng(1)
    path = tmp_path / "dsrv-rig.csv"
    pd.DataFrame({"flow_lpm": flows,
                  "p_in_mpa": out.p_in_mean_mpa + rng.normal(0, 0.01, len(flows)),
                  "self_excited": se.astype(int),
                  "tone_freq_hz": np.where(se, out.tone_freq_hz, np.nan)}).to_csv(path,
                                                                                  index=False)
    res = calibrate(path, valve="dsrv", walkers=8, max_steps=400, rounds=1, check_runs=20,
                    write=False)
    assert set(res.names) == {"discharge_coeff", "damping_n_s_per_m"}  # the dsrv's priors
    for name, true in (("discharge_coeff", 0.72), ("damping_n_s_per_m", 60.0)):
        lo, hi = res.interval(name, 0.98)
        assert lo < true < hi and hi - lo < 0.1 * true, (name, lo, hi)
    assert res.design.valve == "dsrv"
    # the regime surrogate knows the stable regime though no output is fitted there (a dsrv
    # measures no levels): it misclassified every stable run before
    assert res.physics_check["regime_misclassified"] < 0.1
    bad = tmp_path / "bad.csv"
    bad.write_text("flow_lpm,orifice_count,p_in_mpa\n10,4,8.1\n")
    with pytest.raises(MeasurementError, match="unknown column 'orifice_count'.*dsrv"):
        read_measurements(bad, valve_type("dsrv").design())


def test_the_explorer_shows_a_dsrv_with_its_model_map_and_check(dsrv_run, monkeypatch, wb):
    """`poppet explore --valve dsrv`'s view-model and page: the dsrv's model, its fields,
    a map whose margin = 0 line is the Hopf flow, its own check; a poppet model refused."""
    from studies.explorer.app import ExplorerPage
    from studies.explorer.explorer import Explorer
    from studies.explorer.params import ExplorerError

    poppet_wb = wb
    _, _, _, _, root = dsrv_run
    monkeypatch.setenv("ARTIFACTS_DIR", str(root))
    ex = Explorer("dsrv", valve="dsrv")
    assert ex.wb is not None and not ex.model_error
    assert "poppet_mass_g" in ex.axis_choices and "orifice_count" not in ex.axis_choices
    rows = ex.predictions().rows
    assert rows.loc["margin", "value"] == pytest.approx(rows.loc["margin_rom", "value"])
    assert "latest search: small" in ex.starting_points()
    ex.set_axes("flow_lpm", "damping_n_s_per_m")
    m = ex.margin_map()
    step = m.xs[1] - m.xs[0]
    for xb, y in m.boundary.head(5).itertuples(index=False):  # the zero line: a Hopf flow
        hopf = [h["flow_lpm"] for h in DSRV.hopf_flows_lpm(ex.design.replace(
            damping_n_s_per_m=float(y)))]
        assert min(abs(h - xb) for h in hopf) < step, (xb, y, hopf)
    ex.set_value("damping_n_s_per_m", 150.0)
    v = ex.verify()
    assert v.verdict in ("PASS", "FAIL") and v.points == 10
    assert v.point.iloc[0]["predicted"].split()[0] == v.point.iloc[0]["simulated"]
    pq = ex.pq()
    assert set(pq["fluid_temp_c"]) == {20.0, 60.0}
    for _, curve in pq.groupby("fluid_temp_c"):  # a relief valve's pressure rises with flow
        assert curve.sort_values("flow_lpm")["p_in_mpa"].is_monotonic_increasing
    with pytest.raises(ExplorerError, match="unknown design parameter 'orifice_count'"):
        ex.set_value("orifice_count", 3)
    with pytest.raises(ExplorerError, match="not a dsrv design"):
        ex.set_design(Design())
    refused = Explorer(poppet_wb, valve="dsrv")
    assert refused.wb is None and "trained on the poppet" in refused.model_error
    page = ExplorerPage(ex)  # not served: callbacks run in place
    assert "Dsrv design explorer" in str(page.layout.objects[0].objects[0].object)
    page._on_param("seat_diameter_mm", -1)
    assert page.alert.visible and "seat_diameter_mm" in page.alert.object
