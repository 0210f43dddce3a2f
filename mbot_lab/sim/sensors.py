"""Wheel encoders and the IMU of the simulated MBot.

Encoders count wheel rotation φ [rad] in whole ticks, like the Pico's quadrature decoder:

    ticks = polarity · floor(φ · ER · GR / 2π)

The gyro reads the body's true turn rate plus a constant bias and white noise,
ω_z,meas = ω_z + b + n, b ~ N(0, σ_b²) drawn once, n ~ N(0, σ_n²) each reading [rad/s]; the stack's
Imu message is in rad/s, and the LCM log codec writes the firmware's deg/s.
"""

from __future__ import annotations

import math

import numpy as np

from mbot_lab.config import RobotConfig
from mbot_lab.messages import Imu

__all__ = ["Encoders", "ImuModel"]

GRAVITY = 9.80665


class Encoders:
    """The two wheel encoders: integrate wheel angles, read whole ticks."""

    def __init__(self, robot: RobotConfig):
        self.robot = robot
        self.phi_left = 0.0   # [rad] wheel angle, forward positive
        self.phi_right = 0.0
        self._ticks_per_rad = robot.encoder_cpr * robot.gear_ratio / (2.0 * math.pi)

    def turn(self, omega_left: float, omega_right: float, dt: float) -> None:
        self.phi_left += omega_left * dt
        self.phi_right += omega_right * dt

    def read(self) -> tuple[int, int]:
        """(left, right) tick totals as the firmware reports them (polarity applied)."""
        return (self.robot.encoder_polarity_left * math.floor(self.phi_left * self._ticks_per_rad),
                self.robot.encoder_polarity_right * math.floor(self.phi_right * self._ticks_per_rad))


class ImuModel:
    """Gyro with bias and noise, accelerometer with noise, yaw integrated from the gyro."""

    def __init__(self, rng: np.random.Generator, bias_std: float, noise_std: float,
                 accel_noise_std: float):
        self.rng = rng
        self.bias = float(rng.normal(0.0, bias_std)) if bias_std > 0 else 0.0
        self.noise_std = noise_std
        self.accel_noise_std = accel_noise_std
        self.yaw = 0.0
        self._utime: int | None = None

    def read(self, utime: int, turn_rate: float, forward_accel: float, speed: float) -> Imu:
        """A reading at `utime` for the body's true turn rate [rad/s], forward acceleration [m/s²]
        and forward speed [m/s] (the centripetal term is speed · turn rate)."""
        gyro_z = turn_rate + self.bias
        if self.noise_std > 0:
            gyro_z += float(self.rng.normal(0.0, self.noise_std))
        accel = np.array([forward_accel, speed * turn_rate, GRAVITY])
        if self.accel_noise_std > 0:
            accel = accel + self.rng.normal(0.0, self.accel_noise_std, 3)
        if self._utime is not None:
            self.yaw += gyro_z * (utime - self._utime) * 1e-6
        self._utime = utime
        yaw = math.remainder(self.yaw, 2.0 * math.pi)
        return Imu(int(utime), np.array([0.0, 0.0, gyro_z]), accel, np.array([0.0, 0.0, yaw]))
