"""The docstrings' examples run: those of every public module that has any (doctest), and
Workbench.predict's against a registered model (the session's tiny one; its champion reads
the exact margin)."""

import doctest
import importlib
from pathlib import Path

import pytest
from test_public_api import _modules

ROOT = Path(__file__).resolve().parents[1]
# these had examples before the walk below; they must keep them
SEEN = ("rom.evaluation", "rom.queries", "rom.simulate", "rom.design", "rom.schema",
           "rom.export.fmu", "rom.valves.dsrv.design", "rom.dynamics.diagram", "rom.valves",
           "studies.analyses.envelope", "studies.analyses.maps", "studies.calibration.priors",
           "studies.calibration.result", "studies.rig.bench")
# their examples load the registered model (Workbench.load()): the session's tiny one
MODEL_MODULES = ("studies.analyses.sensitivity", "studies.analyses.spectrum",
                 "studies.analyses.tolerance", "studies.workbench")


def _source(name: str) -> str:
    path = ROOT / name.replace(".", "/")
    return (path / "__init__.py" if path.is_dir() else path.with_suffix(".py")).read_text()


MODULES = tuple(m for m in dict.fromkeys([*SEEN, *_modules()])
                if ">>>" in _source(m) and m not in MODEL_MODULES)


def test_the_walk_finds_the_examples():
    assert set(SEEN) <= set(MODULES)


@pytest.mark.parametrize("name", MODULES)
def test_module_examples_run(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0, result
    assert result.attempted > 0 or name not in SEEN, result


@pytest.mark.parametrize("name", MODEL_MODULES)
def test_module_examples_with_a_model_run(name, wb):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0, result


def test_workbench_predict_example_runs(wb):
    from rom import Workbench

    finder = doctest.DocTestFinder()
    (test,) = finder.find(Workbench.predict, "Workbench.predict",
                          globs={"Workbench": Workbench})
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    runner.run(test)
    assert test.examples and runner.failures == 0


def test_the_docs_site_builds_without_warnings(tmp_path):
    """`make docs`: mkdocs with link and anchor validation, warnings as errors."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d",
                        str(tmp_path / "site")], cwd=root, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    api = (tmp_path / "site" / "api" / "index.html").read_text()
    assert "rom.evaluate" in api and "predict" in api
