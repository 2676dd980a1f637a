"""The supply flow Qin(t) (docs/physics.md §2.3, our addition): a mean flow, constant (Q0) or a
piecewise-linear profile Q(t), with the pump/servo ripple on top,

    Qin(t) = Q(t) (1 + eps sin(2 pi f_r t)).

`FlowProfile` holds the profile of n designs as breakpoints (t_k, Q_k), the same number K
for every design; Q is constant before the first and after the last breakpoint. The opening
transient (a 1 ms ramp from zero), the rig's staircases, ramps and steps are profiles."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np
import numpy.typing as npt

from rom.errors import InvalidOptionError
from rom.physics.params import ModelParams

LPM = 1 / 60e3  # [m^3/s] per L/min


@dataclass(frozen=True)
class FlowProfile:
    """Piecewise-linear mean supply flow of n designs: t (n, K) [s], q (n, K) [m^3/s].

    Calling the profile at a time t [s] gives Q(t) of every design [m^3/s], (n,).

    Attributes
    ----------
    t : numpy.ndarray
        Breakpoint times [s], (n, K), K >= 1, finite and non-decreasing along each row.
    q : numpy.ndarray
        Flows [m^3/s] at the breakpoints, (n, K), finite and >= 0.

    Raises
    ------
    InvalidOptionError
        `t` and `q` are not of one shape (n, K >= 1), are not finite, the times decrease, or
        a flow is negative.

    Examples
    --------
    >>> from rom.physics.supply import LPM, FlowProfile
    >>> ramp = FlowProfile.ramp([0.0], [7.0 * LPM], t_start_s=0.0, t_rise_s=1e-3)
    >>> ramp(0.5e-3) / LPM  # L/min, halfway up the ramp
    array([3.5])
    """

    t: np.ndarray
    q: np.ndarray

    def __post_init__(self) -> None:
        t, q = np.asarray(self.t, dtype=float), np.asarray(self.q, dtype=float)
        if t.ndim != 2 or t.shape != q.shape or t.shape[1] < 1:
            raise InvalidOptionError(f"a flow profile needs t and q of one shape (n, K >= 1), "
                                     f"got {t.shape} and {q.shape}")
        if not (np.isfinite(t).all() and np.isfinite(q).all()):
            raise InvalidOptionError("a flow profile's times and flows must be finite")
        if (np.diff(t, axis=1) < 0).any():
            raise InvalidOptionError("a flow profile's breakpoint times must not decrease")
        if (q < 0).any():
            raise InvalidOptionError(f"a flow profile's flows must be >= 0, got "
                                     f"{q.min() / LPM:g} L/min")
        object.__setattr__(self, "t", np.ascontiguousarray(t))
        object.__setattr__(self, "q", np.ascontiguousarray(q))

    @property
    def n(self) -> int:
        return int(self.t.shape[0])

    @classmethod
    def constant(cls, p: ModelParams) -> FlowProfile:
        """Q(t) = Q0 of each design: the steady supply.

        Parameters
        ----------
        p : ModelParams
            The designs (Q0).

        Returns
        -------
        FlowProfile
            One breakpoint per design, at t = 0.
        """
        return cls(np.zeros((p.n, 1)), np.asarray(p.Q0, dtype=float)[:, None])

    @classmethod
    def shared(cls, t_s: Sequence[float] | np.ndarray, q_m3_s: Sequence[float] | np.ndarray,
               n: int) -> FlowProfile:
        """One profile (breakpoints t_s [s], flows q_m3_s [m^3/s]) for all n designs.

        Parameters
        ----------
        t_s : array_like
            Breakpoint times [s], (K,).
        q_m3_s : array_like
            Flows [m^3/s] at the breakpoints, (K,).
        n : int
            Number of designs.

        Returns
        -------
        FlowProfile
            The same breakpoints for every design.
        """
        t = np.broadcast_to(np.asarray(t_s, dtype=float)[None], (n, len(t_s)))
        q = np.broadcast_to(np.asarray(q_m3_s, dtype=float)[None], (n, len(q_m3_s)))
        return cls(t.copy(), q.copy())

    @classmethod
    def ramp(cls, q_from: npt.ArrayLike, q_to: npt.ArrayLike, t_start_s: float,
             t_rise_s: float) -> FlowProfile:
        """Q from q_from (n,) to q_to (n,) [m^3/s] linearly over [t_start, t_start + t_rise].

        Parameters
        ----------
        q_from : array_like
            Flow [m^3/s] before the ramp, (n,) (broadcast against `q_to`).
        q_to : array_like
            Flow [m^3/s] after it, (n,).
        t_start_s : float
            Start of the ramp [s].
        t_rise_s : float
            Duration of the ramp [s].

        Returns
        -------
        FlowProfile
            Two breakpoints per design.
        """
        q_from, q_to = np.broadcast_arrays(np.asarray(q_from, dtype=float),
                                           np.asarray(q_to, dtype=float))
        n = q_from.shape[0]
        t = np.tile([t_start_s, t_start_s + t_rise_s], (n, 1))
        return cls(t, np.stack([q_from, q_to], axis=1))

    def take(self, idx: int | np.ndarray | slice) -> FlowProfile:
        """The profiles of designs `idx`.

        Parameters
        ----------
        idx : int array, bool mask or slice
            The designs to keep.

        Returns
        -------
        FlowProfile
            Their profiles.
        """
        return FlowProfile(self.t[idx], self.q[idx])

    def __call__(self, t: float) -> np.ndarray:
        """Q(t) of every design [m^3/s], (n,)."""
        return np.array([np.interp(t, ti, qi) for ti, qi in zip(self.t, self.q)])

    def breakpoints(self, i: int, t0: float, t1: float) -> np.ndarray:
        """Design i's breakpoint times inside (t0, t1), where Q(t) has a kink; one within
        round-off of an end (a run cut at the kink) is the end itself.

        Parameters
        ----------
        i : int
            Index of the design.
        t0 : float
            Start of the interval [s].
        t1 : float
            End of the interval [s].

        Returns
        -------
        numpy.ndarray
            The sorted, distinct breakpoint times [s] strictly inside the interval.
        """
        b = np.unique(self.t[i])
        eps = 1e-9 * max(1.0, abs(t0), abs(t1))
        return b[(b > t0 + eps) & (b < t1 - eps)]


def profile_for(p: ModelParams, profile: FlowProfile | None) -> FlowProfile:
    """`profile`, checked against the n designs of `p`, or the constant Q0 when None.

    Parameters
    ----------
    p : ModelParams
        The designs of the run.
    profile : FlowProfile or None
        A profile for exactly those designs, or None for the steady supply.

    Returns
    -------
    FlowProfile
        `profile`, or FlowProfile.constant(p).

    Raises
    ------
    InvalidOptionError
        `profile` is not a FlowProfile, or is for another number of designs.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.supply import LPM, profile_for
    >>> profile_for(prepare(Design()).params, None).q / LPM  # L/min
    array([[7.]])
    """
    if profile is None:
        return FlowProfile.constant(p)
    if not isinstance(profile, FlowProfile):
        raise InvalidOptionError(f"profile must be a rom.physics.supply.FlowProfile, got "
                                 f"{type(profile).__name__}")
    if profile.n != p.n:
        raise InvalidOptionError(f"the flow profile is for {profile.n} designs, the run has "
                                 f"{p.n}")
    return profile


def supply_flow(t: float | np.ndarray, p: ModelParams,
                mean: np.ndarray | float | None = None) -> np.ndarray | float:
    """Qin(t) = Q (1 + eps sin(2 pi f_r t)) [m^3/s], Q = `mean` (default Q0).

    Parameters
    ----------
    t : float
        Time [s].
    p : ModelParams
        The designs (Q0, eps, wr).
    mean : numpy.ndarray, optional
        The mean flow Q [m^3/s] per design (a profile's Q(t)); default Q0.

    Returns
    -------
    numpy.ndarray
        Supply flow Qin [m^3/s] per design.

    Examples
    --------
    >>> import numpy as np
    >>> from rom import Design
    >>> from rom.batch import prepare
    >>> from rom.physics.supply import supply_flow
    >>> p = prepare(Design(ripple_pct=2.0)).params
    >>> (supply_flow(np.pi / 2 / p.wr, p) / p.Q0).round(4)  # at the ripple's crest
    array([1.02])
    """
    q = p.Q0 if mean is None else mean
    return cast("np.ndarray | float", q * (1 + p.eps * np.sin(p.wr * t)))


__all__ = ["LPM", "FlowProfile", "profile_for", "supply_flow"]
