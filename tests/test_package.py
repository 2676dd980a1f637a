"""The package as a user gets it: the wheel's contents, the installed `poppet` command run
from another folder, exit codes, the generated docs and the readable results."""
import io
import logging
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from rom import Design, describe_outputs, equilibrium, linear_stability, simulate
from rom.config import ConfigError, default_config_text, load_config, split_assignments
from rom.console import Progress, text_table
from rom.schema import OUTPUT_SCHEMA, outputs_markdown

ROOT = Path(__file__).resolve().parent.parent
POPPET = [sys.executable, "-m", "poppet"]


def _poppet(args, env=None, cwd=None, timeout=300):
    return subprocess.run([*POPPET, *args], capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, **(env or {})}, cwd=cwd)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                        str(out), str(ROOT)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    (whl,) = out.glob("poppet_workbench-*.whl")
    return whl


def test_wheel_carries_the_config_licence_types_and_the_command(wheel):
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        entry = z.read(next(n for n in names if n.endswith(".dist-info/entry_points.txt")))
        entry = entry.decode()
        # the config sections and the application commands are declared, not listed in code
        assert "[poppet_workbench.config_sections]" in entry and "spec = " in entry
        assert "[poppet_workbench.commands]" in entry and "check = " in entry
        assert "[spec]" in default_config_text()
        for pkg in ("rom", "data_gen", "training", "studies", "poppet"):
            assert f"{pkg}/py.typed" in names
        info = next(n.split("/")[0] for n in names if n.endswith(".dist-info/METADATA"))
        meta = z.read(f"{info}/METADATA").decode()
        assert "License-Expression: MIT" in meta
        assert any(n.startswith(f"{info}/licenses/LICENSE") for n in names)
        assert "poppet = poppet.cli:main" in z.read(f"{info}/entry_points.txt").decode()
        assert not any(n.startswith(("tests/", "benchmarks/", "artifacts/")) for n in names)


