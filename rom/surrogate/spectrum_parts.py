"""The parts a 1/3-octave spectrum is built from, and how they add up.

A band's power is the tonal lines that fall in it plus a broadband remainder:
- a self-excited valve: the limit cycle's fundamental f0 and its harmonics 2 f0, 3 f0 (levels
  tone_h1..h3_db: the Welch bins within +-2 bins of each line, rom.physics.bands);
- a quiet valve: the ripple line at the pump's ripple frequency (ripple_line_db);
- the remainder of each band: its power minus the lines whose frequency it holds (floored at
  BAND_FLOOR_DB where a line's +-2 bins hold more than the band, at a band edge).
Composing spreads each line over its +-2 Welch bins as the Hann window does (the power of a
sinusoid between bins, |W(k - delta)|^2), puts each bin into the band that holds its centre
(the rule of the band levels) and adds the remainder; a broadband level then sums bands with
the background once (bands.broadband_db), as the proxies do. Round trip on the dataset: the
bands within 0.1 dB where the line dominates (tested)."""

from __future__ import annotations

from typing import cast

import numpy as np
import numpy.typing as npt
import pandas as pd

from rom.errors import InvalidOptionError
from rom.physics.acoustics import BACKGROUND_DB, WELCH_SEGMENT_S
from rom.physics.bands import BAND_COLUMNS, BAND_FLOOR_DB, NOMINAL_HZ, band_index, broadband_db

COCKPIT_BANDS_HZ = tuple(f for f in NOMINAL_HZ if 200 <= f <= 800)  # band_200_800_db's bands
LEVEL_TARGETS = (*BAND_COLUMNS, "band_200_800_db", "oaspl_proxy_db")
REMAINDER_COLUMNS = tuple(c.replace("toct_", "rest_") for c in BAND_COLUMNS)
TONAL_TARGETS = ("tone_freq_log10_ratio", "tone_h1_db", "tone_h2_db", "tone_h3_db",
                 *REMAINDER_COLUMNS)
QUIET_TARGETS = ("ripple_line_over_linear_db", *REMAINDER_COLUMNS)
N_BANDS = len(NOMINAL_HZ)


BIN_HZ = 1.0 / WELCH_SEGMENT_S  # the Welch resolution of the stored spectra
_OFFSETS = np.arange(-2, 3)  # a line's level is the power of its +-2 bins


def hann_line_weights(delta: npt.ArrayLike) -> np.ndarray:
    """(..., 5) share of a sinusoid's power in the bins -2..2 around the nearest one, for a
    frequency `delta` bins off it (|delta| <= 0.5): the Hann kernel |W(k - delta)|^2.

    Parameters
    ----------
    delta : float or array_like
        Offset of the line from its nearest bin [bins], |delta| <= 0.5.

    Returns
    -------
    numpy.ndarray
        Shape (..., 5): the weights of bins -2..2, summing to 1.

    Examples
    --------
    >>> from rom.surrogate.spectrum_parts import hann_line_weights
    >>> hann_line_weights(0.0).round(3).tolist()
    [0.0, 0.167, 0.667, 0.167, 0.0]
    """
    nu = _OFFSETS - np.asarray(delta, float)[..., None]
    w = 0.5 * np.sinc(nu) + 0.25 * np.sinc(nu - 1) + 0.25 * np.sinc(nu + 1)
    w = w * w
    return cast(np.ndarray, w / w.sum(axis=-1, keepdims=True))


def line_powers(freqs_hz: npt.ArrayLike, levels_db: npt.ArrayLike,
                bin_hz: float = BIN_HZ) -> np.ndarray:
    """(..., 27) power (10^(L/10)) of the lines (..., k) spread over the bands of their +-2
    bins; lines outside 25 Hz - 10 kHz or not finite add nothing.

    Parameters
    ----------
    freqs_hz : array_like
        Line frequencies [Hz], shape (..., k).
    levels_db : array_like
        Their levels [dB], shape (..., k).
    bin_hz : float
        The Welch bin width [Hz] (BIN_HZ: that of the stored spectra).

    Returns
    -------
    numpy.ndarray
        Shape (..., 27): power per 1/3-octave band, in 10^(L/10) units.

    Examples
    --------
    >>> import numpy as np
    >>> from rom.surrogate.spectrum_parts import line_powers
    >>> p = line_powers([600.0], [60.0])
    >>> p.shape, np.flatnonzero(p).tolist(), round(float(p.sum()))
    ((27,), [14], 1000000)
    """
    freqs = np.asarray(freqs_hz, dtype=float)
    ok = np.isfinite(freqs) & np.isfinite(levels_db)
    power = np.where(ok, 10 ** (np.where(ok, levels_db, 0.0) / 10), 0.0)
    pos = np.where(ok, freqs, -1e9) / bin_hz
    centre = np.round(pos)
    weights = hann_line_weights(pos - centre)  # (..., k, 5)
    idx = band_index(np.clip(centre[..., None] + _OFFSETS, -1, None) * bin_hz)  # (..., k, 5)
    out = np.zeros((*freqs.shape[:-1], N_BANDS))
    bands = np.arange(N_BANDS)
    for i in range(freqs.shape[-1]):
        for o in range(len(_OFFSETS)):
            out += (idx[..., i, o, None] == bands) * (power[..., i] * weights[..., i, o])[..., None]
    return out


