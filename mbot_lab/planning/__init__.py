"""Path planning and frontier exploration (report II.C).

Components (each with its stub in assignments/planning/):

- `obstacle_distance`: distance [m] of every cell to the nearest obstacle (scipy EDT).
- `astar`: the planner — `Planner(grid, params).plan(start, goal)` in metres with robot-radius
  clearance and a wall cost, and `plan_cells(blocked, start, goal)` on cells (Jump Point Search).
- `pruning`: waypoint pruning (Δs, Δθ) that never cuts through a blocked cell.
- `frontiers`: frontier cells grouped into connected components.
- `exploration`: the explore → return-home state machine and its bus node.

Helpers: `movingai` (benchmark readers), `botlab_cases` (the course's A* test cases),
`reveal_world` (an ideal-lidar stand-in for the simulator), `explore_sim` (exploration on the
simulator with the full stack).
"""
