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

import threading
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import distance_transform_edt

from mbot_lab.occupancy_grid import OccupancyGrid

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
    geometry needed to look endpoints up in it.

    ``corners`` (optional, `corner_table`): the bilinear coefficients of every square of four
    neighbouring cell centres, so an interpolated read is one gather (`log_likelihood`)."""

    table: np.ndarray
    origin_x: float
    origin_y: float
    meters_per_cell: float
    model: str
    corners: np.ndarray | None = None

    @property
    def width(self) -> int:
        return int(self.table.shape[1]) - 2

    @property
    def height(self) -> int:
        return int(self.table.shape[0]) - 2


def capped_distance(occupied: np.ndarray, meters_per_cell: float, max_distance: float) -> np.ndarray:
    """(H, W) float64 d [m] of the likelihood field over a whole boolean map: of a free cell its
    distance to the nearest occupied cell, of an occupied cell its depth below the obstacle's
    surface (distance to the nearest free cell − 1 cell), both capped at `max_distance`. A map
    without occupied (or without free) cells is at the cap everywhere outside (or inside)."""
    # outside obstacles: distance to the nearest occupied cell; inside a thick wall: depth below
    # its surface (a beam stops at the surface, so deep cells score badly too)
    inf = np.full(occupied.shape, np.inf)
    outside_d = distance_transform_edt(~occupied) if occupied.any() else inf
    depth = distance_transform_edt(occupied) - 1.0 if not occupied.all() else inf
    return np.minimum(np.where(occupied, depth, outside_d) * meters_per_cell, max_distance)


def likelihood_score(distance, params: SensorParams) -> np.ndarray:
    """log(z_hit · exp(−d² / 2σ²) + z_rand) of distances d [m] (float64)."""
    return np.log(params.z_hit * np.exp(-0.5 * (np.asarray(distance) / params.sigma) ** 2) + params.z_rand)


def endpoint_score(cells: np.ndarray, params: SensorParams) -> np.ndarray:
    """The endpoint model's score of int8 log-odds l: l^1.5 where the cell is occupied and l > 0,
    else ``endpoint_floor`` (float64)."""
    logodds = cells.astype(float)
    occupied = cells > params.occupied_threshold
    return np.where(occupied & (logodds > 0), np.abs(logodds) ** 1.5, params.endpoint_floor)


def outside_score(params: SensorParams) -> float:
    """The score of an endpoint off the map (the likelihood field at the cap; the endpoint floor)."""
    if params.model == "likelihood_field":
        return float(likelihood_score(params.max_distance, params))
    return float(params.endpoint_floor)


def build_field(grid: OccupancyGrid, params: SensorParams = SensorParams()) -> ScoreField:
    """The per-cell score table of the chosen model for `grid` (compute once per map update, or
    keep it up to date with `mbot_lab.slam.incremental_field.IncrementalField`)."""
    occupied = grid.cells > params.occupied_threshold
    if params.model == "likelihood_field":
        distance = np.full(occupied.shape, params.max_distance)
        rows, cols = np.nonzero(occupied.any(axis=1))[0], np.nonzero(occupied.any(axis=0))[0]
        if rows.size:
            # Only the occupied cells' bounding box, padded past max_distance, needs transforms
            # (exact there: every occupied cell, and a free ring round them, is inside); the rest
            # is capped anyway. A map that is still being explored is mostly unknown.
            pad = field_reach(grid.meters_per_cell, params)
            r0, r1 = max(rows[0] - pad, 0), min(rows[-1] + pad + 1, occupied.shape[0])
            c0, c1 = max(cols[0] - pad, 0), min(cols[-1] + pad + 1, occupied.shape[1])
            distance[r0:r1, c0:c1] = capped_distance(occupied[r0:r1, c0:c1], grid.meters_per_cell,
                                                     params.max_distance)
        score = likelihood_score(distance, params)
    else:
        score = endpoint_score(grid.cells, params)
    table = np.pad(score.astype(np.float32), 1, constant_values=np.float32(outside_score(params)))
    corners = corner_table(table) if params.interpolate else None
    return ScoreField(table, grid.origin_x, grid.origin_y, grid.meters_per_cell, params.model, corners)


def field_reach(meters_per_cell: float, params: SensorParams) -> int:
    """How far [cells] a change of one cell's occupancy reaches into the likelihood field: beyond
    it every distance is at the cap either way (⌈max_distance / res⌉ + 1)."""
    return int(np.ceil(params.max_distance / meters_per_cell)) + 1


def corner_table(table: np.ndarray, rows: slice = slice(None), cols: slice = slice(None),
                 out: np.ndarray | None = None) -> np.ndarray:
    """(H + 1, W + 1, 4) float32 bilinear coefficients of the padded (H + 2, W + 2) `table`: the
    square whose corners are the centres of cells (i, j), (i, j+1), (i+1, j), (i+1, j+1) holds

        (a, b, c, d) = (T₀₀,  T₀₁ − T₀₀,  T₁₀ − T₀₀,  T₁₁ − T₁₀ − T₀₁ + T₀₀),

    so that the bilinear read at fractions (tx, ty) inside it is a + b·tx + c·ty + d·tx·ty. With
    `rows`, `cols` (slices of squares) and `out`, only those squares of `out` are recomputed."""
    if out is None:
        out = np.empty((table.shape[0] - 1, table.shape[1] - 1, 4), dtype=np.float32)
    r0, r1, _ = rows.indices(out.shape[0])
    c0, c1, _ = cols.indices(out.shape[1])
    t00 = table[r0:r1, c0:c1]
    t01 = table[r0:r1, c0 + 1:c1 + 1]
    t10 = table[r0 + 1:r1 + 1, c0:c1]
    t11 = table[r0 + 1:r1 + 1, c0 + 1:c1 + 1]
    block = out[r0:r1, c0:c1]
    block[..., 0] = t00
    block[..., 1] = t01 - t00
    block[..., 2] = t10 - t00
    block[..., 3] = (t11 - t10) - (t01 - t00)
    return out


def transform_rows(particles: np.ndarray, field: ScoreField, shift: float = 1.0) -> np.ndarray:
    """(2N, 3) float32: every particle's pose as the rows of the map's cell coordinates of a
    robot-frame point (u, v, 1), x rows first, then y rows:

        gx_i = (cos θ_i · u − sin θ_i · v + x_i − origin_x) / res + shift
        gy_i = (sin θ_i · u + cos θ_i · v + y_i − origin_y) / res + shift

    (shift 1: the cell units of the padded table; ½ less to read between cell centres)."""
    # float32 is ample at map resolution (≪ 1 mm over 100 m) and halves the memory traffic
    p32 = np.asarray(particles, dtype=np.float32)
    n = p32.shape[0]
    inv = np.float32(1.0 / field.meters_per_cell)
    cos = np.cos(p32[:, 2]) * inv
    sin = np.sin(p32[:, 2]) * inv
    rows = np.empty((2 * n, 3), dtype=np.float32)
    rows[:n, 0], rows[:n, 1] = cos, -sin
    rows[:n, 2] = (p32[:, 0] - np.float32(field.origin_x)) * inv + np.float32(shift)
    rows[n:, 0], rows[n:, 1] = sin, cos
    rows[n:, 2] = (p32[:, 1] - np.float32(field.origin_y)) * inv + np.float32(shift)
    return rows


def homogeneous(local_endpoints: np.ndarray) -> np.ndarray:
    """(3, M) float32 columns (u, v, 1) of (M, 2) robot-frame endpoints."""
    columns = np.ones((3, np.shape(local_endpoints)[0]), dtype=np.float32)
    columns[:2] = np.asarray(local_endpoints, dtype=np.float32).T
    return columns


def endpoint_grid_coords(particles: np.ndarray, local_endpoints: np.ndarray,
                         field: ScoreField) -> tuple[np.ndarray, np.ndarray]:
    """(gx, gy), each (N, M) float32: every particle's beam endpoints in cell units of the padded
    table (cell (i, j) of the padded table spans [i, i+1) × [j, j+1)), clamped to the padding:
    one matrix product of `transform_rows` and the `homogeneous` endpoints."""
    n = np.shape(particles)[0]
    coords = np.matmul(transform_rows(particles, field), homogeneous(local_endpoints))
    gx, gy = coords[:n], coords[n:]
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


def plain_log_likelihood(particles: np.ndarray, local_endpoints: np.ndarray, field: ScoreField,
                         params: SensorParams = SensorParams()) -> np.ndarray:
    """`log_likelihood` written out as the model reads (`endpoint_cells`, `_bilinear`); the fast
    path is proven equal to it to float32 precision (tests/slam/test_sensor_model.py)."""
    endpoints = np.asarray(local_endpoints, dtype=float)[:: max(1, params.beam_stride)]
    if endpoints.shape[0] == 0:
        return np.zeros(np.shape(particles)[0])
    if params.interpolate:
        scores = _bilinear(field, *endpoint_grid_coords(particles, endpoints, field))
    else:
        scores = field.table.ravel().take(endpoint_cells(particles, endpoints, field))
    return _log_weights(scores.sum(axis=1, dtype=np.float64), field, params)


def _log_weights(sums: np.ndarray, field: ScoreField, params: SensorParams) -> np.ndarray:
    if field.model == "likelihood_field":
        return params.beta * sums
    return np.log(sums)


#: Endpoints scored per block: a block's buffers (≈ 40 bytes an endpoint) stay in the cache, are
#: reused from scan to scan, and a large particle set costs no large temporaries.
BLOCK = 1 << 15


def _may_leave(transform: np.ndarray, columns: np.ndarray, field: ScoreField, x_max: float,
               y_max: float) -> bool:
    """False when every endpoint's cell coordinates are sure to lie in [0, x_max] × [0, y_max]
    (no clamping needed): the particles' cell coordinates (the rows' last column) stay a scan's
    reach (its farthest endpoint, in cells, plus one for float32 rounding) inside those bounds."""
    n = transform.shape[0] // 2
    reach = float(np.sqrt(np.max(columns[0] ** 2 + columns[1] ** 2))) / field.meters_per_cell + 1.0
    x, y = transform[:n, 2], transform[n:, 2]
    return not (x.min() >= reach and x.max() <= x_max - reach
                and y.min() >= reach and y.max() <= y_max - reach)


class _Buffers(threading.local):
    """Per-thread work arrays for `log_likelihood`, one block's worth, grown on demand."""

    size = 0

    def get(self, n: int, m: int):
        if n * m > self.size:
            self.size = n * m
            self.g = np.empty(2 * n * m, dtype=np.float32)      # gx rows, then gy rows
            self.i = np.empty(2 * n * m, dtype=np.int32)
            self.t = np.empty(n * m, dtype=np.float32)
            self.q = np.empty(n * m, dtype=np.complex128)  # 4 float32 corner coefficients each
        g, i = self.g[: 2 * n * m].reshape(2 * n, m), self.i[: 2 * n * m].reshape(2 * n, m)
        return g, i, self.t[: n * m].reshape(n, m), self.q[: n * m].reshape(n, m)


