"""Nonlinear surrogate inputs (`released`): two short runs released from the stroke limit for
the designs near the stability boundary, where hard excitation lives (docs/physics.md, "Coexisting
attractors"). The linear features cannot tell a design that rests on its equilibrium from one
that chatters on a full-stroke orbit; 80 ms of the nonlinear model can, and its noise level
is close to the big orbit's.

For designs with 0 < linear margin < RELEASED_BAND (others: zeros), each run 80 ms from
x = X, v = 0, the equilibrium pressures:
- ripple off: x peak-to-peak of the last 5 ms / X, and its log ratio to the 5 ms before
  (sustained or decaying);
- ripple on: the same two, and the OASPL and 200-800 Hz proxies over its last 40 ms
  ((level - 60 dB) / 10).
Cost: about 1.2 ms per design in the band (both runs, two threads), nothing outside it.

With `spectral` (the `limit_cycle` inputs of the spectrum model, rom.surrogate.spectrum) the
ripple-on run also covers the self-excited side (margin < RELEASED_BAND): a linearly unstable
valve is on its limit cycle within it, and SPECTRAL_FEATURES read that cycle: its fundamental
(log10 kHz) and the 1/3-octave band levels of its last 40 ms ((level - 60 dB) / 10). 80 ms from
the stroke limit puts the 200-800 Hz band of the 0.2 s run from rest within 1.2 dB RMSE on the
self-excited holdout (0.5 dB at p90); 40-50 ms runs do not settle (2.4-3.7 dB)."""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

import numpy as np

from rom.physics.acoustics import (
    BACKGROUND_DB,
    BAND_200_800_HZ,
    OASPL_BAND_HZ,
    SAMPLE_RATE_HZ,
    TRANSMISSION_LOSS_DB,
    band_level_db,
    psd,
)
from rom.physics.attractors import released_state
from rom.physics.bands import BAND_FLOOR_DB, NOMINAL_HZ, band_levels_db, fundamental_hz
from rom.physics.params import ModelParams
from rom.physics.stability import LinearBatch

if TYPE_CHECKING:
    from rom.physics.equilibrium import EquilibriumBatch

RELEASED_FEATURES = ("released_sustain_off", "released_decay_off", "released_sustain_on",
                     "released_decay_on", "released_oaspl_on", "released_band_on")
RELEASED_BAND = 0.1  # linear margin above which no hard excitation was ever seen (0.05)
RELEASED_RUN_S = 0.08
SPECTRAL_FEATURES = ("released_f0_log_khz",
                     *(f"released_toct_{f:g}hz".replace(".", "p") for f in NOMINAL_HZ))


def released_view(feats: dict[str, np.ndarray], margin: np.ndarray) -> dict[str, np.ndarray]:
    """The `released` inputs from `spectral` ones (the same runs, design by design): the
    ripple-on columns zeroed where the released inputs never run it (margin <= 0).

    Parameters
    ----------
    feats : dict of str to numpy.ndarray
        Feature columns with the spectral inputs (`released_features(..., spectral=True)`).
    margin : numpy.ndarray
        The linear stability margin of each design [-].

    Returns
    -------
    dict of str to numpy.ndarray
        A copy of `feats` with the ``released_*_on`` columns 0 where margin <= 0 (or NaN).

    Examples
    --------
    >>> import numpy as np
    >>> from rom.surrogate.released import RELEASED_FEATURES, released_view
    >>> feats = {k: np.ones(2) for k in RELEASED_FEATURES}
    >>> released_view(feats, np.array([-0.05, 0.05]))["released_band_on"].tolist()
    [0.0, 1.0]
    """
    out = dict(feats)
    quiet = ~(np.asarray(margin) > 0)
    for k in RELEASED_FEATURES:
        if k.endswith("_on"):
            out[k] = np.where(quiet, 0.0, feats[k])
    return out


