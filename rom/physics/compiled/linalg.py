"""In-place LU factorization and solve of one 5 x 5 system (no pivoting: the ROS2 matrix
I - gamma h J is diagonally dominant at the steps used), for the numba kernels."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy", inline="always")
def _lu5(w: np.ndarray) -> None:
    """In-place LU of W (5, 5) without pivoting: W = I - g h J is dominated by its diagonal
    for the steps used."""
    for k in range(4):
        inv = 1.0 / w[k, k]
        for i in range(k + 1, 5):
            lik = w[i, k] * inv
            w[i, k] = lik
            for j in range(k + 1, 5):
                w[i, j] -= lik * w[k, j]


@njit(cache=True, error_model="numpy", inline="always")
def _solve5(w: np.ndarray, b: np.ndarray) -> None:
    for i in range(1, 5):
        for j in range(i):
            b[i] -= w[i, j] * b[j]
    for i in range(4, -1, -1):
        for j in range(i + 1, 5):
            b[i] -= w[i, j] * b[j]
        b[i] /= w[i, i]


__all__: list[str] = []
