import numpy as np

from mbot_lab.planning.obstacle_distance import distance_transform, obstacle_distances
from mbot_lab.slam.occupancy_grid import OccupancyGrid


def test_matches_brute_force_nearest_obstacle_in_metres():
    rng = np.random.default_rng(3)
    cells = np.where(rng.random((17, 23)) < 0.08, 50, -50).astype(np.int8)
    grid = OccupancyGrid(cells, -1.0, 2.0, 0.05)
    d = obstacle_distances(grid)
    obstacles = np.argwhere(cells > 0)
    for r, c in [(0, 0), (5, 7), (16, 22), (8, 11)]:
        expected = np.min(np.hypot(obstacles[:, 0] - r, obstacles[:, 1] - c)) * 0.05
        assert abs(d[r, c] - expected) < 1e-12
    assert np.all(d[cells > 0] == 0)


def test_unknown_and_free_are_not_obstacles_and_no_obstacle_is_infinite():
    cells = np.zeros((4, 4), np.int8)
    assert np.all(np.isinf(obstacle_distances(OccupancyGrid(cells, 0, 0, 0.1))))
    cells[0, 0] = 1
    d = obstacle_distances(OccupancyGrid(cells, 0, 0, 0.1))
    assert d[0, 3] == 0.30000000000000004 or abs(d[0, 3] - 0.3) < 1e-12
    assert abs(distance_transform(cells > 0)[3, 3] - np.hypot(3, 3)) < 1e-12
