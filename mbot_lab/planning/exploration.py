"""Frontier exploration, then return home (report II.C.2).

The state machine (`Explorer`), fed the SLAM map and pose:

    EXPLORING ──(no reachable frontier left)──▶ RETURNING_HOME ──(within tolerance)──▶ COMPLETED
        │                                            │
        └────────(home unreachable)──────────────────┴──────────────▶ FAILED

While EXPLORING it keeps one target at a time and follows its path; it picks a new target only when

- the target is reached (within ``reach_tolerance``), or the robot has stopped short of it (no
  movement for ``stall_time``),
- the target's frontier is gone (fewer than ``gone_fraction`` of its cells are still frontier cells),
- or the path crosses a cell that the map now shows blocked (then it first plans a new path to the
  same goal, so that it does not hop between two frontiers) —

never on every map update (the report's robot replanned every tick and dithered). A robot outside
the map ends the exploration as FAILED, with the reason.

Picking a target: one Dijkstra from the robot's cell over the free space (unknown cells blocked, the
planner's wall cost included) gives the cost to every reachable cell. For each frontier the
candidates are the safe cells within ``candidate_radius`` of any of its cells (not only its
centroid, which may lie in a wall); a frontier is unreachable only when none of its candidates is
reachable. Among reachable frontiers the one with the lowest ``cost − size_bonus · size`` wins, and
its goal is its reachable candidate nearest its centroid. A frontier that stays after the robot
reached it (it cannot be seen from there) is not chosen again. When no frontier is reachable, the
robot plans back to its start pose.

`mbot_lab.nodes.exploration_node.ExplorationNode` puts the explorer on the bus.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage
from scipy.sparse.csgraph import dijkstra

from mbot_lab.component_set import REFERENCES, ComponentSet
from mbot_lab.geometry import Pose2D
from mbot_lab.messages import ExplorationStatus
from mbot_lab.planning import astar as reference_astar
from mbot_lab.planning import obstacle_distance as reference_distance

if TYPE_CHECKING:
    from mbot_lab.planning.astar import PlannerParams

__all__ = ["ExplorationParams", "Explorer",
           "EXPLORING", "RETURNING_HOME", "COMPLETED", "FAILED", "WAITING"]

WAITING = "waiting"                # no map or pose yet
EXPLORING = "exploring"
RETURNING_HOME = "returning_home"
COMPLETED = "completed"
FAILED = "failed"


@dataclass(frozen=True)
class ExplorationParams:
    """Settings of the explorer.

    Args:
        planner: PlannerParams for the paths (unknown cells are always treated as blocked; default
            the planner's, pruned with prune_distance and prune_angle).
        prune_distance, prune_angle: the default planner's pruning Δs [m] and Δθ [rad], longer than
            the report's 0.2 m: every waypoint costs the RTR controller a stop and two turns, and
            every kept segment is checked clear of blocked cells.
        min_frontier_size: frontiers with fewer cells are ignored (noise) [cells].
        candidate_radius: candidate goals lie within this of a frontier cell [m].
        min_goal_distance: candidates closer to the robot are skipped (no progress) [m].
        reach_tolerance: a target counts as reached within this distance [m].
        home_tolerance: the return home is complete within this distance [m].
        gone_fraction: the target frontier is gone when fewer of its cells are still frontier.
        size_bonus: metres of path cost one frontier cell is worth when ranking frontiers.
        min_unknown_area: a frontier whose unknown side within candidate_radius is smaller than
            this is a hole in the map (a wall's face, a corner the beams graze), not worth a trip [m²].
        stall_time: a target the robot has not come closer to for this long counts as reached
            (the controller stopped short of it) [s of message time].
        stall_distance, stall_turn: the robot has not moved while it stays within this distance
            [m] and turn [rad] of where it was.
        start_search_radius: when SLAM puts the robot in a blocked cell, plans start from the
            nearest free cell within this distance [m].
        home_attempts: plans home before giving up on getting within home_tolerance.
    """

    planner: PlannerParams | None = None
    prune_distance: float = 1.0
    prune_angle: float = 0.8
    min_frontier_size: int = 8
    candidate_radius: float = 0.3
    min_goal_distance: float = 0.2
    reach_tolerance: float = 0.1
    home_tolerance: float = 0.03
    gone_fraction: float = 0.3
    size_bonus: float = 0.0
    min_unknown_area: float = 0.0
    stall_time: float = 6.0
    stall_distance: float = 0.02
    stall_turn: float = 0.1
    start_search_radius: float = 0.3
    home_attempts: int = 3


@dataclass
class _Target:
    goal: tuple[float, float]
    frontier_cells: np.ndarray | None   # (K, 2) rows, cols of the frontier when it was picked
    path: np.ndarray                    # (N, 3) poses
    cells: np.ndarray                   # (M, 2) unpruned cell path


class Explorer:
    """The exploration state machine; call `update(grid, pose, utime)` on every map or pose.

    Args:
        params: ExplorationParams.
        components: the ComponentSet this explorer takes planning.astar, planning.frontiers and
            planning.obstacle_distance from, and hands on to the planners it makes (default
            `REFERENCES`; the exploration node hands the stack's registry).
    """

    def __init__(self, params: ExplorationParams | None = None, components: ComponentSet = REFERENCES):
        self.params = params or ExplorationParams()
        self.components = components
        self._astar = components.load("planning.astar")
        self._frontiers = components.load("planning.frontiers")
        self._distance = components.load("planning.obstacle_distance")
        base = self.params.planner or replace(self._astar.PlannerParams(),
                                              prune_distance=self.params.prune_distance,
                                              prune_angle=self.params.prune_angle)
        self.planner_params = replace(base, unknown_is_blocked=True)
        self.state = WAITING
        self.reason = "waiting for the first map and pose"
        self.home: Pose2D | None = None
        self.target: _Target | None = None
        self.unobservable: list[np.ndarray] = []   # frontier cells reached that did not go away
        self._unobservable_codes = (0, None, None)  # (entries, their sorted cell codes, owners)
        self.frontier_count = 0
        self.skipped_count = 0       # frontiers left out: reached once and still there
        self.unreachable_count = 0
        self.small_count = 0         # frontiers with too little unknown behind them
        self.plans = 0
        self._frontier_mask: np.ndarray | None = None   # the frontier cells of the last decision
        self._frontier_cells: np.ndarray | None = None
        self._progress = (None, 0)       # (pose when the robot last moved, utime then)
        self._home_plans = 0
        self._planner = None
        self._capped = None
        if (self._distance is reference_distance and self._astar is reference_astar
                and type(self.planner_params) is reference_astar.PlannerParams):
            p = self.planner_params
            # strictly above the radius (d ≤ r blocks), at or beyond d_safe (no wall term there)
            self._capped = reference_distance.CappedDistances(max(p.safe_distance, p.robot_radius) + 0.05)

    # -- the decision -------------------------------------------------------------------------------

    def update(self, grid, pose: Pose2D, utime: int = 0):
        """Advance the state machine; returns a new path (N, 3) to publish, or None to keep the old one."""
        if self.home is None:
            self.home = pose
        if self.state in (COMPLETED, FAILED):
            return None
        self._utime = utime
        key = (id(grid), getattr(grid, "utime", 0))
        if self._planner is not None and self._planner[0] == key:
            planner = self._planner[1]   # same map as the last decision (a pose update)
        else:
            planner = self._astar.Planner(grid, self.planner_params, self._distances(grid),
                                          self.components)
            self._planner = (key, planner)
        if planner.cell_of(pose.x, pose.y) is None:
            self.state = FAILED
            self.reason = (f"the robot ({pose.x:.2f}, {pose.y:.2f}) is outside the map "
                           f"(x {grid.extent[0]:g}..{grid.extent[1]:g}, y {grid.extent[2]:g}..{grid.extent[3]:g})")
            return None
        if self.state in (WAITING, EXPLORING):
            self.state = EXPLORING
            return self._explore(grid, planner, pose)
        return self._return_home(planner, pose)

    def _distances(self, grid) -> np.ndarray:
        """The obstacle distances the planner of this map gets: the component's, or — the reference
        planner with the reference distances, which it reads only up to its safe distance — the
        same capped just beyond it and kept up to date between maps (`CappedDistances`: equal to
        ``min(obstacle_distances(grid), cap)``, so the planner blocks and prices every cell as
        with the whole transform)."""
        if self._capped is None:
            return self._distance.obstacle_distances(grid)
        # rewritten in place at the next map, by when this map's planner is replaced
        return self._capped.distances(grid)

    def _explore(self, grid, planner, pose):
        found = self._frontiers.find_frontiers(grid, self.params.min_frontier_size)
        frontiers = self._observable(found)
        self.frontier_count = len(frontiers)
        self.skipped_count = len(found) - len(frontiers)
        mask = np.zeros(grid.cells.shape, dtype=bool)
        for f in frontiers:
            mask[f.cells[:, 0], f.cells[:, 1]] = True
        self._frontier_mask, self._frontier_cells = mask, None
        t = self.target
        if t is not None:
            arrived = math.hypot(pose.x - t.goal[0], pose.y - t.goal[1]) <= self.params.reach_tolerance
            stalled = not arrived and self._stalled(pose)
            still = float(mask[t.frontier_cells[:, 0], t.frontier_cells[:, 1]].mean())
            if arrived or stalled:
                if still >= self.params.gone_fraction:
                    self.unobservable.append(t.frontier_cells)
                self.reason = "reached the frontier" if arrived else "stopped short of the frontier"
            elif still < self.params.gone_fraction:
                self.reason = "the frontier is gone"
            elif planner.blocked[t.cells[:, 0], t.cells[:, 1]].any():
                # the same frontier first: hopping between two frontiers wastes the drive
                result = planner.plan(self._start_point(planner, pose), t.goal)
                if result.ok:
                    self.target = _Target(t.goal, t.frontier_cells, result.poses, result.cells)
                    self.plans += 1
                    self.reason = "the path is blocked; a new path to the same frontier"
                    return result.poses
                self.reason = "the path is blocked"
            else:
                return None  # keep following: no replanning every tick
            self.target = None
        frontiers = self._observable(frontiers)
        choice = self._choose(grid, planner, pose, frontiers)
        if choice is None:
            self.state = RETURNING_HOME
            skipped = self.frontier_count - len(frontiers) + self.skipped_count
            if frontiers or skipped:
                self.reason = (f"no reachable frontier left ({self.unreachable_count} unreachable, "
                               f"{skipped} not observable from where the robot can go, "
                               f"{self.small_count} too small)")
            else:
                self.reason = "no frontier left"
            return self._return_home(planner, pose, first=True)
        frontier, goal = choice
        result = planner.plan(self._start_point(planner, pose), goal)
        if not result.ok:   # the field said reachable: only a blocked start can get here
            self.reason = f"cannot plan to the frontier: {result.message}"
            return None
        self.target = _Target(goal, frontier.cells, result.poses, result.cells)
        self._progress = (None, self._utime)
        self.plans += 1
        why = "" if t is None else f"{self.reason}; "
        self.reason = f"{why}driving to a frontier of {frontier.size} cells"
        return result.poses

    @property
    def frontier_cells(self) -> np.ndarray:
        """(K, 2) rows, cols of the frontier cells at the last decision, row by row (for drawing:
        listed when asked, not at every decision)."""
        if self._frontier_cells is None:
            self._frontier_cells = (np.zeros((0, 2), dtype=np.int64) if self._frontier_mask is None
                                    else np.argwhere(self._frontier_mask))
        return self._frontier_cells

    def _choose(self, grid, planner, pose, frontiers):
        """The best reachable frontier and a goal near it, or None."""
        if not frontiers:
            return None
        start = self._start_cell(planner, pose)
        self.unreachable_count = 0
        self.small_count = 0
        if start is None:
            self.unreachable_count = len(frontiers)
            return None
        cols = grid.width
        cost = dijkstra(planner.graph(), indices=start[0] * cols + start[1]).reshape(grid.cells.shape)
        reachable = np.isfinite(cost) & planner.free
        res = grid.meters_per_cell
        radius = max(int(round(self.params.candidate_radius / res)), 1)
        disk = _disk(radius)
        best = None
        for f in frontiers:
            # the cells within the radius of the frontier all lie in its box grown by the radius:
            # work in that window (its cells in the same row-major order as the whole map's)
            r0, c0 = np.maximum(f.cells.min(axis=0) - radius, 0)
            r1, c1 = f.cells.max(axis=0) + radius + 1
            window = (slice(r0, r1), slice(c0, c1))
            rr, cc = np.arange(r0, min(r1, grid.height))[:, None], np.arange(c0, min(c1, cols))[None, :]
            near = np.zeros((rr.shape[0], cc.shape[1]), dtype=bool)
            near[f.cells[:, 0] - r0, f.cells[:, 1] - c0] = True
            near = ndimage.binary_dilation(near, structure=disk)
            unknown_area = np.count_nonzero(near & (grid.cells[window] == 0)) * res * res
            if unknown_area < self.params.min_unknown_area:
                self.small_count += 1
                continue
            too_close = np.hypot((cc - start[1]) * res, (rr - start[0]) * res) < self.params.min_goal_distance
            candidates = near & reachable[window] & ~too_close
            if not candidates.any():
                self.unreachable_count += 1
                continue
            rows, cols_ = np.nonzero(candidates)
            rows, cols_ = rows + r0, cols_ + c0
            fx, fy = f.centroid
            x, y = grid.cell_to_world(cols_, rows)
            i = int(np.argmin(np.hypot(x - fx, y - fy)))
            score = cost[rows[i], cols_[i]] - self.params.size_bonus * f.size
            if best is None or score < best[0]:
                best = (score, f, (float(x[i]), float(y[i])))
        return None if best is None else best[1:]

    def _return_home(self, planner, pose, first=False):
        home = self.home
        error = math.hypot(pose.x - home.x, pose.y - home.y)
        if error <= self.params.home_tolerance:
            self.state = COMPLETED
            self.reason = "back at the start pose"
            self.target = None
            return None
        if not first and self.target is not None:
            stalled = self._stalled(pose)
            if stalled and self._home_plans >= self.params.home_attempts:
                self.state = COMPLETED
                self.reason = f"stopped {error:.3f} m from the start pose"
                self.target = None
                return None
            if not stalled and not planner.blocked[self.target.cells[:, 0],
                                                   self.target.cells[:, 1]].any():
                return None
        result = planner.plan(self._start_point(planner, pose), (home.x, home.y, home.theta))
        if not result.ok:
            self.state = FAILED
            self.reason = f"cannot return home: {result.message}"
            return None
        self.target = _Target((home.x, home.y), None, result.poses, result.cells)
        self._progress = (None, self._utime)
        self._home_plans += 1
        self.plans += 1
        if first:
            self.reason += "; returning home"
        return result.poses

    # -- helpers ------------------------------------------------------------------------------------

    def _stalled(self, pose) -> bool:
        """True when the robot has neither moved `stall_distance` nor turned `stall_turn` for
        `stall_time` while it has a target (the controller stopped short of it, or cannot follow
        the path)."""
        if self.target is None:
            return False
        anchor, since = self._progress
        p = self.params
        if (anchor is None or math.hypot(pose.x - anchor.x, pose.y - anchor.y) > p.stall_distance
                or abs(math.remainder(pose.theta - anchor.theta, math.tau)) > p.stall_turn):
            self._progress = (pose, self._utime)
            return False
        return (self._utime - since) * 1e-6 > self.params.stall_time

    def _start_point(self, planner, pose):
        """Where plans start: the robot, or the nearest free cell when its own cell is blocked."""
        cell = self._start_cell(planner, pose)
        if cell is None or cell == planner.cell_of(pose.x, pose.y):
            return (pose.x, pose.y)
        return planner.grid.cell_to_world(cell[1], cell[0])

    def _start_cell(self, planner, pose):
        """The robot's cell, or the nearest free cell within `start_search_radius` when SLAM puts
        it in a blocked one."""
        cell = planner.cell_of(pose.x, pose.y)
        if cell is None:
            return None
        if planner.free[cell]:
            return cell
        res = planner.grid.meters_per_cell
        k = max(int(round(self.params.start_search_radius / res)), 1)
        r0, c0 = max(cell[0] - k, 0), max(cell[1] - k, 0)
        window = planner.free[r0:cell[0] + k + 1, c0:cell[1] + k + 1]
        rows, cols = np.nonzero(window)
        if len(rows) == 0:
            return None
        i = int(np.argmin(np.hypot(rows + r0 - cell[0], cols + c0 - cell[1])))
        return (int(rows[i] + r0), int(cols[i] + c0))

    def _observable(self, frontiers: list) -> list:
        """The frontiers that are not a frontier reached before that did not go away: those of
        which fewer than `gone_fraction` of the cells are the cells of any one reached frontier.

        All frontiers at once, cells as (row, col) codes: each frontier cell's matches among the
        reached frontiers' sorted codes (`np.searchsorted`: a cell may be in several), and one
        bincount over the (frontier, reached frontier) pairs of the matches is every overlap
        (cells are unique within a frontier)."""
        if not self.unobservable or not frontiers:
            return list(frontiers)
        if self._unobservable_codes[0] != len(self.unobservable):
            # every reached frontier's cell codes, sorted, with the frontier each belongs to
            codes = np.concatenate([_cell_codes(c) for c in self.unobservable])
            owner = np.repeat(np.arange(len(self.unobservable)), [len(c) for c in self.unobservable])
            order = np.argsort(codes, kind="stable")
            self._unobservable_codes = (len(self.unobservable), codes[order], owner[order])
        reached, codes, owner = self._unobservable_codes
        sizes = np.array([f.size for f in frontiers])
        mine = _cell_codes(np.concatenate([f.cells for f in frontiers]))
        which = np.repeat(np.arange(len(frontiers)), sizes)
        first = np.searchsorted(codes, mine, side="left")
        matches = np.searchsorted(codes, mine, side="right") - first
        # the position in `codes` of each match: first + 0, 1, … per frontier cell
        at = np.repeat(first - (np.cumsum(matches) - matches), matches) + np.arange(matches.sum())
        pairs = np.repeat(which, matches) * reached + owner[at]
        overlap = np.bincount(pairs, minlength=len(frontiers) * reached).reshape(len(frontiers), reached)
        gone = (overlap >= self.params.gone_fraction * sizes[:, None]).any(axis=1)
        return [f for f, g in zip(frontiers, gone) if not g]

    def status(self, utime: int = 0) -> ExplorationStatus:
        target = None if self.target is None else self.target.goal
        return ExplorationStatus(utime, self.state, self.reason, self.frontier_count,
                                 self.unreachable_count, target, self.plans)


def _cell_codes(cells: np.ndarray) -> np.ndarray:
    """(K,) int64 one number per (row, col) row of `cells` (rows and cols below 2³¹)."""
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    return (cells[:, 0] << 32) | cells[:, 1]


def _disk(radius: int) -> np.ndarray:
    r = np.arange(-radius, radius + 1)
    return (r[:, None] ** 2 + r[None, :] ** 2) <= radius ** 2
