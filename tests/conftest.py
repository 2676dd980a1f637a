import numpy as np
import pytest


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
