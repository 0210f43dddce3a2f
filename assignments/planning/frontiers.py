"""Frontiers (report II.C.2) — your version.

A frontier cell is a free cell (log-odds < 0) with an unknown (log-odds = 0) cell among its 8
neighbours. Group frontier cells into 8-connected components (``scipy.ndimage.label`` with a 3×3
structure); each component is a Frontier with its cells and centroid (mean of the cell centres, m).

Cells are (row, col) = (cy, cx), indexing grid.cells[row, col]; the centroid is
``grid.cell_to_world(mean col, mean row)`` (OccupancyGrid.cell_to_world takes (cx, cy)) as floats
rounded to 9 decimals. `Frontier.cells` is (K, 2) int in row-major order (np.nonzero's);
`Frontier.centroid` is (x, y); `Frontier.size` = K.

Run it: ``mbot-lab check planning.frontiers``; ``mbot-lab sim --world small-dungeon --task explore
--student planning.frontiers`` (exploration picks targets from your frontiers; without --student it
runs the reference, to compare) or ``mbot-lab tui --world small-dungeon --student planning.frontiers``.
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

    Args:
        mask: (H, W) bool frontier cells if already computed (default frontier_mask(grid)).
    Returns:
        list of Frontier(cells (K, 2) int (row, col), centroid (x, y) [m]), sorted by size,
        largest first; equal sizes keep the order of scipy.ndimage.label's labels. [] when there
        is no frontier.
    """
    raise NotImplementedError
