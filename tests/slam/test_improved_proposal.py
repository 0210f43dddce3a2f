"""GMapping's improved proposal: the Gaussian fit (μ, Σ, η), the draw around the scan matcher's
optimum, the corridor it widens along, the motion model where the match is degenerate; and the
filter's adaptive resampling (N_eff)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from mbot_lab.components import REFERENCE
from mbot_lab.occupancy_grid import OccupancyGrid
from mbot_lab.slam import sensor_model
from mbot_lab.slam.improved_proposal import (ProposalParams, cluster_labels, fit_gaussians,
                                             improved_proposal, predict)
from mbot_lab.slam.particle_filter import FilterParams, ParticleFilter
from mbot_lab.slam.scan_matcher import MatcherParams

SENSOR = sensor_model.SensorParams(model="likelihood_field", sigma=0.1)


def _dense_lattice(centre, half, n=31):
    axes = [np.linspace(c - h, c + h, n) for c, h in zip(centre, half)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    volume = np.prod([2 * h / (n - 1) for h in half])
    return grid, volume


@settings(max_examples=25)
@given(mx=st.floats(-2, 2), my=st.floats(-2, 2), mt=st.floats(-3, 3), sx=st.floats(0.02, 0.3),
       sy=st.floats(0.02, 0.3), st_=st.floats(0.01, 0.2), rho=st.floats(-0.8, 0.8))
def test_the_fit_recovers_a_known_gaussian_and_its_normaliser(mx, my, mt, sx, sy, st_, rho):
    """τ = a Gaussian density on a dense lattice: μ and Σ come back, and η·ΔV integrates it to 1."""
    mean = np.array([mx, my, mt])
    cov = np.array([[sx ** 2, rho * sx * sy, 0.0], [rho * sx * sy, sy ** 2, 0.0], [0.0, 0.0, st_ ** 2]])
    samples, volume = _dense_lattice(mean, 5 * np.sqrt(np.diag(cov)))
    d = samples - mean
    log_tau = (-0.5 * np.einsum("ki,ij,kj->k", d, np.linalg.inv(cov), d)
               - 0.5 * np.log((2 * np.pi) ** 3 * np.linalg.det(cov)))
    params = ProposalParams(min_std_xy=0.0, min_std_theta=0.0)
    mu, sigma, log_eta = fit_gaussians(samples, log_tau[None, :], params)
    assert np.allclose(mu[0, :2], mean[:2], atol=1e-6)
    assert abs(np.angle(np.exp(1j * (mu[0, 2] - mean[2])))) < 1e-6
    assert np.allclose(sigma[0], cov, rtol=0.02, atol=1e-7)
    assert np.exp(log_eta[0]) * volume == pytest.approx(1.0, rel=0.01)


def _grid_with(walls: np.ndarray, size=(12.0, 12.0)) -> OccupancyGrid:
    grid = OccupancyGrid.empty(size[0], size[1], 0.05)
    cx, cy = grid.world_to_cell(walls[:, 0], walls[:, 1])
    grid.cells[cy, cx] = 100
    return grid


def _seen_from(grid, walls, pose, every=20):
    cx, cy = grid.world_to_cell(walls[::every, 0], walls[::every, 1])
    seen = np.column_stack(grid.cell_to_world(cx, cy)) - pose[:2]
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return seen @ np.array([[c, -s], [s, c]])


def _room_walls():
    corners = [(-4, -3), (5, -3), (5, 1), (2, 1), (2, 4), (-4, 4), (-4, -3)]
    return np.concatenate([np.linspace(a, b, int(np.hypot(*np.subtract(b, a)) / 0.02))
                           for a, b in zip(corners, corners[1:])])


def _draw(grid, local, parents, step, seed=0, params=ProposalParams(), matcher=MatcherParams()):
    field = sensor_model.build_field(grid, SENSOR)

    def log_likelihood(poses):
        return sensor_model.log_likelihood(poses, local, field, SENSOR)

    return improved_proposal(parents, step, local, field, log_likelihood, np.random.default_rng(seed),
                             matcher, params)


def test_particles_are_drawn_around_the_match_not_the_odometry():
    """Odometry predicts 0.15 m and 0.05 rad off the true pose: the particles land on the truth
    (a dense scan, whose likelihood outweighs the motion prior by far)."""
    truth = np.array([0.7, -0.4, 0.3])
    walls = _room_walls()
    grid = _grid_with(walls)
    local = _seen_from(grid, walls, truth, every=5)
    parents = np.tile(truth + (0.15, -0.1, 0.05), (200, 1))
    drawn = _draw(grid, local, parents, (0.0, 0.0, 0.0))
    assert not drawn.degenerate.any() and np.isfinite(drawn.log_eta).all()
    assert np.hypot(*(drawn.particles[:, :2].mean(axis=0) - truth[:2])) < 0.02
    assert abs(drawn.particles[:, 2].mean() - truth[2]) < 0.01
    assert drawn.particles[:, :2].std(axis=0).max() < 0.05


def test_a_turn_the_odometry_missed_is_found_by_the_wider_search():
    """The robot turned 0.8 rad that the odometry did not see: the window around the prediction
    ends short of the truth, and the matcher's wider search (run because the optimum lay on the
    window's edge or fitted badly) brings the particles onto it."""
    truth = np.array([0.7, -0.4, 0.3])
    walls = _room_walls()
    grid = _grid_with(walls)
    local = _seen_from(grid, walls, truth, every=5)
    parents = np.tile(truth + (0.1, -0.1, -0.8), (200, 1))
    narrow = _draw(grid, local, parents, (0.0, 0.0, 0.0))
    assert abs(narrow.particles[:, 2].mean() - truth[2]) > 0.3
    wide = _draw(grid, local, parents, (0.0, 0.0, 0.0),
                 matcher=MatcherParams(wide_linear_window=0.6, wide_angular_window=np.pi))
    assert np.hypot(*(wide.particles[:, :2].mean(axis=0) - truth[:2])) < 0.02
    assert abs(wide.particles[:, 2].mean() - truth[2]) < 0.01


