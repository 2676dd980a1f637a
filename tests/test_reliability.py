"""Issue "reliability and security": every defect found by trying the workbench as a new user
and as an attacker, as a test (names, locks, no unpickling, strict inputs, clear errors)."""
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rom
from data_gen import generate
from data_gen.store import DatasetStore
from rom import Design, InvalidDesignError, evaluate
from rom.artifacts import safe_name, writer_lock
from rom.config import load_config
from rom.errors import (
    ConfigError,
    InvalidNameError,
    InvalidOptionError,
    LockedError,
    WorkbenchError,
)
from rom.surrogate.model import RegistryError
from rom.surrogate.registry import load_champion, model_dir

ROOT = Path(__file__).resolve().parent.parent
QUICK = ["simulation.t_end_s=0.01", "simulation.free_run_s=0.02", "dataset.in_process=true",
         "dataset.n=4", "dataset.chunk_size=2"]


def _data_gen(args, env):
    return subprocess.run([sys.executable, "-m", "data_gen", *args,
                           *sum((["--set", s] for s in QUICK), [])],
                          env=env, cwd=ROOT, capture_output=True, text=True, timeout=300)


# ---- names and --overwrite ------------------------------------------------------------------
@pytest.mark.parametrize("name", ["..", "../x", "/tmp/elsewhere", "a/b", ".hidden", "", "a..b",
                                  "x" * 200, "team\\alice", None, 3])
def test_unsafe_names_are_refused(name):
    with pytest.raises(InvalidNameError, match="not a valid name"):
        safe_name(name, "dataset name")
    with pytest.raises(ValueError):
        DatasetStore(name)
    with pytest.raises(ValueError):
        model_dir(name)


def test_overwrite_with_dotdot_or_a_path_deletes_nothing(tmp_path):
    art = tmp_path / "art"
    (art / "models" / "keep").mkdir(parents=True)
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "precious.txt").write_text("x")
    env = {**os.environ, "ARTIFACTS_DIR": str(art)}
    for name in ("..", str(victim), "../victim"):
        r = _data_gen(["--name", name, "--overwrite"], env)
        assert r.returncode == 2 and "not a valid name" in r.stderr, r.stderr
    assert (art / "models" / "keep").is_dir() and (victim / "precious.txt").exists()


def test_overwrite_deletes_only_a_folder_that_is_that_dataset(tmp_path):
    cfg = load_config(None, QUICK + ['dataset.name="plain"'])
    folder = tmp_path / "artifacts" / "datasets" / "plain"
    folder.mkdir(parents=True)
    (folder / "notes.txt").write_text("not a dataset")
    with pytest.raises(WorkbenchError, match="has no manifest.json, so it is not a dataset"):
        generate(cfg, overwrite=True, progress=False)
    assert (folder / "notes.txt").exists()
    shutil.rmtree(folder)
    generate(cfg, progress=False)
    m = generate(cfg, overwrite=True, progress=False)  # a real dataset of that name: replaced
    assert m["complete"] and m["last_run"]["designs_computed"] == 5


def test_study_name_with_a_slash_is_refused_before_anything_is_written(tmp_path):
    from studies.search.study import journal_path, study_lock

    with pytest.raises(InvalidNameError, match="study name 'team/alice'"):
        journal_path("team/alice")
    with pytest.raises(InvalidNameError):
        study_lock("../x")
    assert not (tmp_path / "artifacts" / "studies").exists()


# ---- locks ----------------------------------------------------------------------------------
def test_a_second_writer_of_a_dataset_is_refused_naming_the_holder():
    cfg = load_config(None, QUICK + ['dataset.name="shared"'])
    with DatasetStore("shared").writing():
        with pytest.raises(LockedError, match=rf"dataset 'shared' .*pid {os.getpid()}"):
            generate(cfg, progress=False)
    assert generate(cfg, progress=False)["complete"]  # free again


def test_concurrent_runs_with_different_seeds_one_is_refused(tmp_path):
    """Two `make dataset` on one name: the second gets exit 3 (locked) while the first runs;
    afterwards the fingerprint check refuses the other seed: nothing is mixed or lost."""
    env = {**os.environ, "ARTIFACTS_DIR": str(tmp_path / "art")}
    lock = tmp_path / "art" / "datasets" / ".race.lock"
    with writer_lock(lock, "dataset 'race'"):  # stands in for the first run, still running
        r = _data_gen(["--name", "race", "--seed", "2"], env)
    assert r.returncode == 3 and "being written by another process" in r.stderr
    assert _data_gen(["--name", "race", "--seed", "1"], env).returncode == 0
    r = _data_gen(["--name", "race", "--seed", "2"], env)
    assert r.returncode == 2 and "different config or seed" in r.stderr


