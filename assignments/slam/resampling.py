"""Student stub: the low-variance resampler (report II.B.2.c, Algorithm 2), O(N).

Run it: ``mbot-lab check slam.resampling``; ``mbot-lab replay LOG --mode slam --student
slam.resampling`` (the whole filter with your resampler: RMSE against the log's truth; without
--student it runs the reference, to compare).
"""

from __future__ import annotations

import numpy as np

__all__ = ["low_variance_indices", "low_variance_resample"]


def low_variance_indices(weights: np.ndarray, rng: np.random.Generator, count: int | None = None) -> np.ndarray:
    """(M,) indices of the particles kept, M = count (default len(weights)).

    Normalise the weights (they need not sum to 1), c = their cumulative sum with c_{N−1} set to
    exactly 1 (round-off). Draw ONE r = rng.uniform(0, 1/M) (the reference's draw: the same seed
    gives the same indices); the pointers u_m = r + m/M (m = 0 … M−1) walk along c; particle i is
    kept once for every pointer in [c_{i−1}, c_i) (np.searchsorted(c, u, side="right")). Raise
    ValueError when a weight is negative or the sum is not finite or not positive.
    """
    raise NotImplementedError


def low_variance_resample(particles: np.ndarray, weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The (N, 3) particles selected by low_variance_indices(weights, rng) (M = N), a new array."""
    raise NotImplementedError
