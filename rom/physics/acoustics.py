"""Acoustic and motion metrics of a simulated trajectory (docs/physics.md §5).

A-weighting per IEC 61672-1, Welch PSD (Hann, 50 % overlap), levels re 20 uPa minus the
fluid-to-air transmission loss, power-summed with the background level.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from typing import cast, overload

import numpy as np
import numpy.typing as npt
import scipy.fft
from scipy.signal import get_window

P_REF_PA = 20e-6
SAMPLE_RATE_HZ = 50_000.0  # the simulations' output rate (docs/physics.md §7.4)
TRANSMISSION_LOSS_DB = 100.0  # fluid-to-air constant of the proxies (docs/physics.md §5.3)
BACKGROUND_DB = 40.0  # the bench's pump-only background
OASPL_BAND_HZ = (20.0, 10_000.0)
# 1/3-octave bands 200..800 Hz: lower edge of the 200 Hz band, upper edge of the 800 Hz band.
BAND_200_800_HZ = (200.0 / 2 ** (1 / 6), 800.0 * 2 ** (1 / 6))
WELCH_SEGMENT_S = 0.05  # 20 Hz resolution


@overload
def a_weighting_db(f_hz: float) -> np.float64: ...


@overload
def a_weighting_db(f_hz: np.ndarray | Sequence[float]) -> npt.NDArray[np.float64]: ...


def a_weighting_db(f_hz: npt.ArrayLike) -> npt.NDArray[np.float64] | np.float64:
    """A-weighting A(f) [dB] = 20 log10 R_A(f) + 2.00 (IEC 61672-1).

    Parameters
    ----------
    f_hz : float or array_like
        Frequencies [Hz], any shape; 0 Hz gives -inf.

    Returns
    -------
    numpy.ndarray or float
        A(f) [dB], the shape of `f_hz` (0 dB at 1 kHz).

    Examples
    --------
    >>> from rom.physics.acoustics import a_weighting_db
    >>> a_weighting_db([100.0, 1000.0]).round(2)
    array([-19.14,   0.  ])
    """
    f2 = np.asarray(f_hz, dtype=float) ** 2
    with np.errstate(divide="ignore"):
        ra = (12194.0**2 * f2**2) / ((f2 + 20.6**2) * np.sqrt((f2 + 107.7**2) * (f2 + 737.9**2))
                                     * (f2 + 12194.0**2))
        return cast("npt.NDArray[np.float64] | np.float64", 20 * np.log10(ra) + 2.00)


def psd(signal: npt.ArrayLike, fs_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided Welch PSD [unit^2/Hz] of the fluctuation (mean removed), along the last axis:
    exactly scipy.signal.welch(window="hann", nperseg=WELCH_SEGMENT_S fs, noverlap=nperseg//2,
    detrend="constant", scaling="density") (tested), done directly: scipy's general path costs
    5x more on a batch.

    Parameters
    ----------
    signal : array_like
        Samples along the last axis (e.g. (n, samples) pressures [Pa]); the segment is
        shortened to the signal when the signal is shorter than WELCH_SEGMENT_S.
    fs_hz : float
        Sample rate [Hz].

    Returns
    -------
    f : numpy.ndarray
        Frequencies [Hz] of the bins, 0 to fs_hz / 2 (resolution 1 / WELCH_SEGMENT_S = 20 Hz).
    pxx : numpy.ndarray
        PSD [unit^2/Hz], the leading shape of `signal` with the bins on the last axis.

    Examples
    --------
    >>> import numpy as np
    >>> from rom.physics.acoustics import psd
    >>> fs = 50_000.0
    >>> p3 = 100.0 * np.sin(2 * np.pi * 500.0 * np.arange(10_000) / fs)[None, :]  # Pa
    >>> f, pxx = psd(p3, fs)
    >>> pxx.shape, float(f[1]), float(f[pxx[0].argmax()])
    ((1, 1251), 20.0, 500.0)
    """
    x = np.asarray(signal, dtype=float)
    nper = min(int(round(WELCH_SEGMENT_S * fs_hz)), x.shape[-1])
    step = nper - nper // 2
    n_seg = (x.shape[-1] - nper) // step + 1
    win, win_spec, norm = _hann(nper, fs_hz)
    seg = np.lib.stride_tricks.sliding_window_view(x, nper, axis=-1)[..., ::step, :][
        ..., :n_seg, :]  # (..., n_seg, nper), a view
    # detrend then window, by linearity: rfft((s - mean) w) = rfft(s w) - mean rfft(w)
    spec = scipy.fft.rfft(seg * win, axis=-1, workers=-1)
    spec -= seg.mean(axis=-1, keepdims=True) * win_spec
    pxx = (spec.real ** 2 + spec.imag ** 2) / norm
    pxx[..., 1:nper - nper // 2 if nper % 2 == 0 else None] *= 2  # one-sided (not DC, Nyquist)
    return np.fft.rfftfreq(nper, 1.0 / fs_hz), pxx.mean(axis=-2)


@lru_cache(maxsize=16)
def _hann(nper: int, fs_hz: float) -> tuple[np.ndarray, np.ndarray, float]:
    """The Welch window of psd(), its spectrum and the density normalization (cached: a
    single query's PSD otherwise spends half its time building them)."""
    win = get_window("hann", nper)
    for a in (win, spec := scipy.fft.rfft(win)):
        a.flags.writeable = False
    return win, spec, fs_hz * (win * win).sum()


def parseval_ratio(signal: np.ndarray | Sequence[float], fs_hz: float) -> np.ndarray:
    """sum(PSD) df / variance: 1 for a PSD that holds the signal's power.

    Parameters
    ----------
    signal : array_like
        Samples along the last axis.
    fs_hz : float
        Sample rate [Hz].

    Returns
    -------
    numpy.ndarray
        The ratio per signal (the leading shape of `signal`).

    Examples
    --------
    >>> import numpy as np
    >>> from rom.physics.acoustics import parseval_ratio
    >>> fs = 50_000.0
    >>> x = np.sin(2 * np.pi * 500.0 * np.arange(10_000) / fs)[None, :]
    >>> parseval_ratio(x, fs).round(3)
    array([1.])
    """
    f, pxx = psd(signal, fs_hz)
    return cast(np.ndarray, pxx.sum(axis=-1) * (f[1] - f[0]) / np.var(signal, axis=-1))


def band_level_db(f: np.ndarray, pxx: np.ndarray, band_hz: Sequence[float],
                  transmission_loss_db: float, background_db: float,
                  weighted: bool = True) -> np.ndarray:
    """A-weighted level [dB re 20 uPa] of a pressure PSD [Pa^2/Hz] over band_hz, minus the
    transmission loss, power-summed with the background.

    Parameters
    ----------
    f : numpy.ndarray
        Frequencies [Hz] of the PSD bins (as `psd` returns them).
    pxx : numpy.ndarray
        Pressure PSD [Pa^2/Hz], bins on the last axis.
    band_hz : tuple of float
        (low, high) edges [Hz] of the band, both included.
    transmission_loss_db : float
        Fluid-to-air transmission loss [dB] subtracted from the fluid-borne level.
    background_db : float
        Background level [dB] power-summed with the result.
    weighted : bool
        Apply the A-weighting (default); False sums the bins unweighted.

    Returns
    -------
    numpy.ndarray
        The level [dB], the leading shape of `pxx`; never below `background_db`.

    Examples
    --------
    >>> import numpy as np
    >>> from rom.physics.acoustics import OASPL_BAND_HZ, band_level_db, psd
    >>> fs = 50_000.0
    >>> p3 = 100.0 * np.sin(2 * np.pi * 500.0 * np.arange(10_000) / fs)[None, :]  # Pa
    >>> f, pxx = psd(p3, fs)
    >>> band_level_db(f, pxx, OASPL_BAND_HZ, 100.0, 40.0).round(2)
    array([40.25])
    """
    w: np.ndarray | float
    if f[0] == 0 and f[-1] == (len(f) - 1) * f[1]:  # psd()'s grid k df: bins, weights cached
        sel, w = _band_weights(float(f[1]), len(f), tuple(band_hz), weighted)
    else:
        sel = (f >= band_hz[0]) & (f <= band_hz[1])
        w = 10 ** (a_weighting_db(f[sel]) / 10) if weighted else 1.0
    power = (pxx[..., sel] * w).sum(axis=-1) * (f[1] - f[0])
    with np.errstate(divide="ignore"):
        level = 10 * np.log10(power / P_REF_PA**2) - transmission_loss_db
    return cast(np.ndarray, 10 * np.log10(10 ** (level / 10) + 10 ** (background_db / 10)))


@lru_cache(maxsize=64)
def _band_weights(df_hz: float, n_bins: int, band_hz: tuple[float, ...],
                  weighted: bool) -> tuple[np.ndarray, np.ndarray]:
    """The PSD bins of band_hz on the grid k df (k < n_bins) and their A-weights (cached)."""
    f = np.arange(n_bins) * df_hz
    sel = (f >= band_hz[0]) & (f <= band_hz[1])
    w = 10 ** (a_weighting_db(f[sel]) / 10) if weighted else np.ones(int(sel.sum()))
    for a in (sel, w):
        a.flags.writeable = False
    return sel, w


def count_impacts(x: np.ndarray, x_max: npt.ArrayLike) -> np.ndarray:
    """Contacts (entries into x < 0 or x > X) along the last axis; x_max broadcast [m].

    Parameters
    ----------
    x : numpy.ndarray
        Spool positions [m], (n, samples); a sample in contact at the start counts as one.
    x_max : float or array_like
        The stroke limit X [m], one per row of `x` (broadcast).

    Returns
    -------
    numpy.ndarray
        Number of contacts per row (int).

    Examples
    --------
    >>> import numpy as np
    >>> from rom.physics.acoustics import count_impacts
    >>> x = np.array([[0.1, -0.1, -0.2, 0.1, 0.2, 0.1, -0.3]]) * 1e-3
    >>> count_impacts(x, [0.15e-3])
    array([3])
    """
    contact = (x < 0) | (x > np.asarray(x_max)[..., None])
    return cast(np.ndarray, (contact[..., 1:] & ~contact[..., :-1]).sum(axis=-1) + contact[..., 0])


def window_metrics(x: np.ndarray, p2: np.ndarray, p3: np.ndarray, x_max: npt.ArrayLike,
                   fs_hz: float,
                   transmission_loss_db: float = TRANSMISSION_LOSS_DB,
                   background_db: float = BACKGROUND_DB,
                   p3_psd: tuple[np.ndarray, np.ndarray] | None = None,
                   p1: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Metrics over a sampled window; arrays (n, samples) in SI; returns columns of §4.
    p3_psd: psd(p3, fs_hz) when the caller has it already (it is not computed again);
    p1: the inlet pressure, for its time mean and peak-to-peak (what a bench's gauge and
    its pulsation transducer read).

    Parameters
    ----------
    x : numpy.ndarray
        Spool position [m], (n, samples).
    p2 : numpy.ndarray
        Spool-top chamber pressure [Pa], (n, samples).
    p3 : numpy.ndarray
        Return-chamber pressure [Pa], (n, samples): the source of the acoustic proxies.
    x_max : array_like
        Stroke limit [m] per row, for the impact count.
    fs_hz : float
        Sample rate [Hz].
    transmission_loss_db : float
        Fluid-to-air transmission loss [dB].
    background_db : float
        Background level [dB] power-summed with the proxies.
    p3_psd : tuple of numpy.ndarray, optional
        (f, pxx) = psd(p3, fs_hz), when already computed.
    p1 : numpy.ndarray, optional
        Inlet pressure [Pa], (n, samples); adds p_in_mean_mpa and p_in_pp_mpa.

    Returns
    -------
    dict of str to numpy.ndarray
        Per row: x_pp_mm, impacts, p2_rms_kpa, p3_rms_kpa, oaspl_proxy_db, band_200_800_db
        [dB(A)], peak_freq_hz (the largest p3 PSD bin from 20 Hz), and with `p1`
        p_in_mean_mpa and p_in_pp_mpa.

    Examples
    --------
    >>> import numpy as np
    >>> from rom.physics.acoustics import window_metrics
    >>> fs = 50_000.0
    >>> t = np.arange(10_000) / fs
    >>> x = (0.5 + 0.01 * np.sin(2 * np.pi * 500.0 * t))[None, :] * 1e-3  # m
    >>> p = (5e5 + 100.0 * np.sin(2 * np.pi * 500.0 * t))[None, :]  # Pa
    >>> m = window_metrics(x, p, p, [1e-3], fs)
    >>> m["impacts"], m["peak_freq_hz"], m["x_pp_mm"].round(3)
    (array([0]), array([500.]), array([0.02]))
    """
    f, pxx = psd(p3, fs_hz) if p3_psd is None else p3_psd
    audible = f >= OASPL_BAND_HZ[0]
    peak = f[audible][np.argmax(pxx[..., audible], axis=-1)]
    inlet = {} if p1 is None else {"p_in_mean_mpa": p1.mean(axis=-1) / 1e6,
                                   "p_in_pp_mpa": (p1.max(axis=-1) - p1.min(axis=-1)) / 1e6}
    return {**inlet,
        "x_pp_mm": (x.max(axis=-1) - x.min(axis=-1)) * 1e3,
        "impacts": count_impacts(x, x_max),
        "p2_rms_kpa": p2.std(axis=-1) / 1e3,
        "p3_rms_kpa": p3.std(axis=-1) / 1e3,
        "oaspl_proxy_db": band_level_db(f, pxx, OASPL_BAND_HZ, transmission_loss_db,
                                        background_db),
        "band_200_800_db": band_level_db(f, pxx, BAND_200_800_HZ, transmission_loss_db,
                                         background_db),
        "peak_freq_hz": peak,
    }


# Self-excitation: after the forced window the ripple is switched off and the run continues
# for FREE_RUN_S. A valve that oscillates by itself keeps oscillating; a stable one decays.
FREE_RUN_S = 0.05
_SEG_S = 0.01
MIN_FREE_RUN_S = 2 * _SEG_S  # early and late segments must not overlap
SELF_EXCITED_ZETA = 0.01  # decay slower than a 1 %-damped mode counts as sustained
SELF_EXCITED_FLOOR_M = 0.5e-6  # rms spool motion below this is a still valve


def self_excited(x_free: np.ndarray, fs_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Whether the motion x_free (n, samples) [m] of the ripple-free continuation is sustained.

    Apparent damping ratio zeta = -ln(rms_late / rms_early) / (2 pi f dt), with f from the
    zero crossings; self-excited when zeta < 1 % and the late rms is above 0.5 um.
    Returns (flag, zeta_free).

    Parameters
    ----------
    x_free : numpy.ndarray
        Spool position [m], (n, samples), of the free run; at least MIN_FREE_RUN_S long.
    fs_hz : float
        Sample rate [Hz].

    Returns
    -------
    flag : numpy.ndarray
        Boolean per row: the oscillation is sustained.
    zeta_free : numpy.ndarray
        The apparent damping ratio per row (1.0 where it is not finite).

    Examples
    --------
    >>> import numpy as np
    >>> from rom.physics.acoustics import self_excited
    >>> t = np.arange(2500) / 50_000.0  # the 0.05 s free run
    >>> x = 1e-5 * np.sin(2 * np.pi * 800.0 * t)
    >>> flag, zeta = self_excited(np.stack([x, x * np.exp(-200.0 * t)]), 50_000.0)
    >>> flag, float(zeta[1].round(3))
    (array([ True, False]), 0.072)
    """
    seg = int(round(_SEG_S * fs_hz))
    early, late = x_free[..., :seg], x_free[..., -seg:]
    rms_e = early.std(axis=-1)
    rms_l = late.std(axis=-1)
    c = x_free - x_free.mean(axis=-1, keepdims=True)
    crossings = (np.signbit(c[..., 1:]) != np.signbit(c[..., :-1])).sum(axis=-1)
    duration = x_free.shape[-1] / fs_hz
    f_est = np.maximum(crossings / (2 * duration), 1.0)
    dt = duration - _SEG_S
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = -np.log(rms_l / rms_e) / (2 * np.pi * f_est * dt)
    zeta = np.where(np.isfinite(zeta), zeta, 1.0)
    return (zeta < SELF_EXCITED_ZETA) & (rms_l > SELF_EXCITED_FLOOR_M), zeta


__all__ = ["P_REF_PA", "SAMPLE_RATE_HZ", "TRANSMISSION_LOSS_DB", "BACKGROUND_DB", "OASPL_BAND_HZ",
           "BAND_200_800_HZ", "WELCH_SEGMENT_S", "a_weighting_db", "psd", "parseval_ratio",
           "band_level_db", "count_impacts", "window_metrics", "FREE_RUN_S", "MIN_FREE_RUN_S",
           "SELF_EXCITED_ZETA", "SELF_EXCITED_FLOOR_M", "self_excited"]
