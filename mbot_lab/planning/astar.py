"""A* path planning on the occupancy grid (report II.C.1).

The grid is a graph of 8-connected cells. A straight step costs 1 cell, a diagonal step √2 cells,
and a diagonal step needs both cells beside it free (no corner cutting). A cell is *blocked* when
the robot's body cannot stand on it: its obstacle distance is at most the robot radius
(``d(c) ≤ r``, 0.1 m by default). A* expands nodes in order of

    f(n) = g(n) + h(n),   g = path cost from the start,
    h(n) = octile distance to the goal = max(|Δr|, |Δc|) + (√2 − 1)·min(|Δr|, |Δc|),

which is exact on a free grid, so it is admissible and consistent.

The report's robot hugged walls because its cost was distance alone. `plan` adds a wall term: a
step into cell v costs its length times

    m(v) = 1 + w · ((d_safe − d(v)) / (d_safe − r))^p     for r < d(v) < d_safe,   1 beyond,

so the planner keeps ``d_safe`` from walls where the map lets it and still squeezes through a
doorway where it must (w = ``PlannerParams.wall_weight``; w = 0 gives the shortest path).

Two entry points:

- `plan(grid, start, goal, params)` (or a `Planner` kept per map): start and goal in metres,
  returns a `PlanResult` with the poses (N, 3) or the reason there is no path.
- `plan_cells(blocked, start, goal, diagonal=True)`: the cell-level planner with pure distance
  cost used by the benchmarks. It answers "no path" at once when start and goal lie in different
  connected components of the free space (``scipy.ndimage.label``: with no corner cutting,
  8-connected reachability is 4-connected reachability), and searches with Jump Point Search
  (Harabor & Grastien, AAAI 2011 / ICAPS 2014, the no-corner-cutting rules), an A* that expands only
  the cells where an optimal path may turn, with the straight "jumps" looked up in tables computed
  once per grid with numpy. It returns an optimal path like plain A*, with far fewer expansions.

Example:
    >>> import numpy as np
    >>> blocked = np.zeros((5, 5), bool); blocked[1:4, 2] = True
    >>> path = plan_cells(blocked, (2, 0), (2, 4))
    >>> path[0], path[-1], len(path)
    ((2, 0), (2, 4), 7)
"""

from __future__ import annotations

import hashlib
import heapq
from array import array
import math
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage, sparse
from scipy.sparse.csgraph import dijkstra

from mbot_lab.planning.obstacle_distance import obstacle_distances
from mbot_lab.planning.pruning import PruneParams, segment_is_clear

# The component's interface (its stub has the same); the helpers below it are shared utilities.
__all__ = ["PlannerParams", "PlanResult", "Planner", "plan", "plan_cells"]

SQRT2 = math.sqrt(2.0)

# Why a plan failed (PlanResult.reason); REASON_TEXT holds the sentence shown to the user.
OK = "ok"
START_OUTSIDE = "start_outside_map"
GOAL_OUTSIDE = "goal_outside_map"
START_BLOCKED = "start_blocked"
GOAL_BLOCKED = "goal_blocked"
UNREACHABLE = "goal_unreachable"
REASON_TEXT = {
    OK: "path found",
    START_OUTSIDE: "the start is outside the map",
    GOAL_OUTSIDE: "the goal is outside the map",
    START_BLOCKED: "the start is closer than the robot radius to an obstacle",
    GOAL_BLOCKED: "the goal is closer than the robot radius to an obstacle",
    UNREACHABLE: "the goal cannot be reached from the start",
}


@dataclass(frozen=True)
class PlannerParams:
    """Planner settings.

    Args:
        robot_radius: cells with obstacle distance ≤ this are blocked [m].
        safe_distance: beyond this obstacle distance a cell has no wall cost [m].
        wall_weight: w of the wall term m(v) (0 = shortest path, as the report's planner).
        wall_exponent: p of the wall term.
        unknown_is_blocked: treat unknown cells (log-odds 0) as blocked (exploration does; the
            BotLab test grids mark free space as unknown, so the test does not).
        prune: thin the path with `prune_path` (Δs, Δθ below).
        prune_distance: Δs [m].
        prune_angle: Δθ [rad].
    """

    robot_radius: float = 0.1
    safe_distance: float = 0.3
    wall_weight: float = 3.0
    wall_exponent: float = 2.0
    unknown_is_blocked: bool = False
    prune: bool = True
    prune_distance: float = 0.2
    prune_angle: float = 0.5


