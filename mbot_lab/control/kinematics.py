"""Differential-drive kinematics: the body velocity (v, ω) and the two wheel speeds (report II.A.1).

    v_L = v − ω·b/2,    v_R = v + ω·b/2          v = (v_L + v_R) / 2,    ω = (v_R − v_L) / b

with b the wheelbase; a wheel speed measured from the encoders is its arc (eqs. 1–2,
`mbot_lab.odometry.odometry.wheel_distances`) over the time between two encoder messages.

Example:
    >>> wheel_speeds(0.2, 1.0, 0.16)
    (0.12000000000000001, 0.28)
    >>> body_velocity(0.12, 0.28, 0.16)
    (0.2, 1.0000000000000002)
"""

from __future__ import annotations

from mbot_lab.config import RobotConfig
from mbot_lab.messages import Encoders
from mbot_lab.odometry.odometry import wheel_distances

__all__ = ["body_velocity", "measured_wheel_speeds", "wheel_speeds"]


def wheel_speeds(v: float, w: float, wheelbase: float) -> tuple[float, float]:
    """(v_L, v_R) [m/s] of a body velocity v [m/s], ω [rad/s]."""
    half = w * wheelbase / 2
    return v - half, v + half


def body_velocity(left: float, right: float, wheelbase: float) -> tuple[float, float]:
    """(v [m/s], ω [rad/s]) of the wheel speeds v_L, v_R [m/s]."""
    return (left + right) / 2, (right - left) / wheelbase


def measured_wheel_speeds(prev: Encoders, enc: Encoders, robot: RobotConfig) -> tuple[float, float] | None:
    """(v_L, v_R) [m/s] over the ticks of `enc` since `prev`; None when no time passed."""
    if enc.utime <= prev.utime:
        return None
    dt = (enc.utime - prev.utime) / 1e6
    left, right = wheel_distances(enc.left_delta, enc.right_delta, robot)
    return left / dt, right / dt
