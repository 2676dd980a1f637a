"""The datasheet analysis: the static function against [spec] from the exact equilibrium."""

import numpy as np
import pytest

from rom.design import Design
from rom.evaluation import evaluate
from studies.analyses.common import AnalysisError
from studies.analyses.datasheet import datasheet

ENV = {"flow_lpm": [2.0, 7.0, 12.0], "fluid_temp_c": [0.0, 40.0, 80.0]}


def test_the_nominal_regulates_and_a_valve_on_its_stop_is_named(tmp_path, monkeypatch):
    monkeypatch.setenv("ARTIFACTS_DIR", str(tmp_path))
    # a short stroke puts the spool on its stop from about 4 L/min: a fixed orifice
    pinned = Design(max_stroke_mm=0.2)
    r = datasheet([Design(), pinned], ENV, labels=["nominal", "pinned"], name="ds")
    t = r.table.set_index("design")
    assert t.loc["nominal", "verdict"] == "PASS" and not t.loc["nominal", "failures"]
    assert t.loc["pinned", "verdict"] == "FAIL"
    assert "on its stroke limit at 7 L/min" in t.loc["pinned", "failures"]
    assert t.loc["pinned", "p_in_max_mpa"] > r.summary["p_in_band_mpa"][1]
    # the nominal touches its stop at 12 L/min, 0 degC and still regulates there
    assert t.loc["nominal", "on_stop_points"] == 1 < t.loc["pinned", "on_stop_points"]
    # the p-Q curve is the exact equilibrium of evaluate, point for point
    pq = r.extra["pq"]
    row = pq[(pq["design"] == "pinned") & (pq["fluid_temp_c"] == 40.0)].iloc[-1]
    ref = evaluate(pinned.replace(flow_lpm=row["flow_lpm"], fluid_temp_c=40.0),
                   simulate=False)
    assert np.isclose(row["p_in_mpa"], ref["p_in_mpa"].iloc[0], rtol=1e-9)
    assert bool(row["on_stop"]) == bool(ref["on_stop"].iloc[0])
    # the pressure override at the top flow, over the cracking pressure (docs/physics.md §6.1)
    top = evaluate([Design(flow_lpm=12.0, fluid_temp_c=c) for c in ENV["fluid_temp_c"]],
                   simulate=False)
    assert np.isclose(t.loc["nominal", "override_mpa"] + t.loc["nominal",
                      "cracking_pressure_mpa"], top["p_in_mpa"].max(), rtol=1e-9)
    assert np.isclose(t.loc["nominal", "cracking_pressure_mpa"],
                      top["cracking_pressure_mpa"].iloc[0], rtol=1e-12)
    for f in ("report.md", "datasheet.csv", "pq.csv", "plots/pq.png", "design-1.toml"):
        assert (tmp_path / "analyses" / "ds" / f).exists(), f
    assert Design.from_toml(tmp_path / "analyses" / "ds" / "design-1.toml") == pinned


def test_a_preload_change_moves_the_cracking_pressure_out_of_spec():
    # cracking pressure p_t + K x0 / A1: 30 % more preload, 30 % more spring term
    r = datasheet(Design(spring_preload_mm=Design().spring_preload_mm * 1.3), ENV,
                  write=False)
    assert r.table["verdict"].iloc[0] == "FAIL"
    assert "cracking pressure" in r.table["failures"].iloc[0]


def test_bad_arguments_are_named():
    with pytest.raises(AnalysisError, match="at least one design"):
        datasheet([], ENV, write=False)
    with pytest.raises(AnalysisError, match="transient='yes' must be True or False"):
        datasheet(Design(), ENV, transient="yes", write=False)
    with pytest.raises(AnalysisError, match="labels: 1 for 2 designs"):
        datasheet([Design(), Design()], ENV, labels=["a"], write=False)
