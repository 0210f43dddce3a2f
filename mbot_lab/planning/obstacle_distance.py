"""Obstacle distance: how far every cell of the map is from the nearest obstacle (report II.C.1).

A cell is an obstacle when its log-odds is > 0. The distance of cell (x, y) is the Euclidean
distance between its centre and the centre of the nearest obstacle cell, in metres:

    d(c) = res · min_{o ∈ O} ‖c − o‖₂,        d(o) = 0 for o ∈ O.

It is computed with an exact Euclidean distance transform (``scipy.ndimage.distance_transform_edt``),
once per map update, and is what the planner uses both to block the cells the robot's body cannot
occupy (d ≤ robot radius) and to price the cells close to walls.

Example:
    >>> import numpy as np
    >>> from mbot_lab.slam.occupancy_grid import OccupancyGrid
    >>> grid = OccupancyGrid(np.full((5, 5), -100, np.int8), 0.0, 0.0, 0.05)
    >>> grid.cells[2, 2] = 100
    >>> float(obstacle_distances(grid)[2, 4])
    0.1
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

__all__ = ["obstacle_distances", "distance_transform"]


def distance_transform(obstacles: np.ndarray, meters_per_cell: float = 1.0) -> np.ndarray:
    """Euclidean distance from each cell to the nearest True cell of `obstacles`.

    Args:
        obstacles: (H, W) bool, True at obstacle cells.
        meters_per_cell: grid resolution [m/cell].

    Returns:
        (H, W) float64 distances [m]; 0 at obstacles; +inf everywhere when there is no obstacle.
    """
    obstacles = np.asarray(obstacles, dtype=bool)
    if not obstacles.any():
        return np.full(obstacles.shape, np.inf)
    # edt measures the distance to the nearest zero, so the obstacles are the zeros.
    return ndimage.distance_transform_edt(~obstacles) * float(meters_per_cell)


def obstacle_distances(grid) -> np.ndarray:
    """(H, W) float64 distance [m] of every cell of an OccupancyGrid to the nearest cell with log-odds > 0."""
    return distance_transform(grid.cells > 0, grid.meters_per_cell)