def test_lock_is_released_when_its_holder_dies(tmp_path):
    lock = tmp_path / "x.lock"
    code = ("import os, sys; from rom.artifacts import writer_lock\n"
            f"with writer_lock({str(lock)!r}, 'x'):\n    os._exit(0)\n")
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True)
    with writer_lock(lock, "x"):
        pass


# ---- artifacts that could run code or point elsewhere ----------------------------------------
def _champion(tmp_path, content):
    folder = tmp_path / "artifacts" / "models" / "default"
    (folder / "versions").mkdir(parents=True, exist_ok=True)
    (folder / "champion.json").write_text(content)


@pytest.mark.parametrize("content, match", [
    ('{"version": "../../../../elsewhere"}', "not a valid name"),
    ('{"version": "20260101T000000-abcdef"}', "has no folder"),
    ("3", "holds a JSON int"),
    ("null", "holds a JSON NoneType"),
    ('{"version": null}', "must be a version id string"),
    ("[1, 2]", "holds a JSON list"),
    ("{not json", "not valid JSON"),
])
def test_a_bad_champion_pointer_is_a_registry_error_naming_the_file(tmp_path, content, match):
    _champion(tmp_path, content)
    with pytest.raises(RegistryError, match=match) as e:
        load_champion()
    assert "champion.json" in str(e.value)


