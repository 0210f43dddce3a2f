"""Planar poses and angles. Angles are radians wrapped to (-pi, pi]."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def wrap_angle(theta):
    """Wrap an angle (scalar or array) to (-pi, pi].

    Uses ``pi - (pi - theta) mod 2pi`` so that +pi stays +pi and -pi maps to +pi.
    """
    wrapped = np.pi - np.mod(np.pi - np.asarray(theta, dtype=float), 2.0 * np.pi)
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped


@dataclass(frozen=True, slots=True)
class Pose2D:
    """A pose in the plane: x [m], y [m], theta [rad], stamped with utime [µs] when it is a message."""

    x: float
    y: float
    theta: float = 0.0
    utime: int = 0

    def as_array(self) -> np.ndarray:
        """The pose as a (3,) float array [x, y, theta]."""
        return np.array([self.x, self.y, self.theta])

    @classmethod
    def from_array(cls, xyt, utime: int = 0) -> "Pose2D":
        return cls(float(xyt[0]), float(xyt[1]), float(xyt[2]), int(utime))

    def distance_to(self, other: "Pose2D") -> float:
        return math.hypot(other.x - self.x, other.y - self.y)

    def compose(self, delta: "Pose2D") -> "Pose2D":
        """This pose moved by ``delta`` expressed in this pose's frame (SE(2) product)."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2D(
            self.x + c * delta.x - s * delta.y,
            self.y + s * delta.x + c * delta.y,
            wrap_angle(self.theta + delta.theta),
            delta.utime or self.utime,
        )
