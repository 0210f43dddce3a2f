"""Wheel odometry: encoder ticks → wheel distances → pose (report II.A.2, eqs. 1–7).

For each wheel, the tick change Δe over one update becomes a wheel rotation and an arc length

    Δφ = 2π · Δe / (ER · GR)                                   (1)
    Δs = r · Δφ                                                 (2)

with ER the encoder counts per motor revolution, GR the gear ratio and r that wheel's radius. The
two arcs give the heading change and the distance travelled by the centre of the axle

    Δθ = (Δs_R − Δs_L) / b                                      (3)
    Δd = (Δs_R + Δs_L) / 2                                      (4)

(b: the wheelbase), and the pose advances along the chord at the midpoint heading

    x' = x + Δd · cos(θ + Δθ/2)                                 (5)
    y' = y + Δd · sin(θ + Δθ/2)                                 (6)
    θ' = wrap(θ + Δθ)                                           (7)

Example:
    >>> from mbot_lab.config import preset
    >>> odo = Odometry(preset("mbot-classic"))
    >>> _ = odo.update(Encoders(0, 0, 0, 0, 0))
    >>> round(odo.update(Encoders(40000, 3744, 3744, 3744, 3744)).x, 4)   # one wheel turn each
    0.263
"""

from __future__ import annotations

import math

import numpy as np

from mbot_lab.config import RobotConfig
from mbot_lab.geometry import Pose2D, wrap_angle
from mbot_lab.messages import Encoders

__all__ = ["wheel_distances", "odometry_step", "Odometry"]


def wheel_distances(delta_left, delta_right, robot: RobotConfig):
    """Arc lengths of the two wheels (eqs. 1–2).

    Args:
        delta_left, delta_right: tick changes as the encoders report them (scalars or arrays);
            the robot's encoder polarity turns them into "forward is positive".
        robot: wheel radii, encoder counts per revolution, gear ratio and polarities.

    Returns:
        (Δs_L, Δs_R) [m], floats or arrays like the input.
    """
    ticks_per_rev = robot.encoder_cpr * robot.gear_ratio
    dphi_left = 2.0 * math.pi * robot.encoder_polarity_left * np.asarray(delta_left, float) / ticks_per_rev
    dphi_right = 2.0 * math.pi * robot.encoder_polarity_right * np.asarray(delta_right, float) / ticks_per_rev
    ds_left = robot.wheel_radius_left * dphi_left
    ds_right = robot.wheel_radius_right * dphi_right
    if ds_left.ndim == 0:
        return float(ds_left), float(ds_right)
    return ds_left, ds_right


def odometry_step(pose, delta_s_left, delta_s_right, wheelbase: float) -> np.ndarray:
    """Advance a pose by one pair of wheel arcs (eqs. 3–7).

    Args:
        pose: (3,) or (N, 3) [x m, y m, θ rad].
        delta_s_left, delta_s_right: wheel arcs [m], scalars or (N,) arrays.
        wheelbase: distance between the wheels b [m].

    Returns:
        The new pose(s), same shape as `pose`, θ wrapped to (−π, π].
    """
    pose = np.asarray(pose, dtype=float)
    delta_theta = (np.asarray(delta_s_right) - np.asarray(delta_s_left)) / wheelbase   # (3)
    delta_d = 0.5 * (np.asarray(delta_s_right) + np.asarray(delta_s_left))            # (4)
    heading = pose[..., 2] + 0.5 * delta_theta
    out = np.empty_like(pose)
    out[..., 0] = pose[..., 0] + delta_d * np.cos(heading)                             # (5)
    out[..., 1] = pose[..., 1] + delta_d * np.sin(heading)                             # (6)
    out[..., 2] = wrap_angle(pose[..., 2] + delta_theta)                              # (7)
    return out


class Odometry:
    """Dead reckoning from MBOT_ENCODERS messages.

    The tick change of an update is taken from the running totals (left_ticks, right_ticks), which
    cannot overflow like the int16 deltas of the course's messages; the first message only sets the
    reference.

    Args:
        robot: the robot description (radii, wheelbase, encoder).
        pose: the starting pose (default the origin).
    """

    def __init__(self, robot: RobotConfig, pose: Pose2D | None = None):
        self.robot = robot
        self._start = pose or Pose2D(0.0, 0.0, 0.0)
        self._xyt = self._start.as_array()
        self._last: tuple[int, int] | None = None
        self._utime = self._start.utime

    @property
    def pose(self) -> Pose2D:
        """The current pose estimate, stamped with the utime of the last encoder message."""
        return Pose2D.from_array(self._xyt, self._utime)

    def reset(self, pose: Pose2D | None = None) -> None:
        """Start again from `pose` (default the starting pose); the next message sets the reference."""
        self._xyt = (pose or self._start).as_array()
        self._last = None

    def update(self, encoders: Encoders) -> Pose2D:
        """Integrate one encoder message; returns the new pose."""
        ticks = (int(encoders.left_ticks), int(encoders.right_ticks))
        if self._last is not None:
            ds_left, ds_right = wheel_distances(ticks[0] - self._last[0], ticks[1] - self._last[1],
                                                self.robot)
            self._xyt = odometry_step(self._xyt, ds_left, ds_right, self.robot.wheelbase)
        self._last = ticks
        self._utime = int(encoders.utime)
        return self.pose
