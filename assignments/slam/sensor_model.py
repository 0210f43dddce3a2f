"""Student stub: scan likelihood of each particle against the map (report II.B.2.b), as log-weights."""

from __future__ import annotations

import numpy as np

from mbot_lab.slam.occupancy_grid import OccupancyGrid
from mbot_lab.slam.sensor_model import ScoreField, SensorParams

__all__ = ["SensorParams", "ScoreField", "build_field", "endpoint_cells", "log_likelihood"]


def build_field(grid: OccupancyGrid, params: SensorParams = SensorParams()) -> ScoreField:
    """The per-cell beam score of the chosen model, computed once per map update.

    likelihood_field: d = distance [m] of each cell to the nearest cell with log-odds >
    params.occupied_threshold (scipy.ndimage.distance_transform_edt), capped at max_distance;
    score = log(z_hit · exp(−d² / 2σ²) + z_rand).
    endpoint (the report's): score = l^1.5 where the log-odds l > 0, else endpoint_floor.

    Return ScoreField(table, origin_x, origin_y, meters_per_cell, model) where table is the
    (H + 2, W + 2) float32 score padded by one cell on every side with the score of "outside".
    """
    raise NotImplementedError


def endpoint_cells(particles: np.ndarray, local_endpoints: np.ndarray, field: ScoreField) -> np.ndarray:
    """(N, M) flat indices into field.table of each particle's beam endpoints.

    The endpoint of beam j for particle (x, y, θ): (x + cos θ·u_j − sin θ·v_j, y + sin θ·u_j +
    cos θ·v_j) for (u_j, v_j) = local_endpoints[j] in the robot frame. Convert to padded cell
    indices (+1), clamp to [0, W+1] × [0, H+1], flatten as row·(W + 2) + column.
    """
    raise NotImplementedError


def log_likelihood(particles: np.ndarray, local_endpoints: np.ndarray, field: ScoreField,
                   params: SensorParams = SensorParams()) -> np.ndarray:
    """(N,) log-weights: likelihood_field → β · Σ_j score_j; endpoint → log Σ_j score_j.

    Use every params.beam_stride-th beam. No loop over particles: gather the scores of the
    (N, M) endpoint cells at once.
    """
    raise NotImplementedError