def test_a_random_weights_file_is_refused_not_unpickled(trained, tmp_path, monkeypatch):
    root, _ = trained
    shutil.copytree(root, tmp_path / "art")
    monkeypatch.setenv("ARTIFACTS_DIR", str(tmp_path / "art"))
    pointer = json.loads((tmp_path / "art/models/default/champion.json").read_text())
    folder = tmp_path / "art/models/default/versions" / pointer["version"]
    weights = folder / "weights.pt"
    marker = tmp_path / "pwned"
    import pickle

    class Evil:
        def __reduce__(self):
            return (os.system, (f"touch {marker}",))

    weights.write_bytes(pickle.dumps(Evil()))
    man = json.loads((folder / "manifest.json").read_text())
    import hashlib

    man["files"]["weights.pt"] = hashlib.sha256(weights.read_bytes()).hexdigest()
    (folder / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(RegistryError, match="weights.pt cannot be loaded"):
        rom.Workbench.load(device="cpu")
    assert not marker.exists()


@pytest.mark.slow
def test_killed_register_leaves_a_tmp_folder_that_the_next_register_removes(trained, tmp_path):
    """kill -9 inside register() (the version folder written, not yet renamed), placed by a
    hook; the next `train` removes the stale versions/.tmp-* and registers normally."""
    from conftest import TINY

    root, _ = trained
    art = tmp_path / "art"
    shutil.copytree(root, art)
    env = {**os.environ, "ARTIFACTS_DIR": str(art)}
    sets = [*TINY, "training.compare=['ensemble:params']", "training.inputs='params'",
            "training.learning_curve=[30]"]
    args = ["-m", "training", "train", *sum((["--set", s] for s in sets), [])]
    hook = [sys.executable, str(Path(__file__).parent / "kill_inside_write.py"), "1",
            "training.registry"]
    r = subprocess.run([*hook, *args], env=env, cwd=ROOT, capture_output=True, timeout=600)
    assert r.returncode == -9, r.stderr[-2000:]
    versions = art / "models" / "default" / "versions"
    assert len(list(versions.glob(".tmp-*"))) == 1
    before = {p.name for p in versions.iterdir() if not p.name.startswith(".")}
    r = subprocess.run([sys.executable, *args], env=env, cwd=ROOT, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert not list(versions.glob(".tmp-*"))
    after = {p.name for p in versions.iterdir() if not p.name.startswith(".")}
    assert len(after - before) == 1


def test_a_trial_left_running_by_a_killed_search_is_failed_on_resume(trained, tmp_path,
                                                                     monkeypatch):
    import optuna

    from studies.search.config import SearchConfig
    from studies.search.runner import SearchInfeasible, make_problem, optimize, study_key
    from studies.search.study import open_study
    from studies.spec import SpecConfig

    root, _ = trained
    shutil.copytree(root, tmp_path / "art")
    monkeypatch.setenv("ARTIFACTS_DIR", str(tmp_path / "art"))
    wb = rom.Workbench.load(device="cpu")
    env = {"flow_lpm": [7.0], "fluid_temp_c": [40.0], "ripple_freq_hz": [600.0]}
    sc = SearchConfig(n_trials=4, flow_lpm=(7.0,), fluid_temp_c=(40.0,),
                      ripple_freq_hz=(600.0,), prescreen=0, top_k=2, robustness_samples=0)
    key = study_key(make_problem(wb, sc, SpecConfig()))
    study = open_study("crashy", sc, key)
    study.ask()  # a search killed mid-trial leaves exactly this: a RUNNING trial
    assert [t.state for t in study.trials] == [optuna.trial.TrialState.RUNNING]
    try:
        optimize(wb, envelope=env, n_trials=4, study="crashy", sc=sc, t_end_s=0.02,
                 free_run_s=0.02)
    except SearchInfeasible:
        pass  # what the tiny model finds does not matter here
    states = [t.state for t in open_study("crashy", sc, key).trials]
    assert states[0] == optuna.trial.TrialState.FAIL
    assert optuna.trial.TrialState.RUNNING not in states
    assert states.count(optuna.trial.TrialState.COMPLETE) == 4


def test_bad_storage_url_garbage_journal_and_bad_envelope_are_clear(trained, tmp_path,
                                                                     monkeypatch):
    from studies.search.config import SearchConfig
    from studies.search.runner import optimize
    from studies.search.study import SearchError, journal_path, open_study

    root, _ = trained
    shutil.copytree(root, tmp_path / "art")
    monkeypatch.setenv("ARTIFACTS_DIR", str(tmp_path / "art"))
    sc = SearchConfig(n_trials=2)
    with pytest.raises(SearchError, match="storage URL nosuchdb://x"):
        open_study("s", sc, "k", storage="nosuchdb://x")
    journal_path("broken").parent.mkdir(parents=True, exist_ok=True)
    journal_path("broken").write_text("{not json at all\n")
    with pytest.raises(SearchError, match="study journal .*broken.log"):
        open_study("broken", sc, "k")
    wb = rom.Workbench.load(device="cpu")
    with pytest.raises(SearchError, match="'flow' \\(did you mean 'flow_lpm'\\?\\)"):
        optimize(wb, envelope={"flow": [7.0]}, n_trials=2)
    with pytest.raises(SearchError, match="unknown search setting"):
        optimize(wb, n_trials=2, constraints={"m_minimum": 0.1})
    with pytest.raises(InvalidNameError):
        optimize(wb, n_trials=2, study="team/alice")


# ---- strict design inputs -------------------------------------------------------------------
@pytest.mark.parametrize("column, hint", [("orifice_diam_mm", "orifice_diameter_mm"),
                                          ("ORIFICE_DIAMETER_MM", "orifice_diameter_mm"),
                                          ("flow", "flow_lpm")])
def test_a_misspelt_frame_column_is_refused_with_a_suggestion(column, hint):
    with pytest.raises(InvalidDesignError, match=f"'{column}' \\(did you mean '{hint}'\\?\\)"):
        evaluate(pd.DataFrame({column: [2.5]}), simulate=False)


def test_duplicated_frame_columns_are_refused():
    df = pd.DataFrame([[2.0, 2.5]], columns=["orifice_diameter_mm", "orifice_diameter_mm"])
    with pytest.raises(InvalidDesignError, match="duplicated column"):
        evaluate(df, simulate=False)


def test_bool_complex_object_and_list_cells_make_their_row_invalid_not_a_value():
    df = pd.DataFrame({"orifice_diameter_mm": pd.Series([True, np.complex128(2 + 1j), "2.0",
                                                         2.0], dtype=object),
                       "fluid": ["skydrol_ld4", "skydrol_ld4", "skydrol_ld4", ["skydrol_ld4"]]})
    out = evaluate(df, simulate=False)
    assert list(out["status"]) == ["invalid_design"] * 4
    assert "orifice_diameter_mm=True is not a real number (bool)" in out["message"][0]
    assert "complex" in out["message"][1] and "str" in out["message"][2]
    assert "fluid=['skydrol_ld4'] must be a string" in out["message"][3]
    assert out[["x_eq_mm", "stability_margin"]].isna().all().all()
    ok = evaluate(pd.DataFrame({"orifice_diameter_mm": [2.0], "fluid": ["skydrol_ld4"]}),
                  simulate=False)
    assert ok["status"][0] == "ok"


def test_a_string_column_with_a_missing_cell_makes_that_row_invalid():
    """pandas' string dtype (read from CSV or Parquet) takes the all-strings fast path only
    when no cell is missing; a missing fluid is that row's error, the others stay valid."""
    df = pd.DataFrame({"fluid": pd.Series(["skydrol_ld4", None, "mil_prf_5606"],
                                          dtype="string")})
    out = evaluate(df, simulate=False)
    assert list(out["status"]) == ["ok", "invalid_design", "ok"]
    assert re.search(r"fluid=(nan|<NA>|None) must be a string", out["message"][1])
    full = evaluate(df.iloc[[0, 2]], simulate=False)
    assert list(full["fluid"]) == ["skydrol_ld4", "mil_prf_5606"]
    assert (full["status"] == "ok").all()


def test_bool_column_and_design_keyword_errors():
    out = evaluate(pd.DataFrame({"orifice_diameter_mm": [True, False]}), simulate=False)
    assert (out["status"] == "invalid_design").all()
    with pytest.raises(InvalidDesignError, match="not a real number"):
        Design(orifice_diameter_mm=np.complex128(2.0))
    with pytest.raises(InvalidDesignError, match="too large for a float"):
        Design(spool_mass_g=10**400)
    with pytest.raises(TypeError, match="did you mean 'orifice_diameter_mm'"):
        Design(orifice_diamter_mm=2.0)
    with pytest.raises(InvalidDesignError, match="did you mean 'orifice_diameter_mm'"):
        Design().replace(orifice_diamter_mm=2.0)
    with pytest.raises(InvalidDesignError, match="fluid=\\['skydrol_ld4'\\] must be a string"):
        evaluate({"fluid": ["skydrol_ld4"]}, simulate=False)


def test_physically_meaningless_values_have_ranges_with_a_reason():
    with pytest.raises(InvalidDesignError, match="bulk_modulus_mpa=1e-300 .*mostly gas"):
        Design(bulk_modulus_mpa=1e-300)
    out = evaluate(pd.DataFrame({"spool_mass_g": [1e-9]}), simulate=False)
    assert out["status"][0] == "invalid_design" and "faster than any solver" in out["message"][0]


@pytest.mark.parametrize("options, match", [
    ({"chunk_size": -1}, "chunk_size=-1 is outside"), ({"chunk_size": 0}, "chunk_size=0"),
    ({"chunk_size": 2.5}, "chunk_size=2.5 must be a whole number"),
    ({"t_end_s": 0}, "t_end_s=0 is outside"), ({"t_end_s": float("nan")}, "t_end_s=nan"),
    ({"fs_hz": 0}, "fs_hz=0 is outside"), ({"free_run_s": 0}, "free_run_s=0 is outside"),
    ({"free_run_s": True}, "free_run_s=True must be"),
    ({"background_db": "40"}, "background_db='40' must be"),
    ({"method": "rk4"}, "method='rk4' is not one of"),
])
def test_numeric_options_of_evaluate_are_checked_and_named(options, match):
    with pytest.raises(InvalidOptionError, match=match):
        evaluate(Design(), **options)


def test_simulate_options_are_checked():
    with pytest.raises(InvalidOptionError, match="t_end_s=0"):
        rom.simulate(Design(), t_end_s=0)
    with pytest.raises(InvalidOptionError, match="fs_hz=0"):
        rom.simulate(Design(), t_end_s=0.01, fs_hz=0)


def test_output_frame_keeps_the_input_index():
    df = pd.DataFrame({"orifice_diameter_mm": [1.8, 2.5, 2.0]}, index=[10, 7, 3])
    out = evaluate(df, simulate=False)
    assert list(out.index) == [10, 7, 3]
    df["margin"] = out["stability_margin"]  # assigning back aligns by index
    assert df.loc[7, "margin"] == out.loc[7, "stability_margin"] < df.loc[10, "margin"]


def test_dataset_frames_with_output_columns_are_accepted():
    out = evaluate(Design(), simulate=False)
    again = evaluate(out.assign(sample_id="s-1"), simulate=False)
    assert again["stability_margin"][0] == out["stability_margin"][0]


# ---- config values ----------------------------------------------------------------------
@pytest.mark.parametrize("sets, match", [
    (['space.orifice_diameter_mm={ lo = 1.0, hi = 3.0, log = "false" }'],
     'log = \'false\' must be true or false'),
    (["space.orifice_diameter_mm={ lo = true, hi = 3.0 }"], "lo = True must be a number"),
    (["space.orifice_diameter_mm.lo=abc"], "lo = 'abc' must be a number"),
    (["space.orifice_diameter_mm.hi=0.5"], "lo = 1.* is above hi = 0.5"),
    (["dataset.holdout_fraction=true"],
     r"holdout_fraction = True: Input should be a valid number \(valid: float >= 0 and < 1\)"),
    (["simulation.free_run_s=0.0"],
     r"free_run_s = 0.0: Input should be greater than or equal to 0.02 \(valid: float >= 0.02"),
    (['dataset.name="../x"'], "not a valid name"),
    (["dataset.chunk_sise=3"], "did you mean 'chunk_size'"),
])
def test_config_values_are_type_checked_per_key(sets, match):
    with pytest.raises(ConfigError, match=match):
        load_config(None, sets)


def test_one_end_of_a_default_range_can_be_set_alone():
    space = load_config(None, ["space.orifice_diameter_mm.lo=1.5"]).space
    assert (space.ranges["orifice_diameter_mm"].lo, space.ranges["orifice_diameter_mm"].hi) \
        == (1.5, 3.0)


def test_binary_or_directory_config_is_a_config_error(tmp_path):
    (tmp_path / "bin.toml").write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ConfigError, match="bin.toml is not UTF-8"):
        load_config(tmp_path / "bin.toml")
    with pytest.raises(ConfigError, match="is not a file"):
        load_config(tmp_path)


def test_a_manifest_that_is_a_json_list_names_the_file():
    from data_gen import load_dataset

    store = DatasetStore("listy")
    store.path.mkdir(parents=True)
    store.manifest_path.write_text("[1, 2]")
    with pytest.raises(WorkbenchError, match="manifest.json holds a JSON list"):
        load_dataset("listy")


def test_every_error_class_derives_from_the_base():
    from data_gen.store import DatasetError
    from studies.search.runner import SearchInfeasible
    from studies.search.study import SearchError
    from training.nightly import NightlyLocked

    for cls, builtin in [(InvalidDesignError, ValueError), (ConfigError, ValueError),
                         (DatasetError, RuntimeError), (RegistryError, RuntimeError),
                         (LockedError, RuntimeError), (NightlyLocked, RuntimeError),
                         (SearchError, ValueError), (SearchInfeasible, RuntimeError),
                         (InvalidOptionError, ValueError), (InvalidNameError, ValueError)]:
        assert issubclass(cls, WorkbenchError) and issubclass(cls, builtin)
    assert rom.WorkbenchError is WorkbenchError


# ---- property-based fuzz: a clear error or a result, never anything else -----------------------
_values = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**500, 10**500),
                    st.booleans(), st.text(max_size=5), st.none(), st.complex_numbers(),
                    st.lists(st.floats(), max_size=2))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(field=st.sampled_from(list(rom.design.DESIGN_COLUMNS) + ["orifice_diam", "x"]),
       value=_values)
