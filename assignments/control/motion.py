"""Student stub: Rotate–Translate–Rotate waypoint following → (v, ω) (report II.A.1).
Reference: mbot_lab/control/motion.py."""

from __future__ import annotations

import numpy as np

from mbot_lab.control.motion import MotionParams
from mbot_lab.geometry import Pose2D

__all__ = ["MotionParams", "MotionController"]


class MotionController:
    """The RTR state machine; feed poses with `update`, read (v, ω).

    For each waypoint (x_g, y_g, θ_g): ROTATE to face it (α = atan2(y_g − y, x_g − x)), TRANSLATE
    to it with a heading correction, ROTATE to θ_g; then the next waypoint. `done` is True when
    there is no path or every waypoint has been reached. Tolerances and gains: MotionParams.
    """

    def __init__(self, params: MotionParams | None = None):
        self.params = params or MotionParams()
        self.path = np.zeros((0, 3))

    @property
    def done(self) -> bool:
        """True when there is no path or every waypoint has been reached."""
        raise NotImplementedError

    def set_path(self, poses) -> None:
        """Follow `poses`, an (N, 3) array of [x m, y m, θ rad], from its first waypoint."""
        raise NotImplementedError

    def update(self, pose: Pose2D) -> tuple[float, float]:
        """The body velocity command (v [m/s], ω [rad/s]) for the robot at `pose`
        (pose.utime [µs] gives the time step)."""
        raise NotImplementedError
