"""A* path planning (report II.C.1) — your version.

Graph: 8-connected cells; a straight step costs 1 cell, a diagonal √2, and a diagonal step needs
both cells beside it free (no corner cutting). A cell is blocked when its obstacle distance is at
most the robot radius (d ≤ r). Expand nodes by f = g + h with g the path cost and h the octile
distance to the goal, h = max(|Δr|, |Δc|) + (√2 − 1)·min(|Δr|, |Δc|).

Wall term (so the robot does not hug walls): a step into cell v costs its length times
m(v) = 1 + w·((d_safe − d(v)) / (d_safe − r))^p for r < d(v) < d_safe, else 1.

Results: poses (N, 3) [x m, y m, θ rad] from start to goal, pruned with planning.pruning, or a
PlanResult whose reason says why there is no path (mbot_lab.planning.astar.START_OUTSIDE,
GOAL_OUTSIDE, START_BLOCKED, GOAL_BLOCKED, UNREACHABLE).
"""

from __future__ import annotations

import numpy as np

from mbot_lab.planning.astar import PlannerParams, PlanResult

__all__ = ["PlannerParams", "PlanResult", "Planner", "plan", "plan_cells"]


def plan_cells(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int], *,
               diagonal: bool = True) -> list[tuple[int, int]] | None:
    """Shortest cell path from `start` to `goal` (row, col) avoiding `blocked` ((rows, cols) bool).

    Pure distance cost (straight 1, diagonal √2, no corner cutting; 4-connected when not
    `diagonal`). Returns the cells from start to goal inclusive, or None when start or goal is
    outside or blocked, or no path exists.
    """
    raise NotImplementedError


class Planner:
    """A* on one occupancy grid: compute obstacle distances, blocked cells and costs once.

    Args:
        grid: the OccupancyGrid.
        params: PlannerParams.
        distances: (H, W) obstacle distances [m], if already computed.
        registry: where planning.obstacle_distance and planning.pruning come from.
    """

    def __init__(self, grid, params: PlannerParams = PlannerParams(),
                 distances: np.ndarray | None = None, registry=None):
        raise NotImplementedError

    # Exploration also reads these attributes: grid, params, distances (H, W) [m], blocked and
    # free (H, W) bool, labels (H, W) int (connected components of the free cells), cell_cost (H, W).

    def prepare(self) -> 'Planner':
        """Compute now what every plan on this map needs (the course's setMap); return self."""
        raise NotImplementedError

    def graph(self):
        """The free cells as a scipy.sparse CSR matrix (H·W, H·W): edge u → v costs the step length
        (1 or √2 cells) × (m(u) + m(v)) / 2; no edge into blocked cells or across corners."""
        raise NotImplementedError

    def cell_of(self, x: float, y: float) -> tuple[int, int] | None:
        """(row, col) of the cell containing (x, y) [m], or None outside the map."""
        raise NotImplementedError

    def check(self, start, goal) -> tuple[str, tuple | None, tuple | None]:
        """(reason, start cell, goal cell): why no plan is possible without searching, or "ok"."""
        raise NotImplementedError

    def cost_of(self, cells: np.ndarray) -> float:
        """Cost [m] of a cell path (M, 2): Σ step length × mean m(v) of the step's two cells."""
        raise NotImplementedError

    def plan(self, start, goal) -> PlanResult:
        """Plan from start (x, y[, θ]) to goal (x, y[, θ]) [m]; a PlanResult (poses or reason)."""
        raise NotImplementedError


def plan(grid, start, goal, params: PlannerParams = PlannerParams()) -> PlanResult:
    """Plan once on `grid` from start to goal (x, y[, θ]) [m]."""
    raise NotImplementedError
