"""CARMEN text logs (the Radish / Freiburg "corrected" datasets) to LCM logs in the course layout.

A CARMEN log (plain or gzipped) is lines of ``KEYWORD fields…``; the ones used here:

* ``FLASER n r₁ … rₙ x y θ ox oy oθ timestamp host logger_timestamp`` — a front-laser scan of n
  beams over 180°, from the robot's right to its left (CARMEN's convention), with the *corrected*
  pose of the laser (x, y, θ): a scan on LIDAR, the pose on TRUE_POSE.
* ``ODOM x y θ tv rv accel timestamp host logger_timestamp`` — wheel odometry, re-anchored in the
  corrected logs: the first ODOM after scan k equals scan k's corrected pose C_k, the following
  ones compose the wheel motion since. The raw odometry is rebuilt by chaining the steps::

      R(line i after scan k) = R_k ⊕ C_k⁻¹ ⊕ ODOM_i,   R_k = R(last ODOM line before scan k)

  (before the first scan, ODOM is raw: R = ODOM). Published on ODOMETRY, at every ODOM line.
* ``PARAM robot_frontlaser_offset d`` — the laser ahead of the robot centre [m] (recorded in the
  description; the corrected poses, and so the re-anchored odometry, are the laser's already);
  ``PARAM robot_front_laser_max r`` — the maximum range; readings at or above it are no return.

Beam k of n points at θ_k = (k − (n − 1)/2) · π/n (n beams of π/n each, centred on the heading).
The file's order is the order of events: each FLASER's odometry is the ODOM lines before it. The
stamps do not always agree (Intel: scans stamped up to 0.9 s after the odometry that follows them,
re-anchoring ODOM lines stamped 0, 10 ms ties between lines that moved), and a replay orders by
stamp, so the stamps are repaired in file order (`monotonic_utimes`): the longest non-decreasing
run is kept, every other stamp is re-timed on the line between its kept neighbours, and ties are
spread 1 µs apart.

* ``NEFF n`` — after a scan, the effective sample size of the particle filter that made the
  corrected poses: on LOG_NEFF at the scan's stamp (`mbot-lab replay --export` shows ours beside it).

A SENSOR_DESCRIPTION message at the start of the output says all that (preset ``radish-sick``), so
the replay needs no flags. Comments (``#``), other keywords (RLASER, TRUEPOS, SYNC …) are
skipped; a malformed line is counted and reported with its line number, and the rest is kept.
"""

from __future__ import annotations

import bisect
import gzip
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from mbot_lab import messages as m
from mbot_lab.errors import LogFormatError
from mbot_lab.geometry import Pose2D

__all__ = ["CarmenLog", "read_carmen", "write_lcm", "monotonic_utimes", "DEFAULT_MAX_RANGE"]

DEFAULT_MAX_RANGE = 80.0  # [m] a SICK LMS's maximum; CARMEN writes no return as 81.9
PRESET = "radish-sick"


#: [s] per scan: scans closer together than this on average were not stamped by a clock.
UNTIMED_S = 1e-3


def clocked(duration_s: float, scans: int) -> bool:
    """Whether `scans` scans over `duration_s` [s] were stamped by a clock (UNTIMED_S a scan, at
    least); a log of one scan has nothing to say against it."""
    return scans < 2 or duration_s >= UNTIMED_S * scans


@dataclass
class CarmenLog:
    """The messages of one CARMEN log, in file order, and what went wrong reading it.

    scans, truth, odometry: lists of LidarScan, Pose2D (corrected laser poses at the scans), Pose2D
    (raw odometry); max_range [m]; laser_offset (x, y, θ) in the robot frame; malformed: (line
    number, reason) of every line that could not be read; retimed: stamps that ran backwards in
    file order, and missing: stamps of 0, both re-timed (`monotonic_utimes`); neff: {scan index:
    the NEFF line after it}."""

    scans: list = field(default_factory=list)
    truth: list = field(default_factory=list)
    odometry: list = field(default_factory=list)
    max_range: float = DEFAULT_MAX_RANGE
    laser_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    malformed: list[tuple[int, str]] = field(default_factory=list)
    retimed: int = 0
    missing: int = 0
    neff: dict[int, float] = field(default_factory=dict)

    def first(self, n: int) -> "CarmenLog":
        """The log cut after its first `n` scans: their truth and NEFF lines, and the odometry up
        to a second after the last of them (the motion into it)."""
        scans = self.scans[:n]
        end = scans[-1].utime + 1_000_000 if scans else -1
        return replace(self, scans=scans, truth=self.truth[:n],
                       odometry=[p for p in self.odometry if p.utime <= end],
                       neff={i: v for i, v in self.neff.items() if i < n})

    @property
    def duration_s(self) -> float:
        """[s] from the first scan to the last."""
        return (self.scans[-1].utime - self.scans[0].utime) / 1e6 if self.scans else 0.0

    @property
    def timed(self) -> bool:
        """Whether the stamps are a clock: the scans span at least UNTIMED_S per scan. A file
        whose stamps were written to too few digits (Belgioioso: 1.01893e+09 on every line)
        keeps its order, re-timed a microsecond apart, and has no duration to speak of."""
        return clocked(self.duration_s, len(self.scans))

    @property
    def field_of_view(self) -> float:
        return math.pi * (1.0 - 1.0 / len(self.scans[0])) if self.scans else math.pi


