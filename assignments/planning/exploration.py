"""Frontier exploration, then return home (report II.C.2) — your version.

States: "waiting" → "exploring" → "returning_home" → "completed" (or "failed" when home cannot be
reached). While exploring, keep one target and follow its path; pick a new one only when the target
is reached, its frontier is gone, or the path became blocked — not on every map update. To pick: for
each frontier (planning.frontiers) try the free cells near it (not only its centroid); a frontier is
unreachable only when none of them can be reached (planning.astar with unknown cells blocked). When no
reachable frontier remains, plan back to the first pose seen.

`update` returns a new path (N, 3) [x m, y m, θ rad] to publish on CONTROLLER_PATH, or None to keep
following the current one; `status` describes the decision for the UI. The bus node
(`mbot_lab.planning.exploration_node.ExplorationNode`) is given: it calls your Explorer.
"""

from __future__ import annotations

from mbot_lab.components import Registry
from mbot_lab.geometry import Pose2D
from mbot_lab.messages import ExplorationStatus
from mbot_lab.planning.exploration import (COMPLETED, EXPLORING, FAILED, RETURNING_HOME, WAITING,
                                           ExplorationParams)

__all__ = ["ExplorationParams", "Explorer",
           "EXPLORING", "RETURNING_HOME", "COMPLETED", "FAILED", "WAITING"]


class Explorer:
    """The exploration state machine.

    Args:
        params: ExplorationParams.
        registry: where planning.astar, planning.frontiers and planning.obstacle_distance come from.
    """

    def __init__(self, params: ExplorationParams | None = None, registry: Registry | None = None):
        raise NotImplementedError

    def update(self, grid, pose: Pose2D, utime: int = 0):
        """Advance the state machine on a map (OccupancyGrid) and pose; a new path (N, 3) or None."""
        raise NotImplementedError

    def status(self, utime: int = 0) -> ExplorationStatus:
        """ExplorationStatus(utime, state, reason, frontiers, unreachable, target, plans)."""
        raise NotImplementedError