_BUFFERS = _Buffers()


def log_likelihood(particles: np.ndarray, local_endpoints: np.ndarray, field: ScoreField,
                   params: SensorParams = SensorParams()) -> np.ndarray:
    """(N,) log-weights of (N, 3) particles for a scan's (M, 2) endpoints in the robot frame.

    The endpoints are scored a block of particles at a time in reused buffers: the block's cell
    coordinates are two matrix products (its x and y rows of `transform_rows` · `homogeneous`),
    then one gather of the cell's score, or with ``interpolate`` one gather of the four bilinear
    coefficients of the endpoint's square (`corner_table`), value = a + tx·(b + ty·d) + ty·c. The
    coordinates are clamped to the table only when some endpoint can leave it (`_may_leave`).
    Equal to `plain_log_likelihood` to float32 precision (the same cells exactly).
    """
    endpoints = np.asarray(local_endpoints, dtype=float)[:: max(1, params.beam_stride)]
    particles = np.asarray(particles, dtype=float)
    n, m = particles.shape[0], endpoints.shape[0]
    if n == 0 or m == 0:
        return np.zeros(n)
    if params.interpolate and field.corners is None:
        return plain_log_likelihood(particles, local_endpoints, field, params)
    # cell coordinates of the padded table, less ½ when reading between cell centres
    columns = homogeneous(endpoints)
    shift = 0.5 if params.interpolate else 1.0
    sums = np.empty(n)
    rows = max(1, BLOCK // m)
    if params.interpolate:
        corners = field.corners.reshape(-1, 4).view(np.complex128).reshape(-1)
        stride, x_max, y_max = np.int32(field.width + 1), field.width + 0.5, field.height + 0.5
    else:
        flat = field.table.reshape(-1)
        stride, x_max, y_max = np.int32(field.width + 2), field.width + 1.0, field.height + 1.0
    transform = transform_rows(particles, field, shift)
    clamp = _may_leave(transform, columns, field, x_max, y_max)
    for r0 in range(0, n, rows):
        r1 = min(n, r0 + rows)
        k = r1 - r0
        g, i, t, q = _BUFFERS.get(k, m)
        gx, gy = g[:k], g[k:]
        np.matmul(transform[r0:r1], columns, out=gx)
        np.matmul(transform[n + r0:n + r1], columns, out=gy)
        if clamp:
            np.clip(gx, 0.0, x_max, out=gx)
            np.clip(gy, 0.0, y_max, out=gy)
        ix, iy = i[:k], i[k:]
        if params.interpolate:
            np.floor(gx, out=t)
            gx -= t                                   # tx
            np.copyto(ix, t, casting="unsafe")
            np.floor(gy, out=t)
            gy -= t                                   # ty
            np.copyto(iy, t, casting="unsafe")
            iy *= stride
            iy += ix
            corners.take(iy, out=q, mode="clip")
            abcd = q.view(np.float32).reshape(k, m, 4)
            np.multiply(gy, abcd[..., 3], out=t)
            t += abcd[..., 1]
            t *= gx
            t += abcd[..., 0]
            np.multiply(gy, abcd[..., 2], out=gx)
            t += gx
        else:
            np.copyto(i, g, casting="unsafe")         # floor: the coordinates are ≥ 0
            iy *= stride
            iy += ix
            # every index is inside the table (the coordinates are clamped): "clip" skips the
            # bounds check that "raise" makes on every read
            flat.take(iy, out=t, mode="clip")
        t.sum(axis=1, dtype=np.float64, out=sums[r0:r1])
    return _log_weights(sums, field, params)
