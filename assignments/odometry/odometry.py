"""Student stub: wheel odometry, encoder ticks → wheel distances → pose (report II.A.2,
eqs. 1–7). Reference: mbot_lab/odometry/odometry.py."""

from __future__ import annotations

import numpy as np

from mbot_lab.config import RobotConfig
from mbot_lab.geometry import Pose2D
from mbot_lab.messages import Encoders

__all__ = ["wheel_distances", "odometry_step", "Odometry"]


def wheel_distances(delta_left, delta_right, robot: RobotConfig):
    """Arc lengths of the two wheels:

        Δφ = 2π · polarity · Δe / (ER · GR)        (1)   ER = robot.encoder_cpr, GR = robot.gear_ratio
        Δs = r · Δφ                                (2)   r = robot.wheel_radius_left / _right

    Args:
        delta_left, delta_right: tick changes (scalars or arrays).
    Returns:
        (Δs_L, Δs_R) [m], floats for scalar input, arrays for array input.
    """
    raise NotImplementedError


def odometry_step(pose, delta_s_left, delta_s_right, wheelbase: float) -> np.ndarray:
    """Advance a pose by one pair of wheel arcs:

        Δθ = (Δs_R − Δs_L) / b                    (3)
        Δd = (Δs_R + Δs_L) / 2                    (4)
        x' = x + Δd · cos(θ + Δθ/2)               (5)
        y' = y + Δd · sin(θ + Δθ/2)               (6)
        θ' = wrap(θ + Δθ)  to (−π, π]             (7)

    Args:
        pose: (3,) or (N, 3) [x m, y m, θ rad]; delta_s_*: [m] scalars or (N,); wheelbase: b [m].
    Returns:
        The new pose(s), same shape as `pose`.
    """
    raise NotImplementedError


class Odometry:
    """Dead reckoning from MBOT_ENCODERS messages (use the tick totals; the first message only
    sets the reference).

    Args:
        robot: the robot description; pose: the starting pose (default the origin).
    """

    def __init__(self, robot: RobotConfig, pose: Pose2D | None = None):
        self.robot = robot

    @property
    def pose(self) -> Pose2D:
        """The current pose, stamped with the utime of the last encoder message."""
        raise NotImplementedError

    def reset(self, pose: Pose2D | None = None) -> None:
        """Start again from `pose` (default the starting pose)."""
        raise NotImplementedError

    def update(self, encoders: Encoders) -> Pose2D:
        """Integrate one encoder message; return the new pose."""
        raise NotImplementedError