def test_in_a_corridor_the_proposal_widens_along_it():
    """Two long walls: the scan fixes y and θ; along x the Gaussian is as wide as the motion
    prior, not pinned to the odometry's prediction."""
    xs = np.arange(-14.0, 14.0, 0.02)
    walls = np.concatenate([np.column_stack((xs, np.full_like(xs, y))) for y in (-1.0, 1.0)])
    grid = _grid_with(walls, (30.0, 10.0))
    local = _seen_from(grid, walls[np.abs(walls[:, 0]) < 3], np.zeros(3), every=5)
    parents = np.tile([0.0, 0.08, 0.03], (400, 1))
    step = (0.5, 0.0, 0.0)
    drawn = _draw(grid, local, parents - (0.5, 0.0, 0.0), step)
    sigma_xy = MatcherParams().prior_xy + MatcherParams().prior_xy_per_m * 0.5
    spread = drawn.particles.std(axis=0)
    assert spread[0] > 0.6 * sigma_xy                     # along the corridor: the prior's width
    assert spread[1] < 0.03 and spread[0] > 4 * spread[1]  # across it: the scan's
    assert abs(drawn.particles[:, 1].mean()) < 0.02 and abs(drawn.particles[:, 2].mean()) < 0.01


def test_too_few_endpoints_leave_every_particle_to_the_motion_model():
    walls = _room_walls()
    grid = _grid_with(walls)
    local = _seen_from(grid, walls, np.zeros(3))[:5]
    parents = np.zeros((10, 3))
    drawn = _draw(grid, local, parents, (0.2, 0.0, 0.1))
    assert drawn.degenerate.all() and np.isnan(drawn.log_eta).all()
    np.testing.assert_allclose(drawn.particles, predict(parents, (0.2, 0.0, 0.1)))


