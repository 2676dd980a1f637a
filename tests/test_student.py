"""The screening student: the champion's estimator on inputs without nonlinear runs, saved in
the champion's version, gated at training, behind Workbench.predict(fidelity="screen")."""

import numpy as np
import pytest
from conftest import TINY

from rom import Design, WorkbenchError
from rom.artifacts import sha256_of
from rom.config import load_config
from rom.surrogate.model import RegistryError, Surrogate
from training.config import training_config
from training.data import load_training_data
from training.train import (
    STUDENT_GATES,
    attach_student,
    fit_student,
    fit_surrogate,
)

DESIGNS = [Design(), Design(orifice_diameter_mm=2.5), Design(flow_lpm=3.0),
           Design(spring_rate_n_per_mm=6.0, orifice_diameter_mm=1.6)]


@pytest.fixture
def with_student(wb, tmp_path):
    cfg = load_config(None, TINY)
    tc = training_config(cfg)
    data = load_training_data(cfg, tc)
    student = fit_surrogate("ensemble:hybrid", data.train, data.space, tc, False)
    wb.surrogate.student = student
    files = wb.surrogate.save(tmp_path / "v")
    return wb, student, files, tmp_path / "v"


def test_screen_answers_from_the_student_after_a_save_and_load(with_student):
    wb, student, files, folder = with_student
    assert {f for f in files if f.startswith("student/")} >= {"student/model.json",
                                                                "student/features.json"}
    back = Surrogate.load(folder, {f: sha256_of(folder / f) for f in files}, device="cpu")
    assert back.student.features.kind == "hybrid" and back.features.kind == "released"
    wb.surrogate = back
    screen = wb.predict(DESIGNS, fidelity="screen")
    own = student.predict_columns(wb.surrogate.features.query_columns(DESIGNS))
    for c in ("oaspl_proxy_db_mean", "oaspl_proxy_db_std"):  # the learned columns
        np.testing.assert_allclose(screen[c], own[c], rtol=1e-6)
    # the exact ROM columns are the same in both fidelities, the learned ones labelled
    full = wb.predict(DESIGNS)
    np.testing.assert_allclose(screen["stability_margin_rom"], full["stability_margin_rom"])
    assert list(screen.columns) == list(full.columns)
    assert screen.attrs["grade"]["oaspl_proxy_db_mean"].startswith("screening grade")
    for c in ("stability_margin_rom", "stability_margin_mean", "freq_hz_std", "p_stable"):
        assert c not in screen.attrs["grade"]  # exact in both fidelities
    np.testing.assert_array_equal(screen["stability_margin_mean"], full["stability_margin_mean"])
    np.testing.assert_array_equal(screen["p_stable"], full["p_stable"])


def test_a_tampered_student_is_refused(with_student):
    wb, _, files, folder = with_student
    hashes = {f: sha256_of(folder / f) for f in files}
    weights = next(f for f in files if f.startswith("student/") and f.endswith(".pt"))
    (folder / weights).write_bytes(b"not weights")
    with pytest.raises(RegistryError, match="student.*does not match its manifest"):
        Surrogate.load(folder, hashes, device="cpu")


def test_screen_without_a_student_and_bad_fidelity_are_clear_errors(wb):
    wb.surrogate.student = None
    with pytest.raises(WorkbenchError, match="no screening student") as missing:
        wb.predict(Design(), fidelity="screen")
    assert isinstance(missing.value, RuntimeError)  # the model lacks it, as RegistryError
    for bad, text in (({"fidelity": "fast"}, "fidelity='fast' must be 'full' or 'screen'"),
                      ({"fidelity": "screen", "spectrum": True}, "spectrum=True needs")):
        with pytest.raises(ValueError, match=text) as err:  # a bad argument: a ValueError
            wb.predict(Design(), **bad)
        assert isinstance(err.value, WorkbenchError)


def test_the_student_is_attached_only_through_its_gates():
    class Fitted:
        student = None

    good = {"variant": "ensemble:hybrid", **{k: g + 0.001 for k, g in STUDENT_GATES.items()},
            "oaspl_proxy_db R2": 0.97, "oaspl_worst_db RMSE near stable": 7.0}
    bad = {**good, "stable acc": 0.9}
    untrained = {k: v for k, v in good.items() if k != "oaspl_proxy_db R2"}  # not a target
    for row, expect in ((good, True), (bad, False), (untrained, True)):
        champ, hybrid = Fitted(), Fitted()
        got = attach_student(champ, "ensemble:released", {"ensemble:hybrid": (hybrid, {})},
                             [row])
        assert (champ.student is hybrid) == expect and (got is not None) == expect
    # a champion without nonlinear inputs needs no student
    champ = Fitted()
    assert attach_student(champ, "ensemble:hybrid", {"ensemble:hybrid": (Fitted(), {})},
                          [good]) is None and champ.student is None


@pytest.mark.parametrize("name", ["../../evil.pt", "other/weights.pt", "student/../x.pt",
                                  "student/sub/x.pt"])
def test_only_the_student_folder_may_prefix_a_version_file(wb, name):
    import json

    from rom.surrogate.registry import load_version, version_dir

    folder = version_dir(wb.name, wb.version)
    man = json.loads((folder / "manifest.json").read_text())
    man["files"][name] = "0" * 64
    (folder / "manifest.json").write_text(json.dumps(man))
    with pytest.raises((RegistryError, ValueError), match="not a file of the version|not a "
                                                          "valid name"):
        load_version(wb.name, wb.version)


def test_a_challenger_fitted_alone_gets_its_student_through_the_same_gates(wb):
    """The nightly challenger's path: fit the hybrid variant, score it, gate it."""
    cfg = load_config(None, TINY)
    tc = training_config(cfg)
    data = load_training_data(cfg, tc)

    class Fitted:
        student = None

    champ = Fitted()
    got = fit_student(champ, "ensemble:released", data.train, data.holdout, data.space, tc,
                      False)
    assert (got is None) == (champ.student is None)
    if got is not None:
        assert got["variant"] == "ensemble:hybrid"
        assert champ.student.features.kind == "hybrid"
        assert all(got[k] >= g for k, g in STUDENT_GATES.items())
    assert fit_student(Fitted(), "ensemble:hybrid", data.train, data.holdout, data.space, tc,
                       False) is None


def test_the_model_and_the_workbench_give_one_prediction(with_student):
    """The routing, the grades and the units live in the model (rom.surrogate.prediction):
    Surrogate.predict and Workbench.predict are the same frame, for both fidelities."""
    import pandas as pd

    wb = with_student[0]
    for fidelity in ("full", "screen"):
        a = wb.predict(DESIGNS, fidelity=fidelity)
        b = wb.surrogate.predict(DESIGNS, fidelity=fidelity)
        pd.testing.assert_frame_equal(a, b)
        assert a.attrs == b.attrs and (fidelity == "full" or a.attrs["grade"])
    with pytest.raises(RegistryError, match="no spectrum model|no screening"):
        wb.surrogate.student.predict(DESIGNS, fidelity="screen")
