"""The rules a planned path must keep, checked with the reference's own measures (never the
planner's): what `mbot-lab plan-test` and the grader's planning stage hold every planner to.

A path from start to goal passes when

1. its first pose is at the start and its last at the goal (within one cell);
2. every pose, and every point between consecutive poses, lies in free space — farther than the
   robot radius from the nearest obstacle (the BotLab ``astar_test`` check);
3. its cells (`PlanResult.cells`, the unpruned path) step between 8-neighbours, without cutting a
   corner (a diagonal step needs both side cells free), from the start's cell to the goal's, over
   cells the robot may stand on;
4. the cells cost the optimum within 1e-6 m, with the cost of `mbot_lab.planning.astar`
   (Σ step length × the mean wall multiplier m of the step's two cells).

`path_problem` returns the first broken rule as a phrase ("does not end at the goal: the last pose
is 0.52 m from it"), or None.
"""

from __future__ import annotations

import math

import numpy as np

from mbot_lab.planning.pruning import segment_is_clear

__all__ = ["path_problem", "COST_TOLERANCE_M"]

COST_TOLERANCE_M = 1e-6


def path_problem(result, reference, start, goal) -> str | None:
    """The first rule (see the module docstring) that `result` breaks, or None.

    Args:
        result: the PlanResult to check (ok).
        reference: the reference `Planner` on the same grid and parameters; its blocked cells,
            costs and optimal plan are the measures.
        start, goal: (x, y) [m] of the case.
    """
    grid = reference.grid
    poses = np.asarray(result.poses, dtype=float)
    cell = grid.meters_per_cell
    for name, pose, point in (("start", poses[0], start), ("goal", poses[-1], goal)):
        gap = math.hypot(pose[0] - point[0], pose[1] - point[1])
        if gap > cell:
            first = "first" if name == "start" else "last"
            return f"does not {'start at the start' if name == 'start' else 'end at the goal'}: " \
                   f"the {first} pose is {gap:.3f} m from it"
    blocked = reference.blocked
    if len(poses) == 1 and not segment_is_clear(poses[0, :2], poses[0, :2], blocked, grid):
        return "stands on a blocked cell"
    for i in range(len(poses) - 1):
        if not segment_is_clear(poses[i, :2], poses[i + 1, :2], blocked, grid):
            return f"leaves free space between poses {i} and {i + 1} " \
                   f"(({poses[i, 0]:.2f}, {poses[i, 1]:.2f}) → ({poses[i + 1, 0]:.2f}, {poses[i + 1, 1]:.2f}))"
    cells = np.asarray(result.cells).reshape(-1, 2) if result.cells is not None else np.zeros((0, 2))
    if len(cells) == 0:
        return "has no cells: PlanResult.cells must hold the unpruned cell path (row, col)"
    problem = _cell_path_problem(cells.astype(np.int64), reference, start, goal)
    if problem:
        return problem
    optimum = reference.plan(start, goal)
    cost = reference.cost_of(cells)
    if optimum.ok and abs(cost - optimum.cost) > COST_TOLERANCE_M:
        return f"is not the cheapest: its cells cost {cost:.6f} m, the optimum is {optimum.cost:.6f} m"
    return None


def _cell_path_problem(cells: np.ndarray, reference, start, goal) -> str | None:
    rows, cols = reference.blocked.shape
    s, g = reference.cell_of(*start[:2]), reference.cell_of(*goal[:2])
    if tuple(cells[0]) != s or tuple(cells[-1]) != g:
        return f"has cells from {tuple(int(v) for v in cells[0])} to {tuple(int(v) for v in cells[-1])}; " \
               f"they must run from the start's cell {s} to the goal's {g} (row, col)"
    inside = (cells[:, 0] >= 0) & (cells[:, 0] < rows) & (cells[:, 1] >= 0) & (cells[:, 1] < cols)
    if not inside.all():
        return f"has cell {tuple(int(v) for v in cells[np.argmin(inside)])} outside the grid"
    on_blocked = reference.blocked[cells[:, 0], cells[:, 1]]
    if on_blocked.any():
        return f"has cell {tuple(int(v) for v in cells[np.argmax(on_blocked)])} where the robot " \
               "cannot stand (obstacle distance ≤ robot radius)"
    steps = np.diff(cells, axis=0)
    bad = np.flatnonzero(np.abs(steps).max(axis=1) != 1) if len(steps) else np.zeros(0, int)
    if bad.size:
        k = int(bad[0])
        return f"jumps from cell {tuple(int(v) for v in cells[k])} to {tuple(int(v) for v in cells[k + 1])}: " \
               "consecutive cells must be 8-neighbours"
    diagonal = np.flatnonzero((np.abs(steps) == 1).all(axis=1))
    for k in diagonal:
        r, c = cells[k]
        dr, dc = steps[k]
        if reference.blocked[r + dr, c] or reference.blocked[r, c + dc]:
            return f"cuts the corner from cell {(int(r), int(c))} to {(int(r + dr), int(c + dc))}: a " \
                   "diagonal step needs both side cells free"
    return None
