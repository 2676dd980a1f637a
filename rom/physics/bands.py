"""1/3-octave band levels of a p3 PSD: IEC 61260-1 bands 25 Hz - 10 kHz (base-10 exact
midband frequencies 1000 * 10^(k/10), edges at 10^(+-1/20) of them; named by their nominal
centres), A-weighted, minus the transmission loss, without background (a broadband level adds
it once: `broadband_db`). A Welch bin belongs to the band that holds its centre frequency, the
rule of the broadband proxies too, so band_200_800_db is exactly the power sum of the bands
200-800 Hz (tested), whatever the resolution."""

from __future__ import annotations

import numpy as np

from rom.physics.acoustics import P_REF_PA, a_weighting_db

NOMINAL_HZ = (25, 31.5, 40, 50, 63, 80, 100, 125, 160, 200, 250, 315, 400, 500, 630, 800, 1000,
              1250, 1600, 2000, 2500, 3150, 4000, 5000, 6300, 8000, 10000)
EXACT_HZ = 1000.0 * 10 ** (np.arange(-16, 11) / 10)  # same order as NOMINAL_HZ
EDGES_HZ = np.stack([EXACT_HZ * 10 ** (-1 / 20), EXACT_HZ * 10 ** (1 / 20)], axis=1)


def band_name(nominal_hz: float) -> str:
    """Column name of a band: toct_630hz_db, toct_31p5hz_db."""
    return f"toct_{nominal_hz:g}hz_db".replace(".", "p")


BAND_COLUMNS = tuple(band_name(f) for f in NOMINAL_HZ)


def band_index(f_hz: np.ndarray) -> np.ndarray:
    """The band holding each frequency (-1 outside 25 Hz - 10 kHz)."""
    f = np.asarray(f_hz, dtype=float)
    k = np.searchsorted(EDGES_HZ[:, 1], f, side="left")
    inside = (k < len(NOMINAL_HZ)) & (f >= EDGES_HZ[np.minimum(k, len(NOMINAL_HZ) - 1), 0])
    return np.where(inside, k, -1)


def band_powers(f, pxx, weighted: bool = True) -> np.ndarray:
    """(..., 27) power [Pa^2] of each band: the PSD bins whose centres it holds, A-weighted."""
    df = f[1] - f[0]
    w = 10 ** (a_weighting_db(f) / 10) if weighted else np.ones_like(f)
    k = band_index(f)
    out = np.zeros((*np.shape(pxx)[:-1], len(NOMINAL_HZ)))
    for j in range(len(NOMINAL_HZ)):
        sel = k == j
        if sel.any():
            out[..., j] = (pxx[..., sel] * w[sel]).sum(axis=-1) * df
    return out


def band_levels_db(f, pxx, transmission_loss_db: float, weighted: bool = True) -> np.ndarray:
    """(..., 27) levels [dB re 20 uPa] minus the transmission loss; -inf for a band that holds
    no PSD bin (below about 2.3 x the Welch resolution) or no power."""
    with np.errstate(divide="ignore"):
        return 10 * np.log10(band_powers(f, pxx, weighted) / P_REF_PA**2) - transmission_loss_db


def broadband_db(levels_db, background_db: float, bands=None) -> np.ndarray:
    """Power sum of band levels (all, or the nominal centres in `bands`) with the background
    added once: how oaspl_proxy_db and band_200_800_db relate to the bands."""
    levels = np.asarray(levels_db, dtype=float)
    if bands is not None:
        levels = levels[..., [NOMINAL_HZ.index(b) for b in bands]]
    return 10 * np.log10((10 ** (levels / 10)).sum(axis=-1) + 10 ** (background_db / 10))
