"""What every integrator returns and starts from: `Run` (sampled states with a status per
design, never an exception for one design), the output times, the state at rest."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rom.physics.params import ModelParams


@dataclass
class Run:
    """Sampled states of n designs: t (T,), y (n, T, 5); status "ok" or a failure code."""

    t: np.ndarray
    y: np.ndarray
    status: np.ndarray
    message: np.ndarray
    steps: np.ndarray | None = None  # fast: mean steps per output sample, per design


def sample_times(t0: float, t1: float, fs_hz: float) -> np.ndarray:
    n = int(round((t1 - t0) * fs_hz)) + 1
    return t0 + np.arange(n) / fs_hz


def rest_state(p: ModelParams) -> np.ndarray:
    """Closed on the seat, at rest, all chambers at tank pressure: (n, 5)."""
    return np.stack([np.zeros(p.n), np.zeros(p.n), p.pt, p.pt, p.pt], axis=1)
