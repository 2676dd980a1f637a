"""What the rig reads off a window of the sampled states, as a bench would: mean inlet
pressure, x peak-to-peak, the OASPL proxy and 1/3-octave bands of p3, and whether the spool
oscillates by itself while the ripple drives it.

Self-excitation under a ripple, spectrally: the forced response of a stable valve is lines at
the ripple frequency and its harmonics. The spool motion's power away from those lines (and
above 40 Hz, where the ramp's own drift of the equilibrium lies) is the part the valve makes
itself: a window is self-excited when that part's rms exceeds OSC_RMS_FRACTION of the stroke,
or when x swings over LOCKED_X_PP_FRACTION of it (a cycle locked onto the ripple hides its
lines under the ripple's). A peak-to-peak criterion alone mistakes the forced response for an
oscillation (the nominal's forced x_pp is ~0.1 mm at 2 % ripple)."""

from __future__ import annotations

import numpy as np
from scipy.signal import detrend

from rom.physics.acoustics import (
    BACKGROUND_DB,
    TRANSMISSION_LOSS_DB,
    a_weighting_db,
    psd,
    window_metrics,
)
from rom.physics.bands import BAND_COLUMNS, BAND_FLOOR_DB, band_levels_db, fundamental_hz

OSC_RMS_FRACTION = 0.01  # 1 % of the stroke rms away from the ripple lines: self-excited
# ... or a swing no forced response reaches (a cycle locked onto the ripple lines hides from
# the spectral test; the forced x_pp of the designs measured stays under 0.25 mm at 5 %)
LOCKED_X_PP_FRACTION = 0.4
RIPPLE_HALF_WIDTH_HZ = 45.0  # +-2 Welch bins of 20 Hz around each ripple harmonic, and Hann
RIPPLE_HARMONICS = 3
DRIFT_HZ = 40.0
SPECTROGRAM_MAX_HZ = 5000.0


def oscillation_rms(x, fs_hz: float, ripple_hz, x_psd=None) -> tuple[np.ndarray, np.ndarray]:
    """(rms [m] of x away from the ripple lines, its strongest frequency [Hz]) per design;
    x (n, T) [m], ripple_hz (n,) (0 or NaN: no ripple); x_psd: the PSD of the detrended x,
    when the caller has it.

    Parameters
    ----------
    x : array_like
        (n, T) spool positions [m].
    fs_hz : float
        Their sample rate [Hz].
    ripple_hz : array_like
        (n,) ripple frequency [Hz] per design; 0 or NaN: no ripple.
    x_psd : tuple of numpy.ndarray, optional
        (frequencies, PSD) of the linearly detrended x; default computed here.

    Returns
    -------
    rms : numpy.ndarray
        (n,) rms [m] of the motion above 40 Hz and away from the ripple's first three
        harmonics.
    peak : numpy.ndarray
        (n,) the frequency [Hz] of that motion's largest PSD bin.

    Examples
    --------
    >>> import numpy as np
    >>> from studies.rig.signals import oscillation_rms
    >>> t = np.arange(5000) / 50000.0
    >>> x = 1e-4 * np.sin(2 * np.pi * 300 * t)[None, :]
    >>> rms, peak = oscillation_rms(x, 50000.0, np.array([0.0]))
    >>> round(float(rms[0]) * 1e6, 1), float(peak[0])
    (70.7, 300.0)
    """
    f, pxx = psd(detrend(x, axis=-1, type="linear"), fs_hz) if x_psd is None else x_psd
    keep = f >= DRIFT_HZ
    r = np.nan_to_num(np.asarray(ripple_hz, dtype=float))[:, None]
    for k in range(1, RIPPLE_HARMONICS + 1):
        keep = keep & ((np.abs(f[None, :] - k * r) > RIPPLE_HALF_WIDTH_HZ) | (r <= 0))
    power = np.where(keep, pxx, 0.0)
    peak = f[np.argmax(power, axis=-1)]
    return np.sqrt(power.sum(axis=-1) * (f[1] - f[0])), peak


