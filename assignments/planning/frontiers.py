"""Frontiers (report II.C.2) — your version.

A frontier cell is a free cell (log-odds < 0) with an unknown (log-odds = 0) cell among its 8
neighbours. Group frontier cells into 8-connected components (``scipy.ndimage.label`` with a 3×3
structure); each component is a Frontier with its cells and centroid (mean of the cell centres, m).
"""

from __future__ import annotations

import numpy as np

from mbot_lab.planning.frontiers import Frontier

__all__ = ["Frontier", "frontier_mask", "find_frontiers"]


def frontier_mask(grid) -> np.ndarray:
    """(H, W) bool: free cells with an unknown 8-neighbour (cells beyond the map edge are not unknown)."""
    raise NotImplementedError


def find_frontiers(grid, min_size: int = 1, mask: np.ndarray | None = None) -> list[Frontier]:
    """The frontiers of an OccupancyGrid with at least `min_size` cells, largest first.

    Returns:
        list of Frontier(cells (K, 2) int (row, col), centroid (x, y) [m]).
    """
    raise NotImplementedError
