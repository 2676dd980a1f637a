"""The spectrum model (issue #16): its parts add up to the bands of a real Welch PSD (a line
between bins, a line straddling the cockpit band's 891 Hz edge), the remainder round trip, the
search objective's parsing, and the trained model through Workbench.predict(spectrum=True),
its files and the search."""
import numpy as np
import pytest

from rom.physics.acoustics import SAMPLE_RATE_HZ, psd
from rom.physics.bands import BAND_COLUMNS, BAND_FLOOR_DB, NOMINAL_HZ, band_levels_db, line_level_db
from rom.surrogate.spectrum_parts import (
    COCKPIT_BANDS_HZ,
    compose_db,
    hann_line_weights,
    level_targets,
    remainder_db,
)
from studies.search.objective import parse_objective

TL = 100.0


def _tone_spectrum(f_hz, amp_pa=2e3, noise_pa=0.0, seed=0):
    """Band levels and the line level of a sinusoid in p3 (0.1 s at 50 kHz, as a window)."""
    t = np.arange(5000) / SAMPLE_RATE_HZ
    rng = np.random.default_rng(seed)
    p3 = amp_pa * np.sin(2 * np.pi * f_hz * t + 0.3) + noise_pa * rng.standard_normal(t.size)
    f, pxx = psd(p3[None], SAMPLE_RATE_HZ)
    return band_levels_db(f, pxx, TL)[0], line_level_db(f, pxx, np.array([f_hz]), TL)[0]


def test_hann_line_weights_sum_to_one_and_are_symmetric():
    w = hann_line_weights(np.array([0.0, 0.3, -0.3, 0.5]))
    np.testing.assert_allclose(w.sum(axis=1), 1.0)
    np.testing.assert_allclose(w[0], [0, 1 / 6, 2 / 3, 1 / 6, 0], atol=1e-12)  # on a bin
    np.testing.assert_allclose(w[1], w[2][::-1])


@pytest.mark.parametrize("f_hz", [633.0, 885.0, 897.0, 1_013.0, 2_222.0])
def test_a_composed_line_lands_in_the_bands_of_the_welch_psd(f_hz):
    """A pure tone: composing its line level gives the band levels of its own PSD (within
    0.2 dB wherever a band holds more than 1 % of it), also straddling the 891 Hz edge."""
    levels, line = _tone_spectrum(f_hz)
    composed = compose_db(np.full(27, -200.0), np.array([[f_hz]])[0], np.array([[line]])[0])
    strong = levels > levels.max() - 20
    np.testing.assert_allclose(composed[strong], levels[strong], atol=0.2)
    cockpit = level_targets(levels)["band_200_800_db"]
    assert level_targets(composed)["band_200_800_db"] == pytest.approx(cockpit, abs=0.2)


def test_the_cockpit_band_jumps_when_the_tone_crosses_891_hz():
    """The physics the structured model is for: 50 Hz (6 %) moves the line out of the band
    (the Hann main lobe spans +-2 bins of 20 Hz)."""
    inside = level_targets(_tone_spectrum(865.0)[0])["band_200_800_db"]
    outside = level_targets(_tone_spectrum(915.0)[0])["band_200_800_db"]
    assert inside - outside > 15.0


def test_remainder_round_trip():
    levels, line = _tone_spectrum(633.0, noise_pa=20.0)
    f, lv = np.array([633.0]), np.array([line])
    rest = remainder_db(levels, f, lv)
    back = compose_db(rest, f, lv)
    np.testing.assert_allclose(back, np.maximum(levels, BAND_FLOOR_DB), atol=0.05)
    # under the line the remainder is held within 20 dB of the band, not at the floor
    j = NOMINAL_HZ.index(630)
    assert rest[j] >= levels[j] - 20.0 - 1e-9


def test_objective_parsing():
    assert parse_objective("oaspl").bands is None
    assert parse_objective("band:200-800").bands == COCKPIT_BANDS_HZ
    assert parse_objective("band: 1000 - 2000").bands == (1000, 1250, 1600, 2000)
    with pytest.raises(ValueError, match="centres 25..10000 Hz"):
        parse_objective("spl")
    with pytest.raises(ValueError, match="holds no 1/3-octave centre"):
        parse_objective("band:11000-12000")


def test_search_config_rejects_a_bad_objective():
    from rom.config import load_config
    from rom.errors import ConfigError
    from studies.search import search_config

    with pytest.raises(ConfigError, match="objective"):
        search_config(load_config(None, ["search.objective='loud'"]))


def test_predict_spectrum_columns_and_consistency(wb):
    """The trained tiny model has a spectrum model: bands with ordered intervals, p_self_excited
    a probability; the structured source's cockpit band follows from its own bands."""
    assert wb.surrogate.spectrum is not None
    p = wb.predict([{"orifice_diameter_mm": 1.8}, {"orifice_diameter_mm": 2.5}], spectrum=True)
    for c in (*BAND_COLUMNS, "band_200_800_db", "oaspl_proxy_db"):
        lo, mid, hi = (p[f"{c}_{s}"].to_numpy() for s in ("p05", "mean", "p95"))
        assert np.isfinite(mid).all() and (lo <= mid + 1e-9).all() and (mid <= hi + 1e-9).all()
    assert ((p["p_self_excited"] >= 0) & (p["p_self_excited"] <= 1)).all()
    assert p.attrs["units"]["toct_630hz_db_p95"].startswith("dB(A)")
    plain = wb.predict({"orifice_diameter_mm": 1.8})
    assert "toct_630hz_db_mean" not in plain.columns


