"""1/3-octave bands: the IEC 61260-1 band table, a check against a Butterworth filter bank
(scipy.signal), and consistency with the broadband proxies (bands power-sum to them)."""
import numpy as np
import pytest
from scipy.signal import butter, sosfiltfilt, welch

from data_gen.sampling import sample_designs
from rom.batch import prepare
from rom.config import load_config
from rom.design import DESIGN_COLUMNS
from rom.physics.acoustics import psd, window_metrics
from rom.physics.bands import (
    BAND_COLUMNS,
    EDGES_HZ,
    EXACT_HZ,
    NOMINAL_HZ,
    band_index,
    band_levels_db,
    band_powers,
    broadband_db,
)
from rom.solvers import integrate_fast, rest_state


def test_band_table_is_iec_61260():
    assert len(NOMINAL_HZ) == 27 and NOMINAL_HZ[0] == 25 and NOMINAL_HZ[-1] == 10000
    np.testing.assert_allclose(EXACT_HZ[NOMINAL_HZ.index(1000)], 1000.0)
    assert np.all(np.abs(np.asarray(NOMINAL_HZ) / EXACT_HZ - 1) < 0.02)  # preferred numbers
    np.testing.assert_allclose(EDGES_HZ[1:, 0], EDGES_HZ[:-1, 1])  # contiguous
    np.testing.assert_allclose(np.sqrt(EDGES_HZ.prod(axis=1)), EXACT_HZ)
    assert EDGES_HZ[NOMINAL_HZ.index(200), 0] == pytest.approx(177.83, abs=0.01)
    assert EDGES_HZ[NOMINAL_HZ.index(800), 1] == pytest.approx(891.25, abs=0.01)
    assert BAND_COLUMNS[1] == "toct_31p5hz_db" and BAND_COLUMNS[14] == "toct_630hz_db"
    assert list(band_index([20.0, 25.0, 891.0, 892.0, 11_300.0])) == [-1, 0, 15, 16, -1]


