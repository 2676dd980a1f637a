import numpy as np
import pytest

from data_gen import generate
from rom.config import load_config


def pytest_addoption(parser):
    parser.addoption("--full", action="store_true", default=False,
                     help="run the slow physics checks in their full form")


@pytest.fixture
def full(request) -> bool:
    """True under `make test-full`: slow checks use their full-size form."""
    return request.config.getoption("--full")


@pytest.fixture(autouse=True)
def _artifacts_tmp(tmp_path, monkeypatch):
    """Tests never write into the real artifacts/ folder."""
    monkeypatch.setenv("ARTIFACTS_DIR", str(tmp_path / "artifacts"))


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


TINY = ["simulation.t_end_s=0.02", "simulation.free_run_s=0.02", "dataset.in_process=true",
        "dataset.n=60", "dataset.chunk_size=60", "dataset.holdout_fraction=0.34",
        "training.targets=['stability_margin', 'freq_hz', 'oaspl_proxy_db']",
        "training.compare=['ensemble:hybrid', 'gp:params']", "training.learning_curve=[30, 60]",
        "training.epochs=60", "training.hidden=[32, 32]", "training.gp_max_points=40",
        "training.gp_max_iter=10", "training.patience=15", "training.device='cpu'"]


@pytest.fixture(scope="session")
def trained(tmp_path_factory):
    """A tiny dataset and a registered, promoted model in a session-wide ARTIFACTS_DIR."""
    import os

    from training.train import train

    root = tmp_path_factory.mktemp("artifacts")
    old = os.environ.get("ARTIFACTS_DIR")
    os.environ["ARTIFACTS_DIR"] = str(root)
    try:
        cfg = load_config(None, TINY)
        generate(cfg, progress=False)
        summary = train(cfg, progress=False)
    finally:
        if old is None:
            os.environ.pop("ARTIFACTS_DIR")
        else:
            os.environ["ARTIFACTS_DIR"] = old
    return root, summary


@pytest.fixture
def wb(trained, tmp_path, monkeypatch):
    """The trained model, loaded from a private copy of its artifacts (searches and analyses
    write into that copy, under tmp_path / "art")."""
    import shutil

    from rom import Workbench

    root, _ = trained
    shutil.copytree(root, tmp_path / "art")
    monkeypatch.setenv("ARTIFACTS_DIR", str(tmp_path / "art"))
    return Workbench.load(device="cpu")