@dataclass(frozen=True, eq=False)
class PlanResult:
    """A plan: poses (N, 3) [x m, y m, θ rad] from start to goal when ``ok``, else empty and a reason.

    cells: (M, 2) int (row, col) of the unpruned cell path; cost: its cost [m] including the wall term.
    """

    reason: str
    poses: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    cells: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    cost: float = math.inf

    @property
    def ok(self) -> bool:
        return self.reason == OK

    @property
    def message(self) -> str:
        return REASON_TEXT.get(self.reason, self.reason)


def octile_distance(a, b) -> float:
    """Octile distance between cells a and b (row, col): the h of the report's A*."""
    dr, dc = abs(a[0] - b[0]), abs(a[1] - b[1])
    return max(dr, dc) + (SQRT2 - 1.0) * min(dr, dc)


def path_length(cells) -> float:
    """Length of a cell path in cells (1 per straight step, √2 per diagonal step)."""
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    if len(cells) < 2:
        return 0.0
    steps = np.abs(np.diff(cells, axis=0))
    diagonal = (steps[:, 0] == 1) & (steps[:, 1] == 1)
    return float(np.count_nonzero(diagonal) * SQRT2 + np.count_nonzero(~diagonal))


def blocked_cells(grid, distances: np.ndarray | None = None,
                  params: PlannerParams = PlannerParams()) -> np.ndarray:
    """(H, W) bool: cells the robot cannot stand on (obstacle distance ≤ robot radius, optionally unknown)."""
    if distances is None:
        distances = obstacle_distances(grid)
    blocked = distances <= params.robot_radius
    if params.unknown_is_blocked:
        blocked |= grid.cells == 0
    return blocked


# -- the cell-level planner ------------------------------------------------------------------------


class _GridIndex:
    """What `plan_cells` precomputes once per blocked grid: components and JPS jump tables.

    The grid is padded with one ring of blocked cells so that no step needs a bounds check; cells are
    flat indices ``(row + 1) · Wp + (col + 1)`` into the padded grid.
    """

    def __init__(self, blocked: np.ndarray):
        rows, cols = blocked.shape
        self.shape = (rows, cols)
        padded = np.ones((rows + 2, cols + 2), dtype=bool)
        padded[1:-1, 1:-1] = blocked
        self.wp = cols + 2
        self.blocked = padded.ravel()
        # bytes and array.array index as fast as lists in the search loop and build in a memcpy.
        self.blocked_list = self.blocked.tobytes()
        # With no corner cutting a diagonal step needs both side cells free, so 8-connected
        # reachability equals 4-connected reachability: label's default structure.
        self.labels, _ = ndimage.label(~blocked)
        wp = self.wp
        # stop[d][c] for a straight direction d: k > 0 when the first jump point along d is k steps
        # away, −k when the k-th cell along d is blocked (the jump dies at k − 1).
        self.stop = {}
        for (dr, dc) in ((0, 1), (0, -1), (1, 0), (-1, 0)):
            self.stop[(dr, dc)] = array("i", _jump_table(padded, dr, dc).astype(np.int32).tobytes())
        self.offset = {(dr, dc): dr * wp + dc for dr in (-1, 0, 1) for dc in (-1, 0, 1)}
        self._graph4 = None

    def flat(self, cell) -> int:
        return (int(cell[0]) + 1) * self.wp + int(cell[1]) + 1

    def graph4(self):
        if self._graph4 is None:
            self._graph4 = _grid_graph(~self.blocked.reshape(self.shape[0] + 2, -1)[1:-1, 1:-1],
                                       diagonal=False)
        return self._graph4