def window_figures(y, fs_hz: float, x_max, ripple_hz, ripple_on,
                   transmission_loss_db: float = TRANSMISSION_LOSS_DB,
                   background_db: float = BACKGROUND_DB
                   ) -> tuple[dict[str, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """The figures of one window of states y (n, T, 5) [SI]: p_in_mpa (mean p1), p_in_pp_mpa
    (its peak-to-peak), x_pp_mm,
    oaspl_proxy_db, band_200_800_db, the 27 toct_* bands, osc_rms_um and osc_freq_hz (the
    motion away from the ripple lines), tone_freq_hz (the largest line of the spool motion,
    refined: a limit cycle's fundamental), self_excited; and the A-weighted p3 PSD (the
    spectrogram's column) with its frequencies.

    Parameters
    ----------
    y : array_like
        (n, T, 5) states [SI]: x, its velocity, p1, p2, p3; a design with a non-finite sample
        gets NaN figures (self_excited False).
    fs_hz : float
        The sample rate [Hz].
    x_max : array_like
        (n,) the stroke [m].
    ripple_hz : array_like
        (n,) the ripple frequency [Hz].
    ripple_on : array_like of bool
        (n,) whether the ripple drives the design (its lines are left out of the motion).
    transmission_loss_db : float
        The housing's transmission loss [dB] taken off the p3 levels.
    background_db : float
        The background level [dB] of the OASPL proxy.

    Returns
    -------
    figures : dict of str to numpy.ndarray
        The figures above, (n,) each.
    spectrum : tuple of numpy.ndarray
        (frequencies [Hz] from 20 Hz to 5 kHz, (n, freqs) A-weighted p3 PSD [dB]).

    Examples
    --------
    >>> import numpy as np
    >>> from studies.rig.signals import window_figures
    >>> y = np.zeros((1, 5000, 5))
    >>> y[0, :, 0] = 1e-3
    >>> figs, (f, spec) = window_figures(y, 50000.0, np.array([2e-3]), np.array([0.0]),
    ...                                  np.array([False]))
    >>> bool(figs["self_excited"][0]), float(figs["x_pp_mm"][0])
    (False, 0.0)
    """
    dead = ~np.isfinite(y).all(axis=(1, 2))  # a design whose run failed: NaN figures
    if dead.any():
        y = np.where(dead[:, None, None], 0.0, y)
    x, p2, p3 = y[:, :, 0], y[:, :, 3], y[:, :, 4]
    f, pxx = psd(p3, fs_hz)
    out = window_metrics(x, p2, p3, x_max, fs_hz, transmission_loss_db, background_db,
                         (f, pxx), p1=y[:, :, 2])
    x_psd = psd(detrend(x, axis=-1, type="linear"), fs_hz)  # one PSD of the motion for both
    osc, freq = oscillation_rms(x, fs_hz, np.where(ripple_on, ripple_hz, 0.0), x_psd)
    swing = x.max(axis=-1) - x.min(axis=-1)
    out.update({"p_in_mpa": out.pop("p_in_mean_mpa"), "osc_rms_um": osc * 1e6,
                "osc_freq_hz": freq,
                "tone_freq_hz": fundamental_hz(x, fs_hz, x_psd),
                "self_excited": (osc > OSC_RMS_FRACTION * x_max)
                | (swing > LOCKED_X_PP_FRACTION * x_max)})
    levels = np.maximum(band_levels_db(f, pxx, transmission_loss_db), BAND_FLOOR_DB)

    out.update({c: levels[:, j] for j, c in enumerate(BAND_COLUMNS)})
    if dead.any():
        for k, v in out.items():
            out[k] = np.where(dead, False, v) if v.dtype == bool else \
                np.where(dead, np.nan, v.astype(float))
    sel = (f >= 20) & (f <= SPECTROGRAM_MAX_HZ)
    with np.errstate(divide="ignore"):
        spec = 10 * np.log10(np.maximum(pxx[:, sel], 1e-30) / 20e-6**2) + a_weighting_db(f[sel]) \
            - transmission_loss_db
    return out, (f[sel], spec)


__all__ = ["OSC_RMS_FRACTION", "LOCKED_X_PP_FRACTION", "RIPPLE_HALF_WIDTH_HZ", "RIPPLE_HARMONICS",
           "DRIFT_HZ", "SPECTROGRAM_MAX_HZ", "oscillation_rms", "window_figures"]