REST_BELOW_DB = 20.0  # a remainder this far under its band's level changes it by <= 0.04 dB


def remainder_db(levels_db: npt.ArrayLike, freqs_hz: npt.ArrayLike,
                 line_levels_db: npt.ArrayLike) -> np.ndarray:
    """(..., 27) broadband remainder of band levels once the lines are taken out, but not
    below the band level - REST_BELOW_DB: under a line the remainder is noise of no
    consequence, and a regression target that jumps to the floor there would cost accuracy.

    Parameters
    ----------
    levels_db : array_like
        Band levels [dB], shape (..., 27).
    freqs_hz : array_like
        Line frequencies [Hz], shape (..., k).
    line_levels_db : array_like
        Line levels [dB], shape (..., k).

    Returns
    -------
    numpy.ndarray
        Shape (..., 27): the remainder per band [dB].

    Examples
    --------
    >>> import numpy as np
    >>> from rom.surrogate.spectrum_parts import compose_db, remainder_db
    >>> levels = compose_db(np.full(27, 40.0), [600.0], [80.0])  # an 80 dB line in the 630 Hz band
    >>> rest = remainder_db(levels, [600.0], [80.0])
    >>> round(float(rest[13]), 2), round(float(rest[14]), 2)  # under the line: level - 20 dB
    (40.0, 60.0)
    """
    levels = np.asarray(levels_db, float)
    rest = 10 ** (levels / 10) - line_powers(freqs_hz, line_levels_db)
    rest_db = 10 * np.log10(np.maximum(rest, 10 ** (BAND_FLOOR_DB / 10)))
    return cast(np.ndarray, np.maximum(rest_db, levels - REST_BELOW_DB))


LEVEL_RANGE_DB = (-100.0, 250.0)  # composed draws are clipped to it (a wild ensemble draw)


def compose_db(rest_db: npt.ArrayLike, freqs_hz: npt.ArrayLike,
               line_levels_db: npt.ArrayLike) -> np.ndarray:
    """(..., 27) band levels of a remainder plus lines (the inverse of remainder_db).

    Inputs are clipped to LEVEL_RANGE_DB; the levels are floored at BAND_FLOOR_DB.

    Parameters
    ----------
    rest_db : array_like
        The remainder per band [dB], shape (..., 27).
    freqs_hz : array_like
        Line frequencies [Hz], shape (..., k).
    line_levels_db : array_like
        Line levels [dB], shape (..., k).

    Returns
    -------
    numpy.ndarray
        Shape (..., 27): band levels [dB].

    Examples
    --------
    >>> import numpy as np
    >>> from rom.surrogate.spectrum_parts import compose_db
    >>> levels = compose_db(np.full(27, 40.0), [600.0], [80.0])
    >>> levels.round(1)[12:16].tolist()
    [40.0, 40.0, 80.0, 40.0]
    """
    rest = np.clip(np.asarray(rest_db, float), *LEVEL_RANGE_DB)
    lines = np.clip(np.asarray(line_levels_db, float), *LEVEL_RANGE_DB)
    power = 10 ** (rest / 10) + line_powers(freqs_hz, lines)
    return cast(np.ndarray, np.maximum(10 * np.log10(power), BAND_FLOOR_DB))


def band_nominals(lo_hz: float, hi_hz: float) -> tuple[float, ...]:
    """The nominal centres in [lo_hz, hi_hz]; a ValueError names the valid range when none.

    Parameters
    ----------
    lo_hz : float
        Lower end [Hz].
    hi_hz : float
        Upper end [Hz].

    Returns
    -------
    tuple of float
        The 1/3-octave nominal centres in the range [Hz].

    Raises
    ------
    InvalidOptionError
        No centre lies in the range (it is a ValueError).

    Examples
    --------
    >>> from rom.surrogate.spectrum_parts import band_nominals
    >>> band_nominals(200, 800)
    (200, 250, 315, 400, 500, 630, 800)
    """
    sel = tuple(f for f in NOMINAL_HZ if lo_hz <= f <= hi_hz)
    if not sel:
        raise InvalidOptionError(f"band {lo_hz:g}-{hi_hz:g} Hz holds no 1/3-octave centre; "
                                 f"centres run {NOMINAL_HZ[0]}..{NOMINAL_HZ[-1]} Hz")
    return sel


