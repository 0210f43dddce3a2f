"""The scan matcher's lookup table: a likelihood field of the map, and its bilinear read-out.

For every cell, with d its distance to the nearest occupied cell (inside a thick wall: its depth
below the surface), capped at d_max,

    L = log(z_hit · exp(−d² / 2σ²) + z_rand)

in a float32 table padded by one cell of the d_max score on every side, so that endpoints off the
map read the worst score. It is the formula of the sensor model's likelihood field (report
II.B.2.b), built here on its own: the matcher (`mbot_lab.slam.scan_matcher`) is the reference's
proposal for building-scale logs and must not depend on the sensor model, which is a student's
component (and, in a student edition, not shipped).
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import distance_transform_edt

from mbot_lab.occupancy_grid import OccupancyGrid
from mbot_lab.slam.sensor_model import ScoreField, SensorParams

__all__ = ["likelihood_table", "bilinear"]


def likelihood_table(grid: OccupancyGrid, sigma: float, max_distance: float,
                     params: SensorParams = SensorParams(), thick: bool = True) -> ScoreField:
    """The table L of `grid` (module docstring) with this σ and d_max [m]; `params` gives z_hit,
    z_rand and the occupied threshold. thick=False: the obstacles are scan endpoints, one cell
    each, with no inside to measure a depth in (d = 0 on them; half the work)."""
    occupied = grid.cells > params.occupied_threshold
    distance = np.full(occupied.shape, float(max_distance))
    if occupied.any():
        outside = distance_transform_edt(~occupied)
        depth = distance_transform_edt(occupied) - 1.0 if thick else 0.0
        distance = np.minimum(np.where(occupied, depth, outside) * grid.meters_per_cell, max_distance)

    def score(d):
        return np.log(params.z_hit * np.exp(-0.5 * (d / sigma) ** 2) + params.z_rand)

    table = np.pad(score(distance).astype(np.float32), 1, constant_values=np.float32(score(max_distance)))
    return ScoreField(table, grid.origin_x, grid.origin_y, grid.meters_per_cell, "likelihood_field")


def bilinear(field: ScoreField, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    """The table interpolated between cell centres at padded-table cell coordinates (gx, gy)
    (cell (i, j) spans [i, i + 1) × [j, j + 1)); coordinates clamp to the padding."""
    width = field.width + 2
    fx = np.clip(gx - np.float32(0.5), 0.0, field.width + 0.999)
    fy = np.clip(gy - np.float32(0.5), 0.0, field.height + 0.999)
    ix, iy = fx.astype(np.int32), fy.astype(np.int32)
    tx, ty = fx - ix, fy - iy
    flat = field.table.ravel()
    low = iy * np.int32(width) + ix
    high = low + np.int32(width)
    row_low = flat.take(low) * (1 - tx) + flat.take(low + 1) * tx
    row_high = flat.take(high) * (1 - tx) + flat.take(high + 1) * tx
    return row_low * (1 - ty) + row_high * ty
