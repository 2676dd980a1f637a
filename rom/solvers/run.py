"""What every integrator returns and starts from: `Run` (sampled states with a status per
design, never an exception for one design), the output times, the state at rest."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rom.errors import InvalidOptionError
from rom.physics.params import ModelParams


@dataclass
class Run:
    """Sampled states of n designs: t (T,), y (n, T, 5); status "ok" or a failure code.

    Attributes
    ----------
    t : numpy.ndarray
        The recorded sample times, shape (T,) [s].
    y : numpy.ndarray
        The states at those times, shape (n, T, 5): x [m], v [m/s], p1, p2, p3 [Pa]; NaN for
        a design that failed.
    status : numpy.ndarray of str
        Per design: ``"ok"`` or a failure code (rom.status).
    message : numpy.ndarray of str
        Per design: ``""`` or what went wrong.
    steps : numpy.ndarray or None
        The fast integrator's mean number of steps per output sample, per design; None for
        the reference.

    Examples
    --------
    >>> import numpy as np
    >>> from rom.solvers import Run
    >>> run = Run(np.zeros(3), np.zeros((1, 3, 5)), np.array(["ok"], dtype=object),
    ...           np.array([""], dtype=object))
    >>> run.y.shape, run.steps
    ((1, 3, 5), None)
    """

    t: np.ndarray
    y: np.ndarray
    status: np.ndarray
    message: np.ndarray
    steps: np.ndarray | None = None  # fast: mean steps per output sample, per design


def sample_times(t0: float, t1: float, fs_hz: float) -> np.ndarray:
    """The output times of a run: t0, t0 + 1/fs_hz, ... up to t1 (rounded to a whole sample).

    Parameters
    ----------
    t0 : float
        Start of the run [s].
    t1 : float
        End of the run [s].
    fs_hz : float
        Sample rate [Hz].

    Returns
    -------
    numpy.ndarray
        ``round((t1 - t0) fs_hz) + 1`` times [s].

    Examples
    --------
    >>> from rom.solvers import sample_times
    >>> sample_times(0.0, 0.001, 5000.0)
    array([0.    , 0.0002, 0.0004, 0.0006, 0.0008, 0.001 ])
    """
    n = int(round((t1 - t0) * fs_hz)) + 1
    return t0 + np.arange(n) / fs_hz


def recorded_samples(t0: float, t1: float, fs_hz: float, record_from: float | None
                     ) -> tuple[NDArray[np.float64], NDArray[np.bool_], int]:
    """(t, keep, first): the output times over [t0, t1], which of them are kept (from
    `record_from`, default t0) and the index of the first kept one. At least one sample is
    kept: a `record_from` that is not a number within [t0, t1] is an InvalidOptionError.

    Parameters
    ----------
    t0 : float
        Start of the run [s].
    t1 : float
        End of the run [s], > t0.
    fs_hz : float
        Sample rate [Hz], > 0.
    record_from : float or None
        The first time kept [s], within [t0, t1]; None keeps every sample.

    Returns
    -------
    t : numpy.ndarray
        Every output time over [t0, t1] [s].
    keep : numpy.ndarray of bool
        Which of them are recorded.
    first : int
        The index of the first recorded one.

    Raises
    ------
    InvalidOptionError
        t0, t1 or fs_hz not a finite number, t1 <= t0, fs_hz <= 0, or `record_from`
        outside the run.

    Examples
    --------
    >>> from rom.solvers.run import recorded_samples
    >>> t, keep, first = recorded_samples(0.0, 0.001, 10000.0, 0.0005)
    >>> len(t), int(keep.sum()), first
    (11, 6, 5)
    """
    for name, v in (("t0", t0), ("t1", t1), ("fs_hz", fs_hz)):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) \
                or not np.isfinite(v):
            raise InvalidOptionError(f"{name}={v!r} must be a finite number")
    if not t1 > t0 or not fs_hz > 0:
        raise InvalidOptionError(f"a run needs t1 > t0 and fs_hz > 0, got t0={t0!r}, "
                                 f"t1={t1!r}, fs_hz={fs_hz!r}")
    t = sample_times(float(t0), float(t1), float(fs_hz))
    start = t0 if record_from is None else record_from
    if (isinstance(start, bool) or not isinstance(start, (int, float, np.floating, np.integer))
            or not np.isfinite(start) or not t[0] - 0.5 / fs_hz <= start <= t[-1]):
        raise InvalidOptionError(f"record_from={record_from!r} must be a number of seconds "
                                 f"within the run [{t0:g}, {t[-1]:g}] s (at least one sample "
                                 "is recorded)")
    keep = t >= start - 0.5 / fs_hz
    return t, keep, int(np.argmax(keep))


def rest_state(p: ModelParams) -> np.ndarray:
    """Closed on the seat, at rest, all chambers at tank pressure: (n, 5).

    Parameters
    ----------
    p : ModelParams
        The SI parameters of n poppet designs.

    Returns
    -------
    numpy.ndarray
        Shape (n, 5): x = 0 [m], v = 0 [m/s], p1 = p2 = p3 = the tank pressure [Pa].

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.solvers import rest_state
    >>> rest_state(prepare(Design(), strict=True).params)
    array([[     0.,      0., 500000., 500000., 500000.]])
    """
    return np.stack([np.zeros(p.n), np.zeros(p.n), p.pt, p.pt, p.pt], axis=1)


__all__ = ["Run", "sample_times", "recorded_samples", "rest_state"]
