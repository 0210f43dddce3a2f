"""The occupancy grid as a graph, and scipy's Dijkstra over it: the planner's weighted fast path.

The cells are 8-connected (4-connected on request): a straight step is 1 cell long, a diagonal
step √2, and a diagonal step needs both cells beside it free (no corner cutting). With a cell cost
m ≥ 1 (the planner's wall term, `mbot_lab.planning.astar`), a step u → v costs its length ×
(m(u) + m(v)) / 2. The octile distance (`octile_distance`) is the exact length of the shortest
path on a free grid, so it is the admissible, consistent h of A* for any m ≥ 1.

`grid_graph` builds the graph as a scipy CSR matrix with numpy (one slice per move) and
`graph_path` runs scipy's Dijkstra (C) on it: what `Planner.plan` does when the wall cost is on
(the default), with the same cost as the plain A* `mbot_lab.planning.astar.a_star`.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import dijkstra

__all__ = ["MOVES", "SQRT2", "graph_path", "grid_graph", "octile_distance"]

SQRT2 = math.sqrt(2.0)
MOVES = ((0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1))


def octile_distance(a, b) -> float:
    """Octile distance between cells a and b (row, col), the h of A*:
    max(|Δr|, |Δc|) + (√2 − 1)·min(|Δr|, |Δc|), written |Δr| + |Δc| + (√2 − 2)·min(|Δr|, |Δc|)."""
    dr, dc = abs(a[0] - b[0]), abs(a[1] - b[1])
    return dr + dc + (SQRT2 - 2.0) * min(dr, dc)


def grid_graph(free: np.ndarray, diagonal: bool = True, cell_cost: np.ndarray | None = None):
    """CSR adjacency (H·W, H·W) of the free cells: straight steps 1, diagonal √2, no corner cutting.

    With `cell_cost` (H, W) ≥ 1, a step u → v costs its length × (cost[u] + cost[v]) / 2.
    """
    rows, cols = free.shape
    idx = np.arange(rows * cols).reshape(rows, cols)
    sources, targets, weights = [], [], []
    moves = MOVES if diagonal else MOVES[:4]
    for dr, dc in moves:
        r0, r1 = max(0, -dr), rows - max(0, dr)
        c0, c1 = max(0, -dc), cols - max(0, dc)
        ok = free[r0:r1, c0:c1] & free[r0 + dr:r1 + dr, c0 + dc:c1 + dc]
        if dr and dc:
            ok &= free[r0 + dr:r1 + dr, c0:c1] & free[r0:r1, c0 + dc:c1 + dc]
        a = idx[r0:r1, c0:c1][ok]
        b = idx[r0 + dr:r1 + dr, c0 + dc:c1 + dc][ok]
        length = SQRT2 if dr and dc else 1.0
        if cell_cost is None:
            w = np.full(a.shape, length)
        else:
            flat = cell_cost.ravel()
            w = length * 0.5 * (flat[a] + flat[b])
        sources.append(a)
        targets.append(b)
        weights.append(w)
    n = rows * cols
    return sparse.csr_matrix((np.concatenate(weights), (np.concatenate(sources),
                                                         np.concatenate(targets))), shape=(n, n))


def graph_path(graph, cols: int, start, goal, *, limit: float = np.inf,
               unweighted: bool = False) -> list[tuple[int, int]] | None:
    """The cheapest cell path from `start` to `goal` (row, col) on a `grid_graph` of a grid with
    `cols` columns, or None when there is none costing at most `limit` [cells].

    Args:
        unweighted: count steps instead of costs (breadth-first, for the 4-connected grid).
    """
    a, b = start[0] * cols + start[1], goal[0] * cols + goal[1]
    dist, pred = dijkstra(graph, indices=a, return_predecessors=True, limit=limit,
                          unweighted=unweighted)
    if not np.isfinite(dist[b]):
        return None
    path = [b]
    while path[-1] != a:
        path.append(int(pred[path[-1]]))
    return [divmod(p, cols) for p in reversed(path)]
