"""Differential-drive kinematics: the body velocity (v, ω) and the two wheel speeds (report II.A.1).

    v_L = v − ω·b/2,    v_R = v + ω·b/2          v = (v_L + v_R) / 2,    ω = (v_R − v_L) / b

with b the wheelbase. A wheel's travel over a tick change Δe as its encoder reports it is the arc

    Δs = r · Δφ,    Δφ = 2π · polarity · Δe / (ER · GR)        (report eqs. 1–2)

(ER encoder counts per motor revolution, GR the gear ratio, r that wheel's radius), and a wheel
speed measured from the encoders is that arc over the time between two encoder messages. The
simulated Pico's wheel loop, the firmware emulator and the calibration sweep measure the wheels
with `wheel_travel`, so none of them depends on the odometry component (a student's, or one not
written yet).

Example:
    >>> wheel_speeds(0.2, 1.0, 0.16)
    (0.12000000000000001, 0.28)
    >>> body_velocity(0.12, 0.28, 0.16)
    (0.2, 1.0000000000000002)
    >>> from mbot_lab.config import preset
    >>> [round(s, 4) for s in wheel_travel(3744, -3744, preset("mbot-classic"))]   # one turn each way
    [0.263, -0.263]
"""

from __future__ import annotations

import math

import numpy as np

from mbot_lab.config import RobotConfig
from mbot_lab.messages import Encoders

__all__ = ["body_velocity", "measured_wheel_speeds", "wheel_speeds", "wheel_travel"]


def wheel_speeds(v: float, w: float, wheelbase: float) -> tuple[float, float]:
    """(v_L, v_R) [m/s] of a body velocity v [m/s], ω [rad/s]."""
    half = w * wheelbase / 2
    return v - half, v + half


def body_velocity(left: float, right: float, wheelbase: float) -> tuple[float, float]:
    """(v [m/s], ω [rad/s]) of the wheel speeds v_L, v_R [m/s]."""
    return (left + right) / 2, (right - left) / wheelbase


def wheel_travel(delta_left, delta_right, robot: RobotConfig):
    """(Δs_L, Δs_R) [m]: the arcs the wheels travelled for tick changes as the encoders report
    them (scalars or arrays), forward positive: Δs = r · 2π · polarity · Δe / (ER · GR).

    Floats for scalar ticks, arrays like the input otherwise.
    """
    ticks_per_rev = robot.ticks_per_wheel_rev
    # the association r · (2π · polarity · Δe / (ER · GR)) of the course's odometry, to the last bit
    left = robot.wheel_radius_left * (
        2.0 * math.pi * robot.encoder_polarity_left * np.asarray(delta_left, float) / ticks_per_rev)
    right = robot.wheel_radius_right * (
        2.0 * math.pi * robot.encoder_polarity_right * np.asarray(delta_right, float) / ticks_per_rev)
    if left.ndim == 0:
        return float(left), float(right)
    return left, right


def measured_wheel_speeds(prev: Encoders, enc: Encoders, robot: RobotConfig) -> tuple[float, float] | None:
    """(v_L, v_R) [m/s] over the ticks of `enc` since `prev`; None when no time passed."""
    if enc.utime <= prev.utime:
        return None
    dt = (enc.utime - prev.utime) / 1e6
    left, right = wheel_travel(enc.left_delta, enc.right_delta, robot)
    return left / dt, right / dt
