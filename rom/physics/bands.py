"""1/3-octave band levels of a p3 PSD: IEC 61260-1 bands 25 Hz - 10 kHz (base-10 exact
midband frequencies 1000 * 10^(k/10), edges at 10^(+-1/20) of them; named by their nominal
centres), A-weighted, minus the transmission loss, without background (a broadband level adds
it once: `broadband_db`). A Welch bin belongs to the band that holds its centre frequency, the
rule of the broadband proxies too, so band_200_800_db is exactly the power sum of the bands
200-800 Hz (tested), whatever the resolution."""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np
import numpy.typing as npt

from rom.physics.acoustics import P_REF_PA, a_weighting_db

NOMINAL_HZ = (25, 31.5, 40, 50, 63, 80, 100, 125, 160, 200, 250, 315, 400, 500, 630, 800, 1000,
              1250, 1600, 2000, 2500, 3150, 4000, 5000, 6300, 8000, 10000)
EXACT_HZ = 1000.0 * 10 ** (np.arange(-16, 11) / 10)  # same order as NOMINAL_HZ
EDGES_HZ = np.stack([EXACT_HZ * 10 ** (-1 / 20), EXACT_HZ * 10 ** (1 / 20)], axis=1)


def band_name(nominal_hz: float) -> str:
    """Column name of a band: toct_630hz_db, toct_31p5hz_db.

    Parameters
    ----------
    nominal_hz : float
        The band's nominal centre [Hz] (one of NOMINAL_HZ).

    Returns
    -------
    str
        The column name (a decimal point written as p).

    Examples
    --------
    >>> from rom.physics.bands import band_name
    >>> band_name(630), band_name(31.5)
    ('toct_630hz_db', 'toct_31p5hz_db')
    """
    return f"toct_{nominal_hz:g}hz_db".replace(".", "p")


BAND_COLUMNS = tuple(band_name(f) for f in NOMINAL_HZ)
# The stored band levels are floored here (dB(A) proxy): a band holding no PSD bin or no power
# reads this, not -inf; 27 floored bands add 1e-4 dB to a 40 dB background.
BAND_FLOOR_DB = -20.0
TONE_COLUMNS = ("tone_freq_hz", "tone_h1_db", "tone_h2_db", "tone_h3_db", "ripple_line_db")
HARMONICS = 3
_LINE_HALF_BINS = 2  # a Hann-windowed line spreads over +-2 bins


def band_index(f_hz: np.ndarray) -> np.ndarray:
    """The band holding each frequency (-1 outside 25 Hz - 10 kHz).

    Parameters
    ----------
    f_hz : array_like
        Frequencies [Hz].

    Returns
    -------
    numpy.ndarray
        Index into NOMINAL_HZ per frequency (int), -1 outside the bands.

    Examples
    --------
    >>> from rom.physics.bands import band_index
    >>> band_index([630.0, 1000.0, 5.0])
    array([14, 16, -1])
    """
    f = np.asarray(f_hz, dtype=float)
    k = np.searchsorted(EDGES_HZ[:, 1], f, side="left")
    inside = (k < len(NOMINAL_HZ)) & (f >= EDGES_HZ[np.minimum(k, len(NOMINAL_HZ) - 1), 0])
    return np.where(inside, k, -1)


def band_powers(f: np.ndarray, pxx: np.ndarray, weighted: bool = True) -> np.ndarray:
    """(..., 27) power [Pa^2] of each band: the PSD bins whose centres it holds, A-weighted.

    Parameters
    ----------
    f : numpy.ndarray
        Frequencies [Hz] of the PSD bins, evenly spaced.
    pxx : numpy.ndarray
        Pressure PSD [Pa^2/Hz], bins on the last axis.
    weighted : bool
        Apply the A-weighting (default); False gives the plain band powers.

    Returns
    -------
    numpy.ndarray
        Band powers [Pa^2], shape (..., 27), in the order of NOMINAL_HZ (0 for an empty band).

    Examples
    --------
    >>> import numpy as np
    >>> from rom.physics.acoustics import psd
    >>> from rom.physics.bands import band_powers
    >>> fs = 50_000.0
    >>> p3 = 100.0 * np.sin(2 * np.pi * 500.0 * np.arange(10_000) / fs)[None, :]  # Pa
    >>> w = band_powers(*psd(p3, fs), weighted=False)
    >>> w.shape, round(float(w.sum()), 1)  # the tone's mean square, 100^2 / 2
    ((1, 27), 5000.0)
    """
    df = f[1] - f[0]
    w = 10 ** (a_weighting_db(f) / 10) if weighted else np.ones_like(f)
    k = band_index(f)
    out = np.zeros((*np.shape(pxx)[:-1], len(NOMINAL_HZ)))
    for j in range(len(NOMINAL_HZ)):
        sel = k == j
        if sel.any():
            out[..., j] = (pxx[..., sel] * w[sel]).sum(axis=-1) * df
    return out