def test_installed_package_runs_from_another_folder(wheel, tmp_path):
    """Not the source tree: the wheel unpacked alone on sys.path, run from an unrelated
    folder; the embedded config is found and outputs go where ARTIFACTS_DIR says."""
    site = tmp_path / "site"
    r = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target",
                        str(site), str(wheel)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {"PYTHONPATH": str(site), "ARTIFACTS_DIR": str(tmp_path / "art")}
    r = _poppet(["config"], env, elsewhere)
    assert r.returncode == 0 and "[dataset]" in r.stdout, r.stderr
    code = ("import data_gen, poppet; print(data_gen.__file__); "
            "from rom.config import load_config; print(load_config().dataset.n)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env={**os.environ, **env}, cwd=elsewhere, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[0].startswith(str(site)) and r.stdout.split()[-1] == "4000"
    r = _poppet(["where"], env, elsewhere)
    assert str(tmp_path / "art") in r.stdout and "ARTIFACTS_DIR" in r.stdout
    r = _poppet(["search", "--trials", "2"], env, elsewhere)
    assert r.returncode == 1 and "looked for" in r.stderr and str(tmp_path / "art") in r.stderr


def test_exit_codes_and_messages(tmp_path):
    env = {"ARTIFACTS_DIR": str(tmp_path / "art")}
    r = _poppet(["--help"])
    assert r.returncode == 0 and "exit codes" in r.stdout
    for sub in ("dataset", "train", "search", "nightly", "paper", "bench", "config",
                "describe", "where", "check", "compare", "map", "sensitivity", "spectrum",
                "tolerance"):
        r = _poppet([sub, "--help"])
        assert r.returncode == 0 and "usage: poppet " + sub in r.stdout, sub
    assert _poppet(["dataset", "--no-such-option"]).returncode == 2
    r = _poppet(["dataset", "--set", "dataset.nn=5"], env)
    assert r.returncode == 2 and "'nn' (did you mean 'n'?)" in r.stderr
    r = _poppet(["train"], env)
    assert r.returncode == 1 and "no dataset 'default': looked for" in r.stderr
    r = _poppet(["--version"])
    assert r.returncode == 0 and r.stdout.startswith("poppet ")


def test_set_string_splits_at_each_dotted_key():
    assert split_assignments("dataset.n=5 space.flow_lpm={ lo = 2, hi = 5 }; spec.m_min=0.1"
                             ) == ["dataset.n=5", "space.flow_lpm={ lo = 2, hi = 5 }",
                                   "spec.m_min=0.1"]
    assert split_assignments('dataset.name="a b" dataset.seed=3') == ['dataset.name="a b"',
                                                                      "dataset.seed=3"]
    assert split_assignments("") == []
    cfg = load_config(None, split_assignments("dataset.n=7 space.flow_lpm={ lo = 2, hi = 5 }"))
    assert cfg.dataset.n == 7 and cfg.space.ranges["flow_lpm"].hi == 5
    with pytest.raises(ConfigError, match="expected section.key=value"):
        load_config(None, split_assignments("n=5"))


def test_docs_outputs_is_the_generated_schema():
    assert (ROOT / "docs" / "outputs.md").read_text() == outputs_markdown(), (
        "docs/outputs.md is stale: run `poppet describe outputs --markdown > docs/outputs.md`")
    for name in OUTPUT_SCHEMA:
        assert f"`{name}`" in outputs_markdown() and name in describe_outputs()
    text = Design(orifice_diameter_mm=2.5).describe()
    assert "* orifice_diameter_mm" in text and "valid range" in text
    assert "(0, 20]" in text and "diameter of each return orifice" in text
    assert (ROOT / "docs" / "model.md").exists()


def test_results_read_in_public_units():
    d = Design(orifice_diameter_mm=2.5)
    assert repr(d) == "Design(orifice_diameter_mm=2.5)" and repr(Design()) == "Design()"
    assert "flow_lpm=7.25" in repr(Design(flow_lpm=7.25))
    eq = repr(equilibrium(Design()))
    assert eq.startswith("Equilibrium(x_mm=0.4518, p1_mpa=1.902") and len(eq) < 120
    ls = linear_stability(d)
    text = repr(ls)
    assert "UNSTABLE" in text and "margin=-0.0611" in text and "array" not in text
    modes = ls.modes()
    assert modes["damping_ratio"].iloc[0] == pytest.approx(ls.margin)
    tr = simulate(Design(), t_end_s=0.01)
    frame = tr.to_frame()
    assert list(frame.columns) == ["t_ms", "x_mm", "v_mm_per_s", "p1_mpa", "p2_mpa", "p3_mpa"]
    assert frame.attrs["units"]["p3_mpa"] == "MPa"
    assert frame["p1_mpa"].iloc[0] == pytest.approx(Design().tank_pressure_mpa)
    assert frame["t_ms"].iloc[-1] == pytest.approx(10.0)
    assert "samples over 0-10 ms at 50 kHz" in repr(tr)


def test_progress_is_periodic_log_lines_without_a_terminal(caplog):
    stream = io.StringIO()  # not a terminal
    with caplog.at_level(logging.INFO, logger="rom.progress"):
        with Progress(100, "dataset demo", "designs", interval_s=0.0, stream=stream) as bar:
            for _ in range(4):
                bar.update(25, "2/4 chunks stored")
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 4  # every update (interval 0); the last one is not repeated
    assert lines[0].startswith("dataset demo: 25/100 designs (25%)") and "left" in lines[0]
    assert lines[-1].startswith("dataset demo: 100/100 designs (100%)")
    assert stream.getvalue() == ""  # no bar drawn
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="rom.progress"):
        with Progress(10, "quiet", enabled=False) as bar:
            bar.update(10)
    assert not caplog.records


def test_text_table_aligns_numbers_right():
    import pandas as pd

    out = text_table(pd.DataFrame({"name": ["a", "bbb"], "value": [1.23456, 10.0]}), ".3g")
    lines = out.splitlines()
    assert lines[0].split() == ["name", "value"] and lines[2].endswith(" 1.23")
    assert lines[3].endswith("  10")


def test_the_one_private_pandas_path_is_the_public_constructor(monkeypatch):
    """rom.surrogate.prediction.frame_of takes pandas' private DataFrame._from_arrays (checked
    here on the installed pandas, 3.1) and falls back to the public constructor where a
    pandas lacks it: the same frame either way."""
    import numpy as np
    import pandas as pd

    from rom.surrogate.prediction import frame_of as _frame

    cols = {"a": np.arange(3.0), "b": np.array(["x", "y", None], dtype=object)}
    fast = _frame(cols)
    pd.testing.assert_frame_equal(fast, pd.DataFrame(cols))
    monkeypatch.delattr(pd.DataFrame, "_from_arrays")
    pd.testing.assert_frame_equal(_frame(cols), fast)