def _jump_table(padded: np.ndarray, dr: int, dc: int) -> np.ndarray:
    """The JPS straight-jump table for direction (dr, dc) on a padded blocked grid (see _GridIndex).

    A cell c is a jump point for a straight move along d when the move into c has a forced
    neighbour: a side cell s = c ± q (q ⟂ d) is free while the cell behind it, s − d, is blocked, so
    the diagonal that would have reached s without passing c is impossible.
    """
    # Rotate the grid so that d points along +rows: numpy scans axis 0 fastest.
    turns = {(1, 0): 0, (0, -1): 1, (-1, 0): 2, (0, 1): 3}[(dr, dc)]
    g = np.ascontiguousarray(np.rot90(padded, turns))
    free = ~g
    forced = np.zeros_like(g)
    # side cells: the columns left and right; "behind": the previous row.
    forced[1:, 1:-1] = free[1:, 1:-1] & ((free[1:, :-2] & g[:-1, :-2]) | (free[1:, 2:] & g[:-1, 2:]))
    # Code each event cell as 2·row + (1 for a jump point, 0 for a blocked cell): the running
    # minimum from below then gives both the nearest event's row and its kind.
    big = np.int32(1 << 30)
    rows = np.arange(g.shape[0], dtype=np.int32)[:, None]
    codes = np.where(g, 2 * rows, np.where(forced, 2 * rows + 1, big)).astype(np.int32)
    after = np.minimum.accumulate(codes[::-1], axis=0)[::-1]
    nxt = np.full_like(after, big)
    nxt[:-1] = after[1:]          # the nearest event strictly after each row
    k = np.where(nxt < big, (nxt >> 1) - rows, 1)   # the padding row: never queried
    table = np.where(nxt & 1, k, -k).astype(np.int32)
    return np.rot90(table, -turns)


_INDEX_CACHE: "OrderedDict[tuple, _GridIndex]" = OrderedDict()
_INDEX_CACHE_SIZE = 8


def _index_for(blocked: np.ndarray) -> _GridIndex:
    """The precomputed index of a blocked grid, memoised on its contents (a map is planned on many times)."""
    blocked = np.ascontiguousarray(blocked, dtype=bool)
    key = (blocked.shape, hashlib.blake2b(np.packbits(blocked).tobytes(), digest_size=16).digest())
    index = _INDEX_CACHE.get(key)
    if index is None:
        index = _GridIndex(blocked)
        _INDEX_CACHE[key] = index
        if len(_INDEX_CACHE) > _INDEX_CACHE_SIZE:
            _INDEX_CACHE.popitem(last=False)
    else:
        _INDEX_CACHE.move_to_end(key)
    return index


_ALL_DIRECTIONS = ((0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1))


def plan_cells(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int], *,
               diagonal: bool = True) -> list[tuple[int, int]] | None:
    """Shortest cell path from `start` to `goal` avoiding `blocked`, or None when there is none.

    Args:
        blocked: (rows, cols) bool, True where the robot cannot be.
        start, goal: (row, col).
        diagonal: 8-connected with octile costs and no corner cutting (True), or 4-connected.

    Returns:
        The cells [(row, col), ...] from start to goal inclusive, consecutive cells adjacent, of
        minimal length (straight step 1, diagonal √2); None when start or goal is outside the grid
        or blocked, or they are not connected.

    The per-grid preparation (components, jump tables: a few ms on a 300 × 300 grid) is memoised
    on the grid's contents for the last 8 grids, so planning again on the same map skips it.
    """
    blocked = np.asarray(blocked, dtype=bool)
    rows, cols = blocked.shape
    for r, c in (start, goal):
        if not (0 <= r < rows and 0 <= c < cols) or blocked[r, c]:
            return None
    index = _index_for(blocked)
    if index.labels[start[0], start[1]] != index.labels[goal[0], goal[1]]:
        return None
    start, goal = (int(start[0]), int(start[1])), (int(goal[0]), int(goal[1]))
    if start == goal:
        return [start]
    if not diagonal:
        return _bfs_path(index, start, goal)
    return _jps(index, start, goal)


def _bfs_path(index: _GridIndex, start, goal):
    cols = index.shape[1]
    s, g = start[0] * cols + start[1], goal[0] * cols + goal[1]
    _, pred = dijkstra(index.graph4(), indices=s, return_predecessors=True, unweighted=True)
    path = [g]
    while path[-1] != s:
        path.append(int(pred[path[-1]]))
    return [divmod(p, cols) for p in reversed(path)]


