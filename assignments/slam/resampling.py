"""Student stub: the low-variance resampler (report II.B.2.c, Algorithm 2), O(N)."""

from __future__ import annotations

import numpy as np

__all__ = ["low_variance_indices", "low_variance_resample"]


def low_variance_indices(weights: np.ndarray, rng: np.random.Generator, count: int | None = None) -> np.ndarray:
    """(M,) indices of the particles kept, M = count (default len(weights)).

    Draw ONE r ~ U[0, 1/M); the pointers u_m = r + m/M walk along the cumulative normalised
    weights; particle i is kept once for every pointer in [c_{i−1}, c_i). Raise ValueError when the
    weights are negative, not finite or sum to zero.
    """
    raise NotImplementedError


def low_variance_resample(particles: np.ndarray, weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The (N, 3) particles selected by low_variance_indices."""
    raise NotImplementedError
