"""Coexisting attractors (docs/physics.md §5.7): hard excitation and the worst-case noise."""
import numpy as np
import pandas as pd
import pytest

import rom.physics.attractors as attractors
from rom import Design, evaluate
from rom.batch import prepare
from rom.physics.attractors import HARD_X_PP_FRACTION, released_state
from rom.physics.stability import linearize
from rom.schema import OUTPUT_SCHEMA

# Nominal design at 7 L/min: 1.8 mm decays after release (the paper's cure), 1.86 mm (margin
# about +0.005) is bistable, 2.5 mm is linearly unstable (self-excited from rest).
DESIGNS = [Design(orifice_diameter_mm=d) for d in (1.8, 1.86, 2.5)]


@pytest.fixture(scope="module")
def fast():
    return evaluate(DESIGNS)


def test_released_state_is_the_stroke_limit_at_equilibrium_pressures():
    p = prepare(DESIGNS).params
    eq = linearize(p).eq
    y = released_state(p, eq)
    np.testing.assert_array_equal(y[:, 0], p.X)
    np.testing.assert_array_equal(y[:, 1], 0.0)
    np.testing.assert_array_equal(y[:, 2:], np.stack([eq.p1, eq.p2, eq.p3], axis=1))


def test_nominal_is_not_bistable_and_its_worst_noise_is_its_noise(fast):
    r = fast.iloc[0]
    assert r["stability_margin"] > 0 and r["hard_excited"] is False
    assert r["released_x_pp_mm"] < 0.05 * HARD_X_PP_FRACTION  # the kick decays
    assert r["released_impacts"] == 0
    assert r["oaspl_worst_db"] == pytest.approx(r["oaspl_proxy_db"], abs=0.05)
    assert r["band_worst_db"] == pytest.approx(r["band_200_800_db"], abs=0.05)


def test_a_stable_design_near_the_boundary_chatters_after_a_kick(fast):
    r = fast.iloc[1]
    assert 0 < r["stability_margin"] < 0.02 and r["hard_excited"] is True
    assert r["released_x_pp_mm"] > HARD_X_PP_FRACTION * 1.0 and r["released_impacts"] > 0
    assert r["oaspl_worst_db"] > fast.iloc[0]["oaspl_worst_db"] + 10  # the big orbit is loud


def test_unstable_designs_need_no_released_runs(fast):
    r = fast.iloc[2]
    assert r["stability_margin"] < 0 and r["self_excited"] is True
    assert r["hard_excited"] is False  # self-excited, not hard-excited
    assert np.isnan(r["released_x_pp_mm"]) and r["released_impacts"] == -1
    assert r["oaspl_worst_db"] == r["oaspl_proxy_db"] and r["band_worst_db"] == r[
        "band_200_800_db"]


def test_worst_is_never_below_the_run_from_rest(fast):
    assert (fast["oaspl_worst_db"] >= fast["oaspl_proxy_db"]).all()
    assert (fast["band_worst_db"] >= fast["band_200_800_db"]).all()


def test_hard_excitation_off_leaves_its_columns_empty():
    out = evaluate(DESIGNS[:1], t_end_s=0.02, hard_excitation=False)
    assert out["hard_excited"].isna().all() and out["oaspl_worst_db"].isna().all()
    assert np.isfinite(out["oaspl_proxy_db"]).all()


def test_a_failed_released_run_fails_its_row_only(monkeypatch):
    real = attractors.released_state

    def broken_for_the_second(p, eq):
        y = real(p, eq)
        y[1:, 2] = np.nan
        return y

    monkeypatch.setattr(attractors, "released_state", broken_for_the_second)
    out = evaluate([Design(), Design(orifice_diameter_mm=1.7)], t_end_s=0.02)
    assert list(out["status"]) == ["ok", "diverged"]
    assert out["message"][1].startswith("run released from the stroke limit")
    assert np.isnan(out["oaspl_worst_db"][1]) and np.isfinite(out["oaspl_worst_db"][0])


def test_schema_documents_the_new_outputs():
    for c in ("hard_excited", "oaspl_worst_db", "band_worst_db", "released_x_pp_mm",
              "released_impacts", "released_oaspl_db", "released_band_db"):
        unit, text = OUTPUT_SCHEMA[c]
        assert unit and text


@pytest.mark.slow
def test_reference_agrees_on_hard_excitation(fast, full):
    """The reference solver (LSODA) finds the same attractors; full form adds two designs."""
    designs = DESIGNS[:2] + ([Design(orifice_diameter_mm=1.84), Design(orifice_diameter_mm=1.9,
                                                                        flow_lpm=5.0)]
                             if full else [])
    ref = evaluate(designs, method="reference")
    mine = fast.iloc[:2] if not full else evaluate(designs)
    assert list(ref["hard_excited"]) == list(mine["hard_excited"])
    np.testing.assert_allclose(ref["oaspl_worst_db"], mine["oaspl_worst_db"], atol=1.0)


def test_dataset_rows_carry_the_new_columns_with_units():
    from data_gen import generate, load_dataset
    from rom.config import load_config

    cfg = load_config(None, ["simulation.t_end_s=0.02", "simulation.free_run_s=0.02",
                             "dataset.in_process=true", "dataset.n=4", "dataset.chunk_size=4"])
    m = generate(cfg, progress=False)
    df = load_dataset("default")
    assert {"hard_excited", "oaspl_worst_db", "band_worst_db"} <= set(df.columns)
    assert m["schema"]["oaspl_worst_db"].startswith("dB(A)") and m["schema"][
        "hard_excited"] == "bool"
    assert pd.api.types.is_bool_dtype(df["hard_excited"]) or set(df["hard_excited"]) <= {
        True, False}


def test_time_mean_inlet_pressure_and_pulsation_as_a_bench_reads_them():
    """A still valve's time-mean p1 is its equilibrium (the ripple averages out); a chattering
    one's is not, and its pulsation is large; the released run reports its own."""
    from rom import evaluate

    rows = evaluate([Design(fluid_temp_c=40.0), Design(orifice_diameter_mm=2.5)],
                    t_end_s=0.1, free_run_s=0.02)
    still, loud = rows.iloc[0], rows.iloc[1]
    assert abs(still["p_in_mean_mpa"] - still["p_in_mpa"]) < 0.01 * still["p_in_mpa"]
    assert not still["self_excited"] and loud["self_excited"]
    assert 0 < still["p_in_pp_mpa"] < loud["p_in_pp_mpa"]
    assert loud["p_in_pp_worst_mpa"] == loud["p_in_pp_mpa"]  # unstable: no released run
    assert np.isnan(loud["released_p_in_mean_mpa"])
    assert np.isfinite(still["released_p_in_mean_mpa"])
    assert still["p_in_pp_worst_mpa"] >= still["p_in_pp_mpa"]
