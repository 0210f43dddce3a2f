"""A rotating 2-D lidar like the RPLidar A1, with its beams timed across the revolution.

One revolution of period T = 1/rate has N beams; beam i is measured at t_i = t_0 + i·T/N at the
sensor angle θ_i = 2π·i/N, and points in the world at

    φ_i = θ_robot(t_i) + angle_sign · θ_i                (angle_sign = +1 in the simulator)

from the robot's position at t_i (the pose is interpolated between physics steps). A moving robot
therefore produces the skew that the moving-scan correction of SLAM undoes. Ranges get Gaussian
noise of std σ; a beam returns nothing (range 0, intensity 0, the RPLidar's "no measurement") when
it drops out (probability p) or its wall is outside [min_range, max_range].

The scan's utime is t_0, the time of its first beam (the W18 logs' convention); it is published
once the last beam is measured.
"""

from __future__ import annotations

import numpy as np

from mbot_lab.config import LidarConfig
from mbot_lab.messages import LidarScan

__all__ = ["Lidar"]

INTENSITY = 47.0  # a typical RPLidar A1 quality byte for a good return


class Lidar:
    """Schedules revolutions and turns the pose history of one into a LidarScan.

    Args:
        config: rate, beams, range limits, noise, dropout and angle convention.
        rng: the generator of the range noise and dropouts.
        noisy: False for exact ranges.
    """

    def __init__(self, config: LidarConfig, rng: np.random.Generator, noisy: bool = True):
        self.config = config
        self.rng = rng
        self.noisy = noisy
        self.period_us = int(round(1e6 / config.rate_hz))
        n = config.beams
        self.thetas = 2.0 * np.pi * np.arange(n) / n
        self.offsets_us = (np.arange(n) * self.period_us) // n

    def scan(self, t0: int, times: np.ndarray, poses: np.ndarray, cast) -> LidarScan:
        """The revolution that began at `t0` [µs].

        Args:
            times: (K,) int µs of the recorded robot poses, covering [t0, t0 + period).
            poses: (K, 3) [x, y, θ unwrapped] at those times.
            cast: ``cast(origins (N, 2), directions (N,), max_range) -> (N,) distances``.
        """
        cfg = self.config
        beam_times = t0 + self.offsets_us
        x = np.interp(beam_times, times, poses[:, 0])
        y = np.interp(beam_times, times, poses[:, 1])
        heading = np.interp(beam_times, times, poses[:, 2])
        directions = heading + cfg.angle_sign * self.thetas
        ranges = cast(np.stack([x, y], axis=1), directions, cfg.max_range)
        if self.noisy:
            ranges = ranges + self.rng.normal(0.0, cfg.range_noise_std, ranges.shape)
            valid = self.rng.random(ranges.shape) >= cfg.dropout
        else:
            valid = np.ones(ranges.shape, dtype=bool)
        valid &= (ranges >= cfg.min_range) & (ranges <= cfg.max_range)
        ranges = np.where(valid, ranges, 0.0)
        intensities = np.where(valid, INTENSITY, 0.0)
        return LidarScan(int(t0), ranges, self.thetas.copy(), beam_times.astype(np.int64), intensities)
