"""Student stub: the particle filter loop and its pose estimate (report II.B.2.c, eqs. 15–17)."""

from __future__ import annotations

import numpy as np

from mbot_lab.slam.occupancy_grid import OccupancyGrid
from mbot_lab.slam.particle_filter import FilterParams, ParticleFilter as _Reference

__all__ = ["FilterParams", "ParticleFilter", "estimate_pose", "normalize_log_weights",
           "uniform_free_particles"]


def normalize_log_weights(log_weights: np.ndarray) -> tuple[np.ndarray, bool]:
    """(weights, ok): w_i = exp(ℓ_i − max ℓ) / Σ_k exp(ℓ_k − max ℓ) over the finite ℓ.

    If no log-weight is finite (all −∞ or NaN) return uniform weights and ok = False.
    """
    raise NotImplementedError


def estimate_pose(particles: np.ndarray, weights: np.ndarray, top_fraction: float = 0.1) -> np.ndarray:
    """(3,) estimate from the top `top_fraction` of (N, 3) particles by weight (eqs. 15–17):
    x̂ = Σ w x / Σ w, ŷ = Σ w y / Σ w, θ̂ = atan2(Σ w sin θ, Σ w cos θ). Use np.argpartition."""
    raise NotImplementedError


def uniform_free_particles(grid: OccupancyGrid, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) particles uniform over the free cells of `grid` (log-odds < 0), θ uniform in [−π, π)."""
    raise NotImplementedError


class ParticleFilter(_Reference):
    """The loop of one update; same constructor as the reference
    (action_model, sensor_model, resampling, params, rng).

    update(prev_odometry, odometry, local_endpoints, field):
        if the robot did not move: return the current pose;
        1. resample (resampling.low_variance_resample), keep the result as self.parents;
        2. propagate with action_model.sample_action;
        3. weigh: sensor_model.log_likelihood (skip when local_endpoints is None: uniform weights);
        4. normalise (normalize_log_weights); on ok = False count self.resets and warn;
        5. self.pose = estimate_pose(...); return it.
    """

    def update(self, prev_odometry, odometry, local_endpoints, field) -> np.ndarray:
        raise NotImplementedError
