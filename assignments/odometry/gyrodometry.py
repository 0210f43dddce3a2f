"""Student stub: gyrodometry, gyro/encoder heading fusion (report II.A.3, Algorithm 1).

Wheel distances come from odometry (eqs. 1–2, `wheel_distances` of odometry.odometry); angles are
wrapped to (−π, π] with `mbot_lab.geometry.wrap_angle`.

Run it: ``mbot-lab check odometry.gyrodometry``; ``mbot-lab drive-square --gyrodometry --student
odometry.gyrodometry`` (the simulated firmware fuses the heading with your code; without --student
it runs the reference, to compare); ``mbot-lab replay LOG --odometry MBOT_ENCODERS --student
odometry.gyrodometry`` on a log with MBOT_IMU.
"""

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
    """Advance (3,) or (N, 3) pose(s): Δθ from fuse_heading((Δs_R − Δs_L)/b, Δθ_gyro, threshold),
    then eqs. 4–7 of odometry with that Δθ (Δd = (Δs_R + Δs_L)/2 along θ + Δθ/2, θ wrapped), b =
    `wheelbase` [m]. Returns a new array of the shape of `pose`."""
    raise NotImplementedError


class Gyrodometry:
    """Dead reckoning from MBOT_ENCODERS with the heading fused with MBOT_IMU.

    Like odometry.odometry's Odometry: Δe from the `Encoders` totals left_ticks, right_ticks (not the
    int16 left_delta, right_delta); the first encoder message only sets the reference and returns
    the starting pose (default Pose2D(0, 0, 0)).

    add_imu(imu) accumulates the gyro z rate imu.gyro[2] [rad/s] between encoder messages, by the
    rectangle rule on the IMU's own utimes: at each IMU message after the first, Δθ_gyro +=
    (previous message's rate) × (utime − previous utime) · 1e-6. update(encoders,
    delta_theta_gyro=None) integrates one step with the accumulated Δθ_gyro (a given
    delta_theta_gyro overrides it) and sets the accumulator back to 0.
    """

    def __init__(self, robot: RobotConfig, threshold: float = DEFAULT_THRESHOLD,
                 pose: Pose2D | None = None):
        self.robot = robot
        self.threshold = threshold

    @property
    def pose(self) -> Pose2D:
        """The current pose, stamped with the utime of the last encoder message."""
        raise NotImplementedError

    def reset(self, pose: Pose2D | None = None) -> None:
        """Start again from `pose` (default the starting pose), accumulated gyro change 0; the next
        encoder message only sets the reference."""
        raise NotImplementedError

    def add_imu(self, imu: Imu) -> None:
        """Accumulate the gyro's z rate [rad/s] since the previous IMU message."""
        raise NotImplementedError

    def update(self, encoders: Encoders, delta_theta_gyro: float | None = None) -> Pose2D:
        """Integrate one encoder message; return the new pose, stamped with encoders.utime."""
        raise NotImplementedError