def band_levels_db(f: np.ndarray, pxx: np.ndarray, transmission_loss_db: float,
                   weighted: bool = True) -> np.ndarray:
    """(..., 27) levels [dB re 20 uPa] minus the transmission loss; -inf for a band that holds
    no PSD bin (a band narrower than a bin: at 20 Hz resolution the 25, 31.5 and 50 Hz
    bands) or no power.

    Parameters
    ----------
    f : numpy.ndarray
        Frequencies [Hz] of the PSD bins, evenly spaced.
    pxx : numpy.ndarray
        Pressure PSD [Pa^2/Hz], bins on the last axis.
    transmission_loss_db : float
        Fluid-to-air transmission loss [dB].
    weighted : bool
        Apply the A-weighting (default).

    Returns
    -------
    numpy.ndarray
        Band levels [dB], shape (..., 27), in the order of NOMINAL_HZ.

    Examples
    --------
    >>> import numpy as np
    >>> from rom.physics.acoustics import psd
    >>> from rom.physics.bands import NOMINAL_HZ, band_levels_db
    >>> fs = 50_000.0
    >>> p3 = 100.0 * np.sin(2 * np.pi * 500.0 * np.arange(10_000) / fs)[None, :]  # Pa
    >>> levels = band_levels_db(*psd(p3, fs), 100.0)
    >>> levels.shape, round(float(levels[0, NOMINAL_HZ.index(500)]), 2)
    ((1, 27), 27.72)
    """
    with np.errstate(divide="ignore"):
        return cast(np.ndarray, 10 * np.log10(band_powers(f, pxx, weighted) / P_REF_PA**2)
                    - transmission_loss_db)


def broadband_db(levels_db: npt.ArrayLike, background_db: float,
                 bands: Sequence[float] | None = None) -> np.ndarray:
    """Power sum of band levels (all, or the nominal centres in `bands`) with the background
    added once: how oaspl_proxy_db and band_200_800_db relate to the bands.

    Parameters
    ----------
    levels_db : array_like
        Band levels [dB], (..., 27) in the order of NOMINAL_HZ.
    background_db : float
        Background level [dB], added once.
    bands : sequence of float, optional
        Nominal centres [Hz] of the bands to sum (default: all 27).

    Returns
    -------
    numpy.ndarray
        The broadband level [dB], the leading shape of `levels_db`.

    Examples
    --------
    >>> import numpy as np
    >>> from rom.physics.bands import broadband_db
    >>> levels = np.full(27, -np.inf)
    >>> levels[13] = 40.0  # the 500 Hz band
    >>> broadband_db(levels, 40.0).round(2), broadband_db(levels, 40.0, bands=[630]).round(2)
    (np.float64(43.01), np.float64(40.0))
    """
    levels = np.asarray(levels_db, dtype=float)
    if bands is not None:
        levels = levels[..., [NOMINAL_HZ.index(b) for b in bands]]
    return cast(np.ndarray,
                10 * np.log10((10 ** (levels / 10)).sum(axis=-1) + 10 ** (background_db / 10)))


def line_level_db(f: np.ndarray, pxx: np.ndarray, f_line: npt.ArrayLike,
                  transmission_loss_db: float) -> np.ndarray:
    """A-weighted level [dB re 20 uPa] minus the transmission loss of the spectral line at
    f_line (per design; NaN where not finite or beyond the PSD): the power of the Welch bins
    within +-2 bins of it.

    Parameters
    ----------
    f : numpy.ndarray
        Frequencies [Hz] of the PSD bins, evenly spaced from 0.
    pxx : numpy.ndarray
        Pressure PSD [Pa^2/Hz], (n, bins).
    f_line : array_like
        Frequency [Hz] of the line, one per row of `pxx`.
    transmission_loss_db : float
        Fluid-to-air transmission loss [dB].

    Returns
    -------
    numpy.ndarray
        Line level [dB] per row.

    Examples
    --------
    >>> import numpy as np
    >>> from rom.physics.acoustics import psd
    >>> from rom.physics.bands import line_level_db
    >>> fs = 50_000.0
    >>> p3 = 100.0 * np.sin(2 * np.pi * 500.0 * np.arange(10_000) / fs)[None, :]  # Pa
    >>> line_level_db(*psd(p3, fs), [500.0], 100.0).round(2)
    array([27.72])
    """
    df = f[1] - f[0]
    f_line = np.asarray(f_line, dtype=float)
    centre = np.where(np.isfinite(f_line), np.round(f_line / df), -1).astype(int)
    w = 10 ** (a_weighting_db(f) / 10)
    power = np.zeros(len(f_line))
    for o in range(-_LINE_HALF_BINS, _LINE_HALF_BINS + 1):
        j = centre + o
        inside = (j >= 1) & (j < len(f))
        idx = np.where(inside, j, 0)
        power += np.where(inside, pxx[np.arange(len(f_line)), idx] * w[idx], 0.0)
    with np.errstate(divide="ignore"):
        level = 10 * np.log10(power * df / P_REF_PA**2) - transmission_loss_db
    return np.where((centre >= 1) & (centre < len(f)), level, np.nan)