def _jps(index: _GridIndex, start, goal):
    """Jump Point Search (no corner cutting) between two connected free cells; returns the cell path."""
    blocked = index.blocked_list
    stop = index.stop
    wp = index.wp
    s = index.flat(start)
    t = index.flat(goal)
    tr, tc = divmod(t, wp)

    def h(node):
        r, c = divmod(node, wp)
        dr, dc = abs(r - tr), abs(c - tc)
        return dr + dc + (SQRT2 - 2.0) * min(dr, dc)

    def straight(node, dr, dc):
        """Cell reached by jumping from node along (dr, dc): (cell, steps), or None."""
        k = stop[(dr, dc)][node]
        r, c = divmod(node, wp)
        if dr == 0:
            if r == tr:
                ahead = (tc - c) * dc
                if 0 < ahead and (ahead <= k if k > 0 else ahead < -k):
                    return t, ahead
        elif c == tc:
            ahead = (tr - r) * dr
            if 0 < ahead and (ahead <= k if k > 0 else ahead < -k):
                return t, ahead
        if k > 0:
            return node + k * (dr * wp + dc), k
        return None

    def hits(node, dr, dc):
        """True when a straight jump from node along (dr, dc) reaches a jump point or the goal."""
        k = stop[(dr, dc)][node]
        if k > 0:
            return True
        r, c = divmod(node, wp)
        if dr == 0:
            return r == tr and 0 < (tc - c) * dc < -k
        return c == tc and 0 < (tr - r) * dr < -k

    def diagonal_jump(node, dr, dc):
        step, side_r, side_c = dr * wp + dc, dr * wp, dc
        n = 0
        c = node
        while True:
            if blocked[c + step] or blocked[c + side_r] or blocked[c + side_c]:
                return None
            c += step
            n += 1
            if c == t or hits(c, dr, 0) or hits(c, 0, dc):
                return c, n

    g_best = {s: 0.0}
    parent = {s: (-1, None)}
    closed = set()
    heap = [(h(s), 0.0, s, None)]
    while heap:
        _, g, node, direction = heapq.heappop(heap)
        if node == t:
            break
        if (node, direction) in closed or g > g_best[node] + 1e-9:
            continue
        closed.add((node, direction))
        if direction is None:
            successors = _ALL_DIRECTIONS
        else:
            dr, dc = direction
            if dr and dc:
                successors = ((dr, dc), (dr, 0), (0, dc))
            else:
                successors = [direction]
                # forced neighbours: a free side cell whose cell behind is blocked.
                back = -(dr * wp + dc)
                for q in ((1, 0), (-1, 0)) if dr == 0 else ((0, 1), (0, -1)):
                    side = q[0] * wp + q[1]
                    if not blocked[node + side] and blocked[node + back + side]:
                        successors.append(q)
                        successors.append((dr + q[0], dc + q[1]))
        for dr, dc in successors:
            if dr and dc:
                found = diagonal_jump(node, dr, dc)
                cost = SQRT2
            else:
                found = straight(node, dr, dc)
                cost = 1.0
            if found is None:
                continue
            nxt, steps = found
            g2 = g + steps * cost
            if g2 < g_best.get(nxt, math.inf) - 1e-9:
                g_best[nxt] = g2
                parent[nxt] = (node, (dr, dc))
                heapq.heappush(heap, (g2 + h(nxt), g2, nxt, (dr, dc)))
            elif abs(g2 - g_best[nxt]) <= 1e-9 and (nxt, (dr, dc)) not in closed:
                # an equally short arrival from another direction has other successors: keep it.
                heapq.heappush(heap, (g2 + h(nxt), g2, nxt, (dr, dc)))
    else:
        return None
    if t not in parent:
        return None
    # Unfold the jump points into consecutive cells.
    jumps = [t]
    while parent[jumps[-1]][0] != -1:
        jumps.append(parent[jumps[-1]][0])
    jumps.reverse()
    cells = []
    for a, b in zip(jumps[:-1], jumps[1:]):
        ar, ac = divmod(a, wp)
        br, bc = divmod(b, wp)
        n = max(abs(br - ar), abs(bc - ac))
        sr, sc = (br > ar) - (br < ar), (bc > ac) - (bc < ac)
        cells.extend((ar - 1 + i * sr, ac - 1 + i * sc) for i in range(n))
    br, bc = divmod(t, wp)
    cells.append((br - 1, bc - 1))
    return cells


