"""Student stub: wheel odometry, encoder ticks → wheel distances → pose (report II.A.2,
eqs. 1–7).

Angles are wrapped to (−π, π] with `mbot_lab.geometry.wrap_angle`. Poses are (3,) or (N, 3) arrays
[x m, y m, θ rad], or `mbot_lab.geometry.Pose2D(x, y, theta, utime)` (``Pose2D.as_array()``,
``Pose2D.from_array(xyt, utime)``).

Run it: ``mbot-lab check odometry.odometry``; ``mbot-lab drive-square --student odometry.odometry``
(the simulated robot's firmware integrates your odometry; "odometry_drift_m" against the truth;
without --student the same run uses the reference, to compare); ``mbot-lab replay LOG --odometry
MBOT_ENCODERS --student odometry.odometry`` (SLAM on your odometry from a log's encoders).
"""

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

    polarity = robot.encoder_polarity_left / robot.encoder_polarity_right (±1: makes forward
    positive).

    Args:
        delta_left, delta_right: tick changes as the encoders report them (scalars or arrays).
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
        θ' = wrap_angle(θ + Δθ)  to (−π, π]       (7)

    Args:
        pose: (3,) or (N, 3) [x m, y m, θ rad]; delta_s_*: [m] scalars or (N,); wheelbase: b [m]
        (robot.wheelbase). Do not change `pose` in place.
    Returns:
        The new pose(s), same shape as `pose`.
    """
    raise NotImplementedError


class Odometry:
    """Dead reckoning from MBOT_ENCODERS messages.

    An `mbot_lab.messages.Encoders` message has utime [µs], left_ticks and right_ticks (running
    totals since the robot's reset), left_delta and right_delta (the int16 change since the
    previous message, which can overflow: do not use them) and delta_time [µs]. Δe of an update is
    the change of the totals since the previous message.

    Args:
        robot: the robot description; pose: the starting pose (default Pose2D(0, 0, 0)).
    """

    def __init__(self, robot: RobotConfig, pose: Pose2D | None = None):
        self.robot = robot

    @property
    def pose(self) -> Pose2D:
        """The current pose, stamped with the utime of the last encoder message."""
        raise NotImplementedError

    def reset(self, pose: Pose2D | None = None) -> None:
        """Start again from `pose` (default the starting pose); the next message only sets the
        reference again."""
        raise NotImplementedError

    def update(self, encoders: Encoders) -> Pose2D:
        """Integrate one encoder message; return the new pose, stamped with encoders.utime.

        The first message (and the first after `reset`) only sets the reference ticks: it returns
        the starting pose (with that message's utime). Equal totals (no motion) return the same
        x, y, θ."""
        raise NotImplementedError