def fundamental_hz(x: np.ndarray, fs_hz: float,
                   x_psd: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Frequency of the largest peak of the spool motion's PSD (20 Hz and up), refined by a
    parabola through the log PSD of its three bins: the limit cycle's fundamental.
    x_psd: psd(x, fs_hz), when the caller has it.

    Parameters
    ----------
    x : numpy.ndarray
        Spool position [m], (n, samples).
    fs_hz : float
        Sample rate [Hz].
    x_psd : tuple of numpy.ndarray, optional
        (f, pxx) = psd(x, fs_hz), when already computed.

    Returns
    -------
    numpy.ndarray
        The fundamental [Hz] per row.

    Examples
    --------
    >>> import numpy as np
    >>> from rom.physics.bands import fundamental_hz
    >>> fs = 50_000.0
    >>> x = 1e-5 * np.sin(2 * np.pi * 800.0 * np.arange(10_000) / fs)[None, :]  # m
    >>> fundamental_hz(x, fs).round(1)
    array([800.])
    """
    from rom.physics.acoustics import psd

    f, pxx = psd(x, fs_hz) if x_psd is None else x_psd
    start = int(np.searchsorted(f, 20.0))
    k = start + np.argmax(pxx[:, start:-1], axis=1)
    rows = np.arange(len(k))
    with np.errstate(divide="ignore", invalid="ignore"):
        a, b, c = (np.log(pxx[rows, k + o]) for o in (-1, 0, 1))
        shift = np.clip(0.5 * (a - c) / (a - 2 * b + c), -0.5, 0.5)
    return cast(np.ndarray, f[k] + np.where(np.isfinite(shift), shift, 0.0) * (f[1] - f[0]))


def spectrum_columns(x: np.ndarray, p3_psd: tuple[np.ndarray, np.ndarray], fs_hz: float,
                     ripple_hz: npt.ArrayLike, transmission_loss_db: float,
                     self_excited: npt.ArrayLike) -> dict[str, np.ndarray]:
    """From the spool motion x and the window's p3 PSD (f, pxx) = psd(p3, fs_hz): the
    1/3-octave band levels (floored at BAND_FLOOR_DB), the limit cycle's fundamental and its
    first harmonics' levels (self-excited designs; NaN otherwise), and the level of the ripple
    line (every design).

    Parameters
    ----------
    x : numpy.ndarray
        Spool position [m], (n, samples).
    p3_psd : tuple of numpy.ndarray
        (f, pxx) = psd(p3, fs_hz) of the return-chamber pressure [Pa^2/Hz].
    fs_hz : float
        Sample rate [Hz].
    ripple_hz : array_like
        Supply ripple frequency [Hz] per row.
    transmission_loss_db : float
        Fluid-to-air transmission loss [dB].
    self_excited : array_like of bool
        Per row, whether the design is self-excited (only those get a tone).

    Returns
    -------
    dict of str to numpy.ndarray
        BAND_COLUMNS [dB], then tone_freq_hz, tone_h1_db, tone_h2_db, tone_h3_db and
        ripple_line_db (TONE_COLUMNS).

    Examples
    --------
    >>> import numpy as np
    >>> from rom.physics.acoustics import psd
    >>> from rom.physics.bands import spectrum_columns
    >>> fs = 50_000.0
    >>> t = np.arange(10_000) / fs
    >>> x = 1e-5 * np.sin(2 * np.pi * 800.0 * t)[None, :].repeat(2, axis=0)  # m
    >>> p3 = 100.0 * np.sin(2 * np.pi * 500.0 * t)[None, :].repeat(2, axis=0)  # Pa
    >>> out = spectrum_columns(x, psd(p3, fs), fs, [500.0, 500.0], 100.0, [True, False])
    >>> len(out), out["tone_freq_hz"].round(1), out["ripple_line_db"].round(2)
    (32, array([800.,  nan]), array([27.72, 27.72]))
    """
    f, pxx = p3_psd
    levels = np.maximum(band_levels_db(f, pxx, transmission_loss_db), BAND_FLOOR_DB)
    out = {name: levels[:, j] for j, name in enumerate(BAND_COLUMNS)}
    se = np.asarray(self_excited, dtype=bool)
    f0 = np.where(se, fundamental_hz(x, fs_hz), np.nan)
    out["tone_freq_hz"] = f0
    for h in range(1, HARMONICS + 1):
        out[f"tone_h{h}_db"] = line_level_db(f, pxx, h * f0, transmission_loss_db)
    out["ripple_line_db"] = line_level_db(f, pxx, ripple_hz, transmission_loss_db)
    return out


__all__ = ["NOMINAL_HZ", "EXACT_HZ", "EDGES_HZ", "band_name", "BAND_COLUMNS", "BAND_FLOOR_DB",
           "TONE_COLUMNS", "HARMONICS", "band_index", "band_powers", "band_levels_db",
           "broadband_db", "line_level_db", "fundamental_hz", "spectrum_columns"]
