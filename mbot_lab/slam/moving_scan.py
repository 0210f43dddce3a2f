"""Moving-scan correction: where each lidar beam started and where it ended (report II.B.1).

A lidar revolution takes 1/rate seconds (~0.2 s for the W18 Scanse Sweep); the robot moves during
it. Each beam's origin is the robot pose interpolated at the beam's own time between the pose of the
previous scan and the pose of this scan (BotLab's ``MovingLaserScan``)::

    u_i = clip((t_i − t_prev) / (t_cur − t_prev), 0, 1)
    p_i = p_prev + u_i · (p_cur − p_prev)            (θ difference wrapped to (−π, π])
    beam direction φ_i = θ(p_i) + s · θ_i            s = the source's lidar angle_sign (±1)
    endpoint e_i = (x_i + r_i cos φ_i, y_i + r_i sin φ_i)

Beam times: when a scan's per-beam ``times`` do not span a meaningful part of the revolution (the
W18 Sweep logs step them by 1 µs), the beams are spread evenly, in array order, over the scan
period ``(utime − period, utime]`` where the period is the gap to the previous scan's utime (the
staff SLAM of those logs stamps its pose at the scan's last beam, i.e. utime is the end of the
revolution). Beams at or below the minimum range are dropped (no return); beams at or beyond the
maximum range are kept as *misses* (free space up to the maximum range, no hit).

`moving_scan` computes the correction in a few passes over the beams; `plain_moving_scan` writes
it out with `beam_times` and `interpolate_pose`, and the two return the same arrays bit for bit.

`ScanTiming` holds one lidar's timing for the SLAM node: the time a scan's pose is estimated for
(`ScanTiming.scan_time`) and the revolution each scan's beams are spread over (`ScanTiming.beams`,
and `ScanTiming.first_beams` for the first scan, which has no previous scan pose).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from typing import Callable

from mbot_lab.geometry import Pose2D, wrap_angle
from mbot_lab.messages import LidarScan

__all__ = ["MovingScan", "ScanTiming", "beam_times", "interpolate_pose", "moving_scan", "to_local"]


@dataclass(frozen=True, slots=True, eq=False)
class MovingScan:
    """A scan's beams in the world: origins (M, 3) [x, y, beam direction φ], ranges (M,) [m],
    endpoints (M, 2) [m], hit (M,) bool (False on a max-range ray), utime [µs] of the scan."""

    utime: int
    origins: np.ndarray
    ranges: np.ndarray
    endpoints: np.ndarray
    hit: np.ndarray

    def __len__(self) -> int:
        return int(self.ranges.shape[0])


def beam_times(scan: LidarScan, period_us: float) -> np.ndarray:
    """(N,) int64 time [µs] of each beam: the scan's own `times` when they span at least a quarter
    of the scan period, otherwise spread evenly over ``(utime − period, utime]`` in array order."""
    n = len(scan)
    times = np.asarray(scan.times, dtype=np.int64)
    if n and times.shape == (n,) and (times.max() - times.min()) >= 0.25 * period_us:
        return times
    steps = np.arange(1, n + 1, dtype=float) / max(n, 1)
    return (scan.utime - period_us + steps * period_us).astype(np.int64)


def interpolate_pose(t, t0: int, pose0, t1: int, pose1) -> np.ndarray:
    """(len(t), 3) poses at times `t` [µs], linear between pose0 at t0 and pose1 at t1 (clamped)."""
    t = np.asarray(t, dtype=float)
    pose0 = np.asarray(pose0, dtype=float)
    pose1 = np.asarray(pose1, dtype=float)
    span = float(t1 - t0)
    u = np.clip((t - t0) / span, 0.0, 1.0) if span > 0 else np.ones_like(t)
    delta = pose1 - pose0
    delta[2] = wrap_angle(delta[2])
    out = pose0 + u[:, None] * delta
    out[:, 2] = wrap_angle(out[:, 2])
    return out


def moving_scan(scan: LidarScan, prev_pose, prev_utime: int, pose, *, angle_sign: int = 1,
                min_range: float = 0.1, max_range: float = 8.0,
                period_us: float | None = None) -> MovingScan:
    """The beams of `scan` in the world frame, each from the pose interpolated at its time.

    Args:
        scan: the revolution; its utime is the time of `pose`.
        prev_pose, prev_utime: (3,) pose at the previous scan and its utime [µs].
        pose: (3,) pose at ``scan.utime``.
        angle_sign: +1 when a beam at sensor angle θ points at heading + θ, −1 for heading − θ.
        min_range, max_range: [m]; ranges ≤ min_range are dropped, ≥ max_range become misses.
        period_us: the revolution period; default the gap ``scan.utime − prev_utime``.

    The arrays of `plain_moving_scan`, bit for bit, in fewer passes: the poses are interpolated
    as three rows (x, y, θ) and wrapped in place, spread beam times are `beam_times`' stamps
    truncated in float64 as its int64 cast truncates them (the same numbers: a stamp is below
    2⁵³ µs), and a scan whose every range is finite and above min_range is not filtered.
    """
    ranges = np.asarray(scan.ranges, dtype=float)
    thetas = np.asarray(scan.thetas, dtype=float)
    times = np.asarray(scan.times, dtype=np.int64)
    utime, n = scan.utime, ranges.shape[0]
    if period_us is None or period_us <= 0:
        period_us = float(utime - prev_utime) if utime > prev_utime else 2.0e5
    start = utime - period_us if prev_utime >= utime else prev_utime
    if n and times.shape == (n,) and np.maximum.reduce(times) - np.minimum.reduce(times) >= 0.25 * period_us:
        t = times.astype(float)
    else:
        t = _spread(n) * period_us
        t += utime - period_us
        np.trunc(t, out=t)
    if not (n and np.minimum.reduce(ranges) > min_range and np.maximum.reduce(ranges) < np.inf):
        keep = np.isfinite(ranges) & (ranges > min_range)
        ranges, thetas, t = ranges[keep], thetas[keep], t[keep]
    ranges = np.minimum(ranges, max_range)
    hit = ranges < max_range
    # interpolate_pose, as rows x, y, θ: p_i = p_prev + u_i · (p_cur − p_prev), θ wrapped
    pose0 = np.asarray(prev_pose, dtype=float)
    delta = np.asarray(pose, dtype=float) - pose0
    delta[2] = wrap_angle(delta[2])
    span = float(utime - start)
    if span > 0:
        t -= start
        t /= span
        u = np.minimum(np.maximum(t, 0.0, out=t), 1.0, out=t)
    else:
        u = np.ones(ranges.shape[0])
    rows = delta[:, None] * u
    rows += pose0[:, None]
    rows[2] = wrap_angle(rows[2])
    phi = rows[2]
    if angle_sign == 1:
        phi += thetas
    elif angle_sign == -1:
        phi -= thetas
    else:
        phi += angle_sign * thetas
    origins = rows.T.copy()
    endpoints = np.empty((ranges.shape[0], 2))
    # cos and sin of the same strided column as plain_moving_scan, so that the same loop runs
    np.multiply(ranges, np.cos(origins[:, 2]), out=endpoints[:, 0])
    np.multiply(ranges, np.sin(origins[:, 2]), out=endpoints[:, 1])
    endpoints[:, 0] += rows[0]
    endpoints[:, 1] += rows[1]
    return MovingScan(int(utime), origins, ranges, endpoints, hit)


@functools.lru_cache(maxsize=8)
def _spread(n: int) -> np.ndarray:
    """(n,) read-only (1 … n) / n, `beam_times`' even spread of n beams over a revolution."""
    steps = np.arange(1, n + 1, dtype=float) / max(n, 1)
    steps.flags.writeable = False
    return steps


