"""GMapping's improved proposal (Grisetti, Stachniss & Burgard 2007, "Improved Techniques for Grid
Mapping with Rao-Blackwellized Particle Filters", IEEE T-RO 23(1), §IV), vectorised.

The optimal proposal of particle i draws its pose from the scan's likelihood times the motion
prior (the paper's eq. 9),

    p(x_t | m, x_{t−1}^(i), z_t, u_t) ∝ p(z_t | m, x_t) · p(x_t | x_{t−1}^(i), u_t),

which is sharply peaked where the scan matches. It is approximated by a Gaussian (§IV-A):

1. predict x'^(i) = x_{t−1}^(i) ⊕ δ_t (δ_t the odometry step, in the robot frame);
2. find the scan matcher's optimum from there, x̂^(i) = argmax_x S(x) + log p(x | x'^(i)), with S
   the correlative matcher's score (`mbot_lab.slam.scan_matcher`) and p(x | x'^(i)) its motion
   prior, N(x'^(i), diag(σ_xy², σ_xy², σ_θ²)) of `prior_std`;
3. sample K poses x_j around x̂^(i) and weigh each by τ(x_j) = p(z_t | m, x_j) · p(x_j | x'^(i)),
   p(z_t | m, x) the filter's own sensor model; the Gaussian is (eqs. 13–15 there)

       μ^(i) = (1/η^(i)) Σ_j x_j · τ(x_j),
       Σ^(i) = (1/η^(i)) Σ_j τ(x_j) · (x_j − μ^(i)) (x_j − μ^(i))ᵀ,
       η^(i) = Σ_j τ(x_j);

4. draw x_t^(i) ~ N(μ^(i), Σ^(i)) and weigh it w_t^(i) = w_{t−1}^(i) · η^(i) (eq. 16 there).

With τ's Gaussian a density and the K poses a lattice of cell volume ΔV, η^(i) · ΔV is the
quadrature of ∫ p(z | m, x) p(x | x'^(i)) dx, the quantity the plain motion model estimates with
one sample (p(z | m, x^(i)) at x^(i) drawn from the motion model), so the two kinds of weights
are on one scale. The plain motion model is used where the match is degenerate: too few
endpoints, or a mean endpoint score at the optimum below `min_score` (the scan fits nowhere in
the window).

Two choices keep this fast enough for 1000 particles:

* the matcher's coarse window (`coarse_window`: S on every heading × cell translation) is
  computed once per scan, around the cloud's predicted mean (and once more over the matcher's
  wider window where an optimum lies on its edge or fits badly, `searched_window`); each particle's
  optimum is its own argmax of S + log prior over that window;
* particles whose predicted poses share a cell of (cluster_xy, cluster_xy, cluster_theta) share
  the optimum and the K sampled likelihoods (the prior, μ, Σ and η stay per particle).

Where the scan cannot see along a corridor (or across an open hall), S is flat in that direction
and the matcher's covariance over the coarse window (`olson_covariance`, Olson's estimate, prior
included) is wide along it: the sampled poses are laid out on the axes of that covariance,
``reach`` standard deviations out, so the Gaussian spans what the motion prior allows there
instead of collapsing onto the odometry's (possibly overshooting) prediction.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from mbot_lab.geometry import wrap_angle
from mbot_lab.slam.scan_matcher import (MatcherParams, log_prior, olson_covariance, prior_std, searched_window,
                                        subsample)
from mbot_lab.slam.sensor_model import ScoreField

__all__ = ["ProposalParams", "Proposal", "improved_proposal", "predict", "cluster_labels",
           "fit_gaussians"]


@dataclass(frozen=True)
class ProposalParams:
    """Settings of the improved proposal.

    Args:
        cluster_xy: [m] and cluster_theta [rad]: particles predicted into one cell of this size
            share the optimum and the sampled likelihoods.
        max_clusters: the cells are doubled until there are at most this many.
        lattice: sampled poses per axis (odd; K = lattice³).
        reach: half-width of the sampled set in standard deviations of the matcher's covariance.
        min_half_xy, max_half_xy: [m] bounds on the half-widths along x, y ...
        min_half_theta, max_half_theta: [rad] ... and θ.
        min_std_xy: [m], min_std_theta [rad]: floor added to Σ (a peak narrower than the
            lattice's spacing would give Σ = 0 and identical particles).
        min_score: a mean per-endpoint table value at the optimum below this is degenerate.
    """

    cluster_xy: float = 0.1
    cluster_theta: float = 0.05
    max_clusters: int = 16
    lattice: int = 5
    reach: float = 2.0
    min_half_xy: float = 0.05
    max_half_xy: float = 0.5
    min_half_theta: float = 0.02
    max_half_theta: float = 0.3
    min_std_xy: float = 0.005
    min_std_theta: float = 0.002
    min_score: float = -2.0

    def __post_init__(self) -> None:
        if self.lattice < 3 or self.lattice % 2 == 0:
            raise ValueError(f"the proposal's lattice must be odd and ≥ 3 (got {self.lattice})")


@dataclass(frozen=True)
class Proposal:
    """particles (N, 3) drawn from each particle's Gaussian; log_eta (N,) log η^(i) (+ log ΔV);
    degenerate (N,) bool: the match was degenerate, so the particle is left to the motion model
    (its row of `particles` is its prediction x'^(i) and its log_eta is NaN)."""

    particles: np.ndarray
    log_eta: np.ndarray
    degenerate: np.ndarray


def predict(parents: np.ndarray, step) -> np.ndarray:
    """(N, 3) x' = x ⊕ δ of (N, 3) poses `parents` and the robot-frame step δ = (dx, dy, dθ)."""
    c, s = np.cos(parents[:, 2]), np.sin(parents[:, 2])
    return np.column_stack((parents[:, 0] + c * step[0] - s * step[1],
                            parents[:, 1] + s * step[0] + c * step[1],
                            wrap_angle(parents[:, 2] + step[2])))


def cluster_labels(poses: np.ndarray, params: ProposalParams) -> tuple[np.ndarray, int]:
    """((N,) cluster of each of (N, 3) `poses`, C): the cells of (cluster_xy, cluster_xy,
    cluster_theta), doubled until C ≤ max_clusters. θ is binned about the first pose's heading,
    so a cloud across ±π is not split."""
    relative = wrap_angle(poses[:, 2] - poses[0, 2])
    scale = 1.0
    while True:
        keys = np.floor(np.column_stack((poses[:, 0] / params.cluster_xy, poses[:, 1] / params.cluster_xy,
                                         relative / params.cluster_theta)) / scale).astype(np.int64)
        _, labels = np.unique(keys, axis=0, return_inverse=True)
        count = int(labels.max()) + 1
        if count <= params.max_clusters:
            return labels.reshape(-1), count
        scale *= 2.0


def _lattice_poses(centres: np.ndarray, covariances: np.ndarray,
                   params: ProposalParams) -> tuple[np.ndarray, np.ndarray]:
    """((C, K, 3) poses on a lattice around each of (C, 3) `centres`, laid on the eigen-axes of the
    x–y block of each (C, 3, 3) covariance, `reach` standard deviations out; (C,) log ΔV)."""
    unit = np.linspace(-1.0, 1.0, params.lattice)
    grid = np.stack(np.meshgrid(unit, unit, unit, indexing="ij"), axis=-1).reshape(-1, 3)  # (K, 3)
    variances, axes = np.linalg.eigh(covariances[:, :2, :2])                                # (C, 2), (C, 2, 2)
    half_xy = np.clip(params.reach * np.sqrt(np.maximum(variances, 0.0)), params.min_half_xy,
                      params.max_half_xy)                                                  # (C, 2)
    half_theta = np.clip(params.reach * np.sqrt(np.maximum(covariances[:, 2, 2], 0.0)),
                         params.min_half_theta, params.max_half_theta)                     # (C,)
    along = grid[None, :, :2] * half_xy[:, None, :]                                        # (C, K, 2)
    xy = np.einsum("cij,ckj->cki", axes, along)
    poses = np.concatenate((centres[:, None, :2] + xy,
                            (centres[:, None, 2] + grid[None, :, 2] * half_theta[:, None])[..., None]),
                           axis=-1)
    spacing = 2.0 / (params.lattice - 1)
    log_volume = np.log(half_xy * spacing).sum(axis=1) + np.log(half_theta * spacing)
    return poses, log_volume


def _sub_cell(posterior: np.ndarray, best: np.ndarray, window) -> np.ndarray:
    """(C, 3) offsets of the peaks of the (C, A, T) window scores from their argmax cells `best`
    (C,): per axis, the vertex of the parabola through the argmax and its two neighbours,
    ½ (f₋ − f₊) / (f₋ − 2 f₀ + f₊) steps, within ±½ step (0 at the window's edge)."""
    count, headings, translations = posterior.shape
    side = int(round(np.sqrt(translations)))
    volume = posterior.reshape(count, headings, side, side)                  # (C, A, x, y)
    index = np.column_stack(np.unravel_index(best, volume.shape[1:]))       # (C, 3): a, ix, iy
    steps = (window.dtheta[1] - window.dtheta[0] if headings > 1 else 0.0,      # along a
             window.dx[side] - window.dx[0] if side > 1 else 0.0,              # along ix
             window.dy[1] - window.dy[0] if side > 1 else 0.0)                 # along iy
    offsets = np.zeros((count, 3))
    rows = np.arange(count)
    for axis, (size, step) in enumerate(zip(volume.shape[1:], steps)):
        inside = (index[:, axis] > 0) & (index[:, axis] < size - 1)
        below, above = index.copy(), index.copy()
        below[:, axis] = np.clip(index[:, axis] - 1, 0, size - 1)
        above[:, axis] = np.clip(index[:, axis] + 1, 0, size - 1)
        f0 = volume[rows, index[:, 0], index[:, 1], index[:, 2]]
        fm = volume[rows, below[:, 0], below[:, 1], below[:, 2]]
        fp = volume[rows, above[:, 0], above[:, 1], above[:, 2]]
        curvature = fm - 2 * f0 + fp
        with np.errstate(divide="ignore", invalid="ignore"):
            vertex = np.where(inside & (curvature < 0), 0.5 * (fm - fp) / curvature, 0.0)
        offsets[:, (2, 0, 1)[axis]] = np.clip(vertex, -0.5, 0.5) * step
    return offsets


def _optima(window, centres: np.ndarray, window_centre: np.ndarray, prior) -> tuple[np.ndarray, np.ndarray]:
    """((C, A, T) window scores plus each of the C clusters' motion prior about its predicted
    centre (C, 3), (C,) the flat index of each cluster's optimum)."""
    dx = window.dx[None, :] - (centres[:, 0, None] - window_centre[0])             # (C, T)
    dy = window.dy[None, :] - (centres[:, 1, None] - window_centre[1])
    dtheta = window.dtheta[None, :] - (centres[:, 2, None] - window_centre[2])    # (C, A)
    posterior = window.scores[None] + log_prior(dx, dy, dtheta, prior)             # (C, A, T)
    return posterior, posterior.reshape(centres.shape[0], -1).argmax(axis=1)


def fit_gaussians(samples: np.ndarray, log_tau: np.ndarray,
                  params: ProposalParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(μ (N, 3), Σ (N, 3, 3), log η (N,)) of the weights τ_nk = exp(log_tau) (N, K) over the
    sampled poses `samples` (N, K, 3) or (K, 3) (eqs. 13–15 of the module docstring; the
    headings of one particle's samples continuous, not wrapped at ±π; Σ floored by min_std_xy /
    min_std_theta)."""
    samples = np.broadcast_to(samples, log_tau.shape + (3,))
    top = log_tau.max(axis=1, keepdims=True)
    tau = np.exp(log_tau - top)
    total = tau.sum(axis=1, keepdims=True)
    p = tau / total                                                                # (N, K)
    mean = (p[:, None, :] @ samples)[:, 0]
    centred = samples - mean[:, None, :]
    covariance = np.swapaxes(centred * p[..., None], 1, 2) @ centred
    covariance += np.diag([params.min_std_xy ** 2, params.min_std_xy ** 2, params.min_std_theta ** 2])
    return mean, covariance, (top + np.log(total))[:, 0]


def improved_proposal(parents: np.ndarray, step, local_endpoints: np.ndarray, table: ScoreField | None,
                      log_likelihood: Callable[[np.ndarray], np.ndarray], rng: np.random.Generator,
                      matcher: MatcherParams = MatcherParams(),
                      params: ProposalParams = ProposalParams()) -> Proposal:
    """The improved proposal of (N, 3) `parents` for the robot-frame odometry step `step` (3,)
    (module docstring).

    Args:
        local_endpoints: (M, 2) the scan's beam endpoints in the robot frame.
        table: the matcher's lookup table (`matcher_table`, or the reference likelihood field).
        log_likelihood: (P, 3) poses → (P,) log p(z | m, x): the filter's sensor model.
        rng: the one draw of N standard normals.
    """
    parents = np.asarray(parents, dtype=float)
    n = parents.shape[0]
    predicted = predict(parents, step)
    points = subsample(np.asarray(local_endpoints, dtype=float).reshape(-1, 2), matcher.max_points)
    if table is None or points.shape[0] < matcher.min_points:
        return Proposal(predicted, np.full(n, np.nan), np.ones(n, bool))
    sigma_xy, sigma_theta = prior_std(replace(matcher, motion_prior=True), step)

    # headings from here on are continuous about the first particle's (no wrapping at ±π)
    predicted[:, 2] = predicted[0, 2] + wrap_angle(predicted[:, 2] - predicted[0, 2])

    # 2. each cluster's optimum over one coarse window around the cloud's predicted mean
    labels, count = cluster_labels(predicted, params)
    members = np.bincount(labels, minlength=count)[:, None]
    centres = np.zeros((count, 3))
    np.add.at(centres, labels, predicted)
    centres /= members                                                             # (C, 3)
    window_centre = np.average(centres, axis=0, weights=members[:, 0])
    window, posterior, best = searched_window(
        table, points, window_centre, matcher,
        lambda window: _optima(window, centres, window_centre, (sigma_xy, sigma_theta)))
    optima = np.array([window.pose(int(b)) for b in best]) + _sub_cell(posterior, best, window)
    fit = window.scores.reshape(-1)[best] / points.shape[0] >= params.min_score
    headings = window_centre[2] + window.dtheta
    xs, ys = window_centre[0] + window.dx, window_centre[1] + window.dy
    covariances = olson_covariance(posterior, headings, xs, ys, optima)             # (C, 3, 3)

    # 3. sampled poses around each optimum, their likelihoods (shared) and priors (per particle)
    samples, log_volume = _lattice_poses(optima, covariances, params)              # (C, K, 3)
    k = samples.shape[1]
    log_z = np.full((count, k), -np.inf)
    if fit.any():
        log_z[fit] = np.asarray(log_likelihood(samples[fit].reshape(-1, 3)), dtype=float).reshape(-1, k)
    ok = fit[labels]
    mine = samples[labels[ok]]                                                      # (N', K, 3)
    delta = mine - predicted[ok, None, :]
    log_motion = (-0.5 * ((delta[..., 0] ** 2 + delta[..., 1] ** 2) / sigma_xy ** 2 + (delta[..., 2] / sigma_theta) ** 2)
                  - np.log((2 * np.pi) ** 1.5 * sigma_xy ** 2 * sigma_theta))
    mean, covariance, log_eta = fit_gaussians(mine, log_z[labels[ok]] + log_motion, params)

    # 4. draw from each Gaussian
    noise = rng.standard_normal((n, 3))
    particles = predicted.copy()
    drawn = mean + np.einsum("nij,nj->ni", np.linalg.cholesky(covariance), noise[ok])
    particles[ok] = drawn
    particles[:, 2] = wrap_angle(particles[:, 2])
    eta = np.full(n, np.nan)
    eta[ok] = log_eta + log_volume[labels[ok]]
    return Proposal(particles, eta, ~ok)