def level_targets(levels_db: np.ndarray,
                  background_db: float = BACKGROUND_DB) -> dict[str, np.ndarray]:
    """LEVEL_TARGETS of band levels (..., 27): the bands, the cockpit band and the OASPL.

    Parameters
    ----------
    levels_db : numpy.ndarray
        Band levels [dB], shape (..., 27).
    background_db : float
        The background level B [dB], power-summed once into the broadband levels.

    Returns
    -------
    dict of str to numpy.ndarray
        Each band column (toct_*_db), band_200_800_db and oaspl_proxy_db [dB].

    Examples
    --------
    >>> import numpy as np
    >>> from rom.surrogate.spectrum_parts import level_targets
    >>> t = level_targets(np.full((1, 27), 40.0))
    >>> len(t), round(float(t["band_200_800_db"][0]), 2)
    (29, 49.03)
    """
    out = {c: levels_db[..., j] for j, c in enumerate(BAND_COLUMNS)}
    out["band_200_800_db"] = broadband_db(levels_db, background_db, COCKPIT_BANDS_HZ)
    out["oaspl_proxy_db"] = broadband_db(levels_db, background_db)
    return out


def band_levels(df: pd.DataFrame) -> np.ndarray:
    """The band-level columns (BAND_COLUMNS) of dataset rows, as an array.

    Parameters
    ----------
    df : pandas.DataFrame
        Rows with every toct_*_db column.

    Returns
    -------
    numpy.ndarray
        Shape (n, 27), float [dB].

    Examples
    --------
    >>> import pandas as pd
    >>> from rom.physics.bands import BAND_COLUMNS
    >>> from rom.surrogate.spectrum_parts import band_levels
    >>> band_levels(pd.DataFrame({c: [40.0] for c in BAND_COLUMNS})).shape
    (1, 27)
    """
    return df[list(BAND_COLUMNS)].to_numpy(float)


def harmonic_freqs(f0_hz: npt.ArrayLike) -> np.ndarray:
    """(..., 3): f0, 2 f0, 3 f0.

    Parameters
    ----------
    f0_hz : float or array_like
        Fundamental frequencies [Hz].

    Returns
    -------
    numpy.ndarray
        Shape (..., 3) [Hz].

    Examples
    --------
    >>> from rom.surrogate.spectrum_parts import harmonic_freqs
    >>> harmonic_freqs(500.0).tolist()
    [500.0, 1000.0, 1500.0]
    """
    return cast(np.ndarray, np.asarray(f0_hz, float)[..., None] * np.arange(1, 4))


def tonal_targets(df: pd.DataFrame, f0_ref_log10_hz: float | np.ndarray = 0.0) -> np.ndarray:
    """TONAL_TARGETS of self-excited dataset rows (n, 31); the fundamental as log10 f0 minus
    a reference (the short limit-cycle run's, rom.surrogate.released).

    Parameters
    ----------
    df : pandas.DataFrame
        Rows with tone_freq_hz, tone_h1_db..tone_h3_db and the band columns.
    f0_ref_log10_hz : float or array_like
        The reference log10 f0 [log10 Hz] subtracted (per row when an array).

    Returns
    -------
    numpy.ndarray
        Shape (n, 31): the log10 frequency ratio, the three line levels [dB] and the
        remainder per band [dB].

    Examples
    --------
    >>> import pandas as pd
    >>> from rom.physics.bands import BAND_COLUMNS
    >>> from rom.surrogate.spectrum_parts import compose_tonal, tonal_targets
    >>> df = pd.DataFrame({"tone_freq_hz": [500.0], "tone_h1_db": [80.0], "tone_h2_db": [60.0],
    ...                    "tone_h3_db": [50.0], **{c: [40.0] for c in BAND_COLUMNS}})
    >>> y = tonal_targets(df)
    >>> y.shape, round(float(y[0, 0]), 3)
    ((1, 31), 2.699)
    """
    f0 = df["tone_freq_hz"].to_numpy(float)
    lines = df[["tone_h1_db", "tone_h2_db", "tone_h3_db"]].to_numpy(float)
    rest = remainder_db(band_levels(df), harmonic_freqs(f0), lines)
    return np.column_stack([np.log10(f0) - f0_ref_log10_hz, lines, rest])


