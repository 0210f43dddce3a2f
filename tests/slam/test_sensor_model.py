"""The sensor models: the true pose scores best; weights are finite logs; off-map endpoints are safe."""

import numpy as np
import pytest

from mbot_lab.occupancy_grid import OccupancyGrid
from mbot_lab.slam.sensor_model import SensorParams, build_field, log_likelihood


def _box():
    grid = OccupancyGrid.empty(4.0, 4.0, 0.05)
    grid.cells[:] = -50
    grid.cells[[10, 69], 10:70] = 100    # walls at y = -1.5 and 1.45
    grid.cells[10:70, [10, 69]] = 100    # walls at x = -1.5 and 1.45
    return grid


def _scan_from(grid, pose, beams=90):
    """Endpoints (robot frame) of a perfect scan of the box from `pose`, by ray marching."""
    angles = np.linspace(-np.pi, np.pi, beams, endpoint=False)
    out = []
    for a in angles:
        for r in np.arange(0.05, 4.0, 0.005):
            x, y = pose[0] + r * np.cos(pose[2] + a), pose[1] + r * np.sin(pose[2] + a)
            if grid.logodds(*grid.world_to_cell(x, y)) > 0:
                out.append((r * np.cos(a), r * np.sin(a)))
                break
    return np.array(out)


@pytest.mark.parametrize("model", ["endpoint", "likelihood_field"])
def test_the_true_pose_scores_higher_than_displaced_ones(model):
    grid = _box()
    pose = np.array([0.3, -0.2, 0.4])
    endpoints = _scan_from(grid, pose)
    params = SensorParams(model=model)
    field = build_field(grid, params)
    displaced = pose + np.array([[0, 0, 0], [0.15, 0, 0], [0, -0.15, 0], [0, 0, 0.15], [0.3, 0.3, -0.3]])
    scores = log_likelihood(displaced, endpoints, field, params)
    assert scores.shape == (5,) and np.all(np.isfinite(scores))
    assert np.argmax(scores) == 0 and np.all(scores[1:] < scores[0])


def test_endpoints_off_the_map_are_scored_as_outside_not_wrapped():
    grid = _box()
    field = build_field(grid, SensorParams(model="endpoint", endpoint_floor=0.1))
    far = np.array([[100.0, 100.0], [-100.0, 0.0]])
    scores = log_likelihood(np.array([[0.0, 0.0, 0.0]]), far, field, SensorParams(model="endpoint"))
    assert np.isclose(scores[0], np.log(0.2))


def test_likelihood_field_penalises_endpoints_deep_inside_thick_walls():
    grid = OccupancyGrid.empty(2.0, 2.0, 0.05)
    grid.cells[:, 20:30] = 100                         # a 0.5 m thick wall from x = 0
    params = SensorParams(model="likelihood_field")
    field = build_field(grid, params)
    surface = log_likelihood(np.array([[-0.5, 0.0, 0.0]]), np.array([[0.51, 0.0]]), field, params)
    deep = log_likelihood(np.array([[-0.5, 0.0, 0.0]]), np.array([[0.75, 0.0]]), field, params)
    assert surface[0] > deep[0]


@pytest.mark.parametrize("model", ["endpoint", "likelihood_field"])
@pytest.mark.parametrize("interpolate", [False, True])
@pytest.mark.parametrize("particles, spread, reach", [(1, 3.0, 3.0), (300, 3.0, 3.0), (2000, 3.0, 3.0),
                                                      (2000, 0.5, 1.0)])
def test_the_blocked_one_gather_path_equals_the_plain_model(model, interpolate, particles, spread, reach):
    # log_likelihood (blocks of reused buffers, corner coefficients) against plain_log_likelihood
    # (endpoint_cells / _bilinear): the same cells exactly, bilinear reads to float32 precision;
    # particles inside the map, at its edges and far outside it
    from mbot_lab.slam.sensor_model import plain_log_likelihood

    rng = np.random.default_rng(particles)
    grid = _box()
    grid.cells[rng.random(grid.cells.shape) < 0.05] = 70
    params = SensorParams(model=model, interpolate=interpolate, beam_stride=2)
    field = build_field(grid, params)
    # (spread 0.5 m, reach 1 m: every endpoint inside the map, no clamping needed)
    poses = np.column_stack((rng.uniform(-spread, spread, particles), rng.uniform(-spread, spread, particles),
                             rng.uniform(-np.pi, np.pi, particles)))
    poses[:1] = (0.3, -0.2, 0.4)
    angles = np.linspace(-np.pi, np.pi, 181)
    ranges = rng.uniform(0.05, reach, angles.size)
    endpoints = np.column_stack((ranges * np.cos(angles), ranges * np.sin(angles)))
    fast = log_likelihood(poses, endpoints, field, params)
    plain = plain_log_likelihood(poses, endpoints, field, params)
    assert fast.shape == (particles,) and np.all(np.isfinite(fast))
    if interpolate:
        assert np.allclose(fast, plain, rtol=1e-6, atol=2e-4)
    else:
        assert np.array_equal(fast, plain)


@pytest.mark.parametrize("interpolate", [False, True])
def test_no_particles_have_no_weights(interpolate):
    params = SensorParams(model="likelihood_field", interpolate=interpolate)
    field = build_field(_box(), params)
    scores = log_likelihood(np.zeros((0, 3)), np.array([[1.0, 0.0], [0.0, 1.0]]), field, params)
    assert scores.shape == (0,)
