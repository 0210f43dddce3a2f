"""Obstacle distance (report II.C.1) — your version.

For every cell c of the map, the Euclidean distance in metres from its centre to the centre of the
nearest obstacle cell (log-odds > 0):

    d(c) = res · min_{o ∈ O} ‖c − o‖₂,     d(o) = 0 for obstacle cells.

Use a distance transform (``scipy.ndimage.distance_transform_edt``), not a loop over cells.
Arrays are (H, W) = (grid.height, grid.width), indexed [row, col] = [cy, cx] like
`OccupancyGrid.cells` (int8 log-odds); res = `OccupancyGrid.meters_per_cell`.

Run it: ``mbot-lab check planning.obstacle_distance``; ``mbot-lab plan-test --student
planning.obstacle_distance`` (the planner blocks and prices cells with your distances; without
--student it runs the reference, to compare).
"""

from __future__ import annotations

import numpy as np

__all__ = ["obstacle_distances", "distance_transform"]


def distance_transform(obstacles: np.ndarray, meters_per_cell: float = 1.0) -> np.ndarray:
    """Euclidean distance from each cell to the nearest True cell of `obstacles`.

    Args:
        obstacles: (H, W) bool, True at obstacle cells.
        meters_per_cell: grid resolution [m/cell].

    Returns:
        (H, W) float64 distances [m]; 0 at obstacles; +inf everywhere when there is no obstacle.
    """
    raise NotImplementedError


def obstacle_distances(grid) -> np.ndarray:
    """(H, W) float64 distance [m] of every cell of an OccupancyGrid to the nearest cell with log-odds > 0."""
    raise NotImplementedError