def quiet_targets(df: pd.DataFrame, line_ref_db: float | np.ndarray = 0.0) -> np.ndarray:
    """QUIET_TARGETS of dataset rows that do not oscillate by themselves (n, 28); the ripple
    line minus a reference (the linear forced response's, rom.physics.ripple).

    Parameters
    ----------
    df : pandas.DataFrame
        Rows with ripple_line_db, ripple_freq_hz and the band columns.
    line_ref_db : float or array_like
        The reference level [dB] subtracted from the ripple line (per row when an array).

    Returns
    -------
    numpy.ndarray
        Shape (n, 28): the ripple line over the reference [dB], then the remainder per band
        [dB].

    Examples
    --------
    >>> import pandas as pd
    >>> from rom.physics.bands import BAND_COLUMNS
    >>> from rom.surrogate.spectrum_parts import quiet_targets
    >>> df = pd.DataFrame({"ripple_line_db": [70.0], "ripple_freq_hz": [600.0],
    ...                    **{c: [40.0] for c in BAND_COLUMNS}})
    >>> y = quiet_targets(df, line_ref_db=65.0)
    >>> y.shape, float(y[0, 0])
    ((1, 28), 5.0)
    """
    line = df["ripple_line_db"].to_numpy(float)
    rest = remainder_db(band_levels(df), df["ripple_freq_hz"].to_numpy(float)[:, None],
                        line[:, None])
    return np.column_stack([line - line_ref_db, rest])


def compose_tonal(y: np.ndarray, f0_ref_log10_hz: float | np.ndarray = 0.0) -> np.ndarray:
    """Band levels (..., 27) of TONAL_TARGETS values (..., 31).

    Parameters
    ----------
    y : numpy.ndarray
        TONAL_TARGETS values, shape (..., 31).
    f0_ref_log10_hz : float or array_like
        The reference log10 f0 [log10 Hz] added back (f0 clipped to 1 Hz - 100 kHz).

    Returns
    -------
    numpy.ndarray
        Shape (..., 27): band levels [dB].

    Examples
    --------
    >>> import numpy as np
    >>> from rom.surrogate.spectrum_parts import compose_tonal
    >>> y = np.concatenate([[np.log10(500.0), 80.0, 60.0, 50.0], np.full(27, 40.0)])
    >>> float(compose_tonal(y).max().round(1))
    80.0
    """
    f0 = 10 ** np.clip(y[..., 0] + f0_ref_log10_hz, 0.0, 5.0)  # 1 Hz - 100 kHz
    return compose_db(y[..., 4:], harmonic_freqs(f0), y[..., 1:4])


def compose_quiet(y: np.ndarray, ripple_hz: npt.ArrayLike,
                  line_ref_db: npt.ArrayLike = 0.0) -> np.ndarray:
    """Band levels (..., 27) of QUIET_TARGETS values (..., 28) at ripple frequencies (n,).

    Parameters
    ----------
    y : numpy.ndarray
        QUIET_TARGETS values, shape (..., 28).
    ripple_hz : float or array_like
        The ripple frequency [Hz] of each row.
    line_ref_db : float or array_like
        The reference level [dB] added back to the ripple line.

    Returns
    -------
    numpy.ndarray
        Shape (..., 27): band levels [dB].

    Examples
    --------
    >>> import numpy as np
    >>> from rom.surrogate.spectrum_parts import compose_quiet
    >>> y = np.concatenate([[5.0], np.full(27, 40.0)])
    >>> float(compose_quiet(y, 600.0, line_ref_db=65.0)[14].round(1))
    70.0
    """
    f = np.broadcast_to(np.asarray(ripple_hz, float), y.shape[:-1])[..., None]
    return compose_db(y[..., 1:], f, y[..., :1] + np.asarray(line_ref_db)[..., None])


__all__ = ["COCKPIT_BANDS_HZ", "LEVEL_TARGETS", "REMAINDER_COLUMNS", "TONAL_TARGETS",
           "QUIET_TARGETS", "N_BANDS", "BIN_HZ", "hann_line_weights", "line_powers",
           "REST_BELOW_DB", "remainder_db", "LEVEL_RANGE_DB", "compose_db", "band_nominals",
           "level_targets", "band_levels", "harmonic_freqs", "tonal_targets", "quiet_targets",
           "compose_tonal", "compose_quiet"]
