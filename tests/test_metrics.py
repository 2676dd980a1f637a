import numpy as np
import pytest

from rom.physics.acoustics import (
    a_weighting_db,
    band_level_db,
    count_impacts,
    parseval_ratio,
    psd,
    self_excited,
    window_metrics,
)

FS = 50_000.0
T = np.arange(5000) / FS


@pytest.mark.parametrize("f, a", [(1000, 0.00), (100, -19.14), (500, -3.25)])
def test_a_weighting_iec_61672(f, a):
    assert a_weighting_db(f) == pytest.approx(a, abs=0.01)


def test_pure_tone_level():
    tone = np.sqrt(2) * np.sin(2 * np.pi * 1000 * T)  # 1 Pa rms
    f, pxx = psd(tone, FS)
    level = band_level_db(f, pxx, (20, 10_000), transmission_loss_db=0.0, background_db=-200)
    assert level == pytest.approx(93.98, abs=0.02)
    level_tl = band_level_db(f, pxx, (20, 10_000), transmission_loss_db=100.0,
                             background_db=-200)
    assert level_tl == pytest.approx(-6.02, abs=0.02)


def test_parseval_holds_for_noise_and_tones(rng):
    for sig in (rng.normal(size=5000), np.sin(2 * np.pi * 600 * T) + 0.1 * rng.normal(size=5000)):
        assert parseval_ratio(sig, FS) == pytest.approx(1.0, abs=0.05)


def test_still_valve_reads_the_background():
    flat = np.zeros((1, 5000))
    m = window_metrics(flat, flat + 5e5, flat + 5e5, np.array([1e-3]), FS)
    assert m["oaspl_proxy_db"][0] == pytest.approx(40.0)
    assert m["band_200_800_db"][0] == pytest.approx(40.0)
    assert m["x_pp_mm"][0] == 0 and m["impacts"][0] == 0


def test_band_level_excludes_out_of_band_tones():
    tone = np.sin(2 * np.pi * 2000 * T) * 1e3
    f, pxx = psd(tone, FS)
    inside = band_level_db(f, pxx, (178, 891), 100.0, 40.0)
    assert inside == pytest.approx(40.0, abs=0.5)


def test_impacts_count_entries_into_contact():
    x = np.array([[0.5, -0.1, -0.2, 0.3, 1.2, 1.3, 0.5, -0.1]]) * 1e-3
    assert count_impacts(x, np.array([1e-3]))[0] == 3


def test_self_excited_separates_decay_from_sustained_motion():
    t = np.arange(2500) / FS
    w = 2 * np.pi * 550
    decaying = 1e-4 * np.exp(-0.02 * w * t) * np.sin(w * t)  # zeta 0.02
    sustained = 3e-4 * np.sin(w * t)
    still = 1e-9 * np.sin(w * t)
    flag, zeta = self_excited(np.stack([decaying, sustained, still]), FS)
    assert list(flag) == [False, True, False]
    assert zeta[0] == pytest.approx(0.02, rel=0.1)


def test_band_level_reads_any_frequency_grid_not_only_the_cached_psd_one():
    """band_level_db caches the bins and A-weights of psd()'s grid (k df); any other grid is
    read as given (the same sum as on the cached one)."""
    from rom.physics.acoustics import a_weighting_db

    def direct(f, pxx, band):
        sel = (f >= band[0]) & (f <= band[1])
        power = (pxx[sel] * 10 ** (a_weighting_db(f[sel]) / 10)).sum() * (f[1] - f[0])
        level = 10 * np.log10(power / (20e-6) ** 2) - 100.0
        return 10 * np.log10(10 ** (level / 10) + 10 ** (40.0 / 10))

    uneven = np.array([0.0, 100.0, 500.0, 700.0])
    f, pxx = psd(np.sin(2 * np.pi * 600 * T) * 1e3, FS)
    for grid, power in ((uneven, np.ones(4)), (f, pxx)):
        assert band_level_db(grid, power, (200, 800), 100.0, 40.0) == pytest.approx(
            direct(grid, power, (200, 800)), rel=1e-12)