def test_band_powers_match_a_butterworth_filter_bank():
    """Equal tones at every band centre plus a little noise: the PSD-bin band powers against
    the mean square of each band's order-3 Butterworth band-pass (zero-phase), within 0.3 dB
    (the filters' skirts let neighbours leak about 0.1 dB)."""
    fs, dur = 50_000.0, 4.0
    t = np.arange(int(fs * dur)) / fs
    rng = np.random.default_rng(0)
    x = sum(np.sqrt(2) * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi)) for f in EXACT_HZ)
    x = x + 1e-3 * rng.standard_normal(len(t))
    f, pxx = welch(x, fs=fs, window="hann", nperseg=int(fs), noverlap=int(fs) // 2)
    mine = 10 * np.log10(band_powers(f, pxx, weighted=False))
    trim = slice(int(fs), -int(fs))  # filter transients at both ends
    bank = np.array([10 * np.log10(np.mean(sosfiltfilt(
        butter(3, lohi, btype="bandpass", fs=fs, output="sos"), x)[trim] ** 2))
        for lohi in EDGES_HZ])
    np.testing.assert_allclose(mine, 0.0, atol=0.05)  # each band holds one 1 Pa-rms tone
    np.testing.assert_allclose(bank, mine, atol=0.3)


def test_bands_power_sum_to_the_broadband_proxies():
    designs = sample_designs(load_config().space, 40, 5, "bands")[list(DESIGN_COLUMNS)]
    p = prepare(designs).params
    run = integrate_fast(p, rest_state(p), 0.0, 0.2, 50_000.0, record_from=0.1)
    x, p2, p3 = run.y[..., 0], run.y[..., 3], run.y[..., 4]
    m = window_metrics(x, p2, p3, p.X, 50_000.0)
    f, pxx = psd(p3, 50_000.0)
    levels = band_levels_db(f, pxx, 100.0)
    cockpit = broadband_db(levels, 40.0, (200, 250, 315, 400, 500, 630, 800))
    np.testing.assert_allclose(cockpit, m["band_200_800_db"], atol=1e-9)
    np.testing.assert_allclose(broadband_db(levels, 40.0), m["oaspl_proxy_db"], atol=0.2)
    assert np.isneginf(levels[:, 0]).all()  # 25 Hz: narrower than the 20 Hz Welch bins


def test_paper_cockpit_bands_fall_by_over_20_db_from_2_5_to_1_8_mm(tmp_path):
    """The paper's cockpit result (> 20 dB(A) less in 200-800 Hz) in the 1/3-octave spectra
    that `make paper` draws, and those bands power-sum to evaluate's band_200_800_db."""
    from rom import Design, evaluate
    from studies.paper import COCKPIT_BANDS_HZ, fig_third_octave

    designs = [Design(orifice_diameter_mm=d) for d in (1.8, 2.5)]
    p = prepare(designs).params
    run = integrate_fast(p, rest_state(p), 0.0, 0.2, 50_000.0)
    table = fig_third_octave(run.t, dict(zip((1.8, 2.5), run.y)), tmp_path / "toct.png")
    assert (tmp_path / "toct.png").exists() and len(table) == 27
    cockpit = {d: broadband_db(table[f"{d} mm"].to_numpy(), 40.0, COCKPIT_BANDS_HZ)
               for d in (1.8, 2.5)}
    assert cockpit[2.5] - cockpit[1.8] > 20.0
    ev = evaluate(designs, hard_excitation=False)
    np.testing.assert_allclose([cockpit[1.8], cockpit[2.5]], ev["band_200_800_db"], atol=1e-6)


def test_evaluate_carries_the_spectrum_and_it_sums_to_the_proxies(trained, monkeypatch):
    from data_gen import load_dataset
    from data_gen.generate import REQUIRED_COLUMNS
    from rom import Design, evaluate
    from rom.physics.bands import BAND_FLOOR_DB, TONE_COLUMNS
    from rom.schema import SPECTRUM_COLUMNS

    df = evaluate([Design(orifice_diameter_mm=d) for d in (1.8, 2.0, 2.5)])
    levels = df[list(BAND_COLUMNS)].to_numpy(float)
    assert (levels >= BAND_FLOOR_DB).all()
    cockpit = broadband_db(levels, 40.0, (200, 250, 315, 400, 500, 630, 800))
    np.testing.assert_allclose(cockpit, df["band_200_800_db"], atol=1e-3)
    np.testing.assert_allclose(broadband_db(levels, 40.0), df["oaspl_proxy_db"], atol=0.2)
    se = df["self_excited"].astype(bool).to_numpy()
    assert list(se) == [False, True, True]
    assert np.isnan(df["tone_freq_hz"][0])  # a stable valve has no limit cycle
    # the limit cycle's fundamental: near the linear frequency, and its line is the loudest
    # thing in its band (2.5 mm: 881 Hz, in the 800 Hz band just below its 891 Hz edge)
    f0 = df["tone_freq_hz"].to_numpy()[se]
    assert np.all(np.abs(f0 / df["freq_hz"].to_numpy()[se] - 1) < 0.5)
    assert 860 < f0[-1] < 891
    assert df["tone_h1_db"][2] == pytest.approx(df["toct_800hz_db"][2], abs=1.5)
    # the stable valve's noise is its ripple line (600 Hz, in the 630 Hz band)
    assert df["ripple_line_db"][0] == pytest.approx(df["toct_630hz_db"][0], abs=0.1)
    assert df["ripple_line_db"][0] == pytest.approx(df["oaspl_proxy_db"][0], abs=0.5)
    # the dataset keeps them; datasets made before them still load
    assert set(SPECTRUM_COLUMNS) == set(BAND_COLUMNS) | set(TONE_COLUMNS)
    assert not set(SPECTRUM_COLUMNS) & set(REQUIRED_COLUMNS)
    monkeypatch.setenv("ARTIFACTS_DIR", str(trained[0]))
    train = load_dataset("default", "train")
    assert set(SPECTRUM_COLUMNS) <= set(train.columns)


@pytest.mark.parametrize("n", [5001, 5000, 2501, 999])
def test_psd_is_scipy_welch(n):
    """rom.physics.acoustics.psd computes Welch directly (issue #17): the same numbers as
    scipy.signal.welch with its settings, for window lengths on and off the segment grid."""
    rng = np.random.default_rng(n)
    x = rng.standard_normal((3, n)) + 5.0
    nper = min(2500, n)
    f0, p0 = welch(x, fs=50_000.0, window="hann", nperseg=nper, noverlap=nper // 2,
                   detrend="constant", scaling="density", axis=-1)
    f1, p1 = psd(x, 50_000.0)
    np.testing.assert_allclose(f1, f0, rtol=1e-13)
    np.testing.assert_allclose(p1, p0, rtol=1e-9, atol=1e-12 * p0.max())  # DC: ~0 after detrend