def _grid_graph(free: np.ndarray, diagonal: bool = True, cell_cost: np.ndarray | None = None):
    """CSR adjacency of the free cells: straight steps 1, diagonal √2, no corner cutting.

    With `cell_cost` (H, W) ≥ 1, a step u → v costs its length × (cost[u] + cost[v]) / 2.
    """
    rows, cols = free.shape
    idx = np.arange(rows * cols).reshape(rows, cols)
    sources, targets, weights = [], [], []
    moves = [(0, 1), (0, -1), (1, 0), (-1, 0)]
    if diagonal:
        moves += [(1, 1), (1, -1), (-1, 1), (-1, -1)]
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


# -- the planner in metres -------------------------------------------------------------------------


class Planner:
    """A* on one occupancy grid: obstacle distances, blocked cells and the cost graph computed once.

    Args:
        grid: the OccupancyGrid.
        params: PlannerParams.
        distances: (H, W) obstacle distances [m], if already computed (planning.obstacle_distance).
        registry: where planning.obstacle_distance and planning.pruning come from (default: the
            reference components), so a student's version of either is used by this planner.
    """

    def __init__(self, grid, params: PlannerParams = PlannerParams(),
                 distances: np.ndarray | None = None, registry=None):
        if registry is None:
            from mbot_lab.components import REFERENCE as registry
        self.grid = grid
        self.params = params
        self._pruning = registry.load("planning.pruning")
        if distances is None:
            distances = registry.load("planning.obstacle_distance").obstacle_distances(grid)
        self.distances = np.asarray(distances, dtype=float)
        self.blocked = blocked_cells(grid, self.distances, params)
        self.free = ~self.blocked
        self._graph = None
        self._labels = None
        self._cell_cost = None

    @property
    def cell_cost(self) -> np.ndarray:
        """(H, W) the wall-term multiplier m(v) ≥ 1 of every cell."""
        if self._cell_cost is None:
            self._cell_cost = self._wall_multiplier()
        return self._cell_cost

    def _wall_multiplier(self) -> np.ndarray:
        p = self.params
        span = max(p.safe_distance - p.robot_radius, 1e-9)
        closeness = np.clip((p.safe_distance - self.distances) / span, 0.0, 1.0)
        return 1.0 + p.wall_weight * closeness ** p.wall_exponent

    @property
    def labels(self) -> np.ndarray:
        """(H, W) int: connected component of the free space containing each cell (0 = blocked)."""
        if self._labels is None:
            self._labels, _ = ndimage.label(self.free)
        return self._labels

    def prepare(self) -> "Planner":
        """Compute now what plans on this map need (components, cost graph, jump tables), as the
        course's ``setMap`` does, so that the first plan is not slower than the others."""
        self.labels
        if self.params.wall_weight > 0:
            self.graph()
        _index_for(self.blocked)
        return self

    def graph(self):
        if self._graph is None:
            cost = self.cell_cost if self.params.wall_weight > 0 else None
            self._graph = _grid_graph(self.free, True, cost)
        return self._graph

    def cell_of(self, x: float, y: float) -> tuple[int, int] | None:
        """(row, col) of the cell containing (x, y) [m], or None outside the map."""
        cx, cy = self.grid.world_to_cell(x, y)
        return (cy, cx) if self.grid.contains(cx, cy) else None

    def check(self, start, goal) -> tuple[str, tuple | None, tuple | None]:
        """Why a plan from start to goal (x, y) [m] is impossible without searching, or OK."""
        s = self.cell_of(start[0], start[1])
        g = self.cell_of(goal[0], goal[1])
        if s is None:
            return START_OUTSIDE, s, g
        if g is None:
            return GOAL_OUTSIDE, s, g
        if self.blocked[s]:
            return START_BLOCKED, s, g
        if self.blocked[g]:
            return GOAL_BLOCKED, s, g
        if self.labels[s] != self.labels[g]:
            return UNREACHABLE, s, g
        return OK, s, g

    def plan(self, start, goal) -> PlanResult:
        """Plan from start (x, y[, θ]) to goal (x, y[, θ]) [m]; the result's poses end at the goal."""
        reason, s, g = self.check(start, goal)
        if reason != OK:
            return PlanResult(reason)
        if self.params.wall_weight > 0:
            cells = self._plan_weighted(s, g)
        else:
            cells = plan_cells(self.blocked, s, g)
        if cells is None:
            return PlanResult(UNREACHABLE)
        cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        poses = self._poses(cells, start, goal)
        if self.params.prune:
            poses = self._pruning.prune_path(
                poses, self.blocked, self.grid,
                PruneParams(self.params.prune_distance, self.params.prune_angle))
        return PlanResult(OK, poses, cells, self.cost_of(cells))

    def _plan_weighted(self, s, g):
        cols = self.grid.width
        a, b = s[0] * cols + s[1], g[0] * cols + g[1]
        if a == b:
            return [s]
        # The shortest path's weighted cost bounds the optimum: Dijkstra need look no further.
        shortest = plan_cells(self.blocked, s, g)
        if shortest is None:
            return None
        shortest_cost = self.cost_of(np.asarray(shortest))
        if shortest_cost <= path_length(shortest) * self.grid.meters_per_cell * (1 + 1e-12):
            return shortest  # it never comes near a wall: no path can cost less
        limit = shortest_cost / self.grid.meters_per_cell * (1 + 1e-9) + 1e-9  # graph is in cells
        dist, pred = dijkstra(self.graph(), indices=a, return_predecessors=True, limit=limit)
        if not np.isfinite(dist[b]):
            return shortest
        path = [b]
        while path[-1] != a:
            path.append(int(pred[path[-1]]))
        return [divmod(p, cols) for p in reversed(path)]

    def cost_of(self, cells: np.ndarray) -> float:
        """Cost of a cell path [m]: Σ step length × mean m(v) of its two cells (m = 1 with w = 0)."""
        cells = np.asarray(cells).reshape(-1, 2)
        if len(cells) < 2:
            return 0.0
        steps = np.abs(np.diff(cells, axis=0))
        length = np.where((steps[:, 0] == 1) & (steps[:, 1] == 1), SQRT2, 1.0)
        if self.params.wall_weight > 0:
            m = self.cell_cost[cells[:, 0], cells[:, 1]]
            length = length * 0.5 * (m[:-1] + m[1:])
        return float(length.sum() * self.grid.meters_per_cell)

    def _poses(self, cells: np.ndarray, start, goal) -> np.ndarray:
        x, y = self.grid.cell_to_world(cells[:, 1], cells[:, 0])
        xy = np.column_stack([np.atleast_1d(x), np.atleast_1d(y)])
        xy[0] = start[0], start[1]
        if len(xy) > 1:
            xy[-1] = goal[0], goal[1]
        else:
            xy = np.vstack([xy, [goal[0], goal[1]]])
        return with_headings(xy, goal[2] if len(goal) > 2 else None)