def test_spectrum_model_survives_save_and_load(wb):
    from rom import Workbench

    q = {"orifice_diameter_mm": 2.2, "flow_lpm": 6.0}
    a = wb.predict(q, spectrum=True)
    b = Workbench.load(device="cpu").predict(q, spectrum=True)
    np.testing.assert_allclose(a.filter(like="toct_").to_numpy(float),
                               b.filter(like="toct_").to_numpy(float))


def test_a_model_without_spectrum_says_so(wb):
    from rom.errors import WorkbenchError

    wb.surrogate.spectrum = None
    with pytest.raises(WorkbenchError, match="no spectrum model"):
        wb.predict({}, spectrum=True)


def test_search_on_the_cockpit_band(wb):
    """objective = band:200-800: the trials are scored by the spectrum model and the verified
    objective is the simulated cockpit band level."""
    from studies.search import SearchInfeasible

    try:
        r = wb.optimize(n_trials=4, constraints={"objective": "band:200-800", "top_k": 1,
                                                 "prescreen": 100, "p_hard_max": 1.0,
                                                 "robustness_samples": 0},
                        envelope={"flow_lpm": [7.0], "fluid_temp_c": [40.0],
                                  "ripple_freq_hz": [600.0]}, write=False, t_end_s=0.02,
                        free_run_s=0.02)
    except SearchInfeasible as exc:  # the verified candidate is what this test reads
        r = exc.result
    v = r.candidates[0]["verified"]
    row = r.to_frame()
    assert np.isfinite(v["objective_db"]) and len(row)


def test_spectrum_query_runs_the_physics_once_and_changes_nothing_else(wb, monkeypatch):
    """predict(spectrum=True) featurizes once for both models: the champion's own columns are
    those of a plain predict, bit for bit (the released inputs derived from the shared runs),
    and the nonlinear runs happen once."""
    import rom.surrogate.features as features

    designs = [{"orifice_diameter_mm": d, "flow_lpm": f} for d in (1.6, 1.9, 2.2, 2.6)
               for f in (3.0, 7.0)]
    plain = wb.predict(designs, warn=False)
    calls = []
    real = features.rom_features
    monkeypatch.setattr(features, "rom_features",
                        lambda *a, **k: calls.append(k) or real(*a, **k))
    both = wb.predict(designs, warn=False, spectrum=True)
    assert calls == [{"spectral": True}]
    for c in plain.columns:
        if c.startswith(("band_200_800_db", "oaspl_proxy_db", "oaspl_worst_db", "band_worst_db")):
            continue  # answered by the spectrum model (the worst cases follow its rest levels)
        np.testing.assert_array_equal(both[c].to_numpy(), plain[c].to_numpy(), err_msg=c)


def test_worst_case_levels_follow_the_spectrum_models_rest_levels():
    """predict(spectrum=True): the worst attractor is never quieter than the one from rest,
    and a self-excited valve (p_self_excited = 1) is on that one."""
    from rom.surrogate.prediction import worst_from_rest

    pred = {"p_self_excited": np.array([1.0, 0.0, 0.0, 0.5]),
            "oaspl_worst_db_mean": np.array([70.0, 70.0, 90.0, 70.0]),
            "oaspl_worst_db_std": np.full(4, 2.0),
            "oaspl_proxy_db_mean": np.array([80.0, 80.0, 80.0, 80.0]),
            "oaspl_proxy_db_std": np.full(4, 1.0)}
    worst_from_rest(pred)
    np.testing.assert_allclose(pred["oaspl_worst_db_mean"], [80.0, 80.0, 90.0, 80.0])
    np.testing.assert_allclose(pred["oaspl_worst_db_std"][:3], [1.0, 1.0, 2.0])
    assert (pred["oaspl_worst_db_mean"] >= pred["oaspl_proxy_db_mean"]).all()
    mix = {k: v[[2, 2]] for k, v in pred.items()}  # a louder worst case, half self-excited
    mix["oaspl_worst_db_mean"], mix["oaspl_worst_db_std"] = np.array([90.0, 90.0]), np.full(2, 2.0)
    mix["p_self_excited"] = np.array([0.5, 0.5])
    worst_from_rest(mix)  # the mixture of N(80, 1) and N(90, 2), equal weights
    np.testing.assert_allclose(mix["oaspl_worst_db_mean"], 85.0)
    np.testing.assert_allclose(mix["oaspl_worst_db_std"], np.sqrt(0.5 + 2.0 + 25.0))
    without = {"oaspl_worst_db_mean": np.array([70.0]), "oaspl_proxy_db_mean": np.array([80.0])}
    worst_from_rest(without)  # no spectrum model's p_self_excited: left as it is
    assert without["oaspl_worst_db_mean"][0] == 70.0
    gaps = {"p_self_excited": np.array([np.nan, 0.3, 0.3]),
            "oaspl_worst_db_mean": np.array([70.0, np.nan, 70.0]),
            "oaspl_worst_db_std": np.full(3, 2.0),
            "oaspl_proxy_db_mean": np.array([80.0, 80.0, np.nan]),
            "oaspl_proxy_db_std": np.full(3, 1.0)}
    worst_from_rest(gaps)  # a row missing any input keeps the champion's value
    np.testing.assert_array_equal(gaps["oaspl_worst_db_mean"], [70.0, np.nan, 70.0])
