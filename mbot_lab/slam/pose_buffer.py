"""Time-stamped poses and their interpolation: the odometry (or a pose channel) at a scan's time."""

from __future__ import annotations

import bisect

import numpy as np

from mbot_lab.slam.moving_scan import interpolate_pose

__all__ = ["PoseBuffer"]


class PoseBuffer:
    """Time-stamped poses (arriving in utime order) and their interpolation (θ wrapped)."""

    def __init__(self) -> None:
        self.utimes: list[int] = []
        self.poses: list[tuple[float, float, float]] = []

    def add(self, utime: int, pose) -> None:
        if self.utimes and utime < self.utimes[-1]:
            return  # out of order: keep the buffer monotonic
        self.utimes.append(int(utime))
        self.poses.append((float(pose[0]), float(pose[1]), float(pose[2])))

    @property
    def first_utime(self) -> int | None:
        return self.utimes[0] if self.utimes else None

    @property
    def last_utime(self) -> int | None:
        return self.utimes[-1] if self.utimes else None

    def at(self, utime: int) -> np.ndarray | None:
        """(3,) pose at `utime`, None before the first pose; clamped to the last pose after it."""
        if not self.utimes or utime < self.utimes[0]:
            return None
        i = bisect.bisect_right(self.utimes, utime)
        if i >= len(self.utimes):
            return np.array(self.poses[-1])
        t0, t1 = self.utimes[i - 1], self.utimes[i]
        return interpolate_pose([utime], t0, self.poses[i - 1], t1, self.poses[i])[0]
