"""Path pruning (report II.C.1) — your version.

Walk the path from the start; drop waypoint P_i when it is close to the last kept waypoint K in
position and heading,

    ‖P_i − K‖ < Δs   and   |wrap(θ_i − θ_K)| < Δθ        (Δs = 0.2 m, Δθ = 0.5 rad),

but only if the straight segment from K to P_{i+1} crosses no blocked cell. Keep the first and the
last pose; recompute each kept pose's θ as the heading of the segment leaving it (the last keeps its θ).
"""

from __future__ import annotations

import numpy as np

from mbot_lab.planning.pruning import PruneParams

__all__ = ["PruneParams", "prune_path", "segment_is_clear"]


def segment_is_clear(a, b, blocked: np.ndarray, grid, step_cells: float = 0.1) -> bool:
    """True when every point of segment a → b (x, y) [m] lies in a cell inside the grid that is not
    blocked ((H, W) bool). Sample points every `step_cells` cells, both ends included."""
    raise NotImplementedError


def prune_path(poses: np.ndarray, blocked: np.ndarray, grid,
               params: PruneParams = PruneParams()) -> np.ndarray:
    """Thin a path of poses (N, 3) [x m, y m, θ rad]; return (M, 3), M ≤ N, same first and last pose."""
    raise NotImplementedError
