"""The SLAM node: mapping, action-only, localization or full SLAM on the bus (report II.B).

Modes (the BotLab ``slam`` program's):

* ``mapping`` — poses come from a channel (SLAM_POSE by default, e.g. a log's own SLAM); the node
  builds the map from them and republishes them, interpolated at each scan, as its SLAM_POSE.
* ``action`` — the particle filter with the action model only (no sensor model); maps with it.
* ``localization`` — the particle filter on a given map; the map is not changed.
* ``slam`` — the particle filter on the map it builds from its own estimates.

Wiring::

    bus = Bus()
    node = SlamNode(SlamConfig(mode="slam"), robot=preset("botlab-w18"))
    node.attach(bus)          # subscribes LIDAR and the odometry (and pose) channels
    ...                       # a source publishes on the bus
    node.flush()              # process the scans still waiting for odometry

Each scan is processed once odometry (or the pose channel) has passed its utime, so the pose at
the scan is interpolated, never extrapolated. Outputs: SLAM_POSE (Pose2D at the scan's utime),
SLAM_PARTICLES (every scan, filter modes), SLAM_MAP (every ``map_every`` scans and at flush).
Components come from a `mbot_lab.components.Registry` (default: the reference implementations).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from typing import Any

import numpy as np

from mbot_lab import messages as m
from mbot_lab.bus import Bus
from mbot_lab.components import REFERENCE, Registry
from mbot_lab.config import RobotConfig, preset
from mbot_lab.geometry import Pose2D
from mbot_lab.slam.moving_scan import interpolate_pose, to_local
from mbot_lab.slam.occupancy_grid import OccupancyGrid

__all__ = ["MODES", "SlamConfig", "SlamNode", "PoseBuffer"]

MODES = ("mapping", "action", "localization", "slam")


@dataclass
class SlamConfig:
    """mode: one of MODES; particles, seed; pose_channel: the poses of ``mapping`` mode;
    odometry_channel: ODOMETRY (poses) or MBOT_ENCODERS (ticks, integrated here by the
    odometry.gyrodometry component with MBOT_IMU, or odometry.odometry when use_gyro is False); start: (3,)
    known start pose or "uniform" (localization over the map's free space); init_std: spread of
    the particles around a known start; map_size_m / meters_per_cell: the new map of mapping modes;
    map_every: publish SLAM_MAP every k scans; action / sensor / mapping: the components' parameter
    dataclasses (None: their defaults)."""

    mode: str = "slam"
    particles: int = 1000
    seed: int = 0
    pose_channel: str = m.SLAM_POSE
    odometry_channel: str = m.ODOMETRY
    use_gyro: bool = True
    start: Any = (0.0, 0.0, 0.0)
    init_std: tuple[float, float, float] = (0.0, 0.0, 0.0)
    map_size_m: float = 10.0
    meters_per_cell: float = 0.05
    map_every: int = 5
    publish_particles: bool = True
    action: Any = None
    sensor: Any = None
    mapping: Any = None

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"unknown SLAM mode {self.mode!r}; modes: {', '.join(MODES)}")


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


class SlamNode:
    """Mapping / MCL / SLAM on a bus. See the module docstring for the modes and channels.

    Args:
        config: SlamConfig.
        robot: the robot (its lidar's angle_sign, min/max range and rate matter here).
        registry: where the components come from (default: the reference implementations).
        grid: the map — required for ``localization``; the starting map otherwise (default empty).
    """

    def __init__(self, config: SlamConfig = SlamConfig(), robot: RobotConfig | None = None,
                 registry: Registry = REFERENCE, grid: OccupancyGrid | None = None):
        self.config = config
        self.robot = robot or preset("mbot-classic")
        self.mapping = registry.load("slam.mapping")
        self.sensor_model = registry.load("slam.sensor_model")
        pf = registry.load("slam.particle_filter")
        if config.mode == "localization" and grid is None:
            raise ValueError("localization mode needs a map")
        if grid is None:
            grid = OccupancyGrid.empty(config.map_size_m, config.map_size_m, config.meters_per_cell)
        self.grid = grid
        self.mapping_params = config.mapping or self.mapping.MappingParams()
        self.rng = np.random.default_rng(config.seed)
        self.filter = None
        if config.mode != "mapping":
            params = pf.FilterParams(particles=config.particles, init_std=tuple(config.init_std),
                                     action=config.action, sensor=config.sensor)
            self.filter = pf.ParticleFilter(registry.load("slam.action_model"), self.sensor_model,
                                            registry.load("slam.resampling"), params, self.rng)
            if isinstance(config.start, str) and config.start == "uniform":
                self.filter.initialize_uniform(self.grid)
            else:
                self.filter.initialize_at(np.asarray(config.start, dtype=float))
        self.bus: Bus | None = None
        self.odometry = PoseBuffer()
        self.poses_in = PoseBuffer()
        self._dead_reckoning = None
        if config.odometry_channel == m.MBOT_ENCODERS:
            if config.use_gyro:
                self._dead_reckoning = registry.load("odometry.gyrodometry").Gyrodometry(self.robot)
            else:
                self._dead_reckoning = registry.load("odometry.odometry").Odometry(self.robot)
        self._pending: list[m.LidarScan] = []
        self._prev: tuple[int, np.ndarray, np.ndarray] | None = None  # (utime, odometry, pose)
        self._map_version = 0
        self._field_version = -1
        self._field = None
        self.trajectory: list[tuple[int, float, float, float]] = []
        self.scans = 0

    # -- wiring -----------------------------------------------------------------------------------

    def attach(self, bus: Bus) -> None:
        self.bus = bus
        bus.subscribe(m.LIDAR, self.on_scan)
        if self.config.odometry_channel == m.MBOT_ENCODERS:
            bus.subscribe(m.MBOT_ENCODERS, self.on_encoders)
            if self.config.use_gyro:
                bus.subscribe(m.MBOT_IMU, self._dead_reckoning.add_imu)
        else:
            bus.subscribe(self.config.odometry_channel, self.on_odometry)
        if self.config.mode == "mapping":
            bus.subscribe(self.config.pose_channel, self.on_pose)

    def _publish(self, channel: str, message) -> None:
        if self.bus is not None:
            self.bus.publish(channel, message)

    # -- inputs -----------------------------------------------------------------------------------

    def on_scan(self, scan: m.LidarScan) -> None:
        self._pending.append(self.scan_time(scan))
        self._drain(final=False)

    def on_odometry(self, pose: Pose2D) -> None:
        self.odometry.add(pose.utime, (pose.x, pose.y, pose.theta))
        self._drain(final=False)

    def on_encoders(self, enc: m.Encoders) -> None:
        pose = self._dead_reckoning.update(enc)
        self.odometry.add(enc.utime, (pose.x, pose.y, pose.theta))
        self._drain(final=False)

    def on_pose(self, pose: Pose2D) -> None:
        self.poses_in.add(pose.utime, (pose.x, pose.y, pose.theta))
        self._drain(final=False)

    def flush(self) -> None:
        """Process every scan still waiting and publish the final map."""
        self._drain(final=True)
        self._publish(m.SLAM_MAP, self.grid.copy())

    def _ready_until(self) -> int | None:
        source = self.poses_in if self.config.mode == "mapping" else self.odometry
        return source.last_utime

    def _drain(self, final: bool) -> None:
        while self._pending:
            until = self._ready_until()
            scan = self._pending[0]
            if not final and (until is None or until < scan.utime):
                return
            self._pending.pop(0)
            self.process(scan)

    # -- one scan ---------------------------------------------------------------------------------

    def _beams(self, scan, prev_utime, prev_pose, pose):
        lidar = self.robot.lidar
        period = None if prev_utime is None else float(scan.utime - prev_utime)
        if period is None or period <= 0 or period > 3.0e6 / lidar.rate_hz:
            period = 1.0e6 / lidar.rate_hz
        return self.mapping.moving_scan(scan, prev_pose, scan.utime - int(period), pose,
                                        angle_sign=lidar.angle_sign, min_range=lidar.min_range,
                                        max_range=lidar.max_range, period_us=period)

    def _first_beams(self, scan, odometry, pose):
        """The first scan's beams: there is no previous scan pose, so the motion during the
        revolution comes from the odometry (or pose channel) at its start, carried onto `pose`
        (pose ⊕ odometry_end⁻¹ ⊕ odometry_start). A robot that is already turning when the first
        scan arrives would otherwise seed the map with a smeared, rotated first scan, and every
        later estimate inherits that heading error (the map is built from them)."""
        period = 1.0e6 / self.robot.lidar.rate_hz
        source = self.poses_in if self.config.mode == "mapping" else self.odometry
        begin = int(scan.utime - period)
        if source.last_utime is None:
            return self._beams(scan, None, pose, pose)
        # (before the first odometry sample, the first sample: the robot starts at rest)
        start_odometry = source.at(max(begin, source.utimes[0]))
        if start_odometry is None:
            return self._beams(scan, None, pose, pose)
        x0, y0, t0 = (float(v) for v in odometry)
        dx, dy = float(start_odometry[0]) - x0, float(start_odometry[1]) - y0
        c, s = np.cos(t0), np.sin(t0)
        relative = Pose2D(c * dx + s * dy, -s * dx + c * dy, float(start_odometry[2]) - t0)
        start_pose = Pose2D.from_array(pose).compose(relative).as_array()
        return self.mapping.moving_scan(scan, start_pose, begin, pose,
                                        angle_sign=self.robot.lidar.angle_sign,
                                        min_range=self.robot.lidar.min_range,
                                        max_range=self.robot.lidar.max_range, period_us=period)

    def _score_field(self):
        if self._field_version != self._map_version or self._field is None:
            self._field = self.sensor_model.build_field(self.grid, self.filter.sensor_params)
            self._field_version = self._map_version
        return self._field

    def scan_time(self, scan: m.LidarScan) -> m.LidarScan:
        """The scan re-stamped at the end of its revolution, the time its pose is estimated for.

        With real per-beam times (the simulator, the RPLidar driver) that is the last beam's time;
        with degenerate ones (the W18 logs) the utime, less the lidar's stamping latency — except
        in mapping mode, where the pose channel (a log's own SLAM) already gives the pose that
        belongs with each scan's stamp.
        """
        lidar = self.robot.lidar
        times = np.asarray(scan.times, dtype=np.int64)
        latency = 0 if self.config.mode == "mapping" else int(round(lidar.latency_s * 1e6))
        end = scan.utime
        if times.size and times.shape == scan.ranges.shape and \
                times.max() - times.min() >= 0.25e6 / lidar.rate_hz:
            end, latency = int(times.max()), 0  # real beam times are on the robot's clock already
        if end == scan.utime and latency == 0:
            return scan
        return m.LidarScan(end - latency, scan.ranges, scan.thetas, times - latency, scan.intensities)

    def process(self, scan: m.LidarScan) -> None:
        """Estimate the pose at this (re-stamped, `scan_time`) scan, update the map (modes that
        map) and publish; the pose published is the robot's at the end of the revolution."""
        mode = self.config.mode
        if mode == "mapping":
            pose = self.poses_in.at(scan.utime)
            if pose is None:
                return  # no pose yet (the log's SLAM starts late)
            odometry = pose
        else:
            odometry = self.odometry.at(scan.utime)
            if odometry is None:
                return
        prev = self._prev
        if mode != "mapping":
            if prev is None:
                pose = self.filter.pose.copy()
            else:
                endpoints = None
                if mode in ("localization", "slam"):
                    beams = self._beams(scan, prev[0], prev[1], odometry)
                    endpoints = to_local(beams, odometry)[1]
                pose = np.array(self.filter.update(prev[1], odometry, endpoints,
                                                   self._score_field() if endpoints is not None else None))
        if mode != "localization":
            if prev is None:
                beams = self._first_beams(scan, odometry, pose)
            else:
                beams = self._beams(scan, prev[0], prev[2], pose)
            self.mapping.update_map(self.grid, beams, self.mapping_params)
            self.grid.utime = scan.utime
            self._map_version += 1
        self._prev = (scan.utime, np.asarray(odometry, dtype=float), np.asarray(pose, dtype=float))
        self.scans += 1
        self.trajectory.append((int(scan.utime), float(pose[0]), float(pose[1]), float(pose[2])))
        if not (mode == "mapping" and self.config.pose_channel == m.SLAM_POSE):
            # (mapping from the bus's own SLAM_POSE must not feed its poses back to itself)
            self._publish(m.SLAM_POSE, Pose2D.from_array(pose, scan.utime))
        if self.filter is not None and self.config.publish_particles:
            self._publish(m.SLAM_PARTICLES, m.Particles(scan.utime, self.filter.particles,
                                                        self.filter.weights, self.filter.parents))
        if mode != "localization" and self.config.map_every > 0 and self.scans % self.config.map_every == 0:
            self._publish(m.SLAM_MAP, self.grid.copy())

    @property
    def poses(self) -> np.ndarray:
        """(K, 4) [utime, x, y, θ] of every processed scan."""
        return np.array(self.trajectory, dtype=float).reshape(-1, 4)