def _open(path: Path):
    try:
        with path.open("rb") as probe:
            gzipped = probe.read(2) == b"\x1f\x8b"
    except FileNotFoundError:
        raise LogFormatError(f"{path}: no such CARMEN log") from None
    except OSError as exc:
        raise LogFormatError(f"{path}: cannot be opened ({exc.strerror})") from None
    return gzip.open(path, "rt", errors="replace") if gzipped else path.open("rt", errors="replace")


def _utime(seconds: float) -> int:
    if not math.isfinite(seconds) or seconds < 0:
        raise ValueError("timestamp is not a non-negative number")
    return int(round(seconds * 1e6))


def beam_angles(n: int) -> np.ndarray:
    """(n,) beam angles [rad], right to left, π/n apart and centred on the heading."""
    return (np.arange(n) - (n - 1) / 2.0) * (math.pi / n)


def monotonic_utimes(utimes, missing=None) -> tuple[np.ndarray, int]:
    """Stamps in file order made strictly increasing, and how many were out of order.

    The longest non-decreasing subsequence of the stamps (leaving out the `missing` ones, a bool
    mask) is kept; every other stamp is re-timed by linear interpolation between its kept
    neighbours (by position in the file), and then t_i ← max(t_i, t_{i−1} + 1 µs).
    """
    t = np.asarray(utimes, dtype=np.int64)
    known = np.ones(t.shape, bool) if missing is None else ~np.asarray(missing, bool)
    candidates = np.flatnonzero(known)
    tails: list[int] = []          # tails[k]: the smallest last stamp of a run of length k + 1
    ends: list[int] = []           # its position
    parent = np.full(t.shape, -1, dtype=np.int64)
    for i in candidates:
        k = bisect.bisect_right(tails, int(t[i]))
        parent[i] = ends[k - 1] if k else -1
        if k == len(tails):
            tails.append(int(t[i]))
            ends.append(int(i))
        else:
            tails[k], ends[k] = int(t[i]), int(i)
    kept = []
    i = ends[-1] if ends else -1
    while i >= 0:
        kept.append(i)
        i = int(parent[i])
    kept = np.array(kept[::-1], dtype=np.int64)
    positions = np.arange(t.shape[0])
    out = np.round(np.interp(positions, kept, t[kept])).astype(np.int64) if kept.size else t.copy()
    out = np.maximum.accumulate(out - positions) + positions
    return out, int(candidates.size - kept.size)


def read_carmen(path: str | Path) -> CarmenLog:
    """Parse a CARMEN log (see the module docstring). Raises LogFormatError when the file cannot be
    read or holds no FLASER scan; malformed lines are collected in ``CarmenLog.malformed``."""
    path = Path(path)
    log = CarmenLog()
    raw_anchor: Pose2D | None = None   # R_k ⊕ C_k⁻¹, the map from re-anchored to raw odometry
    last_raw = Pose2D(0.0, 0.0, 0.0)
    order: list[bool] = []             # file order: True a scan, False an ODOM line
    number = 0                         # the last line read
    try:
        with _open(path) as lines:
            for number, line in enumerate(lines, start=1):
                words = line.split()
                if not words or words[0].startswith("#"):
                    continue
                try:
                    if words[0] == "PARAM" and len(words) >= 3:
                        _param(log, words)
                    elif words[0] == "ODOM":
                        if len(words) < 8:
                            raise ValueError(f"{len(words) - 1} fields, expected at least 7")
                        x, y, theta, t = (float(words[i]) for i in (1, 2, 3, 7))
                        odom = Pose2D(x, y, theta, _utime(t))
                        if not all(map(math.isfinite, (x, y, theta))):
                            raise ValueError("a pose value is not a number")
                        last_raw = odom if raw_anchor is None else raw_anchor.compose(odom)
                        log.odometry.append(Pose2D(last_raw.x, last_raw.y, last_raw.theta, odom.utime))
                        order.append(False)
                    elif words[0] == "NEFF":
                        if len(words) < 2 or not log.scans:
                            raise ValueError("no value" if len(words) < 2 else "before the first scan")
                        value = float(words[1])
                        if not math.isfinite(value) or value <= 0:
                            raise ValueError("the effective sample size is not a positive number")
                        log.neff[len(log.scans) - 1] = value
                    elif words[0] == "FLASER":
                        scan, corrected = _flaser(words)
                        log.scans.append(scan)
                        log.truth.append(corrected)
                        raw_anchor = last_raw.compose(_inverse(corrected))
                        order.append(True)
                except ValueError as exc:
                    log.malformed.append((number, f"{words[0]}: {exc}"))
    except (OSError, EOFError) as exc:  # a truncated or corrupt gzip stream: keep what was read
        log.malformed.append((number + 1, f"the file ends in a damaged stream ({exc})"))
    if not log.scans:
        raise LogFormatError(f"{path}: no FLASER scans (is it a CARMEN log?)")
    _repair_stamps(log, order)
    return log


