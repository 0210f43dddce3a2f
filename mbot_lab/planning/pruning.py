"""Path pruning (report II.C.1): fewer waypoints for the motion controller, never through a wall.

Walking the path from the start, a waypoint P_i is dropped when it is close to the last kept
waypoint K in both position and heading,

    ‖P_i − K‖ < Δs   and   |wrap(θ_i − θ_K)| < Δθ        (Δs = 0.2 m, Δθ = 0.5 rad by default),

and only if the straight segment from K to the next waypoint P_{i+1} crosses no blocked cell, so a
pruned path is as safe as the cell path it came from. The first and last poses are always kept, and
headings are recomputed from the kept segments.

Example:
    >>> import numpy as np
    >>> from mbot_lab.slam.occupancy_grid import OccupancyGrid
    >>> grid = OccupancyGrid(np.full((10, 10), -100, np.int8), 0.0, 0.0, 0.05)
    >>> x = 0.025 + 0.07 * np.arange(7)      # waypoints 7 cm apart on a straight line
    >>> line = np.column_stack([x, np.full(7, 0.025), np.zeros(7)])
    >>> prune_path(line, np.zeros((10, 10), bool), grid)[:, 0].round(3).tolist()
    [0.025, 0.235, 0.445]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mbot_lab.geometry import wrap_angle

__all__ = ["PruneParams", "prune_path", "segment_is_clear"]


@dataclass(frozen=True)
class PruneParams:
    """Δs [m] and Δθ [rad] of the pruning rule."""

    distance: float = 0.2
    angle: float = 0.5


def segment_is_clear(a, b, blocked: np.ndarray, grid, step_cells: float = 0.1) -> bool:
    """True when every point of segment a → b (x, y) [m] lies in a cell that is inside the grid and
    not blocked. Points are sampled every `step_cells` cells (and at both ends)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    length = float(np.hypot(*(b - a)))
    n = max(int(np.ceil(length / (grid.meters_per_cell * step_cells))), 1)
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    points = a + t * (b - a)
    cx, cy = grid.world_to_cell(points[:, 0], points[:, 1])
    if not np.all(grid.contains(cx, cy)):
        return False
    return not bool(blocked[cy, cx].any())


def prune_path(poses: np.ndarray, blocked: np.ndarray, grid,
               params: PruneParams = PruneParams()) -> np.ndarray:
    """Thin a path of poses (N, 3) [x m, y m, θ rad]; returns (M, 3), M ≤ N, same first and last pose."""
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    if len(poses) <= 2:
        return poses.copy()
    kept = [0]
    for i in range(1, len(poses) - 1):
        k = poses[kept[-1]]
        p = poses[i]
        close = (np.hypot(p[0] - k[0], p[1] - k[1]) < params.distance
                 and abs(wrap_angle(p[2] - k[2])) < params.angle)
        if close and segment_is_clear(k[:2], poses[i + 1, :2], blocked, grid):
            continue
        kept.append(i)
    kept.append(len(poses) - 1)
    out = poses[kept].copy()
    d = np.diff(out[:, :2], axis=0)
    heading = np.arctan2(d[:, 1], d[:, 0])
    last_theta = poses[-1, 2]
    out[:-1, 2] = heading
    out[-1, 2] = last_theta
    return out
