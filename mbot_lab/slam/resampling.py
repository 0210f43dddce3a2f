"""The low-variance resampler of the report (II.B.2.c, Algorithm 2), O(N).

With normalised weights w (N,) and one uniform draw r ~ U[0, 1/M), the M pointers
``u_m = r + m/M`` (m = 0 … M−1) walk once along the cumulative weights c; particle i is copied
once for every pointer in [c_{i−1}, c_i). Done with one cumsum and one searchsorted (the pointers
are sorted, so this is the single sweep of Algorithm 2).
"""

from __future__ import annotations

import numpy as np

__all__ = ["low_variance_indices", "low_variance_resample"]


def low_variance_indices(weights: np.ndarray, rng: np.random.Generator, count: int | None = None) -> np.ndarray:
    """(M,) int indices of the particles kept (M = count, default N); weights need not sum to 1.

    Raises ValueError when the weights are not finite and positive in sum.
    """
    weights = np.asarray(weights, dtype=float)
    m = weights.shape[0] if count is None else int(count)
    total = weights.sum()
    if not np.isfinite(total) or total <= 0 or np.any(weights < 0):
        raise ValueError("low-variance resampling needs finite, non-negative weights with a positive sum")
    cumulative = np.cumsum(weights / total)
    cumulative[-1] = 1.0  # guard against round-off leaving the last pointers past the end
    pointers = rng.uniform(0.0, 1.0 / m) + np.arange(m) / m
    return np.searchsorted(cumulative, pointers, side="right").clip(0, weights.shape[0] - 1)


def low_variance_resample(particles: np.ndarray, weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The (N, 3) particles drawn by Algorithm 2 (their weights are uniform afterwards)."""
    return np.asarray(particles)[low_variance_indices(weights, rng)]
