"""The simulator's noise: what makes the simulated MBot imperfect, and by how much.

The defaults are a real robot's, not zero (see worlds/README.md, "Noise"): odometry drifts
measurably over a few metres, the drive square still closes within the report's 3 cm.
`SimNoise.none()` switches every random effect off (the motors stay mismatched: that is the
robot, not noise).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["SimNoise"]


@dataclass(frozen=True)
class SimNoise:
    wheel_slip_std: float = 0.004
    """Relative std of each wheel's ground speed against its rim speed, drawn every 5 ms (scaled
    by √(5 ms/Δt) at other physics rates, so the random walk does not depend on the step): white,
    so it averages out over a straight line but leaves a random walk in heading and position."""
    wheel_radius_std: float = 0.0
    """Relative std of each true wheel radius against the robot description's, drawn per seed
    (0: the description's radii are the measured ones, as after the report's calibration)."""
    wheelbase_scrub: float = 0.001
    """Relative excess of the true effective wheelbase over the description's: the tyres' contact
    patches are wide, so the robot turns slightly less than the encoders say (a systematic drift)."""
    wheelbase_std: float = 0.0001
    """Relative std of the true effective wheelbase around that, drawn per seed."""
    motor_gain_std: float = 0.01
    """Relative std of each motor's gain, drawn per seed (robot-to-robot spread)."""
    gyro_bias_std: float = 0.003
    """[rad/s] std of the gyro's constant bias, drawn per seed (≈ 0.17 °/s, an MPU-6050 after
    the firmware's start-up calibration)."""
    gyro_noise_std: float = 0.002
    """[rad/s] white noise of each gyro reading."""
    accel_noise_std: float = 0.02
    """[m/s²] white noise of each accelerometer reading."""
    lidar: bool = True
    """Range noise and dropouts of the lidar (their sizes are the robot's LidarConfig)."""

    @classmethod
    def none(cls) -> "SimNoise":
        return cls(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False)