def test_fuzz_design_keywords(field, value):
    try:
        d = Design(**{field: value})
    except InvalidDesignError:
        return
    assert np.isfinite(getattr(d, field)) if field in rom.design.NUMERIC_FIELDS else True


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(field=st.sampled_from(list(rom.design.DESIGN_COLUMNS)),
       values=st.lists(_values, min_size=1, max_size=3))
def test_fuzz_evaluate_frames_give_rows_with_a_status(field, values):
    df = pd.DataFrame({field: pd.Series(values, dtype=object)})
    out = evaluate(df, simulate=False)
    assert len(out) == len(values) and set(out["status"]) <= {"ok", "invalid_design",
                                                              "no_equilibrium"}
    bad = out["status"] != "ok"
    assert out.loc[bad, "stability_margin"].isna().all()
    assert (out.loc[bad, "message"].str.len() > 0).all()


@settings(max_examples=80, deadline=None)
@given(key=st.sampled_from(["dataset.n", "dataset.seed", "dataset.name", "simulation.t_end_s",
                            "space.flow_lpm", "space.flow_lpm.lo", "dataset.in_process"]),
       text=st.sampled_from(["1", "-1", "0", "1e400", "nan", "true", '"x"', "abc", "[1]",
                             "{ lo = 1.0, hi = 2.0 }", '{ lo = "a", hi = 2 }', "..", "2.5"]))
def test_fuzz_config_overrides_give_a_config_or_a_config_error(key, text):
    try:
        load_config(None, [f"{key}={text}"])
    except ConfigError:
        pass