def test_clusters_merge_until_there_are_few_enough():
    rng = np.random.default_rng(1)
    poses = rng.normal(0, 1.0, (500, 3))
    labels, count = cluster_labels(poses, ProposalParams(max_clusters=8))
    assert count <= 8 and labels.shape == (500,) and set(labels) == set(range(count))
    same, one = cluster_labels(np.zeros((50, 3)), ProposalParams())
    assert one == 1 and (same == 0).all()


def _filter(n=100, seed=0, **kw):
    return ParticleFilter(REFERENCE.load("slam.action_model"), REFERENCE.load("slam.sensor_model"),
                          REFERENCE.load("slam.resampling"), FilterParams(particles=n, **kw),
                          np.random.default_rng(seed))


@given(n=st.integers(1, 2000))
def test_the_effective_size_of_uniform_weights_is_n_and_of_one_particle_is_1(n):
    assert ParticleFilter.effective_sample_size(np.full(n, 1.0 / n)) == pytest.approx(n)
    one = np.zeros(n)
    one[n // 2] = 1.0
    assert ParticleFilter.effective_sample_size(one) == pytest.approx(1.0)


class _FlatSensor:
    SensorParams = sensor_model.SensorParams

    @staticmethod
    def log_likelihood(particles, endpoints, field, params):
        return np.zeros(len(particles))


def test_resampling_is_skipped_while_the_effective_size_is_above_the_threshold():
    pf = ParticleFilter(REFERENCE.load("slam.action_model"), _FlatSensor(), REFERENCE.load("slam.resampling"),
                        FilterParams(particles=50, resample_threshold=0.5), np.random.default_rng(0))
    pf.initialize_at((0.0, 0.0, 0.0), (0.1, 0.1, 0.1))
    before = pf.particles.copy()
    pf.update((0, 0, 0), (0.3, 0, 0), np.zeros((3, 2)), object())
    assert not pf.resampled
    np.testing.assert_array_equal(pf.parents, before)   # every particle its own parent
    assert pf.effective_size == pytest.approx(50)
    pf.weights = np.r_[1.0, np.zeros(49)]               # N_eff = 1 < 25: resample
    pf.update((0.3, 0, 0), (0.6, 0, 0), np.zeros((3, 2)), object())
    assert pf.resampled and np.allclose(pf.parents, pf.parents[0])


def test_without_a_threshold_the_filter_resamples_every_update_as_the_report():
    pf = _filter(20)
    pf.initialize_at((0.0, 0.0, 0.0), (0.1, 0.1, 0.1))
    pf.update((0, 0, 0), (0.3, 0, 0), None, None)
    assert pf.resampled


def test_the_threshold_is_a_share_of_the_particles():
    with pytest.raises(ValueError, match=r"\(0, 1\]"):
        FilterParams(resample_threshold=1.5)


def test_a_degenerate_match_moves_the_particles_by_the_action_model():
    """The filter hands the particles the proposal left to the motion model to the action model
    and weighs them with the sensor model."""
    from mbot_lab.slam.improved_proposal import Proposal

    pf = _filter(30, resample_threshold=0.5)
    pf.initialize_at((0.0, 0.0, 0.0))

    def degenerate(parents, rng):
        return Proposal(parents.copy(), np.full(len(parents), np.nan), np.ones(len(parents), bool))

    walls = _room_walls()
    grid = _grid_with(walls)
    field = sensor_model.build_field(grid, pf.sensor_params)
    pf.update_with_proposal((0, 0, 0), (0.3, 0, 0), _seen_from(grid, walls, np.zeros(3)), field, degenerate)
    assert np.allclose(pf.particles[:, 0], 0.3, atol=0.1) and pf.particles[:, 0].std() > 0
    assert np.isfinite(pf.weights).all() and pf.weights.sum() == pytest.approx(1.0)