def _repair_stamps(log: CarmenLog, order: list[bool]) -> None:
    """Re-stamp the scans, their corrected poses and the odometry with `monotonic_utimes` of the
    file order (`order`: True for a scan, False for an ODOM line)."""
    stamps = []
    scans, odometry = iter(log.scans), iter(log.odometry)
    for is_scan in order:
        stamps.append((next(scans) if is_scan else next(odometry)).utime)
    stamps = np.array(stamps, dtype=np.int64)
    utimes, log.retimed = monotonic_utimes(stamps, missing=stamps == 0)
    log.missing = int((stamps == 0).sum())
    is_scan = np.array(order, bool)
    scan_times, odometry_times = utimes[is_scan], utimes[~is_scan]
    log.scans = [replace(s, utime=int(u), times=np.full(len(s), int(u), dtype=np.int64))
                 for s, u in zip(log.scans, scan_times)]
    log.truth = [replace(p, utime=int(u)) for p, u in zip(log.truth, scan_times)]
    log.odometry = [replace(p, utime=int(u)) for p, u in zip(log.odometry, odometry_times)]


def _param(log: CarmenLog, words: list[str]) -> None:
    name, value = words[1], words[2]
    if name == "robot_frontlaser_offset":
        log.laser_offset = (float(value), 0.0, 0.0)
    elif name == "robot_front_laser_max":
        log.max_range = float(value)


def _flaser(words: list[str]) -> tuple[m.LidarScan, Pose2D]:
    n = int(words[1])
    if n < 1 or len(words) < n + 9:
        raise ValueError(f"{len(words) - 2} fields after the beam count {n}, expected at least {n + 7}")
    ranges = np.array(words[2:2 + n], dtype=float)
    x, y, theta = (float(v) for v in words[2 + n:5 + n])
    utime = _utime(float(words[8 + n]))
    if not (np.isfinite(ranges).all() and all(map(math.isfinite, (x, y, theta)))):
        raise ValueError("a range or pose value is not a number")
    scan = m.LidarScan(utime, ranges, beam_angles(n), np.full(n, utime, dtype=np.int64), np.zeros(n))
    return scan, Pose2D(x, y, theta, utime)


def _inverse(pose: Pose2D) -> Pose2D:
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    return Pose2D(-c * pose.x - s * pose.y, s * pose.x - c * pose.y, -pose.theta)


def sensor_description(log: CarmenLog, origin: str):
    """The SENSOR_DESCRIPTION message of an imported log (preset radish-sick, its lidar)."""
    from mbot_lab.config import preset
    from mbot_lab.lcmtypes.mbot_lab_msgs import sensor_description_t

    lidar = preset(PRESET).lidar
    desc = sensor_description_t()
    desc.utime = log.scans[0].utime
    desc.preset, desc.lidar_model = PRESET, lidar.model
    desc.field_of_view = log.field_of_view
    desc.angle_sign = 1
    desc.min_range, desc.max_range, desc.rate_hz = lidar.min_range, log.max_range, lidar.rate_hz
    desc.laser_offset_x, desc.laser_offset_y, desc.laser_offset_theta = log.laser_offset
    desc.origin = origin
    return desc


def _effective_size(utime: int, value: float):
    from mbot_lab.lcmtypes.mbot_lab_msgs import effective_size_t

    message = effective_size_t()
    message.utime, message.effective_size = int(utime), float(value)
    return message


def write_lcm(log: CarmenLog, out: str | Path, origin: str = "") -> int:
    """Write the log as LCM events in utime order (SENSOR_DESCRIPTION first); returns the count."""
    from mbot_lab.logs import codec
    from mbot_lab.logs.eventlog import LogWriter

    events = [(s.utime, 1, m.LIDAR, s) for s in log.scans]
    events += [(p.utime, 2, m.TRUE_POSE, p) for p in log.truth]
    events += [(p.utime, 0, m.ODOMETRY, p) for p in log.odometry]
    events += [(log.scans[i].utime, 3, m.LOG_NEFF, _effective_size(log.scans[i].utime, value))
               for i, value in log.neff.items() if i < len(log.scans)]
    events.sort(key=lambda e: (e[0], e[1]))
    description = sensor_description(log, origin)
    with LogWriter(out) as writer:
        writer.write(m.SENSOR_DESCRIPTION, description.utime, description.encode())
        for utime, _, channel, message in events:
            writer.write(channel, utime, codec.encode(channel, message))
        return writer.count
