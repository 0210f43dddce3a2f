"""The Monte Carlo localization loop and its pose estimate (report II.B.2.c, eqs. 15–17).

One update, given the odometry poses at the previous and the current scan and the current scan:

    1. resample the posterior with the low-variance resampler (Algorithm 2),
    2. propagate every particle with the action model (eqs. 8–11),
    3. weigh it with the sensor model (log-weights),
    4. normalise: w_i = exp(ℓ_i − max ℓ) / Σ exp(ℓ_k − max ℓ).

Beyond the report (the building-scale preset), two of these steps can change:

* adaptive resampling (Grisetti et al. 2007, §IV-B): with ``resample_threshold`` r, step 1 runs
  only when the effective sample size N_eff = 1 / Σ w_i² is below r·N; otherwise every particle
  is its own parent and keeps its weight, w_i ← w_i · p(z | x_i) (ℓ_i plus log w_i in step 4).
  ``effective_size`` is N_eff of the current weights;
* a ``proposal`` handed to `update_with_proposal` (GMapping's improved proposal,
  `mbot_lab.slam.improved_proposal`) draws the particles and their weights η_i in place of
  steps 2–3; the particles it leaves to the motion model (a degenerate match) go through steps
  2–3 as usual.

The estimate is the weighted mean of the top 10 % of particles by weight (eqs. 15–17):

    x̂ = Σ w_i x_i / Σ w_i,   ŷ = Σ w_i y_i / Σ w_i,   θ̂ = atan2(Σ w_i sin θ_i, Σ w_i cos θ_i)

If every log-weight is −∞ or NaN (a scan that fits nowhere, a broken sensor model), the weights
are reset to uniform, a warning says so, and the filter carries on. When the robot did not move,
the particles and the estimate are left as they are (BotLab skips the update too).

Each step goes through the component modules handed in (`action_model`, `sensor_model`,
`resampling`), so a student's version of any of them plugs in.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from mbot_lab.geometry import wrap_angle
from mbot_lab.occupancy_grid import OccupancyGrid

if TYPE_CHECKING:  # the components come in as modules; these only name their parameter types
    from mbot_lab.slam.action_model import ActionParams
    from mbot_lab.slam.sensor_model import SensorParams

__all__ = ["FilterParams", "ParticleFilter", "estimate_pose", "normalize_log_weights",
           "uniform_free_particles"]


class DegenerateWeightsWarning(UserWarning):
    """Every particle weight was zero or NaN; the weights were reset to uniform."""


@dataclass(frozen=True)
class FilterParams:
    """Particle filter settings.

    Args:
        particles: N.
        top_fraction: share of the particles, by weight, in the estimate (eqs. 15–17).
        init_std: spread around a known start pose (x [m], y [m], θ [rad]).
        action, sensor: the action and sensor models' parameters (None: their defaults).
        resample_threshold: resample only when N_eff < resample_threshold · N (None: every update,
            the report's filter).
    """

    particles: int = 1000
    top_fraction: float = 0.1
    init_std: tuple[float, float, float] = (0.0, 0.0, 0.0)
    action: ActionParams | None = None
    sensor: SensorParams | None = None
    resample_threshold: float | None = None

    def __post_init__(self) -> None:
        if self.resample_threshold is not None and not 0.0 < self.resample_threshold <= 1.0:
            raise ValueError(f"the resampling threshold is a share of the particles in (0, 1] "
                             f"(got {self.resample_threshold})")


def normalize_log_weights(log_weights: np.ndarray) -> tuple[np.ndarray, bool]:
    """(weights summing to 1, ok): ok is False when every log-weight was −∞/NaN (uniform returned)."""
    log_weights = np.asarray(log_weights, dtype=float)
    n = log_weights.shape[0]
    finite = np.isfinite(log_weights)
    if n == 0:
        return log_weights.copy(), True
    if not finite.any():
        return np.full(n, 1.0 / n), False
    shifted = np.where(finite, log_weights - log_weights[finite].max(), -np.inf)
    weights = np.exp(shifted)
    return weights / weights.sum(), True


def estimate_pose(particles: np.ndarray, weights: np.ndarray, top_fraction: float = 0.1) -> np.ndarray:
    """(3,) weighted mean of the top `top_fraction` particles by weight, circular mean for θ
    (eqs. 15–17). O(N) selection with argpartition."""
    particles = np.asarray(particles, dtype=float)
    weights = np.asarray(weights, dtype=float)
    n = particles.shape[0]
    k = max(1, int(np.ceil(top_fraction * n)))
    top = np.argpartition(-weights, k - 1)[:k] if k < n else np.arange(n)
    w = weights[top]
    if not np.isfinite(w).all() or w.sum() <= 0:
        w = np.ones(k)
    w = w / w.sum()
    p = particles[top]
    theta = np.arctan2(np.dot(w, np.sin(p[:, 2])), np.dot(w, np.cos(p[:, 2])))
    return np.array([np.dot(w, p[:, 0]), np.dot(w, p[:, 1]), wrap_angle(theta)])


def uniform_free_particles(grid: OccupancyGrid, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) particles spread uniformly over the grid's free cells (anywhere in a cell), θ uniform."""
    free_y, free_x = np.nonzero(grid.free)
    if free_x.size == 0:
        free_y, free_x = np.nonzero(~grid.occupied)
    pick = rng.integers(0, free_x.size, n)
    x = grid.origin_x + (free_x[pick] + rng.random(n)) * grid.meters_per_cell
    y = grid.origin_y + (free_y[pick] + rng.random(n)) * grid.meters_per_cell
    return np.column_stack((x, y, rng.uniform(-np.pi, np.pi, n)))


@dataclass
class ParticleFilter:
    """The particle set and the loop of one update.

    Args:
        action_model, sensor_model, resampling: the component modules (from a Registry).
        params: FilterParams.
        rng: every random draw (action noise, resampling, initialisation).
    """

    action_model: ModuleType
    sensor_model: ModuleType
    resampling: ModuleType
    params: FilterParams = field(default_factory=FilterParams)
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))

    def __post_init__(self) -> None:
        self.action_params = self.params.action or self.action_model.ActionParams()
        self.sensor_params = self.params.sensor or self.sensor_model.SensorParams()
        self.particles = np.zeros((self.params.particles, 3))
        self.parents = self.particles.copy()
        self.weights = np.full(self.params.particles, 1.0 / self.params.particles)
        self.pose = np.zeros(3)
        self.resets = 0
        self.resampled = True

    # -- initialisation ---------------------------------------------------------------------------

    def initialize_at(self, pose, std=None) -> None:
        """All particles at `pose` (3,), spread by Gaussian std (x, y, θ) (default params.init_std)."""
        std = np.asarray(self.params.init_std if std is None else std, dtype=float)
        n = self.params.particles
        self.particles = np.asarray(pose, dtype=float) + self.rng.standard_normal((n, 3)) * std
        self.particles[:, 2] = wrap_angle(self.particles[:, 2])
        self._reset_weights()
        self.pose = np.asarray(pose, dtype=float).copy()

    def initialize_uniform(self, grid: OccupancyGrid) -> None:
        """Particles uniform over the free space of `grid` (a start without a known pose)."""
        self.particles = uniform_free_particles(grid, self.params.particles, self.rng)
        self._reset_weights()
        self.pose = estimate_pose(self.particles, self.weights, 1.0)

    def _reset_weights(self) -> None:
        self.parents = self.particles.copy()
        self.weights = np.full(self.particles.shape[0], 1.0 / self.particles.shape[0])

    @property
    def effective_size(self) -> float:
        """N_eff of the current weights."""
        return self.effective_sample_size(self.weights)

    @staticmethod
    def effective_sample_size(weights: np.ndarray) -> float:
        """N_eff = 1 / Σ w_i² of weights that sum to 1 (N for uniform weights, 1 for one particle)."""
        weights = np.asarray(weights, dtype=float)
        return float(1.0 / np.dot(weights, weights))

    def _resample(self) -> tuple[np.ndarray, np.ndarray | float]:
        """(the parents, the log of their weights): resampled (uniform weights, log 0) unless
        N_eff is at or above the threshold (adaptive resampling, module docstring)."""
        threshold = self.params.resample_threshold
        self.resampled = (threshold is None
                          or self.effective_sample_size(self.weights) < threshold * self.weights.shape[0])
        if not self.resampled:
            with np.errstate(divide="ignore"):
                return self.particles, np.log(self.weights)
        kept = self.resampling.low_variance_resample(self.particles, self.weights, self.rng)
        return kept, 0.0

    # -- the loop ---------------------------------------------------------------------------------

    def update(self, prev_odometry, odometry, local_endpoints: np.ndarray | None, field) -> np.ndarray:
        """One filter update; returns the pose estimate (3,).

        Args:
            prev_odometry, odometry: (3,) odometry poses at the previous and the current scan.
            local_endpoints: (M, 2) the scan's beam endpoints in the robot frame at the scan pose
                (None: action model only, as in the ``action`` mode).
            field: the sensor model's prepared map (``sensor_model.build_field``).
        """
        return self.update_with_proposal(prev_odometry, odometry, local_endpoints, field, None)

    def update_with_proposal(self, prev_odometry, odometry, local_endpoints: np.ndarray | None, field,
                             proposal) -> np.ndarray:
        """`update` with the particles drawn by `proposal` in place of steps 2–3 (None: the action
        model and the sensor model, as `update`).

        Args:
            proposal: (parents (N, 3), rng) → an object with ``particles`` (N, 3), ``log_eta``
                (N,) and ``degenerate`` (N,) bool (`mbot_lab.slam.improved_proposal.Proposal`):
                the particles drawn and their log-weights, the degenerate ones to be moved by the
                action model and weighed by the sensor model instead.
        """
        if not self.action_model.robot_moved(prev_odometry, odometry, self.action_params):
            return self.pose
        kept, log_prior = self._resample()
        self.parents = kept
        if local_endpoints is None or field is None:
            self.particles = self.action_model.sample_action(kept, prev_odometry, odometry, self.rng,
                                                             self.action_params)
            self.weights = np.full(self.particles.shape[0], 1.0 / self.particles.shape[0])
            self.pose = estimate_pose(self.particles, self.weights, 1.0)
            return self.pose
        if proposal is None:
            self.particles = self.action_model.sample_action(kept, prev_odometry, odometry, self.rng,
                                                             self.action_params)
            log_weights = self.sensor_model.log_likelihood(self.particles, local_endpoints, field,
                                                           self.sensor_params)
        else:
            drawn = proposal(kept, self.rng)
            self.particles, log_weights = drawn.particles.copy(), drawn.log_eta.copy()
            plain = np.flatnonzero(drawn.degenerate)
            if plain.size:
                moved = self.action_model.sample_action(kept[plain], prev_odometry, odometry, self.rng,
                                                        self.action_params)
                self.particles[plain] = moved
                log_weights[plain] = self.sensor_model.log_likelihood(moved, local_endpoints, field,
                                                                      self.sensor_params)
        self.weights, ok = normalize_log_weights(log_prior + np.asarray(log_weights, dtype=float))
        if not ok:
            self.resets += 1
            warnings.warn("every particle weight was zero or NaN; weights reset to uniform",
                          DegenerateWeightsWarning, stacklevel=2)
        self.pose = estimate_pose(self.particles, self.weights, self.params.top_fraction)
        return self.pose
