"""Gyrodometry: fuse the gyro's and the encoders' heading change (report II.A.3, Algorithm 1).

Wheel odometry is good at distance and poor at heading when a wheel slips or scrubs; the gyro is
good at short-term heading and drifts with its bias. Algorithm 1 keeps the encoders' heading change
unless the two disagree by more than a threshold, when the gyro's is used instead:

    Δθ_G = ω_z · Δt                                  gyro heading change over the update
    Δθ   = Δθ_G   if |Δθ_G − Δθ_O| > threshold       (a wheel slipped: trust the gyro)
           Δθ_O   otherwise                          (they agree: keep the encoders, no bias)

and the pose advances with the encoders' distance Δd along the midpoint heading θ + Δθ/2
(eqs. 4–7 with the fused Δθ).

Example:
    >>> pose = gyrodometry_step([0.0, 0.0, 0.0], 0.1, 0.1, 0.0, 0.1557, threshold=0.005)
    >>> [round(float(v), 3) for v in pose]
    [0.1, 0.0, 0.0]
"""

from __future__ import annotations

import numpy as np

from mbot_lab.config import RobotConfig
from mbot_lab.geometry import Pose2D
from mbot_lab.messages import Encoders, Imu
from mbot_lab.odometry.odometry import Odometry, odometry_step, wheel_distances

__all__ = ["DEFAULT_THRESHOLD", "fuse_heading", "gyrodometry_step", "Gyrodometry"]

DEFAULT_THRESHOLD = 0.005
"""[rad per update] About 3× the heading change a 0.01 rad/s gyro bias and the encoder quantisation
make in one 25 Hz tick, and well below what a slipping wheel makes."""


def fuse_heading(delta_theta_odo, delta_theta_gyro, threshold: float = DEFAULT_THRESHOLD):
    """Algorithm 1: the gyro's Δθ where it disagrees with the encoders' by more than `threshold`.

    Args:
        delta_theta_odo: encoder heading change (Δs_R − Δs_L)/b [rad], scalar or (N,).
        delta_theta_gyro: gyro heading change ω_z·Δt [rad], same shape.
        threshold: [rad] per update.
    """
    odo = np.asarray(delta_theta_odo, dtype=float)
    gyro = np.asarray(delta_theta_gyro, dtype=float)
    fused = np.where(np.abs(gyro - odo) > threshold, gyro, odo)
    return float(fused) if fused.ndim == 0 else fused


def gyrodometry_step(pose, delta_s_left, delta_s_right, delta_theta_gyro, wheelbase: float,
                     threshold: float = DEFAULT_THRESHOLD) -> np.ndarray:
    """Advance (3,) or (N, 3) pose(s) by wheel arcs [m] and a gyro heading change [rad].

    Eqs. 4–7 with the fused Δθ: the arcs are replaced by the pair with the same Δd whose
    difference gives the fused Δθ, Δd ∓ Δθ·b/2, and integrated by `odometry_step`.
    """
    delta_s_left, delta_s_right = np.asarray(delta_s_left, float), np.asarray(delta_s_right, float)
    delta_theta = fuse_heading((delta_s_right - delta_s_left) / wheelbase, delta_theta_gyro, threshold)
    delta_d = 0.5 * (delta_s_right + delta_s_left)
    half_turn = 0.5 * np.asarray(delta_theta) * wheelbase
    return odometry_step(pose, delta_d - half_turn, delta_d + half_turn, wheelbase)


class Gyrodometry(Odometry):
    """Dead reckoning from MBOT_ENCODERS with the heading fused with MBOT_IMU (Algorithm 1).

    Feed every IMU message to `add_imu` and every encoder message to `update`; the gyro rate is
    integrated between encoder messages (rectangle rule on the IMU's own timestamps).

    Args:
        robot: the robot description.
        threshold: [rad] per update, see `fuse_heading`.
        pose: the starting pose.
    """

    def __init__(self, robot: RobotConfig, threshold: float = DEFAULT_THRESHOLD,
                 pose: Pose2D | None = None):
        super().__init__(robot, pose)
        self.threshold = threshold
        self._gyro_delta = 0.0
        self._imu_utime: int | None = None
        self._imu_rate = 0.0
        self.gyro_used = 0
        """How many updates took the gyro's heading change."""

    def reset(self, pose: Pose2D | None = None) -> None:
        super().reset(pose)
        self._gyro_delta = 0.0

    def add_imu(self, imu: Imu) -> None:
        """Accumulate the gyro's z rate [rad/s] since the previous IMU message."""
        if self._imu_utime is not None:
            self._gyro_delta += self._imu_rate * (imu.utime - self._imu_utime) * 1e-6
        self._imu_utime = int(imu.utime)
        self._imu_rate = float(imu.gyro[2])

    def update(self, encoders: Encoders, delta_theta_gyro: float | None = None) -> Pose2D:
        """Integrate one encoder message; `delta_theta_gyro` overrides the accumulated IMU rate."""
        ticks = (int(encoders.left_ticks), int(encoders.right_ticks))
        gyro = self._gyro_delta if delta_theta_gyro is None else float(delta_theta_gyro)
        if self._last is not None:
            ds_left, ds_right = wheel_distances(ticks[0] - self._last[0], ticks[1] - self._last[1],
                                                self.robot)
            odo = (ds_right - ds_left) / self.robot.wheelbase
            if abs(gyro - odo) > self.threshold:
                self.gyro_used += 1
            self._xyt = gyrodometry_step(self._xyt, ds_left, ds_right, gyro, self.robot.wheelbase,
                                         self.threshold)
        self._last = ticks
        self._gyro_delta = 0.0
        self._utime = int(encoders.utime)
        return self.pose
