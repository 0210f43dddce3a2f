"""Planar poses and angles. Angles are radians wrapped to (-pi, pi]."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def wrap_angle(theta):
    """Wrap an angle (scalar or array) to (-pi, pi].

    Uses ``pi - (pi - theta) mod 2pi`` so that +pi stays +pi and -pi maps to +pi.
    """
    if isinstance(theta, (float, int)):
        # a scalar (the simulator's and the nodes' many calls): the same numbers as np.mod, which
        # follows Python's float % (the fmod, moved into the divisor's sign)
        return math.pi - (math.pi - float(theta)) % math.tau
    wrapped = np.pi - np.mod(np.pi - np.asarray(theta, dtype=float), 2.0 * np.pi)
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped


def relative_poses(poses, origin) -> np.ndarray:
    """(N, 3) poses [x, y, θ] expressed in the frame of `origin` (3,): origin⁻¹ ⊕ pose; with
    origins (N, 3), each pose in the frame of its own origin.

    The pose difference in the robot frame (what odometry moved between two samples, or a route
    seen from its start): rotate the world-frame offset by −θ_origin::

        x' =  cos θ₀ · (x − x₀) + sin θ₀ · (y − y₀)
        y' = −sin θ₀ · (x − x₀) + cos θ₀ · (y − y₀)
        θ' = θ − θ₀                     (in (−2π, 2π): `wrap_angle` it to show it)

    θ' is left unwrapped because a difference is mostly composed back onto a pose, and `compose`
    wraps the sum once; wrapping twice would change its last bit, and the simulator's closed
    loop (exploration) amplifies a last bit into a different run.
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    if np.ndim(origin) == 2:
        x0, y0, t0 = np.asarray(origin, dtype=float).T
        c, s = np.cos(t0), np.sin(t0)
    else:
        x0, y0, t0 = (float(v) for v in origin)
        c, s = math.cos(t0), math.sin(t0)
    dx, dy = poses[:, 0] - x0, poses[:, 1] - y0
    return np.column_stack([c * dx + s * dy, -s * dx + c * dy, poses[:, 2] - t0])


def path_length(points) -> float:
    """Length Σ_k ‖p_{k+1} − p_k‖ of a polyline; 0 for fewer than two points.

    Args:
        points: (N, 3) poses [x m, y m, θ rad] (θ is ignored: the length is in metres), or a cell
            path (N, 2) (row, col) (the length is in cells: 1 per straight step, √2 per diagonal).
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or len(p) < 2:
        return 0.0
    d = np.diff(p[:, :2], axis=0)
    return float(np.hypot(d[:, 0], d[:, 1]).sum())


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

    def relative_to(self, origin: "Pose2D") -> "Pose2D":
        """This pose seen from `origin`, in origin's frame (origin⁻¹ ⊕ self, θ unwrapped: see
        `relative_poses`): the inverse of `compose`, ``origin.compose(p.relative_to(origin)) ≈ p``.
        `relative_poses` of one pose in floats (the same operations, so the same numbers: the
        simulator's loop calls it for every odometry pose)."""
        c, s = math.cos(origin.theta), math.sin(origin.theta)
        dx, dy = self.x - origin.x, self.y - origin.y
        return Pose2D(c * dx + s * dy, -s * dx + c * dy, float(self.theta - origin.theta), self.utime)
