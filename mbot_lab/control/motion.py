"""Rotate–Translate–Rotate waypoint following → body velocity commands (report II.A.1).

For each waypoint (x_g, y_g, θ_g) of a path, with the robot at (x, y, θ):

1. ROTATE to face the waypoint:  α = atan2(y_g − y, x_g − x),  ω = sat(k_ω·wrap(α − θ)), v = 0,
   until |wrap(α − θ)| < heading_tolerance, or the error changed sign within 3·heading_tolerance
   (the robot turned through the heading: with the wheels' minimum turn rate and a noisy SLAM
   pose it would otherwise dither about it); skipped when the waypoint is within
   position_tolerance;
2. TRANSLATE to it: with d the distance left along the segment from the point where the translation
   began, v = sat(k_v·d) (never below min_speed, ramped by max_accel), and a heading correction
   ω = sat(k_h·wrap(α − θ)), until d < position_tolerance or the robot has passed the waypoint;
3. ROTATE to the waypoint's heading:  ω = sat(k_ω·wrap(θ_g − θ)) until within heading_tolerance
   (or turned through it, as in 1).

`sat` clips to the limits and lifts non-zero turn rates to min_turn_rate, where the wheels leave
their dead band. The controller runs on whatever pose it is fed (odometry, or the SLAM pose).

Example:
    >>> mc = MotionController()
    >>> mc.set_path(np.array([[1.0, 0.0, 0.0]]))
    >>> v, w = mc.update(Pose2D(0.0, 0.0, 0.0, utime=0))
    >>> v > 0.0, w == 0.0
    (True, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mbot_lab.geometry import Pose2D, wrap_angle

__all__ = ["MotionParams", "MotionController"]


@dataclass(frozen=True)
class MotionParams:
    """RTR controller settings.

    Args:
        max_speed: forward speed limit [m/s].
        min_speed: slowest forward speed while translating [m/s].
        max_accel: ramp of the forward speed [m/s²].
        max_turn_rate: turn rate limit [rad/s].
        min_turn_rate: slowest commanded turn [rad/s].
        k_v: forward speed per metre left [1/s].
        k_turn: turn rate per radian of heading error in the rotations [1/s].
        k_heading: heading correction while translating [1/s].
        position_tolerance: a waypoint is reached within this distance [m].
        heading_tolerance: a rotation ends within this heading error [rad].
    """

    max_speed: float = 0.25
    min_speed: float = 0.04
    max_accel: float = 0.5
    max_turn_rate: float = 1.5
    min_turn_rate: float = 0.25
    k_v: float = 1.5
    k_turn: float = 2.5
    k_heading: float = 1.5
    position_tolerance: float = 0.005
    heading_tolerance: float = 0.015


class MotionController:
    """The RTR state machine; feed poses with `update`, read (v, ω)."""

    ROTATE_TO_GOAL = "rotate"
    TRANSLATE = "translate"
    ROTATE_TO_HEADING = "final-rotate"
    IDLE = "idle"

    def __init__(self, params: MotionParams | None = None):
        self.params = params or MotionParams()
        self.path = np.zeros((0, 3))
        self.index = 0
        self.state = self.IDLE
        self._segment_start: np.ndarray | None = None
        self._v = 0.0
        self._utime: int | None = None
        self._last_error: float | None = None   # heading error of the previous rotation tick

    @property
    def done(self) -> bool:
        """True when there is no path or every waypoint has been reached."""
        return self.state == self.IDLE

    def set_path(self, poses) -> None:
        """Follow `poses`, (N, 3) [x, y, θ], from its first waypoint."""
        self.path = np.asarray(poses, dtype=float).reshape(-1, 3)
        self.index = 0
        self.state = self.ROTATE_TO_GOAL if len(self.path) else self.IDLE
        self._segment_start = None
        self._v = 0.0
        self._last_error = None

    def update(self, pose: Pose2D) -> tuple[float, float]:
        """The body velocity command (v [m/s], ω [rad/s]) for the robot at `pose`."""
        dt = 0.04 if self._utime is None else max((pose.utime - self._utime) * 1e-6, 1e-3)
        self._utime = pose.utime
        p = self.params
        for _ in range(3 * len(self.path) + 1):   # fall through finished states within one call
            if self.state == self.IDLE:
                self._v = 0.0
                return 0.0, 0.0
            goal = self.path[self.index]
            dx, dy = goal[0] - pose.x, goal[1] - pose.y
            distance = math.hypot(dx, dy)
            if self.state == self.ROTATE_TO_GOAL:
                if distance < p.position_tolerance:
                    self.state = self.ROTATE_TO_HEADING
                    continue
                error = wrap_angle(math.atan2(dy, dx) - pose.theta)
                if self._aligned(error):
                    self.state = self.TRANSLATE
                    self._segment_start = np.array([pose.x, pose.y])
                    continue
                return 0.0, self._turn(p.k_turn * error)
            if self.state == self.TRANSLATE:
                start = self._segment_start
                direction = goal[:2] - start
                length = float(np.hypot(*direction))
                along = float(np.dot([pose.x - start[0], pose.y - start[1]], direction) / length) \
                    if length > 0 else length
                remaining = length - along
                if remaining < p.position_tolerance:
                    self.state = self.ROTATE_TO_HEADING
                    self._v = 0.0
                    continue
                target = min(max(p.k_v * remaining, p.min_speed), p.max_speed)
                self._v = min(target, self._v + p.max_accel * dt)
                heading_error = wrap_angle(math.atan2(dy, dx) - pose.theta) if distance > 0.05 else 0.0
                w = min(max(p.k_heading * heading_error, -p.max_turn_rate), p.max_turn_rate)
                return self._v, w
            # ROTATE_TO_HEADING
            error = wrap_angle(goal[2] - pose.theta)
            if self._aligned(error):
                self.index += 1
                self.state = self.ROTATE_TO_GOAL if self.index < len(self.path) else self.IDLE
                continue
            return 0.0, self._turn(p.k_turn * error)
        return 0.0, 0.0

    def _aligned(self, error: float) -> bool:
        """Within heading_tolerance, or turned through zero error since the last tick."""
        tolerance = self.params.heading_tolerance
        last, self._last_error = self._last_error, error
        if abs(error) < tolerance:
            self._last_error = None
            return True
        crossed = last is not None and last * error < 0 and abs(error) < 3 * tolerance
        if crossed:
            self._last_error = None
        return crossed

    def _turn(self, w: float) -> float:
        p = self.params
        magnitude = min(max(abs(w), p.min_turn_rate), p.max_turn_rate)
        return math.copysign(magnitude, w)