def swing_features(x: np.ndarray, t: np.ndarray, t_end: float, x_max: float | np.ndarray,
                   fs_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """(sustain, decay) of runs ending at t_end from their recorded x (n, T) at times t:
    x peak-to-peak of the last 5 ms / X, and the log ratio of it to the 5 ms before.

    Parameters
    ----------
    x : numpy.ndarray
        Recorded poppet positions [m], shape (n, T).
    t : numpy.ndarray
        Their times [s], shape (T,).
    t_end : float
        End of the runs [s].
    x_max : float or numpy.ndarray
        The stroke limit X [m] (per design).
    fs_hz : float
        The sample rate of the record [Hz].

    Returns
    -------
    sustain : numpy.ndarray
        Peak-to-peak / X over the last 5 ms, shape (n,).
    decay : numpy.ndarray
        log((sustain + 1e-4) / (the 5 ms before + 1e-4)): near 0 sustained, negative decaying.

    Examples
    --------
    >>> import numpy as np
    >>> from rom.surrogate.released import swing_features
    >>> t = np.arange(0.0, 0.08, 2e-5)
    >>> x = 1e-4 * np.sin(2 * np.pi * 500 * t)[None, :]  # 0.2 mm peak-to-peak, 1 mm stroke
    >>> sustain, decay = swing_features(x, t, 0.08, 1e-3, 50_000.0)
    >>> round(float(sustain[0]), 3), round(float(decay[0]), 3)
    (0.2, 0.0)
    """
    late, recent = (int(np.searchsorted(t, t_end - w - 0.5 / fs_hz)) for w in (0.005, 0.01))
    a_late = x[:, late:].max(axis=1) - x[:, late:].min(axis=1)
    a_prev = x[:, recent:late].max(axis=1) - x[:, recent:late].min(axis=1)
    return a_late / x_max, np.log((a_late / x_max + 1e-4) / (a_prev / x_max + 1e-4))


def level_features(p3_psd: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(oaspl, band) inputs of the ripple-on runs from the PSD of their p3 tail: the OASPL and
    200-800 Hz proxies (window_metrics' own), (level - 60 dB) / 10.

    Parameters
    ----------
    p3_psd : tuple of (numpy.ndarray, numpy.ndarray)
        (frequencies [Hz], PSD (n, F) [Pa^2/Hz]) of the return-chamber pressure p3, as
        ``rom.physics.acoustics.psd`` gives.

    Returns
    -------
    oaspl : numpy.ndarray
        (OASPL proxy [dB] - 60) / 10, shape (n,).
    band : numpy.ndarray
        (200-800 Hz proxy [dB] - 60) / 10, shape (n,).

    Examples
    --------
    >>> import numpy as np
    >>> from rom.physics.acoustics import psd
    >>> from rom.surrogate.released import level_features
    >>> t = np.arange(0.0, 0.04, 2e-5)
    >>> oaspl, band = level_features(psd(1e4 * np.sin(2 * np.pi * 500 * t)[None, :], 50_000.0))
    >>> bool(np.isclose(oaspl, band).all())  # a 500 Hz tone: all of it in the band
    True
    """
    return cast("tuple[np.ndarray, np.ndarray]", tuple(
        (band_level_db(*p3_psd, band, TRANSMISSION_LOSS_DB, BACKGROUND_DB) - 60.0)
        / 10.0 for band in (OASPL_BAND_HZ, BAND_200_800_HZ)))


RUN_CHUNK = 64  # designs per kernel call: their recorded runs stay small (10 MB), not GBs


def released_features(p: ModelParams, lin: LinearBatch,
                      spectral: bool = False) -> dict[str, np.ndarray]:
    """The RELEASED_FEATURES columns of designs `p` (zeros outside the margin band), with
    `spectral` also the SPECTRAL_FEATURES (the ripple-on run then covers margin < 0 too).

    Parameters
    ----------
    p : ModelParams
        The designs' model parameters (``rom.batch.prepare(...).params``).
    lin : LinearBatch
        Their linearization (``rom.physics.stability.linearize(p)``).
    spectral : bool
        Also the SPECTRAL_FEATURES, the ripple-on run extended to margin < RELEASED_BAND.

    Returns
    -------
    dict of str to numpy.ndarray
        Each feature column, shape (n,); 0 for a design outside the band, without
        equilibrium, or whose run diverged.

    Examples
    --------
    A design well inside the stable side (margin above RELEASED_BAND) runs nothing:

    >>> from rom import Design
    >>> from rom.batch import design_columns, prepare
    >>> from rom.physics.stability import linearize
    >>> from rom.surrogate.released import released_features
    >>> p = prepare(design_columns([Design(flow_lpm=9.0)])).params
    >>> sorted({float(v[0]) for v in released_features(p, linearize(p)).values()})
    [0.0]
    """
    out = _zeros(p.n, spectral)
    near = np.flatnonzero(lin.eq.converged & (lin.margin < RELEASED_BAND)
                          & ((lin.margin > 0) | spectral))
    for s in range(0, len(near), RUN_CHUNK):
        rows = near[s:s + RUN_CHUNK]
        for k, v in _runs(p.take(rows), lin.margin[rows], lin.eq.take(rows), spectral).items():
            out[k][rows] = v
    return _finite(out)


def _runs(p: ModelParams, margin: np.ndarray, eq: EquilibriumBatch,
          spectral: bool) -> dict[str, np.ndarray]:
    """released_features() of designs that all lie in the band (0 < margin < RELEASED_BAND,
    or below it with `spectral`): both runs of every design in one kernel call (a single
    query's two runs in parallel); recording from the ripple-on run's start changes no sample
    of the other."""
    from rom.solvers import integrate_fast

    out = _zeros(p.n, spectral)
    t1, fs = RELEASED_RUN_S, SAMPLE_RATE_HZ
    # run rows: a design's ripple-off run (margin > 0) next to its ripple-on run, so that
    # each thread's contiguous share of the rows holds both kinds (the ripple-on runs cost more)
    runs = np.where(margin > 0, 2, 1)
    idx = np.repeat(np.arange(p.n), runs)
    on_row = np.ones(len(idx), dtype=bool)
    on_row[(np.cumsum(runs) - runs)[runs == 2]] = False
    pr = p.take(idx)  # a copy: the ripple-off rows' eps is zeroed in place
    pr.eps[~on_row] = 0.0
    run = integrate_fast(pr, released_state(pr, eq.take(idx)), 0.0, t1, fs,
                         record_from=t1 - 0.04)
    for ripple in (False, True):
        band = idx[on_row == ripple]  # the designs of these runs, in order
        if not len(band):
            continue
        suffix = "on" if ripple else "off"
        k0 = int(np.searchsorted(run.t, t1 - (0.04 if ripple else 0.01) - 0.5 / fs))
        t, y = run.t[k0:], run.y[on_row == ripple, k0:]  # the recorded tail of these runs
        x = y[:, :, 0]
        out[f"released_sustain_{suffix}"][band], out[f"released_decay_{suffix}"][band] = \
            swing_features(x, t, t1, p.X[band], fs)
        if ripple:
            p3_psd: tuple[np.ndarray, np.ndarray] = psd(y[:, :, 4], fs)
            out["released_oaspl_on"][band], out["released_band_on"][band] = \
                level_features(p3_psd)
            if spectral:
                levels = np.maximum(band_levels_db(*p3_psd, TRANSMISSION_LOSS_DB),
                                    BAND_FLOOR_DB)
                for j, k in enumerate(SPECTRAL_FEATURES[1:]):
                    out[k][band] = (levels[:, j] - 60.0) / 10.0
                out["released_f0_log_khz"][band] = np.log10(fundamental_hz(x, fs) / 1e3)
    return out


def _zeros(n: int, spectral: bool) -> dict[str, np.ndarray]:
    return {k: np.zeros(n) for k in RELEASED_FEATURES + (SPECTRAL_FEATURES if spectral else ())}


def _finite(out: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    for v in out.values():
        v[~np.isfinite(v)] = 0.0  # a diverged run
    return out


__all__ = ["RELEASED_FEATURES", "RELEASED_BAND", "RELEASED_RUN_S", "SPECTRAL_FEATURES",
           "released_view", "swing_features", "level_features", "RUN_CHUNK", "released_features"]
