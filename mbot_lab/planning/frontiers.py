"""Frontiers: the edges of the explored map (report II.C.2).

A frontier cell is a free cell (log-odds < 0) with at least one unknown neighbour (log-odds = 0) among
its 8 neighbours. Frontier cells are grouped into connected components (8-connected,
``scipy.ndimage.label``); each component is one `Frontier`, with its size (cells) and its centroid
(the mean of its cell centres, in metres). The centroid of a curved frontier may lie in a wall or in
unknown space, which is why exploration plans to reachable cells *near* the frontier instead.

Example:
    >>> import numpy as np
    >>> from mbot_lab.occupancy_grid import OccupancyGrid
    >>> grid = OccupancyGrid(np.zeros((6, 6), np.int8), 0.0, 0.0, 0.1)
    >>> grid.cells[:, :3] = -50            # the left half is free, the right half unknown
    >>> [(f.size, f.centroid) for f in find_frontiers(grid)]
    [(6, (0.25, 0.3))]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

__all__ = ["Frontier", "frontier_mask", "find_frontiers"]

_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True, eq=False)
class Frontier:
    """One frontier. cells: (K, 2) int (row, col); centroid: (x, y) [m]; size = K."""

    cells: np.ndarray
    centroid: tuple[float, float]

    @property
    def size(self) -> int:
        return int(self.cells.shape[0])


def frontier_mask(grid) -> np.ndarray:
    """(H, W) bool: free cells with an unknown 8-neighbour (cells beyond the map edge are not unknown).

    The 3 × 3 dilation of the unknown cells (``ndimage.binary_dilation(unknown, 3 × 3)``, which
    tests/planning/test_frontiers.py checks it against) as a square's two 1-D passes of shifted
    ORs: a tenth of the time on an exploration's map.
    """
    unknown = grid.cells == 0
    near_unknown = unknown.copy()
    near_unknown[1:] |= unknown[:-1]
    near_unknown[:-1] |= unknown[1:]
    column = near_unknown.copy()           # the vertical pass, widened sideways next
    near_unknown[:, 1:] |= column[:, :-1]
    near_unknown[:, :-1] |= column[:, 1:]
    return (grid.cells < 0) & near_unknown


def find_frontiers(grid, min_size: int = 1, mask: np.ndarray | None = None) -> list[Frontier]:
    """The frontiers of an OccupancyGrid with at least `min_size` cells, largest first.

    Args:
        grid: the OccupancyGrid.
        min_size: smaller components (sensor noise) are dropped.
        mask: (H, W) bool frontier cells, if already computed (default `frontier_mask(grid)`).
    """
    if mask is None:
        mask = frontier_mask(grid)
    labels, count = ndimage.label(mask, structure=_EIGHT)
    if count == 0:
        return []
    rows, cols = np.nonzero(labels)
    ids = labels[rows, cols]
    order = np.argsort(ids, kind="stable")
    cells = np.column_stack([rows[order], cols[order]])   # (row, col), component after component
    sizes = np.bincount(ids, minlength=count + 1)[1:]
    ends = np.cumsum(sizes)
    # every centroid at once: the sums of integer cell indices are exact in float64 in any order,
    # so these are the components' means (np.mean) to the last bit
    x, y = grid.cell_to_world(np.bincount(ids, weights=cols, minlength=count + 1)[1:] / sizes,
                              np.bincount(ids, weights=rows, minlength=count + 1)[1:] / sizes)
    out = [Frontier(cells[b - n:b], (round(float(x[k]), 9), round(float(y[k]), 9)))
           for k, (n, b) in enumerate(zip(sizes.tolist(), ends.tolist())) if n >= min_size]
    out.sort(key=lambda f: -f.size)
    return out