def plain_moving_scan(scan: LidarScan, prev_pose, prev_utime: int, pose, *, angle_sign: int = 1,
                      min_range: float = 0.1, max_range: float = 8.0,
                      period_us: float | None = None) -> MovingScan:
    """`moving_scan` written out as the module's docstring states it (`beam_times`,
    `interpolate_pose`); `moving_scan` returns the same arrays bit for bit
    (tests/slam/test_mapping.py). The arguments are `moving_scan`'s.
    """
    ranges = np.asarray(scan.ranges, dtype=float)
    if period_us is None or period_us <= 0:
        period_us = float(scan.utime - prev_utime) if scan.utime > prev_utime else 2.0e5
    times = beam_times(scan, period_us)
    keep = np.isfinite(ranges) & (ranges > min_range)
    ranges = np.minimum(ranges[keep], max_range)
    hit = ranges < max_range
    start = scan.utime - period_us if prev_utime >= scan.utime else prev_utime
    origins = interpolate_pose(times[keep], start, prev_pose, scan.utime, pose)
    origins[:, 2] = origins[:, 2] + angle_sign * np.asarray(scan.thetas, dtype=float)[keep]
    endpoints = origins[:, :2] + ranges[:, None] * np.column_stack(
        (np.cos(origins[:, 2]), np.sin(origins[:, 2])))
    return MovingScan(int(scan.utime), origins, ranges, endpoints, hit)


def to_local(beams: MovingScan, pose) -> tuple[np.ndarray, np.ndarray]:
    """The beams expressed in the frame of `pose` (3,): origins (M, 2) and endpoints (M, 2).

    The sensor model moves this fixed local picture with each particle, so the moving-scan
    correction (computed once from odometry) costs one rigid transform per particle.
    """
    x, y, theta = (float(v) for v in np.asarray(pose, dtype=float))
    c, s = np.cos(theta), np.sin(theta)
    rot = np.array([[c, s], [-s, c]])  # world → local
    origins = (beams.origins[:, :2] - (x, y)) @ rot.T
    endpoints = (beams.endpoints - (x, y)) @ rot.T
    return origins, endpoints