def with_headings(xy: np.ndarray, final_theta: float | None = None) -> np.ndarray:
    """(N, 3) poses from (N, 2) points: θ of each pose = heading of the segment leaving it."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    theta = np.zeros(len(xy))
    if len(xy) > 1:
        d = np.diff(xy, axis=0)
        heading = np.arctan2(d[:, 1], d[:, 0])
        theta[:-1] = heading
        theta[-1] = heading[-1]
    if final_theta is not None:
        theta[-1] = final_theta
    return np.column_stack([xy, theta])


def plan(grid, start, goal, params: PlannerParams = PlannerParams()) -> PlanResult:
    """Plan once on `grid` from start to goal (x, y[, θ]) [m]; keep a `Planner` to plan repeatedly.

    Returns:
        PlanResult: ``ok`` with poses (N, 3) [x m, y m, θ rad] from the start to the goal, or the
        reason there is none (START_OUTSIDE, GOAL_OUTSIDE, START_BLOCKED, GOAL_BLOCKED, UNREACHABLE).
    """
    return Planner(grid, params).plan(start, goal)


def path_is_safe(poses: np.ndarray, grid, distances: np.ndarray, robot_radius: float) -> bool:
    """True when every pose, and every point between consecutive poses, lies in a cell farther than
    `robot_radius` from the nearest obstacle (the BotLab astar_test's check)."""
    blocked = distances <= robot_radius
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    if len(poses) == 0:
        return False
    if len(poses) == 1:
        return segment_is_clear(poses[0, :2], poses[0, :2], blocked, grid)
    return all(segment_is_clear(a[:2], b[:2], blocked, grid) for a, b in zip(poses[:-1], poses[1:]))
