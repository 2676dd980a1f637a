"""Issue #24, the registry and the small silent ones: leaked temporary files of the champion
pointer and the nightly state are removed by the next lock holder, a symlinked version folder
is refused, an absurd stored architecture is refused before allocating, simulate takes one
design, complex numbers are not numeric options."""
import hashlib
import json
import shutil
import time
from decimal import Decimal
from fractions import Fraction

import numpy as np
import pytest

import rom
from rom import Design, InvalidDesignError
from rom.errors import InvalidOptionError, RegistryError, number_option
from rom.surrogate.registry import list_versions, load_version, model_dir, read_champion


@pytest.fixture
def art(trained, tmp_path, monkeypatch):
    root, summary = trained
    shutil.copytree(root, tmp_path / "art")
    monkeypatch.setenv("ARTIFACTS_DIR", str(tmp_path / "art"))
    return tmp_path / "art", summary["version"]


def _rehash(folder, name):
    man = json.loads((folder / "manifest.json").read_text())
    man["files"][name] = hashlib.sha256((folder / name).read_bytes()).hexdigest()
    (folder / "manifest.json").write_text(json.dumps(man))


def test_leaked_champion_and_nightly_state_temps_are_removed_by_the_next_lock(art):
    from training.nightly import nightly_dir, round_lock
    from training.registry import promote

    root, vid = art
    base = model_dir("default")
    leaked = [base / ".champion.json.abc123.tmp", nightly_dir("default") / "round-3" /
              ".state.json.x1y2.tmp", nightly_dir("default") / ".history.jsonl.q.tmp"]
    for p in leaked:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text("{half a pointer")
    keep = nightly_dir("default") / "round-3" / "state.json"
    keep.write_text('{"step": "done"}')
    with round_lock("default"):
        assert not leaked[1].exists() and not leaked[2].exists() and keep.exists()
    assert leaked[0].exists()  # not the nightly lock's folder
    promote("default", vid, "again")
    assert not leaked[0].exists() and read_champion()["version"] == vid


def test_a_symlinked_version_folder_is_refused(art, tmp_path):
    root, vid = art
    versions = model_dir("default") / "versions"
    outside = tmp_path / "elsewhere"
    shutil.move(versions / vid, outside)
    (versions / vid).symlink_to(outside, target_is_directory=True)
    with pytest.raises(RegistryError, match="is a symbolic link .*not a version folder"):
        read_champion()
    with pytest.raises(RegistryError, match="is a symbolic link"):
        load_version("default", vid)
    with pytest.raises(RegistryError, match="is a symbolic link"):
        rom.Workbench.load(device="cpu")
    assert vid not in list_versions()


@pytest.mark.parametrize("change, match", [
    ({"hidden": [200000, 200000]}, r"hidden\[0\]=200000 must be a whole number in \[1, 4096\]"),
    ({"n_members": 10**9}, r"n_members=1000000000 must be a whole number in \[1, 64\]"),
    ({"hidden": [64, 64]}, r"describes layers.0.weight of shape .* but weights.pt holds"),
    ({"n_features_in": "many"}, r"n_features_in='many' must be a whole number"),
])
def test_an_absurd_stored_architecture_is_refused_before_allocating(art, change, match):
    root, vid = art
    folder = model_dir("default") / "versions" / vid
    meta = json.loads((folder / "model.json").read_text())
    meta["hyperparameters"].update(change)
    (folder / "model.json").write_text(json.dumps(meta))
    _rehash(folder, "model.json")
    t0 = time.perf_counter()
    with pytest.raises(RegistryError, match=match):
        rom.Workbench.load(device="cpu")
    assert time.perf_counter() - t0 < 5


def test_a_gp_with_too_many_points_is_refused_from_its_header(tmp_path, rng):
    from rom.surrogate.gp import GPSurrogate

    d = 3
    np.savez(tmp_path / "gp.npz", x_mean=np.zeros(d), x_scale=np.ones(d),
             x_train=np.zeros((20_001, d)), y_train=np.zeros((20_001, 2)),
             theta=np.zeros((2, d + 2)), has_labels=np.array(False))
    with pytest.raises(RegistryError, match=r"training points \(x_train rows\)=20001 must be a "
                                            r"whole number in \[1, 20000\]"):
        GPSurrogate.load(tmp_path, {})
    np.savez(tmp_path / "gp.npz", x_mean=np.zeros(d + 1), x_scale=np.ones(d),
             x_train=np.zeros((5, d)), y_train=np.zeros((5, 2)), theta=np.zeros((2, d + 2)))
    with pytest.raises(RegistryError, match="inconsistent GP arrays"):
        GPSurrogate.load(tmp_path, {})


def test_simulate_takes_one_design_only():
    d1, d2 = Design(), Design(orifice_diameter_mm=2.5)
    for many in ([d1, d2], [d1], (d1,), "orifice_diameter_mm=2.5", None):
        with pytest.raises(InvalidDesignError, match="simulate takes one design"):
            rom.simulate(many, t_end_s=0.002)
    tr = rom.simulate({"orifice_diameter_mm": 2.5}, t_end_s=0.002)
    assert tr.status == "ok" and tr.states.shape[1] == 5


@pytest.mark.parametrize("value", [np.complex64(0.05), np.complex128(0.05), 0.05 + 0j,
                                   np.array(0.05 + 1j), np.array([0.05]), np.array(0.05),
                                   np.bool_(True), "0.05", [0.05], 10**400,
                                   Fraction(1, 20), Decimal("0.05")])
def test_number_option_refuses_complex_bool_text_arrays(value):
    with pytest.raises(InvalidOptionError, match="t_end_s=.* must be a finite number"):
        number_option("t_end_s", value, 0.002, 10, unit="s")
    with pytest.raises(InvalidOptionError):
        rom.evaluate(Design(), t_end_s=value)


@pytest.mark.parametrize("value", [np.float32(0.05), np.int64(1), np.float64(0.05), 0.05, 1])
def test_number_option_takes_real_numbers_of_any_kind(value):
    assert number_option("t_end_s", value, 0.002, 10) == pytest.approx(float(value))
