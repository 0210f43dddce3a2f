"""A* path planning on the occupancy grid (report II.C.1).

The grid is a graph of 8-connected cells. A straight step costs 1 cell, a diagonal step √2 cells,
and a diagonal step needs both cells beside it free (no corner cutting). A cell is *blocked* when
the robot's body cannot stand on it: its obstacle distance is at most the robot radius
(``d(c) ≤ r``, 0.1 m by default). A* (`a_star`) expands nodes in order of

    f(n) = g(n) + h(n),   g = path cost from the start,
    h(n) = octile distance to the goal = max(|Δr|, |Δc|) + (√2 − 1)·min(|Δr|, |Δc|),

which is exact on a free grid, so it is admissible and consistent.

The report's robot hugged walls because its cost was distance alone. `plan` adds a wall term: a
step u → v costs its length times the mean of its two cells'

    m(v) = 1 + w · ((d_safe − d(v)) / (d_safe − r))^p     for r < d(v) < d_safe,   1 beyond,

so the planner keeps ``d_safe`` from walls where the map lets it and still squeezes through a
doorway where it must (w = ``PlannerParams.wall_weight``; w = 0 gives the shortest path). Since
m ≥ 1, the octile h still never overestimates.

Two entry points:

- `plan(grid, start, goal, params)` (or a `Planner` kept per map): start and goal in metres,
  returns a `PlanResult` with the poses (N, 3) or the reason there is no path.
- `plan_cells(blocked, start, goal, diagonal=True)`: the cell-level planner with pure distance
  cost used by the benchmarks.

Both run fast paths that find paths of the same cost as `a_star` (tests/planning/test_fast_paths.py
checks it on the BotLab and MovingAI cases): Jump Point Search without the wall cost
(`mbot_lab.planning.jps`), scipy's Dijkstra on the grid as a sparse graph with it
(`mbot_lab.planning.grid_graph`).

Example:
    >>> import numpy as np
    >>> blocked = np.zeros((5, 5), bool); blocked[1:4, 2] = True
    >>> path = a_star(blocked, (2, 0), (2, 4))
    >>> path[0], path[-1], len(path)
    ((2, 0), (2, 4), 7)
    >>> path_length(plan_cells(blocked, (2, 0), (2, 4))) == path_length(path)   # its fast path
    True
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field

import numpy as np

from mbot_lab.component_set import REFERENCES, ComponentSet
from mbot_lab.geometry import path_length
from mbot_lab.planning.grid_graph import MOVES, SQRT2, graph_path, grid_graph, octile_distance
from mbot_lab.planning.jps import CellSearch
from mbot_lab.planning.obstacle_distance import obstacle_distances
from mbot_lab.planning.pruning import PruneParams, segment_is_clear

# The component's interface (its stub has the same); the helpers below it are shared utilities.
__all__ = ["PlannerParams", "PlanResult", "Planner", "plan", "plan_cells"]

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
        prune: thin the path with planning.pruning's `prune_path` (Δs, Δθ below).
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


def blocked_cells(grid, distances: np.ndarray | None = None,
                  params: PlannerParams = PlannerParams()) -> np.ndarray:
    """(H, W) bool: cells the robot cannot stand on (obstacle distance ≤ robot radius, optionally unknown)."""
    if distances is None:
        distances = obstacle_distances(grid)
    blocked = distances <= params.robot_radius
    if params.unknown_is_blocked:
        blocked |= grid.cells == 0
    return blocked


def a_star(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int],
           cell_cost: np.ndarray | None = None) -> list[tuple[int, int]] | None:
    """The cheapest cell path from `start` to `goal` (row, col) avoiding `blocked`, or None.

    A step costs its length (1 or √2 cells) × the mean m of its two cells (`cell_cost` (H, W),
    default 1): the cost `Planner.cost_of` measures. The open heap is ordered by f = g + h;
    h (octile) never overestimates, so the goal's first pop ends the cheapest path.
    """
    rows, cols = blocked.shape
    start, goal = (int(start[0]), int(start[1])), (int(goal[0]), int(goal[1]))
    for r, c in (start, goal):
        if not (0 <= r < rows and 0 <= c < cols) or blocked[r, c]:
            return None
    g = {start: 0.0}                  # best cost found so far from the start
    parent = {start: None}
    heap = [(octile_distance(start, goal), start)]
    closed = set()
    while heap:
        _, node = heapq.heappop(heap)
        if node == goal:
            path = [goal]
            while parent[path[-1]] is not None:
                path.append(parent[path[-1]])
            return path[::-1]
        if node in closed:
            continue                  # an older, costlier entry of a cell already expanded
        closed.add(node)
        r, c = node
        for dr, dc in MOVES:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < rows and 0 <= nc < cols) or blocked[nr, nc]:
                continue
            if dr and dc and (blocked[r, nc] or blocked[nr, c]):
                continue              # no corner cutting
            step = SQRT2 if dr and dc else 1.0
            if cell_cost is not None:
                step *= 0.5 * (cell_cost[r, c] + cell_cost[nr, nc])   # the wall term
            cost = g[node] + step
            if cost < g.get((nr, nc), math.inf):
                g[(nr, nc)], parent[(nr, nc)] = cost, node
                heapq.heappush(heap, (cost + octile_distance((nr, nc), goal), (nr, nc)))
    return None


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

    `a_star` without a wall cost, by its fast path (`mbot_lab.planning.jps.CellSearch`, set up for
    one query: no components labelled, the jumps scanned instead of tabled); keep a
    `CellSearch` (or a `Planner`) to plan again on the same grid without preparing it again.
    """
    return CellSearch(np.asarray(blocked, dtype=bool), components=False, tables=False).path(
        start, goal, diagonal)