class ScanTiming:
    """One lidar's scan timing: when a scan's pose is estimated, and over which revolution its beams
    are spread before the moving-scan correction.

    Args:
        lidar: the robot's `mbot_lab.config.LidarConfig` (rate_hz [Hz], angle_sign, min_range and
            max_range [m] (beams clear free space up to its `clear_range`), latency_s [s]).
        correction: the moving-scan correction to apply (the mapping component's `moving_scan`).
        latency: subtract the lidar's stamping latency from degenerate stamps; False when the poses
            come from a channel that already belongs with each stamp (a log's own SLAM).
    """

    def __init__(self, lidar, correction: Callable[..., MovingScan] = moving_scan, *,
                 latency: bool = True):
        self.lidar = lidar
        self.correction = correction
        self.period_us = 1.0e6 / lidar.rate_hz        # one revolution [µs]
        self._longest_gap_us = 3.0e6 / lidar.rate_hz  # beyond: scans were lost, use one revolution
        self._latency_us = int(round(lidar.latency_s * 1e6)) if latency else 0

    def scan_time(self, scan: LidarScan) -> LidarScan:
        """The scan re-stamped at the end of its revolution, the time its pose is estimated for.

        With real per-beam times (the simulator, the RPLidar driver) that is the last beam's time;
        with degenerate ones (the W18 logs) the utime, less the lidar's stamping latency.
        """
        times = np.asarray(scan.times, dtype=np.int64)
        latency = self._latency_us
        end = scan.utime
        if times.size and times.shape == scan.ranges.shape and \
                times.max() - times.min() >= 0.25e6 / self.lidar.rate_hz:
            end, latency = int(times.max()), 0  # real beam times are on the robot's clock already
        if end == scan.utime and latency == 0:
            return scan
        return LidarScan(end - latency, scan.ranges, scan.thetas, times - latency, scan.intensities)

    def beams(self, scan: LidarScan, prev_utime: int | None, prev_pose, pose) -> MovingScan:
        """The beams of `scan`, moving from `prev_pose` (the previous scan's, at `prev_utime`) to
        `pose`; the revolution is the gap to the previous scan unless that is implausible.

        A gap of more than a few revolutions (scans lost, or a key-frame log that keeps one scan
        per half metre) leaves the revolution at its nominal period, and the pose at its start is
        read on the line from `prev_pose` at `prev_utime`, not taken to be `prev_pose`. A gap of
        less than half a revolution cannot be a revolution (stamps bunched by a logger: a key-frame
        log's scans 10 ms apart with a turn between them): the motion since `prev_pose` did not
        happen during this scan, whose beams all leave from `pose`."""
        gap = None if prev_utime is None else float(scan.utime - prev_utime)
        if gap is None or gap < 0.5 * self.period_us:
            return self._correct(scan, pose, scan.utime - int(self.period_us), pose, self.period_us)
        if gap > self._longest_gap_us:
            return self._correct(scan, prev_pose, prev_utime, pose, self.period_us)
        return self._correct(scan, prev_pose, scan.utime - int(gap), pose, gap)

    def first_beams(self, scan: LidarScan, poses, odometry, pose) -> MovingScan:
        """The first scan's beams: there is no previous scan pose, so the motion during the
        revolution comes from `poses` (a `mbot_lab.slam.pose_buffer.PoseBuffer` of the odometry or
        pose channel) at its start, carried onto `pose`: pose ⊕ (odometry⁻¹ ⊕ odometry_start).
        A robot that is already turning when the first scan arrives would otherwise seed the map
        with a smeared, rotated first scan, and every later estimate inherits that heading error."""
        begin = int(scan.utime - self.period_us)
        if poses.first_utime is None:
            return self.beams(scan, None, pose, pose)
        # (before the first odometry sample, the first sample: the robot starts at rest)
        start = Pose2D.from_array(poses.at(max(begin, poses.first_utime)))
        moved = start.relative_to(Pose2D.from_array(odometry))
        start_pose = Pose2D.from_array(pose).compose(moved).as_array()
        return self._correct(scan, start_pose, begin, pose, self.period_us)

    def _correct(self, scan, prev_pose, prev_utime, pose, period_us) -> MovingScan:
        lidar = self.lidar
        return self.correction(scan, prev_pose, prev_utime, pose, angle_sign=lidar.angle_sign,
                               min_range=lidar.min_range, max_range=lidar.clear_range,
                               period_us=period_us)
