"""Scan likelihood of each particle against the map (report II.B.2.b); weights are kept as logs.

Both models score the beam *endpoints* of the moving-scan-corrected scan (`to_local` gives them in
the robot frame at the scan's pose; each particle carries that picture along rigidly):

    e_ij = (x_i + cos θ_i · u_j − sin θ_i · v_j,  y_i + sin θ_i · u_j + cos θ_i · v_j)

* ``"endpoint"`` (default) — the report's model: a beam scores ``l(e)^1.5`` where the endpoint cell's
  log-odds l(e) > 0, else a small constant; the particle's weight is the sum over beams, so its
  log-weight is ``log Σ_j score_j``.
* ``"likelihood_field"`` — d_j = distance of the endpoint to the nearest occupied cell
  (scipy's Euclidean distance transform of the map, computed once per map update, capped at
  ``max_distance``; inside an obstacle, its depth below the obstacle's surface, so thick or
  smeared walls still have a sharp surface), and ``log w_i = β · Σ_j log(z_hit · exp(−d_j² / 2σ²) + z_rand)``; β < 1
  tempers the sum because neighbouring beams are not independent.

Both are a per-cell score table (``build_field``) plus one gather per endpoint, so a scan of M
beams over N particles costs a handful of (N, M) array passes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import distance_transform_edt

from mbot_lab.slam.occupancy_grid import OccupancyGrid

__all__ = ["SensorParams", "ScoreField", "build_field", "endpoint_cells", "log_likelihood"]

MODELS = ("likelihood_field", "endpoint")


@dataclass(frozen=True)
class SensorParams:
    """Sensor model settings.

    Args:
        model: "endpoint" (the report's; on the W18 logs it tracks the staff SLAM best) or
            "likelihood_field".
        sigma: σ of the likelihood field's Gaussian [m].
        max_distance: the endpoint distance is capped here [m].
        z_hit, z_rand: the likelihood field's mixture weights.
        beta: β, tempering of the summed log-likelihood (neighbouring beams are not independent).
        endpoint_floor: the endpoint model's score off an occupied cell.
        beam_stride: use every k-th beam.
        occupied_threshold: log-odds above which a cell is an obstacle.
        interpolate: read the score bilinearly between cell centres instead of at the endpoint's
            cell (sub-cell resolution, for a few more reads per beam).
    """

    model: str = "endpoint"
    sigma: float = 0.05
    max_distance: float = 0.5
    z_hit: float = 0.9
    z_rand: float = 0.1
    beta: float = 0.25
    endpoint_floor: float = 0.1
    beam_stride: int = 1
    occupied_threshold: int = 0
    interpolate: bool = False

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ValueError(f"unknown sensor model {self.model!r}; models: {', '.join(MODELS)}")


@dataclass(frozen=True, slots=True, eq=False)
class ScoreField:
    """A per-cell beam score (float32, padded by one cell of `outside` on every side) and the grid
    geometry needed to look endpoints up in it."""

    table: np.ndarray
    origin_x: float
    origin_y: float
    meters_per_cell: float
    model: str

    @property
    def width(self) -> int:
        return int(self.table.shape[1]) - 2

    @property
    def height(self) -> int:
        return int(self.table.shape[0]) - 2


def build_field(grid: OccupancyGrid, params: SensorParams = SensorParams()) -> ScoreField:
    """The per-cell score table of the chosen model for `grid` (compute once per map update)."""
    occupied = grid.cells > params.occupied_threshold
    if params.model == "likelihood_field":
        distance = np.full(occupied.shape, params.max_distance)
        rows, cols = np.nonzero(occupied.any(axis=1))[0], np.nonzero(occupied.any(axis=0))[0]
        if rows.size:
            # Only the occupied cells' bounding box, padded past max_distance, needs transforms
            # (exact there: every occupied cell, and a free ring round them, is inside); the rest
            # is capped anyway. A map that is still being explored is mostly unknown.
            pad = int(np.ceil(params.max_distance / grid.meters_per_cell)) + 1
            r0, r1 = max(rows[0] - pad, 0), min(rows[-1] + pad + 1, occupied.shape[0])
            c0, c1 = max(cols[0] - pad, 0), min(cols[-1] + pad + 1, occupied.shape[1])
            box = occupied[r0:r1, c0:c1]
            # outside obstacles: distance to the nearest occupied cell; inside a thick wall:
            # depth below its surface (a beam stops at the surface, so deep cells score badly too)
            outside_d = distance_transform_edt(~box)
            depth = distance_transform_edt(box) - 1.0
            distance[r0:r1, c0:c1] = np.minimum(np.where(box, depth, outside_d) * grid.meters_per_cell,
                                                params.max_distance)
        score = np.log(params.z_hit * np.exp(-0.5 * (distance / params.sigma) ** 2) + params.z_rand)
        outside = np.log(params.z_hit * np.exp(-0.5 * (params.max_distance / params.sigma) ** 2)
                         + params.z_rand)
    else:
        logodds = grid.cells.astype(float)
        score = np.where(occupied & (logodds > 0), np.abs(logodds) ** 1.5, params.endpoint_floor)
        outside = params.endpoint_floor
    table = np.pad(score.astype(np.float32), 1, constant_values=np.float32(outside))
    return ScoreField(table, grid.origin_x, grid.origin_y, grid.meters_per_cell, params.model)


def endpoint_grid_coords(particles: np.ndarray, local_endpoints: np.ndarray,
                         field: ScoreField) -> tuple[np.ndarray, np.ndarray]:
    """(gx, gy), each (N, M) float32: every particle's beam endpoints in cell units of the padded
    table (cell (i, j) of the padded table spans [i, i+1) × [j, j+1)), clamped to the padding."""
    # float32 is ample at map resolution (≪ 1 mm over 100 m) and halves the memory traffic
    particles = np.asarray(particles, dtype=np.float32)
    inv = np.float32(1.0 / field.meters_per_cell)
    c = (np.cos(particles[:, 2]) * inv)[:, None]
    s = (np.sin(particles[:, 2]) * inv)[:, None]
    u = np.asarray(local_endpoints[:, 0], dtype=np.float32)[None, :]
    v = np.asarray(local_endpoints[:, 1], dtype=np.float32)[None, :]
    gx = c * u
    gx -= s * v
    gx += ((particles[:, 0] - np.float32(field.origin_x)) * inv + np.float32(1.0))[:, None]
    gy = s * u
    gy += c * v
    gy += ((particles[:, 1] - np.float32(field.origin_y)) * inv + np.float32(1.0))[:, None]
    np.clip(gx, 0.0, field.width + 1.0, out=gx)
    np.clip(gy, 0.0, field.height + 1.0, out=gy)
    return gx, gy


def endpoint_cells(particles: np.ndarray, local_endpoints: np.ndarray, field: ScoreField) -> np.ndarray:
    """(N, M) flat indices into ``field.table`` of every particle's beam endpoints (clamped to the
    padding cells outside the grid)."""
    gx, gy = endpoint_grid_coords(particles, local_endpoints, field)
    # floor by truncation: the coordinates are non-negative after clamping
    return gy.astype(np.int32) * np.int32(field.width + 2) + gx.astype(np.int32)


def _bilinear(field: ScoreField, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    """The score table interpolated between cell centres at padded cell coordinates (gx, gy)."""
    w = field.width + 2
    fx = np.clip(gx - np.float32(0.5), 0.0, field.width + 0.999)
    fy = np.clip(gy - np.float32(0.5), 0.0, field.height + 0.999)
    ix = fx.astype(np.int32)
    iy = fy.astype(np.int32)
    tx = fx - ix
    ty = fy - iy
    flat = field.table.ravel()
    idx = iy * np.int32(w) + ix
    top = flat.take(idx) * (1 - tx) + flat.take(idx + 1) * tx
    idx += np.int32(w)
    bottom = flat.take(idx) * (1 - tx) + flat.take(idx + 1) * tx
    return top * (1 - ty) + bottom * ty


def log_likelihood(particles: np.ndarray, local_endpoints: np.ndarray, field: ScoreField,
                   params: SensorParams = SensorParams()) -> np.ndarray:
    """(N,) log-weights of (N, 3) particles for a scan's (M, 2) endpoints in the robot frame."""
    endpoints = np.asarray(local_endpoints, dtype=float)[:: max(1, params.beam_stride)]
    if endpoints.shape[0] == 0:
        return np.zeros(np.shape(particles)[0])
    if params.interpolate:
        scores = _bilinear(field, *endpoint_grid_coords(particles, endpoints, field))
    else:
        scores = field.table.ravel().take(endpoint_cells(particles, endpoints, field))
    if field.model == "likelihood_field":
        return params.beta * scores.sum(axis=1, dtype=np.float64)
    return np.log(scores.sum(axis=1, dtype=np.float64))