# -- the planner in metres -------------------------------------------------------------------------


class Planner:
    """A* on one occupancy grid: obstacle distances, blocked cells and the cost graph computed once.

    Args:
        grid: the OccupancyGrid.
        params: PlannerParams.
        distances: (H, W) obstacle distances [m], if already computed (planning.obstacle_distance).
        components: the ComponentSet this planner takes planning.obstacle_distance and
            planning.pruning from (default `REFERENCES`); the stack hands its registry, so a
            student's version of either is the one this planner uses.
    """

    def __init__(self, grid, params: PlannerParams = PlannerParams(),
                 distances: np.ndarray | None = None, components: ComponentSet = REFERENCES):
        self.grid = grid
        self.params = params
        self._pruning = components.load("planning.pruning")
        if distances is None:
            distances = components.load("planning.obstacle_distance").obstacle_distances(grid)
        self.distances = np.asarray(distances, dtype=float)
        self.blocked = blocked_cells(grid, self.distances, params)
        self.free = ~self.blocked
        self._graph = None
        self._search = None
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
    def search(self) -> CellSearch:
        """The shortest-path search of this map's blocked cells (components, jumps): scanning for
        its jumps until `prepare` builds their tables, since a planner made for a map that changes
        (the explorer's, one per map) plans only a few times on it."""
        if self._search is None:
            self._search = CellSearch(self.blocked, tables=False)
        return self._search

    @property
    def labels(self) -> np.ndarray:
        """(H, W) int: connected component of the free space containing each cell (0 = blocked)."""
        return self.search.labels

    def prepare(self) -> "Planner":
        """Compute now what plans on this map need (components, jump tables, cost graph), as the
        course's ``setMap`` does, so that the first plan is not slower than the others and every
        plan reads its jumps from tables."""
        self.search.prepare()
        if self.params.wall_weight > 0:
            self.graph()
        return self

    def graph(self):
        """The free cells as a CSR graph (`grid_graph`), steps weighted by the wall term."""
        if self._graph is None:
            cost = self.cell_cost if self.params.wall_weight > 0 else None
            self._graph = grid_graph(self.free, True, cost)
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
            cells = self.search.path(s, g)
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
        """`a_star` with the wall cost, by Dijkstra on `graph`, searching no farther than the cost
        of the shortest path (`search`), which bounds the optimum."""
        if s == g:
            return [s]
        shortest = self.search.path(s, g)
        if shortest is None:
            return None
        shortest_cost = self.cost_of(np.asarray(shortest))
        if shortest_cost <= path_length(shortest) * self.grid.meters_per_cell * (1 + 1e-12):
            return shortest  # it never comes near a wall: no path can cost less
        limit = shortest_cost / self.grid.meters_per_cell * (1 + 1e-9) + 1e-9  # graph is in cells
        cheapest = graph_path(self.graph(), self.grid.width, s, g, limit=limit)
        return shortest if cheapest is None else cheapest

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
