"""Student stub: gyrodometry, gyro/encoder heading fusion (report II.A.3, Algorithm 1).
Reference: mbot_lab/odometry/gyrodometry.py."""

from __future__ import annotations

import numpy as np

from mbot_lab.config import RobotConfig
from mbot_lab.geometry import Pose2D
from mbot_lab.messages import Encoders, Imu
from mbot_lab.odometry.gyrodometry import DEFAULT_THRESHOLD

__all__ = ["DEFAULT_THRESHOLD", "fuse_heading", "gyrodometry_step", "Gyrodometry"]


def fuse_heading(delta_theta_odo, delta_theta_gyro, threshold: float = DEFAULT_THRESHOLD):
    """Algorithm 1: Δθ = Δθ_gyro if |Δθ_gyro − Δθ_odo| > threshold else Δθ_odo.

    Args:
        delta_theta_odo: encoder heading change [rad], scalar or (N,); delta_theta_gyro: ω_z·Δt
        [rad], same shape; threshold: [rad] per update. Returns a float or an (N,) array.
    """
    raise NotImplementedError


def gyrodometry_step(pose, delta_s_left, delta_s_right, delta_theta_gyro, wheelbase: float,
                     threshold: float = DEFAULT_THRESHOLD) -> np.ndarray:
    """Advance (3,) or (N, 3) pose(s): Δθ from fuse_heading((Δs_R − Δs_L)/b, Δθ_gyro), then
    eqs. 4–7 of odometry with that Δθ (Δd = (Δs_R + Δs_L)/2 along θ + Δθ/2, θ wrapped)."""
    raise NotImplementedError


class Gyrodometry:
    """Dead reckoning from MBOT_ENCODERS with the heading fused with MBOT_IMU.

    add_imu(imu) accumulates the gyro z rate [rad/s] between encoder messages; update(encoders,
    delta_theta_gyro=None) integrates one step (the given Δθ_gyro overrides the accumulated one).
    """

    def __init__(self, robot: RobotConfig, threshold: float = DEFAULT_THRESHOLD,
                 pose: Pose2D | None = None):
        self.robot = robot
        self.threshold = threshold

    @property
    def pose(self) -> Pose2D:
        raise NotImplementedError

    def reset(self, pose: Pose2D | None = None) -> None:
        raise NotImplementedError

    def add_imu(self, imu: Imu) -> None:
        """Accumulate the gyro's z rate [rad/s] since the previous IMU message."""
        raise NotImplementedError

    def update(self, encoders: Encoders, delta_theta_gyro: float | None = None) -> Pose2D:
        """Integrate one encoder message; return the new pose."""
        raise NotImplementedError
